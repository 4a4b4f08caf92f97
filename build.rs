//! Records the commit the binary is built from, for `luch bench --json` (issue 21 item 3): the
//! output of `git describe --always --tags` as `LUCH_GIT_DESCRIBE`, or nothing (the code then
//! says "unknown") when git or the repository is missing, e.g. a build from a source tarball.
//! It is the commit HEAD named at build time: uncommitted edits are not marked (the script
//! reruns when HEAD or the branch it names moves, not on every edit). A new commit therefore
//! recompiles the luch crate once; `LUCH_GIT_DESCRIBE=dev` in the environment pins the value
//! and stops the watching (for an edit–commit–test loop).

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

/// Rerun when `path` changes; only existing files (cargo reruns every build for a missing one).
fn watch(path: Option<String>) {
    if let Some(p) = path.map(PathBuf::from).filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LUCH_GIT_DESCRIBE");
    if let Ok(v) = std::env::var("LUCH_GIT_DESCRIBE") {
        // Set by whoever builds outside a checkout (a packager): taken as given.
        println!("cargo:rustc-env=LUCH_GIT_DESCRIBE={v}");
        return;
    }
    // Rerun when HEAD moves: HEAD itself (a checkout) and the branch file it names (a commit).
    for p in ["HEAD", "packed-refs"] {
        watch(git(&["rev-parse", "--git-path", p]));
    }
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watch(git(&["rev-parse", "--git-path", &r]));
    }
    if let Some(d) = git(&["describe", "--always", "--tags"]) {
        println!("cargo:rustc-env=LUCH_GIT_DESCRIBE={d}");
    }
}
