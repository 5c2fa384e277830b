//! `scfuse`: the command line of scfuse (SPEC §13). The algorithms live in `scfuse-core`;
//! this binary owns argument parsing, files, reports and streaming.

use std::process::ExitCode;

use clap::Parser;

mod affinity;
mod cmd;
mod files;
mod mavlink_out;
mod replace;
mod report;
mod streaming;

fn main() -> ExitCode {
    let cli = cmd::Cli::parse();
    match cmd::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line with the cause chain (SPEC §13).
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("scfuse: error: {msg}");
            ExitCode::from(1)
        }
    }
}
