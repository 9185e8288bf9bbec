//! The plant alone under held volts (`HeldPlant`), closed outside through the controller
//! alone (`Config::controller`) and a delay line, as an FMI master couples a plant FMU to a
//! controller FMU, is the simulation's own loop: every sample equal to the last bit, with
//! noisy sensors, the look-ahead, mixed timing, RK4 and an interlock trip.

use crate::common;

use eft_core::sensors::DelayLine;
use eft_core::{
    Command, Config, ControllerInput, Correction, FlowLaw, GroundMotion, HeldPlant, Integrator,
    Limits, Prediction, Record, SensorParams, Shutdown, Simulation, Timing, Valve,
};

/// Run `cfg` both ways over `steps` periods of El Centro and compare every sample.
fn closed_outside_equals_the_simulation(cfg: &Config<1>, steps: usize) -> bool {
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let command = GroundMotion::new(record, [7940.0]).unwrap();
    let mut sim = Simulation::new(cfg, command).unwrap();
    let mut plant = HeldPlant::new(cfg).unwrap();
    let mut ctrl = cfg.controller(0).unwrap();
    let (s1, s2) = ctrl.window();
    let mut line = DelayLine::new(cfg.clock.delay);
    let reference_held = cfg.clock.timing == Timing::Mixed || cfg.clock.force_loop_multiple > 1;
    let mut tripped = false;
    for k in 0..steps {
        let expected = sim.step().unwrap();
        let t = plant.time();
        assert_eq!(t, expected.time);
        let r = plant.readings();
        let cmd = command.sample(t);
        let window = if ctrl.uses_look_ahead() {
            [
                command.sample(t + s1).force[0],
                command.sample(t + s2).force[0],
            ]
        } else {
            [cmd.force[0]; 2]
        };
        let inp = ControllerInput {
            force_cmd: cmd.force[0],
            force_cmd_rate: cmd.force_rate[0],
            force: r.force[0],
            displacement: r.displacement[0],
            velocity: r.velocity[0],
            acceleration: r.acceleration[0],
            window_force_cmd: window,
            ..ControllerInput::default()
        };
        let volts = if reference_held {
            let (vc, vvfc) = ctrl.reference(&inp);
            line.push(vc + vvfc)
        } else {
            line.push(ctrl.update(&inp).drive_volts)
        };
        let got = plant.step(&[volts]).unwrap();
        let same = got.x == expected.x
            && got.v == expected.v
            && got.a == expected.a
            && got.pressure == expected.pressure
            && got.force == expected.force
            && got.drive_volts == expected.drive_volts
            && got.spool == expected.spool
            && got.flow == expected.flow
            && got.tripped == expected.tripped;
        assert!(same, "sample {k} differs:\n{got:?}\n{expected:?}");
        tripped |= got.tripped;
    }
    assert_eq!(plant.trip(), sim.trip());
    assert_eq!(plant.state(), sim.state());
    tripped
}

#[test]
fn the_default_digital_loop_closed_outside_is_the_simulation() {
    let cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    assert!(!closed_outside_equals_the_simulation(&cfg, 8 * 4096));
}

#[test]
fn the_look_ahead_and_noisy_delayed_sensors_closed_outside_are_the_simulation() {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.controllers[0].prediction = Prediction::Model;
    cfg.controllers[0].feedforward = true;
    cfg.clock.delay = 2;
    let noisy = SensorParams {
        gain: 1.01,
        noise_std: 1e-4,
        bits: 16,
        range: 1.0,
        delay: 1,
    };
    cfg.sensors[0].velocity = noisy;
    cfg.sensors[0].force = SensorParams {
        range: 4e5,
        noise_std: 20.0,
        ..noisy
    };
    assert!(!closed_outside_equals_the_simulation(&cfg, 8 * 4096));
}

#[test]
fn mixed_timing_and_an_inner_force_loop_closed_outside_are_the_simulation() {
    let mut mixed = Config::paper(Valve::gpm30(FlowLaw::Nonlinear), Correction::Nonlinear);
    mixed.clock.timing = Timing::Mixed;
    mixed.integrator = Integrator::Rk4;
    // The 30 gpm nonlinear valve trips on El Centro (docs/model.md): the ramp-down under
    // mixed timing is compared too.
    assert!(closed_outside_equals_the_simulation(&mixed, 6 * 4096));
    let mut inner = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    inner.clock.force_loop_multiple = 4;
    inner.controllers[0].feedforward = true;
    assert!(!closed_outside_equals_the_simulation(&inner, 4 * 4096));
}

#[test]
fn a_trip_and_its_ramp_closed_outside_are_the_simulation() {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.limits = [Limits {
        force: 15e3,
        ..Limits::NONE
    }];
    cfg.shutdown = Shutdown::Ramp { seconds: 0.05 };
    assert!(closed_outside_equals_the_simulation(&cfg, 6 * 4096));
}

#[test]
fn analog_timing_has_no_held_plant() {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.clock.timing = Timing::Analog;
    let e = HeldPlant::new(&cfg).unwrap_err();
    assert!(e.to_string().contains("digital or mixed timing"), "{e}");
}
