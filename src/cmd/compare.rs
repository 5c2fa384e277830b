//! `scfuse compare`: every method of the paper's Table 1 on recordings with truth, beyond
//! SPEC §13: the paper's comparison (and the demo's hover-anchored rows) on a facility's
//! own flights. A markdown table on stdout, the same as CSV.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use plotters::style::RGBColor;
use rayon::prelude::*;
use scfuse_core::detector::first_within;
use scfuse_core::metrics::{
    evaluate, hover_windows, output_lag_to_truth, summarize, Summary, TruthCursor,
};
use scfuse_core::run::replay;
use scfuse_core::types::quantile;
use scfuse_core::{Config, Estimate, Method};
use scfuse_sim::experiment::{paired_clustered, Paired};

use super::demo::{AVG_C, FILT_C, GREY, SC_C, VO_C};
use super::recorded::{described, Recorded, Recording};
use crate::report::plots::{self, Plot, Series, Style};
use crate::report::{self, mm3, Figure};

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
    /// Repeat it to layer files, each over those before (a later file's keys win).
    #[arg(long)]
    config: Vec<PathBuf>,
    /// Also write the table as CSV here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write figures of the first recording here (SVG and PNG): the paths of
    /// self-corrective, the filtered UWB, the VO and the average fusion over the truth,
    /// and their errors against the truth over time.
    #[arg(long, value_name = "DIR")]
    figures: Option<PathBuf>,
}

/// One row: a method, with β where it has a detector, as configured (SPEC's defaults unless
/// `--config` changes them) or with `correction.hover_anchor` turned on.
struct Row {
    method: Method,
    beta_mm: Option<f64>,
    anchored: bool,
    summary: Summary,
    /// The output's lag behind the truth (s, [`output_lag_to_truth`], beyond SPEC §10), averaged
    /// over the recordings that tell one.
    lag_s: Option<f64>,
    /// The stop error of every hover window of every recording, in that order: the same
    /// windows for every row (they come from the truth), so rows compare stop by stop.
    per_stop_mm: Vec<Option<f64>>,
    /// This row's stop errors less the first row's, stop by stop (beyond SPEC; `None` in
    /// the first row itself): [`with_paired`].
    paired: Option<Paired>,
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
    let (metrics, lags): (Vec<_>, Vec<_>) = recordings
        .iter()
        .map(|r| {
            let plan = r.logs.plan_points();
            let out = replay(method, &cfg, &plan, &r.logs.uwb, &r.logs.vo);
            let stops = method.has_detector().then_some(out.stops.as_slice());
            (
                evaluate(&plan, &r.logs.truth, &out.estimates, stops, out.restarts),
                output_lag_to_truth(&out.estimates, &r.logs.truth).map(|d| d.uwb_delay_s),
            )
        })
        .unzip();
    let told: Vec<f64> = lags.into_iter().flatten().collect();
    Row {
        method,
        beta_mm,
        anchored,
        summary: summarize(&metrics),
        lag_s: (!told.is_empty()).then(|| told.iter().sum::<f64>() / told.len() as f64),
        per_stop_mm: metrics
            .iter()
            .flat_map(|m| m.per_stop.iter().map(|p| p.stop_err_mm))
            .collect(),
        paired: None,
    }
}

/// The place of each hover window of every recording, in [`Row::per_stop_mm`]'s order
/// (every row is scored at these windows, which come from the truth): its recording, and
/// the first stop of that recording's plan within γ of its own ([`first_within`]; a flight of
/// several laps lists each place once a lap).
fn window_places(recordings: &[Recording], gamma_mm: f64) -> Vec<(usize, usize)> {
    recordings
        .iter()
        .enumerate()
        .flat_map(|(k, r)| {
            let plan = r.logs.plan_points();
            let place = first_within(&plan, gamma_mm);
            hover_windows(&r.logs.truth, &plan)
                .into_iter()
                .map(move |w| (k, place.get(w.stop).copied().unwrap_or(w.stop)))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// How many places `window_places` holds: the clusters of the paired test.
fn count_places(places: &[(usize, usize)]) -> usize {
    places
        .iter()
        .collect::<std::collections::BTreeSet<_>>()
        .len()
}

/// Every row after the first compared with it stop by stop
/// (`experiment::paired_clustered`): the table's first row is self-corrective at the first
/// β, as configured, the method a facility weighs the others against. A few millimetres
/// between two rows' means can be the stops' own scatter; the differences at the same
/// stops, and their standard error, say whether it is more. The visits of one place in one
/// recording (the laps of a flight) share what that place does to the sensors, so they are
/// one cluster of the test, which counts places, not visits. Neighbouring places can
/// share a bias too, so the test is a guide, not a proof (README, "Every method at once").
fn with_paired(mut rows: Vec<Row>, places: &[(usize, usize)]) -> Vec<Row> {
    let Some(first) = rows.first().map(|r| r.per_stop_mm.clone()) else {
        return rows;
    };
    for r in rows.iter_mut().skip(1) {
        r.paired = paired_clustered(&r.per_stop_mm, &first, places);
    }
    rows
}

fn reading(r: &Row) -> &'static str {
    if r.anchored {
        "hover-anchored"
    } else {
        "configured"
    }
}

/// A row's cells, in the order of [`HEADER`].
fn cells(r: &Row) -> Vec<String> {
    let s = &r.summary;
    [
        r.method.name().to_string(),
        reading(r).to_string(),
        r.beta_mm.map_or_else(String::new, |b| format!("{b}")),
    ]
    .into_iter()
    .chain(report::summary_cells(s))
    .chain([
        mm3(s.stop_within_pct),
        mm3(Some(s.restarts)),
        mm3(Some(s.stops_missed)),
        mm3(s.vo_selected_pct),
        mm3(r.lag_s),
    ])
    .chain(report::paired_cells(r.paired))
    .collect()
}

/// The columns: the CSV's names, and the markdown's.
const HEADER: [(&str, &str); 17] = [
    ("method", "method"),
    ("reading", "reading"),
    ("beta_mm", "β mm"),
    ("stop_err_mean_mm", "stop err mean"),
    ("stop_err_sd_mm", "sd"),
    ("stop_bias_mm", "bias"),
    ("detect_err_mean_mm", "detect err"),
    ("rmse_path_mm", "path RMSE"),
    ("rmse_truth_mm", "truth RMSE"),
    ("stop_within_pct", "at stops within 5 cm %"),
    ("restarts", "restarts"),
    ("stops_missed", "missed"),
    ("vo_selected_pct", "VO selected %"),
    ("lag_to_truth_s", "lag s"),
    ("stop_err_vs_first_mm", "Δ stop err vs row 1"),
    ("stop_err_vs_first_se_mm", "± (SE)"),
    ("stop_err_vs_first_told_apart", "told apart"),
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

/// The command that makes the report's table again: the recordings as given, each
/// configuration in order and β (not the outputs).
fn command_line(a: &Args) -> String {
    let betas: Vec<String> = a.beta_mm.iter().map(f64::to_string).collect();
    let paths = a.recorded.flags().into_iter();
    let c = report::with_paths(
        "scfuse compare".into(),
        paths.chain(a.config.iter().map(|p| ("--config", p))),
    );
    format!("{c} --beta-mm {}", betas.join(","))
}

pub fn run(a: Args) -> Result<()> {
    let base = crate::files::config(&a.config)?;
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
    if let Some(dir) = &a.figures {
        crate::files::out_folder(dir)?;
    }
    let recordings = a.recorded.load(&base)?;
    // Rows in parallel, each on every recording; collected in the rows' order.
    let places = window_places(&recordings, base.detector.gamma_mm);
    let rows: Vec<Row> = with_paired(
        plan_rows(&a.beta_mm, base.correction.hover_anchor)
            .into_par_iter()
            .map(|r| score(&base, &recordings, r))
            .collect(),
        &places,
    );
    let table = format!(
        "every method on {}; stop errors (mm) over the plan's stops, path errors against the \
         ideal path and the truth; Δ: each row's stop errors less row 1's at the same stops \
         (mean, its standard error, and whether a paired t-test at 95 % over {} places tells \
         it from none; a recording's stops within γ of one another are one place):\n{}",
        described(&recordings),
        count_places(&places),
        markdown(&rows)
    );
    // With the CSV on standard output (`--out -`), the table for the eye goes to stderr,
    // so that standard output holds the CSV alone.
    if a.out.as_deref().is_some_and(|o| o.as_os_str() == "-") {
        say!("{}", table.strip_suffix('\n').unwrap_or(&table));
    } else {
        out!("{table}")?;
    }
    if let Some(out) = &a.out {
        crate::files::write(out, &csv(&rows, recordings.len()))?;
    }
    if let (Some(dir), Some(first)) = (&a.figures, recordings.first()) {
        let beta = a
            .beta_mm
            .first()
            .copied()
            .unwrap_or(base.correction.beta_mm);
        let [paths, error] = figures(dir, &base, beta, first)?;
        let figs = [
            Figure {
                name: "compare_paths".into(),
                title: format!("Paths of {}", first.name),
                caption: format!(
                    "Self-corrective at β = {beta} mm, the CTRA-filtered UWB, the VO and the average fusion, each over the truth (grey) and the plan's stops (+)."
                ),
                svg: paths,
            },
            Figure {
                name: "compare_error".into(),
                title: format!("Distance to the truth, {}", first.name),
                caption: format!(
                    "Each method's distance to the truth at each of its outputs, with β = {beta} mm marked."
                ),
                svg: error,
            },
        ];
        let intro = format!(
            "scfuse {}: every method of the paper's Table 1 on {}, scored against the truth (SPEC §10; stop errors over the plan's stops, path errors against the ideal path and the truth). Δ: each row's stop errors less row 1's at the same stops, the mean, its standard error and whether a paired t-test at 95 % tells it from none (beyond SPEC; the visits of one place, lap after lap, count as one; neighbouring stops can still share a bias, so take it as a guide). Figures of {}. Command: {}.",
            env!("CARGO_PKG_VERSION"),
            described(&recordings),
            first.name,
            command_line(&a)
        );
        let header: Vec<&str> = HEADER.iter().map(|h| h.1).collect();
        let body: Vec<Vec<String>> = rows.iter().map(cells).collect();
        let html = report::page(
            "scfuse compare: Table 1 on recordings",
            &intro,
            &header,
            &body,
            &figs,
        );
        crate::files::write(&dir.join("report.html"), &html)?;
        say!(
            "scfuse: figures of {} and report.html in {}",
            first.name,
            dir.display()
        );
    }
    Ok(())
}

/// The methods the figures show, with their colours.
const SHOWN: [(Method, RGBColor); 4] = [
    (Method::SelfCorrective, SC_C),
    (Method::CtraUwb, FILT_C),
    (Method::Vo, VO_C),
    (Method::FusionAvg, AVG_C),
];

/// `compare_paths` (each shown method's output over the truth and the plan) and
/// `compare_error` (its distance to the truth at each output) for one recording.
fn figures(dir: &Path, base: &Config, beta_mm: f64, r: &Recording) -> Result<[String; 2]> {
    plots::init_fonts()?;
    let mut cfg = base.clone();
    cfg.correction.beta_mm = beta_mm;
    let plan = r.logs.plan_points();
    let truth: Vec<(f64, f64)> = r
        .logs
        .truth
        .iter()
        .map(|s| (s.p_world_mm.x, s.p_world_mm.y))
        .collect();
    let stops: Vec<(f64, f64)> = plan.iter().map(|p| (p.x, p.y)).collect();
    let outs: Vec<_> = SHOWN
        .iter()
        .map(|&(m, _)| replay(m, &cfg, &plan, &r.logs.uwb, &r.logs.vo).estimates)
        .collect();
    // The truth, the stops and the bulk of every output (a far stray point would shrink
    // the rest to nothing).
    let bulk: Vec<(f64, f64)> = outs.iter().flat_map(|est| bulk_corners(est)).collect();
    let bounds = bounds(truth.iter().chain(&stops).chain(&bulk));
    let label = |m: Method| match m {
        Method::SelfCorrective => format!("self-corrective, β = {beta_mm} mm"),
        m => m.name().to_string(),
    };
    let panels = SHOWN
        .iter()
        .zip(&outs)
        .map(|(&(m, colour), est)| Plot::Plan {
            title: label(m),
            series: vec![
                Series::new("truth", GREY, Style::Line(1), truth.clone()),
                Series::new(
                    "output",
                    colour,
                    Style::Line(2),
                    plots::thin(est.iter().map(|e| (e.p_world_mm.x, e.p_world_mm.y)), 4000),
                ),
                Series::new(
                    "stops",
                    RGBColor(60, 60, 60),
                    Style::Pluses(6),
                    stops.clone(),
                ),
            ],
            bounds,
            legend_mid: false,
        })
        .collect();
    let paths_svg = plots::save(dir, "compare_paths", (1800, 520), &Plot::Panels(panels))?;
    let mut y_max: f64 = 0.0;
    let series = SHOWN
        .iter()
        .zip(&outs)
        .map(|(&(m, colour), est)| {
            let mut cursor = TruthCursor::new(&r.logs.truth);
            let err: Vec<(f64, f64)> = est
                .iter()
                .filter_map(|e| Some((e.t_s, (e.p_world_mm - cursor.at(e.t_s)?).norm())))
                .collect();
            let mut sorted: Vec<f64> = err.iter().map(|p| p.1).collect();
            sorted.sort_by(f64::total_cmp);
            if let Some(p95) = quantile(&sorted, 0.95) {
                y_max = y_max.max(p95);
            }
            Series::new(
                &label(m),
                colour,
                Style::Line(1),
                plots::thin(err.into_iter(), 6000),
            )
        })
        .collect();
    let plot = Plot::Time {
        title: format!("Distance to the truth, {}", r.name),
        series,
        hlines: vec![(beta_mm, format!("β = {beta_mm} mm"))],
        vlines: Vec::new(),
        y_max: (1.2 * y_max).max(2.0 * beta_mm),
        y_desc: "mm".into(),
    };
    let error_svg = plots::save(dir, "compare_error", (1400, 520), &plot)?;
    Ok([paths_svg, error_svg])
}

/// The corners of the box holding the middle 98 % of the outputs' x and of their y (none
/// without outputs).
fn bulk_corners(est: &[Estimate]) -> Vec<(f64, f64)> {
    let quantiles = |mut v: Vec<f64>| -> Option<(f64, f64)> {
        v.sort_by(f64::total_cmp);
        quantile(&v, 0.01).zip(quantile(&v, 0.99))
    };
    let xs = quantiles(est.iter().map(|e| e.p_world_mm.x).collect());
    let ys = quantiles(est.iter().map(|e| e.p_world_mm.y).collect());
    match xs.zip(ys) {
        Some(((x0, x1), (y0, y1))) => vec![(x0, y0), (x1, y1)],
        None => Vec::new(),
    }
}

/// The box around `points` with a margin of 10 % of its larger side, as
/// `(x0, x1, y0, y1)`.
fn bounds<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in points {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return (-1000.0, 1000.0, -1000.0, 1000.0);
    }
    let pad = 0.1 * (x1 - x0).max(y1 - y0).max(100.0);
    (x0 - pad, x1 + pad, y0 - pad, y1 + pad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use scfuse_core::p2;
    use scfuse_sim::experiment::paired_values;

    /// A plan flown twice lists each place twice: the two visits share an index, and so
    /// does a stop within γ of an earlier one.
    #[test]
    fn the_stops_of_a_lapped_plan_fall_into_places() {
        let lap = [p2(0.0, 0.0), p2(1000.0, 0.0), p2(1000.0, 1000.0)];
        let mut plan: Vec<_> = lap.iter().chain(&lap).copied().collect();
        plan.push(p2(1060.0, 30.0));
        assert_eq!(first_within(&plan, 100.0), [0, 1, 2, 0, 1, 2, 1]);
        assert_eq!(first_within(&plan, 10.0), [0, 1, 2, 0, 1, 2, 6]);
    }

    /// The rows are compared place by place: a difference repeated at every visit of three
    /// places (+1, +2, +4 mm) over four laps is not told apart from none, as twelve
    /// independent stops would tell it.
    #[test]
    fn rows_are_compared_by_place_not_by_visit() {
        let row = |per_stop_mm: Vec<Option<f64>>| Row {
            method: Method::SelfCorrective,
            beta_mm: Some(30.0),
            anchored: false,
            summary: Summary::default(),
            lag_s: None,
            per_stop_mm,
            paired: None,
        };
        let first = row(vec![Some(10.0); 12]);
        let other = row((0..12)
            .map(|i| Some(10.0 + [1.0, 2.0, 4.0][i % 3]))
            .collect());
        let plain = paired_values(&other.per_stop_mm, &first.per_stop_mm).expect("pairs");
        assert_eq!(plain.told_apart(), Some(true));
        let places: Vec<(usize, usize)> = (0..12).map(|i| (0, i % 3)).collect();
        let rows = with_paired(vec![first, other], &places);
        assert_eq!(rows[0].paired, None);
        let p = rows[1].paired.expect("compared");
        assert_eq!((p.n, p.dof, p.told_apart()), (12, 2, Some(false)));
    }
}
