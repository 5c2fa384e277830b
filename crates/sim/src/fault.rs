//! The fault matrix (issue 7): named sensor faults layered on a simulated flight of the
//! lab testbed, each runnable by `scfuse simulate --fault NAME` and reported by the demo.
//!
//! Faults hit one place of the flight so their effect can be read: the hover at
//! [`FAULT_STOP`] (the 9th stop, (2000, 3000), away from surface X) or the segment that
//! leaves it. UWB faults act at range level before trilateration, like the real ones;
//! VO faults act on the VO output. Everything else about the flight (its random draws
//! included) is the same as without the fault, so a row compares with the `none` row.

use scfuse_core::io::VoLog;
use scfuse_core::UwbSample;

use crate::flight::Flight;
use crate::scenario::Scenario;
use crate::sensors::{UwbFault, UwbWindow};

/// The stop whose hover (or departing segment) the faults hit.
pub const FAULT_STOP: usize = 8;

/// The plan index the faults hit in a plan of `n_stops`: [`FAULT_STOP`], or the last stop
/// of a shorter plan.
pub fn target_stop(n_stops: usize) -> usize {
    FAULT_STOP.min(n_stops.saturating_sub(1))
}

/// Where an outage starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// 0.2 s after leaving [`FAULT_STOP`]: the drone is flying.
    Segment,
    /// 0.5 s after arriving at [`FAULT_STOP`]: the drone is hovering.
    Stop,
}

/// One fault of the matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// No fault: the reference row.
    None,
    /// No UWB fix for `secs` seconds, starting at `at`.
    UwbOutage {
        /// Where it starts.
        at: Place,
        /// Length (s).
        secs: f64,
    },
    /// One anchor unheard for the whole hover at [`FAULT_STOP`].
    AnchorLoss,
    /// +500 mm NLOS bias on one anchor's ranges for 2 s of the hover at [`FAULT_STOP`].
    NlosBurst,
    /// The VO repeats its last value for 3 s from the departure, then resumes without the
    /// motion it missed (a tracking loss).
    VoFreeze,
    /// The VO jumps by (300, −200) mm mid-segment and stays offset, with no reset flag (a
    /// relocalisation the driver did not report).
    VoJump,
    /// Eight VO reboots 0.25 s apart mid-segment, each a new session (`reset` column).
    VoResetStorm,
    /// The VO underestimates displacement on every segment (scale 0.88), not only near
    /// surface X.
    VoScaleLoss,
    /// The VO clock steps 0.5 s ahead of the UWB clock at mid-flight.
    ClockStep,
    /// Every 50th UWB fix and every 50th VO sample has a NaN coordinate.
    NanRows,
}

/// A named fault with what it does, in words.
#[derive(Clone, Copy, Debug)]
pub struct Named {
    /// The name `--fault` takes.
    pub name: &'static str,
    /// The fault.
    pub fault: Fault,
    /// One line for tables and `--help`.
    pub what: &'static str,
    /// The documented bound (mm) on the mean stop error at the two stops the fault
    /// reaches, with the default configuration; a test asserts it. The long UWB outages
    /// have wide bounds because SPEC §7.1 holds the last selection: if it was the UWB,
    /// the output stays at the frozen y_u until the UWB returns (the option
    /// `correction.uwb_lost_vo_after_s` hands it to the VO instead).
    pub bound_mm: f64,
}

/// Bound (mm) on the mean stop error over all stops, for every fault.
pub const BOUND_ALL_STOPS_MM: f64 = 50.0;
/// Bound (mm) on the largest instantaneous error anywhere, for every fault.
pub const BOUND_WORST_MM: f64 = 700.0;

const fn outage(
    name: &'static str,
    at: Place,
    secs: f64,
    what: &'static str,
    bound_mm: f64,
) -> Named {
    Named {
        name,
        fault: Fault::UwbOutage { at, secs },
        what,
        bound_mm,
    }
}

/// Every fault of the matrix, `none` first.
pub const ALL: [Named; 15] = [
    Named {
        name: "none",
        fault: Fault::None,
        what: "no fault (reference)",
        bound_mm: 40.0,
    },
    outage(
        "uwb-outage-segment-1s",
        Place::Segment,
        1.0,
        "no UWB for 1 s in flight",
        40.0,
    ),
    outage(
        "uwb-outage-segment-5s",
        Place::Segment,
        5.0,
        "no UWB for 5 s from a departure",
        200.0,
    ),
    outage(
        "uwb-outage-segment-10s",
        Place::Segment,
        10.0,
        "no UWB for 10 s from a departure",
        250.0,
    ),
    outage(
        "uwb-outage-stop-1s",
        Place::Stop,
        1.0,
        "no UWB for 1 s at a stop",
        40.0,
    ),
    outage(
        "uwb-outage-stop-5s",
        Place::Stop,
        5.0,
        "no UWB for 5 s from an arrival",
        60.0,
    ),
    outage(
        "uwb-outage-stop-10s",
        Place::Stop,
        10.0,
        "no UWB for 10 s from an arrival",
        200.0,
    ),
    Named {
        name: "anchor-loss-stop",
        fault: Fault::AnchorLoss,
        what: "one anchor unheard for a whole stop",
        bound_mm: 50.0,
    },
    Named {
        name: "nlos-burst",
        fault: Fault::NlosBurst,
        what: "+500 mm NLOS on one anchor for 2 s at a stop",
        bound_mm: 120.0,
    },
    Named {
        name: "vo-freeze",
        fault: Fault::VoFreeze,
        what: "VO repeats its value for 3 s, then resumes offset",
        bound_mm: 40.0,
    },
    Named {
        name: "vo-jump",
        fault: Fault::VoJump,
        what: "VO jumps 361 mm mid-segment, no reset flag",
        bound_mm: 40.0,
    },
    Named {
        name: "vo-reset-storm",
        fault: Fault::VoResetStorm,
        what: "8 VO reboots in 2 s mid-segment",
        bound_mm: 40.0,
    },
    Named {
        name: "vo-scale-loss",
        fault: Fault::VoScaleLoss,
        what: "VO scale 0.88 on every segment",
        bound_mm: 40.0,
    },
    Named {
        name: "clock-step",
        fault: Fault::ClockStep,
        what: "VO clock steps 0.5 s ahead at mid-flight",
        bound_mm: 40.0,
    },
    Named {
        name: "nan-rows",
        fault: Fault::NanRows,
        what: "NaN in every 50th UWB and VO row",
        bound_mm: 40.0,
    },
];

/// The fault called `name`.
pub fn by_name(name: &str) -> Option<Fault> {
    ALL.iter().find(|n| n.name == name).map(|n| n.fault)
}

/// Start and end of the hover at [`target_stop`].
fn hover(flight: &Flight) -> (f64, f64) {
    flight
        .hover_interval(target_stop(flight.plan.len()))
        .unwrap_or((0.5 * flight.duration(), 0.5 * flight.duration()))
}

impl Fault {
    /// The scenario the flight runs in (only the scale loss changes it).
    pub fn scenario(&self, sc: &Scenario) -> Scenario {
        let mut sc = sc.clone();
        if *self == Fault::VoScaleLoss {
            sc.vo.scale = 0.88;
        }
        sc
    }

    /// The UWB faults over time for this flight.
    pub fn uwb_windows(&self, flight: &Flight) -> Vec<UwbWindow> {
        let (h0, h1) = hover(flight);
        let w = |t0: f64, t1: f64, kind| vec![UwbWindow { t0, t1, kind }];
        match *self {
            Fault::UwbOutage { at, secs } => {
                let t0 = match at {
                    Place::Segment => h1 + 0.2,
                    Place::Stop => h0 + 0.5,
                };
                w(t0, t0 + secs, UwbFault::Outage)
            }
            Fault::AnchorLoss => w(h0, h1, UwbFault::AnchorOut(0)),
            Fault::NlosBurst => w(h0 + 1.0, h0 + 3.0, UwbFault::RangeBias(1, 500.0)),
            _ => Vec::new(),
        }
    }

    /// Times of the VO reboots the fault forces, with their output gap (s).
    pub fn vo_reboots(&self, flight: &Flight) -> (Vec<f64>, f64) {
        let (_, h1) = hover(flight);
        match self {
            Fault::VoResetStorm => ((0..8).map(|k| h1 + 0.5 + 0.25 * k as f64).collect(), 0.05),
            _ => (Vec::new(), 0.0),
        }
    }

    /// Whether the VO log is in session frames (with a `reset` column).
    pub fn vo_sessions(&self) -> bool {
        *self == Fault::VoResetStorm
    }

    /// Applies the faults that act on the VO output.
    pub fn post_vo(&self, flight: &Flight, vo: &mut VoLog) {
        let (_, h1) = hover(flight);
        let s = &mut vo.samples;
        match *self {
            Fault::VoFreeze => {
                let (t0, t1) = (h1, h1 + 3.0);
                let Some(i0) = s.iter().position(|v| v.t_s >= t0) else {
                    return;
                };
                let frozen = s[i0].p_vo_mm;
                let i1 = s.iter().position(|v| v.t_s >= t1).unwrap_or(s.len());
                let offset = s
                    .get(i1)
                    .map_or(scfuse_core::P2::zeros(), |v| frozen - v.p_vo_mm);
                for v in &mut s[i0..i1] {
                    v.p_vo_mm = frozen;
                    v.confidence = Some(0.0);
                }
                for v in &mut s[i1..] {
                    v.p_vo_mm += offset;
                }
            }
            Fault::VoJump => {
                let t0 = h1 + 0.6;
                for v in s.iter_mut().filter(|v| v.t_s >= t0) {
                    v.p_vo_mm += scfuse_core::p2(300.0, -200.0);
                }
            }
            Fault::ClockStep => {
                let t0 = 0.5 * flight.duration();
                for v in s.iter_mut().filter(|v| v.t_s >= t0) {
                    v.t_s += 0.5;
                }
            }
            Fault::NanRows => {
                for v in s.iter_mut().skip(25).step_by(50) {
                    v.p_vo_mm.y = f64::NAN;
                }
            }
            _ => {}
        }
    }

    /// Applies the faults that act on the UWB output.
    pub fn post_uwb(&self, uwb: &mut [UwbSample]) {
        if *self == Fault::NanRows {
            for u in uwb.iter_mut().skip(10).step_by(50) {
                u.p_world_mm.x = f64::NAN;
            }
        }
    }
}

/// One row of the fault matrix: the self-corrective method over `trials` flights.
#[derive(Clone, Debug, PartialEq)]
pub struct MatrixRow {
    /// Fault name.
    pub name: &'static str,
    /// What the fault does.
    pub what: &'static str,
    /// Its documented bound on `fault_stop_err_mm` ([`Named::bound_mm`]).
    pub bound_mm: f64,
    /// Trials run.
    pub trials: usize,
    /// Stops in all trials.
    pub stops: usize,
    /// Stops with an estimate.
    pub found: usize,
    /// Stops without an estimate that were reported missed with a warning event.
    pub missed_warned: usize,
    /// Mean over hovered stops of the SPEC §10 stop error (mm).
    pub stop_err_mean_mm: f64,
    /// Mean stop error at the stop the fault hits and the next one (mm).
    pub fault_stop_err_mm: f64,
    /// Largest instantaneous |output − truth| anywhere in any trial (mm).
    pub worst_err_mm: f64,
    /// Non-finite numbers in every output (estimates, stops, events).
    pub nan_count: usize,
    /// Input samples dropped and reported (non-finite or out of order).
    pub dropped: u64,
    /// VO restarts requested, over all trials.
    pub restarts: usize,
}

/// Runs every fault of [`ALL`] for `trials` flights of `case` through `self-corrective`
/// with `cfg`, in parallel when asked (the rows do not depend on it).
pub fn matrix(
    sc: &Scenario,
    case: crate::Case,
    cfg: &scfuse_core::Config,
    trials: usize,
    base_seed: u64,
    parallel: bool,
) -> Vec<MatrixRow> {
    use rayon::prelude::*;
    let jobs: Vec<(usize, usize)> = (0..ALL.len())
        .flat_map(|f| (0..trials).map(move |t| (f, t)))
        .collect();
    let one = |&(f, t): &(usize, usize)| {
        let seed = crate::experiment::trial_seed(base_seed, case, t);
        trial(sc, case, cfg, seed, &ALL[f].fault)
    };
    let runs: Vec<Trial> = if parallel {
        jobs.par_iter().map(one).collect()
    } else {
        jobs.iter().map(one).collect()
    };
    ALL.iter()
        .enumerate()
        .map(|(f, n)| {
            let mine: Vec<&Trial> = jobs
                .iter()
                .zip(&runs)
                .filter(|((jf, _), _)| *jf == f)
                .map(|(_, r)| r)
                .collect();
            let errs: Vec<f64> = mine
                .iter()
                .flat_map(|r| r.stop_errs.iter().copied())
                .collect();
            let near: Vec<f64> = mine
                .iter()
                .flat_map(|r| r.fault_errs.iter().copied())
                .collect();
            MatrixRow {
                name: n.name,
                what: n.what,
                bound_mm: n.bound_mm,
                trials: mine.len(),
                stops: mine.iter().map(|r| r.stops).sum(),
                found: mine.iter().map(|r| r.found).sum(),
                missed_warned: mine.iter().map(|r| r.missed_warned).sum(),
                stop_err_mean_mm: mean(&errs),
                fault_stop_err_mm: mean(&near),
                worst_err_mm: mine.iter().map(|r| r.worst).fold(0.0, f64::max),
                nan_count: mine.iter().map(|r| r.nan).sum(),
                dropped: mine.iter().map(|r| r.dropped).sum(),
                restarts: mine.iter().map(|r| r.restarts).sum(),
            }
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

struct Trial {
    fault_errs: Vec<f64>,
    stops: usize,
    found: usize,
    missed_warned: usize,
    stop_errs: Vec<f64>,
    worst: f64,
    nan: usize,
    dropped: u64,
    restarts: usize,
}

fn trial(
    sc: &Scenario,
    case: crate::Case,
    cfg: &scfuse_core::Config,
    seed: u64,
    fault: &Fault,
) -> Trial {
    use scfuse_core::{metrics, run, EventKind, Method};
    let logs = crate::simulate_with(sc, case, seed, fault);
    let plan = logs.plan_points();
    let out = run::replay(Method::SelfCorrective, cfg, &plan, &logs.uwb, &logs.vo);
    let m = metrics::evaluate(
        &plan,
        &logs.truth,
        &out.estimates,
        Some(&out.stops),
        out.restarts,
    );
    let warned = |k: usize| {
        let needle = format!("stop {k} missed");
        out.events.iter().any(
            |e| matches!(&e.kind, EventKind::Warning { message } if message.starts_with(&needle)),
        )
    };
    let missed: Vec<usize> = out
        .stops
        .iter()
        .filter(|s| s.est_mm.is_none())
        .map(|s| s.index)
        .collect();
    let mut truth = metrics::TruthCursor::new(&logs.truth);
    let worst = out
        .estimates
        .iter()
        .filter_map(|e| truth.at(e.t_s).map(|t| (e.p_world_mm - t).norm()))
        .fold(0.0, f64::max);
    let bad = |v: f64| usize::from(!v.is_finite());
    let nan = out
        .estimates
        .iter()
        .map(|e| {
            bad(e.t_s)
                + bad(e.p_world_mm.x)
                + bad(e.p_world_mm.y)
                + e.mutual_err_mm.map_or(0, bad)
                + e.var_mm2.map_or(0, bad)
        })
        .sum::<usize>()
        + out
            .stops
            .iter()
            .map(|s| s.est_mm.map_or(0, |p| bad(p.x) + bad(p.y)) + bad(s.w_mm.x) + bad(s.w_mm.y))
            .sum::<usize>()
        + out.events.iter().map(|e| bad(e.t_s)).sum::<usize>();
    let k = target_stop(plan.len());
    Trial {
        fault_errs: m
            .per_stop
            .iter()
            .filter(|s| s.index == k || s.index == k + 1)
            .filter_map(|s| s.stop_err_mm)
            .collect(),
        stops: plan.len(),
        found: out.stops.iter().filter(|s| s.est_mm.is_some()).count(),
        missed_warned: missed.iter().filter(|&&k| warned(k)).count(),
        stop_errs: m.per_stop.iter().filter_map(|s| s.stop_err_mm).collect(),
        worst,
        nan,
        dropped: out.stats.non_finite + out.stats.out_of_order,
        restarts: out.restarts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_found() {
        for n in &ALL {
            assert_eq!(by_name(n.name), Some(n.fault), "{}", n.name);
            assert_eq!(ALL.iter().filter(|m| m.name == n.name).count(), 1);
        }
        assert_eq!(by_name("nope"), None);
    }
}
