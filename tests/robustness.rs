//! Issue 19: never lose a render, never panic. Hostile scenes, headers and inputs through the
//! `luch` binary (exit 1 with a message, never a panic or an abort), outputs checked before
//! the work and written atomically, interruption by signals and `--time-limit`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn luch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Exit 1, one `luch: ` line on stderr containing every part of `expect`, no panic.
fn assert_fails(args: &[&str], expect: &[&str]) -> String {
    let out = luch(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(err.starts_with("luch: "), "{args:?}: {err}");
    for e in expect {
        assert!(err.contains(e), "{args:?}: {err:?} lacks {e:?}");
    }
    err
}

const BASE: &str = r#"[film]
width = 16
height = 12
spp = 2
[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]
up = [0, 1, 0]
fov = 40
[materials.m]
type = "diffuse"
reflectance = 0.5
[materials.light]
type = "diffuse"
reflectance = 0
emission = 4
[[shapes]]
name = "lamp"
type = "sphere"
material = "light"
center = [0, 3, 3]
radius = 0.5
"#;

fn write_scene(dir: &Path, name: &str, shapes: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, format!("{BASE}{shapes}")).unwrap();
    p.to_str().unwrap().to_string()
}

// ---------------------------------------------------------------------------------------------
// item 1: analytic shapes whose f32 map overflows are refused when the scene compiles

#[test]
fn f32_overflowing_shape_maps_are_errors_naming_the_shape() {
    let d = scratch("f32map");
    let cases = [
        (
            "radius.toml",
            "name = \"tiny\"\ntype = \"sphere\"\nmaterial = \"m\"\ncenter = [0, 0, 0]\nradius = 1e-40\n",
            "tiny",
            "inverse overflows f32",
        ),
        (
            "centre.toml",
            "name = \"far\"\ntype = \"sphere\"\nmaterial = \"m\"\ncenter = [1e39, 0, 0]\nradius = 1\n",
            "far",
            "overflows f32",
        ),
        (
            "thin.toml",
            "name = \"sheet\"\ntype = \"box\"\nmaterial = \"m\"\nmin = [-1, -1, 0]\nmax = [1, 1, 1e-39]\n",
            "sheet",
            "inverse overflows f32",
        ),
        (
            "scale.toml",
            "name = \"speck\"\ntype = \"sphere\"\nmaterial = \"m\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ scale = 1e-39 }]\n",
            "speck",
            "inverse overflows f32",
        ),
    ];
    // A reference for converge (any valid 16x12 image).
    let ok = write_scene(&d, "ok.toml", "");
    let reference = d.join("ref.exr");
    let r = luch(&["render", &ok, "-q", "--out", reference.to_str().unwrap()]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let out_png = d.join("o.png");
    let out_exr = d.join("o.exr");
    for (file, shape, name, what) in cases {
        let scene = write_scene(&d, file, &format!("[[shapes]]\n{shape}"));
        let expect = [file, &format!("shape '{name}'"), what];
        assert_fails(
            &["render", &scene, "-q", "--out", out_png.to_str().unwrap()],
            &expect,
        );
        assert_fails(
            &[
                "render",
                &scene,
                "-q",
                "--aov",
                "depth",
                "--out",
                out_exr.to_str().unwrap(),
            ],
            &expect,
        );
        assert_fails(
            &[
                "converge",
                &scene,
                "--reference",
                reference.to_str().unwrap(),
                "--spp",
                "1",
            ],
            &expect,
        );
        assert!(!out_png.exists() && !out_exr.exists());
    }
}

#[test]
fn f32_map_of_a_valid_shape_round_trips() {
    use luch::scene::desc::{Affine, Geometry};
    use luch::scene::shape_map::{f32_map, local_box};
    let m = Affine {
        linear: [[2.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 4.0]],
        translation: [1.0, -2.0, 3.0],
    };
    let map = f32_map(&m, local_box(&Geometry::Sphere).unwrap()).unwrap();
    assert_eq!(map.origin, [1.0, -2.0, 3.0]);
    assert_eq!(
        map.linear,
        [[0.5, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.25]]
    );
    let (lo, hi) = map.bounds.unwrap();
    // The padded box contains the exact one [−1, 3] × [−2.5, −1.5] × [−1, 7].
    assert!(lo[0] <= -1.0 && lo[1] <= -2.5 && lo[2] <= -1.0);
    assert!(hi[0] >= 3.0 && hi[1] >= -1.5 && hi[2] >= 7.0);
    // A scale of 1e30 is fine in f32 (inverse 1e-30, normal); 1e39 is not.
    for (s, ok) in [(1e30, true), (1e-30, true), (1e-39, false), (1e39, false)] {
        let m = Affine {
            linear: [[s, 0.0, 0.0], [0.0, s, 0.0], [0.0, 0.0, s]],
            translation: [0.0; 3],
        };
        assert_eq!(
            f32_map(&m, local_box(&Geometry::Sphere).unwrap()).is_ok(),
            ok,
            "scale {s}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// item 2: the .npy header parser has a depth limit

/// A version 2.0 .npy file whose shape is a tuple nested `depth` deep.
fn deep_npy(depth: usize) -> Vec<u8> {
    let mut dict = String::from("{'descr': '<f4', 'fortran_order': False, 'shape': ");
    dict += &"(".repeat(depth);
    dict += &")".repeat(depth);
    dict += ", }";
    while (12 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut b = b"\x93NUMPY\x02\x00".to_vec();
    b.extend_from_slice(&(dict.len() as u32).to_le_bytes());
    b.extend_from_slice(dict.as_bytes());
    b
}

#[test]
fn a_header_nested_50000_deep_is_an_error_not_a_stack_overflow() {
    let bytes = deep_npy(50_000);
    assert!(bytes.len() > 100_000);
    let e = luch::io::read_npy(&bytes).unwrap_err().to_string();
    assert!(e.contains("nested more than 32 deep"), "{e}");
    // numpy's own nesting depth (2) still parses as far as the shape check.
    let e = luch::io::read_npy(&deep_npy(2)).unwrap_err().to_string();
    assert!(!e.contains("nested"), "{e}");
    // Through the binary.
    let d = scratch("deepnpy");
    let rays = d.join("rays.npy");
    std::fs::write(&rays, &bytes).unwrap();
    let out = d.join("hits.npz");
    assert_fails(
        &[
            "trace",
            "tests/data/meshes/quad_tri.obj",
            "--rays",
            rays.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &["rays.npy", "nested more than 32 deep"],
    );
}

// ---------------------------------------------------------------------------------------------
// items 6, 7, 8: outputs checked before the work, written atomically, write errors reported

#[test]
fn a_missing_output_directory_fails_before_the_scene_is_even_read() {
    let d = scratch("nodir");
    let missing = d.join("nodir");
    let p = |name: &str| missing.join(name).to_str().unwrap().to_string();
    // The scene does not exist either: the error names the output, so nothing was loaded,
    // let alone rendered.
    let scene = d.join("no-such-scene.toml");
    let scene = scene.to_str().unwrap();
    for args in [
        vec!["render", scene, "--out", &p("x.png")],
        vec!["render", scene, "--out", &p("x.exr"), "--progressive", "1"],
        vec!["render", scene, "--aov", "depth", "--out", &p("x.npy")],
    ] {
        assert_fails(&args, &["nodir/x.", "cannot write image", "does not exist"]);
    }
    let ok = d.join("ok.png");
    assert_fails(
        &[
            "render",
            scene,
            "--out",
            ok.to_str().unwrap(),
            "--stats",
            &p("s.json"),
        ],
        &["nodir/s.json", "cannot write stats"],
    );
    let no_ref = d.join("no-ref.exr");
    for (flag, file, what) in [("--csv", "c.csv", "CSV"), ("--plot", "p.png", "plot")] {
        assert_fails(
            &[
                "converge",
                scene,
                "--reference",
                no_ref.to_str().unwrap(),
                flag,
                &p(file),
            ],
            &[file, &format!("cannot write {what}")],
        );
    }
    assert_fails(
        &[
            "trace",
            "tests/data/meshes/quad_tri.obj",
            "--rays",
            no_ref.to_str().unwrap(),
            "--out",
            &p("h.npz"),
        ],
        &["nodir/h.npz", "cannot write hits"],
    );
    assert!(!ok.exists());
    // A directory or a FIFO as the output.
    assert_fails(
        &["render", "cornell", "--out", d.to_str().unwrap()],
        &["unknown image format"],
    );
    let dir_png = d.join("dir.png");
    std::fs::create_dir(&dir_png).unwrap();
    assert_fails(
        &["render", "cornell", "--out", dir_png.to_str().unwrap()],
        &["dir.png: cannot write image: is a directory"],
    );
}

#[test]
fn a_full_disk_is_an_error_for_every_output() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let d = scratch("full");
    let link = |name: &str| {
        let p = d.join(name);
        std::os::unix::fs::symlink("/dev/full", &p).unwrap();
        p.to_str().unwrap().to_string()
    };
    let small = ["--width", "8", "--height", "8", "--spp", "1", "-q"];
    let enospc = "No space left on device";
    // A small PNG: the image crate's `save` used to report success (exit 0).
    let mut args = vec!["render", "cornell", "--out"];
    let png = link("full.png");
    args.push(&png);
    args.extend(small);
    assert_fails(&args, &["full.png: cannot write image", enospc]);
    let exr = link("full.exr");
    args[3] = &exr;
    assert_fails(&args, &["full.exr: cannot write image", enospc]);
    let ok = d.join("ok.png");
    let json = link("full.json");
    let mut args = vec!["render", "cornell", "--out", ok.to_str().unwrap()];
    args.extend(small);
    args.extend(["--stats", &json]);
    assert_fails(&args, &["full.json: cannot write stats", enospc]);
    let npy = link("full.npy");
    assert_fails(
        &[
            "render", "cornell", "--aov", "depth", "--width", "8", "--height", "8", "--out", &npy,
        ],
        &["full.npy", enospc],
    );
}

/// Is `bytes` a complete PNG of `w`×`h`? (Decodes every row.)
fn complete_png(bytes: &[u8], w: u32, h: u32) -> bool {
    image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .is_ok_and(|img| img.width() == w && img.height() == h)
}

#[test]
fn a_reader_polling_a_progressive_output_never_sees_a_partial_image() {
    let d = scratch("poll");
    let out = d.join("p.png");
    // Writes after every pass (64 passes of 16 spp on a 96x96 film).
    let mut child = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args([
            "render", "cornell", "--width", "96", "--height", "96", "--spp", "1024",
        ])
        .args(["--progressive", "0.000001", "-q", "--out"])
        .arg(&out)
        .spawn()
        .unwrap();
    let (mut seen, mut bad) = (0, 0);
    let status = loop {
        if let Ok(bytes) = std::fs::read(&out) {
            seen += 1;
            if !complete_png(&bytes, 96, 96) {
                bad += 1;
            }
        }
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
    };
    assert!(status.success());
    assert!(seen > 0, "never saw the file");
    assert_eq!(bad, 0, "{bad} of {seen} reads were not a complete PNG");
    assert!(complete_png(&std::fs::read(&out).unwrap(), 96, 96));
    // No temporary left behind.
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["p.png"]);
}

// ---------------------------------------------------------------------------------------------
// item 5 and interruption: SIGINT/SIGTERM write the image so far; --time-limit

/// The spp a stopped render reported on stderr ("... with N of M spp"), and M.
fn reported_spp(stderr: &str) -> Option<(u32, u32)> {
    let line = stderr
        .lines()
        .find(|l| l.contains(" spp") && l.contains(" with "))?;
    let rest = &line[line.rfind(" with ")? + 6..];
    let mut it = rest.split_whitespace();
    let n = it.next()?.parse().ok()?;
    it.next(); // "of"
    let m = it.next()?.parse().ok()?;
    Some((n, m))
}

/// The EXR a full render of the test scene at `spp` writes (the interrupted image must be it,
/// bit for bit: the image depends only on scene, seed and spp, not on the passes).
fn exr_at(d: &Path, spp: u32) -> Vec<u8> {
    let p = d.join(format!("full-{spp}.exr"));
    let o = luch(&[
        "render",
        "cornell",
        "--width",
        "48",
        "--height",
        "48",
        "--spp",
        &spp.to_string(),
        "-q",
        "--out",
        p.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The render time is the one field two renders of the same samples differ in.
    luch::film::untimed(&std::fs::read(p).unwrap())
}

fn send(pid: u32, sig: &str) {
    let s = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(s.success());
}

/// Long enough on any machine of this project (65,536 spp of 48², ~16 s here on AVX-512:
/// passes of 1024 spp, ~0.25 s each) that every delay below falls inside the render.
const LONG_SPP: u32 = 65_536;
const LONG_PASS: u32 = 1024;

/// Start a long render (64 passes of 1024 spp), send `signals` after `delay_ms`, and check
/// what it leaves: nothing (killed before the handlers were installed), or exit 128+signal,
/// a note on stderr, and an image identical to a render of the spp it reports.
fn interrupt_at(d: &Path, delay_ms: u64, signals: &[&str]) -> Option<u32> {
    let out = d.join(format!("int-{delay_ms}-{}.exr", signals.len()));
    let stats = d.join(format!("int-{delay_ms}-{}.json", signals.len()));
    let child = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args([
            "render",
            "cornell",
            "--width",
            "48",
            "--height",
            "48",
            "--spp",
            &LONG_SPP.to_string(),
        ])
        .args(["-q", "--out", out.to_str().unwrap(), "--stats"])
        .arg(&stats)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(delay_ms));
    for s in signals {
        send(child.id(), s);
    }
    let o = child.wait_with_output().unwrap();
    let err = text(&o.stderr);
    let sig = if signals[0] == "-INT" { 2 } else { 15 };
    assert!(!err.contains("panicked"), "{err}");
    match o.status.code() {
        // Killed by the signal itself (before the handlers existed): no file at all.
        None => {
            use std::os::unix::process::ExitStatusExt;
            assert_eq!(o.status.signal(), Some(sig));
            assert!(!out.exists() && !stats.exists(), "a file from a killed run");
            None
        }
        Some(code) => {
            assert_eq!(code, 128 + sig, "{err}");
            if err.contains("nothing written") {
                // During the scene load or the BVH build.
                assert!(!out.exists() && !stats.exists(), "{err}");
                return None;
            }
            let (n, m) = reported_spp(&err).unwrap_or_else(|| panic!("no spp note: {err:?}"));
            assert_eq!(m, LONG_SPP);
            assert!(n >= LONG_PASS && n % LONG_PASS == 0 && n <= LONG_SPP, "{n}");
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
            assert_eq!(json["spp"], n);
            assert!(
                luch::film::untimed(&std::fs::read(&out).unwrap()) == exr_at(d, n),
                "the interrupted image is not the {n}-spp render"
            );
            Some(n)
        }
    }
}

/// Whether this process ignores SIGINT (bit 1 of /proc/self/status's SigIgn mask): a test run
/// started as a background job of a non-interactive shell does, and its children inherit it,
/// so a SIGINT that reaches luch before its handler is installed is lost rather than fatal.
fn sigint_ignored() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("SigIgn:"))?;
            u64::from_str_radix(line.split_whitespace().nth(1)?, 16).ok()
        })
        .is_some_and(|mask| mask & (1 << 1) != 0)
}

#[test]
fn sigint_and_sigterm_write_the_image_so_far_with_its_true_spp() {
    let d = scratch("sigint");
    // Early (perhaps before the handlers: then no file), during the scene load and BVH
    // build, mid-render, and later. Where SIGINT is inherited as ignored (see
    // `sigint_ignored`) the early ones would be lost: SIGTERM stands in for them.
    let early = if sigint_ignored() {
        eprintln!(
            "SIGINT is ignored by this test process (a background job): early signals use SIGTERM"
        );
        "-TERM"
    } else {
        "-INT"
    };
    for ms in [0, 3, 10, 30, 80, 200] {
        interrupt_at(&d, ms, &[early]);
    }
    let mid = interrupt_at(&d, 600, &["-INT"]);
    assert!(mid.is_some_and(|n| n < LONG_SPP), "{mid:?}");
    interrupt_at(&d, 1500, &["-TERM"]).expect("an image after SIGTERM");
    // Twice: the second as soon as luch says it took the first (it reads its stderr), inside a
    // pass of 64 spp over 1024² pixels (seconds on any machine of this project, against the
    // microseconds between the two signals): it stops at once (status 130) without writing.
    let out = d.join("twice.exr");
    let mut child = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args([
            "render", "cornell", "--width", "1024", "--height", "1024", "--spp", "4096",
        ])
        .args(["-q", "--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(400));
    send(child.id(), "-INT");
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    std::io::BufRead::read_line(&mut stderr, &mut first).unwrap();
    assert!(first.contains("finishing the current pass"), "{first}");
    send(child.id(), "-INT");
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    let status = child.wait().unwrap();
    let err = first + &rest;
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(!err.contains("wrote"), "{err}");
    assert!(!out.exists());
    let names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.ends_with(".tmp")),
        "temporaries left: {names:?}"
    );
}

#[test]
fn time_limit_stops_at_a_pass_boundary_and_writes() {
    let d = scratch("timelimit");
    let out = d.join("t.exr");
    let o = luch(&[
        "render",
        "cornell",
        "--width",
        "48",
        "--height",
        "48",
        "--spp",
        &LONG_SPP.to_string(),
        "-q",
        "--time-limit",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("--time-limit 1 s reached"), "{err}");
    let (n, m) = reported_spp(&err).unwrap();
    assert_eq!(m, LONG_SPP);
    assert!(
        (LONG_PASS..LONG_SPP).contains(&n) && n % LONG_PASS == 0,
        "{n}"
    );
    assert!(luch::film::untimed(&std::fs::read(&out).unwrap()) == exr_at(&d, n));
    // Bad values are usage errors.
    let o = luch(&["render", "cornell", "--time-limit", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--time-limit expects a positive number of seconds"));
}

#[test]
fn sigkill_during_progressive_writes_leaves_the_last_complete_image_or_none() {
    let d = scratch("sigkill");
    for (k, ms) in [0u64, 20, 60, 150, 300, 500, 800].into_iter().enumerate() {
        let out = d.join(format!("k{k}.png"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_luch"))
            .args([
                "render", "cornell", "--width", "96", "--height", "96", "--spp", "4096",
            ])
            .args(["--progressive", "0.000001", "-q", "--out"])
            .arg(&out)
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(ms));
        child.kill().unwrap();
        child.wait().unwrap();
        if let Ok(bytes) = std::fs::read(&out) {
            assert!(
                complete_png(&bytes, 96, 96),
                "killed at {ms} ms: a partial PNG"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// item 3 and resource limits: image size, threads, only regular files as inputs

#[test]
fn image_size_and_thread_caps() {
    let usage = |args: &[&str], msg: &str| {
        let o = luch(args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: {err}");
    };
    usage(
        &[
            "render", "cornell", "--width", "100000", "--height", "100000",
        ],
        "--width expects an integer in 1..=65536, got '100000'",
    );
    usage(
        &["bench", "cornell", "--height", "65537"],
        "--height expects an integer in 1..=65536, got '65537'",
    );
    usage(
        &["render", "cornell", "--threads", "100000000"],
        "--threads expects an integer in 1..=1024, got '100000000'",
    );
    let o = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(["render", "cornell"])
        .env("LUCH_THREADS", "5000")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains(
        "LUCH_THREADS (the default of --threads) expects an integer in 1..=1024, got '5000'"
    ));
    // Each side fits, the total does not (2^32 pixels > 2^27): refused before any allocation.
    assert_fails(
        &["render", "cornell", "--width", "65536", "--height", "65536"],
        &[
            "65536x65536 image is 4294967296 pixels, more than 134217728",
            "--crop",
        ],
    );
    let d = scratch("caps");
    let big = d.join("big.toml");
    std::fs::write(
        &big,
        BASE.replace("width = 16\nheight = 12", "width = 65536\nheight = 65536"),
    )
    .unwrap();
    assert_fails(
        &[
            "render",
            big.to_str().unwrap(),
            "--aov",
            "depth",
            "--out",
            "x.npy",
        ],
        &["big.toml: a 65536x65536 image", "more than 134217728"],
    );
    // A crop of it within the cap is fine (the check is on the rendered pixels).
    let o = luch(&[
        "render",
        big.to_str().unwrap(),
        "--crop",
        "32768,32768,4,4",
        "--spp",
        "1",
        "-q",
        "--out",
        d.join("crop.png").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The library refuses what the CLI refuses.
    let (scene, mut s) = luch::load_scene("cornell").unwrap();
    (s.width, s.height) = (70_000, 8);
    let e = luch::render(&scene, &s, None).err().unwrap().to_string();
    assert!(e.contains("each side must be at most 65536"), "{e}");
    s.width = 8;
    s.threads = Some(2000);
    let e = luch::render(&scene, &s, None).err().unwrap().to_string();
    assert_eq!(e, "2000 worker threads: at most 1024");
}

/// Run `luch args` with a watchdog: a run that blocks (a FIFO read) is killed after 60 s and
/// the test fails instead of hanging.
fn luch_guarded(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    for _ in 0..600 {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    child.kill().unwrap();
    panic!("{args:?} blocked for 60 s");
}

#[test]
fn only_regular_files_are_read_as_inputs() {
    let d = scratch("inputs");
    let s = |p: PathBuf| p.to_str().unwrap().to_string();
    let fifo = |name: &str| {
        let p = d.join(name);
        let ok = Command::new("mkfifo")
            .arg(&p)
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "mkfifo");
        s(p)
    };
    let zero = |name: &str| {
        let p = d.join(name);
        std::os::unix::fs::symlink("/dev/zero", &p).unwrap();
        s(p)
    };
    let dir = |name: &str| {
        let p = d.join(name);
        std::fs::create_dir(&p).unwrap();
        s(p)
    };
    let hits = s(d.join("h.npz"));
    let png = s(d.join("o.png"));
    let mesh = "tests/data/meshes/quad_tri.obj";
    let ok_ref = d.join("ref.exr");
    let o = luch(&[
        "render",
        "cornell",
        "--spp",
        "1",
        "-q",
        "--out",
        ok_ref.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let ok_ref = s(ok_ref);
    // A scene naming a mesh that is a FIFO.
    let fifo_mesh = fifo("m.obj");
    let scene = d.join("fifo-mesh.toml");
    std::fs::write(
        &scene,
        format!("{BASE}[[shapes]]\ntype = \"mesh\"\nmaterial = \"m\"\nfile = \"{fifo_mesh}\"\n"),
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["bench".into(), fifo_mesh.clone()], "a FIFO"),
        (vec!["bench".into(), fifo("m.ply")], "a FIFO"),
        (vec!["bench".into(), zero("z.obj")], "a character device"),
        (vec!["bench".into(), dir("d.obj")], "a directory"),
        (
            vec!["render".into(), s(scene), "--out".into(), png.clone()],
            "a FIFO",
        ),
        (
            vec!["render".into(), fifo("s.toml"), "--out".into(), png.clone()],
            "a FIFO",
        ),
        (
            vec!["render".into(), fifo("s.xml"), "--out".into(), png.clone()],
            "a FIFO",
        ),
        (
            vec![
                "render".into(),
                "/dev/zero".into(),
                "--out".into(),
                png.clone(),
            ],
            "a character device",
        ),
        (
            vec!["render".into(), zero("z.toml"), "--out".into(), png.clone()],
            "a character device",
        ),
        (
            vec![
                "converge".into(),
                "cornell".into(),
                "--reference".into(),
                zero("z.exr"),
            ],
            "a character device",
        ),
        (
            vec![
                "converge".into(),
                "cornell".into(),
                "--reference".into(),
                fifo("f.pfm"),
            ],
            "a FIFO",
        ),
        (
            vec![
                "converge".into(),
                "cornell".into(),
                "--reference".into(),
                ok_ref,
                "--peer-csv".into(),
                fifo("p.csv"),
            ],
            "a FIFO",
        ),
        (
            vec![
                "trace".into(),
                mesh.into(),
                "--rays".into(),
                zero("r.npy"),
                "--out".into(),
                hits.clone(),
            ],
            "a character device",
        ),
        (
            vec![
                "trace".into(),
                mesh.into(),
                "--rays".into(),
                fifo("r2.npy"),
                "--out".into(),
                hits,
            ],
            "a FIFO",
        ),
    ];
    for (args, what) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = luch_guarded(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(&format!("is {what}, not a regular file")),
            "{args:?}: {err}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// item 17: one of --width/--height keeps the aspect; bench --runs 1 runs once

#[test]
fn one_side_keeps_the_aspect_and_bench_runs_as_asked() {
    let d = scratch("aspect");
    let size = |scene: &str, flag: &str, v: &str| {
        let stats = d.join("s.json");
        let o = luch(&[
            "render",
            scene,
            flag,
            v,
            "--spp",
            "1",
            "-q",
            "--out",
            d.join("a.png").to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
        (j["width"].as_u64().unwrap(), j["height"].as_u64().unwrap())
    };
    assert_eq!(size("cornell", "--width", "8"), (8, 8));
    // scenes/dof.toml is 512x384 (4:3).
    assert_eq!(size("scenes/dof.toml", "--height", "96"), (128, 96));
    assert_eq!(size("scenes/dof.toml", "--width", "10"), (10, 8)); // 7.5 rounds to 8
    let o = luch(&[
        "bench",
        "builtin:sphere",
        "--runs",
        "1",
        "--width",
        "16",
        "--height",
        "16",
        "--json",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["runs"], 1);
}

// ---------------------------------------------------------------------------------------------
// item 11: points that overflow f32 are refused

#[test]
fn f32_points_camera_or_point_light_past_f32_is_an_error() {
    let d = scratch("f32points");
    let eye = d.join("eye.toml");
    std::fs::write(&eye, BASE.replace("eye = [0, 0, 5]", "eye = [0, 0, 1e39]")).unwrap();
    let out = d.join("o.png");
    assert_fails(
        &[
            "render",
            eye.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &["eye.toml: camera: eye [0.0, 0.0, 1e39] is not a finite f32"],
    );
    let light = write_scene(
        &d,
        "light.toml",
        "[[lights]]\ntype = \"point\"\nposition = [1e39, 0, 0]\nintensity = 1\n",
    );
    assert_fails(
        &["render", &light, "--out", out.to_str().unwrap()],
        &[
            "light.toml: point light at [1e39, 0.0, 0.0]",
            "must be finite",
        ],
    );
    assert!(!out.exists());
}

/// Item 18: a path-traced scene that nothing lights is said to render black (still exit 0
/// and an image), not in silence; a lit scene gets no such warning, nor does `-q`.
#[test]
fn an_unlit_scene_is_warned_about() {
    let d = scratch("unlit");
    let scene = d.join("dark.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
         [materials.grey]\ntype = \"diffuse\"\nreflectance = 0.5\n\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"grey\"\n",
    )
    .unwrap();
    let out = d.join("o.png");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "render",
            scene.to_str().unwrap(),
            "--spp",
            "1",
            "--width",
            "8",
            "--height",
            "8",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| {
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        luch(&a)
    };
    let o = run(args(&[]));
    assert!(o.status.success());
    assert!(
        text(&o.stderr).contains("nothing emits light (no lights, emissive surfaces or background): the image will be black"),
        "{}",
        text(&o.stderr)
    );
    assert!(out.exists());
    let o = run(args(&["-q"]));
    assert!(o.status.success() && !text(&o.stderr).contains("warning"));
    let o = luch(&[
        "render",
        "cornell",
        "--spp",
        "1",
        "--width",
        "8",
        "--height",
        "8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success() && !text(&o.stderr).contains("nothing emits light"));
}

/// Item 19: another renderer's scene, a mesh or an image given as the scene is named for what
/// it is, with the formats luch reads; a TOML error in a file of another extension says that
/// it was read as TOML. Before: `a.pbrt:1:7: key with no value, expected '='`.
#[test]
fn foreign_scene_files_are_named_with_the_supported_formats() {
    let d = scratch("foreign");
    let out = d.join("x.png");
    let out = out.to_str().unwrap();
    let formats = "luch reads luch TOML scenes (.toml), Mitsuba 3 XML (.xml), glTF 2.0";
    for (name, body, what) in [
        ("a.pbrt", "Shape \"sphere\"\n", "a pbrt scene file"),
        ("a.blend", "BLENDER", "a Blender file"),
        ("a.usda", "#usda 1.0\n", "a USD file"),
        ("m.ply", "ply\n", "a mesh, not a scene"),
        ("m.obj", "v 0 0 0\n", "a mesh, not a scene"),
        ("i.png", "x", "an image, not a scene"),
    ] {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        let p = p.to_str().unwrap();
        assert_fails(&["render", p, "--out", out], &[p, what, formats]);
    }
    let p = d.join("scene.txt");
    std::fs::write(&p, "WorldBegin\n").unwrap();
    let p = p.to_str().unwrap();
    assert_fails(
        &["render", p, "--out", out],
        &[&format!("{p}:1:11"), "read as a luch TOML scene", formats],
    );
    // A .toml file's syntax error stays a plain TOML error.
    let p = d.join("bad.toml");
    std::fs::write(&p, "WorldBegin\n").unwrap();
    let p = p.to_str().unwrap();
    let err = assert_fails(&["render", p, "--out", out], &[&format!("{p}:1:11")]);
    assert!(!err.contains("read as a luch TOML scene"), "{err}");
}

/// Item 12: an error quoting a 5 MB token stays short; a zero normal in a mesh file is named
/// with the file (a warning: the vertex takes its faces' normal) instead of failing the scene
/// with a message naming neither file nor vertex.
#[test]
fn long_tokens_are_elided_and_zero_normals_name_the_mesh() {
    let d = scratch("item12");
    let big = d.join("big.toml");
    std::fs::write(&big, format!("[film]\nwidth = {}\n", "x".repeat(5_000_000))).unwrap();
    let big = big.to_str().unwrap();
    let err = assert_fails(
        &["render", big],
        &[&format!("{big}:2:9"), "[5000000 characters]"],
    );
    assert!(err.len() < 2_000, "{} bytes on stderr", err.len());

    // A smooth-shaded mesh from an OBJ: stderr of its render (which must succeed and write).
    let render_obj = |name: &str, obj: &str| -> String {
        std::fs::write(d.join(format!("{name}.obj")), obj).unwrap();
        let scene = write_scene(
            &d,
            &format!("{name}.toml"),
            &format!(
                "[[shapes]]\ntype = \"mesh\"\nfile = \"{name}.obj\"\nmaterial = \"m\"\n\
                 shading = \"smooth\"\n"
            ),
        );
        let out = d.join(format!("{name}.exr"));
        let o = luch(&[
            "render",
            &scene,
            "--spp",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = text(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert!(out.exists());
        err
    };
    let err = render_obj(
        "zn",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 0\nvn 0 0 1\nvn 0 0 1\nf 1//1 2//2 3//3\n",
    );
    assert!(
        err.contains("zn.obj") && err.contains("1 vertex normal(s) are (0, 0, 0)"),
        "{err}"
    );
    // A vertex no face uses gets no normal from the loader: not worth a warning (a UV
    // sphere's spare pole vertices said "N vertex normal(s) are (0, 0, 0)" for a clean file).
    let err = render_obj(
        "unused",
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 5 5 5\nvn 0 0 1\nf 1//1 2//1 3//1\n",
    );
    assert!(!err.contains("vertex normal"), "{err}");
}
