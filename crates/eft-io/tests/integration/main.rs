//! The integration tests of this crate, in one test binary (docs/testing.md, Layout).

mod output;
mod records;
