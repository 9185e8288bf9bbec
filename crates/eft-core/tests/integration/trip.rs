//! After a trip the oil column is physical: cross-port relief valves bound the pressure,
//! the low chamber cavitates past the supply pressure, and the drive can ramp down.

use crate::common;

use eft_core::integrate::RK4_CHECK_RADIUS;
use eft_core::{
    Config, Correction, FlowLaw, GroundMotion, Integrator, Limits, Record, Sample, Shutdown,
    Simulation, Valve,
};

/// The paper's SDOF with the 90 gpm linear valve and no structural damping, tripping on
/// force at 85 % of A ps, with no relief valves unless a test sets them.
fn config() -> Config<1> {
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.plant.structure.stories[0] = eft_core::Story::linear(11.8e6, 0.0);
    cfg.plant.actuators[0].relief_pressure = f64::INFINITY;
    let a = &cfg.plant.actuators[0];
    cfg.limits = [Limits {
        force: 0.85 * a.force_capacity(),
        ..Limits::NONE
    }];
    cfg
}

/// El Centro scaled by 12: the paper's specimen then trips on force within seconds.
fn run(cfg: &Config<1>, seconds: f64) -> Vec<Sample<1>> {
    let (dt, mut a) = common::elcentro();
    a.iter_mut().for_each(|x| *x *= 12.0);
    let record = Record { dt, samples: &a };
    let mut sim = Simulation::new(cfg, GroundMotion::new(record, [7940.0]).unwrap()).unwrap();
    let steps = (seconds * cfg.clock.rate) as usize;
    let out: Vec<Sample<1>> = (0..steps).map(|_| sim.step().unwrap()).collect();
    assert!(sim.trip().is_some(), "the run did not trip");
    out
}

/// Energy of mass, story spring and oil column at a sample. With the two chambers summing
/// to ps, the column stores `C12 p^2 / 2` while |p| <= ps; past ps the low chamber is empty
/// and only the high one (capacitance 2 C12) is compressed, `p' = -A v / (2 C12)`, so the
/// work `-A p v` integrates to `C12 p^2 - C12 ps^2 / 2`.
fn energy(cfg: &Config<1>, s: &Sample<1>) -> f64 {
    let (m, k) = (
        cfg.plant.structure.mass[0],
        cfg.plant.structure.stories[0].stiffness,
    );
    let a = &cfg.plant.actuators[0];
    let (c12, ps, p) = (a.compressibility, a.supply_pressure, s.pressure[0]);
    let oil = if p.abs() <= ps {
        0.5 * c12 * p * p
    } else {
        c12 * p * p - 0.5 * c12 * ps * ps
    };
    0.5 * m * s.v[0] * s.v[0] + 0.5 * k * s.x[0] * s.x[0] + oil
}

fn after_trip(samples: &[Sample<1>]) -> &[Sample<1>] {
    let k = samples.iter().position(|s| s.tripped).unwrap();
    &samples[k + 1..]
}

#[test]
fn a_closed_column_cavitates_past_the_supply_pressure_and_conserves_energy() {
    let cfg = config();
    let samples = run(&cfg, 8.0);
    let after = after_trip(&samples);
    let ps = cfg.plant.actuators[0].supply_pressure;
    let peak = after
        .iter()
        .map(|s| s.pressure[0].abs())
        .fold(0.0, f64::max);
    assert!(peak > 1.05 * ps, "never cavitated: peak {peak:.4e} Pa");
    // No damping, no leakage, a closed valve: the energy stays what it was at the trip, up
    // to RK4's first-order error in the substep where the rate halves (about 4e-5 of it per
    // crossing of ps here).
    let e0 = energy(&cfg, &after[0]);
    let worst = after
        .iter()
        .map(|s| (energy(&cfg, s) - e0).abs() / e0)
        .fold(0.0, f64::max);
    assert!(worst < 2e-3, "energy drift {worst:.3e}");
    // Without the cavitation bound the column would store C12 p^2 / 2 throughout; that
    // energy is not conserved, so the test can tell the two apart.
    let ideal = |s: &Sample<1>| {
        let (m, k) = (7940.0, 11.8e6);
        let c12 = cfg.plant.actuators[0].compressibility;
        0.5 * m * s.v[0] * s.v[0] + 0.5 * k * s.x[0] * s.x[0] + 0.5 * c12 * s.pressure[0].powi(2)
    };
    let i0 = ideal(&after[0]);
    let ideal_drift = after
        .iter()
        .map(|s| (ideal(s) - i0).abs() / i0)
        .fold(0.0, f64::max);
    assert!(
        ideal_drift > 2e-2,
        "ideal column drift only {ideal_drift:.3e}"
    );
}

#[test]
fn relief_valves_bound_the_pressure_and_only_dissipate() {
    let mut cfg = config();
    let a = cfg.plant.actuators[0];
    let valve = cfg.plant.valves[0];
    // Above the 0.85 ps of the trip, below ps (no cavitation).
    let relief = 0.95 * a.supply_pressure;
    cfg.plant.actuators[0].relief_pressure = relief;
    let samples = run(&cfg, 8.0);
    let after = after_trip(&samples);
    // Where |p| peaks, p' = 0 in C12 p' = -A v - K_r (|p| - p_r) sgn p, so
    // |p| - p_r = A |v| / K_r there, with K_r = q_max / (0.1 p_r).
    let kr = valve.q_max / (0.1 * relief);
    let vmax = after.iter().map(|s| s.v[0].abs()).fold(0.0, f64::max);
    let bound = relief + a.area * vmax / kr;
    let peak = after
        .iter()
        .map(|s| s.pressure[0].abs())
        .fold(0.0, f64::max);
    assert!(peak > relief, "the relief never opened: {peak:.4e}");
    assert!(peak <= bound, "peak {peak:.5e} beyond {bound:.5e}");
    // The relief is the only loss: the energy never rises and ends lower.
    let e: Vec<f64> = after.iter().map(|s| energy(&cfg, s)).collect();
    let rise = e.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
    assert!(rise <= 1e-9 * e[0], "energy rose by {rise:.3e} J");
    assert!(*e.last().unwrap() < 0.5 * e[0]);
}

#[test]
fn the_ramp_down_takes_the_drive_linearly_to_zero() {
    let mut cfg = config();
    let seconds = 0.05;
    cfg.shutdown = Shutdown::Ramp { seconds };
    let samples = run(&cfg, 8.0);
    let k = samples.iter().position(|s| s.tripped).unwrap();
    let (t0, v0) = (samples[k].time, samples[k].drive_volts[0]);
    assert!(v0.abs() > 0.1, "drive at the trip {v0}");
    for s in &samples[k..] {
        let share = (1.0 - (s.time - t0) / seconds).max(0.0);
        assert!(
            (s.drive_volts[0] - share * v0).abs() <= 1e-12 * v0.abs(),
            "t = {}: {} vs {}",
            s.time,
            s.drive_volts[0],
            share * v0
        );
    }
    assert_eq!(samples.last().unwrap().drive_volts[0], 0.0);
    // A close at once zeroes the drive from the trip's own sample.
    let close = run(&config(), 8.0);
    let kc = close.iter().position(|s| s.tripped).unwrap();
    assert!(close[kc..].iter().all(|s| s.drive_volts[0] == 0.0));
}

#[test]
fn nonsense_relief_pressures_and_ramps_are_refused() {
    let (dt, a) = common::elcentro();
    let cmd = || GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
    for bad in [0.0, -1.0, f64::NAN] {
        let mut cfg = config();
        cfg.plant.actuators[0].relief_pressure = bad;
        let err = Simulation::new(&cfg, cmd()).unwrap_err();
        assert!(
            matches!(
                err,
                eft_core::Error::Invalid {
                    field: eft_core::Field::ReliefPressure,
                    ..
                }
            ),
            "{err}"
        );
        let mut cfg = config();
        cfg.shutdown = Shutdown::Ramp { seconds: bad };
        let err = Simulation::new(&cfg, cmd()).unwrap_err();
        assert!(
            matches!(
                err,
                eft_core::Error::Invalid {
                    field: eft_core::Field::Shutdown,
                    ..
                }
            ),
            "{err}"
        );
    }
}

#[test]
fn a_relief_too_stiff_for_the_substep_is_slowed_to_half_its_rk4_limit() {
    // At 100 Hz with one substep, the default relief's K_r / C12 = q_max / (0.1 p_r C12),
    // 2456 1/s, is far past RK4's 2.6 / 1.05 / h = 248 1/s: it is slowed to half that,
    // so the run integrates, and the peak bound holds with the slowed conductance.
    let mut cfg = config();
    cfg.plant.actuators[0].relief_pressure = 0.95 * cfg.plant.actuators[0].supply_pressure;
    cfg.clock.rate = 100.0;
    cfg.clock.substeps = 1;
    cfg.clock.delay = 0;
    let h = 1.0 / 100.0;
    let a = cfg.plant.actuators[0];
    let relief = a.relief_pressure;
    let stiff = cfg.plant.valves[0].q_max / (0.1 * relief * a.compressibility);
    let cap = 0.5 * RK4_CHECK_RADIUS / h;
    assert!(stiff > 5.0 * cap);
    let samples = run(&cfg, 8.0);
    let after = after_trip(&samples);
    assert!(after.iter().all(|s| s.pressure[0].is_finite()));
    let kr = cap * a.compressibility;
    let vmax = after.iter().map(|s| s.v[0].abs()).fold(0.0, f64::max);
    let peak = after
        .iter()
        .map(|s| s.pressure[0].abs())
        .fold(0.0, f64::max);
    assert!(peak > relief, "the relief never opened: {peak:.4e}");
    assert!(peak <= relief + a.area * vmax / kr, "peak {peak:.5e}");
}

/// A sample's field by name.
type Field = (&'static str, fn(&Sample<1>) -> f64);

#[test]
fn a_tripped_period_by_the_map_is_rk4_to_rounding_and_rk4_itself_near_the_bounds() {
    // After a trip of digital timing the loop takes the period map while the pressure is
    // well below the relief and supply pressures, else RK4 with both; forced RK4
    // (`Integrator::Rk4`) takes RK4 throughout. Three trips: a closed, undamped column
    // that cavitates (a map taken past ps would miss it), one with relief valves at
    // 0.95 ps, and a damped specimen tripping at 0.3 A ps whose drive ramps down over
    // 0.5 s (a map fed the wrong volts would miss the ramp). The paper's damping is the
    // default story's.
    let ps = config().plant.actuators[0].supply_pressure;
    let mut relief = config();
    relief.plant.actuators[0].relief_pressure = 0.95 * ps;
    let mut ramp = config();
    ramp.plant.structure.stories = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear)
        .plant
        .structure
        .stories;
    ramp.shutdown = Shutdown::Ramp { seconds: 0.5 };
    ramp.limits[0].force = 0.3 * ramp.plant.actuators[0].force_capacity();
    for (name, cfg) in [("cavitating", config()), ("relief", relief), ("ramp", ramp)] {
        let mut forced = cfg;
        forced.integrator = Integrator::Rk4;
        let (by_map, by_rk4) = (run(&cfg, 8.0), run(&forced, 8.0));
        let (a, b) = (after_trip(&by_map), after_trip(&by_rk4));
        assert_eq!(a.len(), b.len(), "{name}: tripped at another time");
        let fields: [Field; 3] = [
            ("x", |s| s.x[0]),
            ("v", |s| s.v[0]),
            ("p", |s| s.pressure[0]),
        ];
        for (field, f) in fields {
            let peak = b.iter().map(|s| f(s).abs()).fold(0.0, f64::max);
            let worst = a
                .iter()
                .zip(b)
                .map(|(s, r)| (f(s) - f(r)).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= 1e-9 * peak,
                "{name}: {field} differs by {worst:.3e} against a peak of {peak:.3e}"
            );
        }
    }
}

#[test]
fn a_tripped_building_by_the_map_is_rk4_to_rounding() {
    // Three stories, each actuator on the paper's 90 gpm linear valve, tripping on force at
    // 0.3 A ps and ramping down over 0.5 s: the map is the dense 9 x 9 one, and every
    // actuator's pressure must be well below its bounds for a period to take it.
    let (actuator, valve) = (eft_core::Actuator::paper(), Valve::gpm90(FlowLaw::Linear));
    let structure = eft_core::Structure::<3>::uniform(7940.0, 11.8e6, 12.2e3);
    let ctrl = |i: usize| eft_core::ControllerParams {
        model: eft_core::MassModel::of(&structure, i),
        ..eft_core::ControllerParams::matched(&actuator, &valve, Correction::Linear)
    };
    let limits = Limits {
        force: 0.3 * actuator.force_capacity(),
        ..Limits::NONE
    };
    let one = config();
    let cfg = Config {
        plant: eft_core::Plant {
            structure,
            actuators: [actuator; 3],
            valves: [valve; 3],
        },
        controllers: [ctrl(0), ctrl(1), ctrl(2)],
        sensors: [eft_core::SensorSet::IDEAL; 3],
        limits: [limits; 3],
        clock: one.clock,
        integrator: Integrator::Auto,
        seed: one.seed,
        shutdown: Shutdown::Ramp { seconds: 0.5 },
    };
    let (dt, mut a) = common::elcentro();
    a.iter_mut().for_each(|x| *x *= 6.0);
    let record = Record { dt, samples: &a };
    let run = |cfg: &Config<3>| {
        let mut sim =
            Simulation::new(cfg, GroundMotion::new(record, [7940.0; 3]).unwrap()).unwrap();
        assert!(sim.uses_propagator() == (cfg.integrator == Integrator::Auto));
        let out: Vec<Sample<3>> = (0..6 * 4096).map(|_| sim.step().unwrap()).collect();
        assert!(sim.trip().is_some(), "the premise: the building trips");
        out
    };
    let mut forced = cfg;
    forced.integrator = Integrator::Rk4;
    let (by_map, by_rk4) = (run(&cfg), run(&forced));
    let k = by_rk4.iter().position(|s| s.tripped).unwrap();
    assert_eq!(by_map.iter().position(|s| s.tripped), Some(k));
    for i in 0..3 {
        let fields: [fn(&Sample<3>, usize) -> f64; 2] = [|s, i| s.x[i], |s, i| s.pressure[i]];
        for f in fields {
            let peak = by_rk4[k..]
                .iter()
                .map(|s| f(s, i).abs())
                .fold(0.0, f64::max);
            let worst = by_map[k..]
                .iter()
                .zip(&by_rk4[k..])
                .map(|(m, r)| (f(m, i) - f(r, i)).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= 1e-9 * peak,
                "story {i}: {worst:.3e} against {peak:.3e}"
            );
        }
    }
}
