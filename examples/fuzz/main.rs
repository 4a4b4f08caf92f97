//! The fuzz harness's long-running mode (issue 19): every parser fed mutated inputs for a
//! time budget, each target in its own child process so an abort or a stack overflow is seen
//! (and its input kept) rather than ending the run.
//!
//! ```text
//! cargo run --release --example fuzz -- --minutes 60 [--target toml --target xml ...]
//!     [--jobs 2] [--seed 1] [--hang-seconds 20] [--out target/fuzz]
//! ```
//!
//! Prints a Markdown table (cases, accepted, refused, error classes, corpus size, failures per
//! target) and exits 1 if any target panicked, aborted, hung or gave an error that does not
//! name its input; each failing input is saved under `--out/TARGET/`. A run is deterministic
//! for its seed: `--cases N` replays the first N cases exactly.

#[allow(dead_code)]
mod harness;

use clap::Parser;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Parser, Debug, Clone)]
#[command(about = "Fuzz luch's parsers (long-running mode of the fuzz harness)")]
struct Args {
    /// Minutes per target (wall time of its child process).
    #[arg(long, default_value_t = 1.0)]
    minutes: f64,
    /// Count --minutes as the worker's CPU time (user + system, from /proc/self/stat) rather
    /// than wall time: on a shared machine, or with the worker paused by SIGSTOP, an hour of
    /// fuzzing is then an hour of the parser running.
    #[arg(long)]
    cpu_time: bool,
    /// Stop a target after this many cases (with --minutes, whichever comes first).
    #[arg(long)]
    cases: Option<u64>,
    /// Targets to run (default: all). Repeatable.
    #[arg(long = "target")]
    targets: Vec<String>,
    /// Targets run at once (child processes).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// The random seed (a run replays exactly for the same seed).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// A case taking longer than this is a hang.
    #[arg(long, default_value_t = 20.0)]
    hang_seconds: f64,
    /// Where failing inputs and scratch files go.
    #[arg(long, default_value = "target/fuzz")]
    out: PathBuf,
    /// Continue an earlier run of the same targets in the same --out directory: each target
    /// starts from its checkpoint (written every 30 s of fuzzing, `progress.txt` beside its
    /// inputs) with the budget it has left, on a fresh random stream (seed + pieces so far),
    /// and its row adds up every piece. A session that ends mid-hour loses at most 30 s.
    #[arg(long)]
    resume: bool,
    /// Internal: run one target in this process (the supervisor's child).
    #[arg(long, hide = true)]
    worker: Option<String>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Some(name) = args.worker.clone() {
        return worker(&args, &name);
    }
    let all: Vec<&'static str> = harness::targets().iter().map(|t| t.name).collect();
    let names: Vec<String> = if args.targets.is_empty() {
        all.iter().map(|s| s.to_string()).collect()
    } else {
        args.targets.clone()
    };
    for n in &names {
        if !all.contains(&n.as_str()) {
            eprintln!("fuzz: unknown target '{n}' (targets: {})", all.join(", "));
            return ExitCode::from(2);
        }
    }
    let exe = std::env::current_exe().expect("own executable path");
    let mut pending: Vec<String> = names.clone();
    pending.reverse();
    let mut running: Vec<(String, std::process::Child, Instant)> = Vec::new();
    let mut failed = false;
    println!(
        "| target | cases | accepted | refused | error classes | corpus | seconds | failures |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |");
    while !pending.is_empty() || !running.is_empty() {
        while running.len() < args.jobs.max(1) {
            let Some(name) = pending.pop() else { break };
            let mut cmd = Command::new(&exe);
            cmd.arg("--worker")
                .arg(&name)
                .arg("--minutes")
                .arg(args.minutes.to_string())
                .arg("--seed")
                .arg(args.seed.to_string())
                .arg("--hang-seconds")
                .arg(args.hang_seconds.to_string())
                .arg("--out")
                .arg(&args.out)
                .stdout(std::process::Stdio::piped());
            if args.cpu_time {
                cmd.arg("--cpu-time");
            }
            if args.resume {
                cmd.arg("--resume");
            }
            if let Some(c) = args.cases {
                cmd.arg("--cases").arg(c.to_string());
            }
            let child = cmd.spawn().expect("spawn a worker");
            running.push((name, child, Instant::now()));
        }
        std::thread::sleep(Duration::from_millis(200));
        let mut i = 0;
        while i < running.len() {
            match running[i].1.try_wait().expect("wait for a worker") {
                None => i += 1,
                Some(status) => {
                    let (name, child, start) = running.remove(i);
                    let out = child
                        .wait_with_output()
                        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
                        .unwrap_or_default();
                    let row = out.lines().last().unwrap_or("").to_string();
                    let ok = status.success();
                    failed |= !ok;
                    let row = if row.starts_with('|') {
                        row
                    } else {
                        // Died without its summary: an abort, a stack overflow, a kill.
                        use std::os::unix::process::ExitStatusExt;
                        let how = match status.signal() {
                            Some(s) => format!("killed by signal {s}"),
                            None => format!("exit {:?}", status.code()),
                        };
                        let kept = args.out.join(&name).join("current.bin");
                        format!(
                            "| {name} | ? | ? | ? | ? | ? | {:.0} | **{how}**; its input: {} |",
                            start.elapsed().as_secs_f64(),
                            kept.display()
                        )
                    };
                    println!("{row}");
                }
            }
        }
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Run one target until its budget ends; print its table row.
fn worker(args: &Args, name: &str) -> ExitCode {
    let targets = harness::targets();
    let target = targets
        .iter()
        .find(|t| t.name == name)
        .expect("the supervisor checked the name");
    let dir = args.out.join(name);
    let scratch = dir.join("scratch");
    std::fs::create_dir_all(&scratch).expect("create the output directory");
    // The input of the case in progress, rewritten before each case: what an abort leaves.
    let current_path = dir.join("current.bin");
    let mut current = std::fs::File::create(&current_path).expect("create current.bin");
    std::panic::set_hook(Box::new(|info| {
        eprintln!("fuzz: {info}");
    }));
    // Watchdog: a case running past the hang limit ends the process with status 3 (its
    // input is in current.bin). Time is the watchdog's own quarter-second ticks, not the
    // clock: a worker paused by SIGSTOP (a benchmark wanting a quiet machine) stops its
    // watchdog too, and resuming is not mistaken for a hang.
    let ticks = Arc::new(AtomicU64::new(0));
    let started = Arc::new(AtomicU64::new(0));
    let case_no = Arc::new(AtomicU64::new(0));
    {
        let (ticks, started, case_no) = (ticks.clone(), started.clone(), case_no.clone());
        let hang_seconds = args.hang_seconds;
        let limit = (hang_seconds * 4.0).ceil() as u64;
        let name = name.to_string();
        let current_path = current_path.clone();
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(250));
            let now = ticks.fetch_add(1, Ordering::Relaxed) + 1;
            if now.saturating_sub(started.load(Ordering::Relaxed)) > limit {
                println!(
                    "| {name} | {} | | | | | | **hang** (> {:.0} s); its input: {} |",
                    case_no.load(Ordering::Relaxed),
                    hang_seconds,
                    current_path.display()
                );
                std::process::exit(3);
            }
        });
    }
    // Earlier pieces of this target's run (--resume), from its checkpoint.
    let progress_path = dir.join("progress.txt");
    let before = if args.resume {
        Progress::read(&progress_path)
    } else {
        Progress::default()
    };
    if before.done {
        // Finished in an earlier piece: report it again, fuzz no more.
        println!("{}", before.row(name, 0, 0));
        return ExitCode::SUCCESS;
    }
    let mut runner = harness::Runner::new(target, args.seed + before.pieces, &scratch);
    let budget = Duration::from_secs_f64(args.minutes * 60.0);
    let max_cases = args.cases.unwrap_or(u64::MAX);
    let t0 = Instant::now();
    let cpu0 = cpu_seconds();
    let spent_here = || {
        if args.cpu_time {
            Duration::from_secs_f64((cpu_seconds() - cpu0).max(0.0))
        } else {
            t0.elapsed()
        }
    };
    let spent = || spent_here() + Duration::from_secs_f64(before.seconds);
    let checkpoint = |t: &harness::Tally, seconds: f64, done: bool| {
        before.then(t, seconds, done).write(&progress_path);
    };
    let mut saved_failures = 0;
    let mut last_checkpoint = 0.0;
    // Reading /proc costs about a case's time: look at the clock every 64 cases.
    let mut over = false;
    while !over && runner.tally.cases < max_cases {
        if runner.tally.cases.is_multiple_of(64) {
            let here = spent_here().as_secs_f64();
            over = spent() >= budget;
            if over {
                break;
            }
            // Failures are kept as soon as they are found, the counts every 30 s: what an
            // interrupted session leaves for --resume.
            let t = &runner.tally;
            while saved_failures < t.failures.len() {
                save(&dir, &t.failures[saved_failures]);
                saved_failures += 1;
            }
            if here - last_checkpoint >= 30.0 {
                checkpoint(t, here, false);
                last_checkpoint = here;
            }
        }
        runner.step(&mut |case, input| {
            let _ = current.seek(SeekFrom::Start(0));
            let _ = current.set_len(0);
            let _ = current.write_all(input);
            case_no.store(case, Ordering::Relaxed);
            started.store(ticks.load(Ordering::Relaxed), Ordering::Relaxed);
        });
    }
    started.store(u64::MAX / 2, Ordering::Relaxed);
    let t = &runner.tally;
    for f in &t.failures[saved_failures..] {
        save(&dir, f);
    }
    checkpoint(t, spent_here().as_secs_f64(), true);
    let failures = if t.failures.is_empty() {
        before.failures.to_string()
    } else {
        format!(
            "**{}** (first of this piece: case {}: {}; inputs in {})",
            before.failures + t.failures.len() as u64,
            t.failures[0].case,
            t.failures[0].what.lines().next().unwrap_or(""),
            dir.display()
        )
    };
    if before.pieces == 0 {
        println!(
            "| {name} | {} | {} | {} | {} | {} | {:.0} | {failures} |",
            t.cases,
            t.accepted,
            t.refused,
            t.classes,
            t.corpus,
            spent().as_secs_f64()
        );
    } else {
        let total = before.then(t, spent_here().as_secs_f64(), true);
        println!("{}", total.row(name, t.classes, t.corpus));
    }
    if t.failures.is_empty() && before.failures == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// This process's CPU time in seconds (utime + stime of /proc/self/stat, all threads), or 0
/// where /proc is missing. The kernel reports both in USER_HZ ticks, 100 per second on Linux.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which may hold spaces, so split after its ')').
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of stat(5); after ')' they are the 12th and 13th.
    (tick(11) + tick(12)) / 100.0
}

/// A target's totals over the pieces of a resumable run (`progress.txt`: one `key value` per
/// line, rewritten through a temporary file and a rename, so a kill never leaves half of it).
#[derive(Debug, Default)]
struct Progress {
    pieces: u64,
    cases: u64,
    accepted: u64,
    refused: u64,
    failures: u64,
    seconds: f64,
    done: bool,
}

impl Progress {
    /// These totals and one more piece: `t` after `seconds` of fuzzing.
    fn then(&self, t: &harness::Tally, seconds: f64, done: bool) -> Self {
        Progress {
            pieces: self.pieces + 1,
            cases: self.cases + t.cases,
            accepted: self.accepted + t.accepted,
            refused: self.refused + t.refused,
            failures: self.failures + t.failures.len() as u64,
            seconds: self.seconds + seconds,
            done,
        }
    }

    /// The checkpoint at `path`, or none (a missing or unreadable one starts afresh).
    fn read(path: &Path) -> Self {
        let mut p = Progress::default();
        let Ok(text) = std::fs::read_to_string(path) else {
            return p;
        };
        for line in text.lines() {
            let mut kv = line.split_whitespace();
            let (Some(k), Some(v)) = (kv.next(), kv.next()) else {
                continue;
            };
            let n = v.parse::<u64>().unwrap_or(0);
            match k {
                "pieces" => p.pieces = n,
                "cases" => p.cases = n,
                "accepted" => p.accepted = n,
                "refused" => p.refused = n,
                "failures" => p.failures = n,
                "seconds" => p.seconds = v.parse().unwrap_or(0.0),
                "done" => p.done = v == "true",
                _ => {}
            }
        }
        p
    }

    fn write(&self, path: &Path) {
        let text = format!(
            "pieces {}\ncases {}\naccepted {}\nrefused {}\nfailures {}\nseconds {:.1}\ndone {}\n",
            self.pieces,
            self.cases,
            self.accepted,
            self.refused,
            self.failures,
            self.seconds,
            self.done
        );
        let tmp = path.with_extension("tmp");
        if std::fs::write(&tmp, text).is_ok() {
            let _ = std::fs::rename(&tmp, path);
        }
    }

    /// The table row of a resumed target: totals over its pieces; error classes and corpus are
    /// the last piece's (`classes`, `corpus`; 0 when it did not run).
    fn row(&self, name: &str, classes: usize, corpus: usize) -> String {
        let failures = if self.failures == 0 {
            "0".to_string()
        } else {
            format!(
                "**{}** (inputs in fail-*.bin beside progress.txt)",
                self.failures
            )
        };
        format!(
            "| {name} | {} | {} | {} | {classes} | {corpus} | {:.0} ({} pieces) | {failures} |",
            self.cases, self.accepted, self.refused, self.seconds, self.pieces
        )
    }
}

fn save(dir: &Path, f: &harness::Failure) {
    let _ = std::fs::write(dir.join(format!("fail-{}.bin", f.case)), &f.input);
    let _ = std::fs::write(dir.join(format!("fail-{}.txt", f.case)), &f.what);
}
