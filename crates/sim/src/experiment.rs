//! The paper's experiment (§Results, Table 1): every method on N simulated trials of both
//! cases, at each β, in the paper's reading of reboots and in the closed loop. Parallel
//! over trials with rayon; results come back in a fixed order, so parallel equals serial.

use rayon::prelude::*;
use scfuse_core::metrics::{evaluate, summarize, Metrics, Summary};
use scfuse_core::run::{replay, RunOutput};
use scfuse_core::{Config, Method};

use crate::{closed_loop, seed_for, simulate, Case, Scenario, SimLogs};

/// How a row is run: the reading of VO reboots (SPEC §13), or the paper's reading with
/// the output rule beyond SPEC.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Reading {
    /// World-frame VO; a reboot only changes w (Table 1).
    Paper,
    /// The simulated VO really reboots into a new session.
    ClosedLoop,
    /// The paper's reading with `correction.hover_anchor` on (beyond SPEC).
    HoverAnchor,
}

impl Reading {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Reading::Paper => "paper",
            Reading::ClosedLoop => "closed-loop",
            Reading::HoverAnchor => "hover-anchored",
        }
    }
}

/// One table row's identity.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Key {
    /// The method.
    pub method: Method,
    /// The case.
    pub case: Case,
    /// β (mm) for the methods that use it.
    pub beta_mm: Option<f64>,
    /// The reading of reboots.
    pub reading: Reading,
}

/// What to run.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// The facility and flight.
    pub scenario: Scenario,
    /// Trials per case.
    pub trials: usize,
    /// Base seed.
    pub seed: u64,
    /// β values (mm).
    pub betas: Vec<f64>,
    /// The fuser configuration (β is overridden per run).
    pub config: Config,
    /// Cases.
    pub cases: Vec<Case>,
    /// Methods in the paper's reading.
    pub methods: Vec<Method>,
    /// Methods also run in the closed loop.
    pub closed_loop_methods: Vec<Method>,
    /// Methods also run in the paper's reading with `correction.hover_anchor` on.
    pub anchored_methods: Vec<Method>,
}

impl Default for Experiment {
    fn default() -> Self {
        Self {
            scenario: Scenario::default(),
            trials: 10,
            seed: 1,
            betas: vec![30.0, 60.0],
            config: Config::default(),
            cases: Case::ALL.to_vec(),
            methods: Method::ALL.to_vec(),
            closed_loop_methods: vec![Method::SelfCorrective],
            anchored_methods: vec![Method::SelfCorrective],
        }
    }
}

/// One run's result.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Which row it belongs to.
    pub key: Key,
    /// The trial.
    pub trial: usize,
    /// Its metrics.
    pub metrics: Metrics,
}

/// The seed of trial `trial` of `case`.
pub fn trial_seed(base: u64, case: Case, trial: usize) -> u64 {
    seed_for(base, &[case as u64 + 1, trial as u64])
}

fn uses_beta(m: Method) -> bool {
    m.has_detector()
}

fn metrics_of(logs: &SimLogs, m: Method, out: &RunOutput) -> Metrics {
    let stops = m.has_detector().then_some(out.stops.as_slice());
    evaluate(
        &logs.plan_points(),
        &logs.truth,
        &out.estimates,
        stops,
        out.restarts,
    )
}

/// Runs one trial of one case: every method and β.
pub fn run_trial(e: &Experiment, case: Case, trial: usize) -> Vec<RunResult> {
    let seed = trial_seed(e.seed, case, trial);
    let logs = simulate(&e.scenario, case, seed);
    let plan = logs.plan_points();
    let mut res = Vec::new();
    let mut replay_row = |m: Method, beta: Option<f64>, reading: Reading| {
        let mut cfg = e.config.clone();
        if let Some(b) = beta {
            cfg.correction.beta_mm = b;
        }
        if reading == Reading::HoverAnchor {
            cfg.correction.hover_anchor = true;
        }
        let out = replay(m, &cfg, &plan, &logs.uwb, &logs.vo);
        res.push(RunResult {
            key: Key {
                method: m,
                case,
                beta_mm: beta,
                reading,
            },
            trial,
            metrics: metrics_of(&logs, m, &out),
        });
    };
    for &m in &e.methods {
        if uses_beta(m) {
            for &b in &e.betas {
                replay_row(m, Some(b), Reading::Paper);
            }
        } else {
            replay_row(m, None, Reading::Paper);
        }
    }
    for &m in &e.anchored_methods {
        for &b in &e.betas {
            replay_row(m, Some(b), Reading::HoverAnchor);
        }
    }
    for &m in &e.closed_loop_methods {
        for &b in &e.betas {
            let mut cfg = e.config.clone();
            cfg.correction.beta_mm = b;
            let (cl, out) = closed_loop(&e.scenario, case, seed, m, &cfg);
            res.push(RunResult {
                key: Key {
                    method: m,
                    case,
                    beta_mm: Some(b),
                    reading: Reading::ClosedLoop,
                },
                trial,
                metrics: metrics_of(&cl, m, &out),
            });
        }
    }
    res
}

/// Runs the whole experiment; `tick` is called once per finished trial (from any thread).
pub fn run(e: &Experiment, parallel: bool, tick: &(dyn Fn() + Sync)) -> Vec<RunResult> {
    let jobs: Vec<(Case, usize)> = e
        .cases
        .iter()
        .flat_map(|&c| (0..e.trials).map(move |t| (c, t)))
        .collect();
    let one = |&(c, t): &(Case, usize)| {
        let r = run_trial(e, c, t);
        tick();
        r
    };
    let per_job: Vec<Vec<RunResult>> = if parallel {
        jobs.par_iter().map(one).collect()
    } else {
        jobs.iter().map(one).collect()
    };
    per_job.into_iter().flatten().collect()
}

/// A table row: the key and the summary over its trials.
#[derive(Clone, Debug)]
pub struct Row {
    /// Identity.
    pub key: Key,
    /// Summary over trials.
    pub summary: Summary,
    /// Trials summarised.
    pub n: usize,
}

/// Groups results into rows, in the order the keys first appear.
pub fn rows(results: &[RunResult]) -> Vec<Row> {
    let mut keys: Vec<Key> = Vec::new();
    for r in results {
        if !keys.contains(&r.key) {
            keys.push(r.key);
        }
    }
    keys.into_iter()
        .map(|k| {
            let ms: Vec<Metrics> = results
                .iter()
                .filter(|r| r.key == k)
                .map(|r| r.metrics.clone())
                .collect();
            Row {
                key: k,
                summary: summarize(&ms),
                n: ms.len(),
            }
        })
        .collect()
}

/// Two settings compared on the same units, the stop errors (mm) of each: the same
/// simulated trials or recorded flights fused two ways (`demo`, `tune`), or the same
/// stops (`compare`). Each unit's difference is free of what the units themselves vary
/// by (beyond the paper, which reports means only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paired {
    /// Units with a value in both settings.
    pub n: usize,
    /// Mean over those units of setting a's value less setting b's (mm).
    pub mean_diff_mm: f64,
    /// Its standard error (mm): the differences' sample standard deviation over √n;
    /// `None` with fewer than 2 units.
    pub standard_error_mm: Option<f64>,
    /// Units at which setting a's value is below setting b's.
    pub a_better: usize,
    /// The test's degrees of freedom: n − 1 for independent units ([`paired_values`]),
    /// one less than the number of clusters for units that come in clusters
    /// ([`paired_clustered`]).
    pub dof: usize,
}

impl Paired {
    /// Whether the mean difference is told apart from none by a two-sided paired t-test at
    /// 95 % (|mean| over its standard error beyond Student's t quantile with [`Paired::dof`]
    /// degrees of freedom); `None` with fewer than 2 units (or clusters).
    pub fn told_apart(&self) -> Option<bool> {
        let se = self.standard_error_mm?;
        Some(self.mean_diff_mm.abs() > t_975(self.dof) * se)
    }

    /// What the comparison shows, `a` and `b` naming the two settings: which is better when
    /// [`Paired::told_apart`], else that the flights do not tell them apart.
    pub fn verdict(&self, a: &str, b: &str) -> String {
        match self.told_apart() {
            Some(true) => {
                let better = if self.mean_diff_mm < 0.0 { a } else { b };
                format!("{better} is better (paired t-test, 95 %)")
            }
            Some(false) => "not told apart (paired t-test, 95 %)".into(),
            None => "one value each: no test".into(),
        }
    }
}

/// Student's t quantile 0.975 for `df` degrees of freedom (a table to 30, then
/// 1.96 + 2.5/df, within 0.002 of the exact value beyond).
pub fn t_975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => T[df - 1],
        _ => 1.96 + 2.5 / df as f64,
    }
}

/// Row `a` against row `b` by trial: each trial's mean stop error (SPEC §10, over its hover
/// windows) in `a` less that in `b`. `None` when no trial has both.
pub fn paired(results: &[RunResult], a: Key, b: Key) -> Option<Paired> {
    paired_values(&per_trial(results, a), &per_trial(results, b))
}

/// Row `k`'s mean stop error of each trial of the results, in trial order (every trial of
/// any row has a place; `None` where row `k` has no run or no hover window in it), as
/// [`paired`] compares them.
pub fn per_trial(results: &[RunResult], k: Key) -> Vec<Option<f64>> {
    let mut trials: Vec<usize> = results.iter().map(|r| r.trial).collect();
    trials.sort_unstable();
    trials.dedup();
    trials
        .iter()
        .map(|&t| {
            results
                .iter()
                .find(|r| r.key == k && r.trial == t)
                .and_then(|r| mean_stop_err_mm(&r.metrics))
        })
        .collect()
}

/// One run's mean stop error (mm) over its hover windows, if it has any.
pub fn mean_stop_err_mm(m: &Metrics) -> Option<f64> {
    summarize(std::slice::from_ref(m)).stop_err_mean_mm
}

/// Two settings' values on the same flights, flight `i` at index `i` of both: the
/// differences `a[i] − b[i]` of the flights that have both. `None` when none has both.
pub fn paired_values(a: &[Option<f64>], b: &[Option<f64>]) -> Option<Paired> {
    // Each unit its own cluster: the cluster-robust error is then the plain one.
    let alone: Vec<usize> = (0..a.len()).collect();
    paired_clustered(a, b, &alone)
}

/// Two settings' values on the same units, as [`paired_values`], for units that come in
/// clusters, `cluster[i]` naming unit `i`'s (`compare`'s stops: the visits of one place in
/// one recording, whose errors share what that place does to the sensors, lap after lap).
/// The mean is over the units. Its standard error is the larger of the plain one (the
/// differences' sample standard deviation over √n) and the cluster-robust one
/// (CR1: the sums of each cluster's deviations from the mean, squared, over n², times
/// G/(G − 1) for G clusters), each a guard against the other's blind spot: the
/// cluster-robust one sees a place's bias repeated at every visit, the plain one the scatter
/// within places (a VO drift that grows lap after lap at every place alike, which the
/// clusters' sums cancel). The test has G − 1 degrees of freedom. With one unit a cluster
/// the two errors are the same. `None` when no unit has both values; no standard error
/// with fewer than 2 clusters.
pub fn paired_clustered<C: Ord + Copy>(
    a: &[Option<f64>],
    b: &[Option<f64>],
    cluster: &[C],
) -> Option<Paired> {
    let d: Vec<(C, f64)> = a
        .iter()
        .zip(b)
        .zip(cluster)
        .filter_map(|((&x, &y), &c)| Some((c, x? - y?)))
        .collect();
    if d.is_empty() {
        return None;
    }
    let n = d.len() as f64;
    let mean = d.iter().map(|x| x.1).sum::<f64>() / n;
    let mut sums = std::collections::BTreeMap::<C, f64>::new();
    for &(c, x) in &d {
        *sums.entry(c).or_default() += x - mean;
    }
    let g = sums.len();
    let standard_error_mm = (g >= 2).then(|| {
        let clustered: f64 =
            sums.values().map(|s| s * s).sum::<f64>() / (n * n) * g as f64 / (g - 1) as f64;
        let plain = d.iter().map(|x| (x.1 - mean).powi(2)).sum::<f64>() / (n - 1.0) / n;
        clustered.max(plain).sqrt()
    });
    Some(Paired {
        n: d.len(),
        mean_diff_mm: mean,
        standard_error_mm,
        a_better: d.iter().filter(|x| x.1 < 0.0).count(),
        dof: g.saturating_sub(1),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use scfuse_core::metrics::StopMetric;

    fn result(key: Key, trial: usize, stop_errs: &[f64]) -> RunResult {
        let per_stop = stop_errs
            .iter()
            .enumerate()
            .map(|(index, &e)| StopMetric {
                index,
                stop_err_mm: Some(e),
                stop_bias_mm: None,
                detect_err_mm: None,
                n: 1,
            })
            .collect();
        RunResult {
            key,
            trial,
            metrics: Metrics {
                per_stop,
                ..Metrics::default()
            },
        }
    }

    fn key(beta_mm: f64) -> Key {
        Key {
            method: Method::SelfCorrective,
            case: Case::Worst,
            beta_mm: Some(beta_mm),
            reading: Reading::Paper,
        }
    }

    #[test]
    fn a_paired_comparison_differences_each_trials_mean_stop_error() {
        let (a, b) = (key(30.0), key(60.0));
        // Trial means: a 11, 20, 33; b 10, 25, 30: differences 1, −5, 3 (mean −1/3).
        let results = [
            result(a, 0, &[10.0, 12.0]),
            result(b, 0, &[10.0]),
            result(a, 1, &[20.0]),
            result(b, 1, &[20.0, 30.0]),
            result(b, 2, &[30.0]),
            result(a, 2, &[33.0]),
        ];
        let p = paired(&results, a, b).expect("three trials");
        assert_eq!((p.n, p.a_better), (3, 1));
        assert!((p.mean_diff_mm + 1.0 / 3.0).abs() < 1e-12, "{p:?}");
        // Sample variance of (1, −5, 3) about −1/3: (16/9 + 196/9 + 100/9)/2 = 52/3.
        let se = p.standard_error_mm.expect("a standard error");
        assert!((se - (52.0f64 / 9.0).sqrt()).abs() < 1e-12, "{p:?}");
        // The other way round: the difference changes sign, the error does not.
        let q = paired(&results, b, a).expect("three trials");
        assert!(
            (q.mean_diff_mm - 1.0 / 3.0).abs() < 1e-12 && q.a_better == 2,
            "{q:?}"
        );

        // A trial with no hover window in one row is left out; one trial has no error.
        let one = [
            result(a, 0, &[10.0]),
            result(b, 0, &[12.0]),
            result(a, 1, &[]),
        ];
        let p = paired(&one, a, b).expect("one trial");
        assert_eq!((p.n, p.a_better, p.standard_error_mm), (1, 1, None));
        assert!((p.mean_diff_mm + 2.0).abs() < 1e-12);
        assert_eq!(paired(&one, a, key(90.0)), None);
        assert_eq!(p.told_apart(), None);
    }

    #[test]
    fn a_difference_is_told_apart_at_students_quantile() {
        let p = |mean_diff_mm, n: usize| Paired {
            n,
            mean_diff_mm,
            standard_error_mm: Some(1.0),
            a_better: 0,
            dof: n - 1,
        };
        // Ten trials: t = 2.262 at 9 degrees of freedom, where a normal 1.96 would call
        // 2.1 standard errors a difference.
        assert_eq!(p(2.1, 10).told_apart(), Some(false));
        assert_eq!(p(-2.3, 10).told_apart(), Some(true));
        assert_eq!(p(4.0, 3).told_apart(), Some(false));
        assert_eq!(p(2.0, 1000).told_apart(), Some(true));
        assert!((t_975(31) - 2.040).abs() < 0.002 && (t_975(120) - 1.980).abs() < 0.002);
        assert!(t_975(0).is_infinite());
    }

    /// Units in clusters: with one a cluster, the plain paired test; with a place's
    /// difference repeated at every visit, the test counts places, not visits; with a
    /// difference that varies within places alone, the plain error stands.
    #[test]
    fn clustered_units_are_tested_by_their_clusters() {
        let a: Vec<Option<f64>> = [3.0, 1.0, 4.0, 1.5, 5.0, 9.0, 2.0, 6.0].map(Some).to_vec();
        let b: Vec<Option<f64>> = [1.0, 1.5, 2.0, 1.0, 2.5, 6.0, 2.5, 3.0].map(Some).to_vec();
        let alone: Vec<usize> = (0..a.len()).collect();
        let c = paired_clustered(&a, &b, &alone).expect("pairs");
        // The plain paired test, by hand: differences 2, −0.5, 2, 0.5, 2.5, 3, −0.5, 3.
        let d = [2.0, -0.5, 2.0, 0.5, 2.5, 3.0, -0.5, 3.0];
        let mean = d.iter().sum::<f64>() / 8.0;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 7.0).sqrt();
        assert_eq!((c.n, c.a_better, c.dof), (8, 2, 7));
        assert!((c.mean_diff_mm - mean).abs() < 1e-12);
        let se = c.standard_error_mm.unwrap();
        assert!((se - sd / 8f64.sqrt()).abs() < 1e-12, "{se}");
        assert_eq!(paired_values(&a, &b), Some(c));
        // Three places visited four times each, each place's difference the same at every
        // visit (+1, +2, +4 mm, nothing else varies): twelve visits would tell +2.33 mm
        // from none; three places, whose own differences scatter by 1.5 mm, do not.
        let per_place = [1.0, 2.0, 4.0];
        let d: Vec<Option<f64>> = (0..12).map(|i| Some(per_place[i % 3])).collect();
        let zero = vec![Some(0.0); 12];
        let places: Vec<usize> = (0..12).map(|i| i % 3).collect();
        assert_eq!(paired_values(&d, &zero).unwrap().told_apart(), Some(true));
        let c = paired_clustered(&d, &zero, &places).expect("pairs");
        assert_eq!((c.n, c.dof), (12, 2));
        // CR1 of a mean over equal clusters: the cluster means' standard error.
        let (m, sd) = (
            7.0 / 3.0,
            ((1.0f64 - 7.0 / 3.0).powi(2) * 1.0
                + (2.0f64 - 7.0 / 3.0).powi(2)
                + (4.0f64 - 7.0 / 3.0).powi(2))
            .sqrt()
                / 2f64.sqrt(),
        );
        assert!((c.mean_diff_mm - m).abs() < 1e-12);
        assert!((c.standard_error_mm.unwrap() - sd / 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(c.told_apart(), Some(false));
        // A difference that grows lap after lap alike at every place: the clusters' sums
        // cancel, and the plain standard error is kept.
        let lap: Vec<Option<f64>> = (0..12).map(|i| Some(1.0 + (i / 3) as f64)).collect();
        let c = paired_clustered(&lap, &zero, &places).expect("pairs");
        // The plain error of the twelve: 1, 1, 1, 2, 2, 2, …, 4, 4, 4 about their mean 2.5.
        let plain = (3.0 * (2.25 + 0.25 + 0.25 + 2.25) / 11.0 / 12.0f64).sqrt();
        assert!((c.standard_error_mm.unwrap() - plain).abs() < 1e-12);
        assert_eq!(c.dof, 2);
        // One cluster: a mean, no test; a unit missing a value is left out.
        let one = paired_clustered(&d, &zero, &[0; 12]).expect("pairs");
        assert_eq!((one.standard_error_mm, one.told_apart()), (None, None));
        let mut gap = d.clone();
        gap[0] = None;
        assert_eq!(paired_clustered(&gap, &zero, &places).unwrap().n, 11);
    }
}
