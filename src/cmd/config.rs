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
    /// `--defaults` is.
    #[arg(long, value_name = "FILE")]
    check: Option<PathBuf>,
}

pub fn run(a: Args) -> Result<()> {
    let text = match a.check {
        Some(p) => crate::files::config(Some(&p))?.to_toml_commented(),
        None => Config::defaults_toml(),
    };
    print!("{text}");
    Ok(())
}
