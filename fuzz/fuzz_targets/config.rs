//! Fuzz the config loader: `parse_config` on any text, then the full `validate` (which
//! builds the simulation and runs the RK4 stability check) on whatever parses.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(cfg) = eft_lab::config::parse_config(&text, "fuzz.toml") {
        let _ = eft_lab::config::validate(&cfg);
    }
});
