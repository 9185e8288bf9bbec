//! `eft robustness`: tracking error against mismatched parameters and imperfect sensors.

use clap::Args;
use eft_lab::config::PredictionChoice;
use eft_lab::error::LabError;
use eft_lab::studies::{default_factors, robustness};

use crate::cmd_studies::{StudyOutput, finish};
use crate::inputs::{ConfigArgs, RecordArgs};

/// Arguments of `eft robustness`.
#[derive(Args)]
pub(crate) struct RobustnessArgs {
    #[command(flatten)]
    record: RecordArgs,
    #[command(flatten)]
    config: ConfigArgs,
    /// Only these factors: correction_gain, assumed_mass, assumed_stiffness,
    /// assumed_damping, velocity_noise_m_per_s, velocity_delay_periods (default: all).
    #[arg(long, value_delimiter = ',')]
    factors: Vec<String>,
    /// Repeat every factor for each of these velocity predictors: none, first, second,
    /// model, polynomial, adaptive, or all (default: the configuration's own).
    #[arg(long, value_delimiter = ',', value_parser = parse_predictions)]
    predictions: Vec<Vec<PredictionChoice>>,
    /// Study the configuration as given; by default the study is around the comparison
    /// set's `best` variant of it (the correction matching the flow law, model-based
    /// prediction and feedforward).
    #[arg(long)]
    as_configured: bool,
    #[command(flatten)]
    output: StudyOutput,
}

fn parse_predictions(s: &str) -> Result<Vec<PredictionChoice>, String> {
    if s == "all" {
        return Ok(<PredictionChoice as eft_core::Choice>::ALL.to_vec());
    }
    eft_lab::config::parse_prediction(s).map(|p| vec![p])
}

/// Run the study.
pub(crate) fn run(args: &RobustnessArgs) -> Result<(), LabError> {
    let inputs = crate::inputs::input_paths(&args.record, &args.config);
    let outputs = args.output.reserve(&inputs)?;
    let rec = args.record.request().load()?;
    let mut cfg = args.config.load()?;
    if !args.as_configured {
        if let Some(best) = eft_lab::run::comparison_set(&cfg).pop() {
            cfg = best.config;
        }
    }
    let mut factors = default_factors();
    if !args.factors.is_empty() {
        for name in &args.factors {
            if !factors.iter().any(|f| &f.name == name) {
                eft_lab::studies::with_factor(&cfg, name, 1.0)?;
            }
        }
        factors.retain(|f| args.factors.contains(&f.name));
    }
    let predictions: Vec<PredictionChoice> = args.predictions.concat();
    let result = robustness(&rec, &cfg, &predictions, &factors, args.output.threads)?;
    finish(&result, &args.output, outputs)
}
