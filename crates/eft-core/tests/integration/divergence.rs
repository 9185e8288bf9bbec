//! Divergence: a state beyond a thousand times its physical limit (or non-finite) stops the run
//! with `Error::Diverged`, in the first controller period it happens, even with the
//! interlocks off; a run that only passes the physical limits goes on.

use crate::common;

use eft_core::{Config, Correction, Error, FlowLaw, GroundMotion, Limits, Record, StateVar, Valve};

/// A thousand times the paper actuator's limits, from Table 2 directly: half the stroke
/// 4 beta C12 / (2 A), the no-load velocity q_max / A of the 90 gpm valve, and ps.
fn paper_bounds() -> [(StateVar, f64); 3] {
    let (area, c12, beta, ps) = (0.0174, 1.93e-12, 686e6, 17.2e6);
    let gpm = 3.785_411_784e-3 / 60.0;
    let q_max = 90.0 * gpm * (ps / 6.894_757_293_168e6_f64).sqrt();
    [
        (
            StateVar::Displacement,
            1000.0 * 0.5 * 4.0 * beta * c12 / area,
        ),
        (StateVar::Velocity, 1000.0 * q_max / area),
        (StateVar::Pressure, 1000.0 * ps),
    ]
}

#[test]
fn positive_feedback_stops_at_ten_times_a_physical_limit() {
    // Twenty times the matched correction: positive velocity feedback, interlocks off.
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.controllers[0].correction_gain = 20.0;
    cfg.limits = [Limits::NONE];
    let (dt, a) = common::elcentro();
    let cmd = GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
    let mut sim = eft_core::Simulation::new(&cfg, cmd).unwrap();
    let bounds = paper_bounds();
    let mut last = None;
    let err = loop {
        match sim.step() {
            Ok(s) => last = Some(s),
            Err(e) => break e,
        }
        assert!(sim.time() < 31.2, "the loop never diverged");
    };
    let Error::Diverged {
        time,
        var,
        index,
        value,
        bound,
    } = err
    else {
        panic!("expected a divergence, got {err}");
    };
    assert_eq!(index, 0);
    let expected = bounds.iter().find(|b| b.0 == var).unwrap().1;
    assert!(
        (bound - expected).abs() <= 1e-12 * expected,
        "{var:?}: {bound} vs {expected}"
    );
    // Stopped while still finite, in the period it crossed: just beyond the bound.
    assert!(
        value.is_finite() && value.abs() > bound,
        "{value} vs {bound}"
    );
    assert!(time > 0.0 && time == sim.time(), "{time}");
    // The period before was inside every bound.
    let s = last.expect("diverged in the first period");
    for (v, (_, b)) in [s.x[0], s.v[0], s.pressure[0]].into_iter().zip(bounds) {
        assert!(v.abs() <= b, "{v} beyond {b} before the stop");
    }
    let msg = err.to_string();
    assert!(msg.contains(&format!("t = {time:.6} s")), "{msg}");
    assert!(msg.contains("a thousand times its physical limit"), "{msg}");
}

#[test]
fn passing_the_physical_limits_alone_is_not_a_divergence() {
    // The 15 gpm valve cannot follow El Centro on the paper specimen: with the interlocks
    // off the spool saturates and the force falls short, but nothing diverges.
    let mut cfg = Config::paper(Valve::gpm15(FlowLaw::Linear), Correction::Linear);
    cfg.limits = [Limits::NONE];
    let (dt, a) = common::elcentro();
    let cmd = GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
    let samples = common::run(&cfg, cmd, (31.0 * 4096.0) as usize);
    let peak_spool = samples.iter().map(|s| s.spool[0].abs()).fold(0.0, f64::max);
    assert!(peak_spool > 1.0, "the valve never saturated: {peak_spool}");
    // The linear flow law lets the velocity pass the 15 gpm valve's no-load velocity
    // q_max / A, but it stays within a thousand times it.
    let gpm = 3.785_411_784e-3 / 60.0;
    let no_load = 15.0 * gpm * (17.2e6 / 6.894_757_293_168e6_f64).sqrt() / 0.0174;
    let peak_v = samples.iter().map(|s| s.v[0].abs()).fold(0.0, f64::max);
    assert!(
        peak_v > no_load && peak_v < 1000.0 * no_load,
        "{peak_v} vs {no_load}"
    );
}

#[test]
fn the_check_flags_nan_infinity_and_values_past_the_bound_only() {
    use eft_core::{PlantState, StateBounds};
    let b = StateBounds {
        displacement: 1.0,
        velocity: 2.0,
        pressure: 3.0,
    };
    let bounds = [b; 2];
    let mut s = PlantState::<2>::ZERO;
    // At the bound is inside.
    s.x = [1.0, -1.0];
    s.v = [2.0, -2.0];
    s.p = [3.0, -3.0];
    s.z = [1e300, -1e300];
    assert_eq!(s.first_out_of_bounds(&bounds), None);
    for (var, index, value) in [
        (StateVar::Displacement, 1, -1.0000001),
        (StateVar::Velocity, 0, f64::NAN),
        (StateVar::Pressure, 1, f64::NEG_INFINITY),
        (StateVar::Hysteretic, 0, f64::INFINITY),
    ] {
        let mut t = s;
        let slot = match var {
            StateVar::Displacement => &mut t.x,
            StateVar::Velocity => &mut t.v,
            StateVar::Pressure => &mut t.p,
            StateVar::Hysteretic => &mut t.z,
        };
        slot[index] = value;
        let o = t.first_out_of_bounds(&bounds).expect("not flagged");
        assert_eq!((o.var, o.index), (var, index));
        assert!(o.value.to_bits() == value.to_bits());
        let expected = [1.0, 2.0, 3.0, f64::INFINITY][var as usize];
        assert_eq!(o.bound, expected);
    }
}
