//! The full record of one run, or of a comparison set, as one MCAP file.
//!
//! The file opens in Foxglove (plot panel) and reads with the `mcap` Python package. Every
//! message is ROS 2 style, so Foxglove decodes it without plugins: schema encoding
//! `ros2msg`, message encoding `cdr`.
//!
//! # Topics
//!
//! | topic | schema | one message per |
//! |---|---|---|
//! | `/ground_motion` | [`GROUND_MOTION`] (`eft/msg/GroundMotion`) | kept sample of the first run |
//! | `/{variant}/actuator{i}` | [`ACTUATOR`] (`eft/msg/Actuator`) | kept sample, actuator `i` (0-based) |
//! | `/{variant}/mass{i}` | [`MASS`] (`eft/msg/Mass`) | kept sample, mass `i` (0-based) |
//!
//! `{variant}` is [`RunSummary::variant`](crate::run::RunSummary::variant). The ground
//! motion is written once per file, from the first run's signals. Each channel's metadata
//! holds `units` (e.g. `"force_cmd N, command_volts V, ..."`), and for the per-run topics
//! `variant` and `index`.
//!
//! # Messages
//!
//! Every schema is a flat list of `float64` fields, so a CDR payload is the 4-byte
//! encapsulation header [`CDR_LE_HEADER`] (`00 01 00 00`: plain CDR, little-endian, no
//! options) followed by the fields as little-endian IEEE 754 doubles. CDR aligns a
//! primitive to its size relative to the first byte after the header, and the first field
//! sits there, so there is no padding. `log_time` = `publish_time` = the sample's
//! simulation time in integer nanoseconds, `round(t * 1e9)`; `sequence` is the sample
//! index in the run (before decimation, wrapping past `u32::MAX`).
//!
//! # Metadata records
//!
//! * `eft.record`: the record's [`Provenance`] as strings: `path`, `format`,
//!   `description`, `source_units`, `npts`, `dt_s`, `pga_m_s2`, `pga_sign`, `pga_index`,
//!   `pga_time_s`, `processing` (steps joined by `"; "`).
//! * `eft.config`, one per variant: `variant` and `toml`, the full configuration.
//! * `eft.summary`, one per variant: `variant` and `json`, the [`RunSummary`] as JSON.
//! * `eft.output`: `decimate`, `compression`, `ground_motion_variant`, `writer`.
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
use std::fs::File;
use std::io::{BufWriter, Seek};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;

use crate::config::LabConfig;
use crate::error::LabError;
use crate::record::{Provenance, Record};
use crate::run::RunOutput;

/// Schema encoding of every schema in the file.
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// Message encoding of every channel in the file.
pub const MESSAGE_ENCODING: &str = "cdr";

/// CDR encapsulation header: representation identifier `CDR_LE` (`00 01`), options `00 00`.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Target uncompressed size of one chunk (1 MiB).
pub const CHUNK_SIZE: u64 = 1 << 20;

/// Topic of the ground motion.
pub const GROUND_MOTION_TOPIC: &str = "/ground_motion";

/// A message type: a ROS 2 `.msg` of `float64` fields, each with its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageType {
    /// Schema name, `package/msg/Type`.
    pub name: &'static str,
    /// Field names and units, in message order.
    pub fields: &'static [(&'static str, &'static str)],
}

impl MessageType {
    /// The schema text: one `float64 {field}` line per field.
    pub fn schema_text(&self) -> String {
        self.fields
            .iter()
            .map(|(f, _)| format!("float64 {f}\n"))
            .collect()
    }

    /// The `units` channel metadata: `"{field} {unit}"` joined by `", "`.
    pub fn units(&self) -> String {
        self.fields
            .iter()
            .map(|(f, u)| format!("{f} {u}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Size of one CDR payload in bytes (header included).
    pub fn payload_len(&self) -> usize {
        CDR_LE_HEADER.len() + 8 * self.fields.len()
    }
}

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

/// `eft/msg/GroundMotion`: the ground acceleration.
pub const GROUND_MOTION: MessageType = MessageType {
    name: "eft/msg/GroundMotion",
    fields: &[("accel", "m/s^2")],
};

/// Topic of actuator `index` of `variant`.
pub fn actuator_topic(variant: &str, index: usize) -> String {
    format!("/{variant}/actuator{index}")
}

/// Topic of mass `index` of `variant`.
pub fn mass_topic(variant: &str, index: usize) -> String {
    format!("/{variant}/mass{index}")
}

/// How to write an MCAP file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct McapOptions {
    /// Keep every K-th sample (samples 0, K, 2K, ...); K >= 1, 1 keeps all.
    pub decimate: usize,
    /// zstd-compress the chunks (needs the `zstd` cargo feature of eft-lab).
    pub compression: bool,
    /// Replace an existing file instead of failing with [`LabError::OutputExists`].
    pub overwrite: bool,
}

impl Default for McapOptions {
    fn default() -> Self {
        McapOptions {
            decimate: 1,
            compression: false,
            overwrite: false,
        }
    }
}

/// One run to write: its configuration and its output.
#[derive(Clone, Copy, Debug)]
pub struct McapRun<'a> {
    /// The configuration the run was made with.
    pub config: &'a LabConfig,
    /// The run; its summary's variant name is the topic prefix.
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

/// Check that `name` can be a variant's topic prefix: not empty, no '/' or whitespace.
pub fn check_variant(name: &str) -> Result<(), LabError> {
    if name.is_empty() || name.contains('/') || name.chars().any(char::is_whitespace) {
        return Err(LabError::field(
            "variant",
            format!("{name:?} cannot be a topic prefix (empty, or has '/' or whitespace)"),
        ));
    }
    Ok(())
}

/// Writes several runs of `record` (a comparison set) to `path`, one topic prefix per run.
pub fn write(
    path: impl AsRef<Path>,
    record: &Record,
    runs: &[McapRun<'_>],
    options: &McapOptions,
) -> Result<McapStats, LabError> {
    let path = path.as_ref();
    check_inputs(runs, options)?;
    let out = crate::output::AtomicFile::create(path, options.overwrite)?;
    let stats = write_into(&out, record, runs, options)?;
    out.commit()?;
    Ok(stats)
}

/// [`write`] into `out`, left for the caller to commit with its other outputs
/// ([`crate::output::Outputs`]).
pub fn write_into(
    out: &crate::output::AtomicFile,
    record: &Record,
    runs: &[McapRun<'_>],
    options: &McapOptions,
) -> Result<McapStats, LabError> {
    let path = out.path();
    check_inputs(runs, options)?;
    let (bytes, messages, chunks) = write_file(out.file(), path, record, runs, options)?;
    Ok(stats(path, bytes, messages, chunks))
}

fn stats(path: &Path, bytes: u64, messages: BTreeMap<String, u64>, chunks: u32) -> McapStats {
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

/// Checks the options and that every run's signals are complete, before touching any file.
fn check_inputs(runs: &[McapRun<'_>], options: &McapOptions) -> Result<(), LabError> {
    if options.decimate == 0 {
        return Err(LabError::field(
            "mcap.decimate",
            "0; keeping every K-th sample needs K >= 1".into(),
        ));
    }
    if options.compression && !cfg!(feature = "zstd") {
        return Err(LabError::field(
            "mcap.compression",
            "zstd compression needs eft-lab built with its `zstd` cargo feature".into(),
        ));
    }
    if runs.is_empty() {
        return Err(LabError::field(
            "mcap.runs",
            "no runs to write; an MCAP file needs at least one".into(),
        ));
    }
    let mut names = std::collections::BTreeSet::new();
    for run in runs {
        let name = &run.output.summary.variant;
        check_variant(name)?;
        if !names.insert(name.as_str()) {
            return Err(LabError::field(
                "variant",
                format!("{name:?} appears twice; topic prefixes must be unique"),
            ));
        }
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
            if !(t.is_finite() && t >= 0.0 && t * 1e9 < u64::MAX as f64) {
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

/// Simulation time in integer nanoseconds (checked finite and in range by `check_inputs`).
fn nanos(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

fn mcap_error(path: &Path, e: mcap::McapError) -> LabError {
    match e {
        mcap::McapError::Io(source) => LabError::io(path, source),
        other => LabError::internal(format!("{}: MCAP writer: {other}", path.display())),
    }
}

/// One topic's messages of one run: channel, columns, its counter.
struct Topic<'a> {
    channel: u16,
    columns: Vec<&'a [f64]>,
    count: u64,
}

/// The topics written at each kept sample of one time base.
struct Stream<'a> {
    time: &'a [f64],
    next: usize,
    topics: Vec<Topic<'a>>,
}

type Written = (u64, BTreeMap<String, u64>, u32);

/// The schemas of an eft file and its ground-motion channel, as every writer adds them.
pub(crate) struct Layout {
    /// Schema id of the per-actuator messages.
    pub(crate) actuator_schema: u16,
    /// Schema id of the per-mass messages.
    pub(crate) mass_schema: u16,
    /// Channel id of the ground motion.
    pub(crate) ground_channel: u16,
}

/// Add the three schemas and the ground-motion channel to `w`.
pub(crate) fn add_layout<W: std::io::Write + std::io::Seek>(
    w: &mut mcap::Writer<W>,
) -> Result<Layout, mcap::McapError> {
    let mut schema =
        |t: &MessageType| w.add_schema(t.name, SCHEMA_ENCODING, t.schema_text().as_bytes());
    let ground_schema = schema(&GROUND_MOTION)?;
    let actuator_schema = schema(&ACTUATOR)?;
    let mass_schema = schema(&MASS)?;
    let ground_channel = w.add_channel(
        ground_schema,
        GROUND_MOTION_TOPIC,
        MESSAGE_ENCODING,
        &BTreeMap::from([("units".to_string(), GROUND_MOTION.units())]),
    )?;
    Ok(Layout {
        actuator_schema,
        mass_schema,
        ground_channel,
    })
}

fn write_file(
    file: &File,
    path: &Path,
    record: &Record,
    runs: &[McapRun<'_>],
    options: &McapOptions,
) -> Result<Written, LabError> {
    let err = |e| mcap_error(path, e);
    let out = NoSeek::new(BufWriter::with_capacity(1 << 16, file));
    let mut w = mcap::WriteOptions::new()
        .compression(compression(options))
        .chunk_size(Some(CHUNK_SIZE))
        .disable_seeking(true)
        .library(format!("eft-lab {}", env!("CARGO_PKG_VERSION")))
        .create(out)
        .map_err(err)?;

    // Metadata first: each metadata record closes the open chunk, so none splits the data.
    w.write_metadata(&record_metadata(record.provenance()))
        .map_err(err)?;
    for run in runs {
        let variant = run.output.summary.variant.clone();
        let toml = toml::to_string(run.config).map_err(LabError::internal)?;
        let meta = |name: &str, key: &str, value: String| Metadata {
            name: name.into(),
            metadata: BTreeMap::from([
                ("variant".to_string(), variant.clone()),
                (key.to_string(), value),
            ]),
        };
        w.write_metadata(&meta("eft.config", "toml", toml))
            .map_err(err)?;
        let json = serde_json::to_string(&run.output.summary).map_err(LabError::internal)?;
        w.write_metadata(&meta("eft.summary", "json", json))
            .map_err(err)?;
    }
    let first = runs[0].output;
    w.write_metadata(&Metadata {
        name: "eft.output".into(),
        metadata: BTreeMap::from([
            ("decimate".to_string(), options.decimate.to_string()),
            (
                "compression".to_string(),
                if options.compression { "zstd" } else { "none" }.to_string(),
            ),
            (
                "ground_motion_variant".to_string(),
                first.summary.variant.clone(),
            ),
            (
                "writer".to_string(),
                format!("eft-lab {}", env!("CARGO_PKG_VERSION")),
            ),
        ]),
    })
    .map_err(err)?;

    let Layout {
        actuator_schema,
        mass_schema,
        ground_channel,
    } = add_layout(&mut w).map_err(err)?;

    let mut names = Vec::new();
    names.push(GROUND_MOTION_TOPIC.to_string());
    let mut streams = vec![Stream {
        time: &first.signals.time,
        next: 0,
        topics: vec![Topic {
            channel: ground_channel,
            columns: vec![&first.signals.ground_accel],
            count: 0,
        }],
    }];
    for run in runs {
        let variant = &run.output.summary.variant;
        let s = &run.output.signals;
        let mut topics = Vec::new();
        let n = s.actuators.len().max(s.masses.len());
        for i in 0..n {
            let channel_meta = |t: &MessageType| {
                BTreeMap::from([
                    ("units".to_string(), t.units()),
                    ("variant".to_string(), variant.clone()),
                    ("index".to_string(), i.to_string()),
                ])
            };
            if let Some(a) = s.actuators.get(i) {
                let topic = actuator_topic(variant, i);
                let channel = w
                    .add_channel(
                        actuator_schema,
                        &topic,
                        MESSAGE_ENCODING,
                        &channel_meta(&ACTUATOR),
                    )
                    .map_err(err)?;
                names.push(topic);
                topics.push(Topic {
                    channel,
                    columns: actuator_columns(a).to_vec(),
                    count: 0,
                });
            }
            if let Some(m) = s.masses.get(i) {
                let topic = mass_topic(variant, i);
                let channel = w
                    .add_channel(mass_schema, &topic, MESSAGE_ENCODING, &channel_meta(&MASS))
                    .map_err(err)?;
                names.push(topic);
                topics.push(Topic {
                    channel,
                    columns: mass_columns(m).to_vec(),
                    count: 0,
                });
            }
        }
        streams.push(Stream {
            time: &s.time,
            next: 0,
            topics,
        });
    }

    // Messages in log-time order across all streams, so each chunk spans a short time.
    let mut buf = Vec::with_capacity(ACTUATOR.payload_len().max(MASS.payload_len()));
    loop {
        let mut best: Option<(usize, u64)> = None;
        for (i, s) in streams.iter().enumerate() {
            if let Some(&t) = s.time.get(s.next) {
                let t = nanos(t);
                if best.is_none_or(|(_, b)| t < b) {
                    best = Some((i, t));
                }
            }
        }
        let Some((i, log_time)) = best else { break };
        let s = &mut streams[i];
        let k = s.next;
        for topic in &mut s.topics {
            buf.clear();
            buf.extend_from_slice(&CDR_LE_HEADER);
            for c in &topic.columns {
                buf.extend_from_slice(&c[k].to_le_bytes());
            }
            let header = MessageHeader {
                channel_id: topic.channel,
                sequence: k as u32,
                log_time,
                publish_time: log_time,
            };
            w.write_to_known_channel(&header, &buf).map_err(err)?;
            topic.count += 1;
        }
        s.next = k.saturating_add(options.decimate);
    }

    let summary = w.finish().map_err(err)?;
    let chunks = summary.stats.as_ref().map_or(0, |s| s.chunk_count);
    let mut out = w.into_inner();
    let bytes = out.stream_position().map_err(|e| LabError::io(path, e))?;
    out.into_inner()
        .into_inner()
        .map_err(|e| LabError::io(path, e.into_error()))?;
    let counts = streams
        .iter()
        .flat_map(|s| s.topics.iter().map(|t| t.count));
    let messages = names.into_iter().zip(counts).collect();
    Ok((bytes, messages, chunks))
}

#[cfg(feature = "zstd")]
fn compression(options: &McapOptions) -> Option<mcap::Compression> {
    options.compression.then_some(mcap::Compression::Zstd)
}

#[cfg(not(feature = "zstd"))]
fn compression(_options: &McapOptions) -> Option<mcap::Compression> {
    None
}

/// The `eft.record` metadata record.
pub(crate) fn record_metadata(p: &Provenance) -> Metadata {
    let fields = [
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
    ];
    Metadata {
        name: "eft.record".into(),
        metadata: fields
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
    }
}
