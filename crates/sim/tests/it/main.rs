//! The simulator against the paper: calibration of the raw rows, and the qualitative
//! claims of its Results section (SPEC §11–§12).
// Tests may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use scfuse_core::metrics::Summary;
use scfuse_core::Method;
use scfuse_sim::experiment::{rows, run, Experiment, Reading, Row};
use scfuse_sim::Case;

mod equivariance;
mod found;
// Shared with the root crate's tests, which use more of it.
#[path = "../../../../tests/it/readme_text.rs"]
#[allow(dead_code)]
mod readme_text;
use readme_text::{architecture_says, extent, range, readme_says, thousands};

fn summary(rows: &[Row], m: Method, c: Case, beta: Option<f64>) -> Summary {
    rows.iter()
        .find(|r| {
            r.key.method == m
                && r.key.case == c
                && r.key.beta_mm == beta
                && r.key.reading == Reading::Paper
        })
        .unwrap_or_else(|| panic!("no row {m} {c:?} {beta:?}"))
        .summary
        .clone()
}

fn within(v: f64, target: f64, tol: f64) -> bool {
    (v - target).abs() <= tol * target
}

/// The smallest and largest of `v`, each with two decimals, as the README gives a range
/// (`0.87 to 1.29`).
fn range2(v: &[f64]) -> String {
    range(v, 2)
}

#[test]
fn raw_rows_are_calibrated_to_the_paper() {
    // The calibration targets of SPEC §11: raw Pozyx path RMSE 76.5 mm (average of both
    // cases), RealSense 10.61 mm best and 84.55 mm worst, each within ±25 %, over the
    // demo's 10 trials.
    let e = Experiment {
        methods: vec![Method::Uwb, Method::Vo],
        closed_loop_methods: vec![],
        ..Experiment::default()
    };
    let res = run(&e, true, &|| {});
    let r = rows(&res);
    let uwb = 0.5
        * (summary(&r, Method::Uwb, Case::Best, None)
            .rmse_path_mm
            .unwrap()
            + summary(&r, Method::Uwb, Case::Worst, None)
                .rmse_path_mm
                .unwrap());
    let vo_b = summary(&r, Method::Vo, Case::Best, None)
        .rmse_path_mm
        .unwrap();
    let vo_w = summary(&r, Method::Vo, Case::Worst, None)
        .rmse_path_mm
        .unwrap();
    assert!(within(uwb, 76.50, 0.25), "raw UWB path RMSE {uwb:.2}");
    assert!(within(vo_b, 10.61, 0.25), "VO best path RMSE {vo_b:.2}");
    assert!(within(vo_w, 84.55, 0.25), "VO worst path RMSE {vo_w:.2}");
}

#[test]
fn the_papers_qualitative_claims_hold() {
    let e = Experiment {
        trials: 6,
        closed_loop_methods: vec![],
        methods: vec![
            Method::SelfCorrective,
            Method::FusionAvg,
            Method::FusionDirect,
            Method::Vo,
            Method::Uwb,
            Method::CtraUwb,
        ],
        ..Experiment::default()
    };
    let r = rows(&run(&e, true, &|| {}));
    let stop = |m, c, b| summary(&r, m, c, b).stop_err_mean_mm.unwrap();
    // Worst case: self-corrective beats both fusions and the VO, below 50 mm and at most
    // half of each fusion's error (issue acceptance).
    let sc = stop(Method::SelfCorrective, Case::Worst, Some(30.0));
    for m in [Method::FusionAvg, Method::FusionDirect, Method::Vo] {
        let other = stop(m, Case::Worst, None);
        assert!(
            sc < other,
            "worst: self-corrective {sc:.1} vs {m} {other:.1}"
        );
    }
    assert!(sc < 50.0, "{sc}");
    assert!(sc <= 0.5 * stop(Method::FusionAvg, Case::Worst, None));
    assert!(sc <= 0.5 * stop(Method::FusionDirect, Case::Worst, None));
    // Best case: both fusions are close to the VO.
    let vo = stop(Method::Vo, Case::Best, None);
    for m in [Method::FusionAvg, Method::FusionDirect] {
        let f = stop(m, Case::Best, None);
        assert!(
            (f - vo).abs() <= (0.5 * vo).max(5.0),
            "best: {m} {f:.1} vs VO {vo:.1}"
        );
    }
    // Filtered UWB beats raw UWB in both cases.
    for c in Case::ALL {
        assert!(stop(Method::CtraUwb, c, None) < stop(Method::Uwb, c, None));
    }
    // The direct fusion suffers more than the average fusion when the VO fails.
    assert!(
        stop(Method::FusionDirect, Case::Worst, None) > stop(Method::FusionAvg, Case::Worst, None)
    );
}

/// Beyond SPEC: `correction.hover_anchor` anchors the hovering VO on the hover's mean raw
/// UWB offset (the demo's "hover-anchored" rows). In both cases and at both β it must
/// lower self-corrective's stop error, by 15 % over the four, and not worsen the path;
/// the stops found stay SPEC's.
#[test]
fn hover_anchor_lowers_the_stop_error() {
    let e = Experiment {
        trials: 4,
        methods: vec![Method::SelfCorrective],
        closed_loop_methods: vec![],
        ..Experiment::default()
    };
    assert_eq!(e.anchored_methods, [Method::SelfCorrective]);
    let r = rows(&run(&e, true, &|| {}));
    let row = |c: Case, b: f64, reading: Reading| {
        r.iter()
            .find(|x| {
                x.key.method == Method::SelfCorrective
                    && x.key.case == c
                    && x.key.beta_mm == Some(b)
                    && x.key.reading == reading
            })
            .expect("the row")
            .summary
            .clone()
    };
    let (mut total_spec, mut total_anchored) = (0.0, 0.0);
    for c in Case::ALL {
        for b in [30.0, 60.0] {
            let (a, h) = (row(c, b, Reading::Paper), row(c, b, Reading::HoverAnchor));
            let (sa, sh) = (a.stop_err_mean_mm.unwrap(), h.stop_err_mean_mm.unwrap());
            assert!(
                sh < sa,
                "{c:?} β {b}: stop error {sh:.2} mm anchored, {sa:.2} mm SPEC"
            );
            total_spec += sa;
            total_anchored += sh;
            let (pa, ph) = (a.rmse_path_mm.unwrap(), h.rmse_path_mm.unwrap());
            assert!(ph <= pa + 0.5, "{c:?} β {b}: path {ph:.2} vs {pa:.2} mm");
            // The same stops found and corrected: only the output rows change.
            assert_eq!(a.restarts, h.restarts);
            assert_eq!(a.detect_err_mean_mm, h.detect_err_mean_mm);
        }
    }
    assert!(
        total_anchored < 0.85 * total_spec,
        "stop error summed over the cases and β: {total_anchored:.1} mm anchored, {total_spec:.1} mm SPEC"
    );
}

/// The paper's laboratory three times as large, with a noisier UWB (ranges σ 120 mm
/// instead of 82): its filtered UWB errs by several times SPEC's β = 30 mm at the stops.
fn noisy_hall() -> scfuse_sim::Scenario {
    let mut sc = scfuse_sim::Scenario::default();
    let s = 3.0;
    for p in &mut sc.flight.stops {
        p[0] *= s;
        p[1] *= s;
    }
    for a in &mut sc.uwb.anchors {
        a[0] *= s;
        a[1] *= s;
    }
    for c in &mut sc.uwb.columns {
        c.x *= s;
        c.y *= s;
    }
    let scale = |r: &mut scfuse_sim::scenario::Rect| {
        r.x0 *= s;
        r.y0 *= s;
        r.x1 *= s;
        r.y1 *= s;
    };
    if let Some(z) = sc.uwb.multipath_zone.as_mut() {
        scale(z);
    }
    scale(&mut sc.vo.loss_zone);
    sc.uwb.range_sd_mm = 120.0;
    sc
}

/// Self-corrective's mean stop error per case (mm) over `trials`, at β = 30 mm.
fn self_corrective_stops(
    sc: scfuse_sim::Scenario,
    cfg: scfuse_core::Config,
    trials: usize,
) -> Vec<(Case, f64)> {
    let e = Experiment {
        scenario: sc,
        trials,
        betas: vec![30.0],
        config: cfg,
        methods: vec![Method::SelfCorrective],
        closed_loop_methods: vec![],
        anchored_methods: vec![],
        ..Experiment::default()
    };
    let r = rows(&run(&e, true, &|| {}));
    Case::ALL
        .into_iter()
        .map(|c| {
            let s = summary(&r, Method::SelfCorrective, c, Some(30.0));
            (c, s.stop_err_mean_mm.expect("stops"))
        })
        .collect()
}

/// Beyond SPEC: `correction.beta_noise_k` raises β to the filtered UWB's own error at the
/// hovers. Where that error is well above β (the noisy hall) and the VO is right (the
/// best case), it must lower the stop error by 15 % or more; where the VO loses its
/// references (the worst case), and anywhere in the paper's laboratory, it must not raise
/// it by more than 1.5 mm.
#[test]
fn beta_noise_floor_follows_a_noisy_uwb() {
    let mut raised = scfuse_core::Config::default();
    raised.correction.beta_noise_k = 3.0;
    let spec = self_corrective_stops(noisy_hall(), scfuse_core::Config::default(), 10);
    let floor = self_corrective_stops(noisy_hall(), raised.clone(), 10);
    // The README's "A UWB noisier than β" gives both cases (best first).
    readme_says(&[format!(
        "where the best case goes from {:.2} to {:.2} mm and the worst from {:.2} to {:.2}",
        spec[0].1, floor[0].1, spec[1].1, floor[1].1
    )]);
    for ((c, a), (_, b)) in spec.iter().zip(&floor) {
        eprintln!("noisy hall, {c:?}: SPEC {a:.2} mm, beta_noise_k = 3 {b:.2} mm");
        let bound = match c {
            Case::Best => 0.85 * a,
            Case::Worst => a + 1.5,
        };
        assert!(
            *b < bound,
            "{c:?}: {b:.2} mm with the floor, {a:.2} mm SPEC"
        );
    }
    let spec = self_corrective_stops(
        scfuse_sim::Scenario::default(),
        scfuse_core::Config::default(),
        10,
    );
    let floor = self_corrective_stops(scfuse_sim::Scenario::default(), raised, 10);
    for ((c, a), (_, b)) in spec.iter().zip(&floor) {
        eprintln!("laboratory, {c:?}: SPEC {a:.2} mm, beta_noise_k = 3 {b:.2} mm");
        assert!(
            *b < a + 1.5,
            "{c:?}: {b:.2} mm with the floor, {a:.2} mm SPEC"
        );
    }
}

/// [`scfuse_core::metrics::variance_fit`] of method `m` on `logs` with `mavlink.uwb_var =
/// v`: between the SPEC §10 hover windows and within them.
fn variance_fit(
    logs: &scfuse_sim::SimLogs,
    m: Method,
    v: scfuse_core::config::UwbVar,
) -> [scfuse_core::metrics::VarianceFit; 2] {
    let mut cfg = scfuse_core::Config::default();
    cfg.mavlink.uwb_var = v;
    let plan = logs.plan_points();
    let out = scfuse_core::run::replay(m, &cfg, &plan, &logs.uwb, &logs.vo);
    let windows = scfuse_core::metrics::hover_windows(&logs.truth, &plan);
    scfuse_core::metrics::variance_fit(&out.estimates, &logs.truth, &windows)
}

/// The scenarios the variances sent are held to: the laboratory, its UWB at 10 Hz, its UWB
/// twice as noisy, and the noisy hall.
fn variance_scenarios() -> [(&'static str, scfuse_sim::Scenario); 4] {
    let mut ten_hz = scfuse_sim::Scenario::default();
    ten_hz.uwb.rate_hz = 10.0;
    let mut twice = scfuse_sim::Scenario::default();
    twice.uwb.range_sd_mm *= 2.0;
    [
        ("laboratory", scfuse_sim::Scenario::default()),
        ("UWB at 10 Hz", ten_hz),
        ("UWB twice as noisy", twice),
        ("noisy hall", noisy_hall()),
    ]
}

/// Beyond SPEC: with `mavlink.uwb_var = "consistent"` the variance carried by the
/// estimates made from filtered UWB (what `stream --mavlink` sends) must match the error
/// the truth shows, as a mean over a flight: the mean squared error per axis over the mean
/// variance within 0.5 to 2, on the laboratory, a UWB at 10 Hz, a UWB twice as noisy and
/// the noisy hall, both cases, three flights each, for `ctra-uwb` and self-corrective.
/// `fusion-direct`'s fused rows, whose filter the VO pulls, must not understate it by
/// more than 2 either (where the VO is right they overstate it: the UWB's innovations
/// read its noise beside a P the VO keeps small). `fusion-avg`, and `hybrid`'s fusion,
/// filter the mean of the two sensors, so half a VO's drift is in every fix they take and
/// no innovation shows it;
/// "consistent" adds that share, read from the two sensors' disagreement, and must be
/// within 0.5 to 2 there too (`fusion-avg`: 4.3 to 46 in the worst case without it;
/// `hybrid`, which averages the corrected VO, about the same with it or without). Everywhere
/// "consistent" must be ten times nearer than P, and SPEC's P (`"p"`) must understate the
/// error 20-fold or more.
#[test]
fn the_consistent_variance_matches_the_filtered_uwb_error() {
    use scfuse_core::config::UwbVar;
    use scfuse_core::metrics::VarianceFit;
    // Per method and case, over the scenarios: the ratio with "consistent" and with P.
    let mut read: Vec<(Method, Case, f64, f64)> = Vec::new();
    for (name, sc) in &variance_scenarios() {
        for case in Case::ALL {
            let flights: Vec<_> = (1..=3)
                .map(|seed| scfuse_sim::simulate(sc, case, seed))
                .collect();
            for (m, least, most) in [
                (Method::CtraUwb, 0.5, 2.0),
                (Method::SelfCorrective, 0.5, 2.0),
                (Method::FusionDirect, 0.0, 2.0),
                (Method::FusionAvg, 0.5, 2.0),
                (Method::Hybrid, 0.5, 2.0),
            ] {
                // Over the three flights, both phases.
                let ratio = |v: UwbVar| {
                    flights
                        .iter()
                        .flat_map(|logs| variance_fit(logs, m, v))
                        .fold(VarianceFit::default(), VarianceFit::plus)
                        .ratio()
                        .unwrap_or_else(|| panic!("{name} {case:?} {m}: no variance"))
                };
                let (ratio, p_ratio) = (ratio(UwbVar::Consistent), ratio(UwbVar::P));
                eprintln!(
                    "{name}, {case:?}, {m}: error over variance {p_ratio:.1} with P, \
                     {ratio:.2} consistent"
                );
                assert!(
                    (least..most).contains(&ratio) && ratio < p_ratio / 10.0,
                    "{name} {case:?} {m}: {ratio:.2} with \"consistent\", {p_ratio:.1} with P"
                );
                assert!(p_ratio > 20.0, "{name} {case:?} {m}: {p_ratio:.1} with P");
                read.push((m, case, ratio, p_ratio));
            }
        }
    }
    // The README's "The covariance sent" gives these ranges.
    let of = |ms: &[Method], cases: &[Case], p: bool| -> Vec<f64> {
        read.iter()
            .filter(|r| ms.contains(&r.0) && cases.contains(&r.1))
            .map(|r| if p { r.3 } else { r.2 })
            .collect()
    };
    let filtered = [Method::CtraUwb, Method::SelfCorrective];
    let with_p = of(&filtered, &Case::ALL, true);
    let (lo, hi) = extent(&with_p);
    let (best, worst) = (&[Case::Best][..], &[Case::Worst][..]);
    readme_says(&[
        format!(
            "{} with `\"consistent\"` (1.75 to 4.71 at `c9eed31`), {} to {} with P.",
            range2(&of(&filtered, &Case::ALL, false)),
            thousands(lo),
            thousands(hi)
        ),
        format!(
            "read {} where the VO loses its references and {} where it is right",
            range2(&of(&[Method::FusionDirect], worst, false)),
            range2(&of(&[Method::FusionDirect], best, false))
        ),
        format!(
            "The same sim test prints {} in the worst case and {} in the best for \
             `fusion-avg`, {} for `hybrid`",
            range2(&of(&[Method::FusionAvg], worst, false)),
            range2(&of(&[Method::FusionAvg], best, false)),
            range2(&of(&[Method::Hybrid], &Case::ALL, false))
        ),
    ]);
    architecture_says(&[
        format!(
            "self-corrective and `ctra-uwb` each) {}, against",
            range2(&of(&filtered, &Case::ALL, false))
        ),
        format!(
            "the UWB's alone give {} there, and overstate it where the VO is right ({})",
            range2(&of(&[Method::FusionDirect], worst, false)),
            range2(&of(&[Method::FusionDirect], best, false))
        ),
    ]);
}

/// The consistent variance follows the flight's phase, not only its mean: on three
/// worst-case laboratory flights, the error over the variance sent stays within 0.5 to 2
/// both within the SPEC §10 hover windows and between them, and what is sent between
/// them is larger, as the error is (the filter's lag).
#[test]
fn the_consistent_variance_follows_the_phase() {
    use scfuse_core::config::UwbVar;
    use scfuse_core::metrics::VarianceFit;
    let flights: Vec<_> = (1..=3)
        .map(|seed| scfuse_sim::simulate(&scfuse_sim::Scenario::default(), Case::Worst, seed))
        .collect();
    // Per method: the error and what is sent (mm per axis) and their ratio, per phase.
    let mut read = Vec::new();
    for m in [Method::CtraUwb, Method::SelfCorrective] {
        let fits = flights
            .iter()
            .map(|logs| variance_fit(logs, m, UwbVar::Consistent))
            .fold([VarianceFit::default(); 2], |[a, b], [c, d]| {
                [a.plus(c), b.plus(d)]
            });
        let mut sent = [0.0; 2];
        for ((phase, fit), sd) in ["between the stops", "at the hovers"]
            .iter()
            .zip(fits)
            .zip(&mut sent)
        {
            let ((err, s), ratio) = (
                fit.rms_mm().expect("estimates"),
                fit.ratio().expect("a variance"),
            );
            *sd = s;
            read.push((err, s, ratio));
            eprintln!(
                "{m}, {phase}: error {err:.1} mm per axis, {s:.1} mm sent, error over variance {ratio:.2}"
            );
            assert!((0.5..2.0).contains(&ratio), "{m} {phase}: {ratio:.2}");
        }
        assert!(sent[0] > sent[1], "{m}: {sent:?}");
    }
    // The README's "The covariance sent": ctra-uwb's rows between the windows and within
    // them, then self-corrective's ratios.
    let [between, at, sc_between, sc_at] = read[..] else {
        panic!("two methods, two phases: {read:?}")
    };
    readme_says(&[format!(
        "`ctra-uwb`'s error is {:.1} mm per axis against {:.1} mm sent ({:.2} in variance), \
         within them {:.1} against {:.1} mm ({:.2}); self-corrective's {:.2} and {:.2}.",
        between.0, between.1, between.2, at.0, at.1, at.2, sc_between.2, sc_at.2
    )]);
    architecture_says(&[
        format!(
            "`ctra-uwb`'s error between the stops is {:.1} mm per axis against {:.1} mm sent",
            between.0, between.1
        ),
        format!("at the hovers {:.1} against {:.1} mm.", at.0, at.1),
    ]);
}

#[test]
fn parallel_equals_serial() {
    let e = Experiment {
        trials: 2,
        ..Experiment::default()
    };
    let a = run(&e, true, &|| {});
    let b = run(&e, false, &|| {});
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.key, y.key);
        assert_eq!(x.metrics, y.metrics);
    }
}

mod faults {
    use scfuse_core::Config;
    use scfuse_sim::fault::{self, Fault, Place, BOUND_ALL_STOPS_MM, BOUND_WORST_MM};
    use scfuse_sim::{simulate_with, Case, Scenario};

    /// Every fault of the matrix keeps its documented bounds (issue 7): no NaN out, every
    /// stop found or reported missed with a warning, the stop error at the faulted stops
    /// within the fault's bound, and the global bounds.
    #[test]
    fn every_fault_keeps_its_documented_bounds() {
        let rows = fault::matrix(
            &Scenario::default(),
            Case::Worst,
            &Config::default(),
            3,
            1,
            true,
        );
        assert_eq!(rows.len(), fault::ALL.len());
        for r in &rows {
            assert_eq!(r.nan_count, 0, "{}: NaN in the outputs", r.name);
            assert_eq!(
                r.found + r.missed_warned,
                r.stops,
                "{}: a missed stop without a warning",
                r.name
            );
            assert!(
                r.stop_err_mean_mm <= BOUND_ALL_STOPS_MM,
                "{}: stop error {:.1} mm over all stops",
                r.name,
                r.stop_err_mean_mm
            );
            assert!(
                r.fault_stop_err_mm <= r.bound_mm,
                "{}: {:.1} mm at the faulted stops, bound {}",
                r.name,
                r.fault_stop_err_mm,
                r.bound_mm
            );
            assert!(
                r.worst_err_mm <= BOUND_WORST_MM,
                "{}: worst {:.0} mm",
                r.name,
                r.worst_err_mm
            );
        }
        let nan = rows.iter().find(|r| r.name == "nan-rows").expect("row");
        assert!(nan.dropped > 0, "NaN rows are dropped and counted");
        let none = rows.iter().find(|r| r.name == "none").expect("row");
        assert_eq!(none.dropped, 0);
    }

    /// A plan shorter than FAULT_STOP is faulted at its last stop, and the matrix scores
    /// that stop (not the absent ninth, which would read as 0 mm).
    #[test]
    fn a_short_plan_is_faulted_and_scored_at_its_last_stop() {
        let mut sc = Scenario::default();
        sc.flight.stops.truncate(4);
        assert_eq!(fault::target_stop(sc.flight.stops.len()), 3);
        let rows = fault::matrix(&sc, Case::Worst, &Config::default(), 1, 1, true);
        for r in &rows {
            assert!(
                r.fault_stop_err_mm > 0.0 && r.fault_stop_err_mm.is_finite(),
                "{}: {} mm at the faulted stop",
                r.name,
                r.fault_stop_err_mm
            );
        }
    }

    /// The faults do what they say on the logs.
    #[test]
    fn faults_change_the_logs_as_named() {
        let sc = Scenario::default();
        let base = simulate_with(&sc, Case::Worst, 4, &Fault::None);
        let gap = |f: &Fault| {
            let l = simulate_with(&sc, Case::Worst, 4, f);
            l.uwb
                .windows(2)
                .map(|w| w[1].t_s - w[0].t_s)
                .fold(0.0, f64::max)
        };
        assert!(gap(&Fault::None) < 0.9);
        let g = gap(&Fault::UwbOutage {
            at: Place::Segment,
            secs: 5.0,
        });
        assert!((5.0..5.2).contains(&g), "outage gap {g}");
        let storm = simulate_with(&sc, Case::Worst, 4, &Fault::VoResetStorm);
        assert!(storm.vo.has_reset);
        let sessions: std::collections::BTreeSet<_> =
            storm.vo.samples.iter().filter_map(|v| v.reset).collect();
        assert_eq!(sessions.len(), 9, "8 reboots make 9 sessions");
        let step = simulate_with(&sc, Case::Worst, 4, &Fault::ClockStep);
        let jump = step
            .vo
            .samples
            .windows(2)
            .map(|w| w[1].t_s - w[0].t_s)
            .fold(0.0, f64::max);
        assert!((0.5..0.51).contains(&jump), "clock step {jump}");
        let nan = simulate_with(&sc, Case::Worst, 4, &Fault::NanRows);
        assert!(nan.uwb.iter().any(|u| u.p_world_mm.x.is_nan()));
        assert!(nan.vo.samples.iter().any(|v| v.p_vo_mm.y.is_nan()));
        // The flight and the UWB draws are those of the reference.
        assert_eq!(nan.truth, base.truth);
        assert_eq!(nan.uwb.len(), base.uwb.len());
    }

    /// Beyond SPEC: `uwb_lost_vo_after_s` hands the output to the VO during a long UWB
    /// outage instead of holding the frozen UWB position.
    #[test]
    fn uwb_lost_option_bounds_long_outages() {
        let mut cfg = Config::default();
        let spec = fault::matrix(&Scenario::default(), Case::Worst, &cfg, 3, 1, true);
        cfg.correction.uwb_lost_vo_after_s = 1.0;
        let lost = fault::matrix(&Scenario::default(), Case::Worst, &cfg, 3, 1, true);
        let get = |rows: &[fault::MatrixRow], n: &str| {
            rows.iter().find(|r| r.name == n).expect("row").clone()
        };
        for n in ["uwb-outage-segment-10s", "uwb-outage-stop-10s"] {
            let (a, b) = (get(&spec, n), get(&lost, n));
            assert!(
                b.fault_stop_err_mm < 0.6 * a.fault_stop_err_mm && b.fault_stop_err_mm < 35.0,
                "{n}: {:.1} mm with the option, {:.1} without",
                b.fault_stop_err_mm,
                a.fault_stop_err_mm
            );
            assert!(b.worst_err_mm < a.worst_err_mm, "{n}");
        }
        // Without an outage the option changes nothing.
        assert_eq!(get(&spec, "none"), get(&lost, "none"));
    }

    /// Beyond SPEC: `restart_near_only` keeps a late instance end (a frozen VO still
    /// "hovering" at the stop the drone left) from pulling the UWB filter back there.
    #[test]
    fn restart_near_only_removes_the_freeze_glitch() {
        let mut cfg = Config::default();
        let spec = fault::matrix(&Scenario::default(), Case::Worst, &cfg, 3, 1, true);
        cfg.correction.restart_near_only = true;
        let near = fault::matrix(&Scenario::default(), Case::Worst, &cfg, 3, 1, true);
        let get = |rows: &[fault::MatrixRow], n: &str| {
            rows.iter().find(|r| r.name == n).expect("row").clone()
        };
        let (a, b) = (get(&spec, "vo-freeze"), get(&near, "vo-freeze"));
        assert!(
            b.worst_err_mm < 0.8 * a.worst_err_mm,
            "worst {:.0} mm with the option, {:.0} without",
            b.worst_err_mm,
            a.worst_err_mm
        );
        let (a, b) = (get(&spec, "none"), get(&near, "none"));
        assert!((a.stop_err_mean_mm - b.stop_err_mean_mm).abs() < 0.5);
        assert!(b.worst_err_mm <= a.worst_err_mm + 1.0);
    }
}

/// What [`the_vo_variance_against_the_vo_rows_error`] reads of one scenario and case: the
/// RMS error per axis of self-corrective's VO rows (mm), its square over the configured
/// variance, the RMS of the measured variance they carry (mm) and the error's square over
/// it, the error before the first correction and after it, and the rows before it.
#[derive(Debug, Clone, Copy)]
struct VoRows {
    err: f64,
    ratio: f64,
    carried: f64,
    measured: f64,
    before: f64,
    after: f64,
    rows_before: usize,
}

/// The README's sentences ("The covariance sent") of `read`: the four scenarios of
/// [`variance_scenarios`], best case then worst.
fn vo_rows_said(read: &[VoRows]) -> Vec<String> {
    let [lab_b, lab_w, ten_b, ten_w, two_b, two_w, hall_b, hall_w] = read[..] else {
        panic!("four scenarios, two cases: {read:?}")
    };
    let err = |p: [VoRows; 2]| range(&p.map(|r| r.err), 1);
    let all = |f: fn(&VoRows) -> f64| read.iter().map(f).collect::<Vec<_>>();
    vec![
        format!(
            "err by {:.1} and {:.1} mm per axis in the laboratory (best and worst case, {:.2} \
             and {:.2} times the variance), but by {} mm with the UWB at 10 Hz, {} mm with it \
             twice as noisy, and {:.1} mm in the noisy hall's worst case ({:.2} times)",
            lab_b.err,
            lab_w.err,
            lab_b.ratio,
            lab_w.ratio,
            err([ten_b, ten_w]),
            err([two_b, two_w]),
            hall_w.err,
            hall_w.ratio
        ),
        format!(
            "before it they err by {} mm (the simulated VO starts in the world frame exactly), \
             after it by {} mm.",
            range(&all(|r| r.before), 1),
            range(&all(|r| r.after), 1)
        ),
        format!(
            "{:.1} and {:.1} mm in the laboratory, {:.1} and {:.1} mm at 10 Hz, {:.1} and {:.1} \
             mm twice as noisy, {:.1} and {:.1} mm in the noisy hall, so the squared error over \
             the variance runs {} where the configured one runs {}.",
            lab_b.carried,
            lab_w.carried,
            ten_b.carried,
            ten_w.carried,
            two_b.carried,
            two_w.carried,
            hall_b.carried,
            hall_w.carried,
            range2(&all(|r| r.measured)),
            range2(&all(|r| r.ratio))
        ),
        format!(
            "the noisy hall's best case, whose VO rows err by {:.1} mm for the first {}.",
            hall_b.before,
            thousands(hall_b.rows_before as f64)
        ),
    ]
}

/// The VO's variance, configured (`mavlink.vo_var_m2`, SPEC §13) or, beyond SPEC, measured
/// (`mavlink.vo_var = "consistent"`): the self-corrective rows whose source is the VO, over
/// the same scenarios (three flights of each case), err by what the configured variance
/// says in the laboratory and by more where the UWB that corrects the VO is noisier or
/// sparser. The selection keeps it bounded (the VO is output only within β of the
/// filtered UWB): the mean squared error per axis over the configured variance must stay
/// below 6, and not below 0.5. The measured one is the configured one until the first
/// correction places the VO from the UWB, which must make the VO rows err by more, and
/// then follows the UWB (the scatter of the stop estimates the corrections move the VO
/// to): its ratio must stay within 0.4 to 2,
/// nearer 1 at its farthest than the configured one's, and the variance it carries must
/// grow from the laboratory to every noisier or sparser UWB. The variance takes no part
/// in the estimates, which must be the same bits either way.
#[test]
fn the_vo_variance_against_the_vo_rows_error() {
    use scfuse_core::types::{EventKind, Source};
    let configured = scfuse_core::Config::default();
    let vo_var_mm2 = configured.mavlink.vo_var_m2 * 1e6;
    let mut cfg = configured.clone();
    cfg.mavlink.vo_var = scfuse_core::config::VoVar::Consistent;
    // The farthest ratio of each reading from 1, as |ln ratio|.
    let (mut far_configured, mut far_consistent) = (0.0f64, 0.0f64);
    let mut lab_carried = 0.0f64;
    // Per scenario and case (in the order of `variance_scenarios` and `Case::ALL`).
    let mut read: Vec<VoRows> = Vec::new();
    for (name, sc) in &variance_scenarios() {
        for case in Case::ALL {
            let (mut err2, mut var, mut n) = (0.0, 0.0, 0usize);
            // The squared error per axis and the rows, before the first correction and after.
            let mut split = [(0.0, 0usize); 2];
            for seed in 1..=3 {
                let logs = scfuse_sim::simulate(sc, case, seed);
                let plan = logs.plan_points();
                let replay = |cfg: &scfuse_core::Config| {
                    scfuse_core::run::replay(
                        Method::SelfCorrective,
                        cfg,
                        &plan,
                        &logs.uwb,
                        &logs.vo,
                    )
                };
                let out = replay(&cfg);
                if seed == 1 {
                    let plain = replay(&configured);
                    assert_eq!(plain.estimates.len(), out.estimates.len());
                    assert!(
                        plain
                            .estimates
                            .iter()
                            .zip(&out.estimates)
                            .all(|(a, b)| a.p_world_mm == b.p_world_mm && a.source == b.source),
                        "{name} {case:?}: the estimates moved with the variance"
                    );
                    assert!(plain
                        .estimates
                        .iter()
                        .all(|e| e.source != Source::Vo || e.var_mm2.is_none()));
                }
                let first_correction = out
                    .events
                    .iter()
                    .find(|e| matches!(e.kind, EventKind::Correction { .. }))
                    .map_or(f64::INFINITY, |e| e.t_s);
                let mut truth = scfuse_core::metrics::TruthCursor::new(&logs.truth);
                for e in out.estimates.iter().filter(|e| e.source == Source::Vo) {
                    if let Some(t) = truth.at(e.t_s) {
                        let e2 = 0.5 * (e.p_world_mm - t).norm_squared();
                        err2 += e2;
                        let part = &mut split[usize::from(e.t_s >= first_correction)];
                        part.0 += e2;
                        part.1 += 1;
                        let v = e.var_mm2.expect("a VO row's measured variance");
                        assert!(v >= vo_var_mm2, "{name} {case:?}: {v} below the configured");
                        // The simulated VO is in the world frame: until a correction
                        // places it from the UWB, it carries the configured variance.
                        assert!(
                            e.t_s >= first_correction || v == vo_var_mm2,
                            "{name} {case:?}: {v} at {} before the first correction",
                            e.t_s
                        );
                        var += v;
                        n += 1;
                    }
                }
            }
            assert!(n > 1000, "{name} {case:?}: {n} VO rows");
            let ratio = err2 / n as f64 / vo_var_mm2;
            let measured = err2 / var;
            let [before, after] = split.map(|(e2, n)| (e2 / n.max(1) as f64).sqrt());
            eprintln!(
                "{name}, {case:?}: the VO rows err by {:.1} mm per axis ({before:.1} before the \
                 first correction, {} rows; {after:.1} after, {}); over the configured \
                 variance {ratio:.2}; the measured one carries {:.1} mm, {measured:.2}",
                (err2 / n as f64).sqrt(),
                split[0].1,
                split[1].1,
                (var / n as f64).sqrt()
            );
            // What the measured variance rests on: a VO placed from the UWB errs by more
            // than the VO placed as its log puts it (here, in the world frame exactly).
            assert!(
                split.iter().all(|p| p.1 > 1000) && after > before,
                "{name} {case:?}: {split:?}"
            );
            assert!((0.5..6.0).contains(&ratio), "{name} {case:?}: {ratio:.2}");
            assert!(
                (0.4..2.0).contains(&measured),
                "{name} {case:?}: {measured:.2}"
            );
            read.push(VoRows {
                err: (err2 / n as f64).sqrt(),
                ratio,
                carried: (var / n as f64).sqrt(),
                measured,
                before,
                after,
                rows_before: split[0].1,
            });
            far_configured = far_configured.max(ratio.ln().abs());
            far_consistent = far_consistent.max(measured.ln().abs());
            let carried = var / n as f64;
            // The laboratory comes first.
            if *name == "laboratory" {
                lab_carried = lab_carried.max(carried);
            } else {
                assert!(
                    carried > lab_carried,
                    "{name} {case:?}: carries {carried:.0} mm², the laboratory {lab_carried:.0}"
                );
            }
        }
    }
    assert!(
        far_consistent < far_configured,
        "measured {:.2}×, configured {:.2}× at the farthest",
        far_consistent.exp(),
        far_configured.exp()
    );
    readme_says(&vo_rows_said(&read));
    // ARCHITECTURE.md's decision on the VO's variance sent reads the noisy hall's two cases.
    let [.., hall_b, hall_w] = read[..] else {
        panic!("eight cases: {read:?}")
    };
    let measured: Vec<f64> = read.iter().map(|r| r.measured).collect();
    architecture_says(&[format!(
        "the VO rows' squared error is {} times the variance sent: overstated in the noisy \
         hall's best case (the VO rows err by {:.1} mm per axis, {:.1} mm sent) and \
         understated in its worst ({:.1} against {:.1} mm)",
        range2(&measured),
        hall_b.err,
        hall_b.carried,
        hall_w.err,
        hall_w.carried
    )]);
    // Sessions anchored at the stops (SPEC §7.3) place the VO from the UWB from its first
    // row: no wait for a correction, the measured variance once the hovers have it.
    cfg.correction.vo_frame = scfuse_core::config::VoFrame::Session;
    let logs = scfuse_sim::simulate(&scfuse_sim::Scenario::default(), Case::Worst, 1);
    let out = scfuse_core::run::replay(
        Method::SelfCorrective,
        &cfg,
        &logs.plan_points(),
        &logs.uwb,
        &logs.vo,
    );
    let first_correction = out
        .events
        .iter()
        .find(|e| matches!(e.kind, EventKind::Correction { .. }))
        .map_or(f64::INFINITY, |e| e.t_s);
    let raised = out
        .estimates
        .iter()
        .filter(|e| e.source == Source::Vo && e.t_s < first_correction)
        .filter(|e| e.var_mm2.is_some_and(|v| v > vo_var_mm2))
        .count();
    assert!(
        raised > 1000,
        "session mode: {raised} rows raised before the first correction"
    );
}
