//! The expected (base-excited) response of the paper's specimen against the exact solution
//! quoted in records/README.md, and RK4's order of convergence against a closed form.

use crate::common;

use eft_core::offline::expected_response;
use eft_core::{Record, Structure};

#[test]
fn el_centro_peak_matches_the_exact_solution() {
    let (dt, accel) = common::elcentro();
    let rate = 4096.0;
    let n = (31.2 * rate) as usize;
    let (mut x, mut v, mut a) = (vec![[0.0]; n], vec![[0.0]; n], vec![[0.0]; n]);
    let record = Record {
        dt,
        samples: &accel,
    };
    expected_response(
        &Structure::paper_specimen(),
        &record,
        1.0 / rate,
        1,
        &mut x,
        &mut v,
        &mut a,
    )
    .unwrap();
    let (k, peak) = x
        .iter()
        .enumerate()
        .map(|(k, x)| (k, x[0].abs()))
        .fold((0, 0.0), |b, y| if y.1 > b.1 { y } else { b });
    let t = k as f64 / rate;
    // Exact: 6.86076 mm at 5.6957 s; peak relative velocity about 0.233 m/s.
    assert!(
        (peak * 1e3 - 6.86076).abs() / 6.86076 < 5e-4,
        "peak {} mm",
        peak * 1e3
    );
    assert!((t - 5.6957).abs() < 0.003, "peak at {t} s");
    let vpk = v.iter().map(|v| v[0].abs()).fold(0.0, f64::max);
    assert!((vpk - 0.233).abs() < 0.002, "peak velocity {vpk}");
}

/// Relative displacement of a damped SDOF starting at rest under a constant ground
/// acceleration `ag`: x = -(ag / w^2) (1 - e^{-zeta w t} (cos wd t + zeta/sqrt(1-zeta^2) sin wd t)).
fn step_response(m: f64, k: f64, c: f64, ag: f64, t: f64) -> f64 {
    let w = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let decay = (-zeta * w * t).exp();
    -(ag / (w * w))
        * (1.0 - decay * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
}

#[test]
fn rk4_converges_with_order_four() {
    let s = Structure::paper_specimen();
    let samples = vec![1.0; 400];
    let record = Record {
        dt: 0.01,
        samples: &samples,
    };
    let t_end = 1.0;
    let exact = step_response(7940.0, 11.8e6, 12.2e3, 1.0, t_end);
    let mut errors = Vec::new();
    for substeps in [4usize, 8, 16, 32] {
        // Output every 0.01 s, RK4 with `substeps` steps in between.
        let n = 101;
        let (mut x, mut v, mut a) = (vec![[0.0]; n], vec![[0.0]; n], vec![[0.0]; n]);
        expected_response(&s, &record, 0.01, substeps, &mut x, &mut v, &mut a).unwrap();
        errors.push((x[100][0] - exact).abs());
    }
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!(
            (13.0..19.0).contains(&ratio),
            "error ratio {ratio} (errors {errors:?})"
        );
    }
}
