//! Amplitude spectra of the command and measured force and their ratio (the paper's
//! Figs. 6c and 10c), by FFT.
//!
//! Scaling: the single-sided amplitude spectrum of `x_n w_n` (window `w`), divided by the
//! window's coherent gain `sum w / N`, so that a sine of amplitude `A` centred on a bin
//! reads `A` whatever the window:
//!
//! ```text
//! A_k = 2 |X_k| / sum w     (0 < k < N/2),      A_0 = |X_0| / sum w,  A_{N/2} = |X_{N/2}| / sum w
//! ```
//!
//! with `X_k = sum_n w_n x_n exp(-2 pi i k n / N)` and bin `k` at `k / (N dt)` Hz. With
//! the rectangular window Parseval's theorem reads `mean(x^2) = A_0^2 + sum_k A_k^2 / 2`
//! (the Nyquist bin, for even N, counted like the DC bin).

use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;

/// The taper applied before the FFT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Window {
    /// No taper (exact Parseval, but leakage from a non-periodic signal).
    Rectangular,
    /// Periodic Hann, `0.5 (1 - cos(2 pi n / N))`: low leakage, coherent gain 1/2.
    Hann,
}

impl Window {
    /// The window's `n` samples.
    pub fn samples(self, n: usize) -> Vec<f64> {
        match self {
            Window::Rectangular => vec![1.0; n],
            Window::Hann => (0..n)
                .map(|i| 0.5 * (1.0 - (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()))
                .collect(),
        }
    }
}

/// A single-sided amplitude spectrum.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spectrum {
    /// Frequency of each bin (Hz), `k / (N dt)` for `k = 0..=N/2`.
    pub freq_hz: Vec<f64>,
    /// Amplitude of each bin, in the signal's unit (a sine of amplitude A reads A).
    pub amplitude: Vec<f64>,
}

/// The single-sided amplitude spectrum of `x` sampled at `dt` (s), tapered by `window`
/// (see the [module documentation](self) for the scaling). Empty for fewer than 2 samples.
pub fn amplitude_spectrum(x: &[f64], dt: f64, window: Window) -> Spectrum {
    let n = x.len();
    if n < 2 || dt.is_nan() || dt <= 0.0 {
        return Spectrum::default();
    }
    let w = window.samples(n);
    let gain: f64 = w.iter().sum();
    let mut buf: Vec<Complex64> = x
        .iter()
        .zip(&w)
        .map(|(xi, wi)| Complex64::new(xi * wi, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let half = n / 2;
    let df = 1.0 / (n as f64 * dt);
    let amplitude = (0..=half)
        .map(|k| {
            // DC and (for even N) Nyquist have no mirror bin to fold in.
            let single = k == 0 || (n % 2 == 0 && k == half);
            let scale = if single { 1.0 } else { 2.0 };
            scale * buf[k].norm() / gain
        })
        .collect();
    Spectrum {
        freq_hz: (0..=half).map(|k| k as f64 * df).collect(),
        amplitude,
    }
}

/// Spectra of the command and the measured force and their amplitude ratio.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForceSpectra {
    /// Frequency of each bin (Hz).
    pub freq_hz: Vec<f64>,
    /// Amplitude of the command force f_cmd (N).
    pub command: Vec<f64>,
    /// Amplitude of the measured force F (N).
    pub measured: Vec<f64>,
    /// `measured / command` per bin; NaN where the command has under 1e-3 of its peak
    /// amplitude (the ratio of two noise floors means nothing).
    pub ratio: Vec<f64>,
}

/// Hann-windowed spectra of `command` and `measured` (same `dt`, the shorter length) and
/// their ratio, as in Figs. 6c and 10c.
pub fn force_spectra(command: &[f64], measured: &[f64], dt: f64) -> ForceSpectra {
    let n = command.len().min(measured.len());
    let c = amplitude_spectrum(&command[..n], dt, Window::Hann);
    let m = amplitude_spectrum(&measured[..n], dt, Window::Hann);
    let floor = 1e-3 * c.amplitude.iter().copied().fold(0.0, f64::max);
    let ratio = c
        .amplitude
        .iter()
        .zip(&m.amplitude)
        .map(|(&ci, &mi)| if ci > floor { mi / ci } else { f64::NAN })
        .collect();
    ForceSpectra {
        freq_hz: c.freq_hz,
        command: c.amplitude,
        measured: m.amplitude,
        ratio,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn sine(n: usize, dt: f64, f: f64, a: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| a * (2.0 * PI * f * i as f64 * dt + phase).sin())
            .collect()
    }

    #[test]
    fn a_bin_centred_sine_reads_its_amplitude_in_its_bin() {
        let (n, dt) = (4096, 1.0 / 1024.0);
        let df = 1.0 / (n as f64 * dt);
        for window in [Window::Rectangular, Window::Hann] {
            let x = sine(n, dt, 100.0 * df, 3.5, 0.3);
            let s = amplitude_spectrum(&x, dt, window);
            let (k, peak) = s
                .amplitude
                .iter()
                .enumerate()
                .fold((0, 0.0), |b, (k, &a)| if a > b.1 { (k, a) } else { b });
            assert_eq!(k, 100);
            assert!((s.freq_hz[k] - 100.0 * df).abs() < 1e-12);
            assert!((peak - 3.5).abs() < 1e-9, "{window:?}: {peak}");
        }
    }

    #[test]
    fn hann_half_bin_scalloping_matches_its_closed_form() {
        // Hann's transform at an offset of d bins, over its peak: sinc(d) / (1 - d^2);
        // at d = 1/2 that is (2/pi) / (3/4) = 0.8488.
        let (n, dt) = (8192, 1e-3);
        let df = 1.0 / (n as f64 * dt);
        let x = sine(n, dt, 200.5 * df, 1.0, 0.0);
        let s = amplitude_spectrum(&x, dt, Window::Hann);
        let expected = (2.0 / PI) / 0.75;
        assert!(
            (s.amplitude[200] - expected).abs() < 2e-3,
            "{}",
            s.amplitude[200]
        );
        assert!(
            (s.amplitude[201] - expected).abs() < 2e-3,
            "{}",
            s.amplitude[201]
        );
    }

    #[test]
    fn parseval_holds_for_the_rectangular_window() {
        // A deterministic broadband signal (no special structure): mean square in time
        // against the sum over the single-sided spectrum.
        for n in [1000, 1001] {
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    let t = i as f64;
                    (0.37 * t).sin() + 0.5 * (1.91 * t * t / n as f64).cos() + 0.2
                })
                .collect();
            let s = amplitude_spectrum(&x, 0.01, Window::Rectangular);
            let mean_sq = x.iter().map(|v| v * v).sum::<f64>() / n as f64;
            let half = n / 2;
            let sum: f64 = s
                .amplitude
                .iter()
                .enumerate()
                .map(|(k, a)| {
                    if k == 0 || (n % 2 == 0 && k == half) {
                        a * a
                    } else {
                        a * a / 2.0
                    }
                })
                .sum();
            assert!(
                (sum - mean_sq).abs() < 1e-12 * mean_sq,
                "{sum} vs {mean_sq}"
            );
        }
    }

    #[test]
    fn dc_reads_the_mean() {
        let x = vec![2.25; 64];
        let s = amplitude_spectrum(&x, 0.1, Window::Rectangular);
        assert!((s.amplitude[0] - 2.25).abs() < 1e-12);
        assert!(s.amplitude[1..].iter().all(|a| *a < 1e-12));
        assert!((s.freq_hz[1] - 1.0 / 6.4).abs() < 1e-12);
        // Hann spreads a constant over bins 0 and 1 (its transform is N/2 at 0 and
        // -N/4 at +-1), and the coherent-gain scaling still reads the mean at DC.
        let h = amplitude_spectrum(&x, 0.1, Window::Hann);
        assert!((h.amplitude[0] - 2.25).abs() < 1e-12);
        assert!((h.amplitude[1] - 2.25).abs() < 1e-12);
        assert!(h.amplitude[2..].iter().all(|a| *a < 1e-12));
    }

    #[test]
    fn the_ratio_of_a_halved_lagged_sine_is_one_half() {
        let (n, dt) = (2048, 1.0 / 512.0);
        let df = 1.0 / (n as f64 * dt);
        let c = sine(n, dt, 40.0 * df, 1000.0, 0.0);
        let m = sine(n, dt, 40.0 * df, 500.0, -0.7);
        let s = force_spectra(&c, &m, dt);
        assert!((s.ratio[40] - 0.5).abs() < 1e-9);
        // Bins far from the tone are below the floor: NaN, not noise over noise.
        assert!(s.ratio[400].is_nan());
    }

    #[test]
    fn too_short_a_signal_gives_an_empty_spectrum() {
        assert_eq!(
            amplitude_spectrum(&[1.0], 0.1, Window::Hann),
            Spectrum::default()
        );
    }
}
