//! Shared output of `eft rate-study` and `eft robustness`: the CSV, the table, the report.

use std::path::PathBuf;

use clap::Args;
use eft_io::output::Outputs;
use eft_lab::error::LabError;
use eft_lab::studies::StudyResult;

/// Where a study writes.
#[derive(Args, Clone, Debug)]
pub(crate) struct StudyOutput {
    /// The results table (the columns of `eft batch`'s results.csv).
    #[arg(long, value_name = "FILE.csv")]
    pub(crate) out: PathBuf,
    /// Also write the HTML report (figures and table) here.
    #[arg(long, value_name = "FILE.html")]
    pub(crate) report: Option<PathBuf>,
    /// Worker threads (0 = every core); the results do not depend on it.
    #[arg(long, default_value_t = 0)]
    pub(crate) threads: usize,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub(crate) force: bool,
}

impl StudyOutput {
    /// The study's outputs, checked before the work (none may be one of `inputs`).
    pub(crate) fn reserve(&self, inputs: &[&std::path::Path]) -> Result<Outputs, LabError> {
        let mut outputs = Outputs::new(inputs, self.force);
        outputs.reserve(&self.out)?;
        if let Some(report) = &self.report {
            outputs.reserve(report)?;
        }
        Ok(outputs)
    }
}

/// Write the CSV (and report), print the force and displacement errors of every row.
pub(crate) fn finish(
    result: &StudyResult,
    out: &StudyOutput,
    mut outputs: Outputs,
) -> Result<(), LabError> {
    let csv = result.to_csv();
    outputs.set(&out.out, csv.clone().into_bytes())?;
    if let Some(html) = &out.report {
        let report = eft_report::html::sweep_report(&csv, &out.out.display().to_string())?;
        eft_report::html::stage(&report, html, None, &mut outputs)?;
    }
    outputs.commit()?;
    let mut header: Vec<String> = result.keys.iter().map(|k| short(k).to_string()).collect();
    header.extend(["force norm %", "displ norm %", "F delay ms"].map(String::from));
    // Each column as wide as its widest cell (a factor name is longer than a number).
    let mut width: Vec<usize> = header.iter().map(|h| h.len().max(13) + 1).collect();
    for r in &result.rows {
        for (w, k) in width.iter_mut().zip(&result.keys) {
            let cell = r.params.get(k).map_or(0, String::len);
            *w = (*w).max(cell + 1);
        }
    }
    let line = |cells: &[String]| -> String {
        cells
            .iter()
            .zip(width.iter().chain(std::iter::repeat(&14)))
            .map(|(c, w)| format!("{c:>w$}"))
            .collect()
    };
    println!("{}", line(&header));
    for r in &result.rows {
        let mut cells: Vec<String> = result
            .keys
            .iter()
            .map(|k| r.params.get(k).cloned().unwrap_or_default())
            .collect();
        match (&r.summary, &r.error) {
            (Some(s), _) => {
                let m = eft_lab::batch::metric_numbers(s);
                cells.extend([m[1], m[4], m[0]].map(|v| format!("{v:.3}")));
            }
            (None, e) => cells.push(format!("failed: {}", e.as_deref().unwrap_or(""))),
        }
        println!("{}", line(&cells));
    }
    println!("{} runs -> {}", result.rows.len(), out.out.display());
    if let Some(html) = &out.report {
        println!("report -> {}", html.display());
    }
    Ok(())
}

fn short(key: &str) -> &str {
    key.rsplit_once('.').map_or(key, |(_, s)| s)
}
