//! The N-mass shear building: natural frequencies against the closed form, and the MDOF
//! assembly against the SDOF path.

use crate::common;

use eft_core::structure::uniform_building_frequency;
use eft_core::{
    Actuator, Config, ControllerParams, Correction, FlowLaw, GroundMotion, Integrator, Limits,
    Plant, Rayleigh, Record, SensorSet, Story, Structure, Valve,
};

#[test]
fn uniform_building_frequencies_match_the_closed_form() {
    let (m, k) = (7940.0, 11.8e6);
    fn check<const N: usize>(m: f64, k: f64) {
        let w = Structure::<N>::uniform(m, k, 0.0).natural_frequencies();
        for (i, wi) in w.iter().enumerate() {
            let exact = uniform_building_frequency(N, i + 1, m, k);
            assert!(
                (wi - exact).abs() <= 1e-10 * exact,
                "N={N} mode {}: {wi} vs {exact}",
                i + 1
            );
        }
    }
    check::<1>(m, k);
    check::<2>(m, k);
    check::<5>(m, k);
    check::<20>(m, k);
    check::<50>(m, k);
}

#[test]
fn rayleigh_coefficients_give_the_target_damping_at_both_modes() {
    let (w1, w2, zeta) = (10.0, 60.0, 0.03);
    let r = Rayleigh::from_modes(zeta, w1, w2);
    for w in [w1, w2] {
        // zeta(w) = a0 / (2 w) + a1 w / 2
        let z = r.mass_coeff / (2.0 * w) + r.stiffness_coeff * w / 2.0;
        assert!((z - zeta).abs() < 1e-15);
    }
}

fn sdof_config() -> Config<1> {
    let mut c = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    c.controllers[0].prediction = eft_core::Prediction::Model;
    c.controllers[0].feedforward = true;
    c
}

/// A two-mass building whose second story has no stiffness or damping: mass 0 must move
/// exactly like the SDOF specimen, to the last bit.
fn decoupled_config(integrator: Integrator) -> Config<2> {
    let one = sdof_config();
    let actuator = Actuator::paper();
    let valve = one.plant.valves[0];
    let mut structure = Structure::<2>::uniform(7940.0, 11.8e6, 12.2e3);
    structure.mass[1] = 3000.0;
    structure.stories[1] = Story::linear(0.0, 0.0);
    Config {
        plant: Plant {
            structure,
            actuators: [actuator; 2],
            valves: [valve; 2],
        },
        controllers: [
            one.controllers[0],
            ControllerParams::matched(&actuator, &valve, Correction::Linear),
        ],
        sensors: [SensorSet::IDEAL; 2],
        // The free top mass drifts on its oil column: no interlock on it.
        limits: [Limits::physical(&actuator, &valve), Limits::NONE],
        clock: one.clock,
        integrator,
        seed: one.seed,
        shutdown: one.shutdown,
    }
}

#[test]
fn two_masses_decoupled_reproduce_the_sdof_bit_for_bit() {
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let steps = 8 * 4096;
    for integrator in [Integrator::Rk4, Integrator::Propagator] {
        let mut one = sdof_config();
        one.integrator = integrator;
        let s1 = common::run(&one, GroundMotion::new(record, [7940.0]).unwrap(), steps);
        let two = decoupled_config(integrator);
        let s2 = common::run(
            &two,
            GroundMotion::new(record, [7940.0, 3000.0]).unwrap(),
            steps,
        );
        for (a, b) in s1.iter().zip(&s2) {
            assert_eq!(
                a.x[0].to_bits(),
                b.x[0].to_bits(),
                "{integrator:?} x at t={}",
                a.time
            );
            assert_eq!(
                a.force[0].to_bits(),
                b.force[0].to_bits(),
                "{integrator:?} F at t={}",
                a.time
            );
            assert_eq!(a.drive_volts[0].to_bits(), b.drive_volts[0].to_bits());
        }
        // The second mass really moved (so the test is not trivially zero).
        assert!(s2.iter().any(|s| s.x[1].abs() > 1e-3));
    }
}

#[test]
fn mdof_effective_force_testing_reproduces_the_base_excited_response() {
    // Three stories, analog linear correction and feedforward: the actuators' forces
    // -m_i ag(t) must make the building move as if its base were shaken.
    const N: usize = 3;
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let actuator = Actuator::paper();
    let valve = Valve::gpm90(FlowLaw::Linear);
    let mut structure = Structure::<N>::uniform(4000.0, 20e6, 0.0);
    let w = structure.natural_frequencies();
    structure.rayleigh = Rayleigh::from_modes(0.02, w[0], w[2]);
    let mut ctrl = ControllerParams::matched(&actuator, &valve, Correction::Linear);
    ctrl.feedforward = true;
    let cfg = Config {
        plant: Plant {
            structure,
            actuators: [actuator; N],
            valves: [valve; N],
        },
        controllers: [ctrl; N],
        sensors: [SensorSet::IDEAL; N],
        limits: [Limits::NONE; N],
        clock: eft_core::Clock {
            timing: eft_core::Timing::Analog,
            rate: 4096.0,
            substeps: 2,
            delay: 0,
            force_loop_multiple: 1,
        },
        integrator: Integrator::Auto,
        seed: 0,
        shutdown: eft_core::Shutdown::Close,
    };
    let steps = 12 * 4096;
    let samples = common::run(
        &cfg,
        GroundMotion::new(record, structure.mass).unwrap(),
        steps,
    );
    let (mut x, mut v, mut acc) = (
        vec![[0.0; N]; steps],
        vec![[0.0; N]; steps],
        vec![[0.0; N]; steps],
    );
    eft_core::offline::expected_response(
        &structure,
        &record,
        1.0 / 4096.0,
        2,
        &mut x,
        &mut v,
        &mut acc,
    )
    .unwrap();
    for i in 0..N {
        let got: Vec<f64> = samples.iter().map(|s| s.x[i]).collect();
        let want: Vec<f64> = x.iter().map(|x| x[i]).collect();
        let err = common::normalised_error(&got, &want);
        assert!(err < 0.5, "floor {i}: normalised displacement error {err}%");
    }
}
