use std::process::ExitCode;

fn main() -> ExitCode {
    if let Err(e) = luch::cpu::check() {
        eprintln!("luch: {e}");
        return ExitCode::from(2);
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("--version") | Some("version") => {
            println!(
                "luch {} ({})",
                env!("CARGO_PKG_VERSION"),
                luch::cpu::describe()
            );
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!("usage: luch <command> ...\n\ncommands: version");
            ExitCode::from(2)
        }
    }
}
