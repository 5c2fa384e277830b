//! `scfuse`: the command line of scfuse (SPEC §13). The algorithms live in `scfuse-core`;
//! this binary owns argument parsing, files, reports and streaming.
// Standard output and error go through `out!`/`outln!` and `say!`, which cannot panic when
// their reader has gone; `print!` and `eprint!` would.
#![warn(clippy::print_stdout, clippy::print_stderr)]

use std::process::ExitCode;

use clap::error::ErrorKind;
use clap::Parser;

/// A diagnostic line on standard error (`eprintln!`'s arguments) that cannot panic: when
/// standard error is gone (its reader closed, as in `scfuse fuse … 2>&1 | head`), the line
/// is dropped and the run goes on, since its output files and exit code do not depend on
/// it. `eprintln!` panics there (exit code 101).
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// `print!` for a command's report on standard output, as a `Result`: a reader that stopped
/// reading (`| head`) ends the command quietly with exit code 141 (`main`), where `print!`
/// would panic.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*).map_err(crate::stdout_error)
    }};
}

/// [`out!`] with a line break.
macro_rules! outln {
    ($($arg:tt)*) => {
        out!("{}\n", format_args!($($arg)*))
    };
}

mod affinity;
mod cmd;
mod files;
mod mavlink_out;
mod replace;
mod report;
mod streaming;

fn main() -> ExitCode {
    let cli = match cmd::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(&e),
    };
    let may_be_cut = cli.output_may_be_cut();
    // What `out!` left in standard output's buffer (a report without a last line break) is
    // written here, so that its failure is an error too, not lost at exit.
    let done = cmd::run(cli).and_then(|()| {
        use std::io::Write as _;
        std::io::stdout().flush().map_err(stdout_error)
    });
    match done {
        Ok(()) => ExitCode::SUCCESS,
        // A reader of standard output that stopped reading (`scfuse fuse --out - | head`):
        // quiet, as a Unix tool killed by SIGPIPE is, with its exit code (128 + 13).
        Err(e) if may_be_cut && broken_pipe(&e) => ExitCode::from(141),
        Err(e) => {
            // One line with the cause chain (SPEC §13).
            let msg = format!("{e:#}").replace('\n', " ");
            say!("scfuse: error: {msg}");
            ExitCode::from(1)
        }
    }
}

/// A failed write to standard output, as [`out!`] and `main` report it; [`broken_pipe`]
/// still finds the I/O error under the context.
fn stdout_error(e: std::io::Error) -> anyhow::Error {
    anyhow::Error::new(e).context("writing standard output")
}

/// Whether `e` comes of writing to a pipe whose reader has gone.
fn broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// A usage error in one line, as every other error (SPEC §13: exit code 2): clap's message,
/// its tip and the usage line joined, without its blank lines. Help and the version are
/// printed as clap prints them.
fn usage_error(e: &clap::Error) -> ExitCode {
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
    }
    say!("scfuse: {}", one_line(&e.render().to_string()));
    ExitCode::from(2)
}

/// clap's rendered message on one line: its lines trimmed, the blank ones dropped, the
/// rest joined by "; ", or by a space after a line that ends with a colon (a list follows).
fn one_line(rendered: &str) -> String {
    let mut out = String::new();
    for line in rendered.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if !out.is_empty() {
            out.push_str(if out.ends_with(':') { " " } else { "; " });
        }
        out.push_str(line);
    }
    out
}
