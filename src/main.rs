//! The `luch` binary: check the CPU, parse the command line, run the command.
//!
//! Exit codes: 0 success, 1 the command failed (`luch: <message>`), 2 this CPU cannot run the
//! build or the command line is wrong (message plus a usage hint), 130/143 a render stopped
//! by SIGINT/SIGTERM that wrote its image so far (a second signal: the same status, at once).

use std::io::Write;
use std::process::ExitCode;

/// Print to stderr, ignoring a closed stderr (nothing better to do then); very long tokens
/// (input quoted back by a parser) are elided.
fn complain(text: &str) {
    let _ = writeln!(
        std::io::stderr(),
        "{}",
        luch::error::elide_long_tokens(text)
    );
}

fn main() -> ExitCode {
    if let Err(e) = luch::cpu::check() {
        complain(&format!("luch: {e}"));
        return ExitCode::from(2);
    }
    let parsed = luch::cli::collect_args(std::env::args_os().skip(1))
        .and_then(|args| luch::cli::parse(&args));
    let command = match parsed {
        Ok(c) => c,
        Err(e) => {
            complain(&format!("luch: {e}\n{}", e.hint()));
            return ExitCode::from(2);
        }
    };
    match luch::cli::run(command) {
        Ok(status) => ExitCode::from(status),
        Err(e) => {
            complain(&format!("luch: {e}"));
            ExitCode::from(1)
        }
    }
}
