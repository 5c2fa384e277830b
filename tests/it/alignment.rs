//! Time and frame alignment of logs recorded apart, and irregular real-world data, on
//! simulated flights whose truth is known.

use scfuse_core::config::{Auto, DelaySetting, VoFrame};
use scfuse_core::metrics::{evaluate, summarize};
use scfuse_core::{p2, run, Config, EventKind, Method, StopSource};
use scfuse_sim::{simulate, Case, Scenario};

#[test]
fn auto_delay_and_estimated_frame_recover_a_misaligned_recording() {
    let logs = simulate(&Scenario::default(), Case::Best, 21);
    let plan = logs.plan_points();
    let aligned = run::replay(
        Method::SelfCorrective,
        &Config::default(),
        &plan,
        &logs.uwb,
        &logs.vo,
    );
    // The same flight as a real rig would log it: UWB 0.35 s late, VO in its own frame.
    let (delay, theta, shift) = (0.35, 0.6f64, p2(-1200.0, 400.0));
    let uwb: Vec<_> = logs
        .uwb
        .iter()
        .map(|u| scfuse_core::UwbSample {
            t_s: u.t_s + delay,
            ..*u
        })
        .collect();
    let mut vo = logs.vo.clone();
    let (s, c) = (-theta).sin_cos();
    for v in &mut vo.samples {
        let q = v.p_vo_mm - shift;
        v.p_vo_mm = p2(c * q.x - s * q.y, s * q.x + c * q.y);
    }
    let mut cfg = Config::default();
    cfg.time.uwb_delay_s = DelaySetting::Auto(Auto::Auto);
    cfg.correction.vo_frame = VoFrame::Estimate;
    let out = run::replay(Method::SelfCorrective, &cfg, &plan, &uwb, &vo);
    let d = out.events.iter().find_map(|e| match e.kind {
        EventKind::DelayEstimate { uwb_delay_s, .. } => Some(uwb_delay_s),
        _ => None,
    });
    let d = d.expect("a delay_estimate event");
    assert!((d - delay).abs() < 0.05, "estimated {d} s");
    let f = out.events.iter().find_map(|e| match e.kind {
        EventKind::FrameEstimate {
            theta_rad,
            tx_mm,
            ty_mm,
            ..
        } => Some((theta_rad, p2(tx_mm, ty_mm))),
        _ => None,
    });
    let (th, t) = f.expect("a frame_estimate event");
    assert!((th - theta).abs() < 0.02, "θ {th}");
    // world = R(θ)·vo + t, and vo = R(−θ)(world − shift): t = shift.
    assert!((t - shift).norm() < 40.0, "t {t}");
    let truth = &logs.truth;
    let m_aligned = summarize(&[evaluate(
        &plan,
        truth,
        &aligned.estimates,
        Some(&aligned.stops),
        aligned.restarts,
    )]);
    // The recovered run's estimates are on the UWB's (late) clock minus the estimated delay,
    // i.e. back on the truth's clock.
    let m = summarize(&[evaluate(
        &plan,
        truth,
        &out.estimates,
        Some(&out.stops),
        out.restarts,
    )]);
    let (a, b) = (
        m_aligned.stop_err_mean_mm.expect("a"),
        m.stop_err_mean_mm.expect("b"),
    );
    assert!(
        b < a + 8.0,
        "aligned from the data {b:.1} mm vs aligned by construction {a:.1} mm"
    );
    assert_eq!(
        out.stops
            .iter()
            .filter(|s| s.source == StopSource::Missed)
            .count(),
        0
    );
}

#[test]
fn irregular_data_10_hz_gaps_duplicates_and_long_or_short_hovers() {
    let mut sc = Scenario::default();
    sc.flight.hover_s = 5.75;
    sc.flight.hover_jitter_s = 4.25; // hovers of 1.5 to 10 s
    sc.uwb.rate_hz = 10.0; // K1 and K2 are never reached
    let logs = simulate(&sc, Case::Worst, 22);
    let plan = logs.plan_points();
    let mut uwb = Vec::new();
    for (k, u) in logs.uwb.iter().enumerate() {
        if (40.0..43.0).contains(&u.t_s) {
            continue; // a 3 s gap
        }
        uwb.push(*u);
        if k % 17 == 0 {
            uwb.push(*u); // a duplicated timestamp
        }
    }
    let mut vo = logs.vo.clone();
    vo.samples.retain(|v| !(80.0..81.5).contains(&v.t_s)); // a VO gap
    for m in Method::ALL {
        let out = run::replay(m, &Config::default(), &plan, &uwb, &vo);
        assert!(
            out.estimates
                .iter()
                .all(|e| e.p_world_mm.iter().all(|v| v.is_finite())),
            "{m}"
        );
        assert_eq!(out.stats.out_of_order + out.stats.non_finite, 0);
        if m.has_detector() {
            assert_eq!(out.stops.len(), plan.len());
            let missed = out
                .stops
                .iter()
                .filter(|s| s.source == StopSource::Missed)
                .count();
            let warned = out.events.iter().filter(|e| matches!(&e.kind, EventKind::Warning { message } if message.contains("missed"))).count();
            assert_eq!(missed, warned, "every missed stop is reported");
            assert!(missed <= 2, "{m}: {missed} stops missed");
            assert!(
                out.stops.iter().all(|s| !s.k2_reached),
                "K2 is out of reach at 10 Hz"
            );
            let m = summarize(&[evaluate(
                &plan,
                &logs.truth,
                &out.estimates,
                Some(&out.stops),
                out.restarts,
            )]);
            assert!(m.stop_err_mean_mm.expect("stops") < 60.0, "{m:?}");
        }
    }
}
