//! The real-time hybrid simulation benchmark's J1-J3 on small examples computed by hand, and the
//! band amplitude ratio against its definition, bin by bin.

use eft_lab::metrics::{RthsCriteria, band_amplitude_ratio, rths_criteria, tracking};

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

/// Direct scan over every lag: the definition, written out again.
fn scan(measured: &[f64], target: &[f64], max_lag: i64) -> i64 {
    let n = measured.len() as i64;
    let mut best = (0i64, f64::NEG_INFINITY);
    for lag in -max_lag..=max_lag {
        let c: f64 = (0..n)
            .filter(|i| (0..n).contains(&(i + lag)))
            .map(|i| measured[(i + lag) as usize] * target[i as usize])
            .sum();
        if c > best.1 || (c == best.1 && lag.abs() < best.0.abs()) {
            best = (lag, c);
        }
    }
    best.0
}

#[test]
fn long_signals_take_the_fft_path_and_find_the_same_lag_as_the_direct_scan() {
    // 30,000 samples and +-600 lags (36 M multiply-adds) go through the FFT. Band-limited
    // noise (a sum of sines with seeded phases) delayed by a known number of samples, and
    // a delayed signal with added noise, against the direct scan of the definition.
    let n = 30_000;
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let phases: Vec<f64> = (0..40).map(|_| std::f64::consts::TAU * uniform()).collect();
    let signal = |k: i64| -> f64 {
        let t = k as f64 * 2.5e-4;
        phases
            .iter()
            .enumerate()
            .map(|(j, p)| ((j as f64 + 1.0) * 1.7 * t * std::f64::consts::TAU + p).sin())
            .sum()
    };
    for delay in [0_i64, 1, 37, -5, -418, 599] {
        let target: Vec<f64> = (0..n).map(signal).collect();
        let measured: Vec<f64> = (0..n)
            .map(|k| signal(k - delay) + 0.3 * (uniform() - 0.5))
            .collect();
        let found = eft_lab::metrics::delay_samples(&measured, &target, 600);
        assert_eq!(found, delay, "delay {delay}");
        assert_eq!(found, scan(&measured, &target, 600), "delay {delay}");
    }
}

/// `sqrt(sum |X_k|^2)` over bins `lo..=hi` of the DFT of `x` zero-padded to `len` points,
/// each bin summed directly: the definition.
fn band_energy(x: &[f64], len: usize, lo: usize, hi: usize) -> f64 {
    let mut e = 0.0;
    for k in lo..=hi {
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let w = -2.0 * std::f64::consts::PI * ((k * i) % len) as f64 / len as f64;
            re += v * w.cos();
            im += v * w.sin();
        }
        e += re * re + im * im;
    }
    e.sqrt()
}

#[test]
fn the_band_ratio_is_the_ratio_of_the_band_amplitudes() {
    // 6 Hz on a bin of a 4 s record at 256 Hz (1024 samples, df = 0.25 Hz), 2 Hz and
    // 15 Hz outside the band; then lengths that are zero-padded to the next power of two
    // (1000 and 1001 to 1024, 600 to 1024: a third of the bins are padding).
    let dt = 1.0 / 256.0;
    for n in [1024usize, 1000, 1001, 600] {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let s = |f: f64, a: f64| -> Vec<f64> {
            t.iter()
                .map(|t| a * (2.0 * std::f64::consts::PI * f * t).sin())
                .collect()
        };
        let target: Vec<f64> = s(6.0, 1.0)
            .iter()
            .zip(s(2.0, 3.0))
            .map(|(a, b)| a + b)
            .collect();
        let measured: Vec<f64> = s(6.0, 0.4)
            .iter()
            .zip(s(15.0, 2.0))
            .map(|(a, b)| a + b)
            .collect();
        let got = band_amplitude_ratio(&measured, &target, dt, 5.4, 6.6);
        let len = n.next_power_of_two();
        let df = 1.0 / (len as f64 * dt);
        let (lo, hi) = ((5.4 / df).ceil() as usize, (6.6 / df).floor() as usize);
        let want = band_energy(&measured, len, lo, hi) / band_energy(&target, len, lo, hi);
        assert!((got - want).abs() <= 1e-12 * want, "n {n}: {got} vs {want}");
        if n == 1024 {
            // On a bin, the band holds the 6 Hz line only: the amplitude ratio 0.4.
            assert!((got - 0.4).abs() < 1e-12, "{got}");
        }
    }
}

#[test]
fn a_long_record_takes_phases_and_gives_the_band_ratio_of_the_definition() {
    // 200,000 samples at 1024 Hz pad to 262,144 points: four phases of BAND_FFT_POINTS,
    // gathered in one group.
    assert_eq!(262_144 / eft_lab::metrics::BAND_FFT_POINTS, 4);
    check_band_ratio(200_000, 1.0 / 1024.0, 5.8, 6.4);
}

#[test]
fn a_longer_record_takes_several_groups_of_phases_and_gives_the_same_definition() {
    // 1,100,000 samples at 4096 Hz pad to 2^21 points: 32 phases, gathered in 4 groups of
    // BAND_PHASE_GROUP. A narrow band keeps the direct sums short.
    let phases = (1usize << 21) / eft_lab::metrics::BAND_FFT_POINTS;
    assert_eq!(phases / eft_lab::metrics::BAND_PHASE_GROUP, 4);
    check_band_ratio(1_100_000, 1.0 / 4096.0, 6.0, 6.02);
}

/// Two tones and a chirp-like sum of `n` samples at `dt`, and a scaled copy with a tone
/// added: `band_amplitude_ratio` over `[f_lo, f_hi]` against the bins summed directly.
fn check_band_ratio(n: usize, dt: f64, f_lo: f64, f_hi: f64) {
    let tau = std::f64::consts::TAU;
    let target: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            (tau * 6.0 * t).sin() + 0.5 * (tau * 6.3 * t + 0.4).cos() + 2.0 * (tau * 1.5 * t).sin()
        })
        .collect();
    let measured: Vec<f64> = target
        .iter()
        .enumerate()
        .map(|(i, v)| 0.7 * v + 0.2 * (tau * 5.9 * i as f64 * dt).sin())
        .collect();
    let got = band_amplitude_ratio(&measured, &target, dt, f_lo, f_hi);
    let len = n.next_power_of_two();
    let df = 1.0 / (len as f64 * dt);
    let (lo, hi) = ((f_lo / df).ceil() as usize, (f_hi / df).floor() as usize);
    assert!(hi >= lo, "an empty band");
    let want = band_energy(&measured, len, lo, hi) / band_energy(&target, len, lo, hi);
    assert!((got - want).abs() <= 1e-10 * want, "{got} vs {want}");
}
