//! The SPEC §3 readers on any bytes: a value or an error, never a panic, every number
//! read finite, and the times in order where the reader checks them.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scfuse_core::io::{self, Backwards};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = scfuse_core::csv::utf8("f.csv", data) else {
        return;
    };
    for back in [Backwards::Error, Backwards::Keep] {
        // Kept as they come, the times are in order only where the reader checks them.
        let ordered = back == Backwards::Error;
        if let Ok(u) = io::read_uwb_with("f.csv", text, back) {
            assert!(u.iter().all(|s| s.t_s.is_finite() && s.p_world_mm.iter().all(|v| v.is_finite())));
            assert!(!ordered || u.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        }
        if let Ok(v) = io::read_vo_with("f.csv", text, back) {
            assert!(v.samples.iter().all(|s| s.t_s.is_finite() && s.p_vo_mm.iter().all(|v| v.is_finite())));
            assert!(!ordered || v.samples.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        }
    }
    if let Ok(t) = io::read_truth("f.csv", text) {
        assert!(t.iter().all(|s| s.t_s.is_finite()));
    }
    if let Ok(f) = io::read_fused("f.csv", text) {
        assert!(f.iter().all(|e| e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite())));
    }
    // `scfuse stream`'s output, as `eval` reads it (seed `stream_output.ndjson`).
    if let Ok(f) = io::read_fused_ndjson("f.ndjson", text) {
        assert!(f.iter().all(|e| e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite())));
        assert!(f.iter().all(|e| e.mutual_err_mm.is_none_or(f64::is_finite)));
        assert!(f.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    }
    let _ = io::read_stops("f.csv", text);
    let _ = scfuse_core::import::anchors("f.csv", text);
});
