//! Every interlock trips within one controller period, names its limit, and closes the
//! valves into a finite safe state.

use crate::common;

use eft_core::{
    Config, Correction, FlowLaw, GroundMotion, Limit, Limits, Record, Sample, Timing, Valve,
};

fn config() -> Config<1> {
    let mut cfg = Config::paper(Valve::gpm30(FlowLaw::Nonlinear), Correction::Linear);
    cfg.clock.timing = Timing::Digital;
    cfg.limits = [Limits::NONE];
    cfg
}

fn value(s: &Sample<1>, limit: Limit) -> f64 {
    match limit {
        Limit::Force => s.force[0],
        Limit::Stroke => s.x[0],
        Limit::Velocity => s.v[0],
        Limit::Spool => s.spool[0],
        Limit::Pressure => s.pressure[0],
    }
}

#[test]
fn each_limit_trips_within_one_period_into_the_safe_state() {
    let (dt, a) = common::elcentro();
    let record = Record { dt, samples: &a };
    let steps = 10 * 4096;
    let free = common::run(
        &config(),
        GroundMotion::new(record, [7940.0]).unwrap(),
        steps,
    );
    for limit in [
        Limit::Force,
        Limit::Stroke,
        Limit::Velocity,
        Limit::Spool,
        Limit::Pressure,
    ] {
        let peak = free
            .iter()
            .map(|s| value(s, limit).abs())
            .fold(0.0, f64::max);
        let threshold = 0.5 * peak;
        // The first sample of the unlimited run beyond the threshold.
        let first = free
            .iter()
            .position(|s| value(s, limit).abs() > threshold)
            .unwrap();
        let mut cfg = config();
        let l = &mut cfg.limits[0];
        match limit {
            Limit::Force => l.force = threshold,
            Limit::Stroke => l.stroke = threshold,
            Limit::Velocity => l.velocity = threshold,
            Limit::Spool => l.spool = threshold,
            Limit::Pressure => l.pressure = threshold,
        }
        let mut sim =
            eft_core::Simulation::new(&cfg, GroundMotion::new(record, [7940.0]).unwrap()).unwrap();
        let samples: Vec<Sample<1>> = (0..steps).map(|_| sim.step().unwrap()).collect();
        let trip = sim
            .trip()
            .copied()
            .unwrap_or_else(|| panic!("{limit:?} did not trip"));
        assert_eq!(trip.limit, limit);
        assert_eq!(trip.actuator, 0);
        assert_eq!(trip.threshold, threshold);
        assert!(trip.value.abs() > threshold);
        // Identical runs up to the trip, so it must trip at that very sample.
        assert_eq!(trip.time, free[first].time, "{limit:?}");
        let k = first;
        assert!(!samples[k - 1].tripped && samples[k].tripped);
        for s in &samples[k..] {
            assert_eq!(s.drive_volts[0], 0.0);
            assert_eq!(s.spool[0], 0.0);
            assert!(s.tripped);
            assert!(s.force[0].is_finite() && s.x[0].is_finite() && s.v[0].is_finite());
        }
        assert!(!samples.iter().any(|s| !s.force[0].is_finite()));
    }
}

#[test]
fn nonsense_limits_are_rejected() {
    let (dt, a) = common::elcentro();
    for bad in [0.0, -1.0, f64::NAN] {
        let mut cfg = config();
        cfg.limits[0].stroke = bad;
        let cmd = GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
        let err = eft_core::Simulation::new(&cfg, cmd).unwrap_err();
        assert!(
            matches!(
                err,
                eft_core::Error::Invalid {
                    field: eft_core::Field::Interlock,
                    ..
                }
            ),
            "{err}"
        );
    }
}

#[test]
fn the_physical_velocity_limit_is_what_the_valve_can_deliver_at_the_load_pressure() {
    // Eq. 13 at full opening: q = q_max sqrt(1 - sgn(alpha) p / ps), largest when the load
    // assists the motion (sgn(alpha) p = -|p|): q_max sqrt(1 + |p| / ps). At |p| = ps / 2
    // that is q_max sqrt(1.5) = 1.2247 q_max (issue #12, item 12: a 30 gpm run tripped at
    // 0.17195 m/s against a fixed q_max / A of 0.17181).
    let a = eft_core::Actuator::paper();
    let nonlinear = Valve::gpm30(FlowLaw::Nonlinear);
    let l = eft_core::Limits::physical(&a, &nonlinear);
    let v0 = nonlinear.q_max / a.area;
    let ps = a.supply_pressure;
    for p in [0.5 * ps, -0.5 * ps] {
        let expected = v0 * 1.5_f64.sqrt();
        assert!((l.velocity_at(p) - expected).abs() <= 1e-12 * expected);
        assert_eq!(l.check(0.0, 0.0, 0.999 * expected, 0.5, p), None);
        assert_eq!(
            l.check(0.0, 0.0, -1.001 * expected, 0.5, p).map(|(k, _)| k),
            Some(Limit::Velocity)
        );
    }
    assert_eq!(l.velocity_at(0.0), v0);
    // A linear valve (eq. 14) delivers Kv alpha - Gv p: no load assistance in the limit.
    let linear = eft_core::Limits::physical(&a, &Valve::gpm30(FlowLaw::Linear));
    assert_eq!(linear.velocity_at(0.5 * ps), v0);
}
