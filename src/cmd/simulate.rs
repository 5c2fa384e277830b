//! `scfuse simulate`: write the SPEC §3 files of a simulated flight of the lab testbed.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use scfuse_core::{io, Method};
use scfuse_sim::{closed_loop, fault, simulate_with, Case, Fault, Scenario};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// best (the VO keeps its references) or worst (it loses them near surface X).
    #[arg(long, default_value = "worst", value_parser = parse_case)]
    case: Case,
    /// Scenario file (TOML); the paper's laboratory by default (`scenario.toml` in the
    /// output folder shows it).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Inject a fault of the matrix (issue 7; `scfuse demo` reports them all). nan-rows
    /// writes `NaN` cells, which `scfuse fuse` refuses (SPEC §9) and `scfuse import csv`
    /// drops and counts.
    #[arg(long, default_value = "none", value_parser = fault_parser())]
    fault: Fault,
    /// Seed of the flight.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Reboot the simulated VO on every restart the self-corrective method asks for; the
    /// VO log then has a `reset` column and session frames (SPEC §7.3).
    #[arg(long)]
    closed_loop: bool,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

pub fn parse_case(s: &str) -> Result<Case, String> {
    Case::from_name(s).ok_or_else(|| format!("unknown case {s:?}; expected best or worst"))
}

/// The fault names as clap's possible values, so `--help` and errors list them.
fn fault_parser() -> impl clap::builder::TypedValueParser<Value = Fault> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(fault::ALL.iter().map(|n| n.name))
        .map(|s| fault::by_name(&s).unwrap_or(Fault::None))
}

pub fn load_scenario(p: Option<&std::path::Path>) -> Result<Scenario> {
    match p {
        None => Ok(Scenario::default()),
        Some(p) => {
            let text = crate::files::read_text(p)?;
            Scenario::from_toml(&p.display().to_string(), &text).map_err(|e| anyhow!(e))
        }
    }
}

pub fn run(a: Args) -> Result<()> {
    let sc = load_scenario(a.scenario.as_deref())?;
    if a.closed_loop && a.fault != Fault::None {
        anyhow::bail!("--fault and --closed-loop cannot be combined");
    }
    crate::files::out_folder(&a.out)?;
    let logs = if a.closed_loop {
        closed_loop(
            &sc,
            a.case,
            a.seed,
            Method::SelfCorrective,
            &scfuse_core::Config::default(),
        )
        .0
    } else {
        simulate_with(&sc, a.case, a.seed, &a.fault)
    };
    let w = |f: &str, text: String| crate::files::write(&a.out.join(f), &text);
    w("uwb.csv", io::write_uwb(&logs.uwb))?;
    w("vo.csv", io::write_vo(&logs.vo.samples, logs.vo.has_reset))?;
    w("truth.csv", io::write_truth(&logs.truth))?;
    w("plan.csv", io::write_plan(&logs.plan))?;
    w("scenario.toml", sc.to_toml())?;
    say!(
        "scfuse: simulated {} case, seed {}: {} UWB fixes, {} VO samples, {:.1} s, VO scale at surface X {:.2}, anchor loss at stops {:?}",
        a.case.name(),
        a.seed,
        logs.uwb.len(),
        logs.vo.samples.len(),
        logs.truth.last().map_or(0.0, |t| t.t_s),
        logs.vo_loss_scale,
        logs.anchor_loss.iter().map(|x| x.0).collect::<Vec<_>>()
    );
    Ok(())
}
