//! The demo's outputs: the Table 1 analogue (markdown and CSV), the figures and the
//! self-contained HTML report (SPEC §13).

pub mod plots;

use std::fmt::Write;

use scfuse_core::metrics::{summarize, Summary};
use scfuse_core::Method;
use scfuse_sim::experiment::{trial_seed, Key, Reading, Row, RunResult};
use scfuse_sim::fault::{MatrixRow, BOUND_ALL_STOPS_MM, BOUND_WORST_MM};
use scfuse_sim::Case;

/// The paper's Table 1 (SPEC §12): stop accuracy mean, sd, path RMSE (mm).
pub fn paper_value(key: &Key) -> Option<[f64; 3]> {
    if key.reading != Reading::Paper {
        return None;
    }
    let b = key.beta_mm.map(|b| b.round() as i64);
    Some(match (key.method, key.case, b) {
        (Method::SelfCorrective, Case::Worst, Some(30)) => [5.13, 4.52, 9.51],
        (Method::SelfCorrective, Case::Worst, Some(60)) => [16.67, 18.06, 10.58],
        (Method::FusionAvg, Case::Best, _) => [9.25, 12.26, 14.24],
        (Method::FusionAvg, Case::Worst, _) => [125.80, 80.16, 121.32],
        (Method::FusionDirect, Case::Best, _) => [7.92, 11.27, 15.87],
        (Method::FusionDirect, Case::Worst, _) => [212.04, 134.06, 203.58],
        (Method::Vo, Case::Best, _) => [7.25, 9.8, 10.61],
        (Method::Vo, Case::Worst, _) => [72.64, 193.07, 84.55],
        _ => return None,
    })
}

/// The paper's "average" rows (over both cases).
pub fn paper_average(m: Method) -> Option<[f64; 3]> {
    match m {
        Method::Uwb => Some([131.90, 47.59, 76.50]),
        Method::CtraUwb => Some([10.87, 14.9, 12.7]),
        _ => None,
    }
}

/// The paper's name of a method.
pub fn paper_name(m: Method) -> &'static str {
    match m {
        Method::SelfCorrective => "Self-corrective",
        Method::Hybrid => "Hybrid (future work)",
        Method::FusionAvg => "CTRA Kalman fusion (avg)",
        Method::FusionDirect => "Direct CTRA Kalman fusion",
        Method::Vo => "RealSense (VO)",
        Method::Uwb => "Raw Pozyx (UWB)",
        Method::CtraUwb => "CTRA-filtered Pozyx",
    }
}

/// A row of the printed table: our key (case `None` = average over cases) and summary.
#[derive(Clone, Debug)]
pub struct TableRow {
    /// The method.
    pub method: Method,
    /// The case, or `None` for the average over both.
    pub case: Option<Case>,
    /// β (mm).
    pub beta_mm: Option<f64>,
    /// Reading of reboots.
    pub reading: Reading,
    /// Our figures.
    pub summary: Summary,
    /// The paper's figures, where it has them.
    pub paper: Option<[f64; 3]>,
}

/// Orders the experiment's rows like the paper's Table 1, then the extra rows.
pub fn table(rows: &[Row], averages: &[(Method, Summary)]) -> Vec<TableRow> {
    let mut out = Vec::new();
    let find = |m: Method, c: Case, b: Option<f64>, r: Reading| {
        rows.iter().find(|x| {
            x.key.method == m && x.key.case == c && x.key.beta_mm == b && x.key.reading == r
        })
    };
    let push = |m: Method, c: Case, b: Option<f64>, r: Reading, out: &mut Vec<TableRow>| {
        if let Some(x) = find(m, c, b, r) {
            out.push(TableRow {
                method: m,
                case: Some(c),
                beta_mm: b,
                reading: r,
                summary: x.summary.clone(),
                paper: paper_value(&x.key),
            });
        }
    };
    let betas: Vec<Option<f64>> = {
        let mut v: Vec<f64> = rows.iter().filter_map(|r| r.key.beta_mm).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.into_iter().map(Some).collect()
    };
    for &b in &betas {
        push(
            Method::SelfCorrective,
            Case::Worst,
            b,
            Reading::Paper,
            &mut out,
        );
    }
    for m in [Method::FusionAvg, Method::FusionDirect, Method::Vo] {
        for c in Case::ALL {
            push(m, c, None, Reading::Paper, &mut out);
        }
    }
    for (m, s) in averages {
        out.push(TableRow {
            method: *m,
            case: None,
            beta_mm: None,
            reading: Reading::Paper,
            summary: s.clone(),
            paper: paper_average(*m),
        });
    }
    for &b in &betas {
        push(
            Method::SelfCorrective,
            Case::Best,
            b,
            Reading::Paper,
            &mut out,
        );
    }
    for c in Case::ALL {
        for &b in &betas {
            push(Method::Hybrid, c, b, Reading::Paper, &mut out);
        }
    }
    for c in Case::ALL {
        for &b in &betas {
            push(Method::SelfCorrective, c, b, Reading::ClosedLoop, &mut out);
        }
    }
    for c in Case::ALL {
        for &b in &betas {
            push(Method::SelfCorrective, c, b, Reading::HoverAnchor, &mut out);
        }
    }
    out
}

fn f(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.2}"))
}

fn label(r: &TableRow) -> (String, String, String) {
    let mut name = paper_name(r.method).to_string();
    match r.reading {
        Reading::Paper => {}
        Reading::ClosedLoop => name.push_str(", closed loop"),
        Reading::HoverAnchor => name.push_str(", hover-anchored"),
    }
    let case = r.case.map_or("average", |c| c.name()).to_string();
    let beta = r.beta_mm.map_or_else(|| "–".into(), |b| format!("{b:.0}"));
    (name, case, beta)
}

/// The printed cells of a row; `paper` formats the paper's value shown beside ours.
fn cells(r: &TableRow, paper: impl Fn(f64) -> String) -> [String; 10] {
    let (name, case, beta) = label(r);
    let s = &r.summary;
    let p = |i: usize| r.paper.map_or_else(String::new, |v| paper(v[i]));
    [
        name,
        case,
        beta,
        format!("{}{}", f(s.stop_err_mean_mm), p(0)),
        format!("{}{}", f(s.stop_err_sd_mm), p(1)),
        format!("{}{}", f(s.rmse_path_mm), p(2)),
        f(s.detect_err_mean_mm),
        s.stop_within_pct
            .map_or_else(|| "–".into(), |v| format!("{v:.1}")),
        format!("{:.1}", s.restarts),
        format!("{:.1}", s.stops_missed),
    ]
}

/// The Table 1 analogue as markdown, ours beside the paper's; beyond the paper, the share
/// of the outputs at the stops within the mission's 5 cm of the truth
/// ([`scfuse_core::metrics::WITHIN_MM`]).
pub fn markdown(rows: &[TableRow]) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| method | case | β mm | stop err mean (paper) | stop err sd (paper) | path RMSE (paper) | detect err | at stops within 5 cm % | restarts | missed |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(t, "| {} |", cells(r, |v| format!(" ({v:.2})")).join(" | "));
    }
    t
}

/// `table.csv` (SPEC §13 columns, then `reading` and `stop_within_pct`, the mean share
/// of a run's hover-window outputs within 5 cm of the truth).
pub fn csv(rows: &[TableRow]) -> String {
    let mut t = String::from(
        "method,case,beta_mm,stop_err_mean_mm,stop_err_sd_mm,stop_bias_mm,detect_err_mean_mm,rmse_path_mm,rmse_truth_mm,restarts,stops_missed,reading,stop_within_pct\n",
    );
    for r in rows {
        let s = &r.summary;
        let _ = writeln!(
            t,
            "{},{},{},{},{:.3},{:.3},{},{}",
            r.method.name(),
            r.case.map_or("average", |c| c.name()),
            r.beta_mm.map_or_else(String::new, |b| format!("{b:.0}")),
            summary_cells(s).join(","),
            s.restarts,
            s.stops_missed,
            r.reading.name(),
            mm3(s.stop_within_pct)
        );
    }
    t
}

/// The identity columns of a trial's rows in `trials.csv` and `per_stop.csv`: the table
/// row it belongs to, the trial, and the seed of its flight, which `scfuse simulate --case
/// CASE --seed SEED` (with the demo's `--scenario`) writes again.
const TRIAL_HEAD: &str = "method,case,beta_mm,reading,trial,seed";

fn trial_cells(r: &RunResult, base_seed: u64) -> String {
    format!(
        "{},{},{},{},{},{}",
        r.key.method.name(),
        r.key.case.name(),
        r.key
            .beta_mm
            .map_or_else(String::new, |b| format!("{b:.0}")),
        r.key.reading.name(),
        r.trial,
        trial_seed(base_seed, r.key.case, r.trial)
    )
}

/// `s` as one word of a POSIX shell: as it is when it needs no quoting, else in single
/// quotes (the commands the reports name).
pub fn shell_word(s: &str) -> String {
    let plain = !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-./,:=+@%".contains(&b));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// `command` followed by each `(flag, path)` of `paths`, the path as one shell word: the
/// commands `demo`'s and `compare`'s reports name.
pub fn with_paths<'a>(
    mut command: String,
    paths: impl IntoIterator<Item = (&'a str, &'a std::path::PathBuf)>,
) -> String {
    for (flag, p) in paths {
        command.push(' ');
        command.push_str(flag);
        command.push(' ');
        command.push_str(&shell_word(&p.display().to_string()));
    }
    command
}

/// A number as a CSV cell (and a cell of `compare`'s and `tune`'s tables): 3 decimals,
/// no sign on what rounds to zero, empty where there is none.
pub fn mm3(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| {
        let s = format!("{v:.3}");
        // What rounds to zero is 0: a negated zero difference, or one of −1e−9 from rounding,
        // has no sign to show.
        match s.strip_prefix('-') {
            Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
            _ => s,
        }
    })
}

/// The SPEC §10 figures of `s` as [`mm3`] cells, in `table.csv`'s order (SPEC §13): stop
/// error mean, its sd, the stop bias, the detection error, the path and truth RMSE.
pub fn summary_cells(s: &Summary) -> [String; 6] {
    [
        s.stop_err_mean_mm,
        s.stop_err_sd_mm,
        s.stop_bias_mm,
        s.detect_err_mean_mm,
        s.rmse_path_mm,
        s.rmse_truth_mm,
    ]
    .map(mm3)
}

/// `demo`'s `trials.csv`: one row per table row and trial, that trial's SPEC §10 metrics
/// (the stop figures are means over its hovered stops), so that the table's means and
/// the β comparison can be taken again, or tested otherwise, from the trials themselves.
pub fn trials_csv(results: &[RunResult], base_seed: u64) -> String {
    let mut t = format!(
        "{TRIAL_HEAD},stop_err_mean_mm,stop_bias_mean_mm,detect_err_mean_mm,rmse_path_mm,rmse_truth_mm,restarts,stops_missed,vo_selected_pct,hovered_stops,stop_within_pct\n"
    );
    for r in results {
        let m = &r.metrics;
        let s = summarize(std::slice::from_ref(m));
        let _ = writeln!(
            t,
            "{},{},{},{},{},{},{},{},{},{},{}",
            trial_cells(r, base_seed),
            mm3(s.stop_err_mean_mm),
            mm3(s.stop_bias_mm),
            mm3(s.detect_err_mean_mm),
            mm3(m.rmse_path_mm),
            mm3(m.rmse_truth_mm),
            m.restarts,
            m.stops_missed,
            mm3(m.vo_selected_pct),
            m.per_stop.len(),
            mm3(m.within_pct[1])
        );
    }
    t
}

/// `demo`'s `per_stop.csv`: one row per table row, trial and hovered stop (SPEC §10's
/// per-stop figures, from which the table pools its mean and standard deviation).
pub fn per_stop_csv(results: &[RunResult], base_seed: u64) -> String {
    let mut t = format!("{TRIAL_HEAD},stop,stop_err_mm,stop_bias_mm,detect_err_mm,outputs\n");
    for r in results {
        let id = trial_cells(r, base_seed);
        for s in &r.metrics.per_stop {
            let _ = writeln!(
                t,
                "{id},{},{},{},{},{}",
                s.index,
                mm3(s.stop_err_mm),
                mm3(s.stop_bias_mm),
                mm3(s.detect_err_mm),
                s.n
            );
        }
    }
    t
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The three table cells of a paired comparison (`compare`'s rows against the first,
/// `tune`'s settings against the best): the mean difference and its standard error (mm, 3
/// decimals), and `yes` or `no` for whether a paired t-test at 95 % tells it from none;
/// empty where there is no comparison.
pub fn paired_cells(p: Option<scfuse_sim::experiment::Paired>) -> [String; 3] {
    [
        mm3(p.map(|p| p.mean_diff_mm)),
        mm3(p.and_then(|p| p.standard_error_mm)),
        p.and_then(|p| p.told_apart())
            .map_or_else(String::new, |t| if t { "yes" } else { "no" }.to_string()),
    ]
}

/// A figure of the report.
pub struct Figure {
    /// File stem (`fig4a_raw`).
    pub name: String,
    /// Title.
    pub title: String,
    /// What it shows and what to look for.
    pub caption: String,
    /// The SVG text.
    pub svg: String,
}

/// The style sheet of every report.
const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1180px;margin:0 auto;padding:1.2em;color:#222;line-height:1.45}\
table{border-collapse:collapse;font-size:0.9em;margin:0.8em 0}th,td{border:1px solid #ccc;padding:3px 7px}td{text-align:right}td:first-child,td:nth-child(2){text-align:left}\
th{background:#f3f3f3}.paper{color:#777}figure{margin:1.6em 0;border-top:1px solid #eee;padding-top:0.8em}figure svg{max-width:100%;height:auto;display:block}\
figcaption{font-size:0.92em;color:#444;max-width:62em}code{background:#f5f5f5;padding:0 3px}";

/// The start of a self-contained page titled `title`, up to its body.
fn page_head(title: &str) -> String {
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{}</title><style>{STYLE}</style></head><body>\n",
        esc(title)
    )
}

/// The figures, inline.
fn figures_html(h: &mut String, figures: &[Figure]) {
    for fig in figures {
        let _ = writeln!(
            h,
            "<figure id=\"{}\"><h3>{}</h3>\n{}\n<figcaption>{}</figcaption></figure>",
            fig.name,
            esc(&fig.title),
            fig.svg
                .trim_start_matches("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
                .trim(),
            esc(&fig.caption)
        );
    }
}

/// A self-contained page: a title, a paragraph, one table (`header`, then `rows` of cells
/// as text) and the figures inline (`scfuse compare --figures`).
pub fn page(
    title: &str,
    intro: &str,
    header: &[&str],
    rows: &[Vec<String>],
    figures: &[Figure],
) -> String {
    let mut h = page_head(title);
    let _ = writeln!(
        h,
        "<h1>{}</h1>\n<p>{}</p>\n<table><tr>",
        esc(title),
        esc(intro)
    );
    for c in header {
        let _ = write!(h, "<th>{}</th>", esc(c));
    }
    h.push_str("</tr>\n");
    for r in rows {
        let c: Vec<String> = r.iter().map(|c| esc(c)).collect();
        let _ = writeln!(h, "<tr><td>{}</td></tr>", c.join("</td><td>"));
    }
    h.push_str("</table>\n");
    figures_html(&mut h, figures);
    h.push_str("</body></html>\n");
    h
}

/// The self-contained HTML report.
pub fn html(
    rows: &[TableRow],
    figures: &[Figure],
    header: &str,
    notes: &[String],
    faults: &[MatrixRow],
    fault_text: &FaultText,
) -> String {
    let mut h = page_head("scfuse demo: Table 1 on the simulated lab testbed");
    let _ = writeln!(
        h,
        "<h1>scfuse: the paper's Table 1 on the simulated lab testbed</h1>\n<p>{}</p>",
        esc(header)
    );
    h.push_str("<h2>Table 1 analogue</h2>\n<p>Ours, with the paper's value in grey where it reports one (mm; stop error = mean instantaneous error over the hover windows, SPEC §10; beyond the paper, the share of the outputs in the hover windows within 5 cm of the truth, the mission's bound, averaged over the runs).</p>\n<table><tr><th>method</th><th>case</th><th>β mm</th><th>stop err mean</th><th>stop err sd</th><th>path RMSE</th><th>detect err</th><th>at stops within 5 cm %</th><th>restarts</th><th>missed</th></tr>\n");
    for r in rows {
        let mut c = cells(r, |v| format!(" <span class=\"paper\">({v:.2})</span>"));
        c[0] = esc(&c[0]);
        let _ = writeln!(h, "<tr><td>{}</td></tr>", c.join("</td><td>"));
    }
    h.push_str("</table>\n");
    if !notes.is_empty() {
        h.push_str("<h2>Reading the results</h2>\n<ul>\n");
        for n in notes {
            let _ = writeln!(h, "<li>{}</li>", esc(n));
        }
        h.push_str("</ul>\n");
    }
    if !faults.is_empty() {
        h.push_str("<h2>Fault matrix</h2>\n<p>");
        h.push_str(&esc(&fault_text.intro));
        h.push_str("</p>\n<table><tr>");
        for c in &fault_text.columns {
            let _ = write!(h, "<th>{}</th>", esc(c));
        }
        h.push_str("</tr>\n");
        for r in faults {
            let c: Vec<String> = fault_cells(r).iter().map(|c| esc(c)).collect();
            let _ = writeln!(h, "<tr><td>{}</td></tr>", c.join("</td><td>"));
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Figures</h2>\n");
    figures_html(&mut h, figures);
    h.push_str("</body></html>\n");
    h
}

/// The text around the fault matrix, for the report and the markdown.
pub struct FaultText {
    /// What the matrix shows.
    pub intro: String,
    /// The column headers.
    pub columns: [String; 11],
}

impl FaultText {
    /// For a matrix run with `beta_mm`, whose faults hit the stop of plan index `stop`
    /// (`scfuse_sim::fault::target_stop`) at `stop_mm`.
    pub fn new(beta_mm: f64, stop: usize, stop_mm: scfuse_core::P2) -> Self {
        let intro = format!(
            "self-corrective, β = {beta_mm} mm, simulated worst case; each fault hits stop {} ({:.0}, {:.0}) or the segment leaving it (SPEC §11 testbed, issue 7). \
             Stops: found / total; missed stops are all reported by a warning event. Stop error: SPEC §10 mean over hover windows, over all stops and at the two stops the fault reaches \
             (with its documented bound, asserted by a test; every fault is also bounded by {BOUND_ALL_STOPS_MM} mm over all stops and {BOUND_WORST_MM} mm worst). \
             Worst: largest |output − truth| anywhere in the flight. NaN: non-finite numbers in any output. Dropped: input samples refused and reported (non-finite or out of order).",
            stop + 1,
            stop_mm.x,
            stop_mm.y
        );
        let columns = [
            "fault".into(),
            "what".into(),
            "stops found".into(),
            "missed, warned".into(),
            "stop err mm".into(),
            format!("stops {}–{} err mm", stop + 1, stop + 2),
            "bound mm".into(),
            "worst err mm".into(),
            "NaN out".into(),
            "dropped in".into(),
            "restarts".into(),
        ];
        Self { intro, columns }
    }
}

fn fault_cells(r: &MatrixRow) -> [String; 11] {
    [
        r.name.to_string(),
        r.what.to_string(),
        format!("{}/{}", r.found, r.stops),
        format!("{}/{}", r.missed_warned, r.stops - r.found),
        format!("{:.2}", r.stop_err_mean_mm),
        format!("{:.2}", r.fault_stop_err_mm),
        format!("{:.0}", r.bound_mm),
        format!("{:.1}", r.worst_err_mm),
        r.nan_count.to_string(),
        r.dropped.to_string(),
        r.restarts.to_string(),
    ]
}

/// The fault matrix as a markdown table.
pub fn fault_markdown(rows: &[MatrixRow], text: &FaultText) -> String {
    let mut s = String::new();
    let cols = &text.columns;
    let _ = writeln!(s, "| {} |", cols.join(" | "));
    let _ = writeln!(s, "|{}", "---|".repeat(cols.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", fault_cells(r).join(" | "));
    }
    s
}

/// The fault matrix as CSV.
pub fn fault_csv(rows: &[MatrixRow]) -> String {
    let mut s = String::from(
        "fault,trials,stops,found,missed_warned,stop_err_mean_mm,fault_stop_err_mm,worst_err_mm,nan_count,dropped,restarts\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.3},{:.3},{:.3},{},{},{}",
            r.name,
            r.trials,
            r.stops,
            r.found,
            r.missed_warned,
            r.stop_err_mean_mm,
            r.fault_stop_err_mm,
            r.worst_err_mm,
            r.nan_count,
            r.dropped,
            r.restarts
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::mm3;

    #[test]
    fn a_cell_that_rounds_to_zero_has_no_sign() {
        assert_eq!(mm3(Some(-0.0)), "0.000");
        assert_eq!(mm3(Some(-1e-9)), "0.000");
        assert_eq!(mm3(Some(-0.0006)), "-0.001");
        assert_eq!(mm3(Some(-12.5)), "-12.500");
        assert_eq!(mm3(Some(2.71249)), "2.712");
        assert_eq!(mm3(None), "");
    }
}
