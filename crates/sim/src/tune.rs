//! Parameter search (the paper tuned α, K1, K2 and β "by successive trials" and left the Q/R
//! reading open, SPEC §4; component A's static test, SPEC §5, is the other knob that sets
//! the stop accuracy): every point of a grid scored on the same simulated trials, parallel
//! over points, results in grid order (parallel equals serial).

use rayon::prelude::*;
use scfuse_core::config::{InitCourse, MotionModel, NoiseOrder};
use scfuse_core::metrics::{evaluate, summarize, Summary};
use scfuse_core::run::replay;
use scfuse_core::{Config, Method};

use crate::experiment::{mean_stop_err_mm, trial_seed};
use crate::{simulate, Case, Scenario, SimLogs};

/// One setting of the tuned parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// α (mm).
    pub alpha_mm: f64,
    /// β (mm).
    pub beta_mm: f64,
    /// γ (mm).
    pub gamma_mm: f64,
    /// K1.
    pub k1: u32,
    /// K2.
    pub k2: u32,
    /// Motion model.
    pub model: MotionModel,
    /// Q/R order.
    pub noise_order: NoiseOrder,
    /// Rate scale of Q/R.
    pub rate_scale: f64,
    /// The §5 static test's k_sig: a sample is static when |v| ≤ max(v_min, k_sig σ_v).
    pub k_sig: f64,
    /// The §5 least-squares window W (s): how many fixes a velocity fit holds, and so how
    /// noisy the speed the filter takes as exact is, at the UWB's rate.
    pub window_s: f64,
    /// Beyond SPEC: `correction.hover_anchor`.
    pub hover_anchor: bool,
    /// Beyond SPEC: `correction.hover_anchor_corrects`.
    pub hover_anchor_corrects: bool,
    /// Beyond SPEC: `correction.hover_anchor_per_axis`.
    pub hover_anchor_per_axis: bool,
    /// Beyond SPEC: `ekf.gate_k` (0: off).
    pub gate_k: f64,
    /// Beyond SPEC: `correction.beta_noise_k` (0: off).
    pub beta_noise_k: f64,
    /// The course a filter starts with (`ekf.init_course`: SPEC's ψ = 0, or beyond SPEC
    /// none), part of the reading of SPEC §4.
    pub init_course: InitCourse,
}

impl Point {
    /// `cfg` with this point's values.
    pub fn apply(&self, cfg: &Config) -> Config {
        let mut c = cfg.clone();
        c.detector.alpha_mm = self.alpha_mm;
        c.correction.beta_mm = self.beta_mm;
        c.detector.gamma_mm = self.gamma_mm;
        c.detector.k1 = self.k1;
        c.detector.k2 = self.k2;
        c.ekf.model = self.model;
        c.ekf.noise_order = self.noise_order;
        c.ekf.rate_scale = self.rate_scale;
        c.derive.k_sig = self.k_sig;
        c.derive.window_s = self.window_s;
        c.correction.hover_anchor = self.hover_anchor;
        c.correction.hover_anchor_corrects = self.hover_anchor_corrects;
        c.correction.hover_anchor_per_axis = self.hover_anchor_per_axis;
        c.ekf.gate_k = self.gate_k;
        c.correction.beta_noise_k = self.beta_noise_k;
        c.ekf.init_course = self.init_course;
        c
    }

    /// The reading of SPEC §4 as a label: model, Q/R order and rate scale
    /// (`ctra/paper-order/×1`), and `/no-course` with `ekf.init_course = "unknown"`.
    pub fn reading(&self) -> String {
        let m = match self.model {
            MotionModel::Ctra => "ctra",
            MotionModel::Paper => "paper-eq1",
        };
        let o = match self.noise_order {
            NoiseOrder::Paper => "paper-order",
            NoiseOrder::Notebook => "notebook-order",
        };
        let course = match self.init_course {
            InitCourse::Zero => "",
            InitCourse::Unknown => "/no-course",
        };
        format!("{m}/{o}/×{}{course}", self.rate_scale)
    }

    /// Hover anchoring as a label: `off`, `on` (the output rule), `on+corrections` (the
    /// output rule and `hover_anchor_corrects`), `corrections` (those alone); each but
    /// `off` with `/per-axis` when `hover_anchor_per_axis` holds the anchor's test to the
    /// noise along each axis.
    pub fn hover_anchor_label(&self) -> &'static str {
        match (
            self.hover_anchor,
            self.hover_anchor_corrects,
            self.hover_anchor_per_axis,
        ) {
            (false, false, _) => "off",
            (true, false, false) => "on",
            (true, true, false) => "on+corrections",
            (false, true, false) => "corrections",
            (true, false, true) => "on/per-axis",
            (true, true, true) => "on+corrections/per-axis",
            (false, true, true) => "corrections/per-axis",
        }
    }
}

/// The setting in the words of `tune`'s ranked table: `α 10 mm, β 30 mm, γ 100 mm, K1 25,
/// K2 500, ctra/paper-order/×1, k_sig 3, W 0.5 s, hover anchor off, gate k off, β noise k
/// off`.
impl std::fmt::Display for Point {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "α {} mm, β {} mm, γ {} mm, K1 {}, K2 {}, {}, k_sig {}, W {} s, hover anchor {}, gate k ",
            self.alpha_mm,
            self.beta_mm,
            self.gamma_mm,
            self.k1,
            self.k2,
            self.reading(),
            self.k_sig,
            self.window_s,
            self.hover_anchor_label(),
        )?;
        write!(
            f,
            "{}, β noise k {}",
            off_or(self.gate_k),
            off_or(self.beta_noise_k)
        )
    }
}

/// A value of which 0 turns its option off, as a label: `off` or the value.
pub fn off_or(v: f64) -> String {
    if v > 0.0 {
        v.to_string()
    } else {
        "off".to_string()
    }
}

/// The values to combine.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// α values (mm).
    pub alpha_mm: Vec<f64>,
    /// β values (mm).
    pub beta_mm: Vec<f64>,
    /// γ values (mm).
    pub gamma_mm: Vec<f64>,
    /// K1 values.
    pub k1: Vec<u32>,
    /// K2 values.
    pub k2: Vec<u32>,
    /// Motion models.
    pub model: Vec<MotionModel>,
    /// Q/R orders.
    pub noise_order: Vec<NoiseOrder>,
    /// Rate scales.
    pub rate_scale: Vec<f64>,
    /// Static-test thresholds k_sig (SPEC §5).
    pub k_sig: Vec<f64>,
    /// §5 windows W (s).
    pub window_s: Vec<f64>,
    /// `correction.hover_anchor` off and/or on.
    pub hover_anchor: Vec<bool>,
    /// `correction.hover_anchor_corrects` off and/or on.
    pub hover_anchor_corrects: Vec<bool>,
    /// `correction.hover_anchor_per_axis` off and/or on.
    pub hover_anchor_per_axis: Vec<bool>,
    /// `ekf.gate_k` values (0: off).
    pub gate_k: Vec<f64>,
    /// `correction.beta_noise_k` values (0: off).
    pub beta_noise_k: Vec<f64>,
    /// `ekf.init_course` values.
    pub init_course: Vec<InitCourse>,
}

impl Grid {
    /// Every combination, skipping K2 < K1, in a fixed order: the dimensions below from the
    /// outermost (`beta_noise_k`) to the innermost (`alpha_mm`).
    pub fn points(&self) -> Vec<Point> {
        let d = Config::default();
        // Every field is set by one dimension below; these values are only placeholders.
        let mut points = vec![Point {
            alpha_mm: d.detector.alpha_mm,
            beta_mm: d.correction.beta_mm,
            gamma_mm: d.detector.gamma_mm,
            k1: d.detector.k1,
            k2: d.detector.k2,
            model: d.ekf.model,
            noise_order: d.ekf.noise_order,
            rate_scale: d.ekf.rate_scale,
            k_sig: d.derive.k_sig,
            window_s: d.derive.window_s,
            hover_anchor: d.correction.hover_anchor,
            hover_anchor_corrects: d.correction.hover_anchor_corrects,
            hover_anchor_per_axis: d.correction.hover_anchor_per_axis,
            gate_k: d.ekf.gate_k,
            beta_noise_k: d.correction.beta_noise_k,
            init_course: d.ekf.init_course,
        }];
        expand(&mut points, &self.init_course, |p, v| p.init_course = v);
        expand(&mut points, &self.beta_noise_k, |p, v| p.beta_noise_k = v);
        expand(&mut points, &self.gate_k, |p, v| p.gate_k = v);
        expand(&mut points, &self.hover_anchor_per_axis, |p, v| {
            p.hover_anchor_per_axis = v;
        });
        expand(&mut points, &self.hover_anchor_corrects, |p, v| {
            p.hover_anchor_corrects = v;
        });
        expand(&mut points, &self.hover_anchor, |p, v| p.hover_anchor = v);
        expand(&mut points, &self.k_sig, |p, v| p.k_sig = v);
        expand(&mut points, &self.window_s, |p, v| p.window_s = v);
        expand(&mut points, &self.model, |p, v| p.model = v);
        expand(&mut points, &self.noise_order, |p, v| p.noise_order = v);
        expand(&mut points, &self.rate_scale, |p, v| p.rate_scale = v);
        expand(&mut points, &self.beta_mm, |p, v| p.beta_mm = v);
        expand(&mut points, &self.gamma_mm, |p, v| p.gamma_mm = v);
        expand(&mut points, &self.k2, |p, v| p.k2 = v);
        expand(&mut points, &self.k1, |p, v| p.k1 = v);
        expand(&mut points, &self.alpha_mm, |p, v| p.alpha_mm = v);
        points.retain(|p| p.k2 >= p.k1);
        // The anchor's test along each axis changes nothing where the anchor is off: such
        // a point is the one without it, when the grid has that one too.
        if self.hover_anchor_per_axis.contains(&false) {
            points
                .retain(|p| !p.hover_anchor_per_axis || p.hover_anchor || p.hover_anchor_corrects);
        }
        points
    }
}

/// Replaces each of `points` by one copy per value of `values`, in order, set by `set`.
fn expand<T: Copy>(points: &mut Vec<Point>, values: &[T], set: impl Fn(&mut Point, T)) {
    *points = points
        .iter()
        .flat_map(|p| {
            values.iter().map(|&v| {
                let mut q = *p;
                set(&mut q, v);
                q
            })
        })
        .collect();
}

/// A scored point.
#[derive(Clone, Debug)]
pub struct Scored {
    /// The setting.
    pub point: Point,
    /// Its figures over the trials.
    pub summary: Summary,
    /// Trials scored.
    pub trials: usize,
    /// Each flight's mean stop error (mm), in the flights' order: two settings are
    /// compared flight by flight with [`crate::experiment::paired_values`].
    pub per_flight_mm: Vec<Option<f64>>,
    /// Each flight's share (%) of the hover windows' outputs within 5 cm of the truth
    /// ([`scfuse_core::metrics::WITHIN_MM`]), in the flights' order.
    pub per_flight_within_pct: Vec<Option<f64>>,
}

/// What [`ranked`] orders the settings by (beyond the paper, which tuned by the stop
/// accuracy alone).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Criterion {
    /// The lowest mean stop error (SPEC §10), then the lowest path RMSE.
    #[default]
    StopErr,
    /// The highest share of the outputs at the stops within 5 cm of the truth (the
    /// mission's bound), then the lowest mean stop error.
    Within,
}

/// The share (%) of the outputs beyond the bound, of a share within it: the figure
/// [`Criterion::Within`] ranks by, lower better as the stop error is.
fn beyond(within_pct: Option<f64>) -> Option<f64> {
    within_pct.map(|w| 100.0 - w)
}

impl Criterion {
    /// A setting's figure by this criterion, lower better: its mean stop error, or the
    /// share of its outputs at the stops beyond 5 cm (what `tune`'s heatmaps show).
    pub fn figure(self, s: &Summary) -> Option<f64> {
        match self {
            Criterion::StopErr => s.stop_err_mean_mm,
            Criterion::Within => beyond(s.stop_within_pct),
        }
    }

    /// Each flight's figure ([`Criterion::figure`]) of `s`, so that two settings are
    /// compared flight by flight the same way whatever the criterion.
    pub fn per_flight(self, s: &Scored) -> Vec<Option<f64>> {
        match self {
            Criterion::StopErr => s.per_flight_mm.clone(),
            Criterion::Within => s.per_flight_within_pct.iter().map(|&w| beyond(w)).collect(),
        }
    }
}

/// Flights to score on: simulated trials, or any logs with truth.
pub struct Flights {
    /// One entry per flight.
    pub logs: Vec<SimLogs>,
}

impl Flights {
    /// `trials` simulated flights of `case`.
    pub fn simulated(sc: &Scenario, case: Case, trials: usize, seed: u64) -> Self {
        Self {
            logs: (0..trials)
                .map(|t| simulate(sc, case, trial_seed(seed, case, t)))
                .collect(),
        }
    }
}

/// Scores every point (self-corrective) on every flight; `tick` after each point.
pub fn run(
    flights: &Flights,
    base: &Config,
    points: &[Point],
    parallel: bool,
    tick: &(dyn Fn() + Sync),
) -> Vec<Scored> {
    let one = |p: &Point| {
        let cfg = p.apply(base);
        let ms: Vec<_> = flights
            .logs
            .iter()
            .map(|l| {
                let plan = l.plan_points();
                let out = replay(Method::SelfCorrective, &cfg, &plan, &l.uwb, &l.vo);
                evaluate(
                    &plan,
                    &l.truth,
                    &out.estimates,
                    Some(&out.stops),
                    out.restarts,
                )
            })
            .collect();
        tick();
        Scored {
            point: *p,
            summary: summarize(&ms),
            trials: ms.len(),
            per_flight_mm: ms.iter().map(mean_stop_err_mm).collect(),
            per_flight_within_pct: ms.iter().map(|m| m.within_pct[1]).collect(),
        }
    };
    if parallel {
        points.par_iter().map(one).collect()
    } else {
        points.iter().map(one).collect()
    }
}

/// The point of `scored` that is `at` with β set to `beta_mm`, all else equal.
pub fn with_beta(scored: &[Scored], at: &Point, beta_mm: f64) -> Option<Scored> {
    let want = Point { beta_mm, ..*at };
    scored.iter().find(|s| s.point == want).cloned()
}

/// Best first by `by`; unscored last. The sort is stable: settings equal by both keys
/// keep the grid's order.
pub fn ranked(scored: &[Scored], by: Criterion) -> Vec<Scored> {
    let mut v = scored.to_vec();
    let key = |s: &Scored| {
        // Ties go to the path RMSE, or under the share to the stop error.
        let then = match by {
            Criterion::StopErr => s.summary.rmse_path_mm,
            Criterion::Within => s.summary.stop_err_mean_mm,
        };
        let last = |v: Option<f64>| v.unwrap_or(f64::INFINITY);
        (last(by.figure(&s.summary)), last(then))
    };
    v.sort_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two criteria order the same settings differently where a lower mean error
    /// keeps fewer outputs within the bound (a bias under 5 cm against a scatter across
    /// it); ties by the first key go to the second, and an unscored setting is last.
    #[test]
    fn the_share_within_5_cm_ranks_by_itself_then_by_the_stop_error() {
        let point = Point {
            alpha_mm: 10.0,
            beta_mm: 30.0,
            gamma_mm: 100.0,
            k1: 50,
            k2: 500,
            model: MotionModel::Ctra,
            noise_order: NoiseOrder::Paper,
            rate_scale: 1.0,
            k_sig: 3.0,
            window_s: 0.5,
            hover_anchor: false,
            hover_anchor_corrects: false,
            hover_anchor_per_axis: false,
            gate_k: 0.0,
            beta_noise_k: 0.0,
            init_course: InitCourse::Zero,
        };
        let at = |err: Option<f64>, within: Option<f64>, path: f64| Scored {
            point,
            summary: Summary {
                stop_err_mean_mm: err,
                stop_within_pct: within,
                rmse_path_mm: Some(path),
                ..Summary::default()
            },
            trials: 1,
            per_flight_mm: vec![err],
            per_flight_within_pct: vec![within],
        };
        let scored = [
            at(Some(20.0), Some(99.0), 30.0),
            at(Some(15.0), Some(90.0), 30.0),
            at(None, None, 10.0),
            at(Some(18.0), Some(99.0), 20.0),
            at(Some(15.0), Some(95.0), 25.0),
        ];
        let order = |by| -> Vec<Option<f64>> {
            ranked(&scored, by)
                .iter()
                .map(|s| s.summary.rmse_path_mm)
                .collect()
        };
        // By error: 15 (path 25), 15 (path 30), 18, 20, unscored.
        assert_eq!(
            order(Criterion::StopErr),
            [25.0, 30.0, 20.0, 30.0, 10.0].map(Some)
        );
        // By share: 99 % (error 18), 99 % (error 20), 95 %, 90 %, unscored.
        assert_eq!(
            order(Criterion::Within),
            [20.0, 30.0, 25.0, 30.0, 10.0].map(Some)
        );
        // Compared flight by flight as the share outside, lower better.
        assert_eq!(Criterion::Within.per_flight(&scored[1]), [Some(10.0)]);
        assert_eq!(Criterion::StopErr.per_flight(&scored[1]), [Some(15.0)]);
        assert_eq!(Criterion::Within.figure(&scored[1].summary), Some(10.0));
        assert_eq!(Criterion::StopErr.figure(&scored[1].summary), Some(15.0));
        assert_eq!(Criterion::Within.figure(&scored[2].summary), None);
    }

    #[test]
    fn grid_skips_k2_below_k1_and_parallel_equals_serial() {
        let g = Grid {
            alpha_mm: vec![5.0, 10.0],
            beta_mm: vec![30.0],
            gamma_mm: vec![100.0],
            k1: vec![50, 600],
            k2: vec![500],
            model: vec![MotionModel::Ctra],
            noise_order: vec![NoiseOrder::Paper],
            rate_scale: vec![1.0],
            k_sig: vec![3.0],
            window_s: vec![0.5],
            hover_anchor: vec![false],
            hover_anchor_corrects: vec![false],
            hover_anchor_per_axis: vec![false],
            gate_k: vec![0.0],
            beta_noise_k: vec![0.0],
            init_course: vec![InitCourse::Zero],
        };
        let pts = g.points();
        assert_eq!(pts.len(), 2);
        let f = Flights::simulated(&Scenario::default(), Case::Worst, 1, 3);
        let a = run(&f, &Config::default(), &pts, true, &|| {});
        let b = run(&f, &Config::default(), &pts, false, &|| {});
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.summary, y.summary);
        }
        let r = ranked(&a, Criterion::StopErr);
        assert!(r[0].summary.stop_err_mean_mm <= r[1].summary.stop_err_mean_mm);
        // Hover anchoring doubles the grid and reaches the configuration.
        let both = Grid {
            hover_anchor: vec![false, true],
            ..g
        };
        let pts = both.points();
        assert_eq!(pts.len(), 4);
        let on: Vec<bool> = pts
            .iter()
            .map(|p| p.apply(&Config::default()).correction.hover_anchor)
            .collect();
        assert_eq!(on, [false, false, true, true]);
        // And its corrections, outside it.
        let corrects = Grid {
            hover_anchor_corrects: vec![false, true],
            ..both.clone()
        };
        let c: Vec<(bool, bool)> = corrects
            .points()
            .iter()
            .map(|p| {
                let c = p.apply(&Config::default()).correction;
                (c.hover_anchor, c.hover_anchor_corrects)
            })
            .collect();
        assert_eq!(
            c,
            [
                (false, false),
                (false, false),
                (true, false),
                (true, false),
                (false, true),
                (false, true),
                (true, true),
                (true, true)
            ]
        );
        let labels: Vec<&str> = corrects
            .points()
            .iter()
            .map(Point::hover_anchor_label)
            .collect();
        assert_eq!(labels[2..5], ["on", "on", "corrections"]);
        // And its test along each axis, where the anchor is on, once where it is off.
        let per_axis = Grid {
            hover_anchor_per_axis: vec![false, true],
            ..both.clone()
        };
        let labels: Vec<&str> = (per_axis.points().iter())
            .map(Point::hover_anchor_label)
            .collect();
        assert_eq!(
            labels,
            ["off", "off", "on", "on", "on/per-axis", "on/per-axis"]
        );
        let only = Grid {
            hover_anchor_per_axis: vec![true],
            hover_anchor: vec![false],
            ..both.clone()
        };
        assert_eq!(
            only.points().len(),
            2,
            "a grid of the anchor off keeps its points"
        );
        // So does the gate.
        let gated = Grid {
            gate_k: vec![0.0, 5.0],
            ..both
        };
        let k: Vec<f64> = gated
            .points()
            .iter()
            .map(|p| p.apply(&Config::default()).ekf.gate_k)
            .collect();
        assert_eq!(k, [0.0, 0.0, 0.0, 0.0, 5.0, 5.0, 5.0, 5.0]);
        // And the noise floor of β, outermost.
        let floored = Grid {
            beta_noise_k: vec![0.0, 3.0],
            ..gated
        };
        let points = floored.points();
        let k: Vec<f64> = points
            .iter()
            .map(|p| p.apply(&Config::default()).correction.beta_noise_k)
            .collect();
        assert_eq!(k[..8], [0.0; 8]);
        assert_eq!(k[8..], [3.0; 8]);
        assert!(
            points[8]
                .to_string()
                .ends_with("k_sig 3, W 0.5 s, hover anchor off, gate k off, β noise k 3"),
            "{}",
            points[8]
        );
        // And the §5 window, inside k_sig: each value once per α.
        let windowed = Grid {
            window_s: vec![0.5, 0.8],
            ..floored
        };
        let w: Vec<f64> = windowed
            .points()
            .iter()
            .map(|p| p.apply(&Config::default()).derive.window_s)
            .collect();
        assert_eq!(w.len(), 32);
        assert!(w.chunks(4).all(|c| c == [0.5, 0.5, 0.8, 0.8]), "{w:?}");
        // And the initial course, outermost, named in the reading.
        let coursed = Grid {
            init_course: vec![InitCourse::Zero, InitCourse::Unknown],
            ..windowed
        };
        let points = coursed.points();
        assert_eq!(points.len(), 64);
        let (first, second) = points.split_at(32);
        assert!(first
            .iter()
            .all(|p| p.apply(&Config::default()).ekf.init_course == InitCourse::Zero));
        assert!(second
            .iter()
            .all(|p| p.apply(&Config::default()).ekf.init_course == InitCourse::Unknown));
        assert_eq!(first[0].reading(), "ctra/paper-order/×1");
        assert_eq!(second[0].reading(), "ctra/paper-order/×1/no-course");
    }
}
