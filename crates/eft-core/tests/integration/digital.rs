//! What a digital controller adds (docs/compensation.md): the held, delayed correction
//! leaves a residual, and prediction and feedforward remove it.

use crate::common;

use eft_core::{Config, Correction, FlowLaw, GroundMotion, Record, Timing, Valve};

/// Normalised force-tracking error (%) on El Centro for a timing, rate and remedies.
fn force_error(
    timing: Timing,
    rate: f64,
    correction: Correction,
    prediction: bool,
    feedforward: bool,
) -> f64 {
    let (dt, a) = common::elcentro();
    let mut cfg = Config::paper(Valve::gpm90(FlowLaw::Linear), correction);
    cfg.clock.timing = timing;
    cfg.clock.rate = rate;
    cfg.controllers[0].prediction = if prediction {
        eft_core::Prediction::First
    } else {
        eft_core::Prediction::None
    };
    cfg.controllers[0].feedforward = feedforward;
    let cmd = GroundMotion::new(Record { dt, samples: &a }, [7940.0]).unwrap();
    let samples = common::run(&cfg, cmd, (31.0 * rate) as usize);
    let f: Vec<f64> = samples.iter().map(|s| s.force[0]).collect();
    let fc: Vec<f64> = samples.iter().map(|s| s.force_cmd[0]).collect();
    common::normalised_error(&f, &fc)
}

/// The force-loop lag's own error (%), by a second method: with the matched linear
/// correction on linear flow, eq. 16's `A v` is cancelled exactly and the force obeys
/// `F' = a (f_cmd - F)`. Solved here in closed form over each piece where the command is
/// linear (between record samples and controller samples), sampled at `rate`.
fn lag_error(rate: f64) -> f64 {
    let (dt, a) = common::elcentro();
    let pole = eft_core::hydraulics::force_loop_pole(
        &eft_core::Actuator::paper(),
        &Valve::gpm90(FlowLaw::Linear),
        2.8e-5,
    );
    let f = |t: f64| {
        let k = (t / dt).floor() as usize;
        match (a.get(k), a.get(k + 1)) {
            (Some(&x0), Some(&x1)) => -7940.0 * (x0 + (t / dt - k as f64) * (x1 - x0)),
            _ => 0.0,
        }
    };
    let n = (31.0 * rate) as usize;
    let (mut force, mut cmd) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut y = 0.0;
    for k in 0..n {
        let (t_k, t_end) = (k as f64 / rate, (k + 1) as f64 / rate);
        force.push(y);
        cmd.push(f(t_k));
        let mut t0 = t_k;
        while t0 < t_end {
            // The next record sample strictly after t0 (rounding may put t0 on one).
            let j = (t0 / dt).floor() + 1.0;
            let next = if j * dt > t0 { j * dt } else { (j + 1.0) * dt };
            let t1 = next.min(t_end);
            let slope = (f(t1 - 1e-12) - f(t0)) / (t1 - t0 - 1e-12);
            let h = t1 - t0;
            y = f(t0) + slope * h - slope / pole + (y - f(t0) + slope / pole) * (-pole * h).exp();
            t0 = t1;
        }
    }
    common::normalised_error(&force, &cmd)
}

#[test]
fn the_analog_loop_with_matched_correction_is_the_force_loop_lag_alone() {
    let lag = lag_error(4096.0);
    let analog = force_error(Timing::Analog, 4096.0, Correction::Linear, false, false);
    assert!(
        (analog - lag).abs() < 1e-5 * lag,
        "analog {analog}% vs the lag alone {lag}%"
    );
}

#[test]
fn correction_at_1024_hz_is_worse_than_analog_and_prediction_recovers_it() {
    let analog = lag_error(4096.0);
    let digital = force_error(Timing::Digital, 1024.0, Correction::Linear, false, false);
    let predicted = force_error(Timing::Digital, 1024.0, Correction::Linear, true, false);
    // Held one period late, the residual kh (v(t) - v(t - 1.5 T)) is large.
    assert!(
        digital > analog + 20.0,
        "digital {digital}% vs analog {analog}%"
    );
    // Predicting v across the hold and delay brings it back to the analog loop's lag error.
    assert!(
        (predicted - analog).abs() < 2.0,
        "predicted {predicted}% vs analog {analog}%"
    );
    // Without any correction the actuator cannot push at fn (the paper's Fig. 6).
    let uncorrected = force_error(Timing::Digital, 1024.0, Correction::None, false, false);
    assert!(uncorrected > 60.0, "uncorrected {uncorrected}%");
}

#[test]
fn feedforward_removes_the_force_loop_lag() {
    let lag_only = force_error(Timing::Analog, 4096.0, Correction::Linear, false, false);
    let analog_ff = force_error(Timing::Analog, 4096.0, Correction::Linear, false, true);
    let mixed_ff = force_error(Timing::Mixed, 2048.0, Correction::Linear, true, true);
    let digital_ff = force_error(Timing::Digital, 4096.0, Correction::Linear, true, true);
    assert!(analog_ff < 0.1, "analog with feedforward {analog_ff}%");
    assert!(
        mixed_ff < 0.25 * lag_only,
        "mixed 2048 Hz {mixed_ff}% vs lag {lag_only}%"
    );
    assert!(
        digital_ff < 0.25 * lag_only,
        "digital 4096 Hz {digital_ff}% vs lag {lag_only}%"
    );
}

#[test]
fn error_falls_with_controller_rate_without_prediction() {
    let e: Vec<f64> = [1024.0, 2048.0, 4096.0]
        .iter()
        .map(|r| force_error(Timing::Digital, *r, Correction::Linear, false, false))
        .collect();
    let lag: Vec<f64> = [1024.0, 2048.0, 4096.0]
        .iter()
        .map(|r| lag_error(*r))
        .collect();
    // The held, delayed correction adds to the force-loop lag (an exact floor, computed
    // independently), and less the shorter the period.
    assert!(
        e[0] > e[1] && e[1] > e[2] && e[2] > lag[2] + 5.0,
        "errors {e:?}, lag alone {lag:?}"
    );
}
