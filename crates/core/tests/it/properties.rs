//! Invariants over arbitrary inputs: no panic, no non-finite output.

use proptest::prelude::*;
use scfuse_core::methods::Pipeline;
use scfuse_core::{p2, Config, Method, Outputs, Sample, UwbSample, VoSample};

fn sample() -> impl Strategy<Value = Sample> {
    let coord = prop_oneof![-5000.0..5000.0f64, Just(0.0), Just(1000.0)];
    (
        any::<bool>(),
        0.0..100.0f64,
        coord.clone(),
        coord,
        proptest::option::of(0i64..3),
    )
        .prop_map(|(is_uwb, t, x, y, reset)| {
            if is_uwb {
                Sample::Uwb(UwbSample::at(t, p2(x, y)))
            } else {
                Sample::Vo(VoSample {
                    reset,
                    ..VoSample::at(t, p2(x, y))
                })
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn any_finite_samples_in_any_order_give_finite_outputs(
        mut samples in proptest::collection::vec(sample(), 0..400),
        sorted in any::<bool>(),
        session in any::<bool>(),
        hover_anchor in any::<bool>(),
        anchor_corrects in any::<bool>(),
    ) {
        if sorted {
            samples.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
        }
        let plan = vec![p2(1000.0, 0.0), p2(1500.0, 0.0), p2(1000.0, 0.0)];
        let mut cfg = Config::default();
        cfg.correction.hover_anchor = hover_anchor;
        cfg.correction.hover_anchor_corrects = anchor_corrects;
        for m in Method::ALL {
            let mut p = Pipeline::new(m, &cfg, &plan, session);
            let mut out = Outputs::default();
            for s in &samples {
                p.push(s, &mut out);
            }
            p.finish(&mut out);
            for e in &out.estimates {
                prop_assert!(e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite()));
                prop_assert!(e.mutual_err_mm.is_none_or(f64::is_finite));
                prop_assert!(e.var_mm2.is_none_or(|v| v.is_finite() && v >= 0.0));
            }
            let text = scfuse_core::io::write_events(&out.events);
            prop_assert!(!text.contains("null") && !text.contains("NaN"));
            let st = p.stats();
            prop_assert_eq!(st.accepted + st.out_of_order + st.non_finite, samples.len() as u64);
            if m.has_detector() {
                prop_assert_eq!(p.stops().len(), plan.len());
            }
        }
    }
}

/// A UWB time line with duplicates, backward steps and huge gaps (issue 7): `(t, x, y)`
/// and what each sample is — 0 normal, 1 duplicate time, 2 backwards, 3 after a gap.
fn timeline() -> impl Strategy<Value = Vec<(f64, f64, f64, u8)>> {
    proptest::collection::vec(
        (0u8..10, 0.0..0.1f64, -3000.0..3000.0f64, -3000.0..3000.0f64),
        1..300,
    )
    .prop_map(|steps| {
        let mut t = 0.0;
        let mut last = f64::NEG_INFINITY;
        steps
            .into_iter()
            .map(|(kind, dt, x, y)| {
                let (tt, k) = match kind {
                    0 if last.is_finite() => (last, 1),
                    1 if last.is_finite() => (last - 0.5 - dt, 2),
                    2 if last.is_finite() => {
                        t += 5.0 + 1000.0 * dt;
                        (t, 3)
                    }
                    _ => {
                        t += 0.02 + dt;
                        (t, 0)
                    }
                };
                if k != 2 {
                    last = tt;
                }
                (tt, x, y, k)
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Duplicated timestamps are kept (no prediction over a zero step), backward ones are
    /// dropped and counted, and a gap longer than `ekf.gap_s` restarts the filter with an
    /// "input gap" event; the covariance stays symmetric and positive semi-definite and
    /// every output is finite throughout.
    #[test]
    fn duplicates_backward_steps_and_gaps_do_what_is_documented(line in timeline()) {
        let cfg = Config::default();
        let plan = vec![p2(1000.0, 0.0), p2(1500.0, 0.0)];
        let mut p = scfuse_core::methods::SelfCorrective::new(&cfg, &plan, false, true);
        let mut pipe = Pipeline::new(Method::CtraUwb, &cfg, &plan, false);
        let mut out = Outputs::default();
        let mut sc_out = Outputs::default();
        let (mut backwards, mut gaps) = (0u64, 0usize);
        for &(t, x, y, k) in &line {
            let s = Sample::Uwb(UwbSample::at(t, p2(x, y)));
            let accepted = pipe.push(&s, &mut out);
            prop_assert_eq!(accepted, k != 2, "sample kind {}", k);
            backwards += u64::from(k == 2);
            gaps += usize::from(k == 3);
            if k != 2 {
                use scfuse_core::methods::Fuser;
                p.push(&s, &mut sc_out);
                let f = p.uwb_tracker().ekf().expect("initialised");
                let cov = f.p;
                prop_assert!((cov - cov.transpose()).abs().max() <= 1e-9 * (1.0 + cov.abs().max()));
                let eig = cov.symmetric_eigenvalues();
                prop_assert!(eig.min() >= -1e-9 * (1.0 + cov.abs().max()), "eigenvalues {}", eig);
                prop_assert!(f.s.iter().all(|v| v.is_finite()));
            }
        }
        prop_assert_eq!(pipe.stats().out_of_order, backwards);
        let restarts = out
            .events
            .iter()
            .filter(|e| matches!(e.kind, scfuse_core::EventKind::FilterRestart { reason: "input gap", .. }))
            .count();
        prop_assert_eq!(restarts, gaps);
        for e in out.estimates.iter().chain(&sc_out.estimates) {
            prop_assert!(e.p_world_mm.iter().all(|v| v.is_finite()));
        }
    }

    /// Any bytes as a SPEC §3 file (or a line of one) give rows or an error, never a panic.
    #[test]
    fn any_bytes_as_a_csv_file_give_a_value_or_an_error(
        bytes in proptest::collection::vec(any::<u8>(), 0..300),
        header in prop_oneof![Just(""), Just("t_s,x_mm,y_mm\n"), Just("t_ms,x_m,y_m,reset,confidence\n")],
    ) {
        let mut all = header.as_bytes().to_vec();
        all.extend_from_slice(&bytes);
        if let Ok(text) = scfuse_core::csv::utf8("f.csv", &all) {
            let _ = scfuse_core::io::read_uwb("f.csv", text);
            let _ = scfuse_core::io::read_vo("f.csv", text);
            let _ = scfuse_core::io::read_plan("f.csv", text);
            let _ = scfuse_core::io::read_truth("f.csv", text);
            let _ = scfuse_core::io::read_fused("f.csv", text);
        }
    }
}

/// A stop-and-go flight as the sensors would log it, with its sensor rates, noise, hover
/// lengths, VO scale and drift, outliers, gaps and reboots all drawn at random, so that
/// stops are found, corrections made and the options beyond SPEC engage.
#[derive(Clone, Debug)]
struct Flight {
    plan: Vec<scfuse_core::P2>,
    uwb: Vec<UwbSample>,
    vo: scfuse_core::io::VoLog,
}

fn flight() -> impl Strategy<Value = Flight> {
    (
        proptest::collection::vec((-3000.0..3000.0f64, -3000.0..3000.0f64), 2..5),
        (5.0..100.0f64, 20.0..220.0f64),  // UWB and VO rates (Hz)
        (0.0..150.0f64, 0.0..0.2f64),     // UWB noise σ (mm), outlier fraction
        (0.5..10.0f64, 200.0..1500.0f64), // hover (s), speed (mm/s)
        (0.6..1.05f64, -20.0..20.0f64),   // VO scale along segments, drift (mm/s)
        // Reset and confidence columns, a UWB gap, the noise seed.
        (any::<bool>(), any::<bool>(), any::<bool>(), any::<u64>()),
    )
        .prop_map(
            |(
                stops,
                (f_u, f_v),
                (sig, out_frac),
                (hover, speed),
                (scale, drift),
                (resets, conf, gap, seed),
            )| {
                let plan: Vec<_> = stops.into_iter().map(|(x, y)| p2(x, y)).collect();
                // The truth: hover, then fly straight to the next stop, at each stop in turn.
                let mut legs = Vec::new(); // (t_start, t_end, from, to)
                let mut t = 0.0;
                for (i, &s) in plan.iter().enumerate() {
                    legs.push((t, t + hover, s, s));
                    t += hover;
                    if let Some(&n) = plan.get(i + 1) {
                        let d = ((n.x - s.x).powi(2) + (n.y - s.y).powi(2)).sqrt();
                        let dt = (d / speed).max(0.05);
                        legs.push((t, t + dt, s, n));
                        t += dt;
                    }
                }
                let end = t;
                let truth = |t: f64| -> (scfuse_core::P2, bool) {
                    let leg = legs
                        .iter()
                        .find(|l| t <= l.1)
                        .unwrap_or(legs.last().unwrap());
                    let u = ((t - leg.0) / (leg.1 - leg.0)).clamp(0.0, 1.0);
                    (
                        p2(
                            leg.2.x + u * (leg.3.x - leg.2.x),
                            leg.2.y + u * (leg.3.y - leg.2.y),
                        ),
                        leg.2 != leg.3,
                    )
                };
                // A small deterministic generator, so that a failing case replays.
                let mut state = seed | 1;
                let mut unit = move || {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 11) as f64 / (1u64 << 53) as f64
                };
                let mut uwb = Vec::new();
                let mut t = 0.0;
                while t < end {
                    let in_gap = gap && t > 0.4 * end && t < 0.4 * end + 1.5;
                    if !in_gap {
                        let (p, _) = truth(t);
                        let big = unit() < out_frac;
                        let k = if big { 20.0 } else { 1.0 };
                        let n = p2(
                            sig * k * (unit() - 0.5) * 3.4,
                            sig * k * (unit() - 0.5) * 3.4,
                        );
                        uwb.push(UwbSample::at(t, p2(p.x + n.x, p.y + n.y)));
                    }
                    t += (1.0 + 0.3 * (unit() - 0.5)) / f_u;
                }
                let mut vo = Vec::new();
                // The VO starts a little after the UWB, and its period jitters by ±1 %, as a real
                // clock does (no two samples of the sensors fall exactly a threshold apart).
                let t_vo = 0.01 * unit();
                let (mut t, mut prev_t, mut p_vo) = (t_vo, t_vo, truth(t_vo).0);
                let mut prev_truth = p_vo;
                let mut reset = 0i64;
                while t < end {
                    let (p, moving) = truth(t);
                    let k = if moving { scale } else { 1.0 };
                    p_vo = p2(
                        p_vo.x + k * (p.x - prev_truth.x) + drift * (t - prev_t),
                        p_vo.y + k * (p.y - prev_truth.y),
                    );
                    if resets && unit() < 0.002 {
                        reset += 1;
                        p_vo = p2(0.0, 0.0);
                    }
                    vo.push(VoSample {
                        yaw_rad: Some(0.3 * (unit() - 0.5)),
                        // A T265 reports 3 (high) nearly always; 1 and 0 (failed) are rare.
                        confidence: conf.then(|| match unit() {
                            c if c < 0.001 => 0.0,
                            c if c < 0.01 => 1.0,
                            _ => 3.0,
                        }),
                        z_mm: Some(1000.0),
                        reset: resets.then_some(reset),
                        ..VoSample::at(t, p_vo)
                    });
                    prev_truth = p;
                    prev_t = t;
                    t += (1.0 + 0.02 * (unit() - 0.5)) / f_v;
                }
                Flight {
                    plan,
                    uwb,
                    vo: scfuse_core::io::VoLog {
                        samples: vo,
                        has_reset: resets,
                    },
                }
            },
        )
}

/// Every option beyond SPEC and every reading of SPEC's open points, drawn at random.
fn options() -> impl Strategy<Value = Config> {
    (
        (
            any::<bool>(),
            any::<bool>(),
            prop_oneof![Just(1.0), Just(1000.0)],
            prop_oneof![Just(0.0), Just(5.0)],
        ),
        (any::<bool>(), any::<bool>(), any::<bool>(), any::<bool>()),
        (0u8..6, 0u8..4, any::<bool>(), any::<bool>(), any::<bool>()),
        (
            prop_oneof![Just(0.0), Just(1.0)],
            any::<bool>(),
            prop_oneof![Just(30.0), Just(60.0)],
            // On the grid of `on_grid`, either way.
            prop_oneof![Just(0.0), Just(0.03125), Just(-0.0625)],
            prop_oneof![Just(0.0), Just(1.0)],
        ),
    )
        .prop_map(
            |(
                (paper_model, notebook, rate_scale, gate_k),
                (adaptive, auto_delay, slope, persist),
                (anchor, frame, fit_scale, near_only, no_course),
                (lost_after, fixed_delay, beta, vo_delay, glitch_ahead),
            )| {
                use scfuse_core::config::{
                    Auto, DelaySetting, Divergence, InitCourse, MotionModel, NoiseOrder, OmegaMeas,
                    VoFrame,
                };
                let mut cfg = Config::default();
                if paper_model {
                    cfg.ekf.model = MotionModel::Paper;
                }
                if notebook {
                    cfg.ekf.noise_order = NoiseOrder::Notebook;
                }
                cfg.ekf.rate_scale = rate_scale;
                cfg.ekf.gate_k = gate_k;
                cfg.time.rate_adaptive = adaptive;
                cfg.time.uwb_delay_s = if auto_delay {
                    DelaySetting::Auto(Auto::Auto)
                } else if fixed_delay {
                    DelaySetting::Fixed(0.05)
                } else {
                    DelaySetting::Fixed(0.0)
                };
                cfg.time.vo_delay_s = vo_delay;
                cfg.time.glitch_ahead_s = glitch_ahead;
                if slope {
                    cfg.derive.omega_meas = OmegaMeas::Slope;
                }
                if persist {
                    cfg.correction.divergence = Divergence::Persist;
                }
                // Off; on with SPEC's speed test at every sample; on with the radius; the
                // same without the early rule; with its corrections; its corrections alone.
                cfg.correction.hover_anchor = (1..5).contains(&anchor);
                if anchor == 1 {
                    cfg.correction.hover_anchor_radius_mm = 0.0;
                }
                cfg.correction.hover_anchor_early = anchor != 3;
                cfg.correction.hover_anchor_corrects = anchor >= 4;
                cfg.correction.vo_frame = [
                    VoFrame::Auto,
                    VoFrame::World,
                    VoFrame::Session,
                    VoFrame::Estimate,
                ][usize::from(frame)];
                cfg.correction.frame_fit_scale = fit_scale;
                cfg.correction.restart_near_only = near_only;
                cfg.correction.uwb_lost_vo_after_s = lost_after;
                cfg.correction.beta_mm = beta;
                if no_course {
                    cfg.ekf.init_course = InitCourse::Unknown;
                }
                cfg
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Over random stop-and-go flights and any combination of the configuration's options,
    /// every method replays to finite outputs and finite events, counts every sample, and
    /// accounts for every stop of the plan.
    #[test]
    fn any_options_on_any_flight_give_finite_outputs(f in flight(), cfg in options()) {
        for m in Method::ALL {
            let r = scfuse_core::run::replay(m, &cfg, &f.plan, &f.uwb, &f.vo);
            for e in &r.estimates {
                prop_assert!(
                    e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite()),
                    "{m:?}: {e:?}"
                );
                prop_assert!(e.mutual_err_mm.is_none_or(f64::is_finite));
                prop_assert!(e.var_mm2.is_none_or(|v| v.is_finite() && v >= 0.0));
            }
            let text = scfuse_core::io::write_events(&r.events);
            prop_assert!(
                !text.contains("null") && !text.contains("NaN") && !text.contains("inf"),
                "{m:?}: {text}"
            );
            let fused = scfuse_core::io::write_fused(&r.estimates);
            prop_assert!(!fused.contains("NaN") && !fused.contains("inf"));
            let st = r.stats;
            prop_assert_eq!(
                st.accepted + st.out_of_order + st.non_finite,
                (f.uwb.len() + f.vo.samples.len()) as u64
            );
            if m.has_detector() {
                prop_assert_eq!(r.stops.len(), f.plan.len(), "{:?}", m);
                for s in &r.stops {
                    prop_assert!(format!("{s:?}").find("NaN").is_none(), "{s:?}");
                }
            }
        }
    }
}

/// `t` on a grid of 2⁻²⁰ s (about 1 µs), where adding [`LATER_S`] is exact.
fn on_grid(t: f64) -> f64 {
    (t * 1048576.0).round() / 1048576.0
}

/// A clock origin 1024 s later: a power of two, so that every time of the grid moves
/// exactly and every difference of two times stays the same, bit for bit.
const LATER_S: f64 = 1024.0;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    /// Nothing in the methods depends on when the logs' clock started, only on time
    /// differences: the same flight with its clock 1024 s later gives every method's
    /// outputs, stops and events bit for bit, their times 1024 s later. (No such test for
    /// the facility's origin: the filter's state is in absolute coordinates, so a moved
    /// facility rounds differently, and hard thresholds (Algorithm 1's α, §7's β and γ)
    /// turn some of those 1e-13 mm differences into different decisions; ARCHITECTURE.md,
    /// "What the reproduction found", item 10.)
    #[test]
    fn a_later_clock_origin_changes_nothing_but_the_times(f in flight(), cfg in options()) {
        // A delay on the grid too (an estimated one is not, and `t − delay` would round
        // differently 1024 s later).
        use scfuse_core::config::DelaySetting;
        let mut cfg = cfg;
        cfg.time.uwb_delay_s = match cfg.time.uwb_delay_s {
            DelaySetting::Fixed(d) if d > 0.0 => DelaySetting::Fixed(on_grid(d)),
            _ => DelaySetting::Fixed(0.0),
        };
        let mut f = f;
        for u in &mut f.uwb {
            u.t_s = on_grid(u.t_s);
        }
        for v in &mut f.vo.samples {
            v.t_s = on_grid(v.t_s);
        }
        let later = |t: f64| t + LATER_S;
        let uwb: Vec<_> = f.uwb.iter().map(|u| UwbSample { t_s: later(u.t_s), ..*u }).collect();
        let mut vo = f.vo.clone();
        for v in &mut vo.samples {
            v.t_s = later(v.t_s);
        }
        for m in Method::ALL {
            let a = scfuse_core::run::replay(m, &cfg, &f.plan, &f.uwb, &f.vo);
            let b = scfuse_core::run::replay(m, &cfg, &f.plan, &uwb, &vo);
            prop_assert_eq!(a.estimates.len(), b.estimates.len(), "{:?}", m);
            for (x, y) in a.estimates.iter().zip(&b.estimates) {
                let x_later = scfuse_core::Estimate { t_s: later(x.t_s), ..*x };
                prop_assert_eq!(&x_later, y, "{:?}", m);
            }
            prop_assert_eq!(a.events.len(), b.events.len(), "{:?}", m);
            for (x, y) in a.events.iter().zip(&b.events) {
                // As NDJSON text, with the event's own time moved: a field holding an
                // absolute time would differ.
                let x_later = scfuse_core::Event { t_s: later(x.t_s), kind: x.kind.clone() };
                prop_assert_eq!(
                    scfuse_core::io::write_events(std::slice::from_ref(&x_later)),
                    scfuse_core::io::write_events(std::slice::from_ref(y)),
                    "{:?}", m
                );
            }
            prop_assert_eq!(a.restarts, b.restarts);
            prop_assert_eq!(a.stops.len(), b.stops.len());
            for (x, y) in a.stops.iter().zip(&b.stops) {
                prop_assert_eq!(
                    (x.est_mm, x.source, x.corrected, x.w_mm, x.n_points),
                    (y.est_mm, y.source, y.corrected, y.w_mm, y.n_points),
                    "{:?}", m
                );
                prop_assert_eq!(x.t_end_s.map(later), y.t_end_s);
                prop_assert_eq!(x.t_start_s.map(later), y.t_start_s);
            }
        }
    }
}

/// A stream configuration of `cfg`: without the replay's look-ahead (an estimated delay or
/// VO frame).
fn live(mut cfg: Config) -> Config {
    use scfuse_core::config::{DelaySetting, VoFrame};
    if matches!(cfg.time.uwb_delay_s, DelaySetting::Auto(_)) {
        cfg.time.uwb_delay_s = DelaySetting::Fixed(0.0);
    }
    if cfg.correction.vo_frame == VoFrame::Estimate {
        cfg.correction.vo_frame = VoFrame::Auto;
    }
    cfg
}

/// `f`'s samples, their own times kept, in the order they arrive when the UWB records come
/// `late_uwb_s` and the VO records `late_vo_s` after their stamps (on equal arrival, the
/// UWB first), as NDJSON records.
fn arriving(f: &Flight, late_uwb_s: f64, late_vo_s: f64) -> Vec<String> {
    arriving_samples(f, late_uwb_s, late_vo_s)
        .iter()
        .map(record)
        .collect()
}

/// [`arriving`]'s samples.
fn arriving_samples(f: &Flight, late_uwb_s: f64, late_vo_s: f64) -> Vec<Sample> {
    // Replay's merge on the arrival times, a negative delay being a lateness.
    let late = (-late_uwb_s, -late_vo_s);
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while let Some(next) = scfuse_core::run::next_merged(f.uwb.get(i), f.vo.samples.get(j), late) {
        out.push(match next {
            Sample::Uwb(_) => {
                i += 1;
                Sample::Uwb(f.uwb[i - 1])
            }
            Sample::Vo(_) => {
                j += 1;
                Sample::Vo(f.vo.samples[j - 1])
            }
        });
    }
    out
}

/// A sample as an NDJSON stream record.
fn record(s: &Sample) -> String {
    let mut line = String::new();
    scfuse_core::stream::sample_json(&mut line, s);
    line
}

/// Sends `lines` through a stream engine running method `m` with `cfg`, and checks that it
/// gives the replay of `f`'s estimates, events and stops bit for bit, and holds nothing at
/// the end.
fn stream_equals_replay(
    f: &Flight,
    cfg: &Config,
    m: Method,
    lines: &[String],
) -> Result<(), TestCaseError> {
    stream_equals_replay_but_glitches(f, cfg, m, lines, 0)
}

/// What `engine` puts out for `lines`, then at their end.
fn streamed(engine: &mut scfuse_core::stream::StreamEngine, lines: &[String]) -> Outputs {
    let mut got = Outputs::default();
    for l in lines {
        let o = engine.push_line(l.as_bytes());
        got.estimates.extend_from_slice(&o.estimates);
        got.events.extend_from_slice(&o.events);
    }
    let o = engine.finish();
    got.estimates.extend_from_slice(&o.estimates);
    got.events.extend_from_slice(&o.events);
    got
}

/// [`stream_equals_replay`] where `lines` also holds `glitches` records that the engine
/// drops as glitches (`time.glitch_ahead_s`), each with its warning, which replay of `f`
/// does not have.
fn stream_equals_replay_but_glitches(
    f: &Flight,
    cfg: &Config,
    m: Method,
    lines: &[String],
    glitches: usize,
) -> Result<(), TestCaseError> {
    let cfg = Config {
        method: m,
        ..cfg.clone()
    };
    let session = scfuse_core::methods::session_mode(&cfg, f.vo.has_reset);
    let r = scfuse_core::run::replay(m, &cfg, &f.plan, &f.uwb, &f.vo);
    let mut engine = scfuse_core::stream::StreamEngine::new(&cfg, &f.plan, session);
    let mut got = streamed(&mut engine, lines);
    let n = got.events.len();
    got.events.retain(|e| {
        !matches!(
            &e.kind,
            scfuse_core::EventKind::Warning { message } if message.contains("dropped as a glitch")
        )
    });
    prop_assert_eq!(n, got.events.len() + glitches);
    let rejected = r.stats.non_finite + r.stats.out_of_order + glitches as u64;
    prop_assert_eq!(engine.stats().rejected, rejected);
    prop_assert_eq!(engine.stats().malformed, 0);
    prop_assert_eq!(&got.estimates, &r.estimates, "{:?}", m);
    prop_assert_eq!(
        scfuse_core::io::write_events(&got.events),
        scfuse_core::io::write_events(&r.events),
        "{:?}",
        m
    );
    prop_assert_eq!(engine.pipeline().stops(), &r.stops[..]);
    prop_assert_eq!(engine.held(), 0);
    prop_assert_eq!(engine.stats().accepted, r.stats.accepted);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Real time runs the same code as replay: the same flight sent record by record
    /// through the stream engine, in the order of the records' own times as a live feed
    /// sends them, under any options a stream can take, gives every method's estimates and
    /// events bit for bit, and the same stops. With the sensors' delays that takes the
    /// engine's reordering.
    #[test]
    fn the_stream_engine_equals_replay_under_any_options(f in flight(), cfg in options()) {
        let cfg = live(cfg);
        let lines = arriving(&f, 0.0, 0.0);
        for m in Method::ALL {
            stream_equals_replay(&f, &cfg, m, &lines)?;
        }
        // A clock rebase (`time.clock_step`) has nothing to move in a flight whose clocks
        // never step back, VO reboots (`reset`) and gaps included.
        let mut rebase = cfg.clone();
        rebase.time.clock_step = scfuse_core::config::ClockStep::Rebase;
        for m in [Method::SelfCorrective, Method::FusionDirect] {
            stream_equals_replay(&f, &rebase, m, &lines)?;
        }
    }

    /// Records that come behind later-stamped records of the other sensor, by no more than
    /// `time.arrival_jitter_s`, are still merged as replay merges them.
    #[test]
    fn records_arriving_late_within_the_jitter_are_merged_as_replay_does(
        f in flight(),
        cfg in options(),
        late_uwb_s in prop_oneof![Just(0.0), Just(0.01), Just(0.03)],
        late_vo_s in prop_oneof![Just(0.0), Just(0.02)],
    ) {
        let mut cfg = live(cfg);
        cfg.time.arrival_jitter_s = 0.03;
        let lines = arriving(&f, late_uwb_s, late_vo_s);
        for m in [Method::SelfCorrective, Method::FusionDirect] {
            stream_equals_replay(&f, &cfg, m, &lines)?;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Live `"auto"`, its window short enough to close within the flight (and to double,
    /// where it finds nothing to take on): whatever the stream estimates and says is
    /// finite, and nothing is left held.
    #[test]
    fn a_live_auto_delay_says_only_finite_numbers(
        f in flight(),
        cfg in options(),
        window in prop_oneof![Just(1.0), Just(3.0), Just(8.0)],
    ) {
        use scfuse_core::config::{Auto, DelaySetting};
        let mut cfg = live(cfg);
        cfg.time.uwb_delay_s = DelaySetting::Auto(Auto::Auto);
        cfg.time.delay_check_s = window;
        let lines = arriving(&f, 0.0, 0.0);
        for m in [Method::SelfCorrective, Method::FusionDirect] {
            let cfg = Config { method: m, ..cfg.clone() };
            let session = scfuse_core::methods::session_mode(&cfg, f.vo.has_reset);
            let mut engine = scfuse_core::stream::StreamEngine::new(&cfg, &f.plan, session);
            let got = streamed(&mut engine, &lines);
            let text = scfuse_core::io::write_events(&got.events);
            prop_assert!(
                !text.contains("null") && !text.contains("NaN") && !text.contains("inf"),
                "{:?}: {}", m, text
            );
            prop_assert!(got
                .estimates
                .iter()
                .all(|e| e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite())));
            prop_assert_eq!(engine.held(), 0);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// With `time.glitch_ahead_s`, a UWB record stamped far ahead of the stream, anywhere
    /// in a flight (the first record too), is dropped as a glitch, and the rest is replay
    /// of the flight without it bit for bit (its one warning apart); both sensors falling
    /// silent for a while changes nothing.
    #[test]
    fn a_record_stamped_far_ahead_is_dropped_and_a_pause_changes_nothing(
        f in flight(),
        cfg in options(),
        at in 0.0f64..0.8,
    ) {
        let mut cfg = live(cfg);
        cfg.time.glitch_ahead_s = 1.0;
        // The pause: every sample from `at` of the flight on (a fifth at least), 3 s later.
        let end = f.vo.samples.last().map_or(0.0, |v| v.t_s);
        let cut = at.max(0.2) * end;
        let mut paused = f.clone();
        for u in paused.uwb.iter_mut().filter(|u| u.t_s >= cut) {
            u.t_s += 3.0;
        }
        for v in paused.vo.samples.iter_mut().filter(|v| v.t_s >= cut) {
            v.t_s += 3.0;
        }
        let lines = arriving(&paused, 0.0, 0.0);
        for m in [Method::SelfCorrective, Method::FusionDirect] {
            stream_equals_replay(&paused, &cfg, m, &lines)?;
        }
        // The glitch: one UWB record 1000 s ahead, inserted at `at` of the records (first,
        // when `at` is below 0.05).
        let samples = arriving_samples(&f, 0.0, 0.0);
        let k = if at < 0.05 {
            0
        } else {
            ((at * samples.len() as f64) as usize).clamp(1, samples.len() - 1)
        };
        let latest = samples[..k.max(1)].iter().map(Sample::t_s).fold(f64::MIN, f64::max);
        let mut lines: Vec<String> = samples.iter().map(record).collect();
        lines.insert(k, record(&Sample::Uwb(UwbSample::at(latest + 1000.0, p2(5.0, 5.0)))));
        for m in [Method::SelfCorrective, Method::FusionDirect] {
            stream_equals_replay_but_glitches(&f, &cfg, m, &lines, 1)?;
        }
    }
}
