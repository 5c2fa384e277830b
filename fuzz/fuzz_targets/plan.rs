//! The plan reader on any bytes; an accepted plan has at least two finite stops, and the
//! self-corrective pipeline runs over it without a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scfuse_core::{io, run, Config, Method};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = scfuse_core::csv::utf8("plan.csv", data) else {
        return;
    };
    let Ok(plan) = io::read_plan("plan.csv", text) else {
        return;
    };
    assert!(plan.len() >= 2);
    assert!(plan.iter().all(|s| s.p_mm.iter().all(|v| v.is_finite())));
    let stops: Vec<_> = plan.iter().map(|s| s.p_mm).collect();
    let uwb: Vec<_> = stops
        .iter()
        .enumerate()
        .map(|(k, &p)| scfuse_core::UwbSample::at(k as f64, p))
        .collect();
    let vo = io::VoLog::default();
    let out = run::replay(Method::SelfCorrective, &Config::default(), &stops, &uwb, &vo);
    assert!(out
        .estimates
        .iter()
        .all(|e| e.p_world_mm.iter().all(|v| v.is_finite())));
});
