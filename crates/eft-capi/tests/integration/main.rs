//! The integration tests of this crate, in one test binary: each module was its own
//! binary, which compiled and linked the crate's generic code once per file.

#[path = "../common/mod.rs"]
mod common;

mod c_example;
mod controller;
mod header;
mod sim;
