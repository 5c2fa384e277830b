//! The TOML configuration and simulator scenario on any bytes: a value or an error, never
//! a panic; an accepted configuration passes or fails `validate()` without a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = scfuse_core::Config::from_toml("f.toml", text) {
        let _ = cfg.validate();
    }
    let _ = scfuse_sim::Scenario::from_toml("s.toml", text);
});
