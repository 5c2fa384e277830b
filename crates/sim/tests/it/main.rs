//! The simulator against the paper: calibration of the raw rows, and the qualitative
//! claims of its Results section (SPEC §11–§12).
// Tests may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use scfuse_core::metrics::Summary;
use scfuse_core::Method;
use scfuse_sim::experiment::{rows, run, Experiment, Reading, Row};
use scfuse_sim::Case;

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
