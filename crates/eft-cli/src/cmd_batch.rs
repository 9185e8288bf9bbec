//! `eft batch SWEEP.toml`: a sweep, with a progress bar, resumable.

use std::path::PathBuf;

use clap::Args;
use eft_lab::batch::{BatchOutput, load_sweep, run_sweep};
use eft_lab::error::LabError;

/// Arguments of `eft batch`.
#[derive(Args)]
pub(crate) struct BatchArgs {
    /// The sweep file (see the README for its keys).
    sweep: PathBuf,
    /// Output directory for results.csv and results.jsonl.
    #[arg(long, value_name = "DIR", default_value = "sweep-out")]
    out: PathBuf,
    /// Worker threads (0 = every core); the results do not depend on it.
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// Run the sweep.
pub(crate) fn run(args: &BatchArgs) -> Result<(), LabError> {
    let sweep = load_sweep(&args.sweep)?;
    let bar = indicatif::ProgressBar::new(sweep.runs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let out = BatchOutput {
        dir: args.out.clone(),
    };
    let rows = run_sweep(&sweep, &out, args.threads, &|done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    println!(
        "{} runs ({} failed) -> {}",
        rows.len(),
        failed,
        args.out.join("results.csv").display()
    );
    for r in rows.iter().filter(|r| r.error.is_some()) {
        println!("  run {}: {}", r.id, r.error.as_deref().unwrap_or(""));
    }
    Ok(())
}
