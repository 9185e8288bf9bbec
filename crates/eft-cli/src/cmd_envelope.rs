//! `eft envelope`: the paper's Fig. 5 servovalve sizing for a record.

use std::path::PathBuf;

use clap::Args;
use eft_lab::envelope::{DEFAULT_ALPHA, analyse, catalogue};
use eft_lab::error::LabError;

use crate::inputs::{ConfigArgs, RecordArgs};

/// Arguments of `eft envelope`.
#[derive(Args)]
pub(crate) struct EnvelopeArgs {
    #[command(flatten)]
    record: RecordArgs,
    #[command(flatten)]
    config: ConfigArgs,
    /// Check only the configured valve (--config / --valve) instead of the catalogue.
    #[arg(long)]
    configured: bool,
    /// Largest spool opening assumed (the paper's conservative 0.8).
    #[arg(long, default_value_t = DEFAULT_ALPHA)]
    alpha: f64,
    /// Write the verdicts as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Overwrite an existing summary.
    #[arg(long)]
    force: bool,
}

/// Analyse and print one line per valve.
pub(crate) fn run(args: &EnvelopeArgs) -> Result<(), LabError> {
    let rec = args.record.request().load()?;
    let cfg = args.config.load()?;
    let valves = if args.configured {
        vec![cfg.valve.clone()]
    } else {
        catalogue()
    };
    let inputs = crate::inputs::input_paths(&args.record, &args.config);
    let mut outputs = eft_io::output::Outputs::new(&inputs, args.force);
    if let Some(path) = &args.summary {
        outputs.reserve(path)?;
    }
    let report = analyse(&rec, &cfg, &valves, args.alpha)?;
    println!(
        "record  {}: {} samples, dt {} s; alpha = {}, f_max = A ps = {:.1} kN",
        report.record.path,
        report.record.npts,
        report.record.dt_s,
        report.alpha,
        report.f_max_n / 1e3
    );
    println!(
        "\nvalve    verdict     first exit s  worst margin (f_max)  at s     peak flow/q_max  peak force/f_max  max opening"
    );
    for v in &report.valves {
        println!(
            "{:<8} {:<11} {:>12} {:>21.3} {:>7.3} {:>16.3} {:>17.3} {:>12}",
            v.name,
            if v.adequate { "adequate" } else { "INADEQUATE" },
            v.first_exceedance_s
                .map(|t| format!("{t:.3}"))
                .unwrap_or_else(|| "never".into()),
            v.worst_margin_fraction,
            v.worst_time_s,
            v.peak_flow_fraction,
            v.peak_force_fraction,
            v.max_required_opening
                .map(|a| format!("{a:.3}"))
                .unwrap_or_else(|| "-".into()),
        );
    }
    match &report.smallest_adequate {
        Some(name) => println!("\nsmallest adequate valve: {name}"),
        None => println!("\nno valve checked is adequate"),
    }
    if let Some(path) = &args.summary {
        let json =
            serde_json::to_string_pretty(&report).map_err(|e| LabError::Internal(e.to_string()))?;
        outputs.set(path, json.into_bytes())?;
        outputs.commit()?;
        println!("summary {}", path.display());
    }
    Ok(())
}
