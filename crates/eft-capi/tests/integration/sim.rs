//! The SDOF simulation through its C functions, against numbers known without the code: the
//! static equilibrium under a constant ground acceleration, the force capacity A ps that
//! trips the interlock, and the refusals (unstable substep, bad counts, NaN, divergence).

// Calling the C functions from Rust is `unsafe` (raw pointers), as it is from C.
#![allow(unsafe_code)]

use std::mem::MaybeUninit;
use std::ptr::{null, null_mut};

use eft::*;

use crate::common;
use common::Memory;

/// The paper's specimen (Table 1): m, k, c.
const MASS: f64 = 7940.0;
const STIFFNESS: f64 = 11.8e6;
/// Standard gravity (m/s^2).
const G: f64 = 9.806_65;

fn default_params() -> EftSimParams {
    let mut p = MaybeUninit::uninit();
    // SAFETY: a valid pointer to writable memory for one struct.
    assert_eq!(unsafe { eft_sim_params_default(p.as_mut_ptr()) }, EFT_OK);
    // SAFETY: the call returned OK, so it wrote the struct.
    unsafe { p.assume_init() }
}

fn init(mem: &mut Memory, p: &EftSimParams) -> (EftStatus, *mut EftSim, EftError) {
    assert!(eft_sim_size() <= std::mem::size_of::<Memory>());
    let mut sim = null_mut();
    let mut error = EftError::default();
    // SAFETY: valid pointers; the memory is large and aligned.
    let status = unsafe {
        eft_sim_init(
            mem.ptr(),
            std::mem::size_of::<Memory>(),
            p,
            &mut sim,
            &mut error,
        )
    };
    (status, sim, error)
}

fn info(sim: *mut EftSim) -> EftSimInfo {
    let mut i = EftSimInfo::default();
    // SAFETY: an initialised simulation and a valid pointer.
    assert_eq!(unsafe { eft_sim_info(sim, &mut i) }, EFT_OK);
    i
}

/// Step `sim` `steps` times under the ground acceleration `ag(t)`; the last sample and the
/// status of every step that was not OK.
fn run(sim: *mut EftSim, steps: usize, ag: impl Fn(f64) -> f64) -> (EftSample, Vec<EftStatus>) {
    let i = info(sim);
    let n = i.ground_samples as usize;
    let mut s = EftSample::default();
    let mut other = Vec::new();
    for k in 0..steps {
        let ground: Vec<f64> = (0..n).map(|j| ag((k + j) as f64 * i.period)).collect();
        // SAFETY: an initialised simulation and valid pointers (`n` samples).
        let status = unsafe { eft_sim_step(sim, ground.as_ptr(), n as u32, &mut s) };
        if status != EFT_OK {
            other.push(status);
        }
    }
    (s, other)
}

/// A ground acceleration rising smoothly from 0 to `level` over the first second.
fn ramp(level: f64) -> impl Fn(f64) -> f64 {
    move |t| {
        if t < 1.0 {
            level * 0.5 * (1.0 - (std::f64::consts::PI * t).cos())
        } else {
            level
        }
    }
}

#[test]
fn a_constant_ground_acceleration_settles_to_the_static_equilibrium() {
    // Heavy structural damping (20 % of critical) so the transient dies within seconds;
    // the equilibrium does not depend on it: F = -m ag and k x = F, with no flow and no
    // velocity left for the correction (Ve = CF (f - F) = 0).
    let mut p = default_params();
    p.structure.damping = 2.0 * 0.2 * (STIFFNESS * MASS).sqrt();
    let mut mem = Memory::new();
    let (status, sim, _) = init(&mut mem, &p);
    assert_eq!(status, EFT_OK);
    let ag = 0.1 * G;
    let (s, other) = run(sim, 8 * 4096, ramp(ag));
    assert!(other.is_empty(), "{other:?}");
    let force = -MASS * ag;
    let x = force / STIFFNESS;
    assert!(
        (s.force - force).abs() <= 1e-9 * force.abs(),
        "{} {force}",
        s.force
    );
    assert!(
        (s.displacement - x).abs() <= 1e-9 * x.abs(),
        "{} {x}",
        s.displacement
    );
    assert!(
        s.velocity.abs() <= 1e-9 * (x.abs() * 38.5),
        "{}",
        s.velocity
    );
    assert!((s.force_cmd - force).abs() <= 1e-12 * force.abs());
    // The time advances by whole periods of 1/4096 s.
    let i = info(sim);
    assert_eq!(i.steps, 8 * 4096);
    assert_eq!(i.time, 8.0);
}

#[test]
fn a_command_beyond_the_force_capacity_trips_the_force_interlock() {
    // 5 g on 7940 kg asks for 389 kN; the actuator delivers at most A ps = 299.28 kN.
    let mut mem = Memory::new();
    let (status, sim, _) = init(&mut mem, &default_params());
    assert_eq!(status, EFT_OK);
    let (s, other) = run(sim, 4 * 4096, ramp(5.0 * G));
    assert!(!other.is_empty() && other.iter().all(|&st| st == EFT_TRIPPED));
    assert_eq!(s.tripped, 1);
    let mut trip = EftTrip::default();
    // SAFETY: an initialised simulation and a valid pointer.
    assert_eq!(unsafe { eft_sim_trip(sim, &mut trip) }, EFT_TRIPPED);
    let capacity = 0.0174 * 17.2e6;
    assert_eq!(trip.limit, EFT_LIMIT_FORCE);
    assert!((trip.threshold - capacity).abs() <= 1e-9 * capacity);
    assert!(trip.value.abs() > capacity && trip.time > 0.0 && trip.time < 1.0);
    // Shut down: the valve drive is zero once tripped (close at once, the default).
    assert_eq!(s.drive_volts, 0.0);
}

#[test]
fn before_a_trip_the_trip_call_reports_none() {
    let mut mem = Memory::new();
    let (_, sim, _) = init(&mut mem, &default_params());
    let mut trip = EftTrip {
        limit: 9,
        ..EftTrip::default()
    };
    // SAFETY: an initialised simulation and a valid pointer.
    assert_eq!(unsafe { eft_sim_trip(sim, &mut trip) }, EFT_OK);
    assert_eq!(trip, EftTrip::default());
}

#[test]
fn a_huge_command_without_interlocks_diverges_and_stays_stopped() {
    let mut p = default_params();
    let off = f64::INFINITY;
    p.limits = EftLimits {
        force: off,
        stroke: off,
        velocity: off,
        spool: off,
        pressure: off,
        velocity_assist: 0.0,
    };
    let mut mem = Memory::new();
    let (status, sim, _) = init(&mut mem, &p);
    assert_eq!(status, EFT_OK);
    // 1e7 m/s^2 on 7940 kg: a pressure m ag / A = 4.6e12 Pa, beyond a thousand times ps.
    let (_, other) = run(sim, 4096, |_| 1e7);
    assert!(!other.is_empty() && other.iter().all(|&st| st == EFT_ERR_DIVERGED));
    let mut error = EftError::default();
    // SAFETY: an initialised simulation and a valid pointer.
    assert_eq!(unsafe { eft_sim_error(sim, &mut error) }, EFT_OK);
    assert_eq!(error.status, EFT_ERR_DIVERGED);
    assert!(
        [
            EFT_FIELD_STATE_DISPLACEMENT,
            EFT_FIELD_STATE_VELOCITY,
            EFT_FIELD_STATE_PRESSURE
        ]
        .contains(&error.field)
    );
    assert!(error.time > 0.0);
    // Latched: the steps after the divergence did not advance the time.
    let steps = info(sim).steps;
    let _ = run(sim, 10, |_| 0.0);
    assert_eq!(info(sim).steps, steps);
}

#[test]
fn an_unstable_substep_is_refused_with_the_longest_stable_one() {
    let mut p = default_params();
    p.controller.clock.rate_hz = 16.0;
    p.controller.clock.substeps = 1;
    let mut mem = Memory::new();
    let (status, sim, error) = init(&mut mem, &p);
    assert_eq!(status, EFT_ERR_UNSTABLE);
    assert_eq!(error.field, EFT_FIELD_SUBSTEPS);
    assert!(
        error.value > 0.0 && error.value < 1.0 / 16.0,
        "{}",
        error.value
    );
    assert!(sim.is_null());
}

/// A change that makes parameters invalid.
type Spoil = fn(&mut EftSimParams);

#[test]
fn bad_parameters_name_their_field() {
    let cases: [(Spoil, EftStatus, u32); 8] = [
        (
            |p| p.structure.mass = 0.0,
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_MASS,
        ),
        (|p| p.command_mass = -1.0, EFT_ERR_BAD_PARAM, EFT_FIELD_MASS),
        (
            |p| p.actuator.supply_pressure = f64::NAN,
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_SUPPLY_PRESSURE,
        ),
        (
            |p| p.valve.stages = 4,
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_VALVE_STAGES,
        ),
        (
            |p| p.structure.story_law = 3,
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_STORY_LAW,
        ),
        (
            |p| p.controller.clock.delay_periods = 65,
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_DELAY,
        ),
        (
            |p| p.sensors.velocity.delay_periods = 2,
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_SENSOR,
        ),
        (
            |p| p.controller.velocity_source = EFT_VELOCITY_PRECORRECTED,
            EFT_ERR_UNSUPPORTED,
            EFT_FIELD_VELOCITY_SOURCE,
        ),
    ];
    for (k, (spoil, status, field)) in cases.iter().enumerate() {
        let mut p = default_params();
        spoil(&mut p);
        let mut mem = Memory::new();
        let (got, sim, error) = init(&mut mem, &p);
        assert_eq!(
            (got, error.status, error.field),
            (*status, *status, *field),
            "case {k}"
        );
        assert!(sim.is_null(), "case {k}");
    }
}

#[test]
fn too_few_or_non_finite_ground_samples_are_refused_without_stepping() {
    let mut mem = Memory::new();
    let (_, sim, _) = init(&mut mem, &default_params());
    let n = info(sim).ground_samples;
    // Digital, one period of delay: samples at t, t + T (window start) and t + 2 T (end).
    assert_eq!(n, 3);
    let mut s = EftSample::default();
    let mut error = EftError::default();
    let ground = [0.0, f64::NAN, 0.0];
    // SAFETY: an initialised simulation and valid pointers.
    unsafe {
        assert_eq!(
            eft_sim_step(sim, ground.as_ptr(), 2, &mut s),
            EFT_ERR_BAD_INPUT
        );
        assert_eq!(eft_sim_error(sim, &mut error), EFT_OK);
        assert_eq!((error.field, error.value), (EFT_FIELD_GROUND_COUNT, 2.0));
        assert_eq!(
            eft_sim_step(sim, ground.as_ptr(), 3, &mut s),
            EFT_ERR_BAD_INPUT
        );
        assert_eq!(eft_sim_error(sim, &mut error), EFT_OK);
        assert_eq!((error.field, error.index), (EFT_FIELD_RECORD, 1));
    }
    assert_eq!(info(sim).steps, 0);
}

#[test]
fn null_pointers_give_the_null_status() {
    let p = default_params();
    let mut mem = Memory::new();
    let mut sim = null_mut();
    let mut s = EftSample::default();
    let ground = [0.0; 3];
    // SAFETY: every pointer is valid or NULL, which the calls must refuse.
    unsafe {
        assert_eq!(eft_sim_params_default(null_mut()), EFT_ERR_NULL);
        let size = eft_sim_size();
        assert_eq!(
            eft_sim_init(null_mut(), size, &p, &mut sim, null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(
            eft_sim_init(mem.ptr(), size, null(), &mut sim, null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(
            eft_sim_step(null_mut(), ground.as_ptr(), 3, &mut s),
            EFT_ERR_NULL
        );
        let (_, sim, _) = init(&mut mem, &p);
        assert_eq!(eft_sim_step(sim, null(), 3, &mut s), EFT_ERR_NULL);
        assert_eq!(
            eft_sim_step(sim, ground.as_ptr(), 3, null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(eft_sim_info(sim, null_mut()), EFT_ERR_NULL);
        assert_eq!(eft_sim_trip(sim, null_mut()), EFT_ERR_NULL);
        assert_eq!(eft_sim_error(sim, null_mut()), EFT_ERR_NULL);
        let mut ag = 0.0;
        assert_eq!(eft_record_at(null(), 0.0, &mut ag), EFT_ERR_NULL);
    }
}

#[test]
fn the_record_interpolation_is_linear_and_refuses_a_bad_interval() {
    let samples = [0.0, 2.0, 4.0];
    let mut rec = EftRecord {
        samples: samples.as_ptr(),
        len: samples.len(),
        dt: 0.5,
    };
    let at = |rec: &EftRecord, t: f64| {
        let mut ag = f64::NAN;
        // SAFETY: a valid record of `len` samples and a valid output pointer.
        let status = unsafe { eft_record_at(rec, t, &mut ag) };
        (status, ag)
    };
    assert_eq!(at(&rec, 0.25), (EFT_OK, 1.0));
    assert_eq!(at(&rec, 0.75), (EFT_OK, 3.0));
    assert_eq!(at(&rec, -1.0), (EFT_OK, 0.0));
    // One interval past the last sample the record has ramped to zero.
    assert_eq!(at(&rec, 1.25), (EFT_OK, 2.0));
    rec.dt = 0.0;
    assert_eq!(at(&rec, 0.25).0, EFT_ERR_BAD_PARAM);
}
