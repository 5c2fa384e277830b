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
                Sample::Uwb(UwbSample {
                    t_s: t,
                    p_world_mm: p2(x, y),
                    z_mm: None,
                    quality: None,
                })
            } else {
                Sample::Vo(VoSample {
                    t_s: t,
                    p_vo_mm: p2(x, y),
                    z_mm: None,
                    yaw_rad: None,
                    platform_yaw_rad: None,
                    reset,
                    confidence: None,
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
    ) {
        if sorted {
            samples.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
        }
        let plan = vec![p2(1000.0, 0.0), p2(1500.0, 0.0), p2(1000.0, 0.0)];
        for m in Method::ALL {
            let mut p = Pipeline::new(m, &Config::default(), &plan, session);
            let mut out = Outputs::default();
            for s in &samples {
                p.push(s, &mut out);
            }
            p.finish(&mut out);
            for e in &out.estimates {
                prop_assert!(e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite()));
                prop_assert!(e.mutual_err_mm.is_none_or(f64::is_finite));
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
