//! The run configuration (TOML via serde), its presets, and its translation to eft-core.
//!
//! Every key carries its unit in its name (SI). A section may name a `preset`; the preset
//! gives every key of the section and the file overrides any of them. Unknown keys are
//! errors that name the file, line and key.

pub mod choice;
mod keys;

use std::collections::BTreeMap;

use eft_core::hydraulics::{GPM, PAPER_BULK_MODULUS, PSI, q_max_from_rating};
use serde::{Deserialize, Serialize};

use crate::error::LabError;

/// The whole configuration of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LabConfig {
    /// The structure under test.
    pub specimen: SpecimenConfig,
    /// The actuator on each mass (all alike).
    pub actuator: ActuatorConfig,
    /// The servovalve on each actuator (all alike).
    pub valve: ValveConfig,
    /// Controller, correction and timing.
    pub controller: ControllerConfig,
    /// Sensor channels (all actuators alike).
    pub sensors: SensorsConfig,
    /// Interlock limits.
    pub interlocks: InterlockConfig,
}

impl Default for LabConfig {
    fn default() -> Self {
        LabConfig {
            specimen: SpecimenConfig::preset("paper").unwrap_or_else(SpecimenConfig::paper),
            actuator: ActuatorConfig::paper(),
            valve: ValveConfig::preset("90gpm").unwrap_or_else(ValveConfig::gpm90),
            controller: ControllerConfig::default(),
            sensors: SensorsConfig::default(),
            interlocks: InterlockConfig::default(),
        }
    }
}

/// The specimen: a shear building of N lumped masses (N = 1 is the paper's SDOF).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SpecimenConfig {
    /// Preset the section starts from: "paper" (Table 1) or "custom".
    pub preset: String,
    /// Lumped mass of each floor, bottom first (kg).
    pub masses_kg: Vec<f64>,
    /// Story stiffness; story i joins floor i-1 (ground) to floor i (N/m).
    pub story_stiffness_n_per_m: Vec<f64>,
    /// Story dashpots (N s/m).
    pub story_damping_n_s_per_m: Vec<f64>,
    /// Extra Rayleigh damping ratio on the first and last modes (0 = none).
    pub rayleigh_zeta: f64,
    /// Hysteretic stories, one [[specimen.hysteresis]] table each: story, law =
    /// "bilinear"|"bouc-wen", post_yield_ratio, yield_drift_m, exponent, beta_share (none:
    /// linear stories).
    pub hysteresis: Vec<HysteresisConfig>,
}

impl Default for SpecimenConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl SpecimenConfig {
    /// One story stiffness and one story damping per mass, or the key that has another
    /// count: the shape of the building, checked before anything is built from it.
    pub fn check_counts(&self) -> Result<(), LabError> {
        let n = self.masses_kg.len();
        for (key, len) in [
            (
                "specimen.story_stiffness_n_per_m",
                self.story_stiffness_n_per_m.len(),
            ),
            (
                "specimen.story_damping_n_s_per_m",
                self.story_damping_n_s_per_m.len(),
            ),
        ] {
            if len != n {
                return Err(LabError::field(
                    key,
                    format!("has {len} entries for {n} masses"),
                ));
            }
        }
        Ok(())
    }

    /// The paper's specimen (Table 1).
    pub fn paper() -> Self {
        SpecimenConfig {
            preset: "paper".into(),
            masses_kg: vec![7940.0],
            story_stiffness_n_per_m: vec![11.8e6],
            story_damping_n_s_per_m: vec![12.2e3],
            rayleigh_zeta: 0.0,
            hysteresis: Vec::new(),
        }
    }

    fn preset(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            _ => None,
        }
    }
}

/// A story's hysteretic law (`specimen.hysteresis.law`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HysteresisLaw {
    /// Kinematic hardening.
    Bilinear,
    /// Bouc-Wen.
    BoucWen,
}
eft_core::choice!(HysteresisLaw { Bilinear => "bilinear", BoucWen => "bouc-wen" });

/// The valve's stages (`valve.stages`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stages {
    /// Two-stage valve: `alpha = Kd Gain1 / R Ve`.
    Two,
    /// Three-stage valve with its inner spool loop.
    Three,
}
eft_core::choice!(Stages { Two => "two", Three => "three" });

/// A hysteretic law for one story.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HysteresisConfig {
    /// Story index (0 = the story on the ground).
    pub story: usize,
    /// "bilinear" (kinematic hardening) or "bouc-wen".
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<HysteresisLaw>")]
    pub law: HysteresisLaw,
    /// Post-yield to initial stiffness ratio.
    pub post_yield_ratio: f64,
    /// Yield drift (m).
    pub yield_drift_m: f64,
    /// Bouc-Wen sharpness n (>= 1).
    #[serde(default = "default_exponent")]
    pub exponent: f64,
    /// Bouc-Wen share beta / (beta + gamma).
    #[serde(default = "default_beta_share")]
    pub beta_share: f64,
}

fn default_exponent() -> f64 {
    2.0
}

fn default_beta_share() -> f64 {
    0.5
}

/// The actuator (Table 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// Preset the section starts from: "paper" (340 kN, Table 2) or "custom".
    pub preset: String,
    /// Piston area A (m^2).
    pub area_m2: f64,
    /// Oil compressibility C12 = V / (4 beta) (m^5/N).
    pub compressibility_m5_per_n: f64,
    /// Leakage G of eq. 16 (m^5/(N s)).
    pub leakage_m5_per_n_s: f64,
    /// Supply pressure ps (Pa).
    pub supply_pressure_pa: f64,
    /// Oil bulk modulus beta, for the stroke 4 beta C12 / A (Pa).
    pub bulk_modulus_pa: f64,
    /// Cross-port relief pressure (Pa), acting once an interlock has tripped; 0 = 1.1 ps,
    /// < 0 = no relief valves.
    pub relief_pressure_pa: f64,
}

impl Default for ActuatorConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl ActuatorConfig {
    /// The paper's 340 kN actuator.
    pub fn paper() -> Self {
        let a = eft_core::Actuator::paper();
        ActuatorConfig {
            preset: "paper".into(),
            area_m2: a.area,
            compressibility_m5_per_n: a.compressibility,
            leakage_m5_per_n_s: a.leakage,
            supply_pressure_pa: a.supply_pressure,
            bulk_modulus_pa: PAPER_BULK_MODULUS,
            relief_pressure_pa: 0.0,
        }
    }

    fn preset(name: &str) -> Option<Self> {
        (name == "paper").then(Self::paper)
    }

    /// The core actuator.
    pub fn to_core(&self) -> eft_core::Actuator {
        eft_core::Actuator {
            area: self.area_m2,
            compressibility: self.compressibility_m5_per_n,
            leakage: self.leakage_m5_per_n_s,
            supply_pressure: self.supply_pressure_pa,
            bulk_modulus: self.bulk_modulus_pa,
            relief_pressure: if self.relief_pressure_pa == 0.0 {
                eft_core::hydraulics::RELIEF_OVER_SUPPLY * self.supply_pressure_pa
            } else if self.relief_pressure_pa < 0.0 {
                f64::INFINITY
            } else {
                // NaN stays NaN, for the core's check to name.
                self.relief_pressure_pa
            },
        }
    }
}

/// The servovalve and its drive chain (block c of Fig. 8, docs/model.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ValveConfig {
    /// Preset the section starts from: "15gpm", "30gpm", "90gpm" or "custom".
    pub preset: String,
    /// "linear" (eq. 14) or "nonlinear" (eq. 13, spool saturation).
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<eft_core::FlowLaw>")]
    pub flow: eft_core::FlowLaw,
    /// "two" or "three" (inner spool loop).
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<Stages>")]
    pub stages: Stages,
    /// Mechanical gain Kd, opening per ampere ("20 %/amp" = 20).
    pub kd_per_a: f64,
    /// Controller gain Gain1 (V/V).
    pub gain1: f64,
    /// Inner spool-loop gain Gain2 (V/V, three-stage only).
    pub gain2: f64,
    /// Spool LVDT gain Ksp, opening per volt ("0.1 V/%" = 0.1).
    pub ksp_per_v: f64,
    /// Controller resistance R (ohm).
    pub r_ohm: f64,
    /// Rated flow ks at the rating drop (gal/min).
    pub rated_flow_gpm: f64,
    /// Rating pressure drop pd (Pa; 1000 psi).
    pub rating_drop_pa: f64,
    /// Linear flow gain Kv (m^3/s); 0 means q_max.
    pub flow_gain_m3_per_s: f64,
    /// Linear flow-pressure coefficient Gv (m^5/(N s)).
    pub pressure_coeff_m5_per_n_s: f64,
}

impl Default for ValveConfig {
    fn default() -> Self {
        Self::gpm90()
    }
}

impl ValveConfig {
    fn rated(preset: &str, gpm: f64, drive: eft_core::ValveDrive) -> Self {
        let (stages, kd, gain1, gain2, ksp, r) = match drive {
            eft_core::ValveDrive::TwoStage { kd, gain1, r } => {
                (Stages::Two, kd, gain1, 1.0, 0.0, r)
            }
            eft_core::ValveDrive::ThreeStage {
                kd,
                gain1,
                gain2,
                ksp,
                r,
            } => (Stages::Three, kd, gain1, gain2, ksp, r),
        };
        ValveConfig {
            preset: preset.into(),
            flow: eft_core::FlowLaw::Linear,
            stages,
            kd_per_a: kd,
            gain1,
            gain2,
            ksp_per_v: ksp,
            r_ohm: r,
            rated_flow_gpm: gpm,
            rating_drop_pa: 1000.0 * PSI,
            flow_gain_m3_per_s: 0.0,
            pressure_coeff_m5_per_n_s: 0.0,
        }
    }

    /// The 90 gpm three-stage valve of Table 2.
    pub fn gpm90() -> Self {
        Self::rated("90gpm", 90.0, eft_core::ValveDrive::PAPER_THREE_STAGE)
    }

    /// A preset by name.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "15gpm" => Some(Self::rated(
                "15gpm",
                15.0,
                eft_core::ValveDrive::PAPER_TWO_STAGE,
            )),
            "30gpm" => Some(Self::rated(
                "30gpm",
                30.0,
                eft_core::ValveDrive::PAPER_TWO_STAGE,
            )),
            "90gpm" => Some(Self::gpm90()),
            _ => None,
        }
    }

    /// The core valve for supply pressure `ps`.
    pub fn to_core(&self, ps: f64) -> Result<eft_core::Valve, LabError> {
        let drive = match self.stages {
            Stages::Two => eft_core::ValveDrive::TwoStage {
                kd: self.kd_per_a,
                gain1: self.gain1,
                r: self.r_ohm,
            },
            Stages::Three => eft_core::ValveDrive::ThreeStage {
                kd: self.kd_per_a,
                gain1: self.gain1,
                gain2: self.gain2,
                ksp: self.ksp_per_v,
                r: self.r_ohm,
            },
        };
        let law = self.flow;
        // q_max = ks sqrt(ps / pd) needs a positive rating drop; checked here so that the
        // error names it, not the rated flow the core sees turn into NaN.
        if !(self.rating_drop_pa.is_finite() && self.rating_drop_pa > 0.0) {
            return Err(LabError::field(
                "valve.rating_drop_pa",
                format!(
                    "{} Pa; expected a pressure drop > 0 Pa",
                    self.rating_drop_pa
                ),
            ));
        }
        let q_max = q_max_from_rating(self.rated_flow_gpm * GPM, ps, self.rating_drop_pa);
        Ok(eft_core::Valve {
            drive,
            q_max,
            flow_gain: if self.flow_gain_m3_per_s > 0.0 {
                self.flow_gain_m3_per_s
            } else {
                q_max
            },
            pressure_coeff: self.pressure_coeff_m5_per_n_s,
            law,
        })
    }
}

/// How the controller carries the measured velocity across its hold and delay
/// (`controller.prediction`): the core's choice, written in a config as its name, or
/// `true` (the best, [`eft_core::Prediction::BEST`]) and `false` (none).
pub type PredictionChoice = eft_core::Prediction;

/// The choice called `name`, or a message listing the names.
pub fn parse_prediction(name: &str) -> Result<PredictionChoice, String> {
    use eft_core::Choice;
    PredictionChoice::from_name(name).ok_or_else(|| {
        format!(
            "\"{name}\" is not true, false or one of {}",
            choice::names::<PredictionChoice>()
        )
    })
}

/// `controller.prediction` in TOML: a name (written back as one), `true` or `false`.
mod prediction_serde {
    use super::{PredictionChoice, parse_prediction};
    use serde::{Deserialize, Deserializer, Serializer};

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Value {
        Flag(bool),
        Name(String),
    }

    pub(super) fn serialize<S: Serializer>(p: &PredictionChoice, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(p.name())
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<PredictionChoice, D::Error> {
        match Value::deserialize(d)? {
            Value::Flag(true) => Ok(PredictionChoice::BEST),
            Value::Flag(false) => Ok(PredictionChoice::None),
            Value::Name(n) => parse_prediction(&n).map_err(serde::de::Error::custom),
        }
    }

    /// A prediction's name, or a boolean (true = "model", false = "none").
    pub(super) fn schema(g: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let name = super::choice::schema::<super::PredictionChoice>(g);
        schemars::json_schema!({ "anyOf": [name, { "type": "boolean" }] })
    }
}

/// Controller, correction and timing (the `[controller]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// "analog", "digital" or "mixed" (analog force loop, digital command + correction via
    /// DAC).
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<eft_core::Timing>")]
    pub timing: eft_core::Timing,
    /// Controller rate (Hz); analog: output and interlock rate.
    pub rate_hz: f64,
    /// RK4 plant substeps per controller period.
    pub substeps: usize,
    /// Computation delay (controller periods, <= 64).
    pub delay_periods: usize,
    /// Velocity feedback correction: "none", "linear", "nonlinear".
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<eft_core::Correction>")]
    pub correction: eft_core::Correction,
    /// "measured" (transducer) or "precorrected" (expected velocity).
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<eft_core::VelocitySource>")]
    pub velocity_source: eft_core::VelocitySource,
    /// Velocity prediction across hold and delay: "none", "first", "second", "model",
    /// "polynomial", "adaptive" (true = "model").
    #[serde(with = "prediction_serde")]
    #[schemars(schema_with = "prediction_serde::schema")]
    pub prediction: PredictionChoice,
    /// Invert the force loop on the known command, looking ahead over the window where each
    /// output acts.
    pub feedforward: bool,
    /// Digital: inner force-loop periods per controller period (1 = none; substeps must be a
    /// multiple).
    pub force_loop_multiple: usize,
    /// Force calibration CF (V/N; 0.028 V/kN).
    pub cf_v_per_n: f64,
    /// Scale on the correction volts (1 = matched).
    pub correction_gain: f64,
    /// Floor on sqrt(1 - sgn(alpha) p/ps) in the nonlinear correction.
    pub min_root: f64,
    /// Scale on the mass used for the command -m ag (1 = exact).
    pub assumed_mass_scale: f64,
    /// Scale on the piston area the correction assumes (1 = exact).
    pub assumed_area_scale: f64,
    /// Scale on the story stiffnesses of the structure the controller assumes: precorrected
    /// velocity and model-based prediction (1 = exact).
    pub assumed_stiffness_scale: f64,
    /// Scale on the story dashpots of the structure the controller assumes (1 = exact).
    pub assumed_damping_scale: f64,
    /// "auto", "rk4" or "propagator" (linear models).
    #[serde(with = "choice")]
    #[schemars(schema_with = "choice::schema::<eft_core::Integrator>")]
    pub integrator: eft_core::Integrator,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            timing: eft_core::Timing::Digital,
            rate_hz: 4096.0,
            substeps: 4,
            delay_periods: 1,
            correction: eft_core::Correction::Linear,
            velocity_source: eft_core::VelocitySource::Measured,
            prediction: PredictionChoice::None,
            feedforward: false,
            force_loop_multiple: 1,
            cf_v_per_n: 2.8e-5,
            correction_gain: 1.0,
            min_root: 0.1,
            assumed_mass_scale: 1.0,
            assumed_area_scale: 1.0,
            assumed_stiffness_scale: 1.0,
            assumed_damping_scale: 1.0,
            integrator: eft_core::Integrator::Auto,
            seed: 1,
        }
    }
}

/// One sensor channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Calibration gain (1 = exact).
    pub gain: f64,
    /// White noise std per sample, channel SI unit.
    pub noise_std: f64,
    /// ADC bits (0 = none).
    pub bits: u32,
    /// ADC full scale +-range, channel SI unit.
    pub range: f64,
    /// Delay (controller samples, <= 64).
    pub delay_periods: usize,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            gain: 1.0,
            noise_std: 0.0,
            bits: 0,
            range: 0.0,
            delay_periods: 0,
        }
    }
}

impl SensorConfig {
    /// The checks of `eft_core::SensorParams::validate`, naming the channel and key
    /// (`sensors.lvdt.bits`); a range must be a finite number >= 0 even without an ADC.
    fn check(&self, channel: &str) -> Result<(), LabError> {
        let key = |k: &str| format!("sensors.{channel}.{k}");
        let fail = |k: &str, message: String| Err(LabError::field(&key(k), message));
        if !(self.gain.is_finite() && self.gain > 0.0) {
            return fail("gain", format!("{}; expected a finite gain > 0", self.gain));
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return fail(
                "noise_std",
                format!("{}; expected a finite std >= 0", self.noise_std),
            );
        }
        if self.bits > 52 {
            return fail(
                "bits",
                format!("{}; at most 52 ADC bits (0 = none)", self.bits),
            );
        }
        let range_ok = self.range.is_finite() && self.range >= 0.0;
        if !range_ok || (self.bits > 0 && self.range == 0.0) {
            return fail(
                "range",
                format!(
                    "{}; expected a finite full scale > 0 (>= 0 without an ADC)",
                    self.range
                ),
            );
        }
        if self.delay_periods > eft_core::DELAY_CAPACITY {
            return fail(
                "delay_periods",
                format!(
                    "{}; at most {} samples",
                    self.delay_periods,
                    eft_core::DELAY_CAPACITY
                ),
            );
        }
        Ok(())
    }

    fn to_core(&self) -> eft_core::SensorParams {
        eft_core::SensorParams {
            gain: self.gain,
            noise_std: self.noise_std,
            bits: self.bits,
            range: self.range,
            delay: self.delay_periods,
        }
    }
}

/// The four channels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsConfig {
    /// Load cell (N).
    pub load_cell: SensorConfig,
    /// LVDT (m).
    pub lvdt: SensorConfig,
    /// Velocity transducer (m/s).
    pub velocity: SensorConfig,
    /// Accelerometer (m/s^2).
    pub accelerometer: SensorConfig,
}

/// Interlock limits; each 0 means "the physical limit", a negative value switches it off.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct InterlockConfig {
    /// Check the interlocks (a trip shuts every valve down, `ramp_down_s`).
    pub enabled: bool,
    /// |force| limit (N); 0 = A ps, < 0 = off.
    pub force_n: f64,
    /// |displacement| limit (m); 0 = half the stroke, < 0 = off.
    pub stroke_m: f64,
    /// |velocity| limit (m/s); 0 = what the valve can deliver, q_max/A (times sqrt(1 + |p|/ps)
    /// under an assisting load for a nonlinear valve), < 0 = off.
    pub velocity_m_per_s: f64,
    /// |spool opening| limit; 0 = 1, < 0 = off.
    pub spool: f64,
    /// |load pressure| limit (Pa); 0 = ps, < 0 = off.
    pub pressure_pa: f64,
    /// Time over which a trip ramps every valve's drive from its value at the trip to zero
    /// (s); 0 = close every valve at once.
    pub ramp_down_s: f64,
}

impl Default for InterlockConfig {
    fn default() -> Self {
        InterlockConfig {
            enabled: true,
            force_n: 0.0,
            stroke_m: 0.0,
            velocity_m_per_s: 0.0,
            spool: 0.0,
            pressure_pa: 0.0,
            ramp_down_s: 0.0,
        }
    }
}

/// Parse a TOML configuration; `path` names the file in errors.
pub fn parse_config(text: &str, path: &str) -> Result<LabConfig, LabError> {
    // Pass 1: the file alone against the schema, for unknown keys and wrong types with
    // their line numbers.
    toml::from_str::<LabConfig>(text).map_err(|e| LabError::config(path, &e))?;
    // Pass 2: start every section from its preset and lay the file's keys over it.
    let user: toml::Table = toml::from_str(text).map_err(|e| LabError::config(path, &e))?;
    let mut merged = toml::Table::try_from(LabConfig::default()).map_err(LabError::internal)?;
    for (section, value) in user {
        let base = match (
            section.as_str(),
            value.get("preset").and_then(|p| p.as_str()),
        ) {
            ("specimen", Some(p)) if p != "custom" => Some(to_table(
                SpecimenConfig::preset(p).ok_or_else(|| unknown_preset(path, "specimen", p))?,
            )?),
            ("actuator", Some(p)) if p != "custom" => Some(to_table(
                ActuatorConfig::preset(p).ok_or_else(|| unknown_preset(path, "actuator", p))?,
            )?),
            ("valve", Some(p)) if p != "custom" => Some(to_table(
                ValveConfig::preset(p).ok_or_else(|| unknown_preset(path, "valve", p))?,
            )?),
            _ => None,
        };
        let slot = merged
            .entry(section.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let Some(base) = base {
            *slot = toml::Value::Table(base);
        }
        merge(slot, value);
    }
    let cfg: LabConfig = toml::Value::Table(merged)
        .try_into()
        .map_err(|e: toml::de::Error| LabError::config(path, &e))?;
    Ok(cfg)
}

fn to_table<T: Serialize>(v: T) -> Result<toml::Table, LabError> {
    toml::Table::try_from(v).map_err(LabError::internal)
}

fn unknown_preset(path: &str, section: &str, name: &str) -> LabError {
    LabError::Config {
        path: path.into(),
        message: format!("[{section}] preset \"{name}\" is unknown"),
    }
}

/// Lay `over` onto `base`, table by table.
fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Read and parse a configuration file.
pub fn load_config(path: &std::path::Path) -> Result<LabConfig, LabError> {
    let text = eft_io::input::read_text(path).map_err(|e| LabError::io(path, e))?;
    parse_config(&text, &path.display().to_string())
}

/// The default configuration as TOML, every key followed by its documentation.
pub fn dump_default() -> Result<String, LabError> {
    let text = toml::to_string(&LabConfig::default()).map_err(LabError::internal)?;
    let docs = field_docs();
    let mut out = String::from(
        "# eft configuration (SI units; units in the key names).\n\
         # A section's `preset` gives all its keys; keys written here override them.\n",
    );
    let mut section = String::new();
    for line in text.lines() {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.trim_matches('[').trim_matches(']').to_string();
            out.push('\n');
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let key = line.split('=').next().unwrap_or("").trim();
        match docs.get(&format!("{section}.{key}")) {
            Some(doc) if !key.is_empty() => out.push_str(&format!("{line:<48} # {doc}\n")),
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    Ok(out)
}

/// One line of documentation per configuration key (`section.key`): each field's doc
/// comment, read from the configuration's JSON Schema ([`config_schema`]).
pub fn field_docs() -> BTreeMap<String, String> {
    let schema = config_schema();
    let mut out = BTreeMap::new();
    collect_docs(&schema, &schema, "", &mut out);
    out
}

/// The configuration's JSON Schema (draft 2020-12), derived from the structs: every key
/// with its type, default and doc comment. Editors that read a schema (taplo, VS Code's
/// Even Better TOML) complete and check an eft config with it (`eft config --schema`).
pub fn config_schema() -> serde_json::Value {
    schemars::schema_for!(LabConfig).to_value()
}

/// Walk `node`'s properties: a property that refers to a struct is a section (descend),
/// anything else is a key (its description is its doc comment).
fn collect_docs(
    root: &serde_json::Value,
    node: &serde_json::Value,
    prefix: &str,
    out: &mut BTreeMap<String, String>,
) {
    let Some(properties) = node.get("properties").and_then(|p| p.as_object()) else {
        return;
    };
    for (name, property) in properties {
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        let section = property
            .get("$ref")
            .and_then(|r| r.as_str())
            .and_then(|r| r.strip_prefix("#/$defs/"))
            .and_then(|name| root.get("$defs")?.get(name))
            .filter(|def| def.get("properties").is_some());
        match section {
            Some(def) => collect_docs(root, def, &key, out),
            None => {
                let doc = property.get("description").and_then(|d| d.as_str());
                let doc = doc.unwrap_or_default().split_whitespace();
                out.insert(key, doc.collect::<Vec<_>>().join(" "));
            }
        }
    }
}

impl LabConfig {
    /// Number of masses.
    pub fn masses(&self) -> usize {
        self.specimen.masses_kg.len()
    }
}

/// The per-N core configuration built from a [`LabConfig`].
pub(crate) struct CoreParts<const N: usize> {
    pub(crate) config: eft_core::Config<N>,
    /// Masses the command is built with (the controller's assumption).
    pub(crate) command_masses: [f64; N],
}

impl LabConfig {
    /// Translate to the core configuration for exactly N masses.
    pub(crate) fn to_core<const N: usize>(&self) -> Result<CoreParts<N>, LabError> {
        let s = &self.specimen;
        let n = s.masses_kg.len();
        if n != N {
            return Err(LabError::internal(format!(
                "dispatch for {N} masses got {n}"
            )));
        }
        s.check_counts()?;
        let mut structure = eft_core::Structure::<N>::uniform(1.0, 1.0, 0.0);
        for i in 0..N {
            structure.mass[i] = s.masses_kg[i];
            structure.stories[i] =
                eft_core::Story::linear(s.story_stiffness_n_per_m[i], s.story_damping_n_s_per_m[i]);
        }
        for (k, h) in s.hysteresis.iter().enumerate() {
            if let Some(first) = s.hysteresis[..k].iter().position(|o| o.story == h.story) {
                return Err(LabError::field(
                    "specimen.hysteresis.story",
                    format!(
                        "story {} has two laws (entries {} and {}); give one per story",
                        h.story,
                        first + 1,
                        k + 1
                    ),
                ));
            }
            let Some(story) = structure.stories.get_mut(h.story) else {
                return Err(LabError::field(
                    "specimen.hysteresis.story",
                    format!("story {} does not exist ({n} stories)", h.story),
                ));
            };
            story.law = match h.law {
                HysteresisLaw::Bilinear => eft_core::StoryLaw::Bilinear {
                    post_yield_ratio: h.post_yield_ratio,
                    yield_drift: h.yield_drift_m,
                },
                HysteresisLaw::BoucWen => eft_core::StoryLaw::BoucWen {
                    post_yield_ratio: h.post_yield_ratio,
                    yield_drift: h.yield_drift_m,
                    exponent: h.exponent,
                    beta_share: h.beta_share,
                },
            };
        }
        structure.validate().map_err(LabError::core)?;
        if s.rayleigh_zeta != 0.0 {
            if !(s.rayleigh_zeta > 0.0 && s.rayleigh_zeta < 1.0) {
                return Err(LabError::field(
                    "specimen.rayleigh_zeta",
                    "must be in [0, 1)".into(),
                ));
            }
            let w = structure.natural_frequencies();
            let (w1, w2) = (w[0], w[N - 1]);
            structure.rayleigh = if N == 1 {
                eft_core::Rayleigh::from_modes(s.rayleigh_zeta, w1, w1)
            } else {
                eft_core::Rayleigh::from_modes(s.rayleigh_zeta, w1, w2)
            };
        }
        let Common {
            actuator,
            valve,
            ctrl,
            sensors,
            limits,
            clock,
            shutdown,
        } = self.common()?;
        let c = &self.controller;
        let mut command_masses = structure.mass;
        for m in command_masses.iter_mut() {
            *m *= c.assumed_mass_scale;
        }
        // The structure the controller's predictions assume.
        let mut assumed = crate::setup::assumed_structure(self, &structure).unwrap_or(structure);
        assumed.mass = command_masses;
        Ok(CoreParts {
            config: eft_core::Config {
                plant: eft_core::Plant {
                    structure,
                    actuators: [actuator; N],
                    valves: [valve; N],
                },
                controllers: core::array::from_fn(|i| eft_core::ControllerParams {
                    model: eft_core::MassModel::of(&assumed, i),
                    ..ctrl
                }),
                sensors: [sensors; N],
                limits: [limits; N],
                clock,
                integrator: c.integrator,
                seed: c.seed,
                shutdown,
            },
            command_masses,
        })
    }
}

/// The parts of the core configuration that do not depend on the mass count, built once
/// outside the per-count code.
struct Common {
    actuator: eft_core::Actuator,
    valve: eft_core::Valve,
    ctrl: eft_core::ControllerParams,
    sensors: eft_core::SensorSet,
    limits: eft_core::Limits,
    clock: eft_core::Clock,
    shutdown: eft_core::Shutdown,
}

impl LabConfig {
    /// Actuator, valve, controller, sensors, limits, clock and shutdown, checked.
    fn common(&self) -> Result<Common, LabError> {
        let actuator = self.actuator.to_core();
        let valve = self.valve.to_core(actuator.supply_pressure)?;
        let c = &self.controller;
        let correction = c.correction;
        let mut ctrl = eft_core::ControllerParams::matched(&actuator, &valve, correction);
        ctrl.cf = c.cf_v_per_n;
        ctrl.velocity_source = c.velocity_source;
        ctrl.prediction = c.prediction;
        ctrl.feedforward = c.feedforward;
        ctrl.correction_gain = c.correction_gain;
        ctrl.min_root = c.min_root;
        ctrl.area *= c.assumed_area_scale;
        let ss = &self.sensors;
        for (name, channel) in [
            ("load_cell", &ss.load_cell),
            ("lvdt", &ss.lvdt),
            ("velocity", &ss.velocity),
            ("accelerometer", &ss.accelerometer),
        ] {
            channel.check(name)?;
        }
        let sensors = eft_core::SensorSet {
            force: self.sensors.load_cell.to_core(),
            displacement: self.sensors.lvdt.to_core(),
            velocity: self.sensors.velocity.to_core(),
            acceleration: self.sensors.accelerometer.to_core(),
        };
        let physical = eft_core::Limits::physical(&actuator, &valve);
        let il = &self.interlocks;
        let pick = |v: f64, phys: f64| {
            if !il.enabled || v < 0.0 {
                f64::INFINITY
            } else if v == 0.0 {
                phys
            } else {
                v
            }
        };
        let limits = eft_core::Limits {
            force: pick(il.force_n, physical.force),
            stroke: pick(il.stroke_m, physical.stroke),
            velocity: pick(il.velocity_m_per_s, physical.velocity),
            spool: pick(il.spool, physical.spool),
            pressure: pick(il.pressure_pa, physical.pressure),
            // A velocity limit given in the config is fixed; the physical one follows what
            // the valve can deliver at the load pressure.
            velocity_assist: if il.velocity_m_per_s == 0.0 {
                physical.velocity_assist
            } else {
                0.0
            },
        };
        if !(c.assumed_mass_scale.is_finite() && c.assumed_mass_scale > 0.0) {
            return Err(LabError::field(
                "controller.assumed_mass_scale",
                "must be > 0".into(),
            ));
        }
        if !(c.assumed_stiffness_scale.is_finite() && c.assumed_stiffness_scale > 0.0) {
            return Err(LabError::field(
                "controller.assumed_stiffness_scale",
                "must be > 0".into(),
            ));
        }
        if !(c.assumed_damping_scale.is_finite() && c.assumed_damping_scale >= 0.0) {
            return Err(LabError::field(
                "controller.assumed_damping_scale",
                "must be >= 0".into(),
            ));
        }
        let shutdown = if !(il.ramp_down_s.is_finite() && il.ramp_down_s >= 0.0) {
            return Err(LabError::field(
                "interlocks.ramp_down_s",
                format!(
                    "{} is not a time >= 0 s (0 closes the valves at once)",
                    il.ramp_down_s
                ),
            ));
        } else if il.ramp_down_s == 0.0 {
            eft_core::Shutdown::Close
        } else {
            eft_core::Shutdown::Ramp {
                seconds: il.ramp_down_s,
            }
        };
        Ok(Common {
            actuator,
            valve,
            ctrl,
            sensors,
            limits,
            clock: eft_core::Clock {
                timing: c.timing,
                rate: c.rate_hz,
                substeps: c.substeps,
                delay: c.delay_periods,
                force_loop_multiple: c.force_loop_multiple,
            },
            shutdown,
        })
    }
}

/// Names and one-line descriptions of the built-in presets.
pub fn presets() -> Vec<(&'static str, &'static str, String)> {
    let act = ActuatorConfig::paper().to_core();
    let mut out = vec![
        (
            "specimen",
            "paper",
            "SDOF of Table 1: m = 7940 kg, k = 11.8e6 N/m, c = 12.2e3 N s/m (zeta 2 %, fn 6.13 Hz)"
                .to_string(),
        ),
        (
            "actuator",
            "paper",
            format!(
                "340 kN actuator: A = 0.0174 m^2, C12 = 1.93e-12 m^5/N, ps = 17.2 MPa (A ps = {:.0} kN, kh = {:.4e} N/m)",
                act.force_capacity() / 1e3,
                act.hydraulic_stiffness()
            ),
        ),
    ];
    for name in ["15gpm", "30gpm", "90gpm"] {
        if let Some(v) = ValveConfig::preset(name) {
            if let Ok(core) = v.to_core(act.supply_pressure) {
                let a = eft_core::hydraulics::force_loop_pole(&act, &core, 2.8e-5);
                out.push((
                    "valve",
                    name,
                    format!(
                        "{}-stage, ks = {:.3} L/s, q_max = {:.2} L/s, Kc = {:.3} /V, force-loop pole a = {:.0} /s",
                        v.stages,
                        v.rated_flow_gpm * GPM * 1e3,
                        core.q_max * 1e3,
                        core.drive.kc(),
                        a
                    ),
                ));
            }
        }
    }
    out
}

/// The resolved configuration as TOML (presets expanded).
pub fn to_toml(cfg: &LabConfig) -> Result<String, LabError> {
    toml::to_string(cfg).map_err(LabError::internal)
}

pub use crate::setup::validate;
