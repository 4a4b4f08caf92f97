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

/// `--resume` (the long-running mode's checkpoints): a target continues from the totals in its
/// `progress.txt` with the budget left, reports the sum over its pieces, and once done reports
/// the same row again without fuzzing more. Drives the example binary `cargo test` builds
/// beside the test binaries (target/…/examples/fuzz); skipped with a message where it is not.
#[test]
fn resume_adds_up_pieces() {
    let exe = std::env::current_exe()
        .ok()
        .and_then(|p| Some(p.parent()?.parent()?.join("examples").join("fuzz")))
        .filter(|p| p.is_file());
    let Some(exe) = exe else {
        eprintln!("skipping resume_adds_up_pieces: the fuzz example binary is not built here");
        return;
    };
    // `cargo test --test fuzz` alone does not rebuild examples: an older binary is not this one.
    let help = std::process::Command::new(&exe)
        .arg("--help")
        .output()
        .unwrap();
    if !String::from_utf8_lossy(&help.stdout).contains("--resume") {
        eprintln!(
            "skipping resume_adds_up_pieces: {} predates --resume (cargo test --workspace \
             rebuilds it)",
            exe.display()
        );
        return;
    }
    let out = std::env::temp_dir().join(format!("luch-fuzz-resume-{}", std::process::id()));
    let dir = out.join("mtl");
    std::fs::create_dir_all(&dir).unwrap();
    // An earlier piece: 1000 cases over 1 s of a 3-s budget, not done.
    std::fs::write(
        dir.join("progress.txt"),
        "pieces 1\ncases 1000\naccepted 10\nrefused 990\nfailures 0\nseconds 1.0\ndone false\n",
    )
    .unwrap();
    let run = || {
        let o = std::process::Command::new(&exe)
            .args(["--minutes", "0.05", "--target", "mtl", "--resume", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
        let text = String::from_utf8(o.stdout).unwrap();
        let row = text.lines().last().unwrap().to_string();
        let cells: Vec<String> = row.split('|').map(|c| c.trim().to_string()).collect();
        (row, cells)
    };
    let (row, cells) = run();
    assert_eq!(cells[1], "mtl", "{row}");
    let cases: u64 = cells[2].parse().unwrap();
    assert!(cases > 1000, "the second piece added cases: {row}");
    let seconds: f64 = cells[7].split_whitespace().next().unwrap().parse().unwrap();
    assert!(
        (3.0..10.0).contains(&seconds),
        "the budget counts both pieces: {row}"
    );
    assert!(cells[7].ends_with("(2 pieces)"), "{row}");
    assert_eq!(cells[8], "0", "{row}");
    let saved = std::fs::read_to_string(dir.join("progress.txt")).unwrap();
    assert!(
        saved.contains("done true") && saved.contains("pieces 2"),
        "{saved}"
    );
    // Done: the same totals again, no further cases.
    let (row2, cells2) = run();
    assert_eq!(cells2[2], cells[2], "{row2}");
    assert!(cells2[7].ends_with("(2 pieces)"), "{row2}");
    let _ = std::fs::remove_dir_all(&out);
}
