//! Two studies no other tool offers, each a table of runs of one record that `eft report`
//! turns into figures (they write the same CSV as `eft batch`):
//!
//! * the **controller-rate study**: tracking error across controller rates and
//!   computation delays, for the digital and mixed set-ups, with the remedies of
//!   [`REMEDIES`] (none, correction, + prediction, + feedforward, then each predictor);
//! * the **robustness study**: tracking error when one parameter the controller assumes
//!   is wrong (correction gain, mass, stiffness, damping) or one sensor is imperfect
//!   (velocity transducer noise and delay), one factor at a time around the base.
//!
//! Runs are independent and deterministic, so rows do not depend on the thread count.

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::batch::{Row, to_csv};
use crate::config::{LabConfig, PredictionChoice, validate};
use crate::error::LabError;
use eft_io::record::Record;

/// The remedies of the rate study, in order: no correction; the velocity feedback
/// correction; + first-order prediction across hold and delay; + feedforward on the
/// command; then feedforward with each other predictor in place of the first-order one.
pub const REMEDIES: [&str; 8] = [
    "none",
    "correction",
    "prediction",
    "feedforward",
    "second",
    "model",
    "polynomial",
    "adaptive",
];

/// A study's result: its parameter columns and one row per run, in a fixed order.
#[derive(Clone, Debug)]
pub struct StudyResult {
    /// Parameter columns (keys of every row's `params`).
    pub keys: Vec<String>,
    /// One row per run.
    pub rows: Vec<Row>,
}

impl StudyResult {
    /// As CSV, in the columns of `eft batch`'s `results.csv`.
    pub fn to_csv(&self) -> String {
        to_csv(&self.keys, &self.rows)
    }

    /// The rows that failed, as `(id, error)`.
    pub fn failures(&self) -> Vec<(usize, &str)> {
        self.rows
            .iter()
            .filter_map(|r| r.error.as_deref().map(|e| (r.id, e)))
            .collect()
    }
}

/// `base` with a cumulative remedy of [`REMEDIES`]. The correction matches the valve's
/// flow law (nonlinear for nonlinear flow), as in the comparison set's `best`.
pub fn with_remedy(base: &LabConfig, remedy: &str) -> Result<LabConfig, LabError> {
    let level = REMEDIES.iter().position(|r| *r == remedy).ok_or_else(|| {
        LabError::field(
            "remedy",
            format!("{remedy:?} is not one of {}", REMEDIES.join(", ")),
        )
    })?;
    let mut c = base.clone();
    c.controller.correction = match level {
        0 => eft_core::Correction::None,
        _ => eft_core::Correction::matching(base.valve.flow),
    };
    c.controller.prediction = match remedy {
        "none" | "correction" => PredictionChoice::None,
        "prediction" | "feedforward" => PredictionChoice::First,
        name => crate::config::parse_prediction(name).map_err(|e| LabError::field("remedy", e))?,
    };
    c.controller.feedforward = level >= 3;
    Ok(c)
}

/// Run every `(params, config)` on `record`, `threads` at once (0 = all cores); a run
/// that fails gives a row with its error.
pub fn run_specs(
    record: &Record,
    specs: Vec<(BTreeMap<String, String>, LabConfig)>,
    threads: usize,
) -> Result<Vec<Row>, LabError> {
    for (params, cfg) in &specs {
        validate(cfg)
            .map_err(|e| LabError::field(&format!("study run {params:?}"), e.to_string()))?;
    }
    let pool = crate::stack::pool(threads)?;
    let path = record.provenance().path.clone();
    Ok(pool.install(|| {
        specs
            .into_par_iter()
            .enumerate()
            .map(|(id, (params, cfg))| {
                let (summary, error) =
                    match crate::run::run_summary(record, &cfg, &format!("run{id}")) {
                        Ok(summary) => (Some(summary), None),
                        Err(e) => (None, Some(e.to_string())),
                    };
                Row {
                    id,
                    record: path.clone(),
                    params,
                    summary,
                    error,
                    // Studies run in memory and are never resumed.
                    key: String::new(),
                }
            })
            .collect()
    }))
}

/// What the controller-rate study sweeps.
#[derive(Clone, Debug, PartialEq)]
pub struct RateStudy {
    /// Controller rates (Hz).
    pub rates_hz: Vec<f64>,
    /// Computation delays (controller periods).
    pub delays: Vec<usize>,
    /// "digital" and/or "mixed".
    pub timings: Vec<eft_core::Timing>,
    /// Remedies, from [`REMEDIES`].
    pub remedies: Vec<String>,
}

impl Default for RateStudy {
    fn default() -> Self {
        RateStudy {
            rates_hz: vec![512.0, 1024.0, 2048.0, 4096.0, 8192.0],
            delays: vec![0, 1, 2],
            timings: vec![eft_core::Timing::Digital, eft_core::Timing::Mixed],
            remedies: REMEDIES.iter().map(|r| r.to_string()).collect(),
        }
    }
}

/// Column names of the rate study.
pub const RATE_KEYS: [&str; 4] = [
    "controller.timing",
    "remedy",
    "controller.delay_periods",
    "controller.rate_hz",
];

/// The controller-rate study of `record` from `base` (its specimen, valve, sensors; the
/// swept keys and the remedy replace the base's). Rows in the order timing, remedy,
/// delay, rate.
pub fn rate_study(
    record: &Record,
    base: &LabConfig,
    study: &RateStudy,
    threads: usize,
) -> Result<StudyResult, LabError> {
    let mut specs = Vec::new();
    for &timing in &study.timings {
        for remedy in &study.remedies {
            let b = with_remedy(base, remedy)?;
            for &delay in &study.delays {
                for &rate in &study.rates_hz {
                    let mut c = b.clone();
                    c.controller.timing = timing;
                    // An inner force loop belongs to digital timing alone.
                    if timing != eft_core::Timing::Digital {
                        c.controller.force_loop_multiple = 1;
                    }
                    c.controller.delay_periods = delay;
                    c.controller.rate_hz = rate;
                    let params = BTreeMap::from([
                        (RATE_KEYS[0].to_string(), timing.to_string()),
                        (RATE_KEYS[1].to_string(), remedy.clone()),
                        (RATE_KEYS[2].to_string(), delay.to_string()),
                        (RATE_KEYS[3].to_string(), format!("{rate:?}")),
                    ]);
                    specs.push((params, c));
                }
            }
        }
    }
    Ok(StudyResult {
        keys: RATE_KEYS.iter().map(|k| k.to_string()).collect(),
        rows: run_specs(record, specs, threads)?,
    })
}

/// One factor of the robustness study: a name (with its unit) and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Factor {
    /// One of [`FACTORS`].
    pub name: String,
    /// Its values.
    pub values: Vec<f64>,
}

/// The robustness factors and what each sets.
pub const FACTORS: [(&str, &str); 6] = [
    (
        "correction_gain",
        "controller.correction_gain: scale on the correction (1 = matched)",
    ),
    (
        "assumed_mass",
        "controller.assumed_mass_scale: scale on the mass of the command -m ag",
    ),
    (
        "assumed_stiffness",
        "controller.assumed_stiffness_scale: the structure of the model-based predictors and of the precorrected velocity",
    ),
    (
        "assumed_damping",
        "controller.assumed_damping_scale: as assumed_stiffness, on the story dashpots",
    ),
    (
        "velocity_noise_m_per_s",
        "sensors.velocity.noise_std: white noise on the velocity transducer (m/s)",
    ),
    (
        "velocity_delay_periods",
        "sensors.velocity.delay_periods: delay of the velocity transducer (periods)",
    ),
];

/// The default factors: +-50 % in 10 % steps on the four assumed parameters, velocity
/// noise up to 10 mm/s, velocity delay up to 8 periods.
pub fn default_factors() -> Vec<Factor> {
    // k / 10 prints as 0.7, not 0.7000000000000001 as 0.5 + 0.1 k would.
    let scales: Vec<f64> = (5..=15).map(|k| f64::from(k) / 10.0).collect();
    let f = |name: &str, values: Vec<f64>| Factor {
        name: name.into(),
        values,
    };
    vec![
        f("correction_gain", scales.clone()),
        f("assumed_mass", scales.clone()),
        f("assumed_stiffness", scales.clone()),
        f("assumed_damping", scales),
        f(
            "velocity_noise_m_per_s",
            vec![0.0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2],
        ),
        f("velocity_delay_periods", vec![0.0, 1.0, 2.0, 4.0, 8.0]),
    ]
}

/// `base` with factor `name` at `value`.
pub fn with_factor(base: &LabConfig, name: &str, value: f64) -> Result<LabConfig, LabError> {
    let mut c = base.clone();
    match name {
        "correction_gain" => c.controller.correction_gain = value,
        "assumed_mass" => c.controller.assumed_mass_scale = value,
        // Stiffness and damping enter through the structure the controller assumes: its
        // model-based predictions and its expected (precorrected) velocity.
        "assumed_stiffness" => c.controller.assumed_stiffness_scale = value,
        "assumed_damping" => c.controller.assumed_damping_scale = value,
        "velocity_noise_m_per_s" => c.sensors.velocity.noise_std = value,
        "velocity_delay_periods" => {
            if !(value >= 0.0 && value.fract() == 0.0) {
                return Err(LabError::field(
                    "velocity_delay_periods",
                    format!("{value} is not a whole number of periods"),
                ));
            }
            c.sensors.velocity.delay_periods = value as usize;
        }
        other => {
            return Err(LabError::field(
                "factor",
                format!(
                    "{other:?} is not one of {}",
                    FACTORS.map(|f| f.0).join(", ")
                ),
            ));
        }
    }
    Ok(c)
}

/// Column names of the robustness study (and [`PREDICTION_KEY`] first when it sweeps the
/// predictors).
pub const ROBUSTNESS_KEYS: [&str; 2] = ["factor", "value"];

/// The column of the predictor in a robustness study over several.
pub const PREDICTION_KEY: &str = "controller.prediction";

/// The robustness study of `record` around `base`, one factor at a time, rows in the
/// order of `predictions` (none given: the base's own), `factors` and their values.
pub fn robustness(
    record: &Record,
    base: &LabConfig,
    predictions: &[PredictionChoice],
    factors: &[Factor],
    threads: usize,
) -> Result<StudyResult, LabError> {
    let own = [base.controller.prediction];
    let sweep = !predictions.is_empty();
    let mut specs = Vec::new();
    for &p in if sweep { predictions } else { &own } {
        let mut b = base.clone();
        b.controller.prediction = p;
        for f in factors {
            for &v in &f.values {
                let mut params = BTreeMap::from([
                    (ROBUSTNESS_KEYS[0].to_string(), f.name.clone()),
                    (ROBUSTNESS_KEYS[1].to_string(), format!("{v:?}")),
                ]);
                if sweep {
                    params.insert(PREDICTION_KEY.to_string(), p.name().to_string());
                }
                specs.push((params, with_factor(&b, &f.name, v)?));
            }
        }
    }
    let mut keys: Vec<String> = ROBUSTNESS_KEYS.iter().map(|k| k.to_string()).collect();
    if sweep {
        keys.insert(0, PREDICTION_KEY.to_string());
    }
    Ok(StudyResult {
        keys,
        rows: run_specs(record, specs, threads)?,
    })
}
