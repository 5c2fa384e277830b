//! Where the facility's origin is, which way its axes point and when its clock started are
//! the facility's choice (SPEC §2: one world frame and one clock). A flight moved by a
//! rigid motion of the plane should come out moved by the same motion, and a flight on a
//! later clock on that clock, with every decision the same.
//!
//! A rule that read the coordinates or the times themselves, rather than their
//! differences, distances and angles (a test against an axis or against t = 0, a count
//! that depended on where a grid's cells fall, a heading not wrapped), would pass every
//! simulated flight, which all start at t = 0 near the origin with the first hop along x,
//! and fail on a real facility's frame. The flights here are the simulated laboratory's,
//! both cases, moved after simulation so that the sensors' errors are the same ones. They
//! are two flights that no rounding tips over a threshold: on others, the 1e-13 mm a moved
//! facility rounds differently can turn an α, β or γ comparison, and with it a decision
//! (ARCHITECTURE.md, "What the reproduction found", item 10). A rule that read the axes
//! changes these two at once, as SPEC's initial course does.
//!
//! One rule of SPEC's does depend on the axes: §4 starts the filter at ψ = 0 when §5 has
//! measured no course, and its P0 then puts the speed's uncertainty along the world's x
//! axis (`ekf::Ctra::course_unknown`). With `ekf.init_course = "unknown"` (beyond SPEC)
//! a rotation gives the same run; with SPEC's default it gives another run, as near as
//! another seed's.

use crate::readme_text::{extent, readme_says};
use scfuse_core::config::InitCourse;
use scfuse_core::io::{TruthSample, VoLog};
use scfuse_core::metrics::{evaluate, summarize};
use scfuse_core::types::{p2, Estimate, Event, StopRecord, UwbSample, P2};
use scfuse_core::{run, Config, Method};
use scfuse_sim::Case;

/// A rotation of the plane by `theta` (rad) about the origin, then a shift by `shift`.
#[derive(Clone, Copy)]
struct Motion {
    theta: f64,
    shift: P2,
}

impl Motion {
    fn apply(&self, p: P2) -> P2 {
        let (s, c) = self.theta.sin_cos();
        p2(c * p.x - s * p.y, s * p.x + c * p.y) + self.shift
    }

    fn undo(&self, q: P2) -> P2 {
        let p = q - self.shift;
        let (s, c) = (-self.theta).sin_cos();
        p2(c * p.x - s * p.y, s * p.x + c * p.y)
    }
}

/// A flight's logs, as `run::replay` takes them.
struct Logs {
    plan: Vec<P2>,
    uwb: Vec<UwbSample>,
    vo: VoLog,
}

fn simulated(case: Case, seed: u64) -> Logs {
    scfuse_sim::simulate(&scfuse_sim::Scenario::default(), case, seed).into()
}

impl From<scfuse_sim::SimLogs> for Logs {
    fn from(l: scfuse_sim::SimLogs) -> Self {
        Self {
            plan: l.plan_points(),
            uwb: l.uwb,
            vo: l.vo,
        }
    }
}

/// `l` with every position taken to `at` (the VO's too: the open-loop VO logs in the world
/// frame) and every heading to `heading`.
fn mapped(l: &Logs, at: impl Fn(P2) -> P2, heading: impl Fn(f64) -> f64) -> Logs {
    let mut vo = l.vo.clone();
    for s in &mut vo.samples {
        s.p_vo_mm = at(s.p_vo_mm);
        s.yaw_rad = s.yaw_rad.map(&heading);
        s.platform_yaw_rad = s.platform_yaw_rad.map(&heading);
    }
    Logs {
        plan: l.plan.iter().map(|&p| at(p)).collect(),
        uwb: l
            .uwb
            .iter()
            .map(|u| UwbSample {
                p_world_mm: at(u.p_world_mm),
                ..*u
            })
            .collect(),
        vo,
    }
}

/// `l` moved by `m`, every heading turned by its angle.
fn moved(l: &Logs, m: Motion) -> Logs {
    mapped(
        l,
        |p| m.apply(p),
        |a| scfuse_core::ekf::wrap_angle(a + m.theta),
    )
}

/// `l` with every time `dt_s` later.
fn later(l: &Logs, dt_s: f64) -> Logs {
    let mut vo = l.vo.clone();
    for s in &mut vo.samples {
        s.t_s += dt_s;
    }
    Logs {
        plan: l.plan.clone(),
        uwb: l
            .uwb
            .iter()
            .map(|u| UwbSample {
                t_s: u.t_s + dt_s,
                ..*u
            })
            .collect(),
        vo,
    }
}

/// An event's kind by name, without its numbers: the decisions a run took, in order.
fn kinds(events: &[Event]) -> Vec<String> {
    events
        .iter()
        .map(|e| {
            let d = format!("{:?}", e.kind);
            d.split([' ', '{', '('])
                .next()
                .unwrap_or_default()
                .to_owned()
        })
        .collect()
}

/// How far apart two runs' outputs lie once `back` has taken the second's positions and
/// times back to the first's: the largest difference of a position, a mutual error or a
/// stop estimate (mm) and of a time (s). Panics, naming `what`, at the first decision
/// taken otherwise: an estimate's source, a stop's source, points, correction or
/// divergence, the order of the events' kinds.
fn apart(
    what: &str,
    a: &run::RunOutput,
    b: &run::RunOutput,
    back: impl Fn(P2) -> P2,
    dt_s: f64,
) -> (f64, f64) {
    assert_eq!(a.estimates.len(), b.estimates.len(), "{what}: estimates");
    assert_eq!(a.restarts, b.restarts, "{what}: restarts");
    let (ka, kb) = (kinds(&a.events), kinds(&b.events));
    if let Some(i) = (0..ka.len().max(kb.len())).find(|&i| ka.get(i) != kb.get(i)) {
        panic!(
            "{what}: event {i}: {:?} against {:?}",
            a.events.get(i),
            b.events.get(i)
        );
    }
    let (mut mm, mut s) = (0.0_f64, 0.0_f64);
    for (i, (x, y)) in a.estimates.iter().zip(&b.estimates).enumerate() {
        let Estimate {
            t_s,
            p_world_mm,
            source,
            mutual_err_mm,
            ..
        } = *y;
        assert_eq!(x.source, source, "{what}: the source of estimate {i}");
        assert_eq!(
            x.mutual_err_mm.is_some(),
            mutual_err_mm.is_some(),
            "{what}: the mutual error of estimate {i}"
        );
        mm = mm.max((x.p_world_mm - back(p_world_mm)).norm());
        if let (Some(e), Some(f)) = (x.mutual_err_mm, mutual_err_mm) {
            mm = mm.max((e - f).abs());
        }
        s = s.max((x.t_s - (t_s - dt_s)).abs());
    }
    assert_eq!(a.stops.len(), b.stops.len(), "{what}: stops");
    for (x, y) in a.stops.iter().zip(&b.stops) {
        let StopRecord {
            index,
            est_mm,
            source,
            corrected,
            n_points,
            diverged,
            ..
        } = *y;
        let same = (
            x.source,
            x.corrected,
            x.n_points,
            x.diverged,
            x.est_mm.is_some(),
        ) == (source, corrected, n_points, diverged, est_mm.is_some());
        assert!(same, "{what}: stop {index}: {x:?} against {y:?}");
        if let (Some(p), Some(q)) = (x.est_mm, est_mm) {
            mm = mm.max((p - back(q)).norm());
        }
    }
    (mm, s)
}

/// The configuration of the runs: SPEC's, or with `ekf.init_course = "unknown"`.
fn config(course: InitCourse) -> Config {
    let mut cfg = Config::default();
    cfg.ekf.init_course = course;
    cfg
}

/// About 37°, and a shift of tens of metres: a facility's own frame.
const FACILITY: Motion = Motion {
    theta: 0.65,
    shift: P2::new(48_213.7, -20_517.3),
};

/// The flights of these tests: a worst and a best case.
const FLIGHTS: [(Case, u64); 2] = [(Case::Worst, 2), (Case::Best, 3)];

/// Runs every method on each flight `flight` simulates for [`FLIGHTS`] (`simulated`, the
/// laboratory's) and on `change` of it, and asserts the same decisions and, once `back` has
/// undone the change, positions within a micrometre and times within `dt_tol_s` of `dt_s`
/// later.
fn same_runs(
    flight: impl Fn(Case, u64) -> Logs,
    cfg: &Config,
    name: &str,
    change: impl Fn(&Logs) -> Logs,
    back: impl Fn(P2) -> P2 + Copy,
    dt_s: f64,
    dt_tol_s: f64,
) {
    for (case, seed) in FLIGHTS {
        let l = flight(case, seed);
        let lc = change(&l);
        for method in Method::ALL {
            let a = run::replay(method, cfg, &l.plan, &l.uwb, &l.vo);
            let b = run::replay(method, cfg, &lc.plan, &lc.uwb, &lc.vo);
            let what = format!("{method}, {case:?} seed {seed}, {name}");
            let (mm, s) = apart(&what, &a, &b, back, dt_s);
            assert!(mm < 1e-6, "{what}: {mm:e} mm apart");
            assert!(s <= dt_tol_s, "{what}: {s:e} s apart");
            if method == Method::SelfCorrective {
                assert!(a.restarts > 0, "{what}: a flight without corrections");
            }
        }
    }
}

/// Every method, on a worst-case and a best-case flight moved tens of metres from the
/// origin, with SPEC's configuration: the same decisions, the same positions moved back.
#[test]
fn a_flight_moved_gives_the_same_run_moved() {
    let shift = FACILITY.shift;
    same_runs(
        simulated,
        &config(InitCourse::Zero),
        "moved",
        |l| moved(l, Motion { theta: 0.0, shift }),
        |q| q - shift,
        0.0,
        0.0,
    );
}

/// The same flights moved and turned, with `ekf.init_course = "unknown"`: the same
/// decisions, the same positions moved back.
#[test]
fn a_flight_moved_and_turned_gives_the_same_run_with_no_initial_course() {
    same_runs_in_the_facility(&config(InitCourse::Unknown), "moved and turned");
}

/// [`same_runs`] of the laboratory's flights moved and turned into [`FACILITY`]'s frame.
fn same_runs_in_the_facility(cfg: &Config, name: &str) {
    same_runs(
        simulated,
        cfg,
        name,
        |l| moved(l, FACILITY),
        |q| FACILITY.undo(q),
        0.0,
        0.0,
    );
}

/// The same flights moved and turned with no initial course and the two options beyond
/// SPEC that take a centre of several fixes on: the hover anchor and the gross-fix gate.
/// Both centres are spatial medians (`types::spatial_median`), which turn with the frame,
/// so the decisions stay the same: every refused fix and every anchored output. The
/// flights exercise both: the gate refuses fixes, and the anchor moves outputs.
#[test]
fn a_flight_moved_and_turned_gives_the_same_run_with_the_anchor_and_the_gate() {
    let mut cfg = config(InitCourse::Unknown);
    cfg.correction.hover_anchor = true;
    cfg.ekf.gate_k = 3.0;
    let (mut refused, mut anchored) = (0, 0);
    for (case, seed) in FLIGHTS {
        let l = simulated(case, seed);
        let out = run::replay(Method::SelfCorrective, &cfg, &l.plan, &l.uwb, &l.vo);
        refused += out
            .events
            .iter()
            .filter(|e| format!("{:?}", e.kind).contains("gross fix left out"))
            .count();
        anchored += out
            .estimates
            .iter()
            .filter(|e| e.source == scfuse_core::types::Source::Fused)
            .count();
    }
    assert!(
        refused > 0 && anchored > 0,
        "{refused} fixes refused, {anchored} anchored"
    );
    same_runs_in_the_facility(&cfg, "moved and turned, anchored and gated");
}

/// `inspect`'s readings of the flights moved and turned into [`FACILITY`]'s frame are the
/// same distances, times and ratios, and its hover positions the same positions moved:
/// the UWB positions it reads at each approach, each hover and each scale window are
/// spatial medians, which turn with the frame. With the coordinate-wise median there
/// (before session 45), the turned flights' closest approaches came out up to 6.7 mm from
/// the flights' own, their hover positions up to 23 mm, and the best case's VO scale
/// compared 39 windows instead of 42.
#[test]
fn inspect_reads_a_flight_moved_and_turned_alike() {
    let cfg = Config::default();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + a.abs());
    let same = |a: &[Option<f64>], b: &[Option<f64>]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| match (x, y) {
                (Some(x), Some(y)) => close(*x, *y),
                (x, y) => x == y,
            })
    };
    for (case, seed) in FLIGHTS {
        let l = simulated(case, seed);
        let m = moved(&l, FACILITY);
        let a = scfuse_core::inspect::inspect(&cfg, &l.uwb, &l.vo, &l.plan);
        let b = scfuse_core::inspect::inspect(&cfg, &m.uwb, &m.vo, &m.plan);
        let name = format!("{case:?} {seed}");
        assert!(
            a.stops.iter().flatten().count() >= 10,
            "{name}: {:?}",
            a.stops
        );
        assert!(
            same(&a.stops, &b.stops),
            "{name}: approaches {:?} against {:?}",
            a.stops,
            b.stops
        );
        assert!(
            same(&a.stop_hovers, &b.stop_hovers),
            "{name}: hovers {:?} against {:?}",
            a.stop_hovers,
            b.stop_hovers
        );
        assert!(
            a.hovers.len() >= 10 && a.hovers.len() == b.hovers.len(),
            "{name}"
        );
        for (h, g) in a.hovers.iter().zip(&b.hovers) {
            assert!(
                close(h.t0_s, g.t0_s) && close(h.t1_s, g.t1_s),
                "{name}: {h:?} {g:?}"
            );
            assert!(
                (FACILITY.apply(h.uwb_mm) - g.uwb_mm).norm() < 1e-6,
                "{name}: {h:?} {g:?}"
            );
        }
        let (sa, sb) = (a.vo_scale.expect("windows"), b.vo_scale.expect("windows"));
        assert_eq!(sa.windows, sb.windows, "{name}");
        for (x, y) in [(sa.median, sb.median), (sa.p10, sb.p10), (sa.p90, sb.p90)] {
            assert!(close(x, y), "{name}: scale {sa:?} against {sb:?}");
        }
    }
}

/// The same flights on a clock that started a day earlier: the same decisions, every time
/// a day later and every position the same (a day's 86,400 s keep f64 times to about
/// 1e-11 s).
#[test]
fn a_flight_on_a_later_clock_gives_the_same_run_later() {
    let dt_s = 86_400.0;
    same_runs(
        simulated,
        &config(InitCourse::Zero),
        "a day later",
        |l| later(l, dt_s),
        |q| q,
        dt_s,
        1e-9,
    );
}

/// With SPEC's ψ = 0, turning a flight changes its run from the second fix on (the test
/// above would fail), by as much as another seed would: self-corrective's mean stop error
/// over five flights of each case, each turned by three angles, moves by less than a
/// millimetre, and by nothing with no initial course. Prints the figures of the README.
#[test]
fn with_specs_initial_course_a_turned_flight_is_another_flight_alike() {
    let angles = [0.65, std::f64::consts::FRAC_PI_2, std::f64::consts::PI];
    let mut largest = [0.0_f64; 2];
    let mut n = 0;
    for case in [Case::Worst, Case::Best] {
        for seed in 1..=5 {
            let sim = scfuse_sim::simulate(&scfuse_sim::Scenario::default(), case, seed);
            let sim_truth = sim.truth.clone();
            let l = Logs::from(sim);
            for theta in angles {
                let m = Motion {
                    theta,
                    shift: FACILITY.shift,
                };
                let lm = moved(&l, m);
                let truth: Vec<_> = sim_truth
                    .iter()
                    .map(|t| TruthSample {
                        p_world_mm: m.apply(t.p_world_mm),
                        ..*t
                    })
                    .collect();
                for (k, course) in [InitCourse::Zero, InitCourse::Unknown]
                    .into_iter()
                    .enumerate()
                {
                    let cfg = config(course);
                    let err = |plan: &[P2], truth: &[TruthSample], l: &Logs| {
                        let out = run::replay(Method::SelfCorrective, &cfg, &l.plan, &l.uwb, &l.vo);
                        let m =
                            evaluate(plan, truth, &out.estimates, Some(&out.stops), out.restarts);
                        summarize(&[m]).stop_err_mean_mm.expect("stops evaluated")
                    };
                    let d = err(&lm.plan, &truth, &lm) - err(&l.plan, &sim_truth, &l);
                    largest[k] = largest[k].max(d.abs());
                }
                n += 1;
            }
        }
    }
    println!(
        "{n} turned flights: self-corrective's mean stop error moved by up to {:.2} mm with \
         SPEC's initial course, {:.2} mm with none",
        largest[0], largest[1]
    );
    assert!(
        largest[0] > 0.0,
        "SPEC's ψ = 0 no longer depends on the axes"
    );
    assert!(largest[0] < 1.0, "{:.2} mm", largest[0]);
    assert!(largest[1] < 1e-6, "{:e} mm", largest[1]);
    readme_says(&[format!(
        "self-corrective's mean stop error moves by up to {:.2} mm",
        largest[0]
    )]);
}

/// What no initial course does to the demo's trials (10 of each case, the laboratory, in
/// the paper's reading): self-corrective's stops and the filtered UWB, every row lower than
/// with SPEC's ψ = 0, and the difference the first stop's. Prints the figures of the
/// README.
#[test]
fn no_initial_course_on_the_demos_trials() {
    use scfuse_sim::experiment::{rows, run, Experiment, Reading};
    let results = |course: InitCourse| {
        let e = Experiment {
            methods: vec![Method::SelfCorrective, Method::CtraUwb],
            closed_loop_methods: vec![],
            anchored_methods: vec![],
            config: config(course),
            ..Experiment::default()
        };
        run(&e, true, &|| {})
    };
    let (spec_runs, none_runs) = (results(InitCourse::Zero), results(InitCourse::Unknown));
    // Where the difference lies: each stop's error, run by run, the first stop against the
    // others (mm, summed over the runs of self-corrective).
    let (mut first, mut others, mut n) = (0.0, 0.0_f64, 0);
    for (a, b) in spec_runs.iter().zip(&none_runs) {
        assert_eq!(a.key, b.key);
        if a.key.method != Method::SelfCorrective {
            continue;
        }
        n += 1;
        for (x, y) in a.metrics.per_stop.iter().zip(&b.metrics.per_stop) {
            let d = y.stop_err_mm.unwrap_or(0.0) - x.stop_err_mm.unwrap_or(0.0);
            if x.index == 0 {
                first += d;
            } else {
                others += d;
            }
        }
    }
    println!("self-corrective, summed over its runs: the first stop {first:.2} mm, the others {others:.2} mm");
    assert!(
        first < 0.0 && others.abs() < first.abs() / 4.0,
        "{first:.2}, {others:.2}"
    );
    readme_says(&[format!(
        "summed over self-corrective's {n} runs, {} mm at the first stop and {others:+.2} mm \
         over all the others",
        format!("{first:+.2}").replace('-', "−")
    )]);
    let table = |runs: &[scfuse_sim::experiment::RunResult]| {
        rows(runs)
            .into_iter()
            .filter(|r| r.key.reading == Reading::Paper)
            .map(|r| {
                let name = match r.key.beta_mm {
                    Some(b) => format!("{} {:?} β {b}", r.key.method, r.key.case),
                    None => format!("{} {:?}", r.key.method, r.key.case),
                };
                (name, r.summary.stop_err_mean_mm.expect("stops evaluated"))
            })
            .collect::<Vec<_>>()
    };
    let (spec, none) = (table(&spec_runs), table(&none_runs));
    assert_eq!(spec.len(), 6, "{spec:?}");
    let mut said = Vec::new();
    let mut lower = Vec::new();
    for ((name, a), (name_b, b)) in spec.iter().zip(&none) {
        assert_eq!(name, name_b);
        println!("{name}: {a:.2} mm with SPEC's initial course, {b:.2} mm with none");
        // As the README's figures give it: the difference of the two rounded.
        let d = ((a * 100.0).round() - (b * 100.0).round()) / 100.0;
        assert!(d > 0.0, "{name}: {b:.2} against {a:.2} mm");
        lower.push(d);
        said.push(format!("{a:.2} → {b:.2}"));
    }
    let (least, most) = extent(&lower);
    said.push(format!("in every row, by {least:.2} to {most:.2} mm"));
    readme_says(&said);
}

/// With the VO frame fitted to the UWB (`correction.vo_frame = "estimate"`, as
/// `examples/real-logs.toml` has it) the VO's own frame is the VO's: moving and turning the
/// world about a VO left as it was, or the VO's frame under a world left as it was, gives
/// the same decisions, the positions moved with the world, for every method (§7.3's fit,
/// `align::estimate_frame`, finds the motion, and nothing after it reads the axes).
#[test]
fn a_fitted_vo_frame_follows_the_world_and_not_the_vo() {
    let mut cfg = config(InitCourse::Unknown);
    cfg.correction.vo_frame = scfuse_core::config::VoFrame::Estimate;
    let vo_own = Motion {
        theta: -2.2,
        shift: p2(-3_000.0, 7_500.0),
    };
    same_runs(
        simulated,
        &cfg,
        "the world moved about the VO",
        |l| Logs {
            vo: l.vo.clone(),
            ..moved(l, FACILITY)
        },
        |q| FACILITY.undo(q),
        0.0,
        0.0,
    );
    same_runs(
        simulated,
        &cfg,
        "the VO's frame moved",
        |l| Logs {
            plan: l.plan.clone(),
            uwb: l.uwb.clone(),
            vo: moved(l, vo_own).vo,
        },
        |q| q,
        0.0,
        0.0,
    );
}

/// `l` mirrored across the world's x axis (y → −y, every heading negated): the logs of a
/// facility whose axes are left-handed.
fn mirrored(l: &Logs) -> Logs {
    mapped(l, |p| p2(p.x, -p.y), |a| -a)
}

/// A flight mirrored across the x axis gives the mirrored run, with SPEC's configuration:
/// SPEC's ψ = 0 is its own mirror image, and no rule takes a turn one way for the other.
#[test]
fn a_flight_mirrored_gives_the_same_run_mirrored() {
    same_runs(
        simulated,
        &config(InitCourse::Zero),
        "mirrored",
        mirrored,
        |q| p2(q.x, -q.y),
        0.0,
        0.0,
    );
}

/// A rebooted VO starts each session at (0, 0) with its axes along the drone's heading
/// (SPEC §7.3), which is the drone's choice, not the facility's: the same flight with each
/// session's frame turned by its own angle gives the same run, in the same world frame,
/// for every method. θ_b is measured from the session's motion, so it takes the turn
/// back, and the anchor's median of the hovering VO positions is their spatial median,
/// which turns with them (`frame::Frames::instance_ended`). The flights are the fault
/// matrix's reset storm (nine sessions: the first anchored at the first stop's hover, the
/// last at the next stop's after the storm).
#[test]
fn a_vo_session_turned_gives_the_same_run() {
    let cfg = config(InitCourse::Zero);
    for (case, seed) in FLIGHTS {
        let l = reset_storm(case, seed);
        let sessions: std::collections::BTreeSet<i64> =
            l.vo.samples.iter().filter_map(|s| s.reset).collect();
        let out = run::replay(Method::SelfCorrective, &cfg, &l.plan, &l.uwb, &l.vo);
        let anchored = kinds(&out.events)
            .iter()
            .filter(|k| k.as_str() == "VoAligned")
            .count();
        println!(
            "{case:?} seed {seed}: {} sessions, {anchored} anchored",
            sessions.len()
        );
        // The first at the first stop's hover, the last at the hover after the storm (the
        // ones between last 0.25 s each).
        assert!(sessions.len() > 5, "{} sessions", sessions.len());
        assert!(anchored >= 2, "{anchored} sessions anchored");
    }
    same_runs(
        reset_storm,
        &cfg,
        "sessions turned",
        sessions_turned,
        |q| q,
        0.0,
        0.0,
    );
}

/// The fault matrix's reset-storm flight: a VO log in session frames.
fn reset_storm(case: Case, seed: u64) -> Logs {
    scfuse_sim::simulate_with(
        &scfuse_sim::Scenario::default(),
        case,
        seed,
        &scfuse_sim::fault::Fault::VoResetStorm,
    )
    .into()
}

/// `l` with each VO session's frame turned about its origin by an angle of its own, far
/// from any multiple of a right angle.
fn sessions_turned(l: &Logs) -> Logs {
    let mut vo = l.vo.clone();
    for s in &mut vo.samples {
        let b = s.reset.expect("a session log");
        let theta = 0.4 + 1.3 * b as f64;
        let turn = Motion {
            theta,
            shift: P2::zeros(),
        };
        s.p_vo_mm = turn.apply(s.p_vo_mm);
        s.yaw_rad = s.yaw_rad.map(|a| scfuse_core::ekf::wrap_angle(a + theta));
    }
    Logs {
        plan: l.plan.clone(),
        uwb: l.uwb.clone(),
        vo,
    }
}
