//! `scfuse eval`: the SPEC §10 metrics of a fused output against truth.

use std::fmt::Write;
use std::path::PathBuf;

use anyhow::Result;
use scfuse_core::metrics::{evaluate, summarize, Metrics};
use scfuse_core::{io, StopRecord, P2};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Flight plan.
    #[arg(long)]
    plan: PathBuf,
    /// Truth (motion capture or simulation).
    #[arg(long)]
    truth: PathBuf,
    /// Fused output of `scfuse fuse`.
    fused: PathBuf,
    /// Stops output of `scfuse fuse` (for the detection error and missed stops).
    #[arg(long)]
    stops: Option<PathBuf>,
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.2}"))
}

pub fn report(m: &Metrics, with_stops: bool) -> String {
    let s = summarize(std::slice::from_ref(m));
    let mut t = String::new();
    let _ = writeln!(t, "| metric | value |\n|---|---|");
    let _ = writeln!(t, "| stop_err_mean_mm | {} |", opt(s.stop_err_mean_mm));
    let _ = writeln!(t, "| stop_err_sd_mm | {} |", opt(s.stop_err_sd_mm));
    let _ = writeln!(t, "| stop_bias_mm | {} |", opt(s.stop_bias_mm));
    if with_stops {
        let _ = writeln!(t, "| detect_err_mean_mm | {} |", opt(s.detect_err_mean_mm));
        let _ = writeln!(t, "| stops_missed | {} |", m.stops_missed);
    }
    let _ = writeln!(t, "| rmse_path_mm | {} |", opt(s.rmse_path_mm));
    let _ = writeln!(t, "| rmse_truth_mm | {} |", opt(s.rmse_truth_mm));
    let _ = writeln!(t, "| restarts | {} |", m.restarts);
    let _ = writeln!(t, "| vo_selected_pct | {} |", opt(s.vo_selected_pct));
    let _ = writeln!(t, "| outputs | {} |", m.n_outputs);
    let _ = writeln!(t, "| hover_windows | {} |", m.per_stop.len());
    let _ = writeln!(
        t,
        "\n| stop | stop_err_mm | stop_bias_mm | detect_err_mm | outputs |\n|---|---|---|---|---|"
    );
    for p in &m.per_stop {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} |",
            p.index,
            opt(p.stop_err_mm),
            opt(p.stop_bias_mm),
            opt(p.detect_err_mm),
            p.n
        );
    }
    t
}

pub fn run(a: Args) -> Result<()> {
    let mut inputs = vec![
        ("--plan", a.plan.as_path()),
        ("--truth", a.truth.as_path()),
        ("the fused output", a.fused.as_path()),
    ];
    inputs.extend(a.stops.as_deref().map(|p| ("--stops", p)));
    crate::files::one_stdin(&inputs)?;
    let plan: Vec<P2> = crate::files::plan(&a.plan)?
        .iter()
        .map(|s| s.p_mm)
        .collect();
    let truth = crate::files::truth(&a.truth)?;
    let name = a.fused.display().to_string();
    let fused = io::read_fused(&name, &crate::files::read_text(&a.fused)?)?;
    let stops: Option<Vec<StopRecord>> = match &a.stops {
        None => None,
        Some(p) => {
            let name = p.display().to_string();
            let rows = io::read_stops(&name, &crate::files::read_text(p)?)?;
            Some(
                rows.into_iter()
                    .map(|(index, est, source)| {
                        let plan_mm = plan.get(index).copied().unwrap_or_else(P2::zeros);
                        StopRecord::bare(index, plan_mm, est, source)
                    })
                    .collect(),
            )
        }
    };
    let restarts = match &a.stops {
        Some(p) => count_corrected(&crate::files::read_text(p)?),
        None => 0,
    };
    let m = evaluate(&plan, &truth, &fused, stops.as_deref(), restarts);
    print!("{}", report(&m, stops.is_some()));
    Ok(())
}

/// Counts rows with `corrected = 1` in a stops file (already validated by `read_stops`).
fn count_corrected(text: &str) -> usize {
    let mut lines = text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let Some(header) = lines.next() else {
        return 0;
    };
    let Some(col) = header.split(',').position(|h| h.trim() == "corrected") else {
        return 0;
    };
    lines
        .filter(|l| l.split(',').nth(col).map(str::trim) == Some("1"))
        .count()
}
