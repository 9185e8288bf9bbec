//! `offline::sdof_exact_response` against closed-form responses and the exact El Centro
//! peak of records/README.md.

use eft_core::offline::sdof_exact_response;

const M: f64 = 7940.0;
const K: f64 = 11.8e6;
const C: f64 = 12.2e3;

#[test]
fn constant_base_acceleration_gives_the_closed_form_step_response() {
    // ag = a0 for t >= 0: x(t) = -(a0/w^2) (1 - e^{-z w t} (cos wd t + z/sqrt(1-z^2) sin wd t)).
    let a0 = 1.5;
    let dt = 1.0 / 1000.0;
    let n = 2001;
    let accel = vec![a0; n];
    let (mut x, mut v) = (vec![0.0; n], vec![0.0; n]);
    sdof_exact_response(M, K, C, &accel, dt, &mut x, &mut v).unwrap();
    let w = (K / M).sqrt();
    let z = C / (2.0 * (K * M).sqrt());
    let wd = w * (1.0 - z * z).sqrt();
    let scale = a0 / (w * w);
    for (k, (xk, vk)) in x.iter().zip(&v).enumerate() {
        let t = k as f64 * dt;
        let e = (-z * w * t).exp();
        let exact_x =
            -scale * (1.0 - e * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()));
        // x' = -(a0/w^2) e^{-z w t} (w^2/wd) sin wd t.
        let exact_v = -scale * e * (w * w / wd) * (wd * t).sin();
        assert!(
            (xk - exact_x).abs() <= 1e-12 * scale,
            "x at {t}: {xk} vs {exact_x}"
        );
        assert!(
            (vk - exact_v).abs() <= 1e-12 * scale * w,
            "v at {t}: {vk} vs {exact_v}"
        );
    }
}

#[test]
fn ramp_within_one_coarse_interval_is_exact_without_substeps() {
    // ag = r t over one interval of 0.1 s (wn dt = 3.9, far beyond any RK4 step): the
    // particular solution of x'' + 2 z w x' + w^2 x = -r t is -(r/w^2)(t - 2z/w), so
    // x(dt) = -(r/w^2)(dt - 2z/w) + the homogeneous part fixed by x(0) = x'(0) = 0.
    let r = 2.0;
    let dt = 0.1;
    let accel = [0.0, r * dt];
    let (mut x, mut v) = ([0.0; 2], [0.0; 2]);
    sdof_exact_response(M, K, C, &accel, dt, &mut x, &mut v).unwrap();
    let w = (K / M).sqrt();
    let z = C / (2.0 * (K * M).sqrt());
    let wd = w * (1.0 - z * z).sqrt();
    // xp(t) = -(r/w^2)(t - 2z/w); xh = e^{-z w t}(A cos wd t + B sin wd t) with
    // xh(0) = -xp(0) and xh'(0) = -xp'(0).
    let p0 = 2.0 * z * r / (w * w * w);
    let dp0 = -r / (w * w);
    let a = -p0;
    let b = (-dp0 + z * w * a) / wd;
    let e = (-z * w * dt).exp();
    let exact =
        -(r / (w * w)) * (dt - 2.0 * z / w) + e * (a * (wd * dt).cos() + b * (wd * dt).sin());
    assert!(
        (x[1] - exact).abs() <= 1e-12 * exact.abs(),
        "{} vs {exact}",
        x[1]
    );
}

#[test]
fn elcentro_peak_matches_the_exact_value_at_4096_hz() {
    // records/elcentro.csv (g) resampled linearly at 1/4096 s: the sampled peak of the exact
    // solution lies within the sampling error of 6.86076 mm (records/README.md).
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../records/elcentro.csv"
    ))
    .unwrap();
    let (mut t, mut a) = (Vec::new(), Vec::new());
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let mut c = line.split(',').map(|s| s.trim().parse::<f64>().unwrap());
        t.push(c.next().unwrap());
        a.push(c.next().unwrap() * eft_core::G);
    }
    let rec = eft_core::Record {
        dt: t[1] - t[0],
        samples: &a,
    };
    let dt = 1.0 / 4096.0;
    let n = ((t[t.len() - 1] - t[0]) / dt).floor() as usize + 1;
    let accel: Vec<f64> = (0..n).map(|k| rec.at(k as f64 * dt)).collect();
    let (mut x, mut v) = (vec![0.0; n], vec![0.0; n]);
    sdof_exact_response(M, K, C, &accel, dt, &mut x, &mut v).unwrap();
    let (k, peak) = x.iter().enumerate().fold((0, 0.0_f64), |(i, p), (j, y)| {
        if y.abs() > p { (j, y.abs()) } else { (i, p) }
    });
    // Sampling at dt misses the true peak by at most 1/2 w^2 (dt/2)^2 of it: 2.3e-5.
    assert!(
        (peak * 1e3 - 6.86076).abs() / 6.86076 < 3e-5,
        "peak {} mm",
        peak * 1e3
    );
    assert!(
        (k as f64 * dt - 5.6957).abs() < 1e-3,
        "at {} s",
        k as f64 * dt
    );
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let (mut x, mut v) = ([0.0; 3], [0.0; 3]);
    assert!(sdof_exact_response(0.0, K, C, &[0.0; 3], 0.01, &mut x, &mut v).is_err());
    assert!(sdof_exact_response(M, K, C, &[0.0, f64::NAN, 0.0], 0.01, &mut x, &mut v).is_err());
    assert!(sdof_exact_response(M, K, C, &[0.0; 3], 0.0, &mut x, &mut v).is_err());
    assert!(sdof_exact_response(M, K, C, &[0.0; 4], 0.01, &mut x, &mut v).is_err());
}
