//! `eft rt`: the closed loop (or the controller alone) paced by a real-time clock, with
//! compute time, wake-up latency and deadline misses.

use std::path::PathBuf;

use clap::Args;
use eft_lab::error::LabError;
use eft_rt::{Mode, RtOptions};

use crate::inputs::{ConfigArgs, RecordArgs};

/// Arguments of `eft rt`.
#[derive(Args)]
pub(crate) struct RtArgs {
    #[command(flatten)]
    record: RecordArgs,
    #[command(flatten)]
    config: ConfigArgs,
    /// Run for this long (s); the loop runs rate × duration periods (`--rate` sets the
    /// loop rate, the controller rate: 1024, 2048 or 4096 Hz are typical).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    duration: f64,
    /// Run the controller alone on synthetic measurements instead of the simulation.
    #[arg(long)]
    controller_only: bool,
    /// SCHED_FIFO priority of the loop thread (1-99).
    #[arg(long, value_name = "P", default_value_t = 80, value_parser = clap::value_parser!(i32).range(1..=99))]
    priority: i32,
    /// Stay under the normal scheduler and do not lock memory.
    #[arg(long)]
    no_rt: bool,
    /// Records the ring buffer to the writer thread holds.
    #[arg(long, value_name = "N", default_value_t = 8192)]
    ring: usize,
    /// Write every period's timings and signals to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Overwrite an existing output file.
    #[arg(long)]
    force: bool,
}

/// Pace the loop and print its report.
pub(crate) fn run(args: &RtArgs) -> Result<(), LabError> {
    // The MCAP output is checked here (not an input, not a directory, writable) before the
    // paced run; eft-rt writes and commits it.
    if let Some(out) = &args.out {
        let inputs = crate::inputs::input_paths(&args.record, &args.config);
        eft_io::output::Outputs::new(&inputs, args.force).reserve(out)?;
    }
    let rec = args.record.request().load()?;
    let cfg = args.config.load()?;
    let options = RtOptions {
        mode: if args.controller_only {
            Mode::ControllerOnly
        } else {
            Mode::Simulation
        },
        duration_s: args.duration,
        fifo_priority: (!args.no_rt).then_some(args.priority),
        lock_memory: !args.no_rt,
        ring_capacity: args.ring,
        out: args.out.clone(),
        overwrite: args.force,
    };
    let report = eft_rt::run(&rec, &cfg, &options)?;
    for w in &report.warnings {
        eprintln!("eft: warning: {w}");
    }
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| LabError::Internal(format!("the report does not serialise: {e}")))?;
        println!("{text}");
    } else {
        print!("{}", report.table());
    }
    Ok(())
}
