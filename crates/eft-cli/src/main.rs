//! `eft`: the command-line front end. Argument parsing and printing only; every piece of
//! work is done by eft-lab, which the Python package shares.

mod cmd_analyze;
mod cmd_batch;
mod cmd_config;
mod cmd_envelope;
mod cmd_fmu;
mod cmd_presets;
mod cmd_rate_study;
mod cmd_report;
mod cmd_robustness;
mod cmd_rt;
mod cmd_run;
mod cmd_studies;
mod inputs;

use clap::{Parser, Subcommand};
use eft_lab::error::LabError;

/// Effective force testing: simulate the actuator, servovalve, controller and specimen.
#[derive(Parser)]
#[command(name = "eft", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a record through the closed loop (by default the comparison set).
    Run(Box<cmd_run::RunArgs>),
    /// Servovalve sizing: the record's force-velocity demand against each valve (Fig. 5).
    Envelope(Box<cmd_envelope::EnvelopeArgs>),
    /// Run a sweep over records and configuration keys, in parallel.
    Batch(cmd_batch::BatchArgs),
    /// Linear analysis: closed-loop poles, RK4 limits, zeros and Bode data (CSV).
    Analyze(Box<cmd_analyze::AnalyzeArgs>),
    /// A self-contained HTML report (figures, tables, config) of a run's MCAP or a sweep's CSV.
    Report(cmd_report::ReportArgs),
    /// Tracking error across controller rates, delays, timings and remedies.
    RateStudy(Box<cmd_rate_study::RateStudyArgs>),
    /// Tracking error against mismatched parameters and imperfect sensors.
    Robustness(Box<cmd_robustness::RobustnessArgs>),
    /// List the built-in presets.
    Presets,
    /// Print the full default configuration, documented, to edit.
    Config(cmd_config::ConfigArgs),
    /// Pace the loop (or the controller alone) by a real-time clock and time every period.
    Rt(Box<cmd_rt::RtArgs>),
    /// Pack the plant or the controller as an FMI 2.0 co-simulation FMU.
    Fmu(Box<cmd_fmu::FmuArgs>),
}

fn main() {
    let cli = Cli::parse();
    remove_temporaries_on_signal();
    quiet_on_closed_pipe();
    let result = match cli.command {
        Command::Run(args) => cmd_run::run(&args),
        Command::Batch(args) => cmd_batch::run(&args),
        Command::Envelope(args) => cmd_envelope::run(&args),
        Command::Analyze(args) => cmd_analyze::run(&args),
        Command::Report(args) => cmd_report::run(&args),
        Command::RateStudy(args) => cmd_rate_study::run(&args),
        Command::Robustness(args) => cmd_robustness::run(&args),
        Command::Presets => cmd_presets::run(),
        Command::Config(args) => cmd_config::run(&args),
        Command::Rt(args) => cmd_rt::run(&args),
        Command::Fmu(args) => cmd_fmu::run(&args),
    };
    if let Err(e) = result {
        eprintln!("eft: error: {e}{}", hint(&e));
        std::process::exit(exit_code(&e));
    }
}

/// On SIGINT or SIGTERM, remove every temporary output (nothing half-written stays, and no
/// output was committed: commands commit all at the end) and exit with 128 + the signal.
fn remove_temporaries_on_signal() {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            return;
        };
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                eft_io::output::remove_temporaries();
                std::process::exit(128 + signal);
            }
        });
    }
}

/// A closed stdout (`eft run | head`) ends the command quietly, as `ls | head` does: Rust
/// ignores SIGPIPE, so `println!` panics on the broken pipe; this hook turns that panic
/// into exit 141 (128 + SIGPIPE) after removing temporary outputs. Other panics keep the
/// default report.
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            eft_io::output::remove_temporaries();
            std::process::exit(141);
        }
        default(info);
    }));
}

/// The process exit code of an error: 2 for bad input (including a missing path or a
/// directory where a file belongs), 3 for a run that stopped (numerical or interlock), 4
/// for other I/O, 70 for internal errors.
fn exit_code(e: &LabError) -> i32 {
    match e {
        e if e.is_bad_input() => 2,
        LabError::Numerical(_) | LabError::Interlock(_) => 3,
        LabError::Internal(_) => 70,
        _ => 4,
    }
}

/// The flag or command that gets past an error, where one does.
fn hint(e: &LabError) -> &'static str {
    match e {
        LabError::OutputExists { .. } => " (use --force to overwrite)",
        LabError::Field { message, .. } | LabError::Config { message, .. }
            if message.contains("preset") =>
        {
            "; see `eft presets`"
        }
        LabError::Field { message, .. } if message.contains("stream it to MCAP") => {
            " (`eft run --single --stream`)"
        }
        LabError::Field { message, .. } if message.contains("a scale or a PGA") => {
            " (--scale or --pga)"
        }
        _ => "",
    }
}
