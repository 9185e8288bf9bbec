//! Fuzz `eft_lab::record::parse_at2`: any bytes, any options, never a panic, a hang or a huge
//! allocation; a record it accepts holds only finite samples at a positive dt.
#![no_main]

use eft_lab::record::{ReadOptions, Units, parse_at2};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The first byte chooses the options (units override, a given dt or none).
    let Some((&sel, bytes)) = data.split_first() else {
        return;
    };
    let mut options = ReadOptions::default();
    options.units = [
        None,
        Some(Units::G),
        Some(Units::CmPerS2),
        Some(Units::MPerS2),
    ][usize::from(sel & 3)];
    options.dt = [None, Some(0.01), Some(0.005), Some(0.02)][usize::from((sel >> 2) & 3)];
    if let Ok(rec) = parse_at2(bytes, "fuzz", &options) {
        assert!(rec.dt() > 0.0 && rec.dt().is_finite());
        assert!(rec.accel().iter().all(|a| a.is_finite()));
    }
});
