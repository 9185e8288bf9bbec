//! The real-time hybrid simulation benchmark's J1-J3 on small examples computed by hand.

use eft_lab::metrics::{RthsCriteria, rths_criteria, tracking};

#[test]
fn delayed_pulse_gives_one_sample_of_j1_and_hand_computed_j2_j3() {
    // Target 0 0 1 2 1 0 0 0, measured the same one sample later. e = 0 0 -1 -1 1 1 0 0:
    // sigma(e) = sqrt(4/8); the target's mean is 1/2 and sigma(target) = sqrt(4/8) too, so
    // J2 = 100 %; max|e| = 1 against max|target| = 2, J3 = 50 %. The correlation is 6 at
    // lag 1 against 4 at lags 0 and 2.
    let target = [0.0, 0.0, 1.0, 2.0, 1.0, 0.0, 0.0, 0.0];
    let measured = [0.0, 0.0, 0.0, 1.0, 2.0, 1.0, 0.0, 0.0];
    let j = rths_criteria(&measured, &target, 0.01, 0.05);
    assert_eq!(j.j1_s, 0.01);
    assert!((j.j2_pct - 100.0).abs() < 1e-12, "{j:?}");
    assert!((j.j3_pct - 50.0).abs() < 1e-12, "{j:?}");
    // A lead is a negative J1.
    let early = rths_criteria(&target, &measured, 0.01, 0.05);
    assert_eq!(early.j1_s, -0.01);
}

#[test]
fn scaled_sine_has_no_delay_and_the_scale_error() {
    // measured = 0.9 target: e = -0.1 target, so J2 = J3 = 10 % whatever the sine.
    let dt = 1e-3;
    let target: Vec<f64> = (0..2000)
        .map(|k| (2.0 * std::f64::consts::PI * 3.0 * k as f64 * dt).sin() + 0.2)
        .collect();
    let measured: Vec<f64> = target.iter().map(|t| 0.9 * t).collect();
    let j = rths_criteria(&measured, &target, dt, 0.1);
    assert_eq!(j.j1_s, 0.0);
    assert!((j.j2_pct - 10.0).abs() < 1e-9, "{j:?}");
    assert!((j.j3_pct - 10.0).abs() < 1e-9, "{j:?}");
}

#[test]
fn criteria_from_the_summary_metrics_equal_the_direct_ones() {
    // A sine delayed by 7 samples; the summary derives J1-J3 from its tracking metrics.
    let dt = 2e-3;
    let target: Vec<f64> = (0..3000).map(|k| (k as f64 * dt * 9.0).sin()).collect();
    let measured: Vec<f64> = (0..3000)
        .map(|k| ((k as f64 - 7.0) * dt * 9.0).sin())
        .collect();
    let direct = rths_criteria(&measured, &target, dt, 0.1);
    let via = RthsCriteria::from_tracking(&tracking(&measured, &target, dt, 0.1), dt);
    assert_eq!(direct.j1_s, 7.0 * dt);
    assert_eq!(via, direct);
}
