//! Component C on scripted flights with low-noise UWB (≤ 10 mm per axis), so that only
//! real divergences cross β.

use crate::flight::{fly, FlightSpec};
use scfuse_core::{run, Config, EventKind, Method};

#[test]
fn one_under_reported_segment_gets_one_correction_of_its_size() {
    // Segment 4 -> 5, (3000,1000) -> (3000,1500), 500 mm, reported as 300 mm.
    let f = fly(&FlightSpec {
        uwb_sd_mm: 8.0,
        vo_scale: vec![(4, 0.6)],
        ..FlightSpec::default()
    });
    let out = run::replay(
        Method::SelfCorrective,
        &Config::default(),
        &f.plan,
        &f.uwb,
        &f.vo,
    );
    let corrections: Vec<_> = out
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Correction {
                index,
                dx_mm,
                dy_mm,
                ..
            } => Some((index, dx_mm, dy_mm)),
            _ => None,
        })
        .collect();
    assert_eq!(corrections.len(), 1, "{corrections:?}");
    let (index, dx, dy) = corrections[0];
    assert_eq!(index, 5, "at the stop after the segment");
    assert!(dx.abs() < 20.0 && (dy - 200.0).abs() < 20.0, "({dx}, {dy})");
    let restarts = out
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::VoRestart { .. }))
        .count();
    assert_eq!(restarts, 1);
    // After the correction the VO is back on the plan: the stops that follow are taken
    // from the VO, within a few mm of their plan positions.
    for s in out.stops.iter().filter(|s| s.index > 5) {
        let e = s.est_mm.expect("estimate");
        assert!(
            (e - s.plan_mm).norm() < 15.0,
            "stop {}: {e} vs {}",
            s.index,
            s.plan_mm
        );
        assert!(!s.corrected);
    }
}

#[test]
fn agreeing_sensors_get_no_correction() {
    let f = fly(&FlightSpec {
        uwb_sd_mm: 8.0,
        ..FlightSpec::default()
    });
    let out = run::replay(
        Method::SelfCorrective,
        &Config::default(),
        &f.plan,
        &f.uwb,
        &f.vo,
    );
    assert_eq!(out.restarts, 0);
    assert!(out.stops.iter().all(|s| !s.corrected));
    for s in &out.stops {
        let e = s.est_mm.expect("estimate");
        assert!(
            (e - s.plan_mm).norm() < 15.0,
            "stop {}: {e} vs {}",
            s.index,
            s.plan_mm
        );
    }
    // The filtered UWB lags the VO while the drone accelerates (the §5 velocity is a
    // window average), so e crosses β for short spells and UWB is output then; the VO
    // still carries most of the flight.
    let vo = out
        .estimates
        .iter()
        .filter(|e| e.source == scfuse_core::Source::Vo)
        .count();
    let share = vo as f64 / out.estimates.len() as f64;
    eprintln!("VO selected {:.1} %", 100.0 * share);
    assert!(share > 0.6, "VO selected {share}");
}
