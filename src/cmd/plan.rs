//! `scfuse plan --from-truth`: a flight plan from a recording with motion-capture truth.

use std::path::PathBuf;

use anyhow::{bail, Result};
use scfuse_core::io::{self, PlanStop};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Truth file (`t_s,x_mm,y_mm`).
    #[arg(long)]
    from_truth: PathBuf,
    /// A hover is truth speed below this (mm/s) ...
    #[arg(long, allow_negative_numbers = true, default_value_t = 50.0)]
    max_speed_mm_s: f64,
    /// ... for at least this long (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.5)]
    min_hover_s: f64,
    /// Output plan.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: Args) -> Result<()> {
    if !(a.max_speed_mm_s > 0.0 && a.min_hover_s > 0.0) {
        bail!("--max-speed-mm-s and --min-hover-s must be positive");
    }
    crate::files::distinct_outputs(&[("--from-truth", &a.from_truth)], &[("--out", &a.out)])?;
    let truth = crate::files::truth(&a.from_truth)?;
    let runs = scfuse_core::metrics::hover_runs(&truth, a.max_speed_mm_s, a.min_hover_s);
    if runs.len() < 2 {
        bail!(
            "{}: found {} hover(s) (speed < {} mm/s for ≥ {} s); a plan needs two stops",
            a.from_truth.display(),
            runs.len(),
            a.max_speed_mm_s,
            a.min_hover_s
        );
    }
    let plan: Vec<PlanStop> = runs
        .iter()
        .map(|&(t0, t1, p)| PlanStop {
            p_mm: p,
            hover_s: Some(t1 - t0),
        })
        .collect();
    crate::files::write(&a.out, &io::write_plan(&plan))?;
    say!(
        "scfuse: {} stops written to {}",
        plan.len(),
        a.out.display()
    );
    Ok(())
}
