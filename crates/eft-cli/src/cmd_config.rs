//! `eft config --dump`: the default configuration as documented TOML.

use clap::Args;
use eft_lab::error::LabError;

/// Arguments of `eft config`.
#[derive(Args)]
pub(crate) struct ConfigArgs {
    /// Print the full default configuration (every key, with its documentation).
    #[arg(long)]
    dump: bool,
    /// Check a configuration file and print it resolved (presets expanded).
    #[arg(long, value_name = "FILE")]
    check: Option<std::path::PathBuf>,
}

/// Dump or check a configuration.
pub(crate) fn run(args: &ConfigArgs) -> Result<(), LabError> {
    if let Some(path) = &args.check {
        let cfg = eft_lab::config::load_config(path)?;
        eft_lab::config::validate(&cfg)?;
        print!("{}", eft_lab::config::to_toml(&cfg)?);
        return Ok(());
    }
    if args.dump {
        print!("{}", eft_lab::config::dump_default()?);
        return Ok(());
    }
    Err(LabError::field(
        "eft config",
        "give --dump or --check FILE".into(),
    ))
}
