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

use rustfft::FftPlannerScalar;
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
    // The scalar planner: the same sums on every machine (the AVX one is compiled for the
    // delay correlation of eft-lab, whose rounding does not reach an output).
    FftPlannerScalar::new()
        .plan_fft_forward(n)
        .process(&mut buf);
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
