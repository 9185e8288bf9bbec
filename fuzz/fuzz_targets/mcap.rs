//! Fuzz the MCAP reader `eft report` uses: `eft_lab::mcap_in::parse` on any bytes, and
//! check that whatever reads has one value per kept sample in every signal. The report
//! built on it is fuzzed apart (`mcap_report`, slower: it draws every figure).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(file) = eft_lab::mcap_in::parse(data, Path::new("fuzz.mcap")) {
        for run in &file.runs {
            let s = &run.signals;
            // Every signal of a run read back is one value per kept sample.
            let n = s.time.len();
            assert_eq!(s.tripped.len(), n);
            for a in &s.actuators {
                assert!(a.force.len() == n && a.pressure.len() == n);
            }
            for m in &s.masses {
                assert!(m.x.len() == n && m.x_expected.len() == n);
            }
        }
    }
});
