//! One simulation step and one controller update through the C ABI against the direct
//! Rust calls, same configuration (the default: the paper's SDOF specimen, 90 gpm valve,
//! digital at 4096 Hz, one period of delay, linear correction), same ground motion, in one
//! run: `cargo bench -p eft-capi --bench call`.
//!
//! The C ABI side is called through a function pointer hidden from the optimiser, as a C
//! program calls the library: nothing is inlined across the boundary. Both sides see El
//! Centro sampled at the controller rate (a 32 s cycle, so a long benchmark never runs into
//! the record's decaying end).

// Calling the C functions from Rust is `unsafe` (raw pointers), as it is from C.
#![allow(unsafe_code)]

use std::sync::OnceLock;

use divan::{Bencher, black_box};
use eft::*;
use eft_core::{
    Config, Controller, ControllerInput, Correction, FlowLaw, GroundMotion, Record, Simulation,
    Valve,
};

fn main() {
    divan::main();
}

const RATE: f64 = 4096.0;
/// Controller periods in one cycle of the ground motion (32 s).
const CYCLE: usize = 1 << 17;
/// Ground samples the C step is handed (the default's: t, t + T, t + 2T).
const AHEAD: usize = 3;
/// Cycles of the Rust side's record: more periods than any benchmark below takes.
const CYCLES: usize = 16;

/// El Centro (m/s^2) at t = k / 4096 s for one cycle plus the look-ahead, then the same
/// cycle repeated for the Rust side's record.
fn ground() -> &'static Vec<f64> {
    static GROUND: OnceLock<Vec<f64>> = OnceLock::new();
    GROUND.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../records/elcentro.csv");
        let text = std::fs::read_to_string(path).expect("records/elcentro.csv");
        let samples: Vec<f64> = text
            .lines()
            .skip(1)
            .filter_map(|l| l.split(',').nth(1)?.trim().parse::<f64>().ok())
            .map(|g| g * eft_core::G)
            .collect();
        let record = Record {
            dt: 0.02,
            samples: &samples,
        };
        let cycle: Vec<f64> = (0..CYCLE).map(|k| record.at(k as f64 / RATE)).collect();
        (0..CYCLES * CYCLE + AHEAD)
            .map(|k| cycle[k % CYCLE])
            .collect()
    })
}

/// Memory for one object, aligned as generously as any object here needs.
#[repr(C, align(64))]
struct Memory([u8; 1 << 16]);

type StepFn = unsafe extern "C" fn(*mut EftSim, *const f64, u32, *mut EftSample) -> EftStatus;
type UpdateFn = unsafe extern "C" fn(
    *mut EftController,
    *const EftControllerInput,
    *mut EftControllerOutput,
) -> EftStatus;

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn sim_step_rust(b: Bencher) {
    let g = ground();
    let config = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    let record = Record {
        dt: 1.0 / RATE,
        samples: g,
    };
    let command = GroundMotion::new(record, [7940.0]).expect("command");
    let mut sim = Simulation::new(&config, command).expect("simulation");
    b.bench_local(|| black_box(sim.step()));
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn sim_step_c_abi(b: Bencher) {
    let g = ground();
    let mut mem = Box::new(Memory([0; 1 << 16]));
    let mut params = std::mem::MaybeUninit::uninit();
    let mut sim = std::ptr::null_mut();
    // SAFETY: valid pointers; the memory is large and aligned.
    unsafe {
        assert_eq!(eft_sim_params_default(params.as_mut_ptr()), EFT_OK);
        let status = eft_sim_init(
            mem.0.as_mut_ptr().cast(),
            std::mem::size_of::<Memory>(),
            params.as_ptr(),
            &mut sim,
            std::ptr::null_mut(),
        );
        assert_eq!(status, EFT_OK);
    }
    let step: StepFn = black_box(eft_sim_step);
    let mut sample = EftSample::default();
    let mut k = 0usize;
    b.bench_local(|| {
        // SAFETY: an initialised simulation, `AHEAD` readable samples, a writable sample.
        let status = unsafe { step(sim, g.as_ptr().add(k % CYCLE), AHEAD as u32, &mut sample) };
        k += 1;
        black_box((status, sample.force))
    });
}

/// Controller inputs for the update benchmarks: the El Centro command with a lagging force.
fn controller_input(g: &[f64], k: usize) -> EftControllerInput {
    let f = -7940.0 * g[k % CYCLE];
    EftControllerInput {
        force_cmd: f,
        force: 0.9 * f,
        velocity: 1e-3 * g[(k + 1024) % CYCLE],
        window_force_cmd: [f; 2],
        ..EftControllerInput::default()
    }
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn controller_update_rust(b: Bencher) {
    let g = ground();
    let config = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    let mut ctrl: Controller = config.controller(0).expect("controller");
    let mut k = 0usize;
    b.bench_local(|| {
        let i = controller_input(g, k);
        k += 1;
        let inp = ControllerInput {
            force_cmd: i.force_cmd,
            force: i.force,
            velocity: i.velocity,
            window_force_cmd: i.window_force_cmd,
            ..ControllerInput::default()
        };
        // By value: a `black_box` of a reference would still let the compiler fold the
        // input's known zeros into the inlined update, which the C side cannot.
        let inp = black_box(inp);
        black_box(ctrl.update(&inp))
    });
}

/// `Controller::update` behind a call the optimiser cannot see through, like the C ABI's:
/// separates the cost of the boundary from that of inlining the update into the loop.
#[inline(never)]
fn update_outlined(ctrl: &mut Controller, inp: &ControllerInput) -> eft_core::ControllerOutput {
    ctrl.update(inp)
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn controller_update_rust_outlined(b: Bencher) {
    bench_opaque_update(b, update_outlined);
}

/// `update` behind a function pointer the optimiser cannot see through, on the record's
/// inputs period after period.
fn bench_opaque_update<R>(b: Bencher, update: fn(&mut Controller, &ControllerInput) -> R) {
    let g = ground();
    let config = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    let mut ctrl: Controller = config.controller(0).expect("controller");
    let update = black_box(update);
    let mut k = 0usize;
    b.bench_local(|| {
        let i = controller_input(g, k);
        k += 1;
        let inp = black_box(ControllerInput {
            force_cmd: i.force_cmd,
            force: i.force,
            velocity: i.velocity,
            window_force_cmd: i.window_force_cmd,
            ..ControllerInput::default()
        });
        black_box(update(&mut ctrl, &inp))
    });
}

/// [`update_outlined`] after the C ABI's own finiteness check of the input: what a Rust
/// loop fed from an ADC needs as much as a C one (`Controller::update` trusts its input),
/// so the C ABI's cost over this is the boundary's alone (pointers, poison flag, status).
#[inline(never)]
fn update_checked(
    ctrl: &mut Controller,
    inp: &ControllerInput,
) -> Option<eft_core::ControllerOutput> {
    // SAFETY: the two structs have one layout (eft-capi asserts it at compile time).
    let as_c = unsafe { &*(inp as *const ControllerInput).cast::<EftControllerInput>() };
    if as_c.first_non_finite().is_some() {
        return None;
    }
    Some(ctrl.update(inp))
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn controller_update_rust_checked(b: Bencher) {
    bench_opaque_update(b, update_checked);
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn controller_update_c_abi(b: Bencher) {
    let g = ground();
    let mut mem = Box::new(Memory([0; 1 << 16]));
    let mut params = std::mem::MaybeUninit::uninit();
    let mut ctrl = std::ptr::null_mut();
    // SAFETY: valid pointers; the memory is large and aligned.
    unsafe {
        assert_eq!(eft_controller_params_default(params.as_mut_ptr()), EFT_OK);
        let status = eft_controller_init(
            mem.0.as_mut_ptr().cast(),
            std::mem::size_of::<Memory>(),
            params.as_ptr(),
            &mut ctrl,
            std::ptr::null_mut(),
        );
        assert_eq!(status, EFT_OK);
    }
    let update: UpdateFn = black_box(eft_controller_update);
    let mut out = EftControllerOutput::default();
    let mut k = 0usize;
    b.bench_local(|| {
        let i = controller_input(g, k);
        k += 1;
        // SAFETY: an initialised controller, a readable input, a writable output.
        let status = unsafe { update(ctrl, black_box(&i), &mut out) };
        black_box((status, out.drive_volts))
    });
}
