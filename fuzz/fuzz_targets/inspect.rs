//! `scfuse inspect`'s findings on any pair of logs the readers accept (the bytes before the
//! first NUL are the UWB log, the rest the VO log, read keeping times that go back, as
//! `inspect` reads them): never a panic, every number found finite, and the warnings about
//! the logs as a whole (their time bases and length units) with finite numbers only.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scfuse_core::io::{read_uwb_with, read_vo_with, Backwards};
use scfuse_core::{inspect, p2, Config};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (u, v) = text.split_once('\0').unwrap_or((text, ""));
    let Ok(uwb) = read_uwb_with("u", u, Backwards::Keep) else {
        return;
    };
    let Ok(vo) = read_vo_with("v", v, Backwards::Keep) else {
        return;
    };
    let plan = [p2(0.0, 0.0), p2(1000.0, 0.0), p2(1000.0, 1000.0)];
    let f = inspect::inspect(&Config::default(), &uwb, &vo, &plan);
    let finite = |x: Option<f64>| x.is_none_or(f64::is_finite);
    for c in [&f.uwb, &f.vo] {
        assert!(finite(c.median_dt_s) && finite(c.p95_dt_s));
        assert!(c.longest.is_none_or(|(a, l)| a.is_finite() && l.is_finite()));
    }
    assert!([f.uwb_noise, f.vo_noise].iter().flatten().all(|n| {
        n.sigma_mm().is_finite() && n.axes_mm.iter().all(|a| a.is_finite())
    }));
    assert!(finite(f.vo_summary.top_speed_mm_s));
    assert!(f.vo_scale.is_none_or(|s| s.median.is_finite() && s.p10.is_finite() && s.p90.is_finite()));
    assert!(f.stops.iter().all(|d| finite(*d)));
    // The hovers' positions are spatial medians of the fixes: finite, as their distances.
    assert!(f.hovers.iter().all(|h| h.uwb_mm.iter().all(|c| c.is_finite())));
    assert!(f.stop_hovers.iter().all(|d| finite(*d)));
    assert!(f.frame.is_none_or(|t| t.rms_mm.is_finite() && t.mirrored_rms_mm.is_finite()));
    // A delay's standard error is a finite number, or none when nothing measures it.
    assert!(f.delay.is_none_or(|d| d.uwb_delay_s.is_finite() && d.standard_error_s.is_none_or(|e| e.is_finite() && e >= 0.0)));
    assert!(f.frame.is_none_or(|t| t.spread_mm.is_finite()));
    // The delay along the logs: bounded windows, finite numbers, and its comparison.
    assert!(f.delay_along.len() <= scfuse_core::align::MAX_DELAY_WINDOWS);
    assert!(f.delay_along.iter().all(|w| w.t0_s.is_finite() && w.t1_s.is_finite() && w.t0_s <= w.t1_s));
    assert!(f.delay_along.iter().all(|w| w.delay.is_none_or(|d| d.uwb_delay_s.is_finite())));
    let _ = scfuse_core::align::delay_moves(&f.delay_along, 30.0);
    assert!(f.plan_order.in_order <= f.plan_order.reached && f.plan_order.reached <= plan.len());
    assert!(f.plan_order.visits.iter().all(|v| finite(*v)));
    assert!(f.vo_plan_scale.is_none_or(|s| s.median.is_finite() && s.p10.is_finite() && s.p90.is_finite()));
    // The checks of the logs as a whole print only finite numbers.
    for w in f.whole.warnings() {
        assert!(!w.contains("NaN") && !w.contains("inf"), "{w}");
    }
});
