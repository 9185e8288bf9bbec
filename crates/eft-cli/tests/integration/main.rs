//! The integration tests of this crate, in one test binary: each module was its own
//! binary, which compiled and linked the crate's generic code once per file.

mod analyze;
mod bad_input;
mod cli;
mod determinism;
mod report_cli;
mod rt;
