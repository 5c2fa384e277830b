//! The whole pipeline on a synthetic 16-stop flight (issue acceptance: self-corrective finds
//! every stop and beats raw UWB and VO at the stops).

use crate::flight::{fly, FlightSpec};
use scfuse_core::metrics::{evaluate, summarize};
use scfuse_core::{run, Config, Method, StopSource};

#[test]
fn self_corrective_finds_all_stops_and_beats_both_sensors() {
    let f = fly(&FlightSpec {
        vo_scale: vec![(4, 0.6)],
        ..FlightSpec::default()
    });
    let cfg = Config::default();
    let mut err = std::collections::BTreeMap::new();
    for m in [Method::SelfCorrective, Method::Uwb, Method::Vo] {
        let out = run::replay(m, &cfg, &f.plan, &f.uwb, &f.vo);
        let stops = m.has_detector().then_some(out.stops.as_slice());
        let metrics = evaluate(&f.plan, &f.truth, &out.estimates, stops, out.restarts);
        if m == Method::SelfCorrective {
            assert_eq!(out.stops.len(), 16);
            let missed: Vec<_> = out
                .stops
                .iter()
                .filter(|s| s.source == StopSource::Missed)
                .collect();
            assert!(missed.is_empty(), "missed stops: {missed:?}");
            assert!(out.stops.iter().all(|s| s.est_mm.is_some()));
            assert!(
                out.restarts >= 1,
                "the under-reported segment needs a correction"
            );
        }
        err.insert(
            m.name(),
            summarize(&[metrics])
                .stop_err_mean_mm
                .expect("stops evaluated"),
        );
    }
    let sc = err["self-corrective"];
    assert!(sc < err["uwb"], "{err:?}");
    assert!(sc < err["vo"], "{err:?}");
}

#[test]
fn every_method_produces_finite_rows_of_its_kind() {
    let f = fly(&FlightSpec {
        seed: 5,
        vo_scale: vec![(4, 0.6)],
        ..FlightSpec::default()
    });
    let cfg = Config::default();
    let n_uwb = f.uwb.len();
    let n_vo = f.vo.samples.len();
    for m in Method::ALL {
        let out = run::replay(m, &cfg, &f.plan, &f.uwb, &f.vo);
        assert!(
            out.estimates
                .iter()
                .all(|e| e.p_world_mm.iter().all(|v| v.is_finite())),
            "{m}"
        );
        let n = out.estimates.len();
        match m {
            Method::Vo => assert_eq!(n, n_vo),
            Method::Uwb | Method::CtraUwb | Method::FusionAvg => assert_eq!(n, n_uwb, "{m}"),
            Method::FusionDirect => assert_eq!(n, n_uwb + n_vo),
            // One row per VO sample, plus UWB rows where the VO is stale: here only the
            // first UWB sample, which comes before every VO sample.
            Method::SelfCorrective | Method::Hybrid => assert_eq!(n, n_vo + 1, "{m}"),
        }
        assert_eq!(out.stops.is_empty(), !m.has_detector(), "{m}");
    }
}
