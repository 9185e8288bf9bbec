//! RK4's stability region, the step refusal, and the propagator against plain RK4.

use crate::common;

use eft_core::integrate::{RK4_CHECK_RADIUS, RK4_STABLE_RADIUS};
use eft_core::{
    Config, Correction, Error, ExpectedResponse, FlowLaw, GroundMotion, Integrator, Record, Signal,
    Simulation, SineForce, Structure, Timing, Valve, VelocitySource,
};

/// |R(z)| of classical RK4, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, for z = (re, im).
fn rk4_gain(re: f64, im: f64) -> f64 {
    let (mut pr, mut pi) = (1.0, 0.0); // z^k / k!
    let (mut sr, mut si) = (1.0, 0.0);
    for k in 1..=4 {
        let (nr, ni) = (pr * re - pi * im, pr * im + pi * re);
        pr = nr / k as f64;
        pi = ni / k as f64;
        sr += pr;
        si += pi;
    }
    sr.hypot(si)
}

#[test]
fn the_half_disk_of_the_check_lies_inside_the_rk4_region() {
    for i in 0..=2000 {
        let th = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * i as f64 / 2000.0;
        let (re, im) = (RK4_STABLE_RADIUS * th.cos(), RK4_STABLE_RADIUS * th.sin());
        assert!(rk4_gain(re, im) <= 1.0 + 1e-12, "|R| > 1 at angle {th}");
    }
    // And the radius is tight: a little beyond it, near 122 degrees, RK4 amplifies.
    let th = 122f64.to_radians();
    assert!(rk4_gain(2.64 * th.cos(), 2.64 * th.sin()) > 1.0);
    assert!(rk4_gain(-2.79, 0.0) > 1.0);
}

/// Roots of a real cubic c3 s^3 + c2 s^2 + c1 s + c0 by Durand-Kerner (independent of eft).
fn cubic_roots(c: [f64; 4]) -> [(f64, f64); 3] {
    let [c3, c2, c1, c0] = c;
    let (b, cc, d) = (c2 / c3, c1 / c3, c0 / c3);
    let f = |(r, i): (f64, f64)| {
        // s^3 + b s^2 + cc s + d
        let (r2, i2) = (r * r - i * i, 2.0 * r * i);
        let (r3, i3) = (r2 * r - i2 * i, r2 * i + i2 * r);
        (r3 + b * r2 + cc * r + d, i3 + b * i2 + cc * i)
    };
    let mut z = [(0.4, 0.9), (-0.65, 0.72), (0.1, -1.3)];
    let scale = d.abs().powf(1.0 / 3.0).max(1.0);
    for zi in z.iter_mut() {
        *zi = (zi.0 * scale, zi.1 * scale);
    }
    for _ in 0..500 {
        for j in 0..3 {
            let (mut dr, mut di) = (1.0, 0.0);
            for k in 0..3 {
                if k != j {
                    let (ar, ai) = (z[j].0 - z[k].0, z[j].1 - z[k].1);
                    (dr, di) = (dr * ar - di * ai, dr * ai + di * ar);
                }
            }
            let (nr, ni) = f(z[j]);
            let den = dr * dr + di * di;
            z[j] = (
                z[j].0 - (nr * dr + ni * di) / den,
                z[j].1 - (ni * dr - nr * di) / den,
            );
        }
    }
    z
}

#[test]
fn the_fastest_eigenvalue_matches_the_characteristic_polynomial() {
    for valve in [Valve::gpm30(FlowLaw::Linear), Valve::gpm90(FlowLaw::Linear)] {
        let mut cfg = Config::paper(valve, Correction::None);
        cfg.clock.timing = Timing::Analog;
        let sim = Simulation::new(
            &cfg,
            SineForce {
                amplitude: [0.0],
                omega: 1.0,
            },
        )
        .unwrap();
        let act = cfg.plant.actuators[0];
        let a = eft_core::hydraulics::force_loop_pole(&act, &valve, 2.8e-5);
        let kh = act.hydraulic_stiffness();
        let (m, c, k) = (7940.0, 12.2e3, 11.8e6);
        // (s + a)(m s^2 + c s + k) + kh s
        let roots = cubic_roots([m, c + a * m, k + a * c + kh, a * k]);
        let exact = roots.iter().map(|(r, i)| r.hypot(*i)).fold(0.0, f64::max);
        let got = sim.fastest_eigenvalue();
        assert!(
            (got - exact).abs() < 0.01 * exact,
            "power iteration {got} vs exact {exact}"
        );
    }
}

#[test]
fn a_substep_rk4_cannot_integrate_is_refused() {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.clock.timing = Timing::Analog;
    // An oil column 10^4 times stiffer: its mode and the loop pole move far out.
    cfg.plant.actuators[0].compressibility = 1.93e-16;
    cfg.controllers[0].compressibility = 1.93e-16;
    // No relief valves: their own (tripped) rate is checked apart, in tests/trip.rs.
    cfg.plant.actuators[0].relief_pressure = f64::INFINITY;
    let cmd = SineForce {
        amplitude: [1e3],
        omega: 10.0,
    };
    let err = Simulation::new(&cfg, cmd).unwrap_err();
    let Error::UnstableStep {
        substep,
        fastest_eigenvalue,
        max_substep,
    } = err
    else {
        panic!("expected UnstableStep, got {err}");
    };
    assert_eq!(substep, 1.0 / (4096.0 * 4.0));
    assert!((max_substep * fastest_eigenvalue - RK4_CHECK_RADIUS).abs() < 1e-9);
    assert!(err.to_string().contains("substep"));
    // Enough substeps make it acceptable.
    cfg.clock.substeps = (1.0 / (4096.0 * max_substep)).ceil() as usize + 1;
    assert!(Simulation::new(&cfg, cmd).is_ok());
}

/// Without the propagator's storage (`RungeKuttaOnly`, for counts above
/// `PROPAGATOR_MAX_N`), auto integrates with RK4 and an explicit request is refused.
#[test]
fn the_propagator_without_its_storage_is_refused_and_auto_falls_back_to_rk4() {
    let cmd = SineForce {
        amplitude: [1e3],
        omega: 10.0,
    };
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.integrator = Integrator::Auto;
    let auto = Simulation::<1, _, eft_core::RungeKuttaOnly>::with_store(&cfg, cmd).unwrap();
    assert!(!auto.uses_propagator());
    assert!(Simulation::new(&cfg, cmd).unwrap().uses_propagator());
    cfg.integrator = Integrator::Propagator;
    let err = Simulation::<1, _, eft_core::RungeKuttaOnly>::with_store(&cfg, cmd).unwrap_err();
    assert!(matches!(err, Error::PropagatorNotStored), "{err}");
    assert!(err.to_string().contains("at most 24 masses"), "{err}");
}

#[test]
fn zero_rate_or_substeps_or_too_long_a_delay_are_refused() {
    let cmd = SineForce {
        amplitude: [1e3],
        omega: 10.0,
    };
    let base = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    let mut c = base;
    c.clock.rate = 0.0;
    assert!(matches!(
        Simulation::new(&c, cmd),
        Err(Error::Invalid {
            field: eft_core::Field::Rate,
            ..
        })
    ));
    let mut c = base;
    c.clock.substeps = 0;
    assert!(matches!(
        Simulation::new(&c, cmd),
        Err(Error::Invalid {
            field: eft_core::Field::Substeps,
            ..
        })
    ));
    let mut c = base;
    c.clock.delay = eft_core::DELAY_CAPACITY + 1;
    assert!(matches!(
        Simulation::new(&c, cmd),
        Err(Error::Invalid {
            field: eft_core::Field::Delay,
            ..
        })
    ));
    let mut c = base;
    c.plant.valves[0].law = FlowLaw::Nonlinear;
    c.integrator = Integrator::Propagator;
    assert_eq!(
        Simulation::new(&c, cmd).unwrap_err(),
        Error::PropagatorNeedsLinearModel
    );
}

#[test]
fn propagator_equals_plain_rk4_to_rounding() {
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let rate = 4096.0;
    let n = 10 * 4096;
    let (mut x, mut v, mut acc) = (vec![[0.0]; n], vec![[0.0]; n], vec![[0.0]; n]);
    eft_core::offline::expected_response(
        &Structure::paper_specimen(),
        &record,
        1.0 / rate,
        1,
        &mut x,
        &mut v,
        &mut acc,
    )
    .unwrap();
    let expected = ExpectedResponse {
        velocity: Signal {
            dt: 1.0 / rate,
            samples: &v,
        },
        acceleration: Signal {
            dt: 1.0 / rate,
            samples: &acc,
        },
    };
    for (timing, source) in [
        (Timing::Digital, VelocitySource::Measured),
        (Timing::Mixed, VelocitySource::Measured),
        (Timing::Analog, VelocitySource::Measured),
        (Timing::Analog, VelocitySource::Precorrected),
    ] {
        let run = |integrator| {
            let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
            cfg.clock.timing = timing;
            cfg.integrator = integrator;
            cfg.controllers[0].velocity_source = source;
            cfg.controllers[0].prediction = eft_core::Prediction::Model;
            cfg.controllers[0].feedforward = true;
            let cmd = GroundMotion::new(record, [7940.0])
                .unwrap()
                .with_expected(expected)
                .unwrap();
            let mut sim = Simulation::new(&cfg, cmd).unwrap();
            assert_eq!(sim.uses_propagator(), integrator == Integrator::Propagator);
            (0..n).map(|_| sim.step().unwrap()).collect::<Vec<_>>()
        };
        let (p, r) = (run(Integrator::Propagator), run(Integrator::Rk4));
        let fmax = r.iter().map(|s| s.force[0].abs()).fold(0.0, f64::max);
        let xmax = r.iter().map(|s| s.x[0].abs()).fold(0.0, f64::max);
        for (a, b) in p.iter().zip(&r) {
            assert!(
                (a.force[0] - b.force[0]).abs() <= 1e-9 * fmax,
                "{timing:?} {source:?} F at {}",
                a.time
            );
            assert!(
                (a.x[0] - b.x[0]).abs() <= 1e-9 * xmax,
                "{timing:?} {source:?} x at {}",
                a.time
            );
        }
    }
}

/// |e^z - R(z)| of one RK4 step at z = (re, im): the exponential less [`rk4_gain`]'s
/// polynomial, summed independently of the bound under test.
fn rk4_error(re: f64, im: f64) -> f64 {
    let (mut pr, mut pi) = (1.0, 0.0);
    let (mut er, mut ei) = (0.0, 0.0); // the series from z^5 on
    for k in 1..=40 {
        let (nr, ni) = (pr * re - pi * im, pr * im + pi * re);
        pr = nr / k as f64;
        pi = ni / k as f64;
        if k >= 5 {
            er += pr;
            ei += pi;
        }
    }
    er.hypot(ei)
}

#[test]
fn the_rk4_step_error_bound_holds_around_the_origin() {
    use eft_core::integrate::rk4_step_error_bound;
    for r in [1e-3, 0.01, 0.05, 0.1, 0.3, 1.0, 2.0] {
        for i in 0..=64 {
            let th = std::f64::consts::PI * i as f64 / 32.0;
            let err = rk4_error(r * th.cos(), r * th.sin());
            assert!(
                err <= rk4_step_error_bound(r) * (1.0 + 1e-9),
                "r {r} angle {th}"
            );
        }
        // Tight on the positive real axis, within its e^r factor everywhere.
        assert!(rk4_error(r, 0.0) >= rk4_step_error_bound(r) * (-r).exp() * 0.99);
    }
}

#[test]
fn auto_merges_held_substeps_only_where_stable_and_accurate() {
    use eft_core::integrate::{MERGED_SUBSTEP_TOLERANCE, merged_substeps, rk4_step_error_bound};
    let a = [0.0; 4];
    let cmd = GroundMotion::new(
        Record {
            dt: 0.02,
            samples: &a,
        },
        [7940.0],
    )
    .unwrap();
    let paper = |timing, integrator| {
        let mut c = Config::paper(Valve::gpm90(FlowLaw::Nonlinear), Correction::Nonlinear);
        c.clock.timing = timing;
        c.integrator = integrator;
        Simulation::new(&c, cmd).unwrap()
    };
    // The paper's nonlinear test: its four substeps merge into one.
    let sim = paper(Timing::Digital, Integrator::Auto);
    let period = sim.period();
    assert_eq!(sim.held_substeps(), 1);
    assert!(sim.fastest_eigenvalue() * period <= RK4_CHECK_RADIUS);
    // Plain RK4 asked for, or the volts not held over the period: as configured.
    assert_eq!(paper(Timing::Digital, Integrator::Rk4).held_substeps(), 4);
    assert_eq!(paper(Timing::Mixed, Integrator::Auto).held_substeps(), 4);
    assert_eq!(paper(Timing::Analog, Integrator::Auto).held_substeps(), 4);
    let mut hysteretic = Config::paper(Valve::gpm90(FlowLaw::Nonlinear), Correction::Nonlinear);
    hysteretic.plant.structure.stories[0].law = eft_core::StoryLaw::Bilinear {
        post_yield_ratio: 0.1,
        yield_drift: 2e-3,
    };
    assert_eq!(
        Simulation::new(&hysteretic, cmd).unwrap().held_substeps(),
        4
    );
    // The choice: the first divisor both bounds admit, else the configured count.
    let (fastest, tracking) = (2700.0, 146.0);
    assert_eq!(merged_substeps(4, period, fastest, tracking), 1);
    assert_eq!(merged_substeps(6, period, 1.2e4, tracking), 2);
    assert_eq!(merged_substeps(4, period, 4e4, tracking), 4);
    // A tracking mode too fast for the tolerance at one substep but not at two.
    let fast = (0..2000)
        .map(|k| 100.0 * 1.01_f64.powi(k))
        .find(|&l| rk4_step_error_bound(l * period) > MERGED_SUBSTEP_TOLERANCE)
        .unwrap();
    assert_eq!(merged_substeps(4, period, fast, fast), 2);
    assert_eq!(merged_substeps(4, period, f64::NAN, tracking), 4);
}

#[test]
fn merged_substeps_track_a_converged_el_centro_run() {
    // The reference: plain RK4 at 16 substeps per period (converged to 1e-10 of the peak),
    // not the merged path's own earlier output.
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let steps = 10 * 4096;
    let run = |integrator, substeps| {
        let mut c = Config::paper(Valve::gpm90(FlowLaw::Nonlinear), Correction::Nonlinear);
        c.controllers[0].prediction = eft_core::Prediction::Model;
        c.controllers[0].feedforward = true;
        c.integrator = integrator;
        c.clock.substeps = substeps;
        let cmd = GroundMotion::new(record, [7940.0]).unwrap();
        common::run(&c, cmd, steps)
            .iter()
            .map(|s| s.x[0])
            .collect::<Vec<_>>()
    };
    let reference = run(Integrator::Rk4, 16);
    let merged = run(Integrator::Auto, 4);
    let peak = |x: &[f64]| x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = merged
        .iter()
        .zip(&reference)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(peak(&reference) > 1e-3);
    assert!((peak(&merged) - peak(&reference)).abs() <= 1e-6 * peak(&reference));
    assert!(
        worst <= 1e-6 * peak(&reference),
        "{}",
        worst / peak(&reference)
    );
}
