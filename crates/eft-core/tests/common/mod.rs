//! Helpers shared by the integration tests: the shipped record, runs collected into
//! vectors, and the tracking metrics of docs/model.md written out independently.
#![allow(dead_code, unreachable_pub)]

use eft_core::{Command, Config, Sample, Simulation};

/// `records/elcentro.csv` in m/s^2 (its column is in g) and its interval.
pub fn elcentro() -> (f64, Vec<f64>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../records/elcentro.csv");
    let text = std::fs::read_to_string(path).expect("records/elcentro.csv");
    let mut t = Vec::new();
    let mut a = Vec::new();
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let mut cols = line.split(',');
        t.push(cols.next().unwrap().trim().parse::<f64>().unwrap());
        a.push(cols.next().unwrap().trim().parse::<f64>().unwrap() * eft_core::G);
    }
    (t[1] - t[0], a)
}

/// Run `steps` controller periods and collect the samples.
pub fn run<const N: usize, C: Command<N>>(
    config: &Config<N>,
    command: C,
    steps: usize,
) -> Vec<Sample<N>> {
    let mut sim = Simulation::new(config, command).expect("valid config");
    (0..steps)
        .map(|_| sim.step().expect("no divergence"))
        .collect()
}

pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

pub fn std(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

/// Normalised error 100 std(m - t) / std(t) (%).
pub fn normalised_error(measured: &[f64], target: &[f64]) -> f64 {
    let e: Vec<f64> = measured.iter().zip(target).map(|(m, t)| m - t).collect();
    100.0 * std(&e) / std(target)
}

/// Peak error 100 max|m - t| / max|t| (%).
pub fn peak_error(measured: &[f64], target: &[f64]) -> f64 {
    let e = measured
        .iter()
        .zip(target)
        .map(|(m, t)| (m - t).abs())
        .fold(0.0, f64::max);
    100.0 * e / target.iter().map(|t| t.abs()).fold(0.0, f64::max)
}

/// Lag (in samples, measured behind target positive) maximising the cross-correlation.
pub fn delay_samples(measured: &[f64], target: &[f64], max_lag: usize) -> usize {
    let n = measured.len().min(target.len());
    (0..=max_lag)
        .map(|lag| {
            let c: f64 = (0..n - lag).map(|i| measured[i + lag] * target[i]).sum();
            (lag, c)
        })
        .fold((0, f64::MIN), |best, x| if x.1 > best.1 { x } else { best })
        .0
}

/// Amplitude and phase of `y` at circular frequency `w` by least squares over `t`:
/// y ~ a sin(w t) + b cos(w t); returns the complex amplitude (a, b) as (re, im) of
/// y = Im{(a + i b) e^{i w t}}.
pub fn sine_fit(t: &[f64], y: &[f64], w: f64) -> (f64, f64) {
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (ti, yi) in t.iter().zip(y) {
        let (s, c) = (w * ti).sin_cos();
        ss += s * s;
        sc += s * c;
        cc += c * c;
        ys += yi * s;
        yc += yi * c;
    }
    let det = ss * cc - sc * sc;
    ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det)
}

/// Collect one channel of actuator/mass `i`.
pub fn channel<const N: usize>(
    samples: &[Sample<N>],
    f: impl Fn(&Sample<N>) -> [f64; N],
    i: usize,
) -> Vec<f64> {
    samples.iter().map(|s| f(s)[i]).collect()
}
