//! Tracking metrics (docs/model.md, after the real-time hybrid simulation benchmark)
//! and the Fourier amplitude ratio around the natural frequency.

use serde::{Deserialize, Serialize};

/// How well a measured signal follows its target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    /// Lag maximising the cross-correlation (ms; positive = measured behind target).
    pub delay_ms: f64,
    /// 100 std(m - t) / std(t) (%).
    pub normalised_error_pct: f64,
    /// 100 max|m - t| / max|t| (%).
    pub peak_error_pct: f64,
}

/// All three tracking metrics of `measured` against `target`, sampled at `dt`, searching
/// lags up to `max_lag_s` either way.
pub fn tracking(measured: &[f64], target: &[f64], dt: f64, max_lag_s: f64) -> Tracking {
    let max_lag = (max_lag_s / dt).round() as usize;
    Tracking {
        delay_ms: delay_samples(measured, target, max_lag) as f64 * dt * 1e3,
        normalised_error_pct: normalised_error(measured, target),
        peak_error_pct: peak_error(measured, target),
    }
}

/// The evaluation criteria J1-J3 of the real-time hybrid simulation benchmark (Silva et
/// al., 2020) for one tracking pair, in the benchmark's own units.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RthsCriteria {
    /// J1: the lag of maximum cross-correlation in samples times dt (s; positive =
    /// measured behind target).
    pub j1_s: f64,
    /// J2: `100 sigma(e) / sigma(target)` with `e = measured - target` (%).
    pub j2_pct: f64,
    /// J3: `100 max|e| / max|target|` (%).
    pub j3_pct: f64,
}

/// J1-J3 of `measured` against `target` sampled at `dt`, J1 searched over lags up to
/// `max_lag_s` either way (the same lags as [`tracking`]).
pub fn rths_criteria(measured: &[f64], target: &[f64], dt: f64, max_lag_s: f64) -> RthsCriteria {
    let max_lag = (max_lag_s / dt).round() as usize;
    RthsCriteria {
        j1_s: delay_samples(measured, target, max_lag) as f64 * dt,
        j2_pct: normalised_error(measured, target),
        j3_pct: peak_error(measured, target),
    }
}

impl RthsCriteria {
    /// The criteria of metrics already computed: the same definitions, J1 in seconds from
    /// the delay in whole samples of `dt` (ms).
    pub fn from_tracking(t: &Tracking, dt: f64) -> Self {
        RthsCriteria {
            j1_s: (t.delay_ms * 1e-3 / dt).round() * dt,
            j2_pct: t.normalised_error_pct,
            j3_pct: t.peak_error_pct,
        }
    }
}

fn std_dev(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    if n == 0.0 {
        return 0.0;
    }
    let mean = x.clone().sum::<f64>() / n;
    (x.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt()
}

/// Normalised error 100 std(m - t) / std(t) (%); NaN when the target is constant.
pub fn normalised_error(measured: &[f64], target: &[f64]) -> f64 {
    let n = measured.len().min(target.len());
    let e = (0..n).map(|i| measured[i] - target[i]);
    let s = std_dev(target[..n].iter().copied());
    if s > 0.0 {
        100.0 * std_dev(e) / s
    } else {
        f64::NAN
    }
}

/// Peak error 100 max|m - t| / max|t| (%); NaN when the target is zero.
pub fn peak_error(measured: &[f64], target: &[f64]) -> f64 {
    let n = measured.len().min(target.len());
    let e = (0..n)
        .map(|i| (measured[i] - target[i]).abs())
        .fold(0.0, f64::max);
    let t = target[..n].iter().map(|v| v.abs()).fold(0.0, f64::max);
    if t > 0.0 { 100.0 * e / t } else { f64::NAN }
}

/// The lag in samples (`-max_lag..=max_lag`) maximising `sum m[i + lag] t[i]`.
///
/// Long signals are correlated through an FFT (O(n log n) instead of O(n lags)); the
/// lags whose FFT value is within rounding of the best are then summed directly, so the
/// answer is the direct scan's, bit for bit, on every machine.
pub fn delay_samples(measured: &[f64], target: &[f64], max_lag: usize) -> i64 {
    let n = measured.len().min(target.len());
    let (m, t) = (&measured[..n], &target[..n]);
    let max_lag = max_lag.min(n.saturating_sub(1)) as i64;
    let lags = -max_lag..=max_lag;
    // Below about a million multiply-adds the direct scan is as fast as planning an FFT.
    if (n as u64) * (2 * max_lag as u64 + 1) < 1 << 20 {
        return best_lag(lags.map(|lag| (lag, correlation(m, t, lag))));
    }
    let fft_corr = fft_correlation(m, t, max_lag as usize);
    let best = fft_corr
        .iter()
        .map(|&(_, c)| c)
        .fold(f64::NEG_INFINITY, f64::max);
    // The FFT's rounding is a few ulps of |m| |t|; anything within 1e-9 of that of the best
    // is a candidate, summed exactly.
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let slack = 1e-9 * norm(m) * norm(t);
    let candidates = fft_corr
        .iter()
        .filter(|&&(_, c)| c >= best - slack)
        .map(|&(lag, _)| (lag, correlation(m, t, lag)));
    best_lag(candidates)
}

/// `sum m[i + lag] t[i]`, summed directly in index order.
fn correlation(m: &[f64], t: &[f64], lag: i64) -> f64 {
    let n = m.len();
    let mut c = 0.0;
    if lag >= 0 {
        let l = lag as usize;
        for i in 0..n.saturating_sub(l) {
            c += m[i + l] * t[i];
        }
    } else {
        let l = (-lag) as usize;
        for i in 0..n.saturating_sub(l) {
            c += m[i] * t[i + l];
        }
    }
    c
}

/// The largest correlation; ties go to the smaller |lag|, then to the earlier lag.
fn best_lag(scan: impl Iterator<Item = (i64, f64)>) -> i64 {
    let mut best = (0i64, f64::NEG_INFINITY);
    for (lag, c) in scan {
        if c > best.1 || (c == best.1 && lag.abs() < best.0.abs()) {
            best = (lag, c);
        }
    }
    best.0
}

/// `(lag, correlation)` for every lag in `-max_lag..=max_lag`, by a zero-padded FFT
/// (padding to `n + max_lag` keeps the circular wrap out of those lags).
fn fft_correlation(m: &[f64], t: &[f64], max_lag: usize) -> Vec<(i64, f64)> {
    use rustfft::FftPlanner;
    use rustfft::num_complex::Complex64;
    let len = (m.len() + max_lag).next_power_of_two();
    let mut planner = FftPlanner::new();
    let (forward, inverse) = (planner.plan_fft_forward(len), planner.plan_fft_inverse(len));
    let padded = |v: &[f64]| {
        let mut b = vec![Complex64::new(0.0, 0.0); len];
        b.iter_mut().zip(v).for_each(|(z, &x)| z.re = x);
        b
    };
    let (mut fm, mut ft) = (padded(m), padded(t));
    forward.process(&mut fm);
    forward.process(&mut ft);
    fm.iter_mut().zip(&ft).for_each(|(a, b)| *a *= b.conj());
    inverse.process(&mut fm);
    let scale = 1.0 / len as f64;
    let max_lag = max_lag as i64;
    (-max_lag..=max_lag)
        .map(|lag| {
            let k = if lag >= 0 {
                lag as usize
            } else {
                len - (-lag) as usize
            };
            (lag, fm[k].re * scale)
        })
        .collect()
}

/// Ratio of the Fourier amplitudes of `measured` and `target` over the DFT bins in
/// `[f_lo, f_hi]` Hz: sqrt(sum |M(f)|^2 / sum |T(f)|^2). 1 means the band is delivered.
///
/// Both spectra come from one complex FFT of `measured + i target` (O(n log n), whatever
/// the band's width: the band holds `0.2 fn n dt` bins, so bin by bin the cost grew with
/// the square of the record's length). rustfft's scalar planner, not its SIMD one, so the
/// sums are the same on every x86-64 machine.
pub fn band_amplitude_ratio(
    measured: &[f64],
    target: &[f64],
    dt: f64,
    f_lo: f64,
    f_hi: f64,
) -> f64 {
    use rustfft::FftPlannerScalar;
    use rustfft::num_complex::Complex64;
    let n = measured.len().min(target.len());
    if n < 2 {
        return f64::NAN;
    }
    let df = 1.0 / (n as f64 * dt);
    let (k0, k1) = ((f_lo / df).ceil() as usize, (f_hi / df).floor() as usize);
    let lo = k0.max(1);
    // Bins above n/2 mirror those below; the band never reaches them in practice.
    let hi = k1.max(lo).min(n / 2);
    let mut z: Vec<Complex64> = measured[..n]
        .iter()
        .zip(&target[..n])
        .map(|(&m, &t)| Complex64::new(m, t))
        .collect();
    FftPlannerScalar::new().plan_fft_forward(n).process(&mut z);
    // For real m and t: M_k = (Z_k + conj Z_{n-k}) / 2, T_k = (Z_k - conj Z_{n-k}) / 2i.
    let (mut em, mut et) = (0.0, 0.0);
    for k in lo..=hi {
        let (zk, zn) = (z[k], z[(n - k) % n].conj());
        em += ((zk + zn) * 0.5).norm_sqr();
        et += ((zk - zn) * 0.5).norm_sqr();
    }
    if et > 0.0 { (em / et).sqrt() } else { f64::NAN }
}
