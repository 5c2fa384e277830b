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

/// The pipeline's warnings: what the method warns about (here a stop the flight never
/// reaches, and a VO frame rotated by 90°) is kept and counted, while the dropped input
/// samples are left to their own counter.
#[test]
fn the_pipeline_keeps_the_warnings_but_not_the_drops() {
    let mut f = fly(&FlightSpec::default());
    f.plan.insert(2, scfuse_core::p2(90_000.0, 90_000.0));
    for v in &mut f.vo.samples {
        v.p_vo_mm = scfuse_core::p2(-v.p_vo_mm.y, v.p_vo_mm.x);
    }
    let mut uwb = f.uwb.clone();
    uwb[100].p_world_mm.x = f64::NAN;
    uwb[200].t_s = -1.0;
    // A logger's number for a failed fix, finite but no sensor's: dropped as a NaN is.
    uwb[300].p_world_mm.y = 3.4028235e38;
    let out = run::replay(
        Method::SelfCorrective,
        &Config::default(),
        &f.plan,
        &uwb,
        &f.vo,
    );
    assert_eq!(out.stats.non_finite + out.stats.out_of_order, 3);
    assert_eq!(out.stats.non_finite, 2);
    let w = &out.warnings;
    let all: Vec<&str> = out
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            scfuse_core::EventKind::Warning { message } => Some(message.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(
        w.total + 3,
        all.len(),
        "every warning but the three drops: {all:?}"
    );
    assert!(
        all.iter()
            .any(|m| m.starts_with("sample with a position beyond ±1e15 mm dropped")),
        "{all:?}"
    );
    // The warnings about the run as a whole are kept apart, whatever came before them.
    assert_eq!(
        w.first.len(),
        (w.total - w.whole.len()).min(scfuse_core::methods::Warnings::KEPT)
    );
    assert!(
        w.first.iter().any(|(_, m)| m.starts_with("stop 2 missed")),
        "{w:?}"
    );
    assert!(
        w.first.iter().any(|(_, m)| m.contains("looks rotated by")),
        "{w:?}"
    );
    assert!(w.first.iter().all(|(_, m)| !m.contains("dropped")), "{w:?}");
}

/// A VO sparser than SPEC's windows were written for (every 27th sample of 200 Hz,
/// 7.4 Hz): its staleness limit and its §6 speed adapt to its rate. Self-corrective then
/// writes one row per VO sample, as at 200 Hz, instead of filtered UWB rows at every UWB
/// fix that falls more than 0.1 s after a VO sample; the VO has a speed, so hovering VO
/// samples give the stops that did not diverge; and every stop is found.
#[test]
fn a_sparse_vo_is_neither_stale_between_samples_nor_without_a_speed() {
    let mut f = fly(&FlightSpec {
        seed: 5,
        ..FlightSpec::default()
    });
    f.vo.samples = f.vo.samples.iter().step_by(27).copied().collect();
    let replay = |cfg: &Config| run::replay(Method::SelfCorrective, cfg, &f.plan, &f.uwb, &f.vo);
    let out = replay(&Config::default());
    // Beyond one row per VO sample: the first UWB fix, which comes before every VO sample,
    // and one between the first two VO samples, before the VO's rate is known. (A fixed
    // 0.1 s limit adds a UWB row at about a quarter of the 27 Hz fixes.)
    let extra = out.estimates.len() - f.vo.samples.len();
    assert!(extra <= 2, "{extra} UWB rows");
    // SPEC's fixed limits, kept with `time.rate_adaptive = false`.
    let mut fixed = Config::default();
    fixed.time.rate_adaptive = false;
    let spec = replay(&fixed);
    let extra = spec.estimates.len() - f.vo.samples.len();
    assert!(
        extra > f.uwb.len() / 5,
        "{extra} UWB rows with SPEC's limits"
    );
    assert_eq!(out.stops.len(), 16);
    assert!(out.stops.iter().all(|s| s.source != StopSource::Missed));
    // With β wide enough that no stop diverges, each stop is the hovering VO sample
    // closest to it (SPEC §7.2), which needs the VO's speed.
    let mut wide = Config::default();
    wide.correction.beta_mm = 300.0;
    let out = replay(&wide);
    let sources: Vec<_> = out.stops.iter().map(|s| s.source).collect();
    assert!(sources.iter().all(|&s| s == StopSource::Vo), "{sources:?}");
}
