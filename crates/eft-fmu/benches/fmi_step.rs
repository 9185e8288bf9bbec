//! One communication step through the exported FMI 2.0 functions against the same work
//! called directly in Rust, default configuration, in one run:
//! `cargo bench -p eft-fmu --bench fmi_step`.
//!
//! The plant's `fmi2DoStep` against `HeldPlant::step`, the controller's against
//! `Controller::update`, and the coupled period of a master (plant get, controller set,
//! controller get, plant set, both steps). The C functions are called through function
//! pointers hidden from the optimiser, as an importer calls them.

// Calling the C functions from Rust is `unsafe` (raw pointers), as it is from C.
#![allow(unsafe_code)]

use std::ffi::CString;

use divan::{Bencher, black_box};
use eft_core::{ControllerInput, HeldPlant};
use eft_fmu::log::CallbackFunctions;
use eft_fmu::variables::*;
use eft_fmu::*;

fn main() {
    divan::main();
}

type DoStepFn = unsafe extern "C" fn(Component, f64, f64, i32) -> Status;
type RealFn = unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> Status;
type SetRealFn = unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> Status;

const NO_CALLBACKS: CallbackFunctions = CallbackFunctions {
    logger: None,
    allocate_memory: None,
    free_memory: None,
    step_finished: None,
    component_environment: std::ptr::null_mut(),
};

/// A started instance of `kind` for the default configuration (its resources directory is
/// removed once instantiated: the instance has read it), freed on drop.
struct Fmu(Component);

impl Fmu {
    fn new(kind: Kind) -> Self {
        let flat = Flat::default();
        let dir =
            std::env::temp_dir().join(format!("eft-fmu-bench-{}-{kind:?}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let text = resources_text(kind, &flat);
        std::fs::write(dir.join(RESOURCE_FILE), &text).unwrap();
        let guid = CString::new(guid(&text)).unwrap();
        let uri = CString::new(format!("file://{}", dir.display())).unwrap();
        // SAFETY: valid NUL-terminated strings and callbacks; then a live instance.
        let c = unsafe {
            let c = fmi2Instantiate(
                c"bench".as_ptr(),
                1,
                guid.as_ptr(),
                uri.as_ptr(),
                &NO_CALLBACKS,
                0,
                0,
            );
            assert!(!c.is_null(), "{kind:?} instantiated");
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
            assert_eq!(fmi2EnterInitializationMode(c), 0);
            assert_eq!(fmi2ExitInitializationMode(c), 0);
            c
        };
        let _ = std::fs::remove_dir_all(dir);
        Fmu(c)
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        // SAFETY: a live instance, not used again.
        unsafe { fmi2FreeInstance(self.0) }
    }
}

/// The controller period (s).
fn period() -> f64 {
    1.0 / Flat::default().controller.clock.rate_hz
}

/// `fmi2DoStep` of one FMU per period, its time advancing by one period per call.
fn do_step(b: Bencher, kind: Kind) {
    let fmu = Fmu::new(kind);
    let step: DoStepFn = black_box(fmi2DoStep);
    let h = period();
    let mut k = 0u64;
    b.bench_local(|| {
        // SAFETY: a live instance at time k h.
        let status = unsafe { step(fmu.0, black_box(k as f64 * h), h, 1) };
        k += 1;
        assert_eq!(status, 0);
    });
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn plant_do_step(b: Bencher) {
    do_step(b, Kind::Plant);
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn plant_held_plant_step(b: Bencher) {
    let mut plant = HeldPlant::new(&eft_fmu::params::config(&Flat::default()).unwrap()).unwrap();
    b.bench_local(|| black_box(plant.step(black_box(&[0.0]))));
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn controller_do_step(b: Bencher) {
    do_step(b, Kind::Controller);
}

#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn controller_update(b: Bencher) {
    let mut ctrl = eft_fmu::params::config(&Flat::default())
        .unwrap()
        .controller(0)
        .unwrap();
    b.bench_local(|| black_box(ctrl.update(&black_box(ControllerInput::default()))));
}

/// The master's period: plant get, controller set, controller get, plant set, controller
/// step, plant step, under a steady ground acceleration of 0.1 g.
#[divan::bench(sample_count = 100, sample_size = 10_000)]
fn coupled_period(b: Bencher) {
    let (plant, ctrl) = (Fmu::new(Kind::Plant), Fmu::new(Kind::Controller));
    let (get, set, step): (RealFn, SetRealFn, DoStepFn) =
        black_box((fmi2GetReal, fmi2SetReal, fmi2DoStep));
    let outs = [
        P_SENSOR_FORCE,
        P_SENSOR_DISPLACEMENT,
        P_SENSOR_VELOCITY,
        P_SENSOR_ACCELERATION,
    ];
    let ins = [
        C_SENSOR_FORCE,
        C_SENSOR_DISPLACEMENT,
        C_SENSOR_VELOCITY,
        C_SENSOR_ACCELERATION,
    ];
    let (mut y, mut u) = ([0.0; 4], [0.0; 1]);
    let h = period();
    let mut k = 0u64;
    // SAFETY: live instances; every array holds as many elements as its references.
    unsafe { assert_eq!(set(ctrl.0, &C_GROUND, 1, &(0.1 * eft_core::G)), 0) };
    b.bench_local(|| {
        let t = black_box(k as f64 * h);
        k += 1;
        // SAFETY: as above.
        unsafe {
            let mut s = get(plant.0, outs.as_ptr(), 4, y.as_mut_ptr());
            s |= set(ctrl.0, ins.as_ptr(), 4, black_box(&y).as_ptr());
            s |= get(ctrl.0, &C_VOLTS, 1, u.as_mut_ptr());
            s |= set(plant.0, &P_VOLTS, 1, black_box(&u).as_ptr());
            s |= step(ctrl.0, t, h, 1);
            s |= step(plant.0, t, h, 1);
            assert_eq!(s, 0);
        }
    });
    let mut force = 0.0;
    // SAFETY: as above.
    unsafe { assert_eq!(get(plant.0, &P_FORCE, 1, &mut force), 0) };
    assert!(
        (force + Flat::default().command_mass * 0.1 * eft_core::G).abs() < 1.0,
        "{force}"
    );
}
