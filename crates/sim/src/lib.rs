//! # scfuse-sim
//!
//! A seeded simulator of the paper's laboratory testbed (González-Castaño et al. 2021,
//! §Hardware design, §Experimental motivation; SPEC §11): a 3 m square with four Pozyx
//! anchors, a 16-stop octagonal loop, UWB simulated at range level and trilaterated, and a
//! T265-like VO that drifts and underestimates displacement near the featureless surface X.
//!
//! Two readings of a VO reboot: [`simulate`] writes world-frame VO that never reboots (the
//! paper's offline bookkeeping, Table 1); [`closed_loop`] runs a method in the loop and
//! reboots the simulated VO on every `vo_restart`, so the method meets a sensor that
//! behaves like the real one (new session, new frame, ~1 s gap).
//!
//! Everything is a pure function of `(scenario, case, seed)`: no global RNG, no clock.

pub mod experiment;
pub mod fault;
pub mod flight;
pub mod scenario;
pub mod sensors;
pub mod tune;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scfuse_core::io::{PlanStop, TruthSample, VoLog};
use scfuse_core::methods::{session_mode, Pipeline};
use scfuse_core::run::RunOutput;
use scfuse_core::{Config, EventKind, Method, Outputs, Sample, UwbSample, P2};

pub use fault::Fault;
pub use scenario::{Case, Scenario};

/// A seed for one stream of one run, from a base seed and indices (SplitMix64 mixing).
pub fn seed_for(base: u64, parts: &[u64]) -> u64 {
    let mut z = base ^ 0x9E37_79B9_7F4A_7C15;
    for &p in parts {
        z = z
            .wrapping_add(p.wrapping_mul(0xBF58_476D_1CE4_E5B9))
            .wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

const STREAM_FLIGHT: u64 = 1;
const STREAM_UWB: u64 = 2;
const STREAM_VO: u64 = 3;

/// Everything a simulated flight produced.
#[derive(Clone, Debug)]
pub struct SimLogs {
    /// The plan with its hover times.
    pub plan: Vec<PlanStop>,
    /// Truth at every VO tick, with the hovered stop.
    pub truth: Vec<TruthSample>,
    /// UWB fixes.
    pub uwb: Vec<UwbSample>,
    /// VO samples.
    pub vo: VoLog,
    /// Stops with an intermittent anchor: `(stop, anchor)`.
    pub anchor_loss: Vec<(usize, usize)>,
    /// The VO's displacement scale in the loss zone this flight.
    pub vo_loss_scale: f64,
}

impl SimLogs {
    /// The stop positions.
    pub fn plan_points(&self) -> Vec<P2> {
        self.plan.iter().map(|s| s.p_mm).collect()
    }
}

struct Parts {
    flight: flight::Flight,
    uwb: Vec<UwbSample>,
    faults: sensors::UwbFaults,
    vo_rng: ChaCha8Rng,
}

fn parts(sc: &Scenario, seed: u64, fault: &Fault) -> Parts {
    let mut frng = ChaCha8Rng::seed_from_u64(seed_for(seed, &[STREAM_FLIGHT]));
    let flight = flight::Flight::new(&sc.flight, &mut frng);
    let mut urng = ChaCha8Rng::seed_from_u64(seed_for(seed, &[STREAM_UWB]));
    let mut faults = sensors::UwbFaults::draw(&sc.uwb, flight.plan.len(), &mut urng);
    faults.windows = fault.uwb_windows(&flight);
    let mut uwb = sensors::uwb(&sc.uwb, &flight, sc.flight.tag_z_mm, &faults, &mut urng);
    fault.post_uwb(&mut uwb);
    let vo_rng = ChaCha8Rng::seed_from_u64(seed_for(seed, &[STREAM_VO]));
    Parts {
        flight,
        uwb,
        faults,
        vo_rng,
    }
}

fn plan_of(f: &flight::Flight) -> Vec<PlanStop> {
    f.plan
        .iter()
        .zip(&f.hover_s)
        .map(|(&p, &h)| PlanStop {
            p_mm: p,
            hover_s: Some(h),
        })
        .collect()
}

fn truth_at(f: &flight::Flight, t: f64) -> TruthSample {
    let pose = f.pose(t);
    TruthSample {
        t_s: t,
        p_world_mm: pose.p,
        stop: pose.stop.map(|s| s as i64),
    }
}

/// Simulates a flight with world-frame VO that never reboots (the paper's reading).
pub fn simulate(sc: &Scenario, case: Case, seed: u64) -> SimLogs {
    simulate_with(sc, case, seed, &Fault::None)
}

/// [`simulate`] with a fault of the matrix injected ([`fault`]). A fault that reboots the
/// VO makes its log session-framed, with a `reset` column.
pub fn simulate_with(sc: &Scenario, case: Case, seed: u64, fault: &Fault) -> SimLogs {
    let sc = &fault.scenario(sc);
    let p = parts(sc, seed, fault);
    let sessions = fault.vo_sessions();
    let mut vo = sensors::Vo::new(&sc.vo, case, !sessions, &p.flight, p.vo_rng);
    let (reboots, gap) = fault.vo_reboots(&p.flight);
    let mut reboots = reboots.into_iter().peekable();
    let end = p.flight.duration();
    let mut samples = Vec::new();
    let mut truth = Vec::new();
    while vo.next_t() <= end {
        while let Some(t) = reboots.next_if(|&t| t <= vo.next_t()) {
            vo.reboot_with_gap(t, gap);
        }
        truth.push(truth_at(&p.flight, vo.next_t()));
        if let Some(s) = vo.next(&p.flight) {
            samples.push(s);
        }
    }
    let mut vo_log = VoLog {
        samples,
        has_reset: sessions,
    };
    fault.post_vo(&p.flight, &mut vo_log);
    SimLogs {
        plan: plan_of(&p.flight),
        truth,
        uwb: p.uwb,
        vo: vo_log,
        anchor_loss: p.faults.anchor_loss,
        vo_loss_scale: vo.loss_scale(),
    }
}

/// Simulates a flight with `method` in the loop: every `vo_restart` it asks for reboots
/// the simulated VO, whose log then carries a `reset` column (session frames, SPEC §7.3).
pub fn closed_loop(
    sc: &Scenario,
    case: Case,
    seed: u64,
    method: Method,
    cfg: &Config,
) -> (SimLogs, RunOutput) {
    let p = parts(sc, seed, &Fault::None);
    let plan = plan_of(&p.flight);
    let points: Vec<P2> = plan.iter().map(|s| s.p_mm).collect();
    let mut vo = sensors::Vo::new(&sc.vo, case, false, &p.flight, p.vo_rng);
    let mut pipe = Pipeline::new(method, cfg, &points, session_mode(cfg, true));
    let mut out = Outputs::default();
    let end = p.flight.duration();
    let (mut samples, mut truth) = (Vec::new(), Vec::new());
    let mut i = 0;
    let mut seen_events = 0;
    loop {
        let t_vo = vo.next_t();
        let vo_left = t_vo <= end;
        let uwb_next = p.uwb.get(i).filter(|u| !vo_left || u.t_s <= t_vo);
        if let Some(u) = uwb_next {
            pipe.push(&Sample::Uwb(*u), &mut out);
            i += 1;
        } else if vo_left {
            truth.push(truth_at(&p.flight, t_vo));
            if let Some(s) = vo.next(&p.flight) {
                pipe.push(&Sample::Vo(s), &mut out);
                samples.push(s);
            }
        } else {
            break;
        }
        for e in &out.events[seen_events..] {
            if matches!(e.kind, EventKind::VoRestart { .. }) {
                vo.reboot(e.t_s);
            }
        }
        seen_events = out.events.len();
    }
    pipe.finish(&mut out);
    let run = RunOutput::of(&pipe, out);
    let logs = SimLogs {
        plan,
        truth,
        uwb: p.uwb,
        vo: VoLog {
            samples,
            has_reset: true,
        },
        anchor_loss: p.faults.anchor_loss,
        vo_loss_scale: vo.loss_scale(),
    };
    (logs, run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_and_seed_sensitive() {
        let sc = Scenario::default();
        let a = simulate(&sc, Case::Worst, 7);
        let b = simulate(&sc, Case::Worst, 7);
        let c = simulate(&sc, Case::Worst, 8);
        assert_eq!(a.uwb, b.uwb);
        assert_eq!(a.vo, b.vo);
        assert_ne!(a.uwb, c.uwb);
        // Open and closed loop share the flight and the UWB.
        let (d, _) = closed_loop(
            &sc,
            Case::Worst,
            7,
            Method::SelfCorrective,
            &Config::default(),
        );
        assert_eq!(a.uwb, d.uwb);
        assert_eq!(a.truth.len(), d.truth.len());
    }

    #[test]
    fn scenario_toml_round_trips_and_rejects_unknown_keys() {
        let sc = Scenario::default();
        let text = sc.to_toml();
        let back = Scenario::from_toml("s", &text).expect("parses");
        assert_eq!(sc, back);
        // Points one to a line, other arrays inline; a scenario with more anchors too.
        assert!(
            text.contains("stops = [\n    [1000.0, 0.0],\n    [1500.0, 0.0],\n"),
            "{text}"
        );
        assert!(text.contains("\nloss_scale = [0.82, 0.92]\n"), "{text}");
        let mut more = sc.clone();
        more.uwb.anchors.push([1500.0, 1500.0, 2500.0]);
        let text = more.to_toml();
        assert!(
            text.contains("    [1500.0, 1500.0, 2500.0],\n]\n"),
            "{text}"
        );
        assert_eq!(Scenario::from_toml("s", &text).expect("parses"), more);
        let e = Scenario::from_toml("s.toml", "[uwb]\nrate = 3\n").unwrap_err();
        assert!(e.starts_with("s.toml:2:1:"), "{e}");
        let e = Scenario::from_toml("s.toml", "[flight]\nstops = [[0.0, 0.0]]\n").unwrap_err();
        assert!(e.contains("two stopping points"), "{e}");
        // A validation error points at the value at fault.
        assert!(e.starts_with("s.toml:2:9:"), "{e}");
        let e = Scenario::from_toml("s.toml", "# lab\n[uwb]\ndropout = 1.5\n").unwrap_err();
        assert!(e.starts_with("s.toml:3:11: uwb.dropout"), "{e}");
    }

    #[test]
    fn closed_loop_reboots_the_vo() {
        let (logs, run) = closed_loop(
            &Scenario::default(),
            Case::Worst,
            3,
            Method::SelfCorrective,
            &Config::default(),
        );
        let sessions: std::collections::BTreeSet<_> =
            logs.vo.samples.iter().filter_map(|s| s.reset).collect();
        assert!(run.restarts >= 1);
        assert_eq!(
            sessions.len(),
            run.restarts + 1,
            "one new session per restart"
        );
        // Each reboot leaves a gap of about a second in the VO output.
        let gaps = logs
            .vo
            .samples
            .windows(2)
            .filter(|w| w[1].t_s - w[0].t_s > 0.9)
            .count();
        assert_eq!(gaps, run.restarts);
    }
}
