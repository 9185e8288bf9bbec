//! The paper's precorrected command: the expected velocity computed before the test,
//! applied in real time by the controller or baked into the command file.

use crate::common;

use eft_core::offline::{expected_response, precorrected_command};
use eft_core::{
    Config, Correction, ExpectedResponse, FlowLaw, GroundMotion, Integrator, Record, Signal,
    Structure, Timing, Valve, VelocitySource,
};

#[test]
fn precorrected_source_equals_the_precorrected_command_file() {
    let (dt, a) = common::elcentro();
    let rate = 4096.0;
    let n = (12.0 * rate) as usize;
    // Record resampled to the controller rate so both paths interpolate the same samples.
    let record = Record { dt, samples: &a };
    let ag: Vec<f64> = (0..n).map(|k| record.at(k as f64 / rate)).collect();
    let fine = Record {
        dt: 1.0 / rate,
        samples: &ag,
    };
    let (mut x, mut v, mut acc) = (vec![[0.0]; n], vec![[0.0]; n], vec![[0.0]; n]);
    expected_response(
        &Structure::paper_specimen(),
        &fine,
        1.0 / rate,
        1,
        &mut x,
        &mut v,
        &mut acc,
    )
    .unwrap();

    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.clock.timing = Timing::Analog;
    cfg.integrator = Integrator::Rk4;
    cfg.controllers[0].velocity_source = VelocitySource::Precorrected;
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
    let live = GroundMotion::new(fine, [7940.0])
        .unwrap()
        .with_expected(expected)
        .unwrap();
    let s_live = common::run(&cfg, live, n - 1);

    // The same correction baked into the command, run with no correction.
    let force: Vec<[f64; 1]> = ag.iter().map(|g| [-7940.0 * g]).collect();
    let mut pre = vec![[0.0]; n];
    precorrected_command(&force, &v, &cfg.controllers, &mut pre).unwrap();
    let ag_pre: Vec<f64> = pre.iter().map(|f| -f[0] / 7940.0).collect();
    let mut plain = cfg;
    plain.controllers[0].correction = Correction::None;
    let file = GroundMotion::new(
        Record {
            dt: 1.0 / rate,
            samples: &ag_pre,
        },
        [7940.0],
    )
    .unwrap();
    let s_file = common::run(&plain, file, n - 1);

    let scale = s_live.iter().map(|s| s.force[0].abs()).fold(0.0, f64::max);
    for (a, b) in s_live.iter().zip(&s_file) {
        assert!(
            (a.force[0] - b.force[0]).abs() <= 1e-9 * scale,
            "t={}: {} vs {}",
            a.time,
            a.force[0],
            b.force[0]
        );
    }
    // And precorrection works: the displacement follows the expected one (Fig. 10b).
    let got: Vec<f64> = s_live.iter().map(|s| s.x[0]).collect();
    let want: Vec<f64> = x[..n - 1].iter().map(|x| x[0]).collect();
    assert!(common::normalised_error(&got, &want) < 25.0);
}

#[test]
fn precorrected_source_without_expected_response_is_refused() {
    let (dt, a) = common::elcentro();
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
    cfg.controllers[0].velocity_source = VelocitySource::Precorrected;
    let cmd = GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
    let err = eft_core::Simulation::new(&cfg, cmd).unwrap_err();
    assert_eq!(err, eft_core::Error::NoExpectedResponse { actuator: 0 });
}
