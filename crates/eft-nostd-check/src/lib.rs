//! Builds one full closed-loop run of eft-core with no std and no allocator.
//!
//! If std leaked into eft-core's dependency graph, this crate's `#[panic_handler]` would
//! clash with std's (duplicate lang item `panic_impl`); if `alloc` leaked in, the staticlib
//! would fail for want of a global allocator. Building it is the test.
#![no_std]

use eft_core::{Config, Correction, FlowLaw, GroundMotion, Record, Simulation, Valve};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {}
}

/// Run the paper's SDOF with nonlinear flow and correction for `steps` controller periods on
/// a ground-acceleration record (m/s^2) at interval `dt`; returns the final force (N), or
/// NaN on bad input.
///
/// # Safety
/// `accel` must point to `len` readable f64 values.
#[unsafe(no_mangle)]
#[allow(unsafe_code)]
pub unsafe extern "C" fn eft_check_run(accel: *const f64, len: usize, dt: f64, steps: u64) -> f64 {
    if accel.is_null() {
        return f64::NAN;
    }
    // SAFETY: the caller guarantees `len` readable values at `accel`.
    let samples = unsafe { core::slice::from_raw_parts(accel, len) };
    let config = Config::paper(Valve::gpm90(FlowLaw::Nonlinear), Correction::Nonlinear);
    let Ok(command) = GroundMotion::new(Record { dt, samples }, config.plant.structure.mass) else {
        return f64::NAN;
    };
    let Ok(mut sim) = Simulation::new(&config, command) else {
        return f64::NAN;
    };
    let mut force = 0.0;
    for _ in 0..steps {
        match sim.step() {
            Ok(s) => force = s.force[0],
            Err(_) => return f64::NAN,
        }
    }
    force
}
