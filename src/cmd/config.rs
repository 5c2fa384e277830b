//! `scfuse config`: the configuration file.

use std::path::PathBuf;

use anyhow::Result;
use scfuse_core::Config;

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["defaults", "check"])))]
pub struct Args {
    /// Print every parameter with its default (the paper's values), as TOML, each with a
    /// comment: its meaning, unit and SPEC section.
    #[arg(long)]
    defaults: bool,
    /// Check a configuration file and print it with every default filled in, commented as
    /// `--defaults` is. Repeated, the files are merged as a repeated `--config` merges them,
    /// each over those before, and the result is printed.
    #[arg(long, value_name = "FILE")]
    check: Vec<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    let text = if a.check.is_empty() {
        Config::defaults_toml()
    } else {
        crate::files::config(&a.check)?.to_toml_commented()
    };
    out!("{text}")?;
    Ok(())
}
