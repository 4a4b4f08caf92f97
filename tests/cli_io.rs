//! The `luch` command line (bad arguments: exit code and message) and the NumPy .npy/.npz I/O
//! (round trips, hand-made headers of every version and byte order, refusals, and numpy
//! itself reading our files and writing files we read, when numpy is installed).
//!
//! File I/O is exact: every comparison here is bit-for-bit (no tolerance is involved).

use luch::cli::{parse, Command};
use luch::io::{
    read_f32_matrix, read_npy, read_npz, read_npz_bytes, write_npy, write_npy_f32, write_npy_file,
    Dtype, Kind, NpyErrorKind, NpzWriter,
};
use std::path::{Path, PathBuf};
use std::process::{Command as Proc, Output};

// ---------------------------------------------------------------------------------------------
// helpers

/// splitmix64: a small fixed-seed generator (no rand crate).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        luch::kernels::rng::splitmix64(&mut self.0)
    }
}

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-cli-io-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn luch(args: &[&str]) -> Output {
    Proc::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Assert a usage error: exit 2, stderr = `luch: <message>` + one usage line, no panic.
fn assert_usage_error(args: &[&str], message: &str, usage_of: &str) {
    let out = luch(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines.len(),
        2,
        "{args:?}: expected message + hint, got {err:?}"
    );
    assert_eq!(lines[0], format!("luch: {message}"), "{args:?}");
    assert!(
        lines[1].starts_with(&format!("usage: {usage_of}")),
        "{args:?}: hint {:?}",
        lines[1]
    );
    assert!(
        out.stdout.is_empty(),
        "{args:?}: stdout {:?}",
        text(&out.stdout)
    );
}

/// A python with numpy, if there is one (`LUCH_PYTHON` overrides `python3`).
fn numpy_python() -> Option<String> {
    let py = std::env::var("LUCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Proc::new(&py)
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        Some(py)
    } else {
        eprintln!(
            "SKIPPED: numpy cross-checks ({py} has no numpy; set LUCH_PYTHON to one that has)"
        );
        None
    }
}

fn run_python(py: &str, script: &str) -> String {
    let out = Proc::new(py).args(["-c", script]).output().unwrap();
    assert!(
        out.status.success(),
        "python failed:\n{}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    text(&out.stdout)
}

/// A hand-made .npy: `header` is the dict text, padded to 64 with the given version.
fn npy_bytes(major: u8, dict: &str, data: &[u8]) -> Vec<u8> {
    let prefix = if major == 1 { 10 } else { 12 };
    let hlen = (prefix + dict.len() + 1).div_ceil(64) * 64 - prefix;
    let mut v = b"\x93NUMPY".to_vec();
    v.extend_from_slice(&[major, 0]);
    if major == 1 {
        v.extend_from_slice(&(hlen as u16).to_le_bytes());
    } else {
        v.extend_from_slice(&(hlen as u32).to_le_bytes());
    }
    v.extend_from_slice(dict.as_bytes());
    v.resize(prefix + hlen - 1, b' ');
    v.push(b'\n');
    v.extend_from_slice(data);
    v
}

fn npy_err(bytes: &[u8]) -> String {
    read_npy(bytes).unwrap_err().to_string()
}

// ---------------------------------------------------------------------------------------------
// command line

#[test]
fn bad_arguments_exit_2_with_one_line_naming_the_problem() {
    const T: &str = "luch trace MESH";
    const B: &str = "luch bench MESH";
    assert_usage_error(&[], "missing command", "luch <command>");
    assert_usage_error(&["frob"], "unknown command 'frob'", "luch <command>");
    assert_usage_error(
        &["--frob"],
        "unknown option '--frob' (expected a command first)",
        "luch <command>",
    );
    assert_usage_error(
        &["trace"],
        "trace: missing MESH (the mesh or scene file)",
        T,
    );
    assert_usage_error(
        &["trace", "m.obj", "--out", "h.npz"],
        "trace: missing --rays RAYS.npy",
        T,
    );
    assert_usage_error(
        &["trace", "m.obj", "--rays", "r.npy"],
        "trace: missing --out HITS.npz",
        T,
    );
    assert_usage_error(
        &["trace", "m.obj", "--rays"],
        "trace: --rays expects a ray file (RAYS.npy), got nothing",
        T,
    );
    assert_usage_error(
        &["trace", "m.obj", "--rays", "--out", "h.npz"],
        "trace: --rays expects a ray file (RAYS.npy), got the flag '--out'",
        T,
    );
    assert_usage_error(
        &[
            "trace",
            "m",
            "--rays",
            "r",
            "--out",
            "o",
            "--threads",
            "two",
        ],
        "trace: --threads expects an integer in 1..=1024, got 'two'",
        T,
    );
    assert_usage_error(
        &["trace", "m", "--rays", "r", "--out", "o", "--threads=0"],
        "trace: --threads expects an integer in 1..=1024, got '0'",
        T,
    );
    assert_usage_error(
        &["trace", "m", "--rays", "r", "--out", "o", "--threads", "-3"],
        "trace: --threads expects an integer in 1..=1024, got '-3'",
        T,
    );
    assert_usage_error(
        &["trace", "m", "--rays", "r", "--rays", "s", "--out", "o"],
        "trace: --rays given twice",
        T,
    );
    assert_usage_error(
        &["trace", "m", "n", "--rays", "r", "--out", "o"],
        "trace: unexpected argument 'n' (MESH is already 'm')",
        T,
    );
    assert_usage_error(
        &["trace", "m", "--rays", "r", "--out", "o", "--occluded=yes"],
        "trace: --occluded takes no value, got 'yes'",
        T,
    );
    assert_usage_error(
        &["bench", "m", "--bogus"],
        "bench: unknown flag '--bogus'",
        B,
    );
    assert_usage_error(&["bench", "m", "-x"], "bench: unknown flag '-x'", B);
    assert_usage_error(
        &["bench", "m", "--width", "12.5"],
        "bench: --width expects an integer in 1..=65536, got '12.5'",
        B,
    );
    assert_usage_error(
        &["bench", "m", "--height", "99999999999"],
        "bench: --height expects an integer in 1..=65536, got '99999999999'",
        B,
    );
    assert_usage_error(
        &["bench", "m", "--runs"],
        "bench: --runs expects a positive integer, got nothing",
        B,
    );
    assert_usage_error(
        &["bench", "m", "--dump-rays="],
        "bench: --dump-rays expects a directory (DIR), got ''",
        B,
    );
    assert_usage_error(
        &["bench", "--json"],
        "bench: missing MESH (the mesh or scene file)",
        B,
    );
    assert_usage_error(
        &["version", "x"],
        "version: unexpected argument 'x'",
        "luch version",
    );
    assert_usage_error(
        &["help", "frob"],
        "help: unknown command 'frob'",
        "luch help",
    );
}

#[cfg(unix)]
#[test]
fn non_utf8_argument_is_a_usage_error() {
    use std::os::unix::ffi::OsStrExt;
    let out = Proc::new(env!("CARGO_BIN_EXE_luch"))
        .arg("trace")
        .arg(std::ffi::OsStr::from_bytes(b"m\xff.obj"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.starts_with("luch: argument 2 ("), "{err}");
    assert!(err.contains("is not valid UTF-8"), "{err}");
}

#[test]
fn help_and_version_exit_0_on_stdout() {
    for args in [&["help"][..], &["--help"], &["-h"]] {
        let out = luch(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        let s = text(&out.stdout);
        for c in ["trace", "bench", "version", "help"] {
            assert!(s.contains(&format!("\n  {c} ")), "{args:?} lists {c}: {s}");
        }
    }
    for (args, want) in [
        (
            &["help", "trace"][..],
            "usage: luch trace MESH --rays RAYS.npy --out HITS.npz",
        ),
        (
            &["trace", "--help"],
            "usage: luch trace MESH --rays RAYS.npy --out HITS.npz",
        ),
        (
            &["trace", "m", "--rays", "--help"],
            "usage: luch trace MESH",
        ),
        (&["bench", "-h"], "usage: luch bench MESH|SCENE [--json]"),
        (
            &["help", "bench"],
            "[--baseline PREV.json [--max-regression PCT]]",
        ),
        (&["help", "bench"], "--dump-rays DIR"),
        (&["help", "--help"], "usage: luch help [COMMAND]"),
    ] {
        let out = luch(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        assert!(
            text(&out.stdout).contains(want),
            "{args:?}: {}",
            text(&out.stdout)
        );
        assert!(out.stderr.is_empty(), "{args:?}");
    }
    for args in [&["version"][..], &["--version"], &["-V"]] {
        let out = luch(args);
        assert_eq!(out.status.code(), Some(0));
        let s = text(&out.stdout);
        assert!(
            s.starts_with(&format!("luch {} (", env!("CARGO_PKG_VERSION"))),
            "{s}"
        );
        assert!(
            s.contains(&format!("LANES = {}", luch::kernels::simd::LANES)),
            "{s}"
        );
    }
}

#[test]
fn a_failing_command_exits_1_with_one_line() {
    let d = scratch("fail");
    let rays = d.join("missing.npy");
    let out_path = d.join("hits.npz");
    let out = luch(&[
        "trace",
        "no-such-mesh.obj",
        "--rays",
        rays.to_str().unwrap(),
        "--out",
        out_path.to_str().unwrap(),
    ]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.starts_with("luch: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// `luch render --aov`: the files hold exactly what `integrator::aov::primary_hits` computes
/// for the same world and tracer (bit for bit: .npy and EXR store f32/u32 as they are), and the
/// flags that make no sense for one ray per pixel centre are refused.
#[test]
fn render_aov_writes_the_primary_hit_images() {
    use luch::accel::tracer::{make_tracer, DEFAULT_TRACER};
    use luch::integrator::aov::primary_hits;
    const R: &str = "luch render SCENE";
    let dir = scratch("aov");
    let (prim, depth) = (dir.join("p.npy"), dir.join("d.exr"));
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/primitives.toml");
    for (aov, out) in [("prim", &prim), ("depth", &depth)] {
        let o = luch(&[
            "render",
            scene,
            "--aov",
            aov,
            "--width",
            "40",
            "--height",
            "30",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{aov}: {}", text(&o.stderr));
    }
    let (world, mut settings) = luch::load_scene(scene).unwrap();
    (settings.width, settings.height, settings.threads) = (40, 30, Some(1));
    let (tracer, _) = make_tracer(&world, DEFAULT_TRACER).unwrap();
    let h = primary_hits(&world, tracer.as_ref(), &settings).unwrap();
    let p = read_npy(&std::fs::read(&prim).unwrap()).unwrap();
    assert_eq!(p.shape, vec![30, 40]);
    assert_eq!(p.to_vec::<u32>().unwrap(), h.prim);
    // The scene has sky and several shapes: misses and more than one id.
    assert!(h.prim.contains(&u32::MAX));
    let ids: std::collections::BTreeSet<u32> = h.prim.iter().copied().collect();
    assert!(ids.len() >= 4, "{ids:?}");
    let (w, ht, rgb) = luch::film::read_image(&depth).unwrap();
    assert_eq!((w, ht), (40, 30));
    for (px, t) in rgb.iter().zip(&h.depth) {
        assert_eq!(px.map(f32::to_bits), [t.to_bits(); 3]);
    }
    let d = dir.join("d.exr");
    let d = d.to_str().unwrap();
    assert_usage_error(
        &["render", "cornell", "--aov", "depth"],
        "render: --aov needs --out FILE.exr or FILE.npy",
        R,
    );
    assert_usage_error(
        &["render", "cornell", "--aov", "bogus", "--out", d],
        "render: --aov expects 'depth', 'prim', or a list of albedo and normal, got 'bogus'",
        R,
    );
    assert_usage_error(
        &[
            "render", "cornell", "--aov", "depth", "--spp", "4", "--out", d,
        ],
        "render: --spp does not apply to --aov (one ray per pixel centre)",
        R,
    );
    let o = luch(&["render", "cornell", "--aov", "depth", "--out", "d.png"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("--aov writes .exr or .npy"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn render_crop_flag_parses_and_refuses_bad_windows() {
    use luch::commands::render::CropFlag;
    use luch::scene::desc::Crop;
    const R: &str = "luch render SCENE";
    let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    for (line, want) in [
        ("render cornell", None),
        (
            "render cornell --crop 1,2,3,4",
            Some(CropFlag::Window(Crop {
                x: 1,
                y: 2,
                width: 3,
                height: 4,
            })),
        ),
        ("render cornell --crop=full", Some(CropFlag::Full)),
    ] {
        match parse(&args(line)).unwrap() {
            Command::Render(o) => assert_eq!(o.crop, want, "{line}"),
            c => panic!("{c:?}"),
        }
    }
    let expects = "render: --crop expects X,Y,W,H (non-negative integers, W and H at least 1: \
                   the crop's column, row, width and height) or 'full'";
    for bad in [
        "1,2,3",
        "1,2,3,4,5",
        "-1,0,4,4",
        "0,0,0,4",
        "0,0,4,0",
        "a,b,c,d",
        "",
        "none",
    ] {
        assert_usage_error(
            &["render", "cornell", "--crop", bad],
            &format!("{expects}, got '{bad}'"),
            R,
        );
    }
    assert_usage_error(
        &["render", "cornell", "--crop"],
        &format!("{expects}, got nothing"),
        R,
    );
    // A crop that does not fit the film is the library's error (exit 1), naming the flag.
    let o = luch(&[
        "render", "cornell", "--width", "16", "--height", "16", "--crop", "8,8,9,8", "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        text(&o.stderr),
        "luch: cornell: crop 8,8,9,8 (x,y,width,height) does not lie inside the 16x16 film \
         (--crop)\n"
    );
    // The help lists it.
    let o = luch(&["help", "render"]);
    assert!(
        text(&o.stdout).contains("--crop <X,Y,W,H>"),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn parsed_options_and_defaults() {
    let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    match parse(&args("bench scenes/cornell.toml")).unwrap() {
        Command::Bench(o) => {
            assert_eq!(o.mesh, "scenes/cornell.toml");
            assert!(!o.json);
            assert_eq!(
                (o.threads, o.width, o.height, o.runs),
                (None, None, None, 5)
            );
            assert_eq!(o.dump_rays, None);
            assert_eq!((o.baseline, o.max_regression), (None, 10.0));
        }
        c => panic!("{c:?}"),
    }
    match parse(&args(
        "bench --json m.obj --threads=2 --width 640 --height=480 --runs 3 --dump-rays out/r",
    ))
    .unwrap()
    {
        Command::Bench(o) => {
            assert_eq!(o.mesh, "m.obj");
            assert!(o.json);
            assert_eq!(
                (o.threads, o.width, o.height, o.runs),
                (Some(2), Some(640), Some(480), 3)
            );
            assert_eq!(o.dump_rays, Some(PathBuf::from("out/r")));
            assert_eq!((o.baseline, o.max_regression), (None, 10.0));
        }
        c => panic!("{c:?}"),
    }
    match parse(&args(
        "trace --rays r.npy m.obj --occluded --out=h.npz --threads 1",
    ))
    .unwrap()
    {
        Command::Trace(o) => {
            assert_eq!(o.mesh, "m.obj");
            assert_eq!(o.rays, PathBuf::from("r.npy"));
            assert_eq!(o.out, PathBuf::from("h.npz"));
            assert!(o.occluded);
            assert_eq!(o.threads, Some(1));
        }
        c => panic!("{c:?}"),
    }
    match parse(&args("trace m --rays r --out o")).unwrap() {
        Command::Trace(o) => assert!(!o.occluded && o.threads.is_none()),
        c => panic!("{c:?}"),
    }
    assert!(matches!(
        parse(&args("help bench")),
        Ok(Command::Help(Some("bench")))
    ));
    assert!(matches!(parse(&args("version")), Ok(Command::Version)));
}

#[test]
fn short_flags_o_and_q() {
    let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    match parse(&args("render cornell -o x.exr -q")).unwrap() {
        Command::Render(o) => {
            assert_eq!(o.out, PathBuf::from("x.exr"));
            assert!(o.quiet);
        }
        c => panic!("{c:?}"),
    }
    match parse(&args("render cornell")).unwrap() {
        Command::Render(o) => {
            assert_eq!(o.out, PathBuf::from("render.png"));
            assert!(!o.quiet);
        }
        c => panic!("{c:?}"),
    }
    match parse(&args("trace m --rays r -o h.npz")).unwrap() {
        Command::Trace(o) => assert_eq!(o.out, PathBuf::from("h.npz")),
        c => panic!("{c:?}"),
    }
    // -o and --out are one flag.
    assert_usage_error(
        &["render", "cornell", "-o", "a.png", "--out", "b.png"],
        "render: --out given twice",
        "luch render SCENE",
    );
    // -q is render's only; bench has neither.
    assert_usage_error(
        &["bench", "m", "-q"],
        "bench: unknown flag '-q'",
        "luch bench MESH",
    );
}

#[test]
fn mistyped_commands_and_flags_get_a_suggestion() {
    assert_usage_error(
        &["rendr", "cornell"],
        "unknown command 'rendr' (did you mean 'render'?)",
        "luch <command>",
    );
    assert_usage_error(
        &["bench", "m", "--jsn"],
        "bench: unknown flag '--jsn' (did you mean '--json'?)",
        "luch bench MESH",
    );
    assert_usage_error(
        &["render", "cornell", "--max-dept", "3"],
        "render: unknown flag '--max-dept' (did you mean '--max-depth'?)",
        "luch render SCENE",
    );
    assert_usage_error(
        &["converge", "cornell", "--referense", "r.exr"],
        "converge: unknown flag '--referense' (did you mean '--reference'?)",
        "luch converge SCENE",
    );
}

/// A tiny render whose `--stats` JSON (parsed with serde_json) reports the thread count.
fn render_threads(env: Option<&str>, flag: Option<&str>, name: &str) -> (Output, PathBuf) {
    let d = scratch(name);
    let (img, stats) = (d.join("i.png"), d.join("s.json"));
    let mut p = Proc::new(env!("CARGO_BIN_EXE_luch"));
    p.args([
        "render", "cornell", "--width", "16", "--height", "8", "--spp", "1", "-q",
    ])
    .args([
        "-o",
        img.to_str().unwrap(),
        "--stats",
        stats.to_str().unwrap(),
    ])
    .env_remove("LUCH_THREADS");
    if let Some(v) = env {
        p.env("LUCH_THREADS", v);
    }
    if let Some(v) = flag {
        p.args(["--threads", v]);
    }
    (p.output().unwrap(), stats)
}

fn stats_threads(out: &Output, stats: &Path) -> u64 {
    assert!(out.status.success(), "{}", text(&out.stderr));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(stats).unwrap()).unwrap();
    j["threads"].as_u64().unwrap()
}

#[test]
fn luch_threads_is_the_default_of_threads_and_the_flag_wins() {
    let (o, s) = render_threads(Some("1"), None, "env1");
    assert_eq!(stats_threads(&o, &s), 1);
    let (o, s) = render_threads(Some("1"), Some("2"), "env1flag2");
    assert_eq!(stats_threads(&o, &s), 2);
    let (o, s) = render_threads(Some("2"), Some("1"), "env2flag1");
    assert_eq!(stats_threads(&o, &s), 1);
    // A bad environment value is a usage error naming the variable, unless the flag is given.
    let bad = luch_env("x", &["trace", "m", "--rays", "r", "--out", "o"]);
    assert_eq!(bad.status.code(), Some(2));
    assert_eq!(
        text(&bad.stderr).lines().next().unwrap(),
        "luch: trace: LUCH_THREADS (the default of --threads) expects an integer in 1..=1024, got 'x'"
    );
    let flag_wins = luch_env(
        "0",
        &[
            "trace",
            "no-such.obj",
            "--rays",
            "r",
            "--out",
            "o",
            "--threads",
            "1",
        ],
    );
    assert_eq!(
        flag_wins.status.code(),
        Some(1),
        "{}",
        text(&flag_wins.stderr)
    );
    // The help names the variable.
    let h = text(&luch(&["render", "--help"]).stdout);
    assert!(h.contains("[env: LUCH_THREADS"), "{h}");
}

fn luch_env(threads: &str, args: &[&str]) -> Output {
    Proc::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .env("LUCH_THREADS", threads)
        .output()
        .unwrap()
}

/// `--stats` and `bench --json` are JSON that serde_json reads back with the same figures,
/// including a zero wall time (its rates are `null`, not `inf`).
#[test]
fn stats_and_bench_json_parse() {
    use luch::commands::bench::{bench_json, BenchJson, Row};
    use luch::commands::render::stats_json;
    use luch::integrator::path::Rendered;
    use serde_json::{json, Value};
    let mut stats = luch::wavefront::wave::StageStats {
        samples: 12,
        rays_primary: 12,
        rays_secondary: 5,
        rays_shadow: 7,
        t_shade: 0.5,
        alive_per_bounce: vec![12, 5],
        ..Default::default()
    };
    stats.non_finite = 1;
    let mut r = Rendered {
        film: luch::film::Film::new(4, 3, 8),
        stats,
        wall_seconds: 0.0,
        threads: 2,
        cancelled: false,
    };
    r.film.spp = 1;
    let scene = "a \"quoted\" \\ scene";
    let j: Value = serde_json::from_str(&stats_json(&r, scene)).unwrap();
    assert_eq!(j["scene"], scene);
    assert_eq!(
        (j["width"].as_u64(), j["height"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(
        (j["spp"].as_u64(), j["threads"].as_u64()),
        (Some(1), Some(2))
    );
    assert_eq!(j["wall_seconds"].as_f64(), Some(0.0));
    assert_eq!(j["samples"].as_u64(), Some(12));
    assert!(j["samples_per_s"].is_null(), "12 samples / 0 s: {j}");
    assert_eq!(j["mrays_per_s"].as_f64(), Some(0.0));
    assert_eq!(
        j["rays"],
        json!({"primary": 12, "secondary": 5, "shadow": 7})
    );
    assert_eq!(
        j["stages"]["shade"],
        json!({"worker_seconds": 0.5, "rays": 17, "mrays_per_s": 17.0 / 0.5 / 1e6})
    );
    assert_eq!(j["stages"]["generate"]["mrays_per_s"].as_f64(), Some(0.0));
    let keys: Vec<&str> = j["stages"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    let mut want = [
        "generate",
        "intersect",
        "shade",
        "sort",
        "occlude",
        "extend",
        "accumulate",
    ];
    want.sort();
    assert_eq!(keys, want);
    assert_eq!(j["paths_alive_per_bounce"], json!([12, 5]));
    assert_eq!(j["non_finite_samples"].as_u64(), Some(1));
    r.wall_seconds = 2.0;
    let j: Value = serde_json::from_str(&stats_json(&r, scene)).unwrap();
    assert_eq!(j["samples_per_s"].as_f64(), Some(6.0));
    assert_eq!(j["mrays_per_s"].as_f64(), Some(24.0 / 2.0 / 1e6));

    let build = luch::accel::BuildStats {
        nodes: 3,
        bytes_per_triangle: 41.256,
        ..Default::default()
    };
    let rows = [
        Row {
            batch: "primary",
            variant: "single".into(),
            threads: 1,
            rays: 100,
            median: 1.234_56,
            min: 1.0,
            max: f64::INFINITY,
        },
        Row {
            batch: "shadow",
            variant: "a\"b".into(),
            threads: 2,
            rays: 7,
            median: f64::NAN,
            min: 0.0,
            max: 2.5,
        },
    ];
    let report = BenchJson {
        mesh: "m\\n.obj",
        source: "dir/m\\n.obj",
        kind: "mesh",
        triangles: 10,
        kept_triangles: 9,
        analytic_shapes: 0,
        isa: "avx2",
        lanes: 8,
        features: &["avx", "avx2"],
        commit: "v1-2-gabc",
        cpu: "Some \"CPU\"",
        cores: 2,
        threads: 2,
        width: 64,
        height: 32,
        runs: 5,
        batch_rays: [100, 0, 7],
        load_s: 0.123_456,
        stats: &build,
        rows: &rows,
    };
    let line = bench_json(&report);
    assert!(!line.contains('\n'), "one line: {line}");
    let j: Value = serde_json::from_str(&line).unwrap();
    assert_eq!(j["mesh"], "m\\n.obj");
    assert_eq!(j["source"], "dir/m\\n.obj");
    assert_eq!(j["features"], json!(["avx", "avx2"]));
    assert_eq!(j["commit"], "v1-2-gabc");
    assert_eq!(j["machine"], json!({"cpu": "Some \"CPU\"", "cores": 2}));
    assert_eq!(
        j["batches"],
        json!({"primary": 100, "diffuse": 0, "shadow": 7})
    );
    assert_eq!(j["load_s"].as_f64(), Some(0.1235));
    assert_eq!(j["build"]["nodes"].as_u64(), Some(3));
    assert_eq!(j["build"]["bytes_per_triangle"].as_f64(), Some(41.26));
    assert_eq!(
        j["results"][0],
        json!({"batch": "primary", "variant": "single", "threads": 1, "rays": 100,
               "mrays_median": 1.2346, "mrays_min": 1.0, "mrays_max": null})
    );
    assert_eq!(j["results"][1]["variant"], "a\"b");
    assert!(j["results"][1]["mrays_median"].is_null());
    assert_eq!(j["results"].as_array().unwrap().len(), 2);
}

/// The real `luch bench --json` on a small built-in mesh parses and holds the figures it ran.
#[test]
fn bench_json_output_parses() {
    let o = Proc::new(env!("CARGO_BIN_EXE_luch"))
        .args([
            "bench",
            "builtin:cube",
            "--json",
            "--width",
            "16",
            "--height",
            "8",
        ])
        .args(["--threads", "1"])
        .env("LUCH_BENCH_ONLY", "primary/single/1 shadow/auto/1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: serde_json::Value = serde_json::from_str(text(&o.stdout).trim()).unwrap();
    assert_eq!(j["mesh"], "builtin:cube");
    assert_eq!(
        (j["width"].as_u64(), j["height"].as_u64()),
        (Some(16), Some(8))
    );
    assert_eq!(j["lanes"].as_u64(), Some(luch::kernels::simd::LANES as u64));
    let res = j["results"].as_array().unwrap();
    let names: Vec<String> = res
        .iter()
        .map(|r| {
            format!(
                "{}/{}/{}",
                r["batch"].as_str().unwrap(),
                r["variant"].as_str().unwrap(),
                r["threads"]
            )
        })
        .collect();
    assert_eq!(names, ["primary/single/1", "shadow/auto/1"]);
    assert_eq!(res[0]["rays"].as_u64(), Some(16 * 8));
    for r in res {
        assert!(r["mrays_median"].as_f64().unwrap() > 0.0, "{r}");
    }
}

// ---------------------------------------------------------------------------------------------
// .npy

#[test]
fn npy_round_trip_is_bit_exact_for_every_element_type() {
    let mut rng = SplitMix(0x5EED_0001);
    // 100,003 random f32 bit patterns: NaN payloads, infinities, -0.0 and subnormals included.
    let n = 100_003;
    let f: Vec<f32> = (0..n).map(|_| f32::from_bits(rng.next() as u32)).collect();
    let mut buf = Vec::new();
    write_npy_f32(&mut buf, &[n], &f).unwrap();
    let a = read_npy(&buf).unwrap();
    assert_eq!((a.descr.as_str(), a.shape.as_slice()), ("<f4", &[n][..]));
    let back: Vec<f32> = a.to_vec().unwrap();
    assert!(f.iter().zip(&back).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a.to_vec::<u32>().is_none(), "dtype is checked");

    fn check<T: luch::io::NpyElement + PartialEq + std::fmt::Debug>(
        data: &[T],
        shape: &[usize],
        descr: &str,
    ) {
        let mut buf = Vec::new();
        write_npy(&mut buf, shape, data).unwrap();
        // numpy's alignment: the data starts on a 64-byte boundary after a '\n'.
        let hlen = u16::from_le_bytes([buf[8], buf[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(buf[9 + hlen], b'\n');
        let a = read_npy(&buf).unwrap();
        assert_eq!(a.descr, descr);
        assert_eq!(a.shape, shape);
        assert!(!a.fortran_order);
        assert_eq!(a.to_vec::<T>().unwrap(), data);
    }
    let u: Vec<u64> = (0..1000).map(|_| rng.next()).collect();
    check(
        &u.iter().map(|&x| x as u32).collect::<Vec<_>>(),
        &[10, 100],
        "<u4",
    );
    check(
        &u.iter().map(|&x| x as u8).collect::<Vec<_>>(),
        &[1000],
        "|u1",
    );
    check(
        &u.iter().map(|&x| x as i32).collect::<Vec<_>>(),
        &[2, 5, 100],
        "<i4",
    );
    check(
        &u.iter().map(|&x| x as i8).collect::<Vec<_>>(),
        &[1000, 1],
        "|i1",
    );
    check(
        &u.iter().map(|&x| x as u16).collect::<Vec<_>>(),
        &[1000],
        "<u2",
    );
    check(&u, &[1000], "<u8");
    check(
        &u.iter()
            .map(|&x| f64::from_bits(x))
            .map(|x| if x.is_nan() { 0.5 } else { x })
            .collect::<Vec<_>>(),
        &[500, 2],
        "<f8",
    );
    check::<f32>(&[], &[0, 8], "<f4");
    check::<f32>(&[], &[0], "<f4");
    check(&[42u32], &[], "<u4");
    check(&[1.5f32; 6], &[1, 2, 3], "<f4");
}

#[test]
fn npy_header_switches_to_version_2_when_needed() {
    // 40,000 dimensions of 1 print as "1, 1, ..." (> 65535 header bytes): needs version 2.0.
    let shape = vec![1usize; 40_000];
    let mut buf = Vec::new();
    write_npy_f32(&mut buf, &shape, &[7.0]).unwrap();
    assert_eq!(&buf[6..8], &[2, 0]);
    let hlen = u32::from_le_bytes(buf[8..12].try_into().unwrap()) as usize;
    assert!(hlen > 65535);
    assert_eq!((12 + hlen) % 64, 0);
    let a = read_npy(&buf).unwrap();
    assert_eq!(a.shape, shape);
    assert_eq!(a.to_vec::<f32>().unwrap(), vec![7.0]);
}

#[test]
fn npy_reads_hand_made_headers_of_each_version_and_byte_order() {
    let be: Vec<u8> = [1.0f32, -2.5, 3.25]
        .iter()
        .flat_map(|x| x.to_be_bytes())
        .collect();
    let le: Vec<u8> = [1.0f32, -2.5, 3.25]
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let cases = [
        npy_bytes(
            1,
            "{'descr': '>f4', 'fortran_order': False, 'shape': (3,), }",
            &be,
        ),
        npy_bytes(
            2,
            "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }",
            &le,
        ),
        npy_bytes(
            3,
            "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }",
            &le,
        ),
        // Double quotes, keys in another order, no trailing comma, Python 2 longs.
        npy_bytes(
            1,
            "{\"shape\": (3L,), \"fortran_order\": False, \"descr\": \">f4\"}",
            &be,
        ),
        npy_bytes(
            1,
            "{ 'descr' : '=f4' ,'fortran_order':False,'shape':( 3 , ) }",
            &if cfg!(target_endian = "big") {
                be.clone()
            } else {
                le.clone()
            },
        ),
    ];
    for (i, b) in cases.iter().enumerate() {
        let a = read_npy(b).unwrap_or_else(|e| panic!("case {i}: {e}"));
        assert_eq!(
            a.to_vec::<f32>().unwrap(),
            vec![1.0, -2.5, 3.25],
            "case {i}"
        );
        assert_eq!(
            a.dtype,
            Dtype {
                kind: Kind::Float,
                size: 4
            }
        );
    }
    // Other big-endian types are converted to native order too.
    let a = read_npy(&npy_bytes(
        1,
        "{'descr': '>u4', 'fortran_order': False, 'shape': (2,), }",
        &[0, 0, 1, 2, 0xde, 0xad, 0xbe, 0xef],
    ))
    .unwrap();
    assert_eq!(a.to_vec::<u32>().unwrap(), vec![0x0102, 0xdead_beef]);
    let a = read_npy(&npy_bytes(
        1,
        "{'descr': '>f8', 'fortran_order': True, 'shape': (1, 1), }",
        &0.1f64.to_be_bytes(),
    ))
    .unwrap();
    assert!(a.fortran_order);
    assert_eq!(a.to_vec::<f64>().unwrap(), vec![0.1]);
    let a = read_npy(&npy_bytes(
        1,
        "{'descr': '|b1', 'fortran_order': False, 'shape': (2,), }",
        &[1, 0],
    ))
    .unwrap();
    assert_eq!(
        (a.dtype.kind, a.data.as_slice()),
        (Kind::Bool, &[1u8, 0][..])
    );
}

#[test]
fn npy_refuses_malformed_and_unsupported_files_in_one_line() {
    let d4 = |dict: &str, data: &[u8]| npy_err(&npy_bytes(1, dict, data));
    let ok_dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }";
    let cases: Vec<(String, &str)> = vec![
        (npy_err(b"PK\x03\x04 not npy"), "not a NumPy .npy file (missing the \\x93NUMPY magic)"),
        (npy_err(b"\x93NUMPY"), "not a NumPy .npy file"),
        (
            npy_err(&{
                let mut b = npy_bytes(1, ok_dict, &[0; 8]);
                b[6] = 4;
                b
            }),
            "unsupported .npy format version 4.0",
        ),
        (npy_err(&npy_bytes(1, ok_dict, &[0; 8])[..40]), "header declares"),
        (npy_err(&npy_bytes(1, ok_dict, &[0; 7])), "truncated: <f4 shape (2,) needs 8 bytes of data, found 7"),
        (npy_err(&npy_bytes(1, ok_dict, &[0; 9])), "1 trailing bytes after the data of <f4 shape (2,)"),
        (d4("{'descr': '<f4', 'fortran_order': False}", &[]), "missing key 'shape'"),
        (d4("{'descr': '<f4', 'shape': (), }", &[0; 4]), "missing key 'fortran_order'"),
        (d4("{'descr': '<f4', 'fortran_order': False, 'shape': (), 'x': 1}", &[0; 4]), "unexpected key 'x'"),
        (d4("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (), }", &[0; 4]), "structured dtypes"),
        (d4("{'descr': '<c8', 'fortran_order': False, 'shape': (), }", &[0; 8]), "unsupported dtype '<c8'"),
        (d4("{'descr': '<U4', 'fortran_order': False, 'shape': (), }", &[0; 16]), "unsupported dtype '<U4'"),
        (d4("{'descr': '|f4', 'fortran_order': False, 'shape': (), }", &[0; 4]), "unsupported dtype '|f4'"),
        (d4("{'descr': '<f4', 'fortran_order': 0, 'shape': (), }", &[0; 4]), "'fortran_order' has an unexpected value 0"),
        (d4("{'descr': '<f4', 'fortran_order': False, 'shape': (-1,), }", &[]), "unexpected '-'"),
        (d4("{'descr': '<f4', 'fortran_order': False, 'shape': ('a',), }", &[]), "shape entry 'a' is not an integer"),
        (d4("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), } x", &[0; 8]), "unexpected text after the dict"),
        (d4("{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 4294967296), }", &[]), "is too large"),
        (d4("{'descr': '<f4' 'fortran_order': False}", &[]), "expected '}'"),
    ];
    for (got, want) in cases {
        assert!(got.contains(want), "got {got:?}, want {want:?}");
        assert!(!got.contains('\n'), "one line: {got:?}");
    }
}

#[test]
fn read_f32_matrix_accepts_rays_and_names_the_file_in_refusals() {
    let d = scratch("matrix");
    let mut rng = SplitMix(7);
    let rays: Vec<f32> = (0..8 * 1000)
        .map(|_| (rng.next() >> 40) as f32 / 1e3 - 8e3)
        .collect();
    let p = d.join("rays.npy");
    write_npy_file(&p, &[1000, 8], &rays).unwrap();
    assert_eq!(read_f32_matrix(&p, 8).unwrap(), (rays.clone(), 1000));
    // Big-endian float32 is accepted and converted.
    let be: Vec<u8> = rays[..16].iter().flat_map(|x| x.to_be_bytes()).collect();
    let pbe = d.join("be.npy");
    std::fs::write(
        &pbe,
        npy_bytes(
            1,
            "{'descr': '>f4', 'fortran_order': False, 'shape': (2, 8), }",
            &be,
        ),
    )
    .unwrap();
    assert_eq!(read_f32_matrix(&pbe, 8).unwrap(), (rays[..16].to_vec(), 2));
    let empty = d.join("empty.npy");
    write_npy_file::<f32>(&empty, &[0, 8], &[]).unwrap();
    assert_eq!(read_f32_matrix(&empty, 8).unwrap(), (vec![], 0));

    let err = |name: &str, bytes: Vec<u8>| {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        read_f32_matrix(&p, 8).unwrap_err().to_string()
    };
    let name = |n: &str| d.join(n).display().to_string();
    let f8: Vec<f64> = vec![0.0; 800];
    let mut b = Vec::new();
    write_npy(&mut b, &[100, 8], &f8).unwrap();
    assert_eq!(
        err("f8.npy", b),
        format!(
            "{}: expected float32 array of shape (N, 8), found <f8 shape (100, 8)",
            name("f8.npy")
        )
    );
    let mut b = Vec::new();
    write_npy(&mut b, &[100, 7], &[0f32; 700]).unwrap();
    assert_eq!(
        err("cols.npy", b),
        format!(
            "{}: expected float32 array of shape (N, 8), found <f4 shape (100, 7)",
            name("cols.npy")
        )
    );
    let mut b = Vec::new();
    write_npy(&mut b, &[800], &[0f32; 800]).unwrap();
    assert!(err("flat.npy", b).ends_with("found <f4 shape (800,)"));
    let mut b = Vec::new();
    write_npy(&mut b, &[800], &[0u32; 800]).unwrap();
    assert!(err("u4.npy", b).ends_with("found <u4 shape (800,)"));
    assert_eq!(
        err(
            "fortran.npy",
            npy_bytes(
                1,
                "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 8), }",
                &[0; 64]
            )
        ),
        format!(
            "{}: expected float32 array of shape (N, 8), found <f4 shape (2, 8) in Fortran order",
            name("fortran.npy")
        )
    );
    let mut b = Vec::new();
    write_npy(&mut b, &[100, 8], &[0f32; 800]).unwrap();
    b.truncate(b.len() - 4);
    assert_eq!(
        err("cut.npy", b),
        format!(
            "{}: truncated: <f4 shape (100, 8) needs 3200 bytes of data, found 3196",
            name("cut.npy")
        )
    );
    let missing = read_f32_matrix(&d.join("nope.npy"), 8).unwrap_err();
    assert!(matches!(missing.kind, NpyErrorKind::Io(_)));
    assert!(missing
        .to_string()
        .starts_with(&format!("{}: cannot read: ", name("nope.npy"))));
    // The crate-wide error carries the same line.
    let e: luch::Error = missing.clone().into();
    assert_eq!(e.to_string(), missing.to_string());
}

#[test]
fn writers_refuse_a_shape_that_does_not_match_the_data() {
    let mut b = Vec::new();
    let e = write_npy_f32(&mut b, &[3, 8], &[0.0; 23]).unwrap_err();
    assert_eq!(e.to_string(), "shape (3, 8) does not hold 23 elements");
    assert!(b.is_empty(), "nothing written");
    let mut w = NpzWriter::new();
    let e = w.add_u32("prim", &[4], &[1, 2, 3]).unwrap_err();
    assert_eq!(e.to_string(), "prim: shape (4,) does not hold 3 elements");
}

// ---------------------------------------------------------------------------------------------
// .npz

#[test]
fn npz_round_trip_and_determinism() {
    let d = scratch("npz");
    let mut rng = SplitMix(11);
    let n = 100_000;
    let t: Vec<f32> = (0..n).map(|_| f32::from_bits(rng.next() as u32)).collect();
    let prim: Vec<u32> = (0..n).map(|_| rng.next() as u32).collect();
    let hit: Vec<u8> = (0..n).map(|_| rng.next() as u8 & 1).collect();
    let verts: Vec<f64> = (0..30).map(|i| i as f64 * 0.25).collect();
    let write = |p: &Path| {
        let mut w = NpzWriter::new();
        w.add_f32("t", &[n], &t).unwrap();
        w.add_u32("prim.npy", &[n / 4, 4], &prim).unwrap();
        w.add_u8("occluded", &[n], &hit).unwrap();
        w.add("vertices", &[10, 3], &verts).unwrap();
        w.finish(p).unwrap();
    };
    let (p1, p2) = (d.join("a.npz"), d.join("b.npz"));
    write(&p1);
    write(&p2);
    let bytes = std::fs::read(&p1).unwrap();
    assert_eq!(
        bytes,
        std::fs::read(&p2).unwrap(),
        "same arrays, same bytes"
    );
    assert_eq!(&bytes[..4], b"PK\x03\x04");

    let members = read_npz(&p1).unwrap();
    let names: Vec<&str> = members.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["t", "prim", "occluded", "vertices"]);
    let back_t: Vec<f32> = members[0].1.to_vec().unwrap();
    assert!(t
        .iter()
        .zip(&back_t)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(members[1].1.shape, [n / 4, 4]);
    assert_eq!(members[1].1.to_vec::<u32>().unwrap(), prim);
    assert_eq!(members[2].1.to_vec::<u8>().unwrap(), hit);
    assert_eq!(members[3].1.to_vec::<f64>().unwrap(), verts);

    // An archive with no members is a valid (empty) ZIP.
    let empty = d.join("empty.npz");
    NpzWriter::new().finish(&empty).unwrap();
    assert_eq!(std::fs::read(&empty).unwrap().len(), 22);
    assert!(read_npz(&empty).unwrap().is_empty());

    // Python's zipfile (no numpy needed) checks our ZIP structure and CRCs.
    let py = format!(
        "import zipfile; z = zipfile.ZipFile({:?}); assert z.testzip() is None; \
         print(' '.join(z.namelist()), all(i.compress_type == 0 for i in z.infolist()))",
        p1.display().to_string()
    );
    match Proc::new("python3").args(["-c", &py]).output() {
        Ok(o) if o.status.success() => {
            assert_eq!(
                text(&o.stdout).trim(),
                "t.npy prim.npy occluded.npy vertices.npy True"
            )
        }
        Ok(o) => panic!("python zipfile rejects our npz: {}", text(&o.stderr)),
        Err(_) => eprintln!("SKIPPED: zipfile check (no python3)"),
    }
}

#[test]
fn npz_names_are_checked() {
    let mut w = NpzWriter::new();
    w.add_f32("t", &[1], &[1.0]).unwrap();
    for (name, why) in [
        ("t", "is added twice"),
        ("t.npy", "is added twice"),
        ("", "is empty"),
        ("a/b", "contains '/'"),
    ] {
        let e = w.add_f32(name, &[1], &[1.0]).unwrap_err().to_string();
        assert!(e.contains(why), "{name:?}: {e}");
    }
}

#[test]
fn npz_reader_refuses_deflate_corruption_and_truncation() {
    let d = scratch("npzbad");
    let p = d.join("h.npz");
    let mut w = NpzWriter::new();
    w.add_f32("t", &[4], &[1.0, 2.0, 3.0, 4.0]).unwrap();
    w.finish(&p).unwrap();
    let good = std::fs::read(&p).unwrap();
    // The central directory starts where the end record says.
    let cd = u32::from_le_bytes(good[good.len() - 6..good.len() - 2].try_into().unwrap()) as usize;
    assert_eq!(&good[cd..cd + 4], b"PK\x01\x02");

    let mut deflated = good.clone();
    deflated[cd + 10] = 8;
    let e = read_npz_bytes(&deflated).unwrap_err().to_string();
    assert_eq!(
        e,
        "t.npy: member is deflate-compressed (np.savez_compressed); luch reads only stored \
         members: write it with np.savez"
    );
    let mut corrupt = good.clone();
    corrupt[30 + 5 + 128] ^= 1; // a data byte after the local header and the 128-byte npy header
    let e = read_npz_bytes(&corrupt).unwrap_err().to_string();
    assert_eq!(
        e,
        "t.npy: not a valid npz/ZIP archive: CRC-32 mismatch (corrupt member)"
    );
    let e = read_npz_bytes(&good[..good.len() - 1])
        .unwrap_err()
        .to_string();
    assert!(e.contains("no end-of-central-directory record"), "{e}");
    std::fs::write(d.join("cut.npz"), &good[..good.len() - 1]).unwrap();
    let e = read_npz(&d.join("cut.npz")).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: not a valid npz", d.join("cut.npz").display())),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// numpy itself

#[test]
fn numpy_reads_our_files_and_we_read_numpys() {
    let Some(py) = numpy_python() else { return };
    let d = scratch("numpy");
    let n = 1000usize;
    let t: Vec<f32> = (0..n).map(|i| i as f32 * 0.5 - 3.0).collect();
    let prim: Vec<u32> = (0..n as u32)
        .map(|i| i.wrapping_mul(2_654_435_761))
        .collect();
    let occ: Vec<u8> = (0..n).map(|i| (i % 3 == 0) as u8).collect();
    let npz = d.join("ours.npz");
    let mut w = NpzWriter::new();
    w.add_f32("t", &[n], &t).unwrap();
    w.add_u32("prim", &[n / 8, 8], &prim).unwrap();
    w.add_u8("occluded", &[n], &occ).unwrap();
    w.finish(&npz).unwrap();
    let npy = d.join("ours.npy");
    write_npy_file(&npy, &[n / 8, 8], &t).unwrap();
    let script = format!(
        r#"
import numpy as np
z = np.load({npz:?})
assert sorted(z.files) == ['occluded', 'prim', 't'], z.files
i = np.arange({n})
assert z['t'].dtype == np.float32 and np.array_equal(z['t'], (i * 0.5 - 3.0).astype(np.float32))
assert z['prim'].dtype == np.uint32 and z['prim'].shape == ({n} // 8, 8)
assert np.array_equal(z['prim'].ravel(), (i.astype(np.uint64) * 2654435761 % 2**32).astype(np.uint32))
assert z['occluded'].dtype == np.uint8 and np.array_equal(z['occluded'], (i % 3 == 0).astype(np.uint8))
a = np.load({npy:?})
assert a.dtype == np.float32 and a.shape == ({n} // 8, 8) and np.array_equal(a.ravel(), z['t'])
print('ok')
"#,
        npz = npz.display().to_string(),
        npy = npy.display().to_string(),
    );
    assert_eq!(run_python(&py, &script).trim(), "ok");

    // numpy writes: savez (ZIP64 placeholders in local headers), big-endian and odd dtypes,
    // Fortran order, a plain .npy, and savez_compressed (refused).
    let script = format!(
        r#"
import numpy as np
v = np.arange(12, dtype=np.float32).reshape(4, 3) * np.float32(0.1)
np.savez({p:?}, vertices=v, triangles=np.arange(6, dtype=np.uint32).reshape(2, 3),
         be=(np.arange(5) - 2).astype('>i4'), f8=np.array([0.1, -1e300]), b=np.array([True, False]),
         fo=np.asfortranarray(np.arange(6, dtype=np.float32).reshape(2, 3)))
np.save({r:?}, np.arange(16, dtype='>f4').reshape(2, 8))
np.savez_compressed({c:?}, t=np.zeros(3, dtype=np.float32))
"#,
        p = d.join("np.npz").display().to_string(),
        r = d.join("np_rays.npy").display().to_string(),
        c = d.join("np_comp.npz").display().to_string(),
    );
    run_python(&py, &script);
    let m = read_npz(&d.join("np.npz")).unwrap();
    let get = |name: &str| &m.iter().find(|(n, _)| n == name).unwrap().1;
    let v: Vec<f32> = get("vertices").to_vec().unwrap();
    assert_eq!(get("vertices").shape, [4, 3]);
    assert_eq!(v, (0..12).map(|i| i as f32 * 0.1f32).collect::<Vec<_>>());
    assert_eq!(
        get("triangles").to_vec::<u32>().unwrap(),
        [0, 1, 2, 3, 4, 5]
    );
    assert_eq!(get("be").descr, ">i4");
    assert_eq!(get("be").to_vec::<i32>().unwrap(), [-2, -1, 0, 1, 2]);
    assert_eq!(get("f8").to_vec::<f64>().unwrap(), [0.1, -1e300]);
    assert_eq!(
        (get("b").dtype.kind, get("b").data.as_slice()),
        (Kind::Bool, &[1u8, 0][..])
    );
    assert!(get("fo").fortran_order);
    assert_eq!(
        get("fo").to_vec::<f32>().unwrap(),
        [0.0, 3.0, 1.0, 4.0, 2.0, 5.0]
    );
    let (rays, rows) = read_f32_matrix(&d.join("np_rays.npy"), 8).unwrap();
    assert_eq!((rays, rows), ((0..16).map(|i| i as f32).collect(), 2));
    let e = read_npz(&d.join("np_comp.npz")).unwrap_err().to_string();
    assert!(e.ends_with("np_comp.npz[t.npy]: member is deflate-compressed (np.savez_compressed); luch reads only stored members: write it with np.savez"), "{e}");
}

/// The command line overrides the file's settings, flag by flag, and nothing else: what a flag
/// does not name keeps the file's value, and the scene itself is not touched (settings are a
/// separate value).
#[test]
fn render_flags_override_the_files_settings_and_only_those() {
    let args = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    let (scene, file_settings) = luch::load_scene("scenes/kensler-aek.toml").unwrap();
    let before = format!("{scene:?}");
    let Command::Render(o) = parse(&args(
        "render scenes/kensler-aek.toml --spp 3 --width 40 --seed 9 --threads 1 --max-depth 2",
    ))
    .unwrap() else {
        panic!("not a render command")
    };
    let mut s = file_settings.clone();
    o.apply(&mut s);
    assert_eq!((s.spp, s.width, s.seed), (3, 40, 9));
    assert_eq!((s.threads, s.max_depth), (Some(1), Some(2)));
    // --width alone: the height keeps the file's aspect (issue 19 item 17), rounded.
    let (fw, fh) = (file_settings.width, file_settings.height);
    assert_eq!(s.height, (40 * fh + fw / 2) / fw);
    // Not named on the command line: the file's.
    assert_eq!(
        (s.integrator, s.sampler, s.filter),
        (
            file_settings.integrator,
            file_settings.sampler,
            file_settings.filter
        )
    );
    assert_eq!(
        (s.ambient, s.min_weight),
        (file_settings.ambient, file_settings.min_weight)
    );
    // The file really is a Whitted scene, so the check above is not vacuous.
    assert_eq!(s.integrator, luch::scene::desc::IntegratorKind::Whitted);
    assert_eq!(format!("{scene:?}"), before);
}
