//! `scfuse tune`: a grid over α, β, γ, K1, K2, the Q/R readings, k_sig, the §5 window,
//! hover anchoring and the gross-fix gate, scored on simulated trials or on logs with truth (SPEC §13); a ranked
//! CSV, heatmaps and the best settings.

use std::fmt::Write;
use std::path::PathBuf;

use anyhow::{bail, Result};
use scfuse_core::config::{InitCourse, MotionModel, NoiseOrder};
use scfuse_sim::experiment::{paired_values, Paired};
use scfuse_sim::tune::{self, off_or, Criterion, Flights, Grid, Scored};
use scfuse_sim::Case;

use crate::report::mm3;
use crate::report::plots::{self, Plot, Series, Style};
use plotters::style::RGBColor;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ModelArg {
    Ctra,
    Paper,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum OrderArg {
    Paper,
    Notebook,
}

/// `--init-course`: `ekf.init_course`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum CourseArg {
    /// SPEC §4: ψ = 0.
    Zero,
    /// Beyond SPEC: none until §5 measures one.
    Unknown,
}

impl From<CourseArg> for InitCourse {
    fn from(c: CourseArg) -> Self {
        match c {
            CourseArg::Zero => InitCourse::Zero,
            CourseArg::Unknown => InitCourse::Unknown,
        }
    }
}

/// `--rank-by`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum RankArg {
    /// The lowest mean stop error, then path RMSE (the paper's criterion).
    StopErr,
    /// The highest share of the outputs at the stops within 5 cm of the truth, then the
    /// lowest mean stop error.
    Within,
}

impl From<RankArg> for Criterion {
    fn from(r: RankArg) -> Self {
        match r {
            RankArg::StopErr => Criterion::StopErr,
            RankArg::Within => Criterion::Within,
        }
    }
}

impl From<ModelArg> for MotionModel {
    fn from(m: ModelArg) -> Self {
        match m {
            ModelArg::Ctra => MotionModel::Ctra,
            ModelArg::Paper => MotionModel::Paper,
        }
    }
}

impl From<OrderArg> for NoiseOrder {
    fn from(o: OrderArg) -> Self {
        match o {
            OrderArg::Paper => NoiseOrder::Paper,
            OrderArg::Notebook => NoiseOrder::Notebook,
        }
    }
}

/// The options that tune on recordings: the simulated trials' options conflict with them.
const RECORDED: [&str; 2] = ["plan", "recordings"];

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Simulated case to tune on.
    #[arg(long, default_value = "worst", value_parser = super::simulate::parse_case,
          conflicts_with_all = RECORDED)]
    case: Case,
    /// Simulated trials per setting.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=100),
          conflicts_with_all = RECORDED)]
    trials: u64,
    /// Base seed of the trials.
    #[arg(long, default_value_t = 1, conflicts_with_all = RECORDED)]
    seed: u64,
    /// α values (mm).
    #[arg(long, value_delimiter = ',', default_value = "5,10,15,20")]
    alpha_mm: Vec<f64>,
    /// β values (mm).
    #[arg(long, value_delimiter = ',', default_value = "30,60")]
    beta_mm: Vec<f64>,
    /// γ values (mm).
    #[arg(long, value_delimiter = ',', default_value = "100")]
    gamma_mm: Vec<f64>,
    /// K1 values.
    #[arg(long, value_delimiter = ',', default_value = "25,50,100")]
    k1: Vec<u32>,
    /// K2 values.
    #[arg(long, value_delimiter = ',', default_value = "500")]
    k2: Vec<u32>,
    /// Motion models.
    #[arg(long, value_delimiter = ',', value_enum, default_value = "ctra")]
    model: Vec<ModelArg>,
    /// Q/R orders.
    #[arg(
        long,
        value_delimiter = ',',
        value_enum,
        default_value = "paper,notebook"
    )]
    noise_order: Vec<OrderArg>,
    /// Q/R rate scales.
    #[arg(long, value_delimiter = ',', default_value = "1,1000")]
    rate_scale: Vec<f64>,
    /// Static-test thresholds k_sig of the measurement derivation (SPEC §5).
    #[arg(long, value_delimiter = ',', default_value = "3")]
    k_sig: Vec<f64>,
    /// Windows W (s) of the measurement derivation's least-squares fits (SPEC §5): `0.5,0.8`
    /// scores both; without it, the configuration's. A sparser UWB puts fewer fixes in W.
    #[arg(long, value_delimiter = ',')]
    window_s: Option<Vec<f64>>,
    /// Hover anchoring off and/or on (`correction.hover_anchor`, beyond SPEC): `false,true`
    /// scores both.
    #[arg(long, value_delimiter = ',', default_value = "false", action = clap::ArgAction::Set)]
    hover_anchor: Vec<bool>,
    /// The hover anchor's corrections off and/or on (`correction.hover_anchor_corrects`,
    /// beyond SPEC): `false,true` scores both; without it, the configuration's.
    #[arg(long, value_delimiter = ',', action = clap::ArgAction::Set)]
    hover_anchor_corrects: Option<Vec<bool>>,
    /// The hover anchor's test as if as noisy along both axes and/or along each
    /// (`correction.hover_anchor_per_axis`, beyond SPEC): `false,true` scores both; without
    /// it, the configuration's.
    #[arg(long, value_delimiter = ',', action = clap::ArgAction::Set)]
    hover_anchor_per_axis: Option<Vec<bool>>,
    /// Gross-fix gates of component A (`ekf.gate_k`, beyond SPEC; 0 is off): `0,5`
    /// scores both.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    gate_k: Vec<f64>,
    /// β raised to this many standard deviations of the filtered UWB's error at the
    /// hovers (`correction.beta_noise_k`, beyond SPEC; 0 is off): `0,3` scores both.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    beta_noise_k: Vec<f64>,
    /// The course a filter starts with before §5 measures one (`ekf.init_course`): `zero`
    /// (SPEC §4's ψ = 0), `unknown` (beyond SPEC: none), or `zero,unknown` to score both
    /// (the reading column's `/no-course`); without it, the configuration's.
    #[arg(long, value_delimiter = ',', value_enum)]
    init_course: Option<Vec<CourseArg>>,
    /// Scenario of the simulated trials.
    #[arg(long, conflicts_with_all = RECORDED)]
    scenario: Option<PathBuf>,
    /// Base configuration (the grid overrides its tuned keys).
    /// Repeat it to layer files, each over those before (a later file's keys win).
    #[arg(long)]
    config: Vec<PathBuf>,
    /// Tune on recordings with truth instead of simulated trials.
    #[command(flatten)]
    recorded: super::recorded::Recorded,
    /// What ranks the settings: the mean stop error, or the share of the outputs at the
    /// stops within 5 cm of the truth (the mission's bound; beyond the paper). Rank 1 is
    /// compared with the others flight by flight by the same figure.
    #[arg(long, value_enum, default_value = "stop-err")]
    rank_by: RankArg,
    /// Score the settings one after the other (the results are the same).
    #[arg(long)]
    serial: bool,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

/// The `--window-s` values `fuse` and `inspect` suggest for a sparse UWB's fits: the
/// configured window W, 1.4 W and 1.8 W to the nearest 0.05 s (0.5, 0.7, 0.9 at SPEC's).
pub fn longer_windows(w: f64) -> String {
    let round = |v: f64| ((v * 20.0).round() / 20.0).max(0.05);
    format!("{w},{},{}", round(1.4 * w), round(1.8 * w))
}

/// The best setting's other values at the first two β: each β with its scores.
fn beta_pair(
    scored: &[Scored],
    best: Option<&Scored>,
    betas: &[f64],
) -> Option<((f64, Scored), (f64, Scored))> {
    let (&b0, &b1, best) = (betas.first()?, betas.get(1)?, best?);
    let at = |b| tune::with_beta(scored, &best.point, b);
    Some(((b0, at(b0)?), (b1, at(b1)?)))
}

/// `beta_flights`: [`beta_pair`]'s flights, each flight's mean stop error at the first β
/// against that at the second (the figure of the printed comparison).
fn beta_flights_plot(((b0, x), (b1, y)): &((f64, Scored), (f64, Scored)), flights: &str) -> Plot {
    let pts = y
        .per_flight_mm
        .iter()
        .zip(&x.per_flight_mm)
        .filter_map(|(&a, &b)| Some((a?, b?)))
        .collect();
    plots::paired_scatter(
        format!("Each flight's mean stop error, β = {b0} against {b1} mm"),
        (
            format!("at β = {b1} mm (mm)"),
            format!("at β = {b0} mm (mm)"),
        ),
        vec![Series::new(
            &format!("{flights}, the best setting's other values"),
            RGBColor(200, 40, 40),
            Style::Dots(5),
            pts,
        )],
    )
}

/// The first two β compared flight by flight at the best setting's other values (the
/// paper's β finding held to the flights' scatter, beyond the paper): the line to print.
fn beta_at_best(scored: &[Scored], best: Option<&Scored>, betas: &[f64]) -> Option<String> {
    let ((b0, x), (b1, y)) = beta_pair(scored, best, betas)?;
    let p = scfuse_sim::experiment::paired_values(&x.per_flight_mm, &y.per_flight_mm)?;
    let se = p
        .standard_error_mm
        .map_or_else(String::new, |e| format!(" ± {e:.2}"));
    Some(format!(
        "β = {b0} against {b1} mm at the best setting's other values, flight by flight (each flight's mean stop error at {b0} mm less that at {b1} mm): {:+.2}{se} mm, better at {b0} mm on {} of {} flights: {}",
        p.mean_diff_mm,
        p.a_better,
        p.n,
        p.verdict(&format!("β = {b0} mm"), &format!("β = {b1} mm"))
    ))
}

/// Each ranked setting against the first, flight by flight by the ranking's figure
/// (beyond the paper: whether the flights tell it from the best, or the ranking between
/// them is the flights' scatter): the stop error's difference (mm), or the share within
/// 5 cm's (percentage points, negative where fewer are within); `None` for the first
/// itself, and where fewer than 2 flights score both.
fn against_best(ranked: &[Scored], by: Criterion) -> Vec<Option<Paired>> {
    let Some(best) = ranked.first() else {
        return Vec::new();
    };
    let best_values = by.per_flight(best);
    ranked
        .iter()
        .enumerate()
        .map(|(i, s)| {
            (i > 0)
                .then(|| paired_values(&by.per_flight(s), &best_values))
                .flatten()
                .filter(|p| p.standard_error_mm.is_some())
                // The share outside less the best's is the best's share within less this.
                .map(|p| match by {
                    Criterion::StopErr => p,
                    Criterion::Within => Paired {
                        mean_diff_mm: -p.mean_diff_mm,
                        ..p
                    },
                })
        })
        .collect()
}

/// The names of `tune.csv`'s three columns of the comparison with rank 1.
fn against_best_columns(by: Criterion) -> &'static str {
    match by {
        Criterion::StopErr => {
            "stop_err_vs_best_mm,stop_err_vs_best_se_mm,stop_err_vs_best_told_apart"
        }
        Criterion::Within => {
            "stop_within_vs_best_pct,stop_within_vs_best_se_pct,stop_within_vs_best_told_apart"
        }
    }
}

fn csv(ranked: &[Scored], by: Criterion) -> String {
    let mut t = format!("rank,alpha_mm,beta_mm,gamma_mm,k1,k2,model,noise_order,rate_scale,k_sig,window_s,hover_anchor,hover_anchor_corrects,hover_anchor_per_axis,gate_k,beta_noise_k,init_course,stop_err_mean_mm,stop_err_sd_mm,stop_bias_mm,detect_err_mean_mm,rmse_path_mm,rmse_truth_mm,stop_within_pct,restarts,stops_missed,trials,{}\n", against_best_columns(by));
    let against = against_best(ranked, by);
    for (i, s) in ranked.iter().enumerate() {
        let p = &s.point;
        let m = &s.summary;
        let _ = write!(
            t,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{:.3},{}",
            i + 1,
            p.alpha_mm,
            p.beta_mm,
            p.gamma_mm,
            p.k1,
            p.k2,
            match p.model {
                MotionModel::Ctra => "ctra",
                MotionModel::Paper => "paper",
            },
            match p.noise_order {
                NoiseOrder::Paper => "paper",
                NoiseOrder::Notebook => "notebook",
            },
            p.rate_scale,
            p.k_sig,
            p.window_s,
            p.hover_anchor,
            p.hover_anchor_corrects,
            p.hover_anchor_per_axis,
            p.gate_k,
            p.beta_noise_k,
            match p.init_course {
                InitCourse::Zero => "zero",
                InitCourse::Unknown => "unknown",
            },
            crate::report::summary_cells(m).join(","),
            mm3(m.stop_within_pct),
            m.restarts,
            m.stops_missed,
            s.trials
        );
        let _ = writeln!(t, ",{}", crate::report::paired_cells(against[i]).join(","));
    }
    t
}

pub fn run(a: Args) -> Result<()> {
    let base = crate::files::config(&a.config)?;
    let grid = Grid {
        alpha_mm: a.alpha_mm.clone(),
        beta_mm: a.beta_mm.clone(),
        gamma_mm: a.gamma_mm.clone(),
        k1: a.k1.clone(),
        k2: a.k2.clone(),
        model: a.model.iter().map(|&m| m.into()).collect(),
        noise_order: a.noise_order.iter().map(|&o| o.into()).collect(),
        rate_scale: a.rate_scale.clone(),
        k_sig: a.k_sig.clone(),
        window_s: a
            .window_s
            .clone()
            .unwrap_or_else(|| vec![base.derive.window_s]),
        hover_anchor: a.hover_anchor.clone(),
        hover_anchor_corrects: a
            .hover_anchor_corrects
            .clone()
            .unwrap_or_else(|| vec![base.correction.hover_anchor_corrects]),
        hover_anchor_per_axis: a
            .hover_anchor_per_axis
            .clone()
            .unwrap_or_else(|| vec![base.correction.hover_anchor_per_axis]),
        gate_k: a.gate_k.clone(),
        beta_noise_k: a.beta_noise_k.clone(),
        init_course: a.init_course.as_ref().map_or_else(
            || vec![base.ekf.init_course],
            |c| c.iter().map(|&c| c.into()).collect(),
        ),
    };
    let points = grid.points();
    if points.is_empty() {
        bail!("the grid is empty (every K2 is below every K1?)");
    }
    for p in &points {
        if let Err(e) = p.apply(&base).validate() {
            bail!("the grid's setting {p}: {e}");
        }
    }
    crate::files::out_folder(&a.out)?;
    let recorded = a.recorded.load(&base)?;
    let (source, flights_label) = if recorded.is_empty() {
        let trials = format!("{} simulated {} trials", a.trials, a.case.name());
        (trials.clone(), trials)
    } else {
        let n = recorded.len();
        let label = format!("{n} recording{}", if n == 1 { "" } else { "s" });
        (super::recorded::described(&recorded), label)
    };
    let flights = if recorded.is_empty() {
        let sc = super::simulate::load_scenario(a.scenario.as_deref())?;
        Flights::simulated(&sc, a.case, a.trials as usize, a.seed)
    } else {
        Flights {
            logs: recorded.into_iter().map(|r| r.logs).collect(),
        }
    };
    let pb = indicatif::ProgressBar::with_draw_target(
        Some(points.len() as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    let scored = tune::run(&flights, &base, &points, !a.serial, &|| pb.inc(1));
    pb.finish_and_clear();
    let by = Criterion::from(a.rank_by);
    let ranked = tune::ranked(&scored, by);
    crate::files::write(&a.out.join("tune.csv"), &csv(&ranked, by))?;

    // Heatmaps: the ranking's figure over α × K1 for each β (every other dimension at the
    // grid's first value), and its best of each reading at each β. The figure is lower better
    // either way, so the darker cell is the worse: the mean stop error, or with `--rank-by
    // within` the share of the outputs at the stops beyond 5 cm.
    plots::init_fonts()?;
    let first = points[0];
    let (figure_name, best_name) = match by {
        Criterion::StopErr => ("Mean stop error (mm)", "Best mean stop error (mm)"),
        Criterion::Within => (
            "Outputs at the stops beyond 5 cm (%)",
            "Fewest outputs at the stops beyond 5 cm (%)",
        ),
    };
    // The lowest figure of `by` among the settings `pred` picks.
    let lowest = |by: Criterion, pred: &dyn Fn(&tune::Point) -> bool| {
        scored
            .iter()
            .filter(|s| pred(&s.point))
            .filter_map(|s| by.figure(&s.summary))
            .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))))
    };
    let best = |pred: &dyn Fn(&tune::Point) -> bool| lowest(by, pred);
    let err = |pred: &dyn Fn(&tune::Point) -> bool| lowest(Criterion::StopErr, pred);
    for &b in &grid.beta_mm {
        let values: Vec<Vec<Option<f64>>> = grid
            .k1
            .iter()
            .map(|&k1| {
                grid.alpha_mm
                    .iter()
                    .map(|&al| {
                        // The first setting with this cell's α, K1 and β: every other
                        // dimension at its first value, whichever the grid adds.
                        let cell = tune::Point {
                            k1,
                            alpha_mm: al,
                            beta_mm: b,
                            ..first
                        };
                        best(&|p| *p == cell)
                    })
                    .collect()
            })
            .collect();
        let plot = Plot::Heat {
            title: format!("{figure_name}, β = {b} mm, {}", first.reading()),
            x_labels: grid.alpha_mm.iter().map(|v| format!("{v}")).collect(),
            y_labels: grid.k1.iter().map(|v| format!("{v}")).collect(),
            axes: ("α (mm)".into(), "K1".into()),
            values,
        };
        plots::save(
            &a.out,
            &format!("heatmap_alpha_k1_beta{b}"),
            (760, 520),
            &plot,
        )?;
    }
    let mut readings: Vec<String> = points.iter().map(tune::Point::reading).collect();
    readings.dedup();
    readings.sort();
    readings.dedup();
    let values: Vec<Vec<Option<f64>>> = readings
        .iter()
        .map(|r| {
            grid.beta_mm
                .iter()
                .map(|&b| best(&|p| p.reading() == *r && p.beta_mm == b))
                .collect()
        })
        .collect();
    let plot = Plot::Heat {
        title: format!("{best_name} of each Q/R reading"),
        x_labels: grid.beta_mm.iter().map(|v| format!("β = {v}")).collect(),
        y_labels: readings.clone(),
        axes: ("β (mm)".into(), String::new()),
        values,
    };
    plots::save(
        &a.out,
        "heatmap_readings",
        (900, 140 + 70 * readings.len() as u32),
        &plot,
    )?;

    let (by_what, delta) = match by {
        Criterion::StopErr => ("the mean stop error", "Δ stop err vs rank 1 mm"),
        Criterion::Within => (
            "the share of the outputs at the stops within 5 cm of the truth",
            "Δ within 5 cm vs rank 1 %",
        ),
    };
    outln!(
        "{} settings scored on {source}; best first by {by_what} (full list in {}):",
        points.len(),
        a.out.join("tune.csv").display()
    )?;
    outln!("| rank | α mm | β mm | γ mm | K1 | K2 | reading | k_sig | W s | hover anchor | gate k | β noise k | stop err mean | sd | path RMSE | at stops within 5 cm % | restarts | missed | {delta} | ± (SE) | told apart |")?;
    outln!(
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    let against = against_best(&ranked, by);
    for (i, s) in ranked.iter().take(5).enumerate() {
        let (p, m) = (&s.point, &s.summary);
        outln!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {} |",
            i + 1,
            p.alpha_mm,
            p.beta_mm,
            p.gamma_mm,
            p.k1,
            p.k2,
            p.reading(),
            p.k_sig,
            p.window_s,
            p.hover_anchor_label(),
            off_or(p.gate_k),
            off_or(p.beta_noise_k),
            mm3(m.stop_err_mean_mm),
            mm3(m.stop_err_sd_mm),
            mm3(m.rmse_path_mm),
            m.stop_within_pct
                .map_or_else(|| "–".into(), |v| format!("{v:.1}")),
            m.restarts,
            m.stops_missed,
            crate::report::paired_cells(against[i]).join(" | ")
        )?;
    }
    let tested: Vec<bool> = against
        .iter()
        .filter_map(|p| p.and_then(|p| p.told_apart()))
        .collect();
    if !tested.is_empty() {
        outln!(
            "{} of the other {} settings are not told apart from rank 1 over these {} flights (paired t-test, 95 %; tune.csv has every one)",
            tested.iter().filter(|&&t| !t).count(),
            tested.len(),
            ranked.first().map_or(0, |b| b.trials)
        )?;
    }
    for &b in &grid.beta_mm {
        if let Some(e) = err(&|p| p.beta_mm == b) {
            outln!("best at β = {b} mm: {e:.2} mm mean stop error")?;
        }
    }
    if let Some(line) = beta_at_best(&scored, ranked.first(), &grid.beta_mm) {
        outln!("{line}")?;
    }
    if let Some(pair) = beta_pair(&scored, ranked.first(), &grid.beta_mm) {
        plots::save(
            &a.out,
            "beta_flights",
            (760, 720),
            &beta_flights_plot(&pair, &flights_label),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_longer_windows_suggested_are_the_configured_one_and_two_longer() {
        assert_eq!(super::longer_windows(0.5), "0.5,0.7,0.9");
        assert_eq!(super::longer_windows(0.7), "0.7,1,1.25");
        assert_eq!(super::longer_windows(0.01), "0.01,0.05,0.05");
    }
}
