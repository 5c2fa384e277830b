//! Component C on scripted flights with low-noise UWB (≤ 10 mm per axis), so that only
//! real divergences cross β.

use crate::flight::{fly, Flight, FlightSpec};
use scfuse_core::{run, Config, EventKind, Method, Source};

/// The corrections of a run: (stop, dx, dy) in mm.
fn corrections(out: &run::RunOutput) -> Vec<(usize, f64, f64)> {
    out.events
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
        .collect()
}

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
    let corrections = corrections(&out);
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
        .filter(|e| e.source == Source::Vo)
        .count();
    let share = vo as f64 / out.estimates.len() as f64;
    eprintln!("VO selected {:.1} %", 100.0 * share);
    assert!(share > 0.6, "VO selected {share}");
}

#[test]
fn a_vo_session_change_is_re_anchored_at_the_next_stop() {
    // The VO reboots mid-segment between stops 6 and 7: from then on it reports positions
    // from (0, 0) with axes turned by 0.7 rad, under a new `reset` value (SPEC §7.3).
    let mut f = fly(&FlightSpec {
        uwb_sd_mm: 30.0,
        ..FlightSpec::default()
    });
    let stop6_end = f
        .truth
        .iter()
        .rev()
        .find(|s| s.stop == Some(6))
        .expect("stop 6")
        .t_s;
    let t_reboot = stop6_end + 0.8;
    let i_reboot =
        f.vo.samples
            .iter()
            .position(|v| v.t_s >= t_reboot)
            .expect("reboot sample");
    let origin = f.vo.samples[i_reboot].p_vo_mm;
    let (s, c) = (-0.7f64).sin_cos();
    for (i, v) in f.vo.samples.iter_mut().enumerate() {
        if i >= i_reboot {
            let q = v.p_vo_mm - origin;
            v.p_vo_mm = scfuse_core::p2(c * q.x - s * q.y, s * q.x + c * q.y);
            v.reset = Some(1);
        } else {
            v.reset = Some(0);
        }
    }
    f.vo.has_reset = true;
    let out = run::replay(
        Method::SelfCorrective,
        &Config::default(),
        &f.plan,
        &f.uwb,
        &f.vo,
    );
    let aligned: Vec<_> = out
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::VoAligned {
                session, theta_rad, ..
            } => Some((e.t_s, session, theta_rad)),
            _ => None,
        })
        .collect();
    assert_eq!(
        aligned.iter().map(|a| a.1).collect::<Vec<_>>(),
        vec![0, 1],
        "{aligned:?}"
    );
    let (t_aligned, _, theta) = aligned[1];
    assert!((theta - 0.7).abs() < 0.05, "θ {theta}");
    let stop7_end = stop_end(&out, 7);
    assert!(
        t_aligned >= t_reboot && t_aligned <= stop7_end + 1.0,
        "anchored at the next stop: {t_aligned}"
    );
    // Until then the VO is unused; afterwards it is back on the truth.
    assert!(out
        .estimates
        .iter()
        .filter(|e| e.t_s > t_reboot && e.t_s < t_aligned)
        .all(|e| e.source != Source::Vo));
    let errs: Vec<f64> = out
        .estimates
        .iter()
        .filter(|e| e.t_s > t_aligned && e.source == Source::Vo)
        .filter_map(|e| {
            scfuse_core::metrics::truth_at(&f.truth, e.t_s).map(|t| (e.p_world_mm - t).norm())
        })
        .collect();
    assert!(errs.len() > 1000);
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    assert!(mean < 30.0, "mean VO error after re-anchoring {mean:.1} mm");
    assert!(out.stops.iter().all(|s| s.est_mm.is_some()));
}

/// When the instance of stop `k` ended.
fn stop_end(out: &run::RunOutput, k: usize) -> f64 {
    out.stops
        .iter()
        .find(|s| s.index == k)
        .and_then(|s| s.t_end_s)
        .unwrap_or_else(|| panic!("stop {k} never ended"))
}

/// The first and last truth times of the hover at `stop`.
fn hover_span(f: &Flight, stop: i64) -> (f64, f64) {
    let t: Vec<f64> = f
        .truth
        .iter()
        .filter(|s| s.stop == Some(stop))
        .map(|s| s.t_s)
        .collect();
    (t[0], t[t.len() - 1])
}

/// Self-corrective's rows under `cfg` while the truth hovers at `stop`, from 1 s into the
/// hover: their source and their distance from the truth.
fn hover_rows(f: &Flight, cfg: &Config, stop: i64) -> Vec<(Source, f64)> {
    hover_rows_in(f, cfg, stop, 1.0..f64::INFINITY)
}

/// [`hover_rows`] from `within.start` to `within.end` seconds into the hover.
fn hover_rows_in(
    f: &Flight,
    cfg: &Config,
    stop: i64,
    within: std::ops::Range<f64>,
) -> Vec<(Source, f64)> {
    let out = run::replay(Method::SelfCorrective, cfg, &f.plan, &f.uwb, &f.vo);
    let start = hover_span(f, stop).0;
    out.estimates
        .iter()
        .filter_map(|e| {
            let k = f
                .truth
                .partition_point(|s| s.t_s < e.t_s)
                .min(f.truth.len() - 1);
            let s = f.truth[k];
            (s.stop == Some(stop) && within.contains(&(e.t_s - start)))
                .then(|| (e.source, (e.p_world_mm - s.p_world_mm).norm()))
        })
        .collect()
}

fn mean_err(rows: &[(Source, f64)]) -> f64 {
    rows.iter().map(|r| r.1).sum::<f64>() / rows.len() as f64
}

fn anchoring(reject_k: f64) -> Config {
    let mut cfg = Config::default();
    cfg.correction.hover_anchor = true;
    cfg.correction.hover_anchor_reject_k = reject_k;
    cfg
}

/// Beyond SPEC, `correction.hover_anchor`: at the hover after an under-reported segment,
/// before the stop's correction, the VO is off by the segment's shortfall; the hover's
/// mean raw UWB offset (70 mm fixes) puts it back within a few cm, where SPEC's output
/// is one filtered fix. With sensors that agree, the VO is output unmoved.
#[test]
fn hover_anchor_moves_an_offset_vo_and_keeps_an_agreeing_one() {
    let spec_cfg = Config::default();
    let anchored_cfg = anchoring(Config::default().correction.hover_anchor_reject_k);
    let offset = fly(&FlightSpec {
        vo_scale: vec![(4, 0.6)],
        ..FlightSpec::default()
    });
    let (spec, anchored) = (
        hover_rows(&offset, &spec_cfg, 5),
        hover_rows(&offset, &anchored_cfg, 5),
    );
    assert!(spec.len() > 500 && spec.len() == anchored.len());
    let (a, h) = (mean_err(&spec), mean_err(&anchored));
    assert!(
        h < 25.0 && h < 0.7 * a,
        "anchored {h:.1} mm, SPEC {a:.1} mm"
    );
    assert!(anchored
        .iter()
        .all(|r| r.0 == Source::Fused || r.0 == Source::Vo));
    assert!(!spec.iter().any(|r| r.0 == Source::Fused));
    // Sensors that agree (no shortfall, 8 mm UWB): mostly the VO itself.
    let agree = fly(&FlightSpec {
        uwb_sd_mm: 8.0,
        ..FlightSpec::default()
    });
    let rows = hover_rows(&agree, &anchored_cfg, 5);
    let moved = rows.iter().filter(|r| r.0 == Source::Fused).count();
    assert!(
        moved * 4 < rows.len(),
        "{moved} of {} rows moved",
        rows.len()
    );
    assert!(mean_err(&rows) < 10.0, "{:.1} mm", mean_err(&rows));
}

/// Beyond SPEC, `correction.hover_anchor_early`: with 7 Hz UWB a hover needs 1.4 s for
/// its 10 fixes, and until then SPEC §7.1 outputs the filtered UWB, which at that rate
/// overshoots each arrival. From the second hover on, the noise the earlier hovers pooled
/// lets the first fixes confirm an agreeing VO: over the first 1.5 s of each later hover
/// most rows are the VO and the error falls. The first hover, with nothing pooled, is the
/// same either way, and so is a hover whose VO is off by the shortfall of a segment.
#[test]
fn hover_anchor_confirms_an_agreeing_vo_from_a_hovers_first_fixes() {
    let late = |early: bool| {
        let mut cfg = anchoring(Config::default().correction.hover_anchor_reject_k);
        cfg.correction.hover_anchor_early = early;
        cfg
    };
    let agree = fly(&FlightSpec {
        uwb_hz: 7.0,
        ..FlightSpec::default()
    });
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for stop in 1..16 {
        on.extend(hover_rows_in(&agree, &late(true), stop, 0.0..1.5));
        off.extend(hover_rows_in(&agree, &late(false), stop, 0.0..1.5));
    }
    let vo_share = |rows: &[(Source, f64)]| {
        rows.iter().filter(|r| r.0 == Source::Vo).count() as f64 / rows.len() as f64
    };
    let (e_on, e_off) = (mean_err(&on), mean_err(&off));
    eprintln!(
        "first 1.5 s of hovers 1-15: VO {:.2} of the rows, {e_on:.1} mm; without the rule {:.2}, {e_off:.1} mm",
        vo_share(&on),
        vo_share(&off)
    );
    assert!(
        vo_share(&on) > 0.8 && vo_share(&on) > vo_share(&off) + 0.2,
        "VO {:.2} against {:.2} of the rows",
        vo_share(&on),
        vo_share(&off)
    );
    assert!(e_on < 0.8 * e_off, "{e_on:.1} mm against {e_off:.1} mm");
    assert_eq!(
        hover_rows_in(&agree, &late(true), 0, 0.0..1.5),
        hover_rows_in(&agree, &late(false), 0, 0.0..1.5)
    );
    // The VO under-reports segment 4 by 80 %: at stop 5 it is 400 mm off, twice the
    // limit of one fix, so the hover waits for its own fixes as before. (An offset near
    // the limit can pass for a fix or two: ARCHITECTURE.md, "What the reproduction
    // found", item 8.)
    let offset = fly(&FlightSpec {
        uwb_hz: 7.0,
        vo_scale: vec![(4, 0.2)],
        ..FlightSpec::default()
    });
    assert_eq!(
        hover_rows_in(&offset, &late(true), 5, 0.0..1.5),
        hover_rows_in(&offset, &late(false), 5, 0.0..1.5)
    );
}

/// Beyond SPEC, `correction.hover_anchor` keeps to the hover's inliers: with every tenth
/// fix of a hover 1.5 m off (multipath), the rows stay within a few mm of the truth. With
/// every fix kept (`hover_anchor_reject_k = 0`) the gross fixes hold the filtered UWB
/// farther than γ from the anchor for longer than `absent_s`, the anchor lets go as if the
/// VO had frozen, and SPEC's selection outputs that filtered UWB, 13 cm off.
#[test]
fn hover_anchor_leaves_gross_fixes_out_of_its_mean() {
    let mut f = fly(&FlightSpec {
        uwb_sd_mm: 8.0,
        ..FlightSpec::default()
    });
    let (start, end) = hover_span(&f, 5);
    let mut k = 0;
    for u in f.uwb.iter_mut().filter(|u| u.t_s > start && u.t_s < end) {
        k += 1;
        if k % 10 == 0 {
            u.p_world_mm.x += 1500.0;
        }
    }
    assert!(k > 100);
    let (robust, plain) = (
        hover_rows(&f, &anchoring(3.0), 5),
        hover_rows(&f, &anchoring(0.0), 5),
    );
    assert!(robust.len() > 500 && robust.len() == plain.len());
    let (robust, plain) = (mean_err(&robust), mean_err(&plain));
    assert!(robust < 10.0, "inliers' mean: {robust:.1} mm");
    assert!(plain > 50.0, "every fix's mean: {plain:.1} mm");
}

/// A VO that freezes as the drone leaves a stop still "hovers". With hover anchoring on,
/// once the filtered UWB has put the drone farther than γ from the anchored position for
/// `absent_s`, the hover must start over: no anchored row may hold the frozen position
/// while the drone flies on, and the output is SPEC's.
#[test]
fn hover_anchor_lets_go_of_a_frozen_vo() {
    let mut f = fly(&FlightSpec {
        uwb_sd_mm: 8.0,
        ..FlightSpec::default()
    });
    // The hover at stop 5 ends at `depart`; the VO then stays where it was for 2 s.
    let depart = hover_span(&f, 5).1;
    let frozen =
        f.vo.samples
            .iter()
            .rev()
            .find(|v| v.t_s <= depart)
            .expect("a VO sample")
            .p_vo_mm;
    for v in f.vo.samples.iter_mut() {
        if v.t_s > depart && v.t_s <= depart + 2.0 {
            v.p_vo_mm = frozen;
        }
    }
    let cfg = anchoring(Config::default().correction.hover_anchor_reject_k);
    // From `from` s after the departure to the thaw, the anchored run's rows must be SPEC's
    // (the anchor changes rows only, never stops or restarts): a row held on the frozen VO,
    // moved (`fused`) or not (`vo`, where the offset agrees), would differ from SPEC's,
    // which turns to the UWB once the drone is β away. Returns the rows compared.
    let spec_after = |f: &Flight, from: f64| {
        let window = |cfg: &Config| {
            run::replay(Method::SelfCorrective, cfg, &f.plan, &f.uwb, &f.vo)
                .estimates
                .into_iter()
                .filter(|e| e.t_s > depart + from && e.t_s <= depart + 2.0)
                .map(|e| (e.t_s, e.source, e.p_world_mm))
                .collect::<Vec<_>>()
        };
        let (anchored, spec) = (window(&cfg), window(&Config::default()));
        assert!(spec.len() > 100);
        assert!(
            spec.iter().any(|r| r.1 == Source::Uwb),
            "SPEC leaves the VO"
        );
        let first_held = anchored.iter().zip(&spec).find(|(a, s)| a != s);
        assert!(
            first_held.is_none() && anchored.len() == spec.len(),
            "anchored row against SPEC's row: {first_held:?}"
        );
    };
    // A VO log without a confidence: checked against the UWB (the drone is past γ, 100 mm,
    // from the stop well within 1.2 s of its departure).
    spec_after(&f, 1.2);
    // A VO that reports its failure (confidence 0 while frozen): never anchored.
    for v in f.vo.samples.iter_mut() {
        v.confidence = Some(if v.t_s > depart && v.t_s <= depart + 2.0 {
            0.0
        } else {
            3.0
        });
    }
    spec_after(&f, 0.0);
}

/// Beyond SPEC, `correction.hover_anchor_radius_mm`: a drone that wobbles at its stop
/// (10 mm at 1 Hz, up to ~60 mm/s, twice SPEC's hover speed and below its departure
/// speed) keeps one hover while its VO stays within the radius of where the hover began,
/// and the mean offset of all its fixes puts the under-reported VO back on the truth.
/// With the radius 0 every VO sample above 30 mm/s starts the hover over, and the anchor
/// rarely gathers enough fixes to move the VO.
#[test]
fn hover_anchor_keeps_one_hover_through_a_wobble() {
    let f = fly(&FlightSpec {
        vo_scale: vec![(4, 0.6)],
        wobble_mm: 10.0,
        ..FlightSpec::default()
    });
    let ball = anchoring(Config::default().correction.hover_anchor_reject_k);
    let mut speed_only = ball.clone();
    speed_only.correction.hover_anchor_radius_mm = 0.0;
    let (ball, speed_only, spec) = (
        hover_rows(&f, &ball, 5),
        hover_rows(&f, &speed_only, 5),
        hover_rows(&f, &Config::default(), 5),
    );
    assert!(ball.len() > 500 && ball.len() == speed_only.len() && ball.len() == spec.len());
    let (b, s, p) = (mean_err(&ball), mean_err(&speed_only), mean_err(&spec));
    let fused = |rows: &[(Source, f64)]| rows.iter().filter(|r| r.0 == Source::Fused).count();
    assert!(
        b < 25.0 && b < 0.7 * s,
        "radius {b:.1} mm, speed only {s:.1} mm, SPEC {p:.1} mm"
    );
    assert!(
        fused(&ball) * 5 > ball.len() * 4,
        "{} of {} rows anchored",
        fused(&ball),
        ball.len()
    );
}

/// Beyond SPEC, `correction.hover_anchor`: a stop instance that ends while the drone still
/// hovers (here at K2, lowered so that the filtered fixes reach it within 2 s) does not
/// end the hover. With β = 300 mm the VO's 200 mm shortfall is no divergence, so nothing
/// is corrected and the anchor alone moves the VO: the rows after the instance's end stay
/// anchored on the offsets gathered before it, where an anchor started over would leave
/// ~10 fixes' worth of rows to SPEC's selection, the VO unmoved. With
/// `hover_anchor_radius_mm = 0` (the rule before the radius) it does.
#[test]
fn hover_anchor_outlives_an_instance_that_ends_mid_hover() {
    let f = fly(&FlightSpec {
        vo_scale: vec![(4, 0.6)],
        ..FlightSpec::default()
    });
    let mut cfg = anchoring(Config::default().correction.hover_anchor_reject_k);
    cfg.detector.k1 = 10;
    cfg.detector.k2 = 40;
    cfg.correction.beta_mm = 300.0;
    let (start, end) = hover_span(&f, 5);
    let out = run::replay(Method::SelfCorrective, &cfg, &f.plan, &f.uwb, &f.vo);
    let ended = stop_end(&out, 5);
    assert!(
        ended > start + 1.0 && ended < end - 1.5,
        "instance 5 ended at {ended:.2} s, hover {start:.2}..{end:.2} s"
    );
    let after = |cfg: &Config| {
        run::replay(Method::SelfCorrective, cfg, &f.plan, &f.uwb, &f.vo)
            .estimates
            .into_iter()
            .filter(|e| e.t_s > ended && e.t_s < end - 0.5)
            .map(|e| e.source)
            .collect::<Vec<_>>()
    };
    let rows = after(&cfg);
    assert!(rows.len() > 200);
    assert!(
        rows.iter().all(|s| *s == Source::Fused),
        "{} of {} rows after the instance's end anchored",
        rows.iter().filter(|s| **s == Source::Fused).count(),
        rows.len()
    );
    cfg.correction.hover_anchor_radius_mm = 0.0;
    let rows = after(&cfg);
    assert!(rows.iter().filter(|s| **s != Source::Fused).count() > 50);
}

/// Beyond SPEC, `correction.hover_anchor_corrects`: SPEC §7.2 corrects by the cluster
/// mode of the filtered UWB against the VO, and with sparse fixes (7 Hz, 70 mm) UWB error
/// alone crosses β at many stops of flights whose VO is right. The anchor corrects by the
/// hover's mean offset, only where it is β or more and significant: a fraction of those
/// corrections. On the flight whose VO under-reports segment 4 by 200 mm, it corrects
/// once, at stop 5, by the VO's error there within a few standard errors.
#[test]
fn hover_anchor_corrects_by_the_hovers_offset_not_by_uwb_noise() {
    let mut cfg = Config::default();
    cfg.correction.hover_anchor_corrects = true;
    let run =
        |f: &Flight, cfg: &Config| run::replay(Method::SelfCorrective, cfg, &f.plan, &f.uwb, &f.vo);
    let (mut spec_n, mut anchored_n) = (0, 0);
    for seed in 1..=4 {
        let agree = fly(&FlightSpec {
            seed,
            uwb_hz: 7.0,
            ..FlightSpec::default()
        });
        spec_n += corrections(&run(&agree, &Config::default())).len();
        anchored_n += corrections(&run(&agree, &cfg)).len();
    }
    eprintln!(
        "agreeing sensors, 4 flights at 7 Hz: {spec_n} corrections by SPEC's rule, {anchored_n} by the anchor's"
    );
    assert!(spec_n >= 16 && 3 * anchored_n < spec_n);
    let offset = fly(&FlightSpec {
        vo_scale: vec![(4, 0.6)],
        ..FlightSpec::default()
    });
    let out = run(&offset, &cfg);
    // Without `hover_anchor` the output stays SPEC §7.1's.
    assert!(out.estimates.iter().all(|e| e.source != Source::Fused));
    let c = corrections(&out);
    assert_eq!(c.len(), 1, "{c:?}");
    let (index, dx, dy) = c[0];
    assert_eq!(index, 5);
    // The hover's 135 fixes: a standard error of 99/√135 ≈ 8.5 mm (both axes).
    assert!(dx.hypot(dy - 200.0) < 25.0, "({dx:.1}, {dy:.1})");
}
