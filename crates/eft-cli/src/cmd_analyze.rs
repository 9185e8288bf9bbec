//! `eft analyze`: the linearised loop's eigen table and RK4 limits, and its Bode data.

use std::path::PathBuf;

use clap::Args;
use eft_lab::analysis::{Method, analyse, log_grid};
use eft_lab::error::LabError;

use crate::inputs::ConfigArgs;

/// Arguments of `eft analyze`.
#[derive(Args)]
pub(crate) struct AnalyzeArgs {
    /// Configuration file (TOML); the built-in paper configuration if absent.
    #[arg(value_name = "CONFIG")]
    file: Option<PathBuf>,
    #[command(flatten)]
    config: ConfigArgs,
    /// Write the Bode data (CSV) to this file.
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Overwrite an existing output.
    #[arg(long)]
    force: bool,
    /// Lowest frequency (Hz).
    #[arg(long, default_value_t = 0.1)]
    fmin: f64,
    /// Highest frequency (Hz); default: the controller's Nyquist rate (200 Hz if analog).
    #[arg(long)]
    fmax: Option<f64>,
    /// Frequencies, log-spaced.
    #[arg(long, default_value_t = 400)]
    points: usize,
    /// Sampled loops: continuous plant times ZOH and delay (fundamental only) instead of
    /// the exact response at the sampling instants.
    #[arg(long)]
    hold_delay: bool,
}

/// Print the eigen table; write the Bode CSV if asked.
pub(crate) fn run(args: &AnalyzeArgs) -> Result<(), LabError> {
    let mut config = args.config.clone();
    if let Some(file) = &args.file {
        if config.config.is_some() {
            return Err(LabError::field(
                "CONFIG",
                "give the configuration either as CONFIG or as --config, not both".into(),
            ));
        }
        config.config = Some(file.clone());
    }
    let cfg = config.load()?;
    if let Some(path) = &args.out {
        if path.exists() && !args.force {
            return Err(LabError::OutputExists {
                path: path.display().to_string(),
            });
        }
    }
    let nyquist = if cfg.controller.timing == "analog" {
        200.0
    } else {
        0.5 * cfg.controller.rate_hz
    };
    let fmax = args.fmax.unwrap_or(nyquist);
    if !(args.fmin > 0.0 && fmax > args.fmin && fmax.is_finite()) || args.points < 2 {
        return Err(LabError::field(
            "--fmin/--fmax/--points",
            format!(
                "need 0 < fmin < fmax and at least 2 points, got {} .. {fmax} Hz, {} points",
                args.fmin, args.points
            ),
        ));
    }
    let method = if args.hold_delay {
        Method::HoldDelay
    } else {
        Method::Sampled
    };
    let analysis = analyse(&cfg, &log_grid(args.fmin, fmax, args.points), method)?;
    print!("{}", analysis.table());
    if let Some(path) = &args.out {
        eft_lab::output::write_atomic(path, analysis.bode.to_csv().as_bytes(), args.force)?;
        println!("\nBode data: {}", path.display());
    }
    Ok(())
}
