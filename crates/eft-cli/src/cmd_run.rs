//! `eft run`: one record through the closed loop, as the comparison set or a single run.

use std::path::PathBuf;

use clap::Args;
use eft_io::output::Outputs;
use eft_io::record::Record;
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::mcap_out::{Compression, Encoding, McapOptions, Precision};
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
    /// MCAP value type: f32 (default, half the size) or f64 (the run's values bit for bit).
    #[arg(long, value_name = "f32|f64", default_value = "f32")]
    mcap_precision: String,
    /// MCAP chunk compression (zstd needs eft built with its `zstd` cargo feature).
    #[arg(long, value_name = "lz4|zstd|none", default_value = "lz4")]
    mcap_compression: String,
    /// MCAP codec level (zstd 1..=22, lz4 0..=16; 0 is the codec's default).
    #[arg(long, value_name = "N", default_value_t = eft_lab::mcap_float::DEFAULT_LEVEL)]
    mcap_level: u32,
    /// zstd worker threads (0 compresses on the writing thread).
    #[arg(long, value_name = "N", default_value_t = eft_lab::mcap_float::DEFAULT_THREADS)]
    mcap_threads: u32,
    /// Same as `--mcap-compression zstd` (kept for scripts that pass it).
    #[arg(long, hide = true, conflicts_with = "mcap_compression")]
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
    let mcap = if args.no_mcap {
        None
    } else {
        let options = mcap_options(args)?;
        eft_lab::mcap_out::check_options(&options)?;
        files.reserve(&args.out)?;
        Some(options)
    };
    if let Some(path) = &args.summary {
        files.reserve(path)?;
    }
    if args.stream {
        return stream(args, &rec, &variants[0].config, files);
    }
    // With a file, the runs are written while they are simulated, holding only what the
    // summaries read; without one, nothing but that is kept.
    let (summaries, mcap_line) = match &mcap {
        Some(options) => {
            let done =
                eft_lab::run_file::run_into(files.file(&args.out)?, &rec, &variants, options)?;
            let stats = &done.stats;
            let line = format!(
                "mcap    {} ({} bytes, {} messages, {:.1} bytes/message, {} {}; written during the run, writer busy {:.3} s, done {:.3} s after its last period)",
                args.out.display(),
                stats.bytes,
                stats.total_messages,
                stats.bytes_per_message,
                options.encoding.precision.name(),
                options.encoding.compression.name(),
                done.writer_busy_s,
                done.after_runs_s,
            );
            (done.summaries, Some(line))
        }
        None => (eft_lab::run::summary_all(&rec, &variants)?, None),
    };
    let summary = Summary::new(&rec, summaries);
    print!("{}", summary.table());
    let mut written = Vec::new();
    if let Some(path) = &args.summary {
        files.set(path, summary.to_json().into_bytes())?;
        written.push(format!("summary {}", path.display()));
    }
    written.extend(mcap_line);
    files.commit()?;
    for line in written {
        println!("{line}");
    }
    Ok(())
}

/// The MCAP options of the flags.
fn mcap_options(args: &RunArgs) -> Result<McapOptions, LabError> {
    let compression = if args.zstd {
        Compression::Zstd
    } else {
        Compression::parse("--mcap-compression", &args.mcap_compression)?
    };
    Ok(McapOptions {
        decimate: args.decimate,
        encoding: Encoding {
            precision: Precision::parse("--mcap-precision", &args.mcap_precision)?,
            compression,
            level: args.mcap_level,
            threads: args.mcap_threads,
        },
        overwrite: args.force,
    })
}

/// `--stream`: simulate and write the MCAP file sample by sample.
fn stream(
    args: &RunArgs,
    rec: &Record,
    cfg: &LabConfig,
    mut files: Outputs,
) -> Result<(), LabError> {
    let options = mcap_options(args)?;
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
