//! `eft rate-study`: tracking error across controller rates, delays, timings and remedies.

use clap::Args;
use eft_lab::error::LabError;
use eft_lab::studies::{RateStudy, rate_study};

use crate::cmd_studies::{StudyOutput, finish};
use crate::inputs::{ConfigArgs, RecordArgs};

/// Arguments of `eft rate-study`.
#[derive(Args)]
pub(crate) struct RateStudyArgs {
    #[command(flatten)]
    record: RecordArgs,
    #[command(flatten)]
    config: ConfigArgs,
    /// Controller rates (Hz).
    #[arg(long, value_delimiter = ',', default_value = "512,1024,2048,4096,8192")]
    rates: Vec<f64>,
    /// Computation delays (controller periods).
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    delays: Vec<usize>,
    /// Timing set-ups.
    #[arg(long, value_delimiter = ',', default_value = "digital,mixed", value_parser = crate::inputs::choice::<eft_core::Timing>())]
    timings: Vec<eft_core::Timing>,
    /// Remedies: none, correction, prediction (first order), feedforward (first order +
    /// feedforward), and feedforward with the second, model, polynomial or adaptive
    /// predictor.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "none,correction,prediction,feedforward,second,model,polynomial,adaptive"
    )]
    remedies: Vec<String>,
    #[command(flatten)]
    output: StudyOutput,
}

/// Run the study.
pub(crate) fn run(args: &RateStudyArgs) -> Result<(), LabError> {
    let inputs = crate::inputs::input_paths(&args.record, &args.config);
    let outputs = args.output.reserve(&inputs)?;
    let rec = args.record.request().load()?;
    let cfg = args.config.load()?;
    let study = RateStudy {
        rates_hz: args.rates.clone(),
        delays: args.delays.clone(),
        timings: args.timings.clone(),
        remedies: args.remedies.clone(),
    };
    let result = rate_study(&rec, &cfg, &study, args.output.threads)?;
    finish(&result, &args.output, outputs)
}
