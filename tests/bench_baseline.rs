//! `luch bench --baseline PREV.json [--max-regression PCT]` (issue 21 item 3): the comparison
//! (`luch::commands::baseline`) on exact inputs — a synthetic 20 % slowdown with run-to-run
//! spread is caught and named, a run against itself or against its own figures shifted by
//! that noise passes, incomparable runs are refused and bad files are clear errors — and the
//! command end to end, with baselines made from the run's own JSON scaled far beyond any noise
//! (so no assertion depends on this machine's speed or load).

use luch::commands::baseline::{compare, parse, Figure, RunSummary};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fig(key: &str, rays: usize, min: f64, median: f64, max: f64) -> Figure {
    let mut p = key.split('/');
    Figure {
        batch: p.next().unwrap().into(),
        variant: p.next().unwrap().into(),
        threads: p.next().unwrap().parse().unwrap(),
        rays,
        min,
        median,
        max,
    }
}

fn summary(figures: Vec<Figure>) -> RunSummary {
    RunSummary {
        mesh: "builtin:sphere".into(),
        triangles: 1_003_520,
        isa: "avx2".into(),
        lanes: 8,
        cpu: Some("AMD EPYC".into()),
        cores: Some(2),
        commit: Some("abc1234".into()),
        figures,
    }
}

/// A run's figures: medians m, each with a ±3 % min–max (a quiet 2-core run's size, see
/// docs/accel-sweep.md), scaled by `k`.
fn run_at(k: f64) -> RunSummary {
    let rows = [
        ("primary/auto/1", 1_048_576, 11.0),
        ("primary/auto/2", 1_048_576, 19.5),
        ("diffuse/single/1", 221_000, 4.4),
        ("shadow/auto/2", 150_000, 9.25),
    ];
    summary(
        rows.iter()
            .map(|&(key, rays, m)| fig(key, rays, k * m * 0.97, k * m, k * m * 1.03))
            .collect(),
    )
}

#[test]
fn a_synthetic_20_percent_slowdown_is_caught_and_named() {
    let now = run_at(1.0);
    // The baseline's figures are 1.25× this run's (this run is 20 % slower), same spread.
    let base = run_at(1.25);
    let c = compare(&base, &now, 10.0).unwrap();
    assert_eq!(c.figures.len(), 4);
    for f in &c.figures {
        assert!((f.ratio - 0.8).abs() < 1e-12, "{f:?}");
        // hi = 1.03 / (1.25 · 0.97) = 0.8495 < 0.9.
        assert!((f.hi - 1.03 / (1.25 * 0.97)).abs() < 1e-12, "{f:?}");
        assert!((f.lo - 0.97 / (1.25 * 1.03)).abs() < 1e-12, "{f:?}");
        assert!(f.regressed, "{f:?}");
    }
    let report = c.report(10.0);
    for key in [
        "primary/auto/1",
        "primary/auto/2",
        "diffuse/single/1",
        "shadow/auto/2",
    ] {
        let line = report.lines().find(|l| l.starts_with(key)).unwrap();
        assert!(line.ends_with("REGRESSED"), "{line}");
    }
    // Only the figure that slowed is named when the others held.
    let mut base = run_at(1.0);
    let f = &mut base.figures[2];
    (f.min, f.median, f.max) = (1.25 * f.min, 1.25 * f.median, 1.25 * f.max);
    let c = compare(&base, &now, 10.0).unwrap();
    let bad: Vec<&str> = c.regressed().iter().map(|f| f.key.as_str()).collect();
    assert_eq!(bad, ["diffuse/single/1"]);
    // At --max-regression 16 the same slowdown is within the threshold (0.8495 > 0.84).
    assert!(compare(&run_at(1.25), &now, 16.0)
        .unwrap()
        .regressed()
        .is_empty());
}

#[test]
fn a_run_against_itself_or_its_noise_passes() {
    let now = run_at(1.0);
    let c = compare(&now, &now, 10.0).unwrap();
    assert!(c.regressed().is_empty());
    for f in &c.figures {
        assert_eq!(f.ratio, 1.0);
        assert!(f.hi >= 1.0 && f.lo <= 1.0, "{f:?}");
    }
    assert!(c.only_in_baseline.is_empty() && c.only_in_run.is_empty());
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    // Even at --max-regression 0 a run never regresses against its own figures (hi ≥ 1).
    assert!(compare(&now, &now, 0.0).unwrap().regressed().is_empty());
    // Baselines at the same figures shifted by the runs' noise (±3 %) either way pass.
    for k in [0.97, 1.03] {
        let c = compare(&run_at(k), &now, 10.0).unwrap();
        assert!(c.regressed().is_empty(), "{k}: {:?}", c.regressed());
    }
}

#[test]
fn the_threshold_is_the_intervals_upper_end() {
    let base = summary(vec![fig("primary/single/1", 10, 8.0, 10.0, 12.5)]);
    let now = summary(vec![fig("primary/single/1", 10, 6.0, 7.0, 7.0)]);
    // hi = 7 / 8 = 0.875 exactly.
    assert!(compare(&base, &now, 12.4).unwrap().figures[0].regressed);
    assert!(!compare(&base, &now, 12.5).unwrap().figures[0].regressed);
    // A median 30 % down whose spread reaches 0.875 is not caught at 15 %: beyond the spread
    // is what counts.
    assert!(compare(&base, &now, 15.0).unwrap().regressed().is_empty());
}

#[test]
fn missing_figures_are_listed_and_do_not_count() {
    let base = summary(vec![
        fig("primary/auto/1", 10, 1.0, 1.0, 1.0),
        fig("diffuse/auto/1", 5, 1.0, 1.0, 1.0),
    ]);
    let now = summary(vec![
        fig("primary/auto/1", 10, 1.0, 1.0, 1.0),
        fig("shadow/auto/1", 4, 1.0, 1.0, 1.0),
    ]);
    let c = compare(&base, &now, 10.0).unwrap();
    assert_eq!(c.figures.len(), 1);
    assert_eq!(c.only_in_baseline, ["diffuse/auto/1"]);
    assert_eq!(c.only_in_run, ["shadow/auto/1"]);
    let r = c.report(10.0);
    assert!(
        r.contains("diffuse/auto/1") && r.contains("missing from this run"),
        "{r}"
    );
    assert!(
        r.contains("shadow/auto/1") && r.contains("missing from the baseline"),
        "{r}"
    );
}

#[test]
fn another_mesh_build_or_film_is_refused_another_machine_warned() {
    let now = run_at(1.0);
    let refused = |base: RunSummary, what: &str| {
        let e = compare(&base, &now, 10.0).unwrap_err().to_string();
        assert!(e.contains(what), "{e}");
    };
    let mut b = run_at(1.0);
    b.mesh = "spaceship.ply".into();
    refused(b, "another mesh (spaceship.ply, 1003520 triangles");
    let mut b = run_at(1.0);
    b.triangles += 1;
    refused(b, "another mesh");
    let mut b = run_at(1.0);
    (b.isa, b.lanes) = ("avx512".into(), 16);
    refused(
        b,
        "another SIMD build (avx512, 16 lanes; this run: avx2, 8 lanes)",
    );
    let mut b = run_at(1.0);
    for f in &mut b.figures {
        if f.batch == "primary" {
            f.rays = 512 * 512;
        }
    }
    refused(
        b,
        "another film (primary batch) (262144 rays; this run: 1048576 rays)",
    );
    // Another machine, or changed secondary rays: compared, with a warning.
    let mut b = run_at(1.0);
    b.cpu = Some("Intel Xeon".into());
    b.figures[2].rays += 1;
    let c = compare(&b, &now, 10.0).unwrap();
    assert_eq!(c.figures.len(), 4);
    assert_eq!(c.warnings.len(), 2, "{:?}", c.warnings);
    assert!(c
        .warnings
        .iter()
        .any(|w| w.contains("another machine (Intel Xeon")));
    assert!(c
        .warnings
        .iter()
        .any(|w| w.contains("the diffuse batch has 221000 rays")));
    // A baseline without machine fields (written before they existed) is another machine too.
    let mut b = run_at(1.0);
    (b.cpu, b.cores, b.commit) = (None, None, None);
    let c = compare(&b, &now, 10.0).unwrap();
    assert!(c.warnings[0].contains("unknown CPU"), "{:?}", c.warnings);
}

const GOOD: &str = r#"{"mesh": "builtin:cube", "triangles": 12, "isa": "avx2", "lanes": 8,
  "machine": {"cpu": "x", "cores": 2}, "commit": "v1",
  "results": [{"batch": "primary", "variant": "auto", "threads": 1, "rays": 64,
               "mrays_median": 2.0, "mrays_min": 1.5, "mrays_max": 2.5}]}"#;

#[test]
fn a_good_file_parses_and_bad_ones_name_file_and_field() {
    let s = parse("b.json", GOOD).unwrap();
    assert_eq!(
        (s.mesh.as_str(), s.triangles, s.lanes),
        ("builtin:cube", 12, 8)
    );
    assert_eq!(s.figures, [fig("primary/auto/1", 64, 1.5, 2.0, 2.5)]);
    assert_eq!(s.commit.as_deref(), Some("v1"));
    let bad = |text: String, want: &str| {
        let e = parse("b.json", &text).unwrap_err().to_string();
        assert!(e.starts_with("b.json: "), "{e}");
        assert!(e.contains(want), "{want}: {e}");
    };
    bad("".into(), "not a luch bench JSON file");
    bad("[1, 2]".into(), "'(top level)': expected an object");
    bad(
        GOOD.replace("\"results\"", "\"rows\""),
        "'results': expected a value",
    );
    bad(
        GOOD.replace("\"lanes\": 8", "\"lanes\": -8"),
        "'lanes': expected a non-negative integer",
    );
    bad(
        GOOD.replace("\"mesh\": \"builtin:cube\"", "\"mesh\": 3"),
        "'mesh': expected a string",
    );
    bad(
        GOOD.replace("\"mrays_min\": 1.5", "\"mrays_min\": \"fast\""),
        "'results[0].mrays_min': expected a positive number",
    );
    bad(
        GOOD.replace("\"mrays_max\": 2.5", "\"mrays_max\": null"),
        "'results[0].mrays_max'",
    );
    bad(
        GOOD.replace("\"mrays_median\": 2.0", "\"mrays_median\": 0"),
        "'results[0].mrays_median'",
    );
    bad(
        GOOD.replace("\"mrays_max\": 2.5", "\"mrays_max\": 1.7"),
        "'results[0]': expected mrays_min <= mrays_median <= mrays_max, got 1.5 2 1.7",
    );
    bad(
        GOOD.replace("\"threads\": 1, ", ""),
        "'results[0].threads': expected a value, but it is missing",
    );
    bad(
        GOOD.replace("\"cores\": 2", "\"cores\": \"two\""),
        "'machine.cores'",
    );
    let twice = GOOD.replace(
        "}]}",
        "}, {\"batch\": \"primary\", \"variant\": \"auto\", \"threads\": 1, \"rays\": 64, \
         \"mrays_median\": 2.0, \"mrays_min\": 1.5, \"mrays_max\": 2.5}]}",
    );
    bad(
        twice,
        "'results[1]': expected one row per figure, but primary/auto/1 is there twice",
    );
}

// ---------------------------------------------------------------------------------------------
// The command

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-bench-baseline-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Small and quick: the cube, a 32 × 32 film, three figures, one thread.
fn bench(extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(["bench", "builtin:cube", "--width", "32", "--height", "32"])
        .args(["--runs", "3", "--threads", "1"])
        .args(extra)
        .env(
            "LUCH_BENCH_ONLY",
            "primary/auto/1 diffuse/single/1 shadow/auto/1",
        )
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// This run's JSON with every figure's min, median and max set to `k` × its own max (or
/// min, for k < 1), written to `path`.
fn scaled(json: &Value, k: f64, path: &Path) {
    let mut j = json.clone();
    for r in j["results"].as_array_mut().unwrap() {
        let x = if k > 1.0 {
            r["mrays_max"].as_f64().unwrap()
        } else {
            r["mrays_min"].as_f64().unwrap()
        } * k;
        for f in ["mrays_min", "mrays_median", "mrays_max"] {
            r[f] = x.into();
        }
    }
    std::fs::write(path, j.to_string()).unwrap();
}

#[test]
fn the_json_records_machine_build_commit_and_batches() {
    let o = bench(&["--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (j["mesh"].as_str(), j["kind"].as_str()),
        (Some("builtin:cube"), Some("mesh"))
    );
    assert_eq!(j["triangles"].as_u64(), Some(12));
    assert_eq!(j["lanes"].as_u64(), Some(luch::kernels::simd::LANES as u64));
    assert_eq!(j["isa"].as_str(), Some(luch::kernels::simd::ISA));
    let feats: Vec<&str> = j["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(feats, luch::cpu::compiled_features());
    assert_eq!(j["commit"].as_str(), Some(luch::cpu::commit()));
    assert!(!j["machine"]["cpu"].as_str().unwrap().is_empty());
    assert_eq!(
        j["machine"]["cores"].as_u64(),
        Some(luch::cpu::cores() as u64)
    );
    assert_eq!(j["batches"]["primary"].as_u64(), Some(32 * 32));
    let res = j["results"].as_array().unwrap();
    assert_eq!(res.len(), 3);
    for r in res {
        let batch = r["batch"].as_str().unwrap();
        assert_eq!(r["rays"], j["batches"][batch], "{r}");
        let (lo, m, hi) = (
            r["mrays_min"].as_f64().unwrap(),
            r["mrays_median"].as_f64().unwrap(),
            r["mrays_max"].as_f64().unwrap(),
        );
        assert!(0.0 < lo && lo <= m && m <= hi, "{r}");
    }
}

#[test]
fn the_command_fails_on_a_slowdown_and_passes_a_speedup() {
    let d = scratch("cli");
    let o = bench(&["--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    // A baseline 1000× faster than this run's fastest repetition: every figure regressed,
    // whatever the load (it would take a rerun 900× faster to pass).
    let fast = d.join("fast.json");
    scaled(&j, 1000.0, &fast);
    let o = bench(&["--baseline", fast.to_str().unwrap()]);
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("3 of 3 figures fell more than 10 % below"),
        "{err}"
    );
    for key in ["primary/auto/1", "diffuse/single/1", "shadow/auto/1"] {
        let line = out
            .lines()
            .find(|l| l.starts_with(key) && l.contains("REGRESSED"));
        assert!(line.is_some(), "{key}: {out}");
        assert!(err.contains(key), "{err}");
    }
    // With --json the comparison goes to stderr and stdout stays one JSON document.
    let o = bench(&["--json", "--baseline", fast.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    serde_json::from_slice::<Value>(&o.stdout).unwrap();
    assert!(text(&o.stderr).contains("REGRESSED"));
    // A baseline 1000× slower than this run's slowest repetition: nothing regressed.
    let slow = d.join("slow.json");
    scaled(&j, 0.001, &slow);
    let o = bench(&[
        "--baseline",
        slow.to_str().unwrap(),
        "--max-regression",
        "5",
    ]);
    let out = text(&o.stdout);
    assert!(o.status.success(), "{out}\n{}", text(&o.stderr));
    assert!(
        out.contains("against ") && !out.contains("REGRESSED"),
        "{out}"
    );
    assert_eq!(
        out.lines().filter(|l| l.contains("/1 ")).count(),
        3,
        "{out}"
    );
}

#[test]
fn bad_baselines_are_clear_errors_before_any_work() {
    let d = scratch("bad");
    let fails = |args: &[&str], code: i32, want: &str| {
        let o = bench(args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        // Failed before tracing: no table was printed.
        assert!(!text(&o.stdout).contains("Mrays/s"), "{args:?}");
    };
    let missing = d.join("none.json");
    fails(
        &["--baseline", missing.to_str().unwrap()],
        1,
        &format!("{}: cannot read baseline", missing.display()),
    );
    let bad = d.join("bad.json");
    std::fs::write(
        &bad,
        GOOD.replace("\"mrays_min\": 1.5", "\"mrays_min\": true"),
    )
    .unwrap();
    fails(
        &["--baseline", bad.to_str().unwrap()],
        1,
        &format!("{}: baseline field 'results[0].mrays_min'", bad.display()),
    );
    let good = d.join("good.json");
    std::fs::write(&good, GOOD).unwrap();
    fails(
        &[
            "--baseline",
            good.to_str().unwrap(),
            "--max-regression",
            "100",
        ],
        1,
        "--max-regression expects a percentage in [0, 100), got 100",
    );
    fails(
        &["--max-regression", "5"],
        2,
        "--max-regression needs --baseline",
    );
}

#[test]
fn a_baseline_of_another_mesh_or_film_is_refused() {
    let d = scratch("other");
    let o = bench(&["--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut other = j.clone();
    other["mesh"] = "builtin:sphere".into();
    let p = d.join("other.json");
    std::fs::write(&p, other.to_string()).unwrap();
    let o = bench(&["--baseline", p.to_str().unwrap()]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("{}: the baseline is of another mesh (builtin:sphere, 12 triangles; this run: builtin:cube, 12 triangles)", p.display())),
        "{err}"
    );
    // The same mesh on a 16 × 16 film: other work.
    std::fs::write(d.join("same.json"), j.to_string()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(["bench", "builtin:cube", "--width", "16", "--height", "16"])
        .args(["--runs", "1", "--threads", "1", "--baseline"])
        .arg(d.join("same.json"))
        .env("LUCH_BENCH_ONLY", "primary/auto/1")
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("another film (primary batch) (1024 rays; this run: 256 rays)"),
        "{err}"
    );
}
