//! The full record of one run, or of a comparison set, as one MCAP file.
//!
//! The file opens in Foxglove (plot panel) and reads with the `mcap` and `mcap-ros2-support`
//! Python packages. Every message is ROS 2 style, so Foxglove decodes it without plugins:
//! schema encoding `ros2msg`, message encoding `cdr` (the encoding is
//! [`crate::mcap_float`]'s; this module maps a run's signals onto it).
//!
//! # Topics
//!
//! One topic per run, `/{variant}` ([`RunSummary::variant`](crate::run::RunSummary::variant)),
//! schema [`PERIOD`] (`eft/msg/Period`), one message per kept controller period:
//!
//! ```text
//! float32 ground_accel
//! eft/Actuator[N] actuator
//! eft/Mass[N] mass
//! ================================================================================
//! MSG: eft/Actuator
//! float32 force_cmd
//! ... (the fields of ACTUATOR)
//! ================================================================================
//! MSG: eft/Mass
//! float32 x
//! ... (the fields of MASS)
//! ```
//!
//! `N` is the run's mass (and actuator) count; `float64` in place of `float32` with
//! [`Precision::F64`]. Foxglove plot paths are `/{variant}.ground_accel`,
//! `/{variant}.actuator[0].force`, `/{variant}.mass[0].x`. Each channel's metadata holds
//! `units` (`"ground_accel m/s^2, actuator[].force_cmd N, ..."`), `variant`, `masses`
//! (`N`) and `precision` (`f32` or `f64`).
//!
//! Why this layout (measured in benches/README.md, "MCAP size and write time"): the
//! default comparison set's 43 `float64` signals in 7 narrow topics (one message per
//! topic and period, 894 k messages) were ~100 bytes per message, most of it the 31-byte
//! message record and the 16-byte message index entry each message costs outside the
//! chunks. One wide message per run and period holds the same signals in 383 k messages;
//! `float32` halves the payload (round to nearest, 24-bit significand: relative error
//! below 6e-8, far below any sensor's) and lz4 chunks (the default) compress the rest to
//! 29.3 MB, zstd chunks (the `zstd` cargo feature) to 25.7 MB. The float mantissas hardly
//! compress (zstd level 19 saved 3 % more than level 1), and the 6.1 MB of
//! message indexes are required (Foxglove's indexed reader refuses a chunk without them),
//! so the message count bounds the size. [`Precision::F64`] keeps the run's values bit
//! for bit.
//!
//! # Messages
//!
//! The CDR payload is the header [`CDR_LE_HEADER`] then the values: `ground_accel`, the
//! actuators' fields (actuator 0's [`ACTUATOR`] fields, then actuator 1's, ...), the
//! masses' fields. `log_time` = `publish_time` = the period's simulation time in integer
//! nanoseconds, `round(t * 1e9)`; `sequence` is the period index in the run (before
//! decimation, wrapping past `u32::MAX`).
//!
//! # Metadata records
//!
//! * `eft.record`: the record's [`Provenance`] as strings: `path`, `format`,
//!   `description`, `source_units`, `npts`, `dt_s`, `pga_m_s2`, `pga_sign`, `pga_index`,
//!   `pga_time_s`, `processing` (steps joined by `"; "`).
//! * `eft.config`, one per variant: `variant` and `toml`, the full configuration.
//! * `eft.summary`, one per variant: `variant` and `json`, the [`RunSummary`] as JSON.
//! * `eft.output`: `decimate`, `precision` (`f32`/`f64`), `compression`
//!   (`lz4`/`zstd`/`none`), `compression_level`, `layout` (`period`), `writer`, and
//!   `streamed` for a [`crate::stream`] file.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so they parse back to
//! the same bits.
//!
//! # Output
//!
//! The file is written to a temporary file `.{name}.tmp-{pid}-{n}` in the target's
//! directory and renamed onto the target at the end; on any error the temporary file is
//! removed and nothing is left behind. An existing regular file is replaced only with
//! [`McapOptions::overwrite`]. A target that exists and is neither a regular file nor a
//! directory (a device such as `/dev/null` or `/dev/full`, a FIFO) is written in place,
//! since renaming onto it would replace the device node. Chunks are buffered in memory
//! (no seeking on the output) and are [`CHUNK_SIZE`] bytes before compression.
//!
//! [`RunSummary`]: crate::run::RunSummary

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::config::LabConfig;
use crate::error::LabError;
pub use crate::mcap_float::{
    CDR_LE_HEADER, CHUNK_SIZE, Compression, Encoding, MESSAGE_ENCODING, MessageType, Precision,
    SCHEMA_ENCODING, WideType,
};
use crate::mcap_float::{FloatWriter, nanos};
use crate::run::RunOutput;
use eft_io::record::{Provenance, Record};

/// `eft/msg/Actuator`: the signals of one actuator.
pub const ACTUATOR: MessageType = MessageType {
    name: "eft/msg/Actuator",
    fields: &[
        ("force_cmd", "N"),
        ("command_volts", "V"),
        ("correction_volts", "V"),
        ("feedback_volts", "V"),
        ("drive_volts", "V"),
        ("spool", "1"),
        ("flow", "m^3/s"),
        ("pressure", "Pa"),
        ("force", "N"),
    ],
};

/// `eft/msg/Mass`: the signals of one mass.
pub const MASS: MessageType = MessageType {
    name: "eft/msg/Mass",
    fields: &[
        ("x", "m"),
        ("v", "m/s"),
        ("a", "m/s^2"),
        ("x_expected", "m"),
        ("v_expected", "m/s"),
    ],
};

/// `eft/msg/Period`: one controller period of a run, the ground acceleration and every
/// actuator's and mass's signals.
pub const PERIOD: WideType = WideType {
    name: "eft/msg/Period",
    scalars: &[("ground_accel", "m/s^2")],
    arrays: &[("actuator", ACTUATOR), ("mass", MASS)],
};

/// The `layout` value of `eft.output`: one [`PERIOD`] message per run and kept period.
pub const LAYOUT: &str = "period";

/// Topic of the run `variant`.
pub fn topic(variant: &str) -> String {
    format!("/{variant}")
}

/// How to write an MCAP file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct McapOptions {
    /// Keep every K-th sample (samples 0, K, 2K, ...); K >= 1, 1 keeps all.
    pub decimate: usize,
    /// Value precision and chunk compression.
    pub encoding: Encoding,
    /// Replace an existing file instead of failing with [`LabError::OutputExists`].
    pub overwrite: bool,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions {
            decimate: 1,
            encoding: Encoding::default(),
            overwrite: false,
        }
    }
}

/// One run to write: its configuration and its output.
#[derive(Clone, Copy, Debug)]
pub struct McapRun<'a> {
    /// The configuration the run was made with.
    pub config: &'a LabConfig,
    /// The run; its summary's variant name is the topic.
    pub output: &'a RunOutput,
}

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct McapStats {
    /// The file written.
    pub path: PathBuf,
    /// Bytes written (the file size).
    pub bytes: u64,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Messages in all.
    pub total_messages: u64,
    /// `bytes / total_messages`.
    pub bytes_per_message: f64,
    /// Chunks written.
    pub chunks: u32,
}

/// Writes one run to `path` (see the [module documentation](self)).
pub fn write_run(
    path: impl AsRef<Path>,
    record: &Record,
    config: &LabConfig,
    output: &RunOutput,
    options: &McapOptions,
) -> Result<McapStats, LabError> {
    write(path, record, &[McapRun { config, output }], options)
}

/// Check that `name` can be a variant's topic: not empty, no '/' or whitespace.
pub fn check_variant(name: &str) -> Result<(), LabError> {
    if name.is_empty() || name.contains('/') || name.chars().any(char::is_whitespace) {
        return Err(LabError::field(
            "variant",
            format!("{name:?} cannot be a topic prefix (empty, or has '/' or whitespace)"),
        ));
    }
    Ok(())
}

/// Writes several runs of `record` (a comparison set) to `path`, one topic per run.
pub fn write(
    path: impl AsRef<Path>,
    record: &Record,
    runs: &[McapRun<'_>],
    options: &McapOptions,
) -> Result<McapStats, LabError> {
    let path = path.as_ref();
    check_inputs(runs, options)?;
    let out = eft_io::output::AtomicFile::create(path, options.overwrite)?;
    let stats = write_into(&out, record, runs, options)?;
    out.commit()?;
    Ok(stats)
}

/// [`write`] into `out`, left for the caller to commit with its other outputs
/// ([`eft_io::output::Outputs`]).
pub fn write_into(
    out: &eft_io::output::AtomicFile,
    record: &Record,
    runs: &[McapRun<'_>],
    options: &McapOptions,
) -> Result<McapStats, LabError> {
    let path = out.path();
    check_inputs(runs, options)?;
    let heads: Vec<RunHead<'_>> = runs
        .iter()
        .map(|r| RunHead {
            variant: &r.output.summary.variant,
            config: r.config,
            masses: r.output.signals.masses.len(),
        })
        .collect();
    let summaries = runs
        .iter()
        .map(|r| serde_json::to_string(&r.output.summary).map_err(LabError::internal))
        .collect::<Result<Vec<_>, _>>()?;
    let mut file = RunFile::open(out, record, &heads, &summaries, options, &[])?;
    // Messages in log-time order across the runs, so each chunk spans a short time.
    let mut next = vec![0usize; runs.len()];
    let mut counts = vec![0u64; runs.len()];
    loop {
        let mut best: Option<(usize, u64)> = None;
        for (i, run) in runs.iter().enumerate() {
            if let Some(&t) = run.output.signals.time.get(next[i]) {
                // Checked by `check_inputs`.
                let t = nanos(t).unwrap_or(u64::MAX);
                if best.is_none_or(|(_, b)| t < b) {
                    best = Some((i, t));
                }
            }
        }
        let Some((i, log_time)) = best else { break };
        let k = next[i];
        let s = &runs[i].output.signals;
        let (a, m) = (&s.actuators, &s.masses);
        file.period(
            i,
            k,
            log_time,
            s.ground_accel[k],
            |f, j| actuator_columns(&a[j])[f][k],
            |f, j| mass_columns(&m[j])[f][k],
        )?;
        counts[i] += 1;
        next[i] = k.saturating_add(options.decimate);
    }
    let (bytes, chunks) = file.finish()?;
    let messages = runs
        .iter()
        .zip(counts)
        .map(|(r, c)| (topic(&r.output.summary.variant), c))
        .collect();
    Ok(stats(path, bytes, messages, chunks))
}

pub(crate) fn stats(
    path: &Path,
    bytes: u64,
    messages: BTreeMap<String, u64>,
    chunks: u32,
) -> McapStats {
    let total_messages = messages.values().sum::<u64>();
    McapStats {
        path: path.to_path_buf(),
        bytes,
        bytes_per_message: bytes as f64 / total_messages.max(1) as f64,
        messages,
        total_messages,
        chunks,
    }
}

/// Check the options of any eft MCAP file (whole or streamed): a front end calls it before
/// the run, so a codec this build lacks is refused before any work.
pub fn check_options(options: &McapOptions) -> Result<(), LabError> {
    if options.decimate == 0 {
        return Err(LabError::field(
            "mcap.decimate",
            "0; keeping every K-th sample needs K >= 1".into(),
        ));
    }
    options.encoding.check()
}

/// Check the runs' variant names: at least one, each a topic ([`check_variant`]), none
/// twice.
pub(crate) fn check_topics<'a>(names: impl IntoIterator<Item = &'a str>) -> Result<(), LabError> {
    let mut seen = std::collections::BTreeSet::new();
    for name in names {
        check_variant(name)?;
        if !seen.insert(name) {
            return Err(LabError::field(
                "variant",
                format!("{name:?} appears twice; topics must be unique"),
            ));
        }
    }
    if seen.is_empty() {
        return Err(LabError::field(
            "mcap.runs",
            "no runs to write; an MCAP file needs at least one".into(),
        ));
    }
    Ok(())
}

/// Checks the options and that every run's signals are complete, before touching any file.
fn check_inputs(runs: &[McapRun<'_>], options: &McapOptions) -> Result<(), LabError> {
    check_options(options)?;
    check_topics(runs.iter().map(|r| r.output.summary.variant.as_str()))?;
    for run in runs {
        let name = &run.output.summary.variant;
        let s = &run.output.signals;
        let n = s.time.len();
        let bad = |what: &str, len: usize| {
            LabError::internal(format!(
                "run {name:?}: {what} has {len} samples, time has {n}"
            ))
        };
        if n == 0 {
            return Err(LabError::internal(format!("run {name:?} has no samples")));
        }
        if s.actuators.len() != s.masses.len() {
            return Err(LabError::internal(format!(
                "run {name:?} has {} actuators and {} masses; a period message needs one per mass",
                s.actuators.len(),
                s.masses.len()
            )));
        }
        if s.ground_accel.len() != n {
            return Err(bad("ground_accel", s.ground_accel.len()));
        }
        for (i, a) in s.actuators.iter().enumerate() {
            for (f, v) in actuator_columns(a).iter().enumerate() {
                if v.len() != n {
                    return Err(bad(
                        &format!("actuator {i} {}", ACTUATOR.fields[f].0),
                        v.len(),
                    ));
                }
            }
        }
        for (i, m) in s.masses.iter().enumerate() {
            for (f, v) in mass_columns(m).iter().enumerate() {
                if v.len() != n {
                    return Err(bad(&format!("mass {i} {}", MASS.fields[f].0), v.len()));
                }
            }
        }
        for (k, &t) in s.time.iter().enumerate() {
            if nanos(t).is_none() {
                return Err(LabError::internal(format!(
                    "run {name:?}: time {t} s at sample {k} is not a valid MCAP time"
                )));
            }
        }
    }
    Ok(())
}

fn actuator_columns(a: &crate::run::ActuatorSignals) -> [&[f64]; 9] {
    [
        &a.force_cmd,
        &a.command_volts,
        &a.correction_volts,
        &a.feedback_volts,
        &a.drive_volts,
        &a.spool,
        &a.flow,
        &a.pressure,
        &a.force,
    ]
}

fn mass_columns(m: &crate::run::MassSignals) -> [&[f64]; 5] {
    [&m.x, &m.v, &m.a, &m.x_expected, &m.v_expected]
}

/// What [`RunFile::open`] needs of one run before its signals.
pub(crate) struct RunHead<'a> {
    /// Variant name, the topic.
    pub(crate) variant: &'a str,
    /// Its configuration, written as `eft.config`.
    pub(crate) config: &'a LabConfig,
    /// Its mass (and actuator) count, the arrays' length.
    pub(crate) masses: usize,
}

/// An eft MCAP file being written, whole ([`write`]) or period by period
/// ([`crate::stream`]): one implementation, so both files have the same layout.
pub(crate) struct RunFile<'a> {
    w: FloatWriter<'a>,
    /// (channel, masses, variant) per run.
    channels: Vec<(u16, usize, String)>,
    row: Vec<f64>,
}

impl<'a> RunFile<'a> {
    /// Start the file: `eft.record`, one `eft.config` per run, the `summaries` JSON given
    /// (one per run, or none to write them later), `eft.output` (with `extra` pairs), the
    /// schemas and one channel per run.
    pub(crate) fn open(
        out: &'a eft_io::output::AtomicFile,
        record: &Record,
        heads: &[RunHead<'_>],
        summaries: &[String],
        options: &McapOptions,
        extra: &[(&str, String)],
    ) -> Result<Self, LabError> {
        check_options(options)?;
        let writer = format!("eft-lab {}", env!("CARGO_PKG_VERSION"));
        let encoding = &options.encoding;
        let mut w = FloatWriter::create(out.file(), out.path(), encoding, &writer)?;
        // Metadata first: each metadata record closes the open chunk, so none splits the data
        // or leaves a chunk of schemas and channels without messages (and without the message
        // indexes Foxglove's indexed reader requires of every chunk).
        w.metadata("eft.record", &record_metadata(record.provenance()))?;
        for head in heads {
            let toml = toml::to_string(head.config).map_err(LabError::internal)?;
            w.metadata(
                "eft.config",
                &[("variant", head.variant.to_string()), ("toml", toml)],
            )?;
        }
        for (head, json) in heads.iter().zip(summaries) {
            w.metadata(
                "eft.summary",
                &[
                    ("variant", head.variant.to_string()),
                    ("json", json.clone()),
                ],
            )?;
        }
        let mut output = vec![
            ("decimate", options.decimate.to_string()),
            ("precision", encoding.precision.name().to_string()),
            ("compression", encoding.compression.name().to_string()),
            ("compression_level", encoding.level.to_string()),
            ("layout", LAYOUT.to_string()),
            ("writer", writer),
        ];
        output.extend(extra.iter().cloned());
        w.metadata("eft.output", &output)?;
        let mut schemas: BTreeMap<usize, u16> = BTreeMap::new();
        let mut channels = Vec::with_capacity(heads.len());
        for head in heads {
            let schema = match schemas.get(&head.masses) {
                Some(&id) => id,
                None => {
                    let id = w.add_schema(&PERIOD, head.masses)?;
                    schemas.insert(head.masses, id);
                    id
                }
            };
            let meta = BTreeMap::from([
                ("units".to_string(), PERIOD.units()),
                ("variant".to_string(), head.variant.to_string()),
                ("masses".to_string(), head.masses.to_string()),
                (
                    "precision".to_string(),
                    encoding.precision.name().to_string(),
                ),
            ]);
            let channel = w.add_channel(schema, &topic(head.variant), &meta)?;
            channels.push((channel, head.masses, head.variant.to_string()));
        }
        Ok(RunFile {
            w,
            channels,
            row: Vec::new(),
        })
    }

    /// The `eft.summary` of run `run`, its summary as `json`, written after its messages.
    pub(crate) fn summary(&mut self, run: usize, json: String) -> Result<(), LabError> {
        let variant = self.channels[run].2.clone();
        self.w
            .metadata("eft.summary", &[("variant", variant), ("json", json)])
    }

    /// Period `k` of run `run` at `log_time` (ns): `ground`, then `actuator(field, i)` for
    /// every actuator `i` and [`ACTUATOR`] field, then `mass(field, i)` likewise.
    pub(crate) fn period(
        &mut self,
        run: usize,
        k: usize,
        log_time: u64,
        ground: f64,
        actuator: impl Fn(usize, usize) -> f64,
        mass: impl Fn(usize, usize) -> f64,
    ) -> Result<(), LabError> {
        let (channel, n, _) = self.channels[run];
        let row = &mut self.row;
        row.clear();
        row.push(ground);
        for i in 0..n {
            row.extend((0..ACTUATOR.fields.len()).map(|f| actuator(f, i)));
        }
        for i in 0..n {
            row.extend((0..MASS.fields.len()).map(|f| mass(f, i)));
        }
        self.w
            .message(channel, k as u32, log_time, self.row.iter().copied())
    }

    /// Values one [`period_row`](Self::period_row) of run `run` holds: the ground
    /// acceleration, the actuators' fields, the masses' fields.
    pub(crate) fn row_len(&self, run: usize) -> usize {
        PERIOD.values(self.channels[run].1)
    }

    /// [`period`](Self::period) from the row of values in message order (its length is
    /// [`row_len`](Self::row_len), or the run's error).
    pub(crate) fn period_row(
        &mut self,
        run: usize,
        k: usize,
        log_time: u64,
        values: &[f64],
    ) -> Result<(), LabError> {
        if values.len() != self.row_len(run) {
            return Err(LabError::internal(format!(
                "a period row of {} values for a run of {} masses",
                values.len(),
                self.channels[run].1
            )));
        }
        let channel = self.channels[run].0;
        self.w
            .message(channel, k as u32, log_time, values.iter().copied())
    }

    /// Messages written so far.
    pub(crate) fn messages(&self) -> u64 {
        self.w.messages()
    }

    /// Write the summary section and flush; returns the file size and the chunk count.
    pub(crate) fn finish(self) -> Result<(u64, u32), LabError> {
        self.w.finish()
    }
}

/// The `eft.record` metadata record's pairs.
pub(crate) fn record_metadata(p: &Provenance) -> [(&'static str, String); 11] {
    [
        ("path", p.path.clone()),
        ("format", p.format.to_string()),
        ("description", p.description.clone().unwrap_or_default()),
        ("source_units", p.source_units.to_string()),
        ("npts", p.npts.to_string()),
        ("dt_s", p.dt.to_string()),
        ("pga_m_s2", p.pga.to_string()),
        ("pga_sign", p.pga_sign.to_string()),
        ("pga_index", p.pga_index.to_string()),
        ("pga_time_s", p.pga_time.to_string()),
        ("processing", p.processing.join("; ")),
    ]
}
