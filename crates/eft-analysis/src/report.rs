//! What `eft analyze` shows: the eigen table of the configured loop, its RK4 limits, the
//! zeros of `F/f_cmd`, and the Bode data of the configuration and its comparison set.

use super::model::LinearModel;
use super::modes::{Modes, force_zeros, modes};
use super::response::{Bode, Method, curves};
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::run::comparison_set;
use faer::c64;

/// The analysis of one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// Poles, stability and RK4 limits of the configured loop.
    pub modes: Modes,
    /// Zeros of `F_i / f_cmd_i` per actuator, where they are defined (see [`force_zeros`]).
    pub zeros: Vec<Option<Vec<c64>>>,
    /// Responses of `configured` and of the comparison set's variants.
    pub bode: Bode,
    /// How the sampled loop is represented in the Bode data.
    pub method: Method,
}

/// `points` log-spaced frequencies from `fmin` to `fmax` Hz (default: the controller's
/// Nyquist rate, 200 Hz under analog timing), checked: `eft analyze` and Python's
/// `eft.analyze` ask for the same grid.
pub fn frequency_grid(
    cfg: &LabConfig,
    fmin: f64,
    fmax: Option<f64>,
    points: usize,
) -> Result<Vec<f64>, LabError> {
    let nyquist = if cfg.controller.timing == eft_core::Timing::Analog {
        200.0
    } else {
        0.5 * cfg.controller.rate_hz
    };
    let fmax = fmax.unwrap_or(nyquist);
    if points > crate::MAX_POINTS {
        return Err(LabError::field(
            "points",
            format!("{points}; at most {} frequencies", crate::MAX_POINTS),
        ));
    }
    if !(fmin > 0.0 && fmax > fmin && fmax.is_finite()) || points < 2 {
        return Err(LabError::field(
            "fmin/fmax/points",
            format!(
                "need 0 < fmin < fmax and at least 2 points, got {fmin} .. {fmax} Hz, {points} points"
            ),
        ));
    }
    Ok(crate::log_grid(fmin, fmax, points))
}

/// Analyse `cfg` and compute its Bode data, and its comparison set's, over `freq_hz`.
pub fn analyse(cfg: &LabConfig, freq_hz: &[f64], method: Method) -> Result<Analysis, LabError> {
    let model = LinearModel::build(cfg)?;
    let m = modes(&model)?;
    let zeros = (0..model.masses)
        .map(|i| force_zeros(&model, i))
        .collect::<Result<Vec<_>, _>>()?;
    let mut bode = Bode {
        freq_hz: freq_hz.to_vec(),
        curves: curves(&model, "configured", freq_hz, method),
    };
    for v in comparison_set(cfg) {
        let vm = LinearModel::build(&v.config)?;
        bode.curves.extend(curves(&vm, &v.name, freq_hz, method));
    }
    Ok(Analysis {
        modes: m,
        zeros,
        bode,
        method,
    })
}

fn fmt_c(z: c64) -> String {
    format!(
        "{:.4e} {} {:.4e}i",
        z.re,
        if z.im < 0.0 { '-' } else { '+' },
        z.im.abs()
    )
}

impl Analysis {
    /// The eigen table and the RK4 limits, as text.
    pub fn table(&self) -> String {
        let m = &self.modes;
        let mut out = String::from(
            "closed-loop poles (one of each conjugate pair)\n\
             freq Hz      damping     |s| 1/s      s                                  kind\n",
        );
        for p in &m.poles {
            if p.z.is_some_and(|z| z.norm() < 1e-12) {
                out.push_str(&format!(
                    "{:>10}  {:>10}  {:>10}   {:<34} {}\n",
                    "-", "-", "-", "z = 0", p.kind
                ));
                continue;
            }
            out.push_str(&format!(
                "{:>10.4}  {:>10.5}  {:>10.4e}   {:<34} {}\n",
                p.freq_hz,
                p.damping,
                p.s.norm(),
                fmt_c(p.s),
                p.kind
            ));
        }
        out.push_str(&format!(
            "\nstable: {}\n",
            if m.stable { "yes" } else { "NO" }
        ));
        for (i, z) in self.zeros.iter().enumerate() {
            match z {
                Some(z) if z.is_empty() => {
                    out.push_str(&format!("zeros of F{i}/f_cmd{i}: none\n"));
                }
                Some(z) => {
                    let list: Vec<String> = z.iter().map(|v| fmt_c(*v)).collect();
                    out.push_str(&format!("zeros of F{i}/f_cmd{i}: {}\n", list.join(", ")));
                }
                None => out.push_str(&format!(
                    "zeros of F{i}/f_cmd{i}: not computed (sampled loop or precorrected velocity)\n"
                )),
            }
        }
        out.push_str(&format!(
            "\nRK4 (the derivative it integrates): fastest |lambda| = {:.4e} 1/s\n\
             substep {:.3e} s; longest stable {}; eft-core's rule (|lambda| h <= {:.3}) allows {:.3e} s\n",
            m.fastest,
            m.substep,
            m.max_stable_substep
                .map(|h| format!("{h:.3e} s (exact RK4 boundary on each eigenvalue's ray)"))
                .unwrap_or_else(|| "none (an eigenvalue has Re > 0)".into()),
            eft_core::integrate::RK4_CHECK_RADIUS,
            m.core_rule_substep,
        ));
        out
    }
}
