//! The integration tests of this crate, in one test binary: each module was its own
//! binary, which compiled and linked the crate's generic code once per file.

#[path = "../common/mod.rs"]
mod common;

mod closed_loop;
mod compensation;
mod derived_numbers;
mod digital;
mod divergence;
mod flow;
mod held_plant;
mod hysteresis;
mod ideal_response;
mod integrator;
mod interlocks;
mod mdof;
mod precorrected;
mod sdof_exact;
mod sensors;
mod trip;
