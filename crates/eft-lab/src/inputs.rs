//! What a front end asks for, in one place: a record file with its reading options and
//! processing (segment, scale), and configuration overrides from flags.

use std::path::{Path, PathBuf};

use crate::config::LabConfig;
use crate::error::LabError;
use crate::record::{self, Format, ReadOptions, Record, Units};

/// A record to load and prepare.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordRequest {
    /// The file.
    pub path: PathBuf,
    /// Force a format (else from the extension and contents).
    pub format: Option<Format>,
    /// Units of the values (overrides the file's).
    pub units: Option<Units>,
    /// Sample interval (s) for formats without one.
    pub dt: Option<f64>,
    /// Keep from this time (s).
    pub from: Option<f64>,
    /// Keep up to this time (s).
    pub to: Option<f64>,
    /// Multiply every value.
    pub scale: Option<f64>,
    /// Scale to this peak ground acceleration (in g).
    pub pga_g: Option<f64>,
    /// Resample to this interval (s), linearly (the record's own interpretation).
    pub resample_dt: Option<f64>,
}

impl RecordRequest {
    /// Read, segment, scale and resample, in that order.
    pub fn load(&self) -> Result<Record, LabError> {
        let options = ReadOptions {
            format: self.format,
            dt: self.dt,
            units: self.units,
        };
        let mut rec = record::read(&self.path, &options)?;
        if self.from.is_some() || self.to.is_some() {
            let from = self.from.unwrap_or(0.0);
            let to = self.to.unwrap_or(rec.duration());
            rec = rec.segment(from, to)?;
        }
        if self.scale.is_some() && self.pga_g.is_some() {
            return Err(LabError::field(
                "record",
                "give a scale or a PGA, not both".into(),
            ));
        }
        if let Some(s) = self.scale {
            rec = rec.scale(s)?;
        }
        if let Some(pga) = self.pga_g {
            rec = rec.scale_to_pga(pga * record::G)?;
        }
        if let Some(dt) = self.resample_dt {
            rec = rec.resample(dt)?;
        }
        Ok(rec)
    }
}

/// Configuration overrides a front end offers as flags; `None` leaves the config's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Valve preset ("15gpm", "30gpm", "90gpm").
    pub valve: Option<String>,
    /// Flow law.
    pub flow: Option<eft_core::FlowLaw>,
    /// Timing.
    pub timing: Option<eft_core::Timing>,
    /// Controller rate (Hz).
    pub rate_hz: Option<f64>,
    /// Computation delay (periods).
    pub delay_periods: Option<usize>,
    /// RK4 substeps per period.
    pub substeps: Option<usize>,
    /// Correction.
    pub correction: Option<eft_core::Correction>,
    /// Velocity prediction.
    pub prediction: Option<crate::config::PredictionChoice>,
    /// Digital timing: inner force-loop periods per controller period.
    pub force_loop_multiple: Option<usize>,
    /// Force-loop feedforward.
    pub feedforward: Option<bool>,
}

impl Overrides {
    /// Apply to `cfg`; a valve preset replaces the whole valve section (keeping its flow law
    /// unless `flow` is given too).
    pub fn apply(&self, cfg: &mut LabConfig) -> Result<(), LabError> {
        use toml::Value as V;
        let int = |n: usize| V::Integer(i64::try_from(n).unwrap_or(i64::MAX));
        let pairs = [
            ("valve.preset", self.valve.clone().map(V::from)),
            ("valve.flow", self.flow.map(|c| V::from(c.name()))),
            ("controller.timing", self.timing.map(|c| V::from(c.name()))),
            ("controller.rate_hz", self.rate_hz.map(V::Float)),
            ("controller.delay_periods", self.delay_periods.map(int)),
            ("controller.substeps", self.substeps.map(int)),
            (
                "controller.correction",
                self.correction.map(|c| V::from(c.name())),
            ),
            (
                "controller.prediction",
                self.prediction.map(|p| V::from(p.name())),
            ),
            ("controller.feedforward", self.feedforward.map(V::Boolean)),
            (
                "controller.force_loop_multiple",
                self.force_loop_multiple.map(int),
            ),
        ];
        for (key, value) in pairs {
            if let Some(v) = value {
                cfg.set(key, v)?;
            }
        }
        Ok(())
    }
}

/// Most bytes read from an input that is not a regular file (a FIFO such as a shell's
/// `<(...)`, a device): 256 MiB, so `/dev/zero` cannot grow without bound.
pub const MAX_STREAM_INPUT: u64 = 256 << 20;

/// Read an input file (record, configuration, sweep, MCAP) whole. A regular file is read
/// as it is; anything else (a FIFO, a device) is opened without blocking, so a FIFO with
/// no writer reads as empty instead of hanging, and read up to [`MAX_STREAM_INPUT`]. The
/// errors are bad inputs (exit 2).
pub fn read_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory",
        ));
    }
    if meta.is_file() {
        return std::fs::read(path);
    }
    read_stream(path)
}

/// How long a FIFO input waits for its writer before it reads as empty.
const WRITER_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// A non-regular input, read without blocking on open and up to [`MAX_STREAM_INPUT`].
fn read_stream(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let mut file = options.open(path)?;
    let mut out = Vec::new();
    let mut buf = vec![0u8; 1 << 16];
    let opened = std::time::Instant::now();
    loop {
        match file.read(&mut buf) {
            // A FIFO reads 0 until its writer opens it: wait for one up to WRITER_WAIT.
            Ok(0) if out.is_empty() && opened.elapsed() < WRITER_WAIT => {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Ok(0) => return Ok(out),
            Ok(n) => {
                out.extend_from_slice(&buf[..n]);
                if out.len() as u64 > MAX_STREAM_INPUT {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        format!(
                            "is a device or FIFO that gave more than {} MiB; eft reads at most \
                             that from anything but a regular file",
                            MAX_STREAM_INPUT >> 20
                        ),
                    ));
                }
            }
            // A writer that has not written yet.
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// [`read_file`] as UTF-8 text.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_file(path)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "is not UTF-8 text (byte {} of the file)",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}
