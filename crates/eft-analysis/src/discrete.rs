//! The exact sampled-data form of digital and mixed timing: the plant over one controller
//! period under held volts, `x[k+1] = Phi x[k] + Gamma held[k]`, and the closed loop with
//! the computation-delay line as extra states.

use faer::Mat;

use super::model::{HISTORY, LinearModel};

/// `e^(A t)` by scaling and squaring of a degree-18 Taylor series: with `|A t| / 2^s`
/// below 1/2 the truncation is below 1e-20, so the result is exact to rounding.
pub fn expm(a: &Mat<f64>, t: f64) -> Mat<f64> {
    let n = a.nrows();
    let norm = (0..n)
        .map(|i| (0..n).map(|j| (a[(i, j)] * t).abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut squarings = 0u32;
    let mut scale = t;
    while norm * (scale / t) > 0.5 && squarings < 60 {
        squarings += 1;
        scale = t / f64::from(2u32).powi(squarings as i32);
    }
    let x = a * faer::Scale(scale);
    let mut term = Mat::<f64>::identity(n, n);
    let mut sum = Mat::<f64>::identity(n, n);
    for k in 1..=18 {
        term = &term * &x * faer::Scale(1.0 / f64::from(k));
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

/// `Phi = e^(A T)` and `Gamma = int_0^T e^(A s) ds B_held` of the plant under held volts,
/// from the exponential of the block matrix `[[A, B], [0, 0]]`. With an inner force loop
/// at M times the rate, the map of one controller period composes M inner periods, each
/// holding `reference - CF F`: `Phi = (Phi_h + Gamma_h K)^M`, `Gamma = sum (..)^i Gamma_h`.
pub fn held_map(model: &LinearModel) -> (Mat<f64>, Mat<f64>) {
    let m = model.force_loop_multiple.max(1);
    if m == 1 {
        return plant_map(model, model.period);
    }
    let (phi_h, gamma_h) = plant_map(model, model.period / m as f64);
    let step = &phi_h + &gamma_h * &model.inner_feedback;
    let mut phi = Mat::<f64>::identity(step.nrows(), step.ncols());
    let mut gamma = Mat::<f64>::zeros(gamma_h.nrows(), gamma_h.ncols());
    for _ in 0..m {
        gamma = &step * &gamma + &gamma_h;
        phi = &step * &phi;
    }
    (phi, gamma)
}

/// `e^(A t)` and `int_0^t e^(A s) ds B_held` of the plant under held volts.
fn plant_map(model: &LinearModel, period: f64) -> (Mat<f64>, Mat<f64>) {
    let (n, m) = (model.states(), model.masses);
    let mut big = Mat::<f64>::zeros(n + m, n + m);
    for i in 0..n {
        for j in 0..n {
            big[(i, j)] = model.a[(i, j)];
        }
        for j in 0..m {
            big[(i, n + j)] = model.b_held[(i, j)];
        }
    }
    let e = expm(&big, period);
    let phi = Mat::from_fn(n, n, |i, j| e[(i, j)]);
    let gamma = Mat::from_fn(n, m, |i, j| e[(i, n + j)]);
    (phi, gamma)
}

/// The closed sampled loop with the delay line and the controller's memory: state
/// `[x; q_1 .. q_d; h_1 .. h_H]`, `q_j` the volts computed `j` periods ago (so `held[k] =
/// q_d[k]`, or the fresh volts when `d = 0`) and `h_j` the plant state `j` samples ago
/// (kept only when the controller remembers past samples: the polynomial predictor).
pub fn closed_loop(model: &LinearModel) -> Mat<f64> {
    let (phi, gamma) = held_map(model);
    let (n, m, d) = (model.states(), model.masses, model.delay);
    let memory = if model.c_past.iter().any(|c| c.norm_max() > 0.0) {
        HISTORY
    } else {
        0
    };
    let (q0, h0) = (n, n + d * m);
    let size = h0 + memory * n;
    let mut cl = Mat::<f64>::zeros(size, size);
    // The fresh volts as a row block over the whole state.
    let mut volts = Mat::<f64>::zeros(m, size);
    for i in 0..m {
        for j in 0..n {
            volts[(i, j)] = model.c_volts[(i, j)];
        }
        for (lag, c) in model.c_past.iter().take(memory).enumerate() {
            for j in 0..n {
                volts[(i, h0 + lag * n + j)] = c[(i, j)];
            }
        }
    }
    for i in 0..n {
        for j in 0..n {
            cl[(i, j)] = phi[(i, j)];
        }
    }
    if d == 0 {
        let gv = &gamma * &volts;
        for i in 0..n {
            for j in 0..size {
                cl[(i, j)] += gv[(i, j)];
            }
        }
    } else {
        for i in 0..n {
            for j in 0..m {
                cl[(i, q0 + (d - 1) * m + j)] = gamma[(i, j)];
            }
        }
        for i in 0..m {
            for j in 0..size {
                cl[(q0 + i, j)] = volts[(i, j)];
            }
        }
        for stage in 1..d {
            for i in 0..m {
                cl[(q0 + stage * m + i, q0 + (stage - 1) * m + i)] = 1.0;
            }
        }
    }
    for lag in 0..memory {
        for j in 0..n {
            let from = if lag == 0 { j } else { h0 + (lag - 1) * n + j };
            cl[(h0 + lag * n + j, from)] = 1.0;
        }
    }
    cl
}
