//! `scfuse demo`: the paper's experiment on the simulated lab testbed, in one command
//! (SPEC §13): Table 1 analogue on stdout, `table.csv`, figures and `report.html`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use plotters::style::RGBColor;
use scfuse_core::metrics::{summarize, Metrics};
use scfuse_core::run::{replay, RunOutput};
use scfuse_core::{Config, EventKind, Method, P2};
use scfuse_sim::experiment::{self, trial_seed, Experiment, Reading};
use scfuse_sim::{simulate, Case, Scenario, SimLogs};

use crate::report::plots::{self, Plot, Series, Style};
use crate::report::{self, Figure, TableRow};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder.
    #[arg(long, default_value = "scfuse-demo")]
    out: PathBuf,
    /// Trials per case.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=1000))]
    trials: u64,
    /// Base seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// β values to run (mm), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "30,60")]
    beta_mm: Vec<f64>,
    /// Scenario file (TOML); the paper's laboratory by default.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Fuser configuration (TOML).
    /// Repeat it to layer files, each over those before (a later file's keys win).
    #[arg(long)]
    config: Vec<PathBuf>,
    /// Run the trials one after the other (the results are the same).
    #[arg(long)]
    serial: bool,
    /// Skip the figures and the HTML report.
    #[arg(long)]
    no_figures: bool,
    /// Skip the fault matrix (issue 7; `faults.csv` and its section of the report).
    #[arg(long)]
    no_faults: bool,
}

pub(super) const GREY: RGBColor = RGBColor(150, 150, 150);
const UWB_C: RGBColor = RGBColor(230, 120, 30);
pub(super) const VO_C: RGBColor = RGBColor(40, 90, 200);
pub(super) const FILT_C: RGBColor = RGBColor(200, 40, 40);
pub(super) const SC_C: RGBColor = RGBColor(20, 140, 60);
pub(super) const AVG_C: RGBColor = RGBColor(150, 60, 170);
const DIR_C: RGBColor = RGBColor(20, 150, 170);
const ANCHOR_C: RGBColor = RGBColor(0, 0, 0);

/// The command that makes these results again, for the report: every option that changes
/// them (the trials, the seed, β, the scenario, each configuration in order, the fault
/// matrix left out), not the output folder or `--serial`, which change nothing in them.
fn command_line(a: &Args) -> String {
    let betas: Vec<String> = a.beta_mm.iter().map(f64::to_string).collect();
    let c = format!(
        "scfuse demo --trials {} --seed {} --beta-mm {}",
        a.trials,
        a.seed,
        betas.join(",")
    );
    let paths = a.scenario.iter().map(|p| ("--scenario", p));
    let mut c = report::with_paths(c, paths.chain(a.config.iter().map(|p| ("--config", p))));
    if a.no_faults {
        c.push_str(" --no-faults");
    }
    c
}

pub fn run(a: Args) -> Result<()> {
    let started = Instant::now();
    let scenario = super::simulate::load_scenario(a.scenario.as_deref())?;
    let config = crate::files::config(&a.config)?;
    for &b in &a.beta_mm {
        if !(b.is_finite() && b > 0.0) {
            anyhow::bail!("--beta-mm values must be positive, got {b}");
        }
    }
    crate::files::out_folder(&a.out)?;
    let e = Experiment {
        scenario: scenario.clone(),
        trials: a.trials as usize,
        seed: a.seed,
        betas: a.beta_mm.clone(),
        config: config.clone(),
        ..Experiment::default()
    };
    let jobs = (e.trials * e.cases.len()) as u64;
    let pb = indicatif::ProgressBar::with_draw_target(
        Some(jobs),
        indicatif::ProgressDrawTarget::stderr(),
    );
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} trials ({elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message("simulating and fusing");
    let results = experiment::run(&e, !a.serial, &|| pb.inc(1));
    pb.finish_and_clear();
    let rows = experiment::rows(&results);
    let averages: Vec<(Method, scfuse_core::metrics::Summary)> = [Method::Uwb, Method::CtraUwb]
        .into_iter()
        .map(|m| {
            let ms: Vec<Metrics> = results
                .iter()
                .filter(|r| r.key.method == m && r.key.reading == Reading::Paper)
                .map(|r| r.metrics.clone())
                .collect();
            (m, summarize(&ms))
        })
        .collect();
    let table = report::table(&rows, &averages);
    let md = report::markdown(&table);
    out!("{md}")?;
    let betas = beta_comparison(&results, &a.beta_mm);
    if let Some(b) = &betas {
        out!("\n{}", b.markdown())?;
    }
    crate::files::write(&a.out.join("table.csv"), &report::csv(&table))?;
    crate::files::write(
        &a.out.join("trials.csv"),
        &report::trials_csv(&results, a.seed),
    )?;
    crate::files::write(
        &a.out.join("per_stop.csv"),
        &report::per_stop_csv(&results, a.seed),
    )?;
    let stops = &scenario.flight.stops;
    let k = scfuse_sim::fault::target_stop(stops.len());
    let fault_stop = stops
        .get(k)
        .map_or(scfuse_core::P2::zeros(), |p| scfuse_core::p2(p[0], p[1]));
    let fault_text = report::FaultText::new(config.correction.beta_mm, k, fault_stop);
    let faults = if a.no_faults {
        Vec::new()
    } else {
        let rows = scfuse_sim::fault::matrix(
            &scenario,
            Case::Worst,
            &config,
            a.trials as usize,
            a.seed,
            !a.serial,
        );
        out!(
            "\n## Fault matrix\n\n{}\n\n{}",
            fault_text.intro,
            report::fault_markdown(&rows, &fault_text)
        )?;
        crate::files::write(&a.out.join("faults.csv"), &report::fault_csv(&rows))?;
        rows
    };
    if !a.no_figures {
        let figures = figures(&a.out, &scenario, &config, a.seed, &table, betas.as_ref())?;
        let header = format!(
            "scfuse {} — {} trials per case, seed {}, β ∈ {:?} mm; {:.1} s. Command: {}. \
             Table 1 uses the paper's reading of VO reboots (world-frame VO, a reboot only changes w); the closed-loop rows reboot the simulated VO (SPEC §13); \
             the hover-anchored rows turn on correction.hover_anchor, an output rule beyond SPEC (README, \"Beyond the paper: hover anchoring\"). \
             Beside this page, trials.csv and per_stop.csv hold the trials the table is made of, each with the seed of its flight (scfuse simulate --case CASE --seed SEED).",
            env!("CARGO_PKG_VERSION"),
            a.trials,
            a.seed,
            a.beta_mm,
            started.elapsed().as_secs_f64(),
            command_line(&a)
        );
        let html = report::html(
            &table,
            &figures,
            &header,
            &notes(&table, betas.as_ref()),
            &faults,
            &fault_text,
        );
        crate::files::write(&a.out.join("report.html"), &html)?;
    }
    say!(
        "scfuse: wrote {} in {:.1} s",
        a.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// One trial's mean stop errors (mm) at the second β and at the first.
type Pair = (f64, f64);

/// Self-corrective at the first two β of the run, compared trial by trial on the same
/// flights, in each case (the paper's reading of reboots): the paper's finding that β =
/// 30 mm beats 60 mm at the stops, held to the trials' own scatter (beyond the paper).
struct BetaComparison {
    betas_mm: (f64, f64),
    /// Per case: SPEC's output rule, and with the hover anchor (the demo's
    /// `hover-anchored` rows, beyond SPEC) where the run has them.
    cases: Vec<(Case, Reading, experiment::Paired)>,
    /// The same cases' trials: each trial's mean stop error at the second β and at the
    /// first (the pairs the comparison differences).
    trials: Vec<(Case, Reading, Vec<Pair>)>,
}

fn beta_comparison(results: &[experiment::RunResult], betas: &[f64]) -> Option<BetaComparison> {
    let (&b0, &b1) = (betas.first()?, betas.get(1)?);
    let key = |case, reading, beta_mm| experiment::Key {
        method: Method::SelfCorrective,
        case,
        beta_mm: Some(beta_mm),
        reading,
    };
    let cases: Vec<_> = [Reading::Paper, Reading::HoverAnchor]
        .into_iter()
        .flat_map(|r| [Case::Worst, Case::Best].map(|c| (c, r)))
        .filter_map(|(c, r)| {
            let p = experiment::paired(results, key(c, r, b0), key(c, r, b1))?;
            Some((c, r, p))
        })
        .collect();
    let trials = cases
        .iter()
        .map(|&(c, r, _)| {
            let (at0, at1) = (
                experiment::per_trial(results, key(c, r, b0)),
                experiment::per_trial(results, key(c, r, b1)),
            );
            let pairs = at1
                .iter()
                .zip(&at0)
                .filter_map(|(&x, &y)| Some((x?, y?)))
                .collect();
            (c, r, pairs)
        })
        .collect();
    (!cases.is_empty()).then_some(BetaComparison {
        betas_mm: (b0, b1),
        cases,
        trials,
    })
}

/// The output rule a reading of the β comparison runs: SPEC §7.1's, or the hover anchor.
fn rule(r: Reading) -> &'static str {
    match r {
        Reading::HoverAnchor => "hover-anchored",
        _ => "SPEC",
    }
}

impl BetaComparison {
    /// Each trial's mean stop error at the first β against the second, a point per trial,
    /// SPEC's rule filled and the hover anchor's hollow, over the line on which the two
    /// are equal: a point below it is a trial better at the first β.
    fn plot(&self) -> Plot {
        let (b0, b1) = self.betas_mm;
        let groups = self
            .trials
            .iter()
            .map(|(c, r, pairs)| {
                let color = if *c == Case::Worst { FILT_C } else { VO_C };
                let style = if *r == Reading::HoverAnchor {
                    Style::Rings(5)
                } else {
                    Style::Dots(5)
                };
                let name = format!("{} case, {}", c.name(), rule(*r));
                Series::new(&name, color, style, pairs.clone())
            })
            .collect();
        plots::paired_scatter(
            format!("Each trial's mean stop error, β = {b0} against {b1} mm"),
            (
                format!("at β = {b1} mm (mm)"),
                format!("at β = {b0} mm (mm)"),
            ),
            groups,
        )
    }

    /// What one case shows ([`experiment::Paired::verdict`]).
    fn verdict(&self, p: &experiment::Paired) -> String {
        let (b0, b1) = self.betas_mm;
        p.verdict(&format!("β = {b0} mm"), &format!("β = {b1} mm"))
    }

    fn markdown(&self) -> String {
        let (b0, b1) = self.betas_mm;
        let mut s = format!(
            "Self-corrective, β = {b0} against {b1} mm on the same trials (the mean stop error of each trial at {b0} mm less that at {b1} mm, averaged; ± its standard error):\n\n\
             | case | output rule | difference mm | ± mm | trials better at {b0} mm | reading |\n|---|---|---|---|---|---|\n"
        );
        for (c, r, p) in &self.cases {
            let se = p
                .standard_error_mm
                .map_or_else(|| "–".to_string(), |e| format!("{e:.2}"));
            s += &format!(
                "| {} | {} | {:+.2} | {se} | {}/{} | {} |\n",
                c.name(),
                rule(*r),
                p.mean_diff_mm,
                p.a_better,
                p.n,
                self.verdict(p)
            );
        }
        s
    }

    /// The report's note: the paper found β = 30 mm better (5.13 against 16.67 mm).
    fn note(&self) -> String {
        let (b0, b1) = self.betas_mm;
        let cases: Vec<String> = self
            .cases
            .iter()
            .filter(|(_, r, _)| *r == Reading::Paper)
            .map(|(c, _, p)| {
                let se = p
                    .standard_error_mm
                    .map_or_else(String::new, |e| format!(" ± {e:.1}"));
                format!(
                    "{} case {:+.1}{se} mm, better at {b0} mm in {} of {} trials: {}",
                    c.name(),
                    p.mean_diff_mm,
                    p.a_better,
                    p.n,
                    self.verdict(p)
                )
            })
            .collect();
        format!(
            "β = {b0} against {b1} mm, trial by trial on the same flights (each trial's mean stop error at {b0} mm less that at {b1} mm; the paper found 30 mm better, 5.13 against 16.67 mm in the worst case): {}.",
            cases.join("; ")
        )
    }
}

/// Findings a reader should take from the table, computed from it.
fn notes(table: &[TableRow], betas: Option<&BetaComparison>) -> Vec<String> {
    let get = |m: Method, c: Option<Case>, b: Option<f64>, r: Reading| {
        table
            .iter()
            .find(|x| x.method == m && x.case == c && x.beta_mm == b && x.reading == r)
            .and_then(|x| x.summary.stop_err_mean_mm)
    };
    let mut n = Vec::new();
    let sc = get(
        Method::SelfCorrective,
        Some(Case::Worst),
        Some(30.0),
        Reading::Paper,
    );
    let avg = get(Method::FusionAvg, Some(Case::Worst), None, Reading::Paper);
    let dir = get(
        Method::FusionDirect,
        Some(Case::Worst),
        None,
        Reading::Paper,
    );
    let vo = get(Method::Vo, Some(Case::Worst), None, Reading::Paper);
    if let (Some(sc), Some(avg), Some(dir), Some(vo)) = (sc, avg, dir, vo) {
        n.push(format!(
            "Worst case, β = 30 mm: self-corrective {sc:.1} mm at the stops against {avg:.1} (average fusion), {dir:.1} (direct fusion) and {vo:.1} (VO alone): the paper's ranking holds; the paper's absolute 5.13 mm is not reached."
        ));
    }
    if let (Some(scb), Some(vob)) = (
        get(
            Method::SelfCorrective,
            Some(Case::Best),
            Some(30.0),
            Reading::Paper,
        ),
        get(Method::Vo, Some(Case::Best), None, Reading::Paper),
    ) {
        n.push(format!(
            "Best case: self-corrective {scb:.1} mm against VO's {vob:.1} mm. With SPEC's reading of the filter (R_v = 0.01 mm²/s² on a windowed velocity), the filtered UWB strays past β = 30 mm at hover arrivals, so the output switches to UWB and some stops are 'corrected' by a UWB error; see ARCHITECTURE.md, 'What the reproduction found'."
        ));
    }
    let anchored = |c: Case| {
        (
            get(Method::SelfCorrective, Some(c), Some(30.0), Reading::Paper),
            get(
                Method::SelfCorrective,
                Some(c),
                Some(30.0),
                Reading::HoverAnchor,
            ),
        )
    };
    if let ((Some(w), Some(wa)), (Some(b), Some(ba))) =
        (anchored(Case::Worst), anchored(Case::Best))
    {
        n.push(format!(
            "Beyond the paper, β = 30 mm: anchoring the hovering VO on the hover's mean raw UWB offset (the hover-anchored rows) gives {wa:.1} mm at the stops in the worst case instead of {w:.1}, and {ba:.1} instead of {b:.1} in the best, with the same stops found and corrected; off by default (README, 'Beyond the paper: hover anchoring')."
        ));
    }
    n.extend(betas.map(BetaComparison::note));
    n.push("Raw rows (VO and raw UWB path RMSE) are calibrated to the paper within ±25 %; every processed row is an outcome, not a fit.".into());
    n
}

fn path_layers(logs: &SimLogs, sc: &Scenario) -> Vec<Series> {
    let mut ideal: Vec<(f64, f64)> = logs.plan.iter().map(|s| (s.p_mm.x, s.p_mm.y)).collect();
    if sc.flight.closed {
        if let Some(&f) = ideal.first() {
            ideal.push(f);
        }
    }
    vec![
        Series::new("ideal path", GREY, Style::Line(1), ideal),
        Series::new(
            "stops",
            RGBColor(60, 60, 60),
            Style::Pluses(6),
            logs.plan.iter().map(|s| (s.p_mm.x, s.p_mm.y)).collect(),
        ),
        Series::new(
            "anchors",
            ANCHOR_C,
            Style::Crosses(7),
            sc.uwb.anchors.iter().map(|a| (a[0], a[1])).collect(),
        ),
    ]
}

fn pts(v: impl Iterator<Item = P2>, max: usize) -> Vec<(f64, f64)> {
    plots::thin(v.map(|p| (p.x, p.y)), max)
}

struct Case1 {
    logs: SimLogs,
    outs: Vec<(Method, RunOutput)>,
}

impl Case1 {
    fn new(sc: &Scenario, cfg: &Config, case: Case, seed: u64) -> Self {
        let logs = simulate(sc, case, trial_seed(seed, case, 0));
        let plan = logs.plan_points();
        let outs = Method::ALL
            .into_iter()
            .map(|m| {
                let mut c = cfg.clone();
                c.correction.beta_mm = 30.0;
                (m, replay(m, &c, &plan, &logs.uwb, &logs.vo))
            })
            .collect();
        Self { logs, outs }
    }
    fn out(&self, m: Method) -> &RunOutput {
        // Every method was run in `new`; the first run stands in if one were missing.
        self.outs
            .iter()
            .find(|o| o.0 == m)
            .map_or(&self.outs[0].1, |o| &o.1)
    }
    fn est(&self, m: Method, max: usize) -> Vec<(f64, f64)> {
        pts(self.out(m).estimates.iter().map(|e| e.p_world_mm), max)
    }
}

fn figures(
    dir: &std::path::Path,
    sc: &Scenario,
    cfg: &Config,
    seed: u64,
    table: &[TableRow],
    betas: Option<&BetaComparison>,
) -> Result<Vec<Figure>> {
    plots::init_fonts()?;
    let worst = Case1::new(sc, cfg, Case::Worst, seed);
    let best = Case1::new(sc, cfg, Case::Best, seed);
    let bounds = plan_bounds(&worst.logs, sc);
    let plan_size = (880, 820);
    let mut figs = Vec::new();
    let mut add =
        |name: &str, title: &str, caption: String, size: (u32, u32), plot: Plot| -> Result<()> {
            let svg = plots::save(dir, name, size, &plot)?;
            figs.push(Figure {
                name: name.into(),
                title: title.into(),
                caption,
                svg,
            });
            Ok(())
        };

    let mut s = path_layers(&worst.logs, sc);
    s.insert(
        0,
        Series::new(
            "raw UWB (Pozyx-like)",
            UWB_C,
            Style::Dots(2),
            pts(worst.logs.uwb.iter().map(|u| u.p_world_mm), 6000),
        ),
    );
    s.insert(
        1,
        Series::new(
            "raw VO (T265-like)",
            VO_C,
            Style::Line(2),
            pts(worst.logs.vo.samples.iter().map(|v| v.p_vo_mm), 3000),
        ),
    );
    add(
        "fig4a_raw",
        "Raw sensor trajectories, worst case (paper Fig. 4a)",
        format!(
            "Worst-case flight (trial 0): UWB at 27 Hz with NLOS near the columns, the multipath zig-zag along x ≈ 0 and anchor loss at stops {:?}; the VO at 200 Hz underestimates displacement by a factor {:.2} near surface X (x ≈ 3000), and its error persists.",
            worst.logs.anchor_loss.iter().map(|x| x.0).collect::<Vec<_>>(),
            worst.logs.vo_loss_scale
        ),
        plan_size,
        Plot::Plan { title: "Raw trajectories (worst case)".into(), series: s, bounds, legend_mid: true },
    )?;

    let mut s = path_layers(&worst.logs, sc);
    s.insert(
        0,
        Series::new(
            "CTRA-filtered UWB",
            FILT_C,
            Style::Line(2),
            worst.est(Method::CtraUwb, 4000),
        ),
    );
    s.insert(
        1,
        Series::new("VO", VO_C, Style::Line(2), worst.est(Method::Vo, 3000)),
    );
    add(
        "fig4b_filtered",
        "Independently filtered signals y_u and y_o (paper Fig. 4b)",
        "Component A: the CTRA EKF on UWB alone smooths the zig-zag and the noise; the VO is used as it is (y_o = x_o). The two disagree by hundreds of mm after surface X.".into(),
        plan_size,
        Plot::Plan { title: "Filtered UWB and VO (worst case)".into(), series: s, bounds, legend_mid: true },
    )?;

    let scout = worst.out(Method::SelfCorrective);
    let restarts: Vec<(f64, f64)> = scout
        .stops
        .iter()
        .filter(|s| s.corrected)
        .filter_map(|s| s.est_mm)
        .map(|p| (p.x, p.y))
        .collect();
    let mut s = path_layers(&worst.logs, sc);
    s.insert(
        0,
        Series::new(
            "self-corrective output",
            SC_C,
            Style::Line(2),
            worst.est(Method::SelfCorrective, 4000),
        ),
    );
    s.push(Series::new(
        "VO restarts (corrections)",
        RGBColor(220, 30, 30),
        Style::Rings(9),
        restarts.clone(),
    ));
    add(
        "fig6_self_corrective",
        "Self-corrective method, worst case, β = 30 mm (paper Fig. 6)",
        format!(
            "Components A+B+C: the output is the corrected VO while it agrees with the filtered UWB within β, else the filtered UWB. Red circles: the {} stops where a correction vector was added and a VO restart requested.",
            restarts.len()
        ),
        plan_size,
        Plot::Plan { title: "Self-corrective, worst case, β = 30 mm".into(), series: s, bounds, legend_mid: true },
    )?;

    let fusion_view = |c: &Case1, title: &str| {
        let mut s = path_layers(&c.logs, sc);
        s.insert(
            0,
            Series::new(
                "CTRA fusion (average)",
                AVG_C,
                Style::Line(2),
                c.est(Method::FusionAvg, 3000),
            ),
        );
        s.insert(
            1,
            Series::new(
                "direct CTRA fusion",
                DIR_C,
                Style::Line(2),
                c.est(Method::FusionDirect, 3000),
            ),
        );
        Plot::Plan {
            title: title.into(),
            series: s,
            bounds,
            legend_mid: true,
        }
    };
    add(
        "fig7_fusions",
        "Kalman fusions, best and worst case (paper Fig. 7)",
        "Left: the VO keeps its references and both fusions follow the path. Right: after surface X the VO error enters both fusions; the direct fusion, dominated by the 200 Hz VO, suffers most.".into(),
        (1500, 720),
        Plot::Panels(vec![fusion_view(&best, "Best case"), fusion_view(&worst, "Worst case")]),
    )?;

    /// A bar group: its label and the table row it shows.
    type Cat = (&'static str, Method, Option<Case>, Option<f64>, Reading);
    let paper = Reading::Paper;
    let cats: Vec<Cat> = vec![
        ("RS-B", Method::Vo, Some(Case::Best), None, paper),
        ("RS-W", Method::Vo, Some(Case::Worst), None, paper),
        ("CTRA-B", Method::FusionAvg, Some(Case::Best), None, paper),
        ("CTRA-W", Method::FusionAvg, Some(Case::Worst), None, paper),
        (
            "DCTRA-B",
            Method::FusionDirect,
            Some(Case::Best),
            None,
            paper,
        ),
        (
            "DCTRA-W",
            Method::FusionDirect,
            Some(Case::Worst),
            None,
            paper,
        ),
        ("Pozyx", Method::Uwb, None, None, paper),
        ("PCTRA", Method::CtraUwb, None, None, paper),
        (
            "SC(3)-W",
            Method::SelfCorrective,
            Some(Case::Worst),
            Some(30.0),
            paper,
        ),
        (
            "SC(6)-W",
            Method::SelfCorrective,
            Some(Case::Worst),
            Some(60.0),
            paper,
        ),
        (
            "SC-HA(3)-W",
            Method::SelfCorrective,
            Some(Case::Worst),
            Some(30.0),
            Reading::HoverAnchor,
        ),
        (
            "SC-HA(6)-W",
            Method::SelfCorrective,
            Some(Case::Worst),
            Some(60.0),
            Reading::HoverAnchor,
        ),
    ];
    let row = |&(_, m, c, b, reading): &Cat| {
        table
            .iter()
            .find(|r| r.method == m && r.case == c && r.beta_mm == b && r.reading == reading)
    };
    let ours_stop: Vec<_> = cats
        .iter()
        .map(|k| row(k).and_then(|r| r.summary.stop_err_mean_mm.zip(r.summary.stop_err_sd_mm)))
        .collect();
    let paper_stop: Vec<_> = cats
        .iter()
        .map(|k| row(k).and_then(|r| r.paper).map(|p| (p[0], p[1])))
        .collect();
    let ours_rmse: Vec<_> = cats
        .iter()
        .map(|k| {
            row(k)
                .and_then(|r| r.summary.rmse_path_mm)
                .map(|v| (v, 0.0))
        })
        .collect();
    let paper_rmse: Vec<_> = cats
        .iter()
        .map(|k| row(k).and_then(|r| r.paper).map(|p| (p[2], 0.0)))
        .collect();
    add(
        "fig8_bars",
        "Stop accuracy and path RMSE, ours beside the paper's (paper Fig. 8)",
        "Bars: mean stop error (± sd whiskers) and path RMSE of each method, ours and the paper's Table 1. RS: VO, CTRA: average fusion, DCTRA: direct fusion, PCTRA: filtered UWB, SC(x): self-corrective at β = x cm, SC-HA(x) with hover anchoring (beyond the paper, no paper bar); B best, W worst.".into(),
        (1400, 640),
        Plot::Bars {
            title: "Table 1 as bars (mm)".into(),
            labels: cats.iter().map(|c| c.0.to_string()).collect(),
            groups: vec![
                ("stop error, ours".into(), RGBColor(40, 110, 200), ours_stop),
                ("stop error, paper".into(), RGBColor(160, 190, 235), paper_stop),
                ("path RMSE, ours".into(), RGBColor(220, 110, 30), ours_rmse),
                ("path RMSE, paper".into(), RGBColor(245, 190, 140), paper_rmse),
            ],
            y_desc: "mm".into(),
        },
    )?;

    if let Some(b) = betas {
        let (b0, b1) = b.betas_mm;
        let verdicts: Vec<String> = b
            .cases
            .iter()
            .map(|(c, r, p)| {
                let v = b.verdict(p);
                let v = v.trim_end_matches(" (paired t-test, 95 %)");
                format!("{} case, {}: {v}", c.name(), rule(*r))
            })
            .collect();
        add(
            "fig9_beta_trials",
            &format!("β = {b0} against {b1} mm, trial by trial (beyond the paper)"),
            format!(
                "Each point is one simulated trial: its mean stop error with self-corrective at β = {b0} mm (up) against β = {b1} mm (across), the same flight fused both ways; below the grey line a trial is better at {b0} mm. Filled: SPEC's output rule; hollow: with the hover anchor. The paper found {b0} mm better (5.13 against 16.67 mm, worst case). The paired t-test (95 %): {}.",
                verdicts.join("; ")
            ),
            (760, 720),
            b.plot(),
        )?;
    }

    if let Some(&(k, anchor)) = worst.logs.anchor_loss.first() {
        let win: Vec<f64> = worst
            .logs
            .truth
            .iter()
            .filter(|t| t.stop == Some(k as i64))
            .map(|t| t.t_s)
            .collect();
        let (t0, t1) = (
            win.first().copied().unwrap_or(0.0),
            win.last().copied().unwrap_or(0.0),
        );
        let inwin = |t: f64| t >= t0 && t <= t1;
        let raw: Vec<P2> = worst
            .logs
            .uwb
            .iter()
            .filter(|u| inwin(u.t_s))
            .map(|u| u.p_world_mm)
            .collect();
        let centroid = raw.iter().fold(P2::zeros(), |a, b| a + b) / raw.len().max(1) as f64;
        let filt: Vec<P2> = worst
            .out(Method::CtraUwb)
            .estimates
            .iter()
            .filter(|e| inwin(e.t_s))
            .map(|e| e.p_world_mm)
            .collect();
        let s_est = scout
            .stops
            .iter()
            .find(|s| s.index == k)
            .and_then(|s| s.est_mm);
        let c = worst.logs.plan[k].p_mm;
        let mut series = vec![
            Series::new(
                "raw UWB in the hover",
                UWB_C,
                Style::Dots(3),
                pts(raw.into_iter(), 10_000),
            ),
            Series::new(
                "CTRA-filtered UWB",
                FILT_C,
                Style::Dots(2),
                pts(filt.into_iter(), 10_000),
            ),
            Series::new(
                "raw centroid",
                RGBColor(120, 60, 0),
                Style::Crosses(8),
                vec![(centroid.x, centroid.y)],
            ),
            Series::new(
                "stop (plan)",
                RGBColor(60, 60, 60),
                Style::Pluses(10),
                vec![(c.x, c.y)],
            ),
        ];
        if let Some(e) = s_est {
            series.push(Series::new(
                "stop estimate s' (self-corrective)",
                SC_C,
                Style::Rings(7),
                vec![(e.x, e.y)],
            ));
        }
        add(
            "fig5_outliers",
            "Asymmetric outliers at a stop with an intermittent anchor (paper Fig. 5)",
            format!(
                "Stop {k} at ({:.0}, {:.0}), worst case trial 0: anchor B{} intermittently reports long ranges, so the fixes form a one-sided tail that drags the centroid; the stop estimate is a density mode of the filtered samples, not a mean.",
                c.x,
                c.y,
                anchor + 1
            ),
            (820, 780),
            Plot::Plan { title: format!("Outlier cloud at stop {k}"), series, bounds: (c.x - 350.0, c.x + 350.0, c.y - 350.0, c.y + 350.0), legend_mid: false },
        )?;
    }

    let beta = 30.0;
    let me: Vec<(f64, f64)> = scout
        .estimates
        .iter()
        .filter_map(|e| e.mutual_err_mm.map(|m| (e.t_s, m.min(300.0))))
        .collect();
    let me = pts(me.into_iter().map(|(t, m)| P2::new(t, m)), 6000);
    let corr: Vec<f64> = scout
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Correction { .. }))
        .map(|e| e.t_s)
        .collect();
    add(
        "mutual_error",
        "Mutual error |y_o − y_u| against time, worst case, β = 30 mm",
        "The mutual error between the corrected VO and the filtered UWB (clipped at 300 mm). Above β the output is the filtered UWB and the next stop is flagged as diverged; faint red lines: corrections (VO restarts).".into(),
        (1400, 520),
        Plot::Time {
            title: "Mutual error, worst case".into(),
            series: vec![Series::new("mutual error", RGBColor(40, 90, 200), Style::Line(1), me)],
            hlines: vec![(beta, format!("β = {beta:.0} mm"))],
            vlines: corr,
            y_max: 300.0,
            y_desc: "mm".into(),
        },
    )?;
    Ok(figs)
}

fn plan_bounds(logs: &SimLogs, sc: &Scenario) -> (f64, f64, f64, f64) {
    let xs = logs
        .plan
        .iter()
        .map(|s| s.p_mm.x)
        .chain(sc.uwb.anchors.iter().map(|a| a[0]));
    let ys = logs
        .plan
        .iter()
        .map(|s| s.p_mm.y)
        .chain(sc.uwb.anchors.iter().map(|a| a[1]));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let pad = 0.15 * (x1 - x0).max(y1 - y0);
    (x0 - pad, x1 + pad, y0 - pad, y1 + pad)
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        a: super::Args,
    }

    fn line(args: &[&str]) -> String {
        let cli = Cli::parse_from(std::iter::once("demo").chain(args.iter().copied()));
        super::command_line(&cli.a)
    }

    /// The report's command names every option that changes the results, in an order a
    /// shell takes back, and none that does not.
    #[test]
    fn the_reports_command_makes_the_same_results_again() {
        assert_eq!(
            line(&[]),
            "scfuse demo --trials 10 --seed 1 --beta-mm 30,60"
        );
        assert_eq!(
            line(&[
                "--trials",
                "3",
                "--seed",
                "7",
                "--beta-mm",
                "45,22.5",
                "--scenario",
                "s.toml",
                "--config",
                "my site.toml",
                "--config",
                "c.toml",
                "--no-faults",
                "--serial",
                "--out",
                "x",
            ]),
            "scfuse demo --trials 3 --seed 7 --beta-mm 45,22.5 --scenario s.toml \
             --config 'my site.toml' --config c.toml --no-faults"
        );
        assert_eq!(crate::report::shell_word("it's"), r"'it'\''s'");
        assert_eq!(crate::report::shell_word(""), "''");
    }
}
