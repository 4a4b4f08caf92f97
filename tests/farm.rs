//! Render farms (issue 20): sample-range shards written as partial films (`.lpart`) and
//! `luch merge` give exactly the image of one process — byte-identical EXR files — in any
//! order and grouping, for the path tracer (Cornell box, glass) and Whitted; and every bad
//! set of parts is refused with the file named.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn luch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

fn ok(args: &[&str]) {
    let o = luch(args);
    assert!(
        o.status.success(),
        "luch {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The stderr of a run that must fail with exit status 1.
fn fails(args: &[&str]) -> String {
    let o = luch(args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "luch {args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn scene(name: &str) -> String {
    format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn p(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}

fn bytes(path: &str) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

/// An image's bytes with its render time blanked ([`luch::film::untimed`]): the render time
/// is the one thing a merged image and a one-process render may differ in.
fn untimed(path: &str) -> Vec<u8> {
    let b = bytes(path);
    let u = luch::film::untimed(&b);
    assert!(u != b, "{path}: no render time to blank");
    u
}

/// The EXR's `spp` attribute and its comment.
fn exr_spp(path: &str) -> (i32, String) {
    use exr::meta::attribute::AttributeValue;
    let m = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let h = &m.headers[0];
    // Written as an image attribute; the reader files unknown attributes under the layer.
    let key = exr::meta::attribute::Text::from("spp");
    let spp = match (h.shared_attributes.other.get(&key)).or(h.own_attributes.other.get(&key)) {
        Some(AttributeValue::I32(n)) => *n,
        other => panic!("{path}: spp attribute {other:?}"),
    };
    let comment = h
        .own_attributes
        .comments
        .as_ref()
        .map(|t| t.to_string())
        .unwrap_or_default();
    (spp, comment)
}

/// Render `scene_args` whole and as `shards` shards of `spp`, merge the shards in a shuffled
/// order and as a tree of two merges: all three EXR files must be the same bytes.
fn shards_merge_to_the_one_process_image(scene_args: &[&str], spp: u32, shards: u32) {
    let d = tmp();
    let dir = d.path();
    let spp_s = spp.to_string();
    let whole = p(dir, "whole.exr");
    let mut args = scene_args.to_vec();
    args.extend(["--spp", &spp_s, "--out", &whole, "-q"]);
    ok(&args);
    let parts: Vec<String> = (0..shards)
        .map(|i| {
            let part = p(dir, &format!("part{i}.lpart"));
            let shard = format!("{i}/{shards}");
            let mut args = scene_args.to_vec();
            args.extend(["--shard", &shard, "--spp", &spp_s, "--out", &part, "-q"]);
            ok(&args);
            part
        })
        .collect();
    // A shuffled order (reversed, then the first moved to the middle).
    let mut order: Vec<&str> = parts.iter().rev().map(String::as_str).collect();
    let first = order.remove(0);
    order.insert(order.len() / 2, first);
    let merged = p(dir, "merged.exr");
    let mut args = vec!["merge"];
    args.extend(order.iter().copied());
    args.extend(["--out", &merged, "-q"]);
    ok(&args);
    // A tree: the odd shards, the even shards, then the two merged parts.
    let (odd, even) = (p(dir, "odd.lpart"), p(dir, "even.lpart"));
    for (k, out) in [(1, &odd), (0, &even)] {
        let mut args = vec!["merge"];
        args.extend(parts.iter().skip(k).step_by(2).map(String::as_str));
        args.extend(["--out", out, "-q"]);
        ok(&args);
    }
    let tree = p(dir, "tree.exr");
    ok(&["merge", &odd, &even, "--out", &tree, "-q"]);
    let want = untimed(&whole);
    assert!(
        untimed(&merged) == want,
        "{scene_args:?}: merged shards differ from the one-process render"
    );
    assert!(
        untimed(&tree) == want,
        "{scene_args:?}: the tree of merges differs"
    );
    let (n, comment) = exr_spp(&merged);
    assert_eq!(n as u32, spp);
    assert!(
        comment.starts_with(&format!("{spp} spp (samples 0:{spp})")),
        "{comment}"
    );
}

#[test]
fn cornell_64_spp_is_four_shards_of_16() {
    // The issue's own case, at the scene's full 512x512.
    shards_merge_to_the_one_process_image(&["render", &scene("cornell.toml")], 64, 4);
}

#[test]
fn glass_and_uneven_shards() {
    // 7 shards of 30 spp: shard sizes 4 and 5, no pass boundary in common with one process.
    shards_merge_to_the_one_process_image(
        &[
            "render",
            &scene("glass.toml"),
            "--width",
            "96",
            "--height",
            "72",
        ],
        30,
        7,
    );
}

#[test]
fn both_samplers_shard_and_merge_exactly() {
    // Issue 15: the Sobol sequence is keyed by the sample index, so shards that start off a
    // power of two (5 shards of 24 spp: 0:4, 4:9, 9:14, ...) still merge to the one-process
    // image; the thin-lens scene draws the lens pair too. Independent stays selectable.
    for sampler in ["sobol", "independent"] {
        shards_merge_to_the_one_process_image(
            &[
                "render",
                &scene("dof.toml"),
                "--width",
                "64",
                "--height",
                "48",
                "--sampler",
                sampler,
            ],
            24,
            5,
        );
    }
}

#[test]
fn whitted_shards() {
    shards_merge_to_the_one_process_image(
        &[
            "render",
            &scene("heckbert.toml"),
            "--width",
            "80",
            "--height",
            "60",
        ],
        12,
        3,
    );
}

#[test]
fn a_merged_part_takes_more_samples_later() {
    // Progressive farm rendering: merge 0..8 now, add 8..20 later.
    let d = tmp();
    let dir = d.path();
    let sc = scene("cornell.toml");
    let common = ["--width", "64", "--height", "64", "-q"];
    let run = |extra: &[&str]| {
        let mut a = vec!["render", sc.as_str()];
        a.extend(common);
        a.extend(extra);
        ok(&a);
    };
    let (a, b, c) = (p(dir, "a.lpart"), p(dir, "b.lpart"), p(dir, "c.lpart"));
    run(&["--samples", "0:3", "--out", &a]);
    run(&["--samples", "3:8", "--out", &b]);
    run(&["--samples", "8:20", "--out", &c]);
    let first = p(dir, "first.lpart");
    ok(&["merge", &a, &b, "--out", &first, "-q"]);
    let (later, whole) = (p(dir, "later.exr"), p(dir, "whole.exr"));
    ok(&["merge", &c, &first, "--out", &later, "-q"]);
    run(&["--spp", "20", "--out", &whole]);
    assert!(untimed(&later) == untimed(&whole));
    // The stats say what was merged.
    let stats = p(dir, "s.json");
    ok(&[
        "merge", &first, &c, "--out", &later, "--stats", &stats, "-q",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&bytes(&stats)).unwrap();
    assert_eq!(j["spp"], 20);
    assert_eq!(j["ranges"], serde_json::json!([[0, 20]]));
    assert_eq!(j["parts"], 2);
}

/// Parts for the refusal tests: shards 0..4 of 8 spp of a small Cornell box.
struct Parts {
    dir: tempfile::TempDir,
    parts: Vec<String>,
}

fn small_parts() -> Parts {
    let dir = tmp();
    let sc = scene("cornell.toml");
    let parts = (0..4)
        .map(|i| {
            let part = p(dir.path(), &format!("s{i}.lpart"));
            let shard = format!("{i}/4");
            ok(&[
                "render", &sc, "--width", "32", "--height", "24", "--spp", "8", "--shard", &shard,
                "--out", &part, "-q",
            ]);
            part
        })
        .collect();
    Parts { dir, parts }
}

impl Parts {
    fn out(&self) -> String {
        p(self.dir.path(), "out.exr")
    }
    fn file(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

#[test]
fn bad_sets_of_parts_are_refused_naming_the_file() {
    let s = small_parts();
    let [p0, p1, p2, p3] = [&s.parts[0], &s.parts[1], &s.parts[2], &s.parts[3]];
    let out = s.out();
    // A duplicate (the same file twice, or a copy of it).
    let e = fails(&["merge", p0, p1, p1, p2, p3, "--out", &out]);
    assert!(e.contains("given twice"), "{e}");
    let copy = s.file("copy.lpart");
    std::fs::copy(p1, &copy).unwrap();
    let copy = copy.to_string_lossy().into_owned();
    let e = fails(&["merge", p0, p1, &copy, p2, p3, "--out", &out]);
    assert!(e.contains(&copy) && e.contains("duplicate"), "{e}");
    // Overlapping ranges: a merged part and one of its own parts.
    let m01 = p(s.dir.path(), "m01.lpart");
    ok(&["merge", p0, p1, "--out", &m01, "-q"]);
    let e = fails(&["merge", &m01, p1, p2, p3, "--out", &out]);
    assert!(e.contains("overlap") && e.contains(p1.as_str()), "{e}");
    // Gaps: a missing shard, against the total the shards know (8 spp).
    let e = fails(&["merge", p0, p1, p3, "--out", &out]);
    assert!(e.contains("samples 4:6 of 0:8"), "{e}");
    let e = fails(&["merge", p0, p1, p2, "--out", &out]);
    assert!(e.contains("samples 6:8 of 0:8"), "{e}");
    // --allow-gaps merges what is there and says its true spp.
    let stats = p(s.dir.path(), "gaps.json");
    let o = luch(&[
        "merge",
        p0,
        p1,
        p3,
        "--out",
        &out,
        "--allow-gaps",
        "--stats",
        &stats,
    ]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("holds 6 spp"), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&bytes(&stats)).unwrap();
    assert_eq!(
        (j["spp"].as_u64(), j["total_spp"].as_u64()),
        (Some(6), Some(8))
    );
    assert_eq!(j["gaps"], serde_json::json!([[4, 6]]));
    // The image says its true spp.
    let (n, comment) = exr_spp(&out);
    assert_eq!(n, 6);
    assert!(comment.starts_with("6 spp (samples 0:4, 6:8)"), "{comment}");
    // Another seed, another size, another scene.
    let sc = scene("cornell.toml");
    let other = |name: &str, extra: &[&str]| {
        let part = p(s.dir.path(), name);
        let mut a = vec!["render", sc.as_str(), "--spp", "8", "--shard", "3/4"];
        a.extend(extra);
        a.extend(["--out", &part, "-q"]);
        ok(&a);
        part
    };
    let seed = other(
        "seed.lpart",
        &["--width", "32", "--height", "24", "--seed", "9"],
    );
    let e = fails(&["merge", p0, p1, p2, &seed, "--out", &out]);
    assert!(
        e.contains(&seed) && e.contains("seed: 9") && e.contains("seed: 0"),
        "{e}"
    );
    // Parts drawn with another sampler are another image (the default is sobol).
    let seq = other(
        "sampler.lpart",
        &[
            "--width",
            "32",
            "--height",
            "24",
            "--sampler",
            "independent",
        ],
    );
    let e = fails(&["merge", p0, p1, p2, &seq, "--out", &out]);
    assert!(
        e.contains(&seq) && e.contains("sequence: Independent") && e.contains("sequence: Sobol"),
        "{e}"
    );
    let size = other("size.lpart", &["--width", "32", "--height", "32"]);
    let e = fails(&["merge", p0, p1, p2, &size, "--out", &out]);
    assert!(e.contains(&size) && e.contains("height: 32"), "{e}");
    let glass = p(s.dir.path(), "glass.lpart");
    ok(&[
        "render",
        &scene("glass.toml"),
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "8",
        "--shard",
        "3/4",
        "--out",
        &glass,
        "-q",
    ]);
    let e = fails(&["merge", p0, p1, p2, &glass, "--out", &out]);
    assert!(e.contains(&glass) && e.contains("scenes"), "{e}");
}

#[test]
fn damaged_parts_are_refused_naming_the_file() {
    let s = small_parts();
    let good = bytes(&s.parts[3]);
    let out = s.out();
    let check = |name: &str, data: &[u8], want: &str| {
        let f = s.file(name);
        std::fs::write(&f, data).unwrap();
        let f = f.to_string_lossy().into_owned();
        let e = fails(&["merge", &s.parts[0], &f, "--out", &out, "--allow-gaps"]);
        assert!(e.contains(&f) && e.contains(want), "{name}: {e}");
    };
    check("trunc.lpart", &good[..good.len() / 2], "truncated");
    check("empty.lpart", &[], "not a luch partial film");
    check(
        "image.lpart",
        &bytes(&s.parts[0])[..0],
        "not a luch partial film",
    );
    let mut flipped = good.clone();
    let at = flipped.len() - 100;
    flipped[at] ^= 1;
    check("flip.lpart", &flipped, "checksum");
    let mut version = good.clone();
    version[8] = 2;
    check("v2.lpart", &version, "format version 2");
    // A part whose header lies about its size (checksum recomputed: only the layout check
    // can catch it).
    let mut resized = good.clone();
    let text = String::from_utf8_lossy(&resized[16..]).into_owned();
    let at = 16
        + text
            .find("\"width\":32")
            .expect("the header holds the width");
    resized[at + 9] = b'1'; // 32 -> 31
    let n = resized.len() - 32;
    let digest = {
        use sha2::Digest;
        sha2::Sha256::digest(&resized[..n])
    };
    resized[n..].copy_from_slice(&digest);
    check("lies.lpart", &resized, "bytes of sums for a 31x24 image");
    // A PNG is not a part.
    let png = s.file("x.png");
    ok(&[
        "render",
        &scene("cornell.toml"),
        "--width",
        "8",
        "--height",
        "8",
        "--spp",
        "1",
        "--out",
        &png.to_string_lossy(),
        "-q",
    ]);
    let e = fails(&["merge", &s.parts[0], &png.to_string_lossy(), "--out", &out]);
    assert!(e.contains("not a luch partial film"), "{e}");
}

#[test]
fn shard_ranges_and_bad_flags() {
    let d = tmp();
    let part = p(d.path(), "x.lpart");
    let sc = scene("cornell.toml");
    let base = ["render", sc.as_str(), "--width", "8", "--height", "8", "-q"];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend(extra);
        a.extend(["--out", part.as_str()]);
        luch(&a)
    };
    // More shards than samples: shard 0 of 4 of 2 spp is empty.
    let o = with(&["--spp", "2", "--shard", "0/4"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds no samples"));
    for bad in [
        ["--shard", "4/4"],
        ["--shard", "1"],
        ["--samples", "5:5"],
        ["--samples", "x"],
    ] {
        let o = with(&bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
    }
    let o = with(&["--samples", "0:2", "--shard", "0/2"]);
    assert_eq!(o.status.code(), Some(2));
    // The shard's ranges tile 0..spp: 10 spp in 4 shards are 0:2, 2:5, 5:7, 7:10.
    let mut got = Vec::new();
    for i in 0..4 {
        let part = p(d.path(), &format!("r{i}.lpart"));
        let shard = format!("{i}/4");
        let mut a = base.to_vec();
        a.extend(["--spp", "10", "--shard", &shard, "--out", &part]);
        ok(&a);
        let stats = p(d.path(), "r.json");
        ok(&[
            "merge",
            &part,
            "--out",
            &p(d.path(), "r.lpart"),
            "--stats",
            &stats,
            "-q",
        ]);
        let j: serde_json::Value = serde_json::from_slice(&bytes(&stats)).unwrap();
        got.push(j["ranges"].clone());
    }
    assert_eq!(
        got,
        [
            serde_json::json!([[0, 2]]),
            serde_json::json!([[2, 5]]),
            serde_json::json!([[5, 7]]),
            serde_json::json!([[7, 10]])
        ]
    );
}

#[test]
fn a_time_limited_shard_writes_the_samples_it_did() {
    // A shard stopped by --time-limit writes a valid part of the samples it finished; the rest
    // of its range, rendered as another shard, completes it exactly.
    let d = tmp();
    let sc = scene("cornell.toml");
    let part = p(d.path(), "cut.lpart");
    ok(&[
        "render",
        &sc,
        "--width",
        "48",
        "--height",
        "48",
        "--samples",
        "0:100000",
        "--time-limit",
        "0.5",
        "--out",
        &part,
        "-q",
    ]);
    let stats = p(d.path(), "cut.json");
    ok(&[
        "merge",
        &part,
        "--out",
        &p(d.path(), "cut2.lpart"),
        "--stats",
        &stats,
        "-q",
    ]);
    let j: serde_json::Value = serde_json::from_slice(&bytes(&stats)).unwrap();
    let end = j["ranges"][0][1].as_u64().unwrap();
    assert_eq!(j["ranges"][0][0], 0);
    assert!(end > 0 && end < 100_000, "{j}");
    let rest = p(d.path(), "rest.lpart");
    let range = format!("{end}:{}", end + 3);
    ok(&[
        "render",
        &sc,
        "--width",
        "48",
        "--height",
        "48",
        "--samples",
        &range,
        "--out",
        &rest,
        "-q",
    ]);
    let (merged, whole) = (p(d.path(), "m.exr"), p(d.path(), "w.exr"));
    ok(&["merge", &rest, &part, "--out", &merged, "-q"]);
    let spp = (end + 3).to_string();
    ok(&[
        "render", &sc, "--width", "48", "--height", "48", "--spp", &spp, "--out", &whole, "-q",
    ]);
    assert!(untimed(&merged) == untimed(&whole));
}
