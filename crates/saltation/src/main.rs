//! The `saltation` command-line tool: `saltation simulate`, `saltation fit`,
//! `saltation bursts` and `saltation checkpoint`. See `saltation --help`.

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;
use saltation::cli::Cli;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match cli.run(&mut out) {
        Ok(()) => {
            let _ = out.flush();
            ExitCode::SUCCESS
        }
        Err(e) => {
            let _ = out.flush();
            eprintln!("saltation: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
