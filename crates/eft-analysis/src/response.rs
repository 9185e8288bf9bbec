//! Frequency responses `F/f_cmd` and `x/f_cmd` per actuator, `C (sI - A)^-1 B + D` by one
//! complex linear solve per frequency, with the digital hold and delay in exact form.
//!
//! The input is the effective force of a ground motion: every actuator is commanded
//! `f_cmd_i = -m_i ag` together (the EFT case), and each output is divided by its own
//! command. Under digital and mixed timing the loop is sampled, and two forms are offered:
//! - [`Method::Sampled`]: exact at the sampling instants (what the simulation records):
//!   `z = e^(sT)`, the plant over a period `Phi, Gamma`, the delay `z^-d`;
//! - [`Method::HoldDelay`]: the continuous plant with the controller through
//!   `ZOH(s) e^(-s d T)`, `ZOH(s) = (1 - e^(-sT)) / (sT)`. It keeps only the fundamental of
//!   the held output and drops the aliases the sampler feeds back, so it differs from the
//!   sampled form as the frequency nears Nyquist (docs/analysis.md quantifies it).

use faer::prelude::*;
use faer::{Mat, c64};

use super::discrete::held_map;
use super::model::LinearModel;
use eft_core::Timing;

/// How a sampled loop is represented in the frequency domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Exact at the sampling instants (`z = e^(sT)`); analog timing ignores it.
    Sampled,
    /// Continuous plant times `ZOH(s) e^(-s d T)` (fundamental only).
    HoldDelay,
}

/// What a response curve measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Actuator force over its command, `F_i / f_cmd_i` (N/N).
    Force,
    /// Displacement over the command, `x_i / f_cmd_i` (m/N).
    Displacement,
}

/// One complex frequency response.
#[derive(Clone, Debug, PartialEq)]
pub struct BodeCurve {
    /// Variant name (e.g. `no-correction`).
    pub label: String,
    /// Actuator (= mass) index.
    pub actuator: usize,
    /// Force or displacement.
    pub quantity: Quantity,
    /// The response at each frequency of [`Bode::freq_hz`].
    pub values: Vec<c64>,
}

/// Frequency responses on a common frequency grid, ready to plot.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Bode {
    /// Frequencies (Hz).
    pub freq_hz: Vec<f64>,
    /// The curves.
    pub curves: Vec<BodeCurve>,
}

/// Most frequencies one analysis evaluates (`eft analyze --points`): each costs a complex
/// solve of the 3N-state loop, so a million already takes minutes.
pub const MAX_POINTS: usize = 1_000_000;

/// `count` frequencies from `lo` to `hi` Hz, logarithmically spaced.
pub fn log_grid(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    if count < 2 {
        return vec![lo];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..count)
        .map(|i| (a + (b - a) * i as f64 / (count - 1) as f64).exp())
        .collect()
}

fn to_complex(m: &Mat<f64>) -> Mat<c64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
}

/// The command fields per unit `-ag` at `s`, per actuator: force `m`, rate `s m`, the
/// expected velocity `s X_e` with `(s^2 + s M^-1 C + M^-1 K) X_e = M^-1 f`, and its rate.
fn command_fields(model: &LinearModel, s: c64) -> [Vec<c64>; 4] {
    let n = model.masses;
    let f: Vec<c64> = model
        .command_masses
        .iter()
        .map(|m| c64::new(*m, 0.0))
        .collect();
    let lhs = Mat::from_fn(n, n, |i, j| {
        let mut v = s * model.m_inv_c[(i, j)] + model.m_inv_k[(i, j)];
        if i == j {
            v += s * s;
        }
        c64::new(v.re, v.im)
    });
    let rhs = Mat::from_fn(n, 1, |i, _| {
        (0..n).map(|j| f[j] * model.m_inv[(i, j)]).sum::<c64>()
    });
    let xe = lhs.partial_piv_lu().solve(&rhs);
    let ve: Vec<c64> = (0..n).map(|i| s * xe[(i, 0)]).collect();
    [
        f.clone(),
        f.iter().map(|v| s * v).collect(),
        ve.clone(),
        ve.iter().map(|v| s * v).collect(),
    ]
}

/// `sum_k M_k u_k` for column maps `M_k` (rows x N) and field vectors `u_k`.
fn apply_fields(maps: &[Mat<f64>; 4], u: &[Vec<c64>; 4]) -> Mat<c64> {
    let rows = maps[0].nrows();
    Mat::from_fn(rows, 1, |r, _| {
        let mut acc = c64::new(0.0, 0.0);
        for (m, uk) in maps.iter().zip(u) {
            for (j, x) in uk.iter().enumerate() {
                acc += *x * m[(r, j)];
            }
        }
        acc
    })
}

/// The state response `X(j 2 pi f)` per unit `-ag`.
pub fn state_response(model: &LinearModel, freq_hz: f64, method: Method) -> Mat<c64> {
    let n = model.states();
    let s = c64::new(0.0, 2.0 * std::f64::consts::PI * freq_hz);
    let u = command_fields(model, s);
    let a = to_complex(&model.a);
    match model.timing {
        Timing::Analog => {
            let lhs = Mat::from_fn(n, n, |i, j| if i == j { s - a[(i, j)] } else { -a[(i, j)] });
            lhs.partial_piv_lu().solve(&apply_fields(&model.b_cmd, &u))
        }
        Timing::Digital | Timing::Mixed => {
            let t = model.period;
            let z = (s * t).exp();
            let delay = (-s * (model.delay as f64 * t)).exp();
            // The command now and, for the feedforward's look-ahead, at the window's ends.
            let (s1, s2) = model.window;
            let mut volts = apply_fields(&model.d_volts, &u);
            for (d, lead) in model.d_window.iter().zip([s1, s2]) {
                let ahead = apply_fields(d, &u);
                let shift = (s * lead).exp();
                for i in 0..volts.nrows() {
                    volts[(i, 0)] += shift * ahead[(i, 0)];
                }
            }
            // The volts per state, with the controller's memory of past samples: z^-j.
            let mut c = to_complex(&model.c_volts);
            for (lag, past) in model.c_past.iter().enumerate() {
                let back = z.powi(-(lag as i32 + 1));
                for i in 0..c.nrows() {
                    for j in 0..c.ncols() {
                        c[(i, j)] += back * past[(i, j)];
                    }
                }
            }
            match method {
                Method::Sampled => {
                    let (phi, gamma) = held_map(model);
                    let (phi, gamma) = (to_complex(&phi), to_complex(&gamma));
                    let gc = &gamma * &c;
                    let lhs = Mat::from_fn(n, n, |i, j| {
                        let v = -phi[(i, j)] - delay * gc[(i, j)];
                        if i == j { v + z } else { v }
                    });
                    let rhs = &gamma * &volts;
                    let rhs = Mat::from_fn(n, 1, |i, _| delay * rhs[(i, 0)]);
                    lhs.partial_piv_lu().solve(&rhs)
                }
                Method::HoldDelay => {
                    let st = s * t;
                    let zoh = (c64::new(1.0, 0.0) - (-st).exp()) / st;
                    let g = zoh * delay;
                    let b = to_complex(&model.b_held);
                    let bc = &b * &c;
                    // An inner force loop, continuous in this form: its fundamental.
                    let a = if model.force_loop_multiple > 1 {
                        &a + &b * &to_complex(&model.inner_feedback)
                    } else {
                        a
                    };
                    let lhs = Mat::from_fn(n, n, |i, j| {
                        let v = -a[(i, j)] - g * bc[(i, j)];
                        if i == j { v + s } else { v }
                    });
                    let rhs = &b * &volts;
                    let rhs = Mat::from_fn(n, 1, |i, _| g * rhs[(i, 0)]);
                    lhs.partial_piv_lu().solve(&rhs)
                }
            }
        }
    }
}

/// `F_i / f_cmd_i` and `x_i / f_cmd_i` of every actuator at `freq_hz`.
pub fn actuator_response(model: &LinearModel, freq_hz: f64, method: Method) -> Vec<(c64, c64)> {
    let x = state_response(model, freq_hz, method);
    (0..model.masses)
        .map(|i| {
            let f = model.command_masses[i];
            (
                x[(model.pressure_index(i), 0)] * (model.areas[i] / f),
                x[(i, 0)] / f,
            )
        })
        .collect()
}

/// Force and displacement curves of `model` over `freq_hz`, labelled `label`.
pub fn curves(model: &LinearModel, label: &str, freq_hz: &[f64], method: Method) -> Vec<BodeCurve> {
    let per_freq: Vec<Vec<(c64, c64)>> = freq_hz
        .iter()
        .map(|f| actuator_response(model, *f, method))
        .collect();
    let mut out = Vec::new();
    for i in 0..model.masses {
        for quantity in [Quantity::Force, Quantity::Displacement] {
            out.push(BodeCurve {
                label: label.to_string(),
                actuator: i,
                quantity,
                values: per_freq
                    .iter()
                    .map(|r| match quantity {
                        Quantity::Force => r[i].0,
                        Quantity::Displacement => r[i].1,
                    })
                    .collect(),
            });
        }
    }
    out
}

/// Phases (degrees) of `values`, unwrapped along the list so a curve has no 360-degree jumps.
pub fn unwrapped_phase_deg(values: &[c64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(values.len());
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for v in values {
        let raw = v.im.atan2(v.re).to_degrees();
        if let Some(p) = prev {
            while raw + offset - p > 180.0 {
                offset -= 360.0;
            }
            while raw + offset - p < -180.0 {
                offset += 360.0;
            }
        }
        let ph = raw + offset;
        out.push(ph);
        prev = Some(ph);
    }
    out
}

impl Bode {
    /// The curves as CSV: `freq_hz`, then magnitude and phase (degrees) of each curve,
    /// named `{label}.F{i}/f.mag` (N/N) or `{label}.x{i}/f.mag` (m/N) and `.phase_deg`.
    pub fn to_csv(&self) -> String {
        let mut head = vec!["freq_hz".to_string()];
        let mut cols: Vec<Vec<f64>> = Vec::new();
        for c in &self.curves {
            let q = match c.quantity {
                Quantity::Force => "F",
                Quantity::Displacement => "x",
            };
            head.push(format!("{}.{q}{}/f.mag", c.label, c.actuator));
            head.push(format!("{}.{q}{}/f.phase_deg", c.label, c.actuator));
            cols.push(c.values.iter().map(|v| v.norm()).collect());
            cols.push(unwrapped_phase_deg(&c.values));
        }
        let mut out = head.join(",");
        out.push('\n');
        for (k, f) in self.freq_hz.iter().enumerate() {
            out.push_str(&format!("{f:e}"));
            for col in &cols {
                out.push_str(&format!(",{:.9e}", col.get(k).copied().unwrap_or(f64::NAN)));
            }
            out.push('\n');
        }
        out
    }
}
