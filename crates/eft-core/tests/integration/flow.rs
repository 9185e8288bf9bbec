//! The nonlinear flow law (eq. 13) against the linear one (eq. 14), saturation, and
//! finiteness for every input.

use crate::common;

use eft_core::hydraulics::{Hydraulics, signed_root};
use eft_core::{
    Actuator, Config, Correction, FlowLaw, Integrator, Limits, SineForce, Timing, Valve,
};
use proptest::prelude::*;

const PS: f64 = 17.2e6;

/// The paper's actuator at supply pressure `ps` driven by `valve`: the hydraulics the
/// simulation steps.
fn hydraulics(valve: Valve, ps: f64) -> Hydraulics<1> {
    let act = Actuator {
        supply_pressure: ps,
        ..Actuator::paper()
    };
    Hydraulics::new(&[act], &[valve])
}

#[test]
fn nonlinear_flow_tends_to_linear_flow_as_pressure_vanishes() {
    let lin = hydraulics(Valve::gpm90(FlowLaw::Linear), PS);
    let nl = hydraulics(Valve::gpm90(FlowLaw::Nonlinear), PS);
    for alpha in [-0.9, -0.3, 0.05, 0.5, 1.0] {
        for ratio in [1e-3, 1e-5, 1e-8] {
            for p in [ratio * PS, -ratio * PS] {
                let (ql, qn) = (lin.flow(0, alpha, p), nl.flow(0, alpha, p));
                // sqrt(1 - x) = 1 - x/2 + O(x^2): the relative gap is at most p/ps.
                assert!(
                    ((qn - ql) / ql).abs() <= ratio,
                    "alpha {alpha}, p/ps {ratio}: {qn} vs {ql}"
                );
            }
        }
    }
}

#[test]
fn nonlinear_flow_follows_equation_13_and_saturates() {
    let valve = Valve::gpm90(FlowLaw::Nonlinear);
    let nl = hydraulics(valve, PS);
    assert_eq!(nl.opening(0, 1e9), 1.0);
    assert_eq!(nl.opening(0, -1e9), -1.0);
    // Eq. 13 away from the regularised band: q = q_max alpha sqrt(1 - sgn(alpha) p/ps).
    let q = nl.flow(0, 0.6, 0.5 * PS);
    assert!((q - valve.q_max * 0.6 * 0.5f64.sqrt()).abs() < 1e-15);
    let q = nl.flow(0, -0.6, 0.5 * PS);
    assert!((q - valve.q_max * -0.6 * 1.5f64.sqrt()).abs() < 1e-15);
    // Flow through zero at the supply pressure and reversing beyond it.
    assert_eq!(nl.flow(0, 0.7, PS), 0.0);
    assert!(nl.flow(0, 0.7, 1.5 * PS) < 0.0);
    assert!(nl.flow(0, -0.7, -1.5 * PS) > 0.0);
    // Continuous across the regularised band edges.
    let eps = eft_core::hydraulics::FLOW_ROOT_REGULARISATION;
    for d in [eps, -eps] {
        assert!((signed_root(d * (1.0 + 1e-12)) - signed_root(d * (1.0 - 1e-12))).abs() < 1e-9);
    }
}

#[test]
fn pressure_rate_follows_equation_16() {
    // C12 p' = q - G p - A v, with the flow of eq. 14 or 13 written out by hand here.
    let act = Actuator {
        leakage: 3e-12,
        ..Actuator::paper()
    };
    let (ve, p, v) = (2.5, 0.3 * PS, 0.07);
    for law in [FlowLaw::Linear, FlowLaw::Nonlinear] {
        let mut valve = Valve::gpm30(law);
        valve.pressure_coeff = 1e-13;
        let alpha = 0.5 * ve; // the paper's two-stage chain: Kc = 20 * 5 / 200 = 0.5 /V
        let q = match law {
            FlowLaw::Linear => valve.q_max * alpha - valve.pressure_coeff * p,
            FlowLaw::Nonlinear => valve.q_max * 1.0 * (1.0 - p / PS).sqrt(),
        };
        let expected = (q - act.leakage * p - act.area * v) / act.compressibility;
        let got = Hydraulics::new(&[act], &[valve]).pressure_rate(0, ve, p, v);
        assert!(
            ((got - expected) / expected).abs() < 1e-13,
            "{law:?}: {got} vs {expected}"
        );
    }
}

#[test]
fn linear_and_nonlinear_valves_agree_for_small_forces() {
    // A 500 N sine keeps p / ps below 2e-3: the two laws must give the same force history.
    let run = |law: FlowLaw| {
        let mut cfg = Config::paper(Valve::gpm90(law), Correction::Linear);
        cfg.clock.timing = Timing::Analog;
        cfg.integrator = Integrator::Rk4;
        let cmd = SineForce {
            amplitude: [500.0],
            omega: 2.0 * std::f64::consts::PI * 3.0,
        };
        common::run(&cfg, cmd, 4096)
    };
    let (lin, nl) = (run(FlowLaw::Linear), run(FlowLaw::Nonlinear));
    let fl: Vec<f64> = lin.iter().map(|s| s.force[0]).collect();
    let fnl: Vec<f64> = nl.iter().map(|s| s.force[0]).collect();
    let err = common::normalised_error(&fnl, &fl);
    assert!(err < 0.2, "normalised gap {err}%");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn flow_is_finite_for_any_finite_input(alpha in -1e12f64..1e12, p in -1e15f64..1e15, ps in 1e3f64..1e9) {
        for law in [FlowLaw::Linear, FlowLaw::Nonlinear] {
            let v = hydraulics(Valve::gpm30(law), ps);
            let a = v.opening(0, alpha);
            prop_assert!(a.is_finite());
            if law == FlowLaw::Nonlinear {
                prop_assert!(a.abs() <= 1.0);
            }
            prop_assert!(v.flow(0, a, p).is_finite());
            prop_assert!(v.pressure_rate(0, alpha, p, p * 1e-9).is_finite());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random configurations within the documented ranges and brutal commands: every sample
    /// is finite, or the run stops with an error; never a NaN in an output.
    #[test]
    fn random_closed_loops_never_produce_nan(
        law in prop::sample::select(vec![FlowLaw::Linear, FlowLaw::Nonlinear]),
        corr in prop::sample::select(vec![Correction::None, Correction::Linear, Correction::Nonlinear]),
        timing in prop::sample::select(vec![Timing::Analog, Timing::Digital, Timing::Mixed]),
        rate in prop::sample::select(vec![512.0, 1024.0, 2048.0, 4096.0]),
        substeps in 1usize..6,
        delay in 0usize..4,
        gain in 0.5f64..1.5,
        amplitude in 1e3f64..2e6,
        hz in 0.1f64..60.0,
        prediction in any::<bool>(),
        feedforward in any::<bool>(),
        limits_on in any::<bool>(),
    ) {
        let mut cfg = Config::paper(Valve::gpm30(law), corr);
        cfg.clock.timing = timing;
        cfg.clock.rate = rate;
        cfg.clock.substeps = substeps;
        cfg.clock.delay = delay;
        cfg.controllers[0].correction_gain = gain;
        cfg.controllers[0].prediction = if prediction { eft_core::Prediction::Model } else { eft_core::Prediction::None };
        cfg.controllers[0].feedforward = feedforward;
        if !limits_on {
            cfg.limits = [Limits::NONE];
        }
        let cmd = SineForce { amplitude: [amplitude], omega: 2.0 * std::f64::consts::PI * hz };
        let Ok(mut sim) = eft_core::Simulation::new(&cfg, cmd) else { return Ok(()) };
        for _ in 0..(rate as usize) {
            match sim.step() {
                Ok(s) => {
                    for v in [s.force[0], s.x[0], s.v[0], s.a[0], s.pressure[0], s.flow[0], s.spool[0], s.drive_volts[0], s.correction_volts[0]] {
                        prop_assert!(v.is_finite(), "non-finite output {:?}", s);
                    }
                }
                Err(e) => {
                    prop_assert!(matches!(e, eft_core::Error::Diverged { .. }), "{e}");
                    break;
                }
            }
        }
    }
}
