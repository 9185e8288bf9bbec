//! The full record of one run, or of a comparison set, as one MCAP file.
//!
//! The file opens in Foxglove (plot panel) and reads with the `mcap` and `mcap-ros2-support`
//! Python packages. Every message is ROS 2 style, so Foxglove decodes it without plugins:
//! schema encoding `ros2msg`, message encoding `cdr` (the encoding is
//! [`crate::mcap_float`]'s; this module maps a run's signals onto it).
//!
//! # Topics
//!
//! The runs sharing one time grid (the same mass count and controller rate, so the same
//! periods: every run of a comparison set at one rate) share one topic, `/runs`, of
//! schema [`RUNS`] (`eft/msg/Runs`): one message per kept controller period holding a
//! [`PERIOD`] (`eft/msg/Period`) field per run, named by [`field_name`] of its variant
//! ([`RunSummary::variant`](crate::run::RunSummary::variant)). Runs on other grids (another
//! rate beside 4096 Hz, another mass count) get further topics `/runs_2`, `/runs_3`, ... in
//! the order of their first run. The default comparison set's schema:
//!
//! ```text
//! eft/Period no_correction
//! eft/Period linear
//! eft/Period best
//! ================================================================================
//! MSG: eft/Period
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
//! `N` is the runs' mass (and actuator) count; `float64` in place of `float32` with
//! [`Precision::F64`]. Foxglove plot paths are `/runs.linear.ground_accel`,
//! `/runs.linear.actuator[0].force`, `/runs.best.mass[0].x`. Each channel's metadata holds
//! `variants` and `fields` (JSON arrays of the variant names and their field names, in
//! message order), `units` (of a [`PERIOD`]: `"ground_accel m/s^2, actuator[].force_cmd N,
//! ..."`), `masses` (`N`), `rate_hz` and `precision` (`f32` or `f64`).
//!
//! Why this layout (measured in benches/README.md, "MCAP size and write time" and "Stop
//! 25"): every message costs a 31-byte message record in its chunk and a 16-byte message
//! index entry outside the chunks, which no codec compresses, and the float mantissas hardly
//! compress (zstd level 19 saved 3 % more than level 1). The default comparison set's 43
//! `float64` signals in 7 narrow topics per run (894 k messages) were 89.6 MB; one message
//! per run and period (383 k) in `float32` with lz4 chunks 29.3 MB; one message per period
//! for the three runs (128 k) 24.3 MB. The message indexes stay (Foxglove's indexed reader
//! refuses a chunk without them). `float32` rounds to nearest (24-bit significand: relative
//! error below 6e-8, far below any sensor's); [`Precision::F64`] keeps the run's values bit
//! for bit.
//!
//! # Messages
//!
//! The CDR payload is the header [`CDR_LE_HEADER`] then each run's values in the topic's
//! order: its `ground_accel`, its actuators' fields (actuator 0's [`ACTUATOR`] fields, then
//! actuator 1's, ...), its masses' fields. `log_time` = `publish_time` = the period's
//! simulation time in integer nanoseconds, `round(t * 1e9)`; `sequence` is the period index
//! in the run (before decimation, wrapping past `u32::MAX`).
//!
//! # Metadata records
//!
//! * `eft.record`: the record's [`Provenance`] as strings: `path`, `format`,
//!   `description`, `source_units`, `npts`, `dt_s`, `pga_m_s2`, `pga_sign`, `pga_index`,
//!   `pga_time_s`, `processing` (steps joined by `"; "`).
//! * `eft.config`, one per variant: `variant` and `toml`, the full configuration.
//! * `eft.summary`, one per variant: `variant` and `json`, the [`RunSummary`] as JSON.
//! * `eft.output`: `decimate`, `precision` (`f32`/`f64`), `compression`
//!   (`lz4`/`zstd`/`none`), `compression_level`, `layout` (`runs`), `writer`, and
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
    SCHEMA_ENCODING, SEPARATOR, WideType,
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

/// `eft/msg/Period`: one controller period of one run, the ground acceleration and every
/// actuator's and mass's signals.
pub const PERIOD: WideType = WideType {
    name: "eft/msg/Period",
    scalars: &[("ground_accel", "m/s^2")],
    arrays: &[("actuator", ACTUATOR), ("mass", MASS)],
};

/// `eft/msg/Runs`: one controller period of every run on one time grid, a [`PERIOD`]
/// field per run (the schema is written per topic, as its fields name the runs).
pub const RUNS: &str = "eft/msg/Runs";

/// The `layout` value of `eft.output`: one [`RUNS`] message per time grid and kept period.
pub const LAYOUT: &str = "runs";

/// Topic of the runs on the file's `group`-th time grid (from 0): `/runs`, then `/runs_2`,
/// `/runs_3`, ...
pub fn topic(group: usize) -> String {
    match group {
        0 => "/runs".to_string(),
        g => format!("/runs_{}", g + 1),
    }
}

/// The `ros2msg` field name of `variant` in a [`RUNS`] message: lower case, each run of
/// other characters than ASCII letters and digits one `_`, none leading or trailing, `v`
/// before a leading digit (`"no-correction"` gives `no_correction`, `"90gpm"` `v90gpm`).
/// Two variants of one topic with the same name get `_2`, `_3`, ... on the later ones.
pub fn field_name(variant: &str) -> String {
    let mut s = String::with_capacity(variant.len() + 1);
    for c in variant.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.is_empty() && !s.ends_with('_') {
            s.push('_');
        }
    }
    while s.ends_with('_') {
        s.pop();
    }
    if !s.starts_with(|c: char| c.is_ascii_lowercase()) {
        s.insert(0, 'v');
    }
    s
}

/// The schema text of a [`RUNS`] message with one [`PERIOD`] field per name in `fields`,
/// `n` masses each.
fn runs_schema(fields: &[String], n: usize, precision: Precision) -> String {
    let period = PERIOD.reference();
    let mut s: String = fields.iter().map(|f| format!("{period} {f}\n")).collect();
    s.push_str(&format!(
        "{SEPARATOR}\nMSG: {period}\n{}",
        PERIOD.schema_text(n, precision)
    ));
    s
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

/// Writes several runs of `record` (a comparison set) to `path`, one topic per time grid.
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
            rate_hz: r.output.summary.rate_hz,
        })
        .collect();
    let summaries = runs
        .iter()
        .map(|r| serde_json::to_string(&r.output.summary).map_err(LabError::internal))
        .collect::<Result<Vec<_>, _>>()?;
    let mut file = RunFile::open(out, record, &heads, &summaries, options, &[])?;
    // Messages in log-time order across the runs (ties in run order, so a topic's runs
    // come in its field order), so each chunk spans a short time.
    let mut next = vec![0usize; runs.len()];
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
        next[i] = k.saturating_add(options.decimate);
    }
    let (bytes, chunks, messages) = file.finish()?;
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
    /// Variant name, its field in its topic's messages.
    pub(crate) variant: &'a str,
    /// Its configuration, written as `eft.config`.
    pub(crate) config: &'a LabConfig,
    /// Its mass (and actuator) count, the arrays' length.
    pub(crate) masses: usize,
    /// Its controller rate (Hz): with the mass count, which topic it shares.
    pub(crate) rate_hz: f64,
}

/// One run's place in its topic's messages.
struct Member {
    /// Its topic, an index into `RunFile::topics`.
    topic: usize,
    /// Its place among the topic's runs.
    slot: usize,
    /// Where its values start in the topic's row, and how many.
    offset: usize,
    len: usize,
    masses: usize,
    variant: String,
}

/// One topic being written: the runs of one time grid, one message per period once every
/// run has given its values.
struct Topic {
    channel: u16,
    name: String,
    runs: usize,
    /// The period being assembled: its values, the runs given so far, its index and time.
    row: Vec<f64>,
    given: usize,
    k: usize,
    log_time: u64,
    messages: u64,
}

/// An eft MCAP file being written, whole ([`write`]) or period by period
/// ([`crate::stream`], [`crate::run_file`]): one implementation, so every file has the
/// same layout.
pub(crate) struct RunFile<'a> {
    w: FloatWriter<'a>,
    members: Vec<Member>,
    topics: Vec<Topic>,
}

impl<'a> RunFile<'a> {
    /// Start the file: `eft.record`, one `eft.config` per run, the `summaries` JSON given
    /// (one per run, or none to write them later), `eft.output` (with `extra` pairs), and a
    /// schema and channel per time grid.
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
        // The time grids in the order of their first run, and each run's place on one.
        let mut grids: Vec<(usize, u64, Vec<usize>)> = Vec::new();
        for (i, head) in heads.iter().enumerate() {
            let key = (head.masses, head.rate_hz.to_bits());
            match grids.iter_mut().find(|(n, r, _)| (*n, *r) == key) {
                Some(grid) => grid.2.push(i),
                None => grids.push((key.0, key.1, vec![i])),
            }
        }
        let mut members: Vec<Option<Member>> = heads.iter().map(|_| None).collect();
        let mut topics = Vec::with_capacity(grids.len());
        for (g, (n, rate, runs)) in grids.into_iter().enumerate() {
            let mut fields: Vec<String> = Vec::with_capacity(runs.len());
            for &i in &runs {
                let base = field_name(heads[i].variant);
                let mut name = base.clone();
                let mut copy = 1;
                while fields.contains(&name) {
                    copy += 1;
                    name = format!("{base}_{copy}");
                }
                fields.push(name);
            }
            let text = runs_schema(&fields, n, encoding.precision);
            let schema = w.add_schema(RUNS, &text)?;
            let json = |v: Vec<&str>| serde_json::to_string(&v).map_err(LabError::internal);
            let meta = BTreeMap::from([
                (
                    "variants".to_string(),
                    json(runs.iter().map(|&i| heads[i].variant).collect())?,
                ),
                (
                    "fields".to_string(),
                    json(fields.iter().map(String::as_str).collect())?,
                ),
                ("units".to_string(), PERIOD.units()),
                ("masses".to_string(), n.to_string()),
                ("rate_hz".to_string(), f64::from_bits(rate).to_string()),
                (
                    "precision".to_string(),
                    encoding.precision.name().to_string(),
                ),
            ]);
            let name = topic(g);
            let channel = w.add_channel(schema, &name, &meta)?;
            let len = PERIOD.values(n);
            for (slot, &i) in runs.iter().enumerate() {
                members[i] = Some(Member {
                    topic: g,
                    slot,
                    offset: slot * len,
                    len,
                    masses: n,
                    variant: heads[i].variant.to_string(),
                });
            }
            topics.push(Topic {
                channel,
                name,
                runs: runs.len(),
                row: vec![0.0; runs.len() * len],
                given: 0,
                k: 0,
                log_time: 0,
                messages: 0,
            });
        }
        Ok(RunFile {
            w,
            members: members.into_iter().flatten().collect(),
            topics,
        })
    }

    /// The `eft.summary` of run `run`, its summary as `json`, written after its messages.
    pub(crate) fn summary(&mut self, run: usize, json: String) -> Result<(), LabError> {
        let variant = self.members[run].variant.clone();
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
        let n = self.members[run].masses;
        let row = self.slot(run, k, log_time)?;
        let mut values = row.iter_mut();
        let mut put = |v: f64| {
            if let Some(out) = values.next() {
                *out = v;
            }
        };
        put(ground);
        for i in 0..n {
            (0..ACTUATOR.fields.len()).for_each(|f| put(actuator(f, i)));
        }
        for i in 0..n {
            (0..MASS.fields.len()).for_each(|f| put(mass(f, i)));
        }
        self.given(run)
    }

    /// Values one [`period_row`](Self::period_row) of run `run` holds: the ground
    /// acceleration, the actuators' fields, the masses' fields.
    pub(crate) fn row_len(&self, run: usize) -> usize {
        self.members[run].len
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
        let (len, n) = (self.members[run].len, self.members[run].masses);
        if values.len() != len {
            return Err(LabError::internal(format!(
                "a period row of {} values for a run of {n} masses",
                values.len(),
            )));
        }
        self.slot(run, k, log_time)?.copy_from_slice(values);
        self.given(run)
    }

    /// Run `run`'s place in its topic's row for period `k` at `log_time`, checked to be the
    /// next one the topic waits for (its runs come in field order, each period in turn).
    fn slot(&mut self, run: usize, k: usize, log_time: u64) -> Result<&mut [f64], LabError> {
        let m = &self.members[run];
        let t = &mut self.topics[m.topic];
        if t.given == 0 {
            (t.k, t.log_time) = (k, log_time);
        }
        if m.slot != t.given || (t.k, t.log_time) != (k, log_time) {
            return Err(LabError::internal(format!(
                "run {:?} gave period {k} at {log_time} ns while {} waited for its run {} at \
                 period {} ({} ns): the runs of one topic must share their periods",
                m.variant, t.name, t.given, t.k, t.log_time
            )));
        }
        Ok(&mut t.row[m.offset..m.offset + m.len])
    }

    /// Run `run` has given its values: write the topic's message once all its runs have.
    fn given(&mut self, run: usize) -> Result<(), LabError> {
        let t = &mut self.topics[self.members[run].topic];
        t.given += 1;
        if t.given < t.runs {
            return Ok(());
        }
        t.given = 0;
        t.messages += 1;
        self.w
            .message(t.channel, t.k as u32, t.log_time, t.row.iter().copied())
    }

    /// Messages written so far.
    pub(crate) fn messages(&self) -> u64 {
        self.w.messages()
    }

    /// Write the summary section and flush; returns the file size, the chunk count and the
    /// messages per topic. A topic with a period some of its runs never gave is an error.
    pub(crate) fn finish(self) -> Result<(u64, u32, BTreeMap<String, u64>), LabError> {
        if let Some(t) = self.topics.iter().find(|t| t.given != 0) {
            return Err(LabError::internal(format!(
                "{}: period {} has {} of its {} runs; the runs of one topic must share their \
                 periods",
                t.name, t.k, t.given, t.runs
            )));
        }
        let messages = self
            .topics
            .iter()
            .map(|t| (t.name.clone(), t.messages))
            .collect();
        let (bytes, chunks) = self.w.finish()?;
        Ok((bytes, chunks, messages))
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
