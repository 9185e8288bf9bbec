//! `eft config --dump`: the default configuration as documented TOML; `--schema`: its
//! JSON Schema, for editors.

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
    /// Print the configuration's JSON Schema (types, defaults, documentation), for editors
    /// that check and complete TOML against a schema.
    #[arg(long)]
    schema: bool,
}

/// Dump or check a configuration.
pub(crate) fn run(args: &ConfigArgs) -> Result<(), LabError> {
    if let Some(path) = &args.check {
        let cfg = eft_lab::config::load_config(path)?;
        eft_lab::config::validate(&cfg)?;
        print!("{}", eft_lab::config::to_toml(&cfg)?);
        return Ok(());
    }
    if args.schema {
        let text = serde_json::to_string_pretty(&eft_lab::config::config_schema())
            .map_err(LabError::internal)?;
        println!("{text}");
        return Ok(());
    }
    if args.dump {
        print!("{}", eft_lab::config::dump_default()?);
        return Ok(());
    }
    Err(LabError::field(
        "eft config",
        "give --dump, --schema or --check FILE".into(),
    ))
}
