//! Time and frame alignment of logs recorded apart, and irregular real-world data, on
//! simulated flights whose truth is known.

use scfuse_core::config::{Auto, DelaySetting, VoFrame};
use scfuse_core::metrics::{evaluate, summarize};
use scfuse_core::{p2, run, Config, EventKind, Method, StopSource};
use scfuse_sim::{simulate, Case, Scenario};

use crate::readme_text::readme_says;
use crate::util::{eval_value, ok, scfuse, simulated_worst, stdout, Scratch};
use scfuse_core::io;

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

/// A simulated flight as a real rig logs it, through the importers: the UWB as a Pozyx
/// export (`id;x;y;z;time`, whole millimetres, wall-clock time, 0.2 s late) and the VO as
/// a T265 pose CSV (epoch milliseconds, metres, the camera's axes and quaternion, in the
/// frame it booted in: at the origin, turned 0.6 rad from the plan's), with a
/// relocalisation jump of 0.5 m at 60 s. `import pozyx` and `import t265` with one `--t0`
/// each put both on one clock; `fuse` with `examples/real-logs.toml` must find the delay
/// and the frame and score the stops within a few millimetres of the simulator's own
/// logs, and without it must warn about the delay.
#[test]
fn a_pozyx_export_and_a_t265_log_import_and_fuse_like_the_simulators_logs() {
    use crate::util::{eval_value, number_between, ok, scfuse, Scratch};
    const EPOCH_S: f64 = 1_797_415_200.0; // 2026-12-16 10:00:00 UTC
    let (delay, theta) = (0.2, 0.6f64);
    let d = Scratch::new("rig");
    ok(scfuse(&["simulate", "--seed", "3", "--out", &d.s("sim")]));
    let uwb = scfuse_core::io::read_uwb("uwb.csv", &d.read("sim/uwb.csv")).expect("uwb");
    let vo = scfuse_core::io::read_vo("vo.csv", &d.read("sim/vo.csv")).expect("vo");
    let mut pozyx = String::from("id;x;y;z;time\n");
    for u in &uwb {
        let ms = ((u.t_s + delay) * 1000.0).round() as u64;
        let (m, s) = (ms / 60_000, ms % 60_000);
        pozyx += &format!(
            "0x6733;{:.0};{:.0};1000;2026-12-16 10:{m:02}:{:02}.{:03}\n",
            u.p_world_mm.x,
            u.p_world_mm.y,
            s / 1000,
            s % 1000
        );
    }
    let mut t265 = String::from(
        "timestamp_ms,translation_x,translation_y,translation_z,\
         rotation_w,rotation_x,rotation_y,rotation_z,tracker_confidence\n",
    );
    let first = vo.samples[0].p_vo_mm;
    let (sn, cs) = (-theta).sin_cos();
    for v in &vo.samples {
        let q = v.p_vo_mm - first;
        // The boot frame's plane coordinates, then the camera's axes: x right, y up,
        // z backwards (forward = −z, left = −x).
        let (mut fx, mut lx) = (cs * q.x - sn * q.y, sn * q.x + cs * q.y);
        if v.t_s >= 60.0 {
            (fx, lx) = (fx + 300.0, lx - 400.0);
        }
        let yaw = v.yaw_rad.unwrap_or(0.0);
        t265 += &format!(
            "{:.3},{:.6},0.000000,{:.6},{:.6},0,{:.6},0,3\n",
            (EPOCH_S + v.t_s) * 1000.0,
            -lx / 1000.0,
            -fx / 1000.0,
            (yaw / 2.0).cos(),
            (yaw / 2.0).sin()
        );
    }
    d.write("pozyx.csv", &pozyx);
    d.write("t265.csv", &t265);
    let (u, v) = (d.s("uwb.csv"), d.s("vo.csv"));
    let e = ok(scfuse(&[
        "import",
        "pozyx",
        &d.s("pozyx.csv"),
        "--t0",
        "2026-12-16 10:00:00.000",
        "--out",
        &u,
    ]));
    assert!(e.contains(&format!("{} samples written", uwb.len())), "{e}");
    // The same fixes as the Pozyx MQTT stream gives them, recorded by `mosquitto_sub -v`
    // (the topic before each packet): UNIX times, every tenth update a failed one, and a
    // second tag's updates between: the same file, to the byte.
    let mut mqtt = String::from("Connection Accepted.\n");
    for (k, u) in uwb.iter().enumerate() {
        let t = EPOCH_S + ((u.t_s + delay) * 1000.0).round() / 1000.0;
        let fix = |tag: &str, x: f64, y: f64| {
            format!(
                "tags/{tag} [{{\"version\":\"2.0\",\"tagId\":\"{tag}\",\"timestamp\":{t:.3},\
                 \"data\":{{\"coordinates\":{{\"x\":{x:.0},\"y\":{y:.0},\"z\":1000}}}},\
                 \"success\":true}}]\n"
            )
        };
        if k % 10 == 0 {
            mqtt += &format!(
                "tags/26339 [{{\"tagId\":\"26339\",\"timestamp\":{t:.3},\"data\":{{}},\
                 \"success\":false}}]\n"
            );
        }
        mqtt += &fix("26339", u.p_world_mm.x, u.p_world_mm.y);
        if k % 3 == 0 {
            mqtt += &fix("26340", 0.0, 0.0);
        }
    }
    d.write("tags.json", &mqtt);
    let e = ok(scfuse(&[
        "import",
        "pozyx",
        &d.s("tags.json"),
        "--t0",
        &format!("{EPOCH_S}"),
        "--out",
        &d.s("uwb-mqtt.csv"),
    ]));
    assert_eq!(d.read("uwb-mqtt.csv"), d.read("uwb.csv"));
    let failed = uwb.len().div_ceil(10);
    let read = uwb.len() + failed + uwb.len().div_ceil(3);
    assert!(e.contains(&format!("{read} updates read")), "{e}");
    assert!(
        e.contains(&format!(
            "{failed} updates without a position (success false)"
        )) && e.contains("took 26339")
            && e.contains("1 line holding no packet skipped"),
        "{e}"
    );
    let e = ok(scfuse(&[
        "import",
        "t265",
        &d.s("t265.csv"),
        "--t0",
        &format!("{EPOCH_S}"),
        "--out",
        &v,
    ]));
    assert!(e.contains("2 VO sessions"), "one relocalisation: {e}");
    let (plan, truth) = (d.s("sim/plan.csv"), d.s("sim/truth.csv"));
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/real-logs.toml");
    let fused = |uwb: &str, vo: &str, extra: &[&str]| {
        let (out, stops) = (d.s("fused.csv"), d.s("stops.csv"));
        let mut args = vec![
            "fuse", "--plan", &plan, "--uwb", uwb, "--vo", vo, "--out", &out, "--stops", &stops,
        ];
        args.extend_from_slice(extra);
        let err = ok(scfuse(&args));
        let o = scfuse(&[
            "eval", "--plan", &plan, "--truth", &truth, "--stops", &stops, &out,
        ]);
        (err, crate::util::stdout(&o))
    };
    let (_, own) = fused(&d.s("sim/uwb.csv"), &d.s("sim/vo.csv"), &[]);
    let (err, rig) = fused(&u, &v, &["--config", cfg]);
    let est = number_between(&err, "note: UWB delay estimated at ", ' ');
    assert!((est - delay).abs() < 0.03, "delay {est} s: {err}");
    let rot = number_between(&err, "note: VO frame fitted: rotation ", '°');
    assert!(
        (rot - theta.to_degrees()).abs() < 1.5,
        "rotation {rot}°: {err}"
    );
    let (a, b) = (
        eval_value(&own, "stop_err_mean_mm"),
        eval_value(&rig, "stop_err_mean_mm"),
    );
    assert!(
        b < a + 5.0,
        "from the rig's logs {b} mm, from the simulator's {a} mm"
    );
    assert_eq!(eval_value(&rig, "stops_missed"), 0.0, "{rig}");
    // The camera's axes mapped to the plane are right-handed, as the UWB's are, and the
    // fit explains the track.
    assert!(!err.contains("mirrored"), "{err}");
    assert!(!err.contains("does not follow the UWB's shape"), "{err}");
    let (err, _) = fused(&u, &v, &[]);
    assert!(err.contains("the UWB looks 0.2"), "{err}");
}

/// "A UWB delay left in the logs": lags below the 0.1 s an older warning let pass still
/// cost the path, which is why the warning is held to the estimate's standard error
/// instead. On the worst-case flights of seeds 1 to 3, the UWB's times moved 0.05 and
/// 0.08 s later and fused as they are (`time.uwb_delay_s` at 0), `eval`'s
/// `rmse_truth_mm` must rise with the lag on each, by what the README gives.
#[test]
fn small_uwb_lags_left_in_the_logs_cost_the_path() {
    let d = Scratch::new("small-lags");
    let mut by_lag = vec![Vec::new(); 3];
    for seed in ["1", "2", "3"] {
        let dir = format!("s{seed}");
        let [plan, uwb, vo, truth] = simulated_worst(&d, seed, &dir);
        let uwb =
            io::read_uwb("uwb.csv", &std::fs::read_to_string(uwb).expect("uwb")).expect("uwb");
        let mut last = 0.0;
        for (lag, rmse) in [0.0, 0.05, 0.08].iter().zip(&mut by_lag) {
            let late: Vec<_> = uwb
                .iter()
                .map(|u| scfuse_core::UwbSample {
                    t_s: u.t_s + lag,
                    ..*u
                })
                .collect();
            let (u, fused) = (
                d.s(&format!("{dir}/uwb-{lag}.csv")),
                d.s(&format!("{dir}/f-{lag}.csv")),
            );
            std::fs::write(&u, io::write_uwb(&late)).expect("write");
            ok(scfuse(&[
                "fuse", "--plan", &plan, "--uwb", &u, "--vo", &vo, "--out", &fused,
            ]));
            let o = scfuse(&["eval", "--plan", &plan, "--truth", &truth, &fused]);
            let e = eval_value(&stdout(&o), "rmse_truth_mm");
            assert!(
                e > last,
                "seed {seed}, {lag} s late: {e:.1} mm, not above {last:.1}"
            );
            last = e;
            rmse.push(format!("{e:.1}"));
        }
    }
    let [none, five, eight] = &by_lag[..] else {
        unreachable!()
    };
    let list = |v: &[String]| format!("{}, {} and {}", v[0], v[1], v[2]);
    readme_says(&[format!(
        "raise `eval`'s `rmse_truth_mm` from {} mm to {} mm and to {} mm on the worst-case \
         flights of seeds 1 to 3",
        list(none),
        list(five),
        list(eight)
    )]);
}
