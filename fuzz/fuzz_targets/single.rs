//! Fuzz `eft_io::record::parse_single_column` through `eft_fuzz::check_record_parser`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| eft_fuzz::check_record_parser(
    data,
    eft_io::record::parse_single_column
));
