//! `scfuse eval`: the SPEC §10 metrics of a fused output against truth.

use std::fmt::Write;
use std::path::PathBuf;

use anyhow::Result;
use scfuse_core::align::Delay;
use scfuse_core::io::TruthSample;
use scfuse_core::metrics::{
    evaluate, hover_windows, lag_warning, output_lag_to_truth, source_err_axis, summarize,
    within_share, Metrics, WITHIN_MM,
};
use scfuse_core::{io, Estimate, StopRecord, P2};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Flight plan.
    #[arg(long)]
    plan: PathBuf,
    /// Truth (motion capture or simulation).
    #[arg(long)]
    truth: PathBuf,
    /// Fused output of `scfuse fuse` (CSV), or the standard output of `scfuse stream`
    /// (NDJSON: its estimates; the events are skipped).
    fused: PathBuf,
    /// Stops output of `scfuse fuse` (for the detection error and missed stops).
    #[arg(long)]
    stops: Option<PathBuf>,
    /// Print one JSON object instead of the tables: the same metrics unrounded (null where
    /// there is none), the stops, and the warnings' texts (still said on stderr too).
    #[arg(long)]
    json: bool,
    /// The bound (mm) of `within_pct` and `stop_within_pct`, the share of the outputs within
    /// it of the truth (beyond SPEC §10; the mission's 5 cm by default).
    #[arg(long, allow_negative_numbers = true, default_value_t = WITHIN_MM)]
    within_mm: f64,
}

/// The figures beyond SPEC §10 besides the lag: [`within_share`]'s bound (mm) and what it
/// found, of all the outputs and of the hovers', and the VO rows' error per axis.
pub struct BeyondSpec {
    /// The bound (mm).
    pub within_mm: f64,
    /// The share (%) within it: of all the outputs, of those in the hover windows.
    pub within_pct: [Option<f64>; 2],
    /// The RMS error per axis (mm) of the outputs whose source is the VO
    /// ([`source_err_axis`]): the σ of `mavlink.vo_var_m2` on this flight.
    pub vo_err_axis_mm: Option<f64>,
}

/// `v` with `decimals` decimals, or `-` for none.
fn opt_to(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

fn opt(v: Option<f64>) -> String {
    opt_to(v, 2)
}

/// The metrics table, then the stops table; `beyond` the share of the outputs near the
/// truth ([`within_share`]) and the VO rows' error per axis, and `lag` the output's lag
/// behind the truth ([`output_lag_to_truth`]), all beyond SPEC §10, in the metrics' rows.
pub fn report(m: &Metrics, with_stops: bool, beyond: &BeyondSpec, lag: Option<&Delay>) -> String {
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
    let _ = writeln!(t, "| within_mm | {} |", beyond.within_mm);
    let _ = writeln!(t, "| within_pct | {} |", opt(beyond.within_pct[0]));
    let _ = writeln!(t, "| stop_within_pct | {} |", opt(beyond.within_pct[1]));
    let _ = writeln!(t, "| restarts | {} |", m.restarts);
    let _ = writeln!(t, "| vo_selected_pct | {} |", opt(s.vo_selected_pct));
    let _ = writeln!(t, "| vo_err_axis_mm | {} |", opt(beyond.vo_err_axis_mm));
    let _ = writeln!(t, "| outputs | {} |", m.n_outputs);
    let _ = writeln!(t, "| hover_windows | {} |", m.per_stop.len());
    for (key, v, decimals) in [
        ("lag_to_truth_s", lag.map(|d| d.uwb_delay_s), 3),
        ("lag_to_truth_se_s", lag.and_then(|d| d.standard_error_s), 3),
        ("lag_to_truth_correlation", lag.map(|d| d.correlation), 2),
    ] {
        let _ = writeln!(t, "| {key} | {} |", opt_to(v, decimals));
    }
    if m.per_stop.is_empty() {
        // No table with no rows: say why there are no stop figures.
        let _ = writeln!(
            t,
            "\nno hover windows: the truth has no hover at a planned stop (SPEC §10: its `stop` column, or below 100 mm/s for 1 s or more within 300 mm of the next stop in plan order), so there are no stop figures"
        );
        return t;
    }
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
    if !(a.within_mm > 0.0 && a.within_mm.is_finite()) {
        anyhow::bail!(
            "--within-mm must be a positive finite number, got {}",
            a.within_mm
        );
    }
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
    let text = crate::files::read_text(&a.fused)?;
    // `scfuse stream`'s output (NDJSON) as well as `fuse`'s CSV.
    let fused = if text.trim_start().starts_with('{') {
        io::read_fused_ndjson(&name, &text)?
    } else {
        io::read_fused(&name, &text)?
    };
    // Read once: standard input (`--stops -`) cannot be read twice.
    let stops_text = match &a.stops {
        Some(p) => Some((p.display().to_string(), crate::files::read_text(p)?)),
        None => None,
    };
    let stops: Option<Vec<StopRecord>> = match &stops_text {
        None => None,
        Some((name, text)) => {
            let rows = io::read_stops(name, text)?;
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
    let restarts = stops_text.as_ref().map_or(0, |(_, t)| count_corrected(t));
    let lag = output_lag_to_truth(&fused, &truth);
    let warnings: Vec<String> = overlap_warning(&fused, &truth)
        .into_iter()
        .chain(lag.as_ref().and_then(|d| lag_warning(d, "the output")))
        .collect();
    for w in &warnings {
        say!("scfuse: warning: {w}");
    }
    let m = evaluate(&plan, &truth, &fused, stops.as_deref(), restarts);
    // `evaluate` has the share at the mission's bound; another bound takes a pass of its own.
    let pct = if a.within_mm == WITHIN_MM {
        m.within_pct
    } else {
        within_share(&fused, &truth, &hover_windows(&truth, &plan), a.within_mm)
    };
    let beyond = BeyondSpec {
        within_mm: a.within_mm,
        within_pct: pct,
        vo_err_axis_mm: source_err_axis(&fused, &truth, scfuse_core::types::Source::Vo),
    };
    if a.json {
        outln!(
            "{}",
            json(&m, stops.is_some(), &beyond, lag.as_ref(), &warnings)
        )?;
    } else {
        out!("{}", report(&m, stops.is_some(), &beyond, lag.as_ref()))?;
    }
    Ok(())
}

/// The metrics of [`report`] as one JSON object, unrounded: a number that is not there
/// (no hover window, no stops file, no lag found) is null, never NaN. The keys are the
/// tables' names; the stops are `stops`, one object per hover window.
fn json(
    m: &Metrics,
    with_stops: bool,
    beyond: &BeyondSpec,
    lag: Option<&Delay>,
    warnings: &[String],
) -> String {
    use serde_json::{json, Value};
    let num = |v: Option<f64>| v.filter(|v| v.is_finite()).map_or(Value::Null, Value::from);
    let s = summarize(std::slice::from_ref(m));
    let stops: Vec<Value> = m
        .per_stop
        .iter()
        .map(|p| {
            json!({
                "stop": p.index,
                "stop_err_mm": num(p.stop_err_mm),
                "stop_bias_mm": num(p.stop_bias_mm),
                "detect_err_mm": num(p.detect_err_mm),
                "outputs": p.n,
            })
        })
        .collect();
    json!({
        "stop_err_mean_mm": num(s.stop_err_mean_mm),
        "stop_err_sd_mm": num(s.stop_err_sd_mm),
        "stop_bias_mm": num(s.stop_bias_mm),
        "detect_err_mean_mm": num(s.detect_err_mean_mm.filter(|_| with_stops)),
        "stops_missed": with_stops.then_some(m.stops_missed),
        "rmse_path_mm": num(s.rmse_path_mm),
        "rmse_truth_mm": num(s.rmse_truth_mm),
        "within_mm": beyond.within_mm,
        "within_pct": num(beyond.within_pct[0]),
        "stop_within_pct": num(beyond.within_pct[1]),
        "restarts": m.restarts,
        "vo_selected_pct": num(s.vo_selected_pct),
        "vo_err_axis_mm": num(beyond.vo_err_axis_mm),
        "outputs": m.n_outputs,
        "hover_windows": m.per_stop.len(),
        "lag_to_truth_s": num(lag.map(|d| d.uwb_delay_s)),
        "lag_to_truth_se_s": num(lag.and_then(|d| d.standard_error_s)),
        "lag_to_truth_correlation": num(lag.map(|d| d.correlation)),
        "stops": stops,
        "warnings": warnings,
    })
    .to_string()
}

/// What to say when less than half of the fused output's time span lies within the
/// truth's: the metrics against the truth then cover little or nothing of the flight
/// (two clocks not aligned: `import --t0`), which their dashes alone do not explain.
fn overlap_warning(fused: &[Estimate], truth: &[TruthSample]) -> Option<String> {
    let span = |a: f64, b: f64| (b - a).max(0.0);
    let (f0, f1) = (fused.first()?.t_s, fused.last()?.t_s);
    let (t0, t1) = (truth.first()?.t_s, truth.last()?.t_s);
    let shared = span(f0.max(t0), f1.min(t1));
    (shared < 0.5 * span(f0, f1)).then(|| {
        format!(
            "the fused output ({f0:.3}–{f1:.3} s) and the truth ({t0:.3}–{t1:.3} s) share \
             {shared:.3} s: the metrics against the truth cover {:.0} % of the output at \
             most; are their clocks on one time origin (scfuse import --t0)?",
            100.0 * shared / span(f0, f1).max(f64::MIN_POSITIVE)
        )
    })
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
