//! `eft report RUN.mcap|SWEEP.csv`: a self-contained HTML page of a run or a sweep.

use std::path::PathBuf;

use clap::Args;
use eft_lab::error::LabError;

/// Arguments of `eft report`.
#[derive(Args)]
pub(crate) struct ReportArgs {
    /// An MCAP file of `eft run`, or a results.csv of `eft batch`, `eft rate-study` or
    /// `eft robustness`.
    input: PathBuf,
    /// The HTML page to write (default: the input with .html).
    #[arg(long, value_name = "FILE.html")]
    out: Option<PathBuf>,
    /// Also write every figure as SVG and PNG into this directory.
    #[arg(long, value_name = "DIR")]
    figures: Option<PathBuf>,
    /// Overwrite existing outputs.
    #[arg(long)]
    force: bool,
}

/// Build and write the report.
pub(crate) fn run(args: &ReportArgs) -> Result<(), LabError> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.input.with_extension("html"));
    let mut outputs = eft_io::output::Outputs::new(&[&args.input], args.force);
    outputs.reserve(&out)?;
    let report = eft_report::html::report(&args.input)?;
    eft_report::html::stage(&report, &out, args.figures.as_deref(), &mut outputs)?;
    outputs.commit()?;
    println!("{} figures -> {}", report.figures.len(), out.display());
    if let Some(dir) = &args.figures {
        println!("figures (SVG and PNG) -> {}", dir.display());
    }
    Ok(())
}
