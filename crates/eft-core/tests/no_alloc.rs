//! The step path never allocates: a counting global allocator around long runs.
//!
//! A test binary of its own, not a module of `integration/`: the global allocator is the
//! whole binary's, and the other tests' threads would allocate inside its windows.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use eft_core::{
    Config, Correction, FlowLaw, GroundMotion, Integrator, Record, SensorParams, Simulation,
    Timing, Valve,
};

struct Counting;

thread_local! {
    // Per thread, so the harness and other tests running in parallel do not count.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn count() {
    // `try_with`: during thread teardown the slot may be gone; those calls are not ours.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn construction_and_stepping_never_allocate() {
    let (dt, a) = common::elcentro();
    let noisy = SensorParams {
        gain: 1.01,
        noise_std: 1e-3,
        bits: 16,
        range: 10.0,
        delay: 2,
    };
    for (law, corr, timing, integrator) in [
        (
            FlowLaw::Linear,
            Correction::Linear,
            Timing::Digital,
            Integrator::Propagator,
        ),
        (
            FlowLaw::Linear,
            Correction::Linear,
            Timing::Analog,
            Integrator::Rk4,
        ),
        (
            FlowLaw::Nonlinear,
            Correction::Nonlinear,
            Timing::Mixed,
            Integrator::Rk4,
        ),
        (
            FlowLaw::Nonlinear,
            Correction::Nonlinear,
            Timing::Analog,
            Integrator::Auto,
        ),
    ] {
        let mut cfg = Config::paper(Valve::gpm90(law), corr);
        cfg.clock.timing = timing;
        cfg.integrator = integrator;
        cfg.controllers[0].prediction = eft_core::Prediction::Model;
        cfg.controllers[0].feedforward = true;
        cfg.sensors[0].velocity = noisy;
        cfg.sensors[0].force = SensorParams {
            range: 4e5,
            noise_std: 20.0,
            ..noisy
        };
        let before = allocations();
        let cmd = GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
        let mut sim = Simulation::new(&cfg, cmd).unwrap();
        let mut checksum = 0.0;
        for _ in 0..(10 * 4096) {
            checksum += sim.step().unwrap().force[0];
        }
        let after = allocations();
        assert!(checksum.is_finite());
        assert_eq!(after - before, 0, "{law:?} {corr:?} {timing:?} allocated");
    }
}

#[test]
fn the_counter_sees_allocations() {
    // Guard against a counter that cannot fail.
    let before = allocations();
    let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
    assert!(allocations() > before && v.len() == 3);
}
