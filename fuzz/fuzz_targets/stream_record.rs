//! NDJSON stream records on any bytes, one or many lines through a live engine: never a
//! panic, every output finite, and the counters add up, with and without sensor delays
//! and the glitch hold, the clock rebase and a UWB delay estimated live.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scfuse_core::stream::{parse_line, StreamEngine};
use scfuse_core::config::DelaySetting;
use scfuse_core::{p2, Config};

fuzz_target!(|data: &[u8]| {
    let _ = parse_line(data);
    let plan = [p2(0.0, 0.0), p2(1000.0, 0.0), p2(1000.0, 1000.0)];
    // Records fused as they come, and held for the sensors' delays (`Reorder`) with
    // records stamped far ahead held as possible glitches (`time.glitch_ahead_s`) and
    // clocks that step back moved onto the stream's (`time.clock_step`).
    let mut delayed = Config::default();
    delayed.time.uwb_delay_s = DelaySetting::Fixed(0.25);
    delayed.time.vo_delay_s = -0.01;
    delayed.time.glitch_ahead_s = 1.0;
    delayed.time.clock_step = scfuse_core::config::ClockStep::Rebase;
    // The UWB delay estimated live (`"auto"`) over a window short enough for a fuzz
    // input's times to close it.
    let mut auto = Config::default();
    auto.time.uwb_delay_s = DelaySetting::Auto(scfuse_core::config::Auto::Auto);
    auto.time.delay_check_s = 2.0;
    auto.time.vo_delay_s = 0.01;
    for cfg in [Config::default(), delayed, auto] {
        let mut engine = StreamEngine::new(&cfg, &plan, false);
        let mut lines = 0u64;
        for line in data.split(|&b| b == b'\n') {
            lines += 1;
            let out = engine.push_line(line);
            assert!(out
                .estimates
                .iter()
                .all(|e| e.t_s.is_finite() && e.p_world_mm.iter().all(|v| v.is_finite())));
        }
        let out = engine.finish();
        assert!(out.estimates.iter().all(|e| e.p_world_mm.iter().all(|v| v.is_finite())));
        assert_eq!(engine.held(), 0);
        let st = engine.stats();
        assert_eq!(st.lines, lines, "{st:?}");
        assert!(st.records + st.malformed <= st.lines, "{st:?}");
        assert_eq!(st.accepted + st.rejected, st.records, "{st:?}");
    }
});
