//! `eft run`: one record through the closed loop, as the comparison set or a single run.

use std::path::PathBuf;

use clap::Args;
use eft_io::output::Outputs;
use eft_io::record::Record;
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::mcap_out::{McapOptions, McapRun};
use eft_lab::report::Summary;
use eft_lab::run::{Variant, comparison_set};

use crate::inputs::{ConfigArgs, RecordArgs, input_paths};

/// Arguments of `eft run`.
#[derive(Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    record: RecordArgs,
    #[command(flatten)]
    config: ConfigArgs,
    /// Run the configuration as given instead of the comparison set (no correction, linear
    /// correction, correction + prediction + feedforward).
    #[arg(long)]
    single: bool,
    /// Write the summary as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Write every signal to this MCAP file.
    #[arg(long, value_name = "FILE.mcap", default_value = "run.mcap")]
    out: PathBuf,
    /// Do not write the MCAP file.
    #[arg(long)]
    no_mcap: bool,
    /// Keep every K-th sample in the MCAP file.
    #[arg(long, value_name = "K", default_value_t = 1)]
    decimate: usize,
    /// Compress the MCAP file with zstd.
    #[arg(long)]
    zstd: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
    /// Stream the run to the MCAP file while it is simulated, in memory that does not grow
    /// with the run (for hour-long runs; with --single; the summary keeps peaks and the trip).
    #[arg(long, requires = "single", conflicts_with = "no_mcap")]
    stream: bool,
}

/// Run, print the table, write the outputs.
pub(crate) fn run(args: &RunArgs) -> Result<(), LabError> {
    let rec = args.record.request().load()?;
    let cfg = args.config.load()?;
    eft_lab::config::validate(&cfg)?;
    let variants = if args.single {
        vec![Variant {
            name: "run".into(),
            config: cfg,
        }]
    } else {
        comparison_set(&cfg)
    };
    // Refuse bad outputs (existing, a directory, unwritable, an input, each other) before
    // the work, and commit them together after it.
    let mut files = Outputs::new(&input_paths(&args.record, &args.config), args.force);
    if !args.no_mcap {
        files.reserve(&args.out)?;
    }
    if let Some(path) = &args.summary {
        files.reserve(path)?;
    }
    if args.stream {
        return stream(args, &rec, &variants[0].config, files);
    }
    let outputs = eft_lab::run::run_all(&rec, &variants)?;
    let summary = Summary::new(&rec, outputs.iter().map(|o| o.summary.clone()).collect());
    print!("{}", summary.table());
    let mut written = Vec::new();
    if let Some(path) = &args.summary {
        files.set(path, summary.to_json().into_bytes())?;
        written.push(format!("summary {}", path.display()));
    }
    if !args.no_mcap {
        let runs: Vec<McapRun<'_>> = variants
            .iter()
            .zip(&outputs)
            .map(|(v, o)| McapRun {
                config: &v.config,
                output: o,
            })
            .collect();
        let options = McapOptions {
            decimate: args.decimate,
            compression: args.zstd,
            overwrite: args.force,
        };
        let stats = eft_lab::mcap_out::write_into(files.file(&args.out)?, &rec, &runs, &options)?;
        written.push(format!(
            "mcap    {} ({} bytes, {} messages, {:.1} bytes/message)",
            args.out.display(),
            stats.bytes,
            stats.total_messages,
            stats.bytes_per_message
        ));
    }
    files.commit()?;
    for line in written {
        println!("{line}");
    }
    Ok(())
}

/// `--stream`: simulate and write the MCAP file sample by sample.
fn stream(
    args: &RunArgs,
    rec: &Record,
    cfg: &LabConfig,
    mut files: Outputs,
) -> Result<(), LabError> {
    let options = McapOptions {
        decimate: args.decimate,
        compression: args.zstd,
        overwrite: args.force,
    };
    let (summary, bytes) = eft_lab::stream::run_into(rec, cfg, files.file(&args.out)?, &options)?;
    println!(
        "streamed {} steps ({:.1} s at {} Hz): peak force {:.1} N, peak |F - f_cmd| {:.1} N, interlock {}",
        summary.steps,
        summary.duration_s,
        summary.rate_hz,
        summary.peak_force_n.iter().copied().fold(0.0, f64::max),
        summary
            .peak_force_error_n
            .iter()
            .copied()
            .fold(0.0, f64::max),
        summary.interlock.as_ref().map_or("ok", |t| t.limit.name())
    );
    if let Some(path) = &args.summary {
        let json = serde_json::to_string_pretty(&summary)
            .map_err(|e| LabError::Internal(e.to_string()))?;
        files.set(path, json.into_bytes())?;
    }
    files.commit()?;
    if let Some(path) = &args.summary {
        println!("summary {}", path.display());
    }
    println!(
        "mcap    {} ({} bytes, {} messages)",
        args.out.display(),
        bytes,
        summary.messages
    );
    Ok(())
}
