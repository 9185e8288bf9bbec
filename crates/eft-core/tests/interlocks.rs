//! Every interlock trips within one controller period, names its limit, and closes the
//! valves into a finite safe state.

mod common;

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
