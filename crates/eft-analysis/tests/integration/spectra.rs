//! The amplitude spectra and force ratios against closed forms: a bin-centred sine, Hann's
//! half-bin scalloping, Parseval, the mean at DC.
use eft_analysis::spectra::{Spectrum, Window, amplitude_spectrum, force_spectra};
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
