//! Flags shared by subcommands that read a record and a configuration.

use clap::builder::TypedValueParser;
use eft_core::{Choice, Correction, FlowLaw, Timing};
use std::path::{Path, PathBuf};

use clap::Args;
use eft_io::record::{Format, Units};
use eft_lab::config::{LabConfig, PredictionChoice};
use eft_lab::error::LabError;
use eft_lab::inputs::{Overrides, RecordRequest};

/// Which record, how to read it, and what to do to it.
#[derive(Args, Clone, Debug)]
pub(crate) struct RecordArgs {
    /// Ground-motion record (PEER .AT2, two-column CSV, eqsig or single-column text).
    #[arg(long, value_name = "FILE")]
    pub(crate) record: PathBuf,
    /// Force the format: at2, csv, single or eqsig.
    #[arg(long, value_parser = parse_format)]
    pub(crate) format: Option<Format>,
    /// Units of the values (overrides the file's): g, cm/s2 (gal), m/s2.
    #[arg(long, value_parser = parse_units)]
    pub(crate) units: Option<Units>,
    /// Sample interval (s), for single-column files.
    #[arg(long)]
    pub(crate) dt: Option<f64>,
    /// Start of the segment to run (s).
    #[arg(long)]
    pub(crate) from: Option<f64>,
    /// End of the segment to run (s).
    #[arg(long)]
    pub(crate) to: Option<f64>,
    /// Scale the record by this factor.
    #[arg(long)]
    pub(crate) scale: Option<f64>,
    /// Scale the record to this peak ground acceleration (g).
    #[arg(long, value_name = "G")]
    pub(crate) pga: Option<f64>,
    /// Resample the record to this interval (s) before the run (linear between samples,
    /// which is how the simulation reads a record anyway).
    #[arg(long, value_name = "S")]
    pub(crate) resample: Option<f64>,
}

fn parse_format(s: &str) -> Result<Format, String> {
    s.parse()
        .map_err(|e: eft_io::record::RecordError| e.to_string())
}

fn parse_units(s: &str) -> Result<Units, String> {
    s.parse()
        .map_err(|e: eft_io::record::RecordError| e.to_string())
}

impl RecordArgs {
    /// The record request these flags describe.
    pub(crate) fn request(&self) -> RecordRequest {
        RecordRequest {
            path: self.record.clone(),
            format: self.format,
            units: self.units,
            dt: self.dt,
            from: self.from,
            to: self.to,
            scale: self.scale,
            pga_g: self.pga,
            resample_dt: self.resample,
        }
    }
}

/// The configuration file and the flags that override it.
#[derive(Args, Clone, Debug)]
pub(crate) struct ConfigArgs {
    /// Configuration file (TOML; see `eft config --dump`); default: the paper's specimen and
    /// 90 gpm valve, digital controller at 4096 Hz.
    #[arg(long, value_name = "FILE")]
    pub(crate) config: Option<PathBuf>,
    /// Valve preset: 15gpm, 30gpm or 90gpm.
    #[arg(long)]
    pub(crate) valve: Option<String>,
    /// Flow law.
    #[arg(long, value_parser = choice::<FlowLaw>())]
    pub(crate) flow: Option<FlowLaw>,
    /// Controller timing.
    #[arg(long, value_parser = choice::<Timing>())]
    pub(crate) timing: Option<Timing>,
    /// Controller rate (Hz).
    #[arg(long, value_name = "HZ")]
    pub(crate) rate: Option<f64>,
    /// Computation delay (controller periods).
    #[arg(long, value_name = "PERIODS")]
    pub(crate) delay: Option<usize>,
    /// RK4 substeps per controller period.
    #[arg(long)]
    pub(crate) substeps: Option<usize>,
    /// Velocity feedback correction (with --single).
    #[arg(long, value_parser = choice::<Correction>())]
    pub(crate) correction: Option<Correction>,
    /// Predict the velocity across the hold and delay (with --single): none, first,
    /// second, model, polynomial or adaptive; the flag alone picks the best (model).
    #[arg(long, value_name = "KIND", num_args = 0..=1, default_missing_value = "model", value_parser = parse_prediction)]
    pub(crate) prediction: Option<PredictionChoice>,
    /// Digital timing: close an inner force loop at this multiple of the controller rate
    /// (its own hold, no delay; the substeps must be a multiple of it).
    #[arg(long, value_name = "M")]
    pub(crate) force_loop_multiple: Option<usize>,
    /// Feed the command forward through the inverse force-loop lag (with --single).
    #[arg(long)]
    pub(crate) feedforward: bool,
}

/// A clap parser for a core [`Choice`]: its names are the possible values, listed in
/// `--help` and in the error for any other value.
pub(crate) fn choice<T: Choice + Clone + Send + Sync>() -> impl TypedValueParser<Value = T> {
    let names: Vec<&'static str> = T::ALL.iter().map(|c| c.name()).collect();
    clap::builder::PossibleValuesParser::new(names)
        .try_map(|s: String| T::from_name(&s).ok_or_else(|| format!("no choice {s:?}")))
}

fn parse_prediction(s: &str) -> Result<PredictionChoice, String> {
    eft_lab::config::parse_prediction(s)
}

impl ConfigArgs {
    /// Load the configuration and apply the flags.
    pub(crate) fn load(&self) -> Result<LabConfig, LabError> {
        let mut cfg = match &self.config {
            Some(path) => eft_lab::config::load_config(path)?,
            None => LabConfig::default(),
        };
        Overrides {
            valve: self.valve.clone(),
            flow: self.flow,
            timing: self.timing,
            rate_hz: self.rate,
            delay_periods: self.delay,
            substeps: self.substeps,
            correction: self.correction,
            prediction: self.prediction,
            force_loop_multiple: self.force_loop_multiple,
            feedforward: self.feedforward.then_some(true),
        }
        .apply(&mut cfg)?;
        Ok(cfg)
    }
}

/// The files a command reads (its record and its configuration, if any): no output may be
/// one of them (`eft_io::output::Outputs`).
pub(crate) fn input_paths<'a>(record: &'a RecordArgs, config: &'a ConfigArgs) -> Vec<&'a Path> {
    let mut inputs = vec![record.record.as_path()];
    inputs.extend(config.config.as_deref());
    inputs
}
