//! The controller alone through its C functions: the defaults are the lab's default
//! configuration, the volts are `eft_core::Controller`'s bit for bit, and bad parameters,
//! inputs, memory and null pointers give their status codes.

// Calling the C functions from Rust is `unsafe` (raw pointers), as it is from C.
#![allow(unsafe_code)]

use std::ffi::CStr;
use std::mem::MaybeUninit;
use std::ptr::{null, null_mut};

use eft::*;
use eft_core::{ControllerInput, Field};
use eft_lab::config::{LabConfig, PredictionChoice};
use eft_lab::setup::Setup;

use crate::common;
use common::Memory;

fn default_params() -> EftControllerParams {
    let mut p = MaybeUninit::uninit();
    // SAFETY: a valid pointer to writable memory for one struct.
    assert_eq!(
        unsafe { eft_controller_params_default(p.as_mut_ptr()) },
        EFT_OK
    );
    // SAFETY: the call returned OK, so it wrote the struct.
    unsafe { p.assume_init() }
}

/// Build a controller of `p` in `mem`: its status and error.
fn init(mem: &mut Memory, p: &EftControllerParams) -> (EftStatus, *mut EftController, EftError) {
    let mut ctrl = null_mut();
    let mut error = EftError::default();
    // SAFETY: valid pointers; the memory is large and aligned.
    let status = unsafe {
        eft_controller_init(
            mem.ptr(),
            std::mem::size_of::<Memory>(),
            p,
            &mut ctrl,
            &mut error,
        )
    };
    (status, ctrl, error)
}

/// The lab's controller of actuator 0 for `config`, as the simulation builds it.
fn lab_controller(config: &LabConfig) -> eft_core::Controller {
    let setup = Setup::<1>::without_record(config).expect("the config builds");
    setup.config.controller(0).expect("controller 0")
}

#[test]
fn the_default_is_the_lab_default_configurations_controller() {
    let c = default_params();
    let lab = lab_controller(&LabConfig::default());
    let l = lab.params();
    let clock = Setup::<1>::without_record(&LabConfig::default())
        .unwrap()
        .config
        .clock;
    assert_eq!(c.cf, l.cf);
    assert_eq!(c.correction, EFT_CORRECTION_LINEAR);
    assert_eq!(l.correction, eft_core::Correction::Linear);
    assert_eq!(c.velocity_source, EFT_VELOCITY_MEASURED);
    assert_eq!(c.prediction, EFT_PREDICTION_NONE);
    assert_eq!(l.prediction, eft_core::Prediction::None);
    assert_eq!(c.feedforward, u32::from(l.feedforward));
    for (ours, theirs) in [
        (c.correction_gain, l.correction_gain),
        (c.area, l.area),
        (c.compressibility, l.compressibility),
        (c.flow_gain, l.flow_gain),
        (c.q_max, l.q_max),
        (c.kc, l.kc),
        (c.supply_pressure, l.supply_pressure),
        (c.min_root, l.min_root),
        (c.model_mass, l.model.mass),
        (c.model_stiffness, l.model.stiffness),
        (c.model_damping, l.model.damping),
        (c.clock.rate_hz, clock.rate),
    ] {
        assert_eq!(ours, theirs);
    }
    assert_eq!(c.clock.timing, EFT_TIMING_DIGITAL);
    assert_eq!(c.clock.delay_periods as usize, clock.delay);
    assert_eq!(c.clock.substeps as usize, clock.substeps);
    assert_eq!(
        c.clock.force_loop_multiple as usize,
        clock.force_loop_multiple
    );
    // Table 2 of the paper, independently of either code: A = 0.0174 m^2, 90 gpm at
    // 1000 psi scaled to 17.2 MPa, CF = 0.028 V/kN.
    assert_eq!(c.area, 0.0174);
    let q_max = 90.0 * 3.785_411_784e-3 / 60.0 * (17.2e6_f64 / (1000.0 * 6_894.757_293_168)).sqrt();
    assert!((c.q_max - q_max).abs() <= 1e-15 * q_max);
    assert_eq!(c.cf, 2.8e-5);
    assert_eq!(c.model_mass, 7940.0);
}

/// A deterministic input sequence: a 2 Hz command with measurements lagging it, plus a
/// fixed pseudo-random perturbation (a linear congruential generator), so every term of the
/// controller is exercised with values that do not repeat.
fn inputs(n: usize) -> Vec<EftControllerInput> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut noise = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..n)
        .map(|k| {
            let t = k as f64 / 4096.0;
            let w = 2.0 * std::f64::consts::PI * 2.0;
            let f = 2.0e4 * (w * t).sin();
            EftControllerInput {
                force_cmd: f,
                force_cmd_rate: 2.0e4 * w * (w * t).cos(),
                expected_velocity: 0.01 * (w * t).cos(),
                expected_acceleration: -0.01 * w * (w * t).sin(),
                force: 0.9 * f + 500.0 * noise(),
                displacement: -1e-3 * (w * t).sin() + 1e-5 * noise(),
                velocity: -1e-3 * w * (w * t).cos() + 1e-4 * noise(),
                acceleration: 1e-3 * w * w * (w * t).sin() + 1e-2 * noise(),
                window_force_cmd: [
                    2.0e4 * (w * (t + 1.0 / 4096.0)).sin(),
                    2.0e4 * (w * (t + 2.0 / 4096.0)).sin(),
                ],
                window_expected_velocity: 0.01 * (w * (t + 1.5 / 4096.0)).cos(),
            }
        })
        .collect()
}

/// The C controller of `c` against the lab's controller of `lab` over 500 samples, bit for
/// bit, then again after a reset.
fn assert_same_volts(c: &EftControllerParams, lab: &LabConfig) {
    let mut mem = Memory::new();
    let (status, ctrl, _) = init(&mut mem, c);
    assert_eq!(status, EFT_OK);
    let mut rust = lab_controller(lab);
    let seq = inputs(500);
    for round in 0..2 {
        for (k, i) in seq.iter().enumerate() {
            let mut out = EftControllerOutput::default();
            // SAFETY: an initialised controller and valid pointers.
            assert_eq!(unsafe { eft_controller_update(ctrl, i, &mut out) }, EFT_OK);
            let o = rust.update(&ControllerInput::from(i));
            for (ours, theirs) in [
                (out.command_volts, o.command_volts),
                (out.correction_volts, o.correction_volts),
                (out.feedback_volts, o.feedback_volts),
                (out.drive_volts, o.drive_volts),
            ] {
                assert_eq!(ours.to_bits(), theirs.to_bits(), "round {round} sample {k}");
            }
        }
        // SAFETY: an initialised controller.
        assert_eq!(unsafe { eft_controller_reset(ctrl) }, EFT_OK);
        rust.reset();
    }
}

#[test]
fn the_default_controllers_volts_are_the_cores_bit_for_bit() {
    assert_same_volts(&default_params(), &LabConfig::default());
}

#[test]
fn every_prediction_with_feedforward_gives_the_cores_volts_bit_for_bit() {
    for (code, choice) in [
        (EFT_PREDICTION_FIRST, PredictionChoice::First),
        (EFT_PREDICTION_SECOND, PredictionChoice::Second),
        (EFT_PREDICTION_MODEL, PredictionChoice::Model),
        (EFT_PREDICTION_POLYNOMIAL, PredictionChoice::Polynomial),
        (EFT_PREDICTION_ADAPTIVE, PredictionChoice::Adaptive),
    ] {
        let mut c = default_params();
        c.prediction = code;
        c.feedforward = 1;
        c.correction = EFT_CORRECTION_NONLINEAR;
        let mut lab = LabConfig::default();
        lab.controller.prediction = choice;
        lab.controller.feedforward = true;
        lab.controller.correction = eft_core::Correction::Nonlinear;
        assert_same_volts(&c, &lab);
    }
}

#[test]
fn the_window_is_one_to_two_periods_with_one_period_of_delay() {
    let mut mem = Memory::new();
    let (status, ctrl, _) = init(&mut mem, &default_params());
    assert_eq!(status, EFT_OK);
    let mut info = EftControllerInfo::default();
    // SAFETY: an initialised controller and a valid pointer.
    assert_eq!(unsafe { eft_controller_info(ctrl, &mut info) }, EFT_OK);
    // Digital, delay d = 1 at 4096 Hz: the output acts over [d T, (d + 1) T].
    assert_eq!(info.window_s1, 1.0 / 4096.0);
    assert_eq!(info.window_s2, 2.0 / 4096.0);
    assert_eq!(info.uses_look_ahead, 0);
    // a = (A / C12) Kv Kc CF from Table 2's values.
    let kc = 1.05 * 2.0 * (20.0 / 200.0) / (1.0 + 2.0 * (20.0 / 200.0) / 0.1);
    let c = default_params();
    let a = 0.0174 / 1.93e-12 * c.q_max * kc * 2.8e-5;
    assert!(
        (info.loop_pole - a).abs() <= 1e-12 * a,
        "{} {a}",
        info.loop_pole
    );
}

/// A change that makes parameters invalid.
type Spoil = fn(&mut EftControllerParams);

#[test]
fn bad_parameters_name_their_field() {
    let cases: [(Spoil, u32, f64); 7] = [
        (|p| p.cf = -1.0, EFT_FIELD_CALIBRATION, -1.0),
        (|p| p.area = f64::NAN, EFT_FIELD_AREA, f64::NAN),
        (|p| p.min_root = 2.0, EFT_FIELD_CORRECTION, 2.0),
        (|p| p.clock.timing = 9, EFT_FIELD_TIMING, 9.0),
        (|p| p.prediction = 6, EFT_FIELD_PREDICTION, 6.0),
        (|p| p.feedforward = 2, EFT_FIELD_FEEDFORWARD, 2.0),
        (
            |p| p.clock.force_loop_multiple = 0,
            EFT_FIELD_FORCE_LOOP,
            0.0,
        ),
    ];
    for (k, (spoil, field, value)) in cases.iter().enumerate() {
        let mut p = default_params();
        spoil(&mut p);
        let mut mem = Memory::new();
        let (status, ctrl, error) = init(&mut mem, &p);
        assert_eq!(status, EFT_ERR_BAD_PARAM, "case {k}");
        assert_eq!(error.status, EFT_ERR_BAD_PARAM, "case {k}");
        assert_eq!(error.field, *field, "case {k}");
        assert!(
            error.value == *value || (error.value.is_nan() && value.is_nan()),
            "case {k}: {}",
            error.value
        );
        assert!(ctrl.is_null(), "case {k}: no controller on error");
    }
}

#[test]
fn null_pointers_give_the_null_status() {
    let p = default_params();
    let mut mem = Memory::new();
    let mut ctrl = null_mut();
    let mut out = EftControllerOutput::default();
    let input = EftControllerInput::default();
    // SAFETY: every pointer is valid or NULL, which the calls must refuse.
    unsafe {
        assert_eq!(eft_controller_params_default(null_mut()), EFT_ERR_NULL);
        let size = eft_controller_size();
        assert_eq!(
            eft_controller_init(null_mut(), size, &p, &mut ctrl, null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(
            eft_controller_init(mem.ptr(), size, null(), &mut ctrl, null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(
            eft_controller_init(mem.ptr(), size, &p, null_mut(), null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(
            eft_controller_update(null_mut(), &input, &mut out),
            EFT_ERR_NULL
        );
        assert_eq!(eft_controller_reset(null_mut()), EFT_ERR_NULL);
        let (status, ctrl, _) = init(&mut mem, &p);
        assert_eq!(status, EFT_OK);
        assert_eq!(eft_controller_update(ctrl, null(), &mut out), EFT_ERR_NULL);
        assert_eq!(
            eft_controller_update(ctrl, &input, null_mut()),
            EFT_ERR_NULL
        );
        assert_eq!(eft_controller_info(ctrl, null_mut()), EFT_ERR_NULL);
        let mut x = 0.0;
        assert_eq!(
            eft_controller_reference(ctrl, &input, null_mut(), &mut x),
            EFT_ERR_NULL
        );
        assert_eq!(
            eft_controller_force_loop(ctrl, 0.0, 0.0, null_mut()),
            EFT_ERR_NULL
        );
    }
}

#[test]
fn small_or_misaligned_memory_is_refused_with_what_it_needs() {
    let p = default_params();
    let mut mem = Memory::new();
    let mut ctrl = null_mut();
    let mut error = EftError::default();
    let (size, align) = (eft_controller_size(), eft_controller_align());
    assert!(align > 1, "the controller holds doubles");
    // SAFETY: valid pointers; the calls must refuse the sizes and offsets given.
    unsafe {
        let status = eft_controller_init(mem.ptr(), size - 1, &p, &mut ctrl, &mut error);
        assert_eq!((status, error.value), (EFT_ERR_MEMORY, size as f64));
        let odd = mem.ptr().cast::<u8>().add(1).cast();
        let status = eft_controller_init(odd, size, &p, &mut ctrl, &mut error);
        assert_eq!((status, error.value), (EFT_ERR_MEMORY, align as f64));
    }
    assert!(ctrl.is_null());
}

#[test]
fn a_non_finite_input_is_refused_and_writes_nothing() {
    let mut mem = Memory::new();
    let (_, ctrl, _) = init(&mut mem, &default_params());
    let sentinel = EftControllerOutput {
        command_volts: 7.0,
        ..EftControllerOutput::default()
    };
    let mut out = sentinel;
    let mut input = inputs(1)[0];
    input.velocity = f64::NAN;
    // SAFETY: an initialised controller and valid pointers.
    assert_eq!(
        unsafe { eft_controller_update(ctrl, &input, &mut out) },
        EFT_ERR_BAD_INPUT
    );
    assert_eq!(out, sentinel);
    // SAFETY: as above.
    assert_eq!(
        unsafe { eft_controller_force_loop(ctrl, f64::INFINITY, 0.0, &mut out.drive_volts) },
        EFT_ERR_BAD_INPUT
    );
}

/// The input's field `index` (the order of `EFT_FIELD_CONTROLLER_INPUT`).
fn field_mut(i: &mut EftControllerInput, index: usize) -> &mut f64 {
    match index {
        0 => &mut i.force_cmd,
        1 => &mut i.force_cmd_rate,
        2 => &mut i.expected_velocity,
        3 => &mut i.expected_acceleration,
        4 => &mut i.force,
        5 => &mut i.displacement,
        6 => &mut i.velocity,
        7 => &mut i.acceleration,
        8 => &mut i.window_force_cmd[0],
        9 => &mut i.window_force_cmd[1],
        10 => &mut i.window_expected_velocity,
        _ => unreachable!("eleven fields"),
    }
}

/// The check is one test of the inputs' sum: every field, NaN and either infinity, must
/// still be found (and its index named), and finite values whose sum overflows must not be
/// refused.
#[test]
fn every_non_finite_field_is_refused_and_an_overflowing_sum_is_not() {
    let mut mem = Memory::new();
    let (_, ctrl, _) = init(&mut mem, &default_params());
    let good = inputs(1)[0];
    assert_eq!(good.first_non_finite(), None);
    for index in 0..11 {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut input = good;
            *field_mut(&mut input, index) = bad;
            assert_eq!(
                input.first_non_finite(),
                Some(index),
                "field {index} = {bad}"
            );
            let sentinel = EftControllerOutput {
                drive_volts: 7.0,
                ..EftControllerOutput::default()
            };
            let (mut out, mut vc, mut vvfc) = (sentinel, 7.0, 7.0);
            // SAFETY: an initialised controller and valid pointers.
            unsafe {
                assert_eq!(
                    eft_controller_update(ctrl, &input, &mut out),
                    EFT_ERR_BAD_INPUT
                );
                assert_eq!(
                    eft_controller_reference(ctrl, &input, &mut vc, &mut vvfc),
                    EFT_ERR_BAD_INPUT
                );
            }
            assert_eq!(
                (out, vc, vvfc),
                (sentinel, 7.0, 7.0),
                "field {index} = {bad}"
            );
        }
    }
    // All eleven at the largest double: the sum overflows, the values are finite.
    let mut huge = good;
    for index in 0..11 {
        *field_mut(&mut huge, index) = if index % 2 == 0 { f64::MAX } else { -f64::MAX };
    }
    let mut same_sign = huge;
    for index in 0..11 {
        *field_mut(&mut same_sign, index) = f64::MAX;
    }
    for input in [huge, same_sign] {
        assert_eq!(input.first_non_finite(), None);
        let mut out = EftControllerOutput::default();
        // SAFETY: as above.
        assert_eq!(
            unsafe { eft_controller_update(ctrl, &input, &mut out) },
            EFT_OK
        );
    }
}

#[test]
fn mixed_timing_reference_and_force_loop_add_up_to_update() {
    let mut mem = Memory::new();
    let (_, ctrl, _) = init(&mut mem, &default_params());
    let mut mem2 = Memory::new();
    let (_, twin, _) = init(&mut mem2, &default_params());
    for i in inputs(50) {
        let (mut vc, mut vvfc, mut drive) = (0.0, 0.0, 0.0);
        let mut out = EftControllerOutput::default();
        // SAFETY: initialised controllers and valid pointers.
        unsafe {
            assert_eq!(
                eft_controller_reference(ctrl, &i, &mut vc, &mut vvfc),
                EFT_OK
            );
            assert_eq!(
                eft_controller_force_loop(ctrl, vc + vvfc, i.force, &mut drive),
                EFT_OK
            );
            assert_eq!(eft_controller_update(twin, &i, &mut out), EFT_OK);
        }
        // Ve = Vc + Vvfc - CF F (Fig. 9), with CF = 0.028 V/kN.
        let expected = vc + vvfc - 2.8e-5 * i.force;
        assert_eq!(drive, expected);
        assert_eq!((vc, vvfc), (out.command_volts, out.correction_volts));
    }
}

#[test]
fn field_and_status_names_are_the_cores_and_never_null() {
    let core_fields = [
        (EFT_FIELD_MASS, Field::Mass),
        (EFT_FIELD_STORY_STIFFNESS, Field::StoryStiffness),
        (EFT_FIELD_STORY_DAMPING, Field::StoryDamping),
        (EFT_FIELD_RAYLEIGH, Field::Rayleigh),
        (EFT_FIELD_HYSTERESIS, Field::Hysteresis),
        (EFT_FIELD_AREA, Field::Area),
        (EFT_FIELD_COMPRESSIBILITY, Field::Compressibility),
        (EFT_FIELD_LEAKAGE, Field::Leakage),
        (EFT_FIELD_SUPPLY_PRESSURE, Field::SupplyPressure),
        (EFT_FIELD_BULK_MODULUS, Field::BulkModulus),
        (EFT_FIELD_RELIEF_PRESSURE, Field::ReliefPressure),
        (EFT_FIELD_SHUTDOWN, Field::Shutdown),
        (EFT_FIELD_VALVE_DRIVE, Field::ValveDrive),
        (EFT_FIELD_VALVE_FLOW, Field::ValveFlow),
        (
            EFT_FIELD_VALVE_PRESSURE_COEFF,
            Field::ValvePressureCoefficient,
        ),
        (EFT_FIELD_CALIBRATION, Field::Calibration),
        (EFT_FIELD_CORRECTION, Field::Correction),
        (EFT_FIELD_RATE, Field::Rate),
        (EFT_FIELD_SUBSTEPS, Field::Substeps),
        (EFT_FIELD_DELAY, Field::Delay),
        (EFT_FIELD_FORCE_LOOP, Field::ForceLoop),
        (EFT_FIELD_SENSOR, Field::Sensor),
        (EFT_FIELD_INTERLOCK, Field::Interlock),
        (EFT_FIELD_RECORD, Field::Record),
        (EFT_FIELD_BUFFER, Field::Buffer),
    ];
    let name = |code| {
        // SAFETY: the call returns a static NUL-terminated string, never NULL.
        unsafe { CStr::from_ptr(eft_field_name(code)) }
            .to_str()
            .unwrap()
            .to_owned()
    };
    for (code, field) in core_fields {
        assert_eq!(name(code), field.name());
    }
    assert_eq!(name(9999), "unknown field");
    // SAFETY: as above.
    let status = |s| {
        unsafe { CStr::from_ptr(eft_status_name(s)) }
            .to_str()
            .unwrap()
            .to_owned()
    };
    assert_eq!(status(EFT_OK), "ok");
    assert_eq!(status(12345), "unknown status");
    assert_eq!(eft_abi_version(), EFT_ABI_VERSION);
}
