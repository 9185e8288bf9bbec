//! Each velocity predictor of the digital compensation, analysed as the loop it makes:
//! its sampled-data `F/f_cmd` at the specimen's natural frequency, how far its slowest
//! closed-loop pole is from the stability boundary, and the range of correction gain over
//! which the loop stays stable (the margin the compensator leaves). The adaptive predictor
//! is analysed at its starting fit (the order-2 model's), and its loop is checked at every
//! corner of the box its fit stays in.

use super::model::LinearModel;
use super::modes::modes;
use super::response::{Method, actuator_response};
use eft_lab::config::{LabConfig, PredictionChoice};
use eft_lab::error::LabError;
use faer::c64;

/// The largest correction-gain factor searched for the margin.
pub const GAIN_SEARCH_MAX: f64 = 8.0;

/// One predictor's analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct CompensatorRow {
    /// The predictor.
    pub prediction: PredictionChoice,
    /// Whether the loop is stable.
    pub stable: bool,
    /// Largest closed-loop `|z|` (sampled timings) or `e^(Re s T)` (analog, per period).
    pub spectral_radius: f64,
    /// `F_0 / f_cmd_0` at the first natural frequency (sampled-data, exact at the samples).
    pub force_ratio_at_fn: c64,
    /// Correction-gain factors `(low, high)` between which the loop is stable (1 = as
    /// configured); `high` is [`GAIN_SEARCH_MAX`] when it stays stable that far.
    pub gain_margin: (f64, f64),
    /// Adaptive: whether the loop is stable at all eight corners of the fit's box.
    pub box_stable: Option<bool>,
}

/// Analyse every predictor with `cfg`'s correction and feedforward.
pub fn compensators(cfg: &LabConfig) -> Result<Vec<CompensatorRow>, LabError> {
    <PredictionChoice as eft_core::Choice>::ALL
        .iter()
        .map(|p| {
            let mut c = cfg.clone();
            c.controller.prediction = *p;
            compensator(&c)
        })
        .collect()
}

fn compensator(cfg: &LabConfig) -> Result<CompensatorRow, LabError> {
    let model = LinearModel::build(cfg)?;
    let m = modes(&model)?;
    let t = model.period;
    let spectral_radius = m
        .poles
        .iter()
        .map(|p| match p.z {
            Some(z) => z.norm(),
            None => (p.s.re * t).exp(),
        })
        .fold(0.0, f64::max);
    let fn_hz = model
        .natural_frequencies
        .first()
        .map_or(1.0, |w| w / (2.0 * std::f64::consts::PI));
    let force_ratio_at_fn = actuator_response(&model, fn_hz, Method::Sampled)
        .first()
        .map_or(c64::new(f64::NAN, 0.0), |r| r.0);
    let stable_at = |g: f64| -> Result<bool, LabError> {
        let mut c = cfg.clone();
        c.controller.correction_gain *= g;
        Ok(modes(&LinearModel::build(&c)?)?.stable)
    };
    let high = if stable_at(GAIN_SEARCH_MAX)? {
        GAIN_SEARCH_MAX
    } else {
        boundary(1.0, GAIN_SEARCH_MAX, &stable_at)?
    };
    let low = if stable_at(0.0)? {
        0.0
    } else {
        boundary(1.0, 0.0, &stable_at)?
    };
    let box_stable = if cfg.controller.prediction == PredictionChoice::Adaptive {
        let mut all = true;
        for corner in 0..8u32 {
            let set = |c: &mut eft_core::Controller| {
                let (lo, hi) = c.adaptive_box();
                let pick = |j: usize| if corner >> j & 1 == 1 { hi[j] } else { lo[j] };
                c.set_adaptive_coefficients([pick(0), pick(1), pick(2)]);
            };
            all &= modes(&LinearModel::build_with(cfg, &set)?)?.stable;
        }
        Some(all)
    } else {
        None
    };
    Ok(CompensatorRow {
        prediction: cfg.controller.prediction,
        stable: m.stable,
        spectral_radius,
        force_ratio_at_fn,
        gain_margin: if m.stable { (low, high) } else { (1.0, 1.0) },
        box_stable,
    })
}

/// Bisection between a stable factor and an unstable one, to 1e-4.
fn boundary(
    mut stable: f64,
    mut unstable: f64,
    stable_at: &impl Fn(f64) -> Result<bool, LabError>,
) -> Result<f64, LabError> {
    while (unstable - stable).abs() > 1e-4 {
        let mid = 0.5 * (stable + unstable);
        if stable_at(mid)? {
            stable = mid;
        } else {
            unstable = mid;
        }
    }
    Ok(stable)
}

/// The rows as a text table.
pub fn table(rows: &[CompensatorRow]) -> String {
    let mut out = String::from(
        "compensators (correction and feedforward as configured; adaptive at its starting fit)\n\
         prediction   stable   max |z|     |F/f_cmd| at fn   phase deg   stable correction gain\n",
    );
    let mut notes = String::new();
    for r in rows {
        if let Some(ok) = r.box_stable {
            notes.push_str(&format!(
                "{}: stable at every corner of its coefficient box: {}\n",
                r.prediction.name(),
                if ok { "yes" } else { "NO" }
            ));
        }
        let ratio = r.force_ratio_at_fn;
        out.push_str(&format!(
            "{:<12} {:<8} {:<11.6} {:<17.5} {:<11.3} {:.3} .. {}{:.3}\n",
            r.prediction.name(),
            if r.stable { "yes" } else { "NO" },
            r.spectral_radius,
            ratio.norm(),
            ratio.im.atan2(ratio.re).to_degrees(),
            r.gain_margin.0,
            if r.gain_margin.1 >= GAIN_SEARCH_MAX {
                ">="
            } else {
                ""
            },
            r.gain_margin.1,
        ));
    }
    out.push_str(&notes);
    out
}
