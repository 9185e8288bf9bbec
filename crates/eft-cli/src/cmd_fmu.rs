//! `eft fmu`: pack the plant or the controller as an FMI 2.0 co-simulation FMU.

use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use eft_core::{Timing, VelocitySource};
use eft_fmu::params::Access;
use eft_fmu::{Flat, Kind};
use eft_io::output::Outputs;
use eft_lab::error::LabError;
use eft_lab::setup::Setup;
use zip::write::SimpleFileOptions;

use crate::inputs::ConfigArgs;

/// Which FMU to write.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum KindArg {
    /// Specimen, actuator, servovalve, sensors and interlocks: volts in, response out.
    Plant,
    /// The force controller: sensor readings and ground acceleration in, volts out.
    Controller,
}

/// Arguments of `eft fmu`.
#[derive(Args)]
pub(crate) struct FmuArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Which FMU: the plant or the controller (run the command twice for both).
    #[arg(long, value_enum)]
    kind: KindArg,
    /// The FMU file to write.
    #[arg(long, value_name = "NAME.fmu")]
    out: PathBuf,
    /// The FMU library (`libeft_fmu.so`); default: beside the eft executable.
    #[arg(long, value_name = "PATH")]
    binary: Option<PathBuf>,
    /// The FMU's modelIdentifier (the library's name inside it); default `eft_plant` or
    /// `eft_controller`.
    #[arg(long, value_name = "NAME")]
    model_identifier: Option<String>,
    /// Overwrite an existing output file.
    #[arg(long)]
    force: bool,
}

/// The FMU library's file name as cargo builds it.
const LIBRARY: &str = "libeft_fmu.so";

/// Resolve the configuration, write modelDescription.xml, the resources file and the
/// library into one zip, and commit it atomically.
pub(crate) fn run(args: &FmuArgs) -> Result<(), LabError> {
    let kind = match args.kind {
        KindArg::Plant => Kind::Plant,
        KindArg::Controller => Kind::Controller,
    };
    let id = args
        .model_identifier
        .clone()
        .unwrap_or_else(|| format!("eft_{}", kind.name()));
    if id.is_empty()
        || id.starts_with(|c: char| c.is_ascii_digit())
        || !id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    {
        return Err(LabError::field(
            "--model-identifier",
            format!("`{id}` is not a C identifier (letters, digits, _; not starting with a digit)"),
        ));
    }
    let cfg = args.config.load()?;
    eft_lab::config::validate(&cfg)?;
    if cfg.masses() != 1 {
        return Err(LabError::field(
            "specimen.masses_kg",
            format!(
                "{} masses: the FMUs are SDOF (one mass, one actuator)",
                cfg.masses()
            ),
        ));
    }
    let setup = Setup::<1>::without_record(&cfg)?;
    let core = &setup.config;
    if core.clock.timing == Timing::Analog {
        return Err(LabError::field(
            "controller.timing",
            "analog: a co-simulation exchanges values at communication points, so the \
             controller must be sampled (digital or mixed)"
                .into(),
        ));
    }
    if core.controllers[0].velocity_source == VelocitySource::Precorrected {
        return Err(LabError::field(
            "controller.velocity_source",
            format!(
                "{}: it needs the expected response of the whole record before the test, \
                 which the controller FMU does not have; use measured",
                core.controllers[0].velocity_source.name()
            ),
        ));
    }
    let flat = Flat::of(core, setup.command_masses[0]);
    check_integers(&flat)?;
    let resources = eft_fmu::resources_text(kind, &flat);
    // The library refuses what the core refuses: check it here, before the output exists.
    let (_, parsed) = eft_fmu::parse_resources(&resources).map_err(LabError::internal)?;
    if parsed != flat {
        return Err(LabError::internal("the FMU parameters do not read back"));
    }
    let guid = eft_fmu::guid(&resources);
    let xml = eft_fmu::model_description(kind, &flat, &id, &guid);

    let mut files = Outputs::new(&config_inputs(&args.config), args.force);
    files.reserve(&args.out)?;
    let binary = library(args.binary.as_deref())?;
    let so = std::fs::read(&binary).map_err(|e| LabError::io(&binary, e))?;
    let zipped = pack(&xml, &resources, &id, &so).map_err(|e| LabError::io(&args.out, e))?;
    let bytes = zipped.len();
    files.set(&args.out, zipped)?;
    files.commit()?;
    println!(
        "fmu     {} ({} FMU, modelIdentifier {id}, guid {guid}, step {} s, {bytes} bytes)",
        args.out.display(),
        kind.name(),
        1.0 / flat.controller.clock.rate_hz
    );
    Ok(())
}

/// The configuration file, if any: the output may not be it.
fn config_inputs(config: &ConfigArgs) -> Vec<&Path> {
    config.config.as_deref().into_iter().collect()
}

/// Every Integer parameter must fit an FMI Integer (32 bits), or the importer cannot read
/// or set it.
fn check_integers(flat: &Flat) -> Result<(), LabError> {
    for p in eft_fmu::params::params() {
        if let Access::Integer { get, .. } = p.access {
            let v = get(flat);
            if i32::try_from(v).is_err() {
                return Err(LabError::field(
                    if p.name == "seed" {
                        "controller.seed"
                    } else {
                        p.name
                    },
                    format!("{v} does not fit an FMI Integer (at most {})", i32::MAX),
                ));
            }
        }
    }
    Ok(())
}

/// The FMU library: `--binary`, or `libeft_fmu.so` beside the running executable.
fn library(given: Option<&Path>) -> Result<PathBuf, LabError> {
    let path = match given {
        Some(p) => p.to_path_buf(),
        None => std::env::current_exe()
            .map_err(|e| LabError::io(Path::new("eft executable"), e))?
            .with_file_name(LIBRARY),
    };
    if path.is_file() {
        return Ok(path);
    }
    Err(LabError::Config {
        path: path.display().to_string(),
        message: format!(
            "no FMU library here; build it with `cargo build --release -p eft-fmu` (it lands \
             beside target/release/eft as {LIBRARY}), or name it with --binary PATH"
        ),
    })
}

/// The FMU archive: modelDescription.xml, resources/ and binaries/linux64/, stored (no
/// compression) with a fixed timestamp, so the same inputs give the same bytes.
fn pack(xml: &str, resources: &str, id: &str, so: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let file = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes, options) in [
        ("modelDescription.xml".to_string(), xml.as_bytes(), file),
        (
            format!("resources/{}", eft_fmu::RESOURCE_FILE),
            resources.as_bytes(),
            file,
        ),
        (
            format!("binaries/linux64/{id}.so"),
            so,
            file.unix_permissions(0o755),
        ),
    ] {
        zip.start_file(name, options)
            .map_err(std::io::Error::other)?;
        zip.write_all(bytes)?;
    }
    Ok(zip.finish().map_err(std::io::Error::other)?.into_inner())
}
