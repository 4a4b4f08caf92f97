//! The fuzz harness's bounded run (issue 19): every parser target of examples/fuzz fed a
//! fixed, seeded sequence of mutated inputs. No case may panic or give an error that does not
//! name its input; each target must both accept and refuse some inputs (so the mutations
//! reach past the first check, and the seeds are valid). `LUCH_FUZZ_CASES` sets the count per
//! target; the long-running mode is `cargo run --release --example fuzz -- --minutes N`.

#[allow(dead_code)]
#[path = "../examples/fuzz/harness.rs"]
mod harness;

fn cases() -> u64 {
    std::env::var("LUCH_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

fn run(name: &str) {
    let targets = harness::targets();
    let target = targets.iter().find(|t| t.name == name).unwrap();
    let scratch = std::env::temp_dir().join(format!("luch-fuzz-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    // Every seed is valid as it stands.
    for (i, seed) in (target.seeds)(std::path::Path::new(env!("CARGO_MANIFEST_DIR")))
        .iter()
        .enumerate()
    {
        assert_eq!(
            (target.run)(seed, &scratch),
            harness::Outcome::Accepted,
            "{name}: seed {i} is refused"
        );
    }
    let mut r = harness::Runner::new(target, 0x5EED, &scratch);
    for _ in 0..cases() {
        r.step(&mut |_, _| {});
    }
    let _ = std::fs::remove_dir_all(&scratch);
    let t = &r.tally;
    if let Some(f) = t.failures.first() {
        panic!(
            "{name}: {} failures; first at case {}: {}\ninput: {:?}",
            t.failures.len(),
            f.case,
            f.what,
            String::from_utf8_lossy(&f.input)
        );
    }
    assert!(
        t.accepted > 0 && t.refused > 0,
        "{name}: {} accepted, {} refused of {} cases",
        t.accepted,
        t.refused,
        t.cases
    );
}

#[test]
fn toml() {
    run("toml");
}
#[test]
fn obj() {
    run("obj");
}
#[test]
fn mtl() {
    run("mtl");
}
#[test]
fn ply() {
    run("ply");
}
#[test]
fn npy() {
    run("npy");
}
#[test]
fn npz() {
    run("npz");
}
#[test]
fn serialized() {
    run("serialized");
}
#[test]
fn reference() {
    run("reference");
}
#[test]
fn lpart() {
    run("lpart");
}
#[test]
fn xml() {
    run("xml");
}
#[test]
fn gltf() {
    run("gltf");
}

/// Two runs of the same seed make the same cases (what makes `--cases N` a reproducer).
#[test]
fn runs_replay_exactly() {
    let targets = harness::targets();
    let t = targets.iter().find(|t| t.name == "obj").unwrap();
    let scratch = std::env::temp_dir();
    let inputs = |seed| {
        let mut r = harness::Runner::new(t, seed, &scratch);
        let mut v = Vec::new();
        for _ in 0..200 {
            r.step(&mut |_, input| v.push(input.to_vec()));
        }
        v
    };
    let a = inputs(7);
    assert_eq!(a, inputs(7));
    assert_ne!(a, inputs(8));
}
