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
