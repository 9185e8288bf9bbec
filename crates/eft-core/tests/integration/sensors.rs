//! Sensor channels: noise statistics, ADC quantisation and clipping, delay, determinism.

use eft_core::SensorParams;
use eft_core::sensors::{DelayLine, Rng, Sensor};

#[test]
fn noise_has_the_requested_standard_deviation() {
    let p = SensorParams {
        noise_std: 0.25,
        ..SensorParams::IDEAL
    };
    let mut s = Sensor::new(p, 42);
    let n = 200_000;
    let x: Vec<f64> = (0..n).map(|_| s.sample(1.0) - 1.0).collect();
    let mean = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    // Standard errors: mean 0.25/sqrt(n) = 5.6e-4, std about 0.25/sqrt(2n) = 4e-4.
    assert!(mean.abs() < 3e-3, "mean {mean}");
    assert!((var.sqrt() - 0.25).abs() < 3e-3, "std {}", var.sqrt());
    // Gaussian: about 4.55 % beyond two standard deviations.
    let tail = x.iter().filter(|v| v.abs() > 0.5).count() as f64 / n as f64;
    assert!((tail - 0.0455).abs() < 0.003, "tail {tail}");
}

#[test]
fn quantisation_rounds_to_the_lsb_and_clips_at_range() {
    let p = SensorParams {
        bits: 12,
        range: 10.0,
        ..SensorParams::IDEAL
    };
    let lsb = 20.0 / 4096.0;
    let mut s = Sensor::new(p, 0);
    for i in 0..1000 {
        let x = -9.99 + i as f64 * 0.01998;
        let y = s.sample(x);
        assert!((y - x).abs() <= 0.5 * lsb + 1e-15, "{x} -> {y}");
        assert!((y / lsb - (y / lsb).round()).abs() < 1e-9);
    }
    assert_eq!(s.sample(1e6), 10.0);
    assert_eq!(s.sample(-1e6), -10.0);
}

#[test]
fn gain_and_delay_are_applied() {
    let p = SensorParams {
        gain: 2.0,
        delay: 3,
        ..SensorParams::IDEAL
    };
    let mut s = Sensor::new(p, 0);
    let out: Vec<f64> = (1..=8).map(|k| s.sample(k as f64)).collect();
    assert_eq!(out, vec![0.0, 0.0, 0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
    let mut line = DelayLine::new(64);
    let out: Vec<f64> = (0..130).map(|k| line.push(k as f64)).collect();
    assert_eq!(out[63], 0.0);
    assert_eq!(out[64], 0.0);
    assert_eq!(out[129], 65.0);
}

#[test]
fn the_same_seed_gives_the_same_noise() {
    let (mut a, mut b, mut c) = (Rng::new(7), Rng::new(7), Rng::new(8));
    let va: Vec<u64> = (0..100).map(|_| a.next_u64()).collect();
    let vb: Vec<u64> = (0..100).map(|_| b.next_u64()).collect();
    let vc: Vec<u64> = (0..100).map(|_| c.next_u64()).collect();
    assert_eq!(va, vb);
    assert_ne!(va, vc);
}
