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
    ) {
        if sorted {
            samples.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
        }
        let plan = vec![p2(1000.0, 0.0), p2(1500.0, 0.0), p2(1000.0, 0.0)];
        let mut cfg = Config::default();
        cfg.correction.hover_anchor = hover_anchor;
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
