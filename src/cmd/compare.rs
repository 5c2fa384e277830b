//! `scfuse compare`: every method of the paper's Table 1 on recordings with truth, beyond
//! SPEC §13: the paper's comparison (and the demo's hover-anchored rows) on a facility's
//! own flights. A markdown table on stdout, the same as CSV.

use std::fmt::Write;
use std::path::PathBuf;

use anyhow::{bail, Result};
use rayon::prelude::*;
use scfuse_core::metrics::{evaluate, summarize, Summary};
use scfuse_core::run::replay;
use scfuse_core::{Config, Method};

use super::recorded::{described, Recorded, Recording};

#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("recordings_given").required(true).args(["plan", "recordings"])))]
pub struct Args {
    /// The recordings with truth to compare the methods on.
    #[command(flatten)]
    recorded: Recorded,
    /// β values (mm) for the methods with a detector (self-corrective, hybrid).
    #[arg(long, value_delimiter = ',', default_value = "30,60")]
    beta_mm: Vec<f64>,
    /// Fuser configuration (TOML); β is the table's.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also write the table as CSV here.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// One row: a method, with β where it has a detector, as configured (SPEC's defaults unless
/// `--config` changes them) or with `correction.hover_anchor` turned on.
struct Row {
    method: Method,
    beta_mm: Option<f64>,
    anchored: bool,
    summary: Summary,
}

/// The rows to run: every method as configured at each β it uses, then self-corrective
/// hover-anchored at each β (as `demo`'s table), unless the configuration anchors already.
fn plan_rows(betas: &[f64], anchored: bool) -> Vec<(Method, Option<f64>, bool)> {
    let mut rows = Vec::new();
    for m in Method::ALL {
        if m.has_detector() {
            rows.extend(betas.iter().map(|&b| (m, Some(b), false)));
        } else {
            rows.push((m, None, false));
        }
    }
    if !anchored {
        rows.extend(
            betas
                .iter()
                .map(|&b| (Method::SelfCorrective, Some(b), true)),
        );
    }
    rows
}

/// Scores one row on every recording (the stop error pooled over their stops, the path
/// errors averaged over them, as `demo` and `tune` do over trials).
fn score(base: &Config, recordings: &[Recording], row: (Method, Option<f64>, bool)) -> Row {
    let (method, beta_mm, anchored) = row;
    let mut cfg = base.clone();
    if let Some(b) = beta_mm {
        cfg.correction.beta_mm = b;
    }
    if anchored {
        cfg.correction.hover_anchor = true;
    }
    let metrics: Vec<_> = recordings
        .iter()
        .map(|r| {
            let plan = r.logs.plan_points();
            let out = replay(method, &cfg, &plan, &r.logs.uwb, &r.logs.vo);
            let stops = method.has_detector().then_some(out.stops.as_slice());
            evaluate(&plan, &r.logs.truth, &out.estimates, stops, out.restarts)
        })
        .collect();
    Row {
        method,
        beta_mm,
        anchored,
        summary: summarize(&metrics),
    }
}

fn reading(r: &Row) -> &'static str {
    if r.anchored {
        "hover-anchored"
    } else {
        "configured"
    }
}

fn f(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:.3}"))
}

/// A row's cells, in the order of [`HEADER`].
fn cells(r: &Row) -> Vec<String> {
    let s = &r.summary;
    vec![
        r.method.name().to_string(),
        reading(r).to_string(),
        r.beta_mm.map_or_else(String::new, |b| format!("{b}")),
        f(s.stop_err_mean_mm),
        f(s.stop_err_sd_mm),
        f(s.stop_bias_mm),
        f(s.detect_err_mean_mm),
        f(s.rmse_path_mm),
        f(s.rmse_truth_mm),
        f(Some(s.restarts)),
        f(Some(s.stops_missed)),
        f(s.vo_selected_pct),
    ]
}

/// The columns: the CSV's names, and the markdown's.
const HEADER: [(&str, &str); 12] = [
    ("method", "method"),
    ("reading", "reading"),
    ("beta_mm", "β mm"),
    ("stop_err_mean_mm", "stop err mean"),
    ("stop_err_sd_mm", "sd"),
    ("stop_bias_mm", "bias"),
    ("detect_err_mean_mm", "detect err"),
    ("rmse_path_mm", "path RMSE"),
    ("rmse_truth_mm", "truth RMSE"),
    ("restarts", "restarts"),
    ("stops_missed", "missed"),
    ("vo_selected_pct", "VO selected %"),
];

fn markdown(rows: &[Row]) -> String {
    let names: Vec<&str> = HEADER.iter().map(|h| h.1).collect();
    let mut t = format!(
        "| {} |\n|{}\n",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for r in rows {
        let _ = writeln!(t, "| {} |", cells(r).join(" | "));
    }
    t
}

/// The CSV, with the number of recordings scored in a last column.
fn csv(rows: &[Row], n_recordings: usize) -> String {
    let names: Vec<&str> = HEADER.iter().map(|h| h.0).collect();
    let mut t = format!("{},recordings\n", names.join(","));
    for r in rows {
        let _ = writeln!(t, "{},{n_recordings}", cells(r).join(","));
    }
    t
}

pub fn run(a: Args) -> Result<()> {
    let base = crate::files::config(a.config.as_deref())?;
    for &b in &a.beta_mm {
        if !(b.is_finite() && b > 0.0) {
            bail!("--beta-mm values must be positive, got {b}");
        }
    }
    if let Some(out) = &a.out {
        let paths = a.recorded.paths();
        let inputs: Vec<(&str, &std::path::Path)> = paths
            .iter()
            .map(|p| ("a recording's file", p.as_path()))
            .collect();
        crate::files::distinct_outputs(&inputs, &[("--out", out.as_path())])?;
    }
    let recordings = a.recorded.load(&base)?;
    // Rows in parallel, each on every recording; collected in the rows' order.
    let rows: Vec<Row> = plan_rows(&a.beta_mm, base.correction.hover_anchor)
        .into_par_iter()
        .map(|r| score(&base, &recordings, r))
        .collect();
    println!(
        "every method on {}; stop errors (mm) over the plan's stops, path errors against the \
         ideal path and the truth:",
        described(&recordings)
    );
    print!("{}", markdown(&rows));
    if let Some(out) = &a.out {
        crate::files::write(out, &csv(&rows, recordings.len()))?;
    }
    Ok(())
}
