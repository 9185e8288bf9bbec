//! `eft`: the command-line front end. Argument parsing and printing only; every piece of
//! work is done by eft-lab, which the Python package shares.

mod cmd_batch;
mod cmd_config;
mod cmd_envelope;
mod cmd_presets;
mod cmd_rt;
mod cmd_run;
mod inputs;

use clap::{Parser, Subcommand};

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
    /// List the built-in presets.
    Presets,
    /// Print the full default configuration, documented, to edit.
    Config(cmd_config::ConfigArgs),
    /// Pace the loop (or the controller alone) by a real-time clock and time every period.
    Rt(Box<cmd_rt::RtArgs>),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => cmd_run::run(&args),
        Command::Batch(args) => cmd_batch::run(&args),
        Command::Envelope(args) => cmd_envelope::run(&args),
        Command::Presets => cmd_presets::run(),
        Command::Config(args) => cmd_config::run(&args),
        Command::Rt(args) => cmd_rt::run(&args),
    };
    if let Err(e) = result {
        eprintln!("eft: error: {e}");
        std::process::exit(e.exit_code());
    }
}
