//! One error type for the std layer; each variant names the file, line or field at fault.

use std::fmt;
use std::path::Path;

use eft_io::output::OutputError;
use eft_io::record::RecordError;

/// What went wrong in a run, a config, a record or an output.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A record could not be read.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A configuration file does not parse or has unknown keys (the message names the line).
    #[error("{path}: {message}")]
    Config {
        /// The file.
        path: String,
        /// What is wrong, with line and key.
        message: String,
    },
    /// A configuration value is out of range.
    #[error("config `{key}`: {message}")]
    Field {
        /// The key, as `section.key`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The run stopped: divergence or a step RK4 cannot integrate.
    #[error("{0}")]
    Numerical(eft_core::Error),
    /// An interlock tripped and the caller asked for trips to be errors.
    #[error(
        "interlock tripped: {} limit on actuator {} at t = {:.6} s ({} beyond {})",
        .0.limit.name(), .0.actuator, .0.time, .0.value, .0.threshold
    )]
    Interlock(eft_core::Trip),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// An output file exists and overwriting was not asked for.
    #[error("{path}: already exists")]
    OutputExists {
        /// The file.
        path: String,
    },
    /// An output is the same file as an input or as another output of the command.
    #[error("{path}: is the same file as the {what} {other}")]
    SameFile {
        /// The output.
        path: String,
        /// "input" or "output".
        what: &'static str,
        /// The file it is the same as.
        other: String,
    },
    /// A bug: something that cannot happen did.
    #[error("internal error: {0}")]
    Internal(String),
}

impl LabError {
    /// A bad value of configuration key `key`.
    pub fn field(key: &str, message: String) -> Self {
        LabError::Field {
            key: key.into(),
            message,
        }
    }

    /// A TOML error in file `path` (toml's message names the line and column).
    pub(crate) fn config(path: &str, e: &toml::de::Error) -> Self {
        LabError::Config {
            path: path.into(),
            message: e.to_string().trim_end().to_string(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        LabError::Io {
            path: path.display().to_string(),
            source,
        }
    }

    /// An internal error.
    pub fn internal(e: impl fmt::Display) -> Self {
        LabError::Internal(e.to_string())
    }

    /// Whether the error is the caller's input (a record, a config, a value, a path that
    /// names nothing or an output that exists), not a run that stopped or a failing disk.
    pub fn is_bad_input(&self) -> bool {
        match self {
            LabError::Record(_)
            | LabError::Config { .. }
            | LabError::Field { .. }
            | LabError::OutputExists { .. }
            | LabError::SameFile { .. } => true,
            // A path that names nothing, or a directory where a file belongs.
            LabError::Io { source, .. } => matches!(
                source.kind(),
                std::io::ErrorKind::NotFound
                    | std::io::ErrorKind::IsADirectory
                    | std::io::ErrorKind::NotADirectory
                    | std::io::ErrorKind::InvalidInput
                    | std::io::ErrorKind::InvalidData
            ),
            _ => false,
        }
    }

    /// A core error, with its field turned into the configuration key it comes from.
    pub fn core(e: eft_core::Error) -> Self {
        match e {
            eft_core::Error::Invalid {
                field,
                index,
                value,
                expected,
            } => LabError::Field {
                key: config_key(field).into(),
                message: format!("{value} at index {index} is invalid (expected {expected})"),
            },
            eft_core::Error::NoExpectedResponse { .. } => LabError::Field {
                key: "controller".into(),
                message: e.to_string(),
            },
            eft_core::Error::PropagatorNeedsLinearModel | eft_core::Error::PropagatorNotStored => {
                LabError::Field {
                    key: "controller.integrator".into(),
                    message: e.to_string(),
                }
            }
            other => LabError::Numerical(other),
        }
    }
}

/// An output's error becomes the variant of the same meaning, with the same message.
impl From<OutputError> for LabError {
    fn from(e: OutputError) -> Self {
        match e {
            OutputError::Io { path, source } => LabError::Io { path, source },
            OutputError::Exists { path } => LabError::OutputExists { path },
            OutputError::SameFile { path, what, other } => LabError::SameFile { path, what, other },
            OutputError::Internal(message) => LabError::Internal(message),
        }
    }
}

/// Map a core field to the configuration key that sets it.
fn config_key(field: eft_core::Field) -> &'static str {
    use eft_core::Field as F;
    match field {
        F::Mass => "specimen.masses_kg",
        F::StoryStiffness => "specimen.story_stiffness_n_per_m",
        F::StoryDamping => "specimen.story_damping_n_s_per_m",
        F::Rayleigh => "specimen.rayleigh_zeta",
        F::Hysteresis => "specimen.hysteresis",
        F::Area => "actuator.area_m2",
        F::Compressibility => "actuator.compressibility_m5_per_n",
        F::Leakage => "actuator.leakage_m5_per_n_s",
        F::SupplyPressure => "actuator.supply_pressure_pa",
        F::BulkModulus => "actuator.bulk_modulus_pa",
        F::ReliefPressure => "actuator.relief_pressure_pa",
        F::Shutdown => "interlocks.ramp_down_s",
        F::ValveDrive => "valve (kd_per_a, gain1, gain2, ksp_per_v, r_ohm)",
        F::ValveFlow => "valve.rated_flow_gpm",
        F::ValvePressureCoefficient => "valve.pressure_coeff_m5_per_n_s",
        F::Calibration => "controller.cf_v_per_n",
        F::Correction => "controller (correction_gain, min_root)",
        F::Rate => "controller.rate_hz",
        F::Substeps => "controller.substeps",
        F::Delay => "controller.delay_periods",
        F::ForceLoop => "controller.force_loop_multiple",
        F::Sensor => "sensors",
        F::Interlock => "interlocks",
        F::Record => "record",
        F::Buffer => "buffer",
    }
}
