//! What a front end asks for, in one place: a record file with its reading options and
//! processing (segment, scale), and configuration overrides from flags.

use std::path::PathBuf;

use crate::config::LabConfig;
use crate::error::LabError;
use eft_io::record::{self, Format, ReadOptions, Record, Units};

/// A record to load and prepare.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordRequest {
    /// The file.
    pub path: PathBuf,
    /// Force a format (else from the extension and contents).
    pub format: Option<Format>,
    /// Units of the values (overrides the file's).
    pub units: Option<Units>,
    /// Sample interval (s) for formats without one.
    pub dt: Option<f64>,
    /// Keep from this time (s).
    pub from: Option<f64>,
    /// Keep up to this time (s).
    pub to: Option<f64>,
    /// Multiply every value.
    pub scale: Option<f64>,
    /// Scale to this peak ground acceleration (in g).
    pub pga_g: Option<f64>,
    /// Resample to this interval (s), linearly (the record's own interpretation).
    pub resample_dt: Option<f64>,
}

impl RecordRequest {
    /// Read, segment, scale and resample, in that order.
    pub fn load(&self) -> Result<Record, LabError> {
        let options = ReadOptions {
            format: self.format,
            dt: self.dt,
            units: self.units,
        };
        let mut rec = record::read(&self.path, &options)?;
        if self.from.is_some() || self.to.is_some() {
            let from = self.from.unwrap_or(0.0);
            let to = self.to.unwrap_or(rec.duration());
            rec = rec.segment(from, to)?;
        }
        if self.scale.is_some() && self.pga_g.is_some() {
            return Err(LabError::field(
                "record",
                "give a scale or a PGA, not both".into(),
            ));
        }
        if let Some(s) = self.scale {
            rec = rec.scale(s)?;
        }
        if let Some(pga) = self.pga_g {
            rec = rec.scale_to_pga(pga * record::G)?;
        }
        if let Some(dt) = self.resample_dt {
            rec = rec.resample(dt)?;
        }
        Ok(rec)
    }
}

/// Configuration overrides a front end offers as flags; `None` leaves the config's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Valve preset ("15gpm", "30gpm", "90gpm").
    pub valve: Option<String>,
    /// Flow law.
    pub flow: Option<eft_core::FlowLaw>,
    /// Timing.
    pub timing: Option<eft_core::Timing>,
    /// Controller rate (Hz).
    pub rate_hz: Option<f64>,
    /// Computation delay (periods).
    pub delay_periods: Option<usize>,
    /// RK4 substeps per period.
    pub substeps: Option<usize>,
    /// Correction.
    pub correction: Option<eft_core::Correction>,
    /// Velocity prediction.
    pub prediction: Option<crate::config::PredictionChoice>,
    /// Digital timing: inner force-loop periods per controller period.
    pub force_loop_multiple: Option<usize>,
    /// Force-loop feedforward.
    pub feedforward: Option<bool>,
}

impl Overrides {
    /// Apply to `cfg`; a valve preset replaces the whole valve section (keeping its flow law
    /// unless `flow` is given too).
    pub fn apply(&self, cfg: &mut LabConfig) -> Result<(), LabError> {
        use toml::Value as V;
        let int = |n: usize| V::Integer(i64::try_from(n).unwrap_or(i64::MAX));
        let pairs = [
            ("valve.preset", self.valve.clone().map(V::from)),
            ("valve.flow", self.flow.map(|c| V::from(c.name()))),
            ("controller.timing", self.timing.map(|c| V::from(c.name()))),
            ("controller.rate_hz", self.rate_hz.map(V::Float)),
            ("controller.delay_periods", self.delay_periods.map(int)),
            ("controller.substeps", self.substeps.map(int)),
            (
                "controller.correction",
                self.correction.map(|c| V::from(c.name())),
            ),
            (
                "controller.prediction",
                self.prediction.map(|p| V::from(p.name())),
            ),
            ("controller.feedforward", self.feedforward.map(V::Boolean)),
            (
                "controller.force_loop_multiple",
                self.force_loop_multiple.map(int),
            ),
        ];
        for (key, value) in pairs {
            if let Some(v) = value {
                cfg.set(key, v)?;
            }
        }
        Ok(())
    }
}

/// Re-exported from `eft-io`, where the input readers now live, so that
/// `eft_lab::inputs::read_file` and the MCAP reader's `crate::inputs::read_file` keep
/// working while `mcap_in.rs` is rewritten elsewhere; new code calls `eft_io::input`.
pub use eft_io::input::{MAX_STREAM_INPUT, read_file, read_text};
