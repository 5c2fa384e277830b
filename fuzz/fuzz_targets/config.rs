//! The TOML configuration and simulator scenario on any bytes: a value or an error, never
//! a panic; an accepted configuration passes or fails `validate()` without a panic, and
//! two files layered are merged into a valid configuration or refused.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = scfuse_core::Config::from_toml("f.toml", text) {
        let _ = cfg.validate();
    }
    // Two files layered (a repeated --config), split at the first NUL: an accepted merge
    // is a valid configuration.
    if let Some((a, b)) = text.split_once('\0') {
        let layers = [("a.toml", a), ("b.toml", b)];
        if let Ok(cfg) = scfuse_core::Config::from_toml_layers(&layers) {
            assert!(cfg.validate().is_ok());
        }
    }
    let _ = scfuse_sim::Scenario::from_toml("s.toml", text);
});
