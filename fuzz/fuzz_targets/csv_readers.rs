//! The SPEC §3 readers on any bytes: a value or an error, never a panic, and every
//! number read is finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scfuse_core::io::{self, Backwards};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = scfuse_core::csv::utf8("f.csv", data) else {
        return;
    };
    for drop in [false, true] {
        let mut dropped = 0usize;
        fn back(drop: bool, d: &mut usize) -> Backwards<'_> {
            if drop {
                Backwards::Drop(d)
            } else {
                Backwards::Error
            }
        }
        if let Ok(u) = io::read_uwb_with("f.csv", text, back(drop, &mut dropped)) {
            assert!(u.iter().all(|s| s.t_s.is_finite() && s.p_world_mm.iter().all(|v| v.is_finite())));
            assert!(u.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        }
        let mut dropped_vo = 0usize;
        if let Ok(v) = io::read_vo_with("f.csv", text, back(drop, &mut dropped_vo)) {
            assert!(v.samples.iter().all(|s| s.t_s.is_finite() && s.p_vo_mm.iter().all(|v| v.is_finite())));
            assert!(v.samples.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        }
    }
    if let Ok(t) = io::read_truth("f.csv", text) {
        assert!(t.iter().all(|s| s.t_s.is_finite()));
    }
    if let Ok(f) = io::read_fused("f.csv", text) {
        assert!(f.iter().all(|e| e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite())));
    }
    let _ = io::read_stops("f.csv", text);
    let _ = scfuse_core::import::anchors("f.csv", text);
});
