//! `eft analyze`: the linearised loop's eigen table and RK4 limits, and its Bode data.

use std::path::{Path, PathBuf};

use clap::Args;
use eft_analysis::response::{Bode, Quantity};
use eft_analysis::{LinearModel, Method, analyse};
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_report::figures::{VLine, bode_figure};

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
    /// Write Bode plots of F/f_cmd and x/f_cmd to STEM-force.{svg,png} and
    /// STEM-displacement.{svg,png}.
    #[arg(long, value_name = "STEM")]
    plot: Option<PathBuf>,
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
    /// Also analyse every velocity predictor with the configured correction and
    /// feedforward: stability, F/f_cmd at fn, and the stable range of correction gain.
    #[arg(long)]
    compensators: bool,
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
    // Every output checked before the work and committed together after it.
    let mut outputs = eft_io::output::Outputs::new(
        &config
            .config
            .iter()
            .map(PathBuf::as_path)
            .collect::<Vec<_>>(),
        args.force,
    );
    if let Some(path) = &args.out {
        outputs.reserve(path)?;
    }
    if let Some(stem) = &args.plot {
        for path in plot_stems(stem) {
            for ext in ["svg", "png"] {
                outputs.reserve(&path.with_extension(ext))?;
            }
        }
    }
    // The library names the grid's fields; here they are flags.
    let grid = eft_analysis::frequency_grid(&cfg, args.fmin, args.fmax, args.points).map_err(
        |e| match e {
            LabError::Field { key, message } => LabError::Field {
                key: format!("--{}", key.replace('/', "/--")),
                message,
            },
            e => e,
        },
    )?;
    let method = if args.hold_delay {
        Method::HoldDelay
    } else {
        Method::Sampled
    };
    let analysis = analyse(&cfg, &grid, method)?;
    print!("{}", analysis.table());
    if args.compensators {
        let rows = eft_analysis::compensators::compensators(&cfg)?;
        print!("\n{}", eft_analysis::compensators::table(&rows));
    }
    if let Some(path) = &args.out {
        outputs.set(path, analysis.bode.to_csv().into_bytes())?;
    }
    if let Some(stem) = &args.plot {
        plot(&analysis.bode, &cfg, stem, &mut outputs)?;
    }
    outputs.commit()?;
    if let Some(path) = &args.out {
        println!("\nBode data: {}", path.display());
    }
    if let Some(stem) = &args.plot {
        for path in plot_stems(stem) {
            println!("Bode plot: {}.{{svg,png}}", path.display());
        }
    }
    Ok(())
}

/// The force and displacement figures' stems: `{stem}-force`, `{stem}-displacement`.
fn plot_stems(stem: &Path) -> [PathBuf; 2] {
    let name = stem.file_name().map(|n| n.to_string_lossy().into_owned());
    let name = name.unwrap_or_else(|| "bode".into());
    ["force", "displacement"].map(|what| stem.with_file_name(format!("{name}-{what}")))
}

/// The two Bode figures, with the specimen's first natural frequency marked.
fn plot(
    bode: &Bode,
    cfg: &LabConfig,
    stem: &Path,
    outputs: &mut eft_io::output::Outputs,
) -> Result<(), LabError> {
    let model = LinearModel::build(cfg)?;
    let fn_hz = model
        .natural_frequencies
        .first()
        .map(|w| w / (2.0 * std::f64::consts::PI));
    let vlines: Vec<VLine> = fn_hz
        .map(|f| VLine {
            label: format!("fn = {f:.3} Hz"),
            x: f,
        })
        .into_iter()
        .collect();
    let [force_stem, displacement_stem] = plot_stems(stem);
    for (quantity, path, title) in [
        (
            Quantity::Force,
            force_stem,
            "force over its command, F/f_cmd",
        ),
        (
            Quantity::Displacement,
            displacement_stem,
            "displacement over the force command, x/f_cmd (m/N)",
        ),
    ] {
        bode_figure(bode, quantity, title, &vlines)?.stage(&path, outputs)?;
    }
    Ok(())
}
