//! The integration tests of this crate, in one test binary: each module was its own
//! binary, which compiled and linked the crate's generic code once per file.

mod envelope;
mod fuzz_props;
mod mcap_crc;
mod mcap_out;
mod metrics;
mod output_errors;
mod run_file;
mod setup;
mod stream;
mod summary;
