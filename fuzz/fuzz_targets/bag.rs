//! `import bag` on any bytes (the first byte picks the options): samples or an error, never
//! a panic, every imported number finite and the times in order.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scfuse_core::import::{self, BagOptions, LogKind, Samples};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let opt = BagOptions {
        topic: (pick & 1 != 0).then(|| "/uwb/position".to_string()),
        kind: match pick >> 1 & 3 {
            1 => Some(LogKind::Uwb),
            2 => Some(LogKind::Vo),
            _ => None,
        },
        linear_accel_cov: (pick & 8 != 0).then_some(0.01),
        ..BagOptions::default()
    };
    if let Ok((s, _)) = import::bag("f", rest, &opt) {
        match s {
            Samples::Uwb(u) => {
                assert!(u.iter().all(|s| s.t_s.is_finite() && s.p_world_mm.iter().all(|v| v.is_finite())));
                assert!(u.windows(2).all(|w| w[0].t_s <= w[1].t_s));
            }
            Samples::Vo(v) => {
                let v = &v.samples;
                assert!(v.iter().all(|s| s.t_s.is_finite() && s.p_vo_mm.iter().all(|x| x.is_finite())));
                assert!(v.iter().all(|s| s.yaw_rad.is_none_or(f64::is_finite)));
                assert!(v.iter().all(|s| s.confidence.is_none_or(|c| (0.0..=3.0).contains(&c))));
                assert!(v.windows(2).all(|w| w[0].t_s <= w[1].t_s));
            }
        }
    }
});
