//! Fuzz `eft report` end to end on MCAP bytes: `eft_lab::mcap_in::parse`, then the whole
//! HTML report (tables and every figure) on whatever reads.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(file) = eft_lab::mcap_in::parse(data, Path::new("fuzz.mcap")) {
        let _ = eft_report::html::run_report(&file, "fuzz.mcap");
    }
});
