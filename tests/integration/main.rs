//! The integration tests of this crate, in one test binary: each module was its own
//! binary, which compiled and linked the crate's generic code once per file.

mod deep_stack;
mod numerical_safety;
mod studies;
