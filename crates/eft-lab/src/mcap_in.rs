//! Reading back an MCAP file written by [`mcap_out`](crate::mcap_out): the metadata
//! records (record provenance, each variant's configuration and summary) and every
//! signal, decoded from the `eft/msg/Runs` CDR messages at the precision their schema
//! names (`float32` values widen exactly to f64). Files of the previous layout (`period`:
//! one `eft/msg/Period` topic per run, eft before stop 25) read the same way.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::{Record as McapRecord, op};

use crate::config::LabConfig;
use crate::error::LabError;
use crate::mcap_float::{CDR_LE_HEADER, Precision, decode};
use crate::mcap_out::{ACTUATOR, MASS, PERIOD, RUNS};
use crate::run::{ActuatorSignals, MassSignals, RunSummary, Signals};

/// One variant (run) read back from an MCAP file.
#[derive(Clone, Debug)]
pub struct StoredRun {
    /// Variant name (topic prefix).
    pub name: String,
    /// Its configuration as written (TOML).
    pub config_toml: String,
    /// That configuration parsed.
    pub config: LabConfig,
    /// Its summary.
    pub summary: RunSummary,
    /// Its signals at the kept samples; `tripped` is not stored: it reads true from the
    /// summary's trip time on.
    pub signals: Signals,
    /// The precision its values were stored at.
    pub precision: Precision,
}

/// Everything eft writes into an MCAP file.
#[derive(Clone, Debug)]
pub struct StoredFile {
    /// `eft.record`: the record's provenance, as strings.
    pub record: BTreeMap<String, String>,
    /// `eft.output`: decimation, compression, writer.
    pub output: BTreeMap<String, String>,
    /// The runs, in the order they were written.
    pub runs: Vec<StoredRun>,
}

fn bad(path: &Path, what: String) -> LabError {
    LabError::Config {
        path: path.display().to_string(),
        message: what,
    }
}

/// Read an eft MCAP file. Errors name the file and what is missing or malformed.
pub fn read(path: &Path) -> Result<StoredFile, LabError> {
    let bytes = crate::inputs::read_file(path).map_err(|e| LabError::io(path, e))?;
    parse(&bytes, path)
}

/// [`read`] on the bytes of a file; `path` names it in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<StoredFile, LabError> {
    let mcap_err = |e: mcap::McapError| bad(path, format!("not a readable MCAP file: {e}"));
    // schema id -> (name, precision named by its first float field, if an eft schema)
    let mut schemas: BTreeMap<u16, (String, Option<Precision>)> = BTreeMap::new();
    // channel id -> the runs its messages hold, in order
    let mut channels: BTreeMap<u16, Channel> = BTreeMap::new();
    let mut narrow = false;
    let mut record = None;
    let mut output = BTreeMap::new();
    let mut configs: Vec<(String, String)> = Vec::new();
    let mut summaries: BTreeMap<String, String> = BTreeMap::new();
    // variant -> (log times, columns in PERIOD order)
    type Columns = (Vec<u64>, Vec<Vec<f64>>);
    let mut data: BTreeMap<String, Columns> = BTreeMap::new();
    // Every CRC the writer stores is checked: each chunk's before any of its messages, the
    // data section's and the summary section's. mcap's `ChunkFlattener` offers only the
    // chunk check, so its sans-io reader is driven here with all three.
    let mut reader = mcap::sans_io::LinearReader::new_with_options(
        mcap::sans_io::LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(bytes.len().max(MAX_CHUNK)),
    );
    let mut rest: &[u8] = bytes;
    while let Some(event) = reader.next_event() {
        let (opcode, body) = match event.map_err(mcap_err)? {
            mcap::sans_io::LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
                continue;
            }
            mcap::sans_io::LinearReadEvent::Record { data, opcode } => (opcode, data),
        };
        // Only the records eft reads are parsed, and only once their length prefixes fit.
        if !READ_OPS.contains(&opcode) {
            continue;
        }
        if !prefixes_fit(opcode, body) {
            return Err(bad(
                path,
                format!(
                    "not a readable MCAP file: a record (opcode {opcode:#04x}) has a string or \
                     byte array longer than the record"
                ),
            ));
        }
        match mcap::parse_record(opcode, body).map_err(mcap_err)? {
            McapRecord::Schema { header, data: text } => {
                let ours = header.name == RUNS || header.name == PERIOD.name;
                let precision = ours
                    .then(|| {
                        text.split(|&b| b == b'\n').find_map(|line| {
                            match line.split(|&b| b == b' ').next() {
                                Some(b"float32") => Some(Precision::F32),
                                Some(b"float64") => Some(Precision::F64),
                                _ => None,
                            }
                        })
                    })
                    .flatten();
                if ours && precision.is_none() {
                    return Err(bad(
                        path,
                        format!("schema {} has no float32 or float64 field", header.name),
                    ));
                }
                if header.name == ACTUATOR.name || header.name == MASS.name {
                    narrow = true;
                }
                schemas.insert(header.id, (header.name, precision));
            }
            McapRecord::Channel(c) => {
                let Some((name, Some(precision))) = schemas.get(&c.schema_id) else {
                    continue;
                };
                let masses = c
                    .metadata
                    .get("masses")
                    .and_then(|i| i.parse().ok())
                    .ok_or_else(|| {
                        bad(
                            path,
                            format!("channel {} has no masses count in its metadata", c.topic),
                        )
                    })?;
                let variants = if name == RUNS {
                    c.metadata
                        .get("variants")
                        .and_then(|v| serde_json::from_str::<Vec<String>>(v).ok())
                        .ok_or_else(|| {
                            bad(
                                path,
                                format!(
                                    "channel {} has no JSON list of variants in its metadata",
                                    c.topic
                                ),
                            )
                        })?
                } else {
                    vec![c.metadata.get("variant").cloned().unwrap_or_default()]
                };
                channels.insert(
                    c.id,
                    Channel {
                        topic: c.topic.clone(),
                        variants,
                        masses,
                        precision: *precision,
                    },
                );
            }
            McapRecord::Metadata(m) => match m.name.as_str() {
                "eft.record" => record = Some(m.metadata),
                "eft.output" => output = m.metadata,
                "eft.config" => {
                    let v = m.metadata.get("variant").cloned().unwrap_or_default();
                    let t = m.metadata.get("toml").cloned().unwrap_or_default();
                    configs.push((v, t));
                }
                "eft.summary" => {
                    let v = m.metadata.get("variant").cloned().unwrap_or_default();
                    let j = m.metadata.get("json").cloned().unwrap_or_default();
                    summaries.insert(v, j);
                }
                _ => {}
            },
            McapRecord::Message { header, data: body } => {
                let Some(c) = channels.get(&header.channel_id) else {
                    continue;
                };
                let count = PERIOD.values(c.masses);
                let values =
                    decode(&body, c.precision, count * c.variants.len()).ok_or_else(|| {
                        bad(
                            path,
                            format!(
                                "a message of {} (sequence {}) has {} bytes, expected {} \
                                 starting 00 01 00 00 ({} runs of {} masses)",
                                c.topic,
                                header.sequence,
                                body.len(),
                                CDR_LE_HEADER.len()
                                    + c.variants.len() * count * c.precision.bytes(),
                                c.variants.len(),
                                c.masses
                            ),
                        )
                    })?;
                for (variant, run) in c.variants.iter().zip(values.chunks_exact(count)) {
                    let entry = data
                        .entry(variant.clone())
                        .or_insert_with(|| (Vec::new(), vec![Vec::new(); count]));
                    entry.0.push(header.log_time);
                    for (col, &v) in entry.1.iter_mut().zip(run) {
                        col.push(v);
                    }
                }
            }
            _ => {}
        }
    }
    let record = record.ok_or_else(|| bad(path, "has no eft.record metadata".into()))?;
    if channels.is_empty() && narrow {
        return Err(bad(
            path,
            format!(
                "has one topic per actuator and mass, the layout of an older eft; this eft \
                 reads {RUNS} and {} messages (write the file again with this eft)",
                PERIOD.name
            ),
        ));
    }
    if configs.is_empty() {
        return Err(bad(
            path,
            "has no eft.config metadata: not written by eft".into(),
        ));
    }
    let decimate: f64 = output
        .get("decimate")
        .and_then(|d| d.parse().ok())
        .unwrap_or(1.0);
    let mut runs = Vec::new();
    for (name, config_toml) in configs {
        let json = summaries
            .get(&name)
            .ok_or_else(|| bad(path, format!("variant {name:?} has no eft.summary")))?;
        // A whole run's summary, or a streamed run's (peaks only), whose metrics are
        // computed below from the stored signals.
        let stored = match serde_json::from_str::<RunSummary>(json) {
            Ok(s) => Stored::Run(s),
            Err(e) => Stored::Stream(
                serde_json::from_str::<crate::stream::StreamSummary>(json)
                    .map_err(|_| bad(path, format!("eft.summary of {name:?}: {e}")))?,
            ),
        };
        let config = crate::config::parse_config(
            &config_toml,
            &format!("{} (eft.config {name})", path.display()),
        )?;
        let (n, rate_hz) = match &stored {
            Stored::Run(s) => (s.actuators.len(), s.rate_hz),
            Stored::Stream(s) => (config.masses(), s.rate_hz),
        };
        let trip_ns = match &stored {
            Stored::Run(s) => s.interlock.as_ref(),
            Stored::Stream(s) => s.interlock.as_ref(),
        }
        // The writer's own rounding of a sample time to nanoseconds.
        .map(|t| (t.time_s * 1e9).round() as u64);
        let channel = channels.values().find(|c| c.variants.contains(&name));
        let Some(channel) = channel else {
            return Err(bad(
                path,
                format!("no {RUNS} channel holds variant {name:?}"),
            ));
        };
        let (masses, precision) = (channel.masses, channel.precision);
        if masses != n {
            return Err(bad(
                path,
                format!(
                    "{name:?} on {} has {masses} masses, its summary {n}",
                    channel.topic
                ),
            ));
        }
        let (t, columns) = data.remove(&name).ok_or_else(|| {
            bad(
                path,
                format!("no messages of variant {name:?} on {}", channel.topic),
            )
        })?;
        let time: Vec<f64> = t.iter().map(|ns| *ns as f64 * 1e-9).collect();
        let tripped = t
            .iter()
            .map(|ns| trip_ns.is_some_and(|k| *ns >= k))
            .collect();
        let mut columns = columns.into_iter();
        let ground_accel = columns.next().unwrap_or_default();
        let mut col = || columns.next().unwrap_or_default();
        let actuators: Vec<ActuatorSignals> = (0..n)
            .map(|_| ActuatorSignals {
                force_cmd: col(),
                command_volts: col(),
                correction_volts: col(),
                feedback_volts: col(),
                drive_volts: col(),
                spool: col(),
                flow: col(),
                pressure: col(),
                force: col(),
            })
            .collect();
        let masses: Vec<MassSignals> = (0..n)
            .map(|_| MassSignals {
                x: col(),
                v: col(),
                a: col(),
                x_expected: col(),
                v_expected: col(),
            })
            .collect();
        let signals = Signals {
            dt: decimate / rate_hz,
            ground_accel,
            tripped,
            time,
            actuators,
            masses,
        };
        let summary = match stored {
            Stored::Run(s) => s,
            Stored::Stream(s) => {
                crate::run::summary_of_signals(&config, &name, &signals, s.steps, s.interlock)?
            }
        };
        runs.push(StoredRun {
            signals,
            precision,
            name,
            config_toml,
            config,
            summary,
        });
    }
    Ok(StoredFile {
        record,
        output,
        runs,
    })
}

/// The largest record (or decompressed chunk) [`parse`] accepts beyond the file's own
/// size. A compressed chunk decompresses to more than its bytes in the file, so the file
/// size alone would refuse small compressed files; 64 MiB (64 times the writer's
/// [`CHUNK_SIZE`](crate::mcap_float::CHUNK_SIZE)) still bounds what one corrupt length can
/// make the reader allocate.
const MAX_CHUNK: usize = 64 << 20;

/// The records [`parse`] reads; every other one (header, indexes, statistics, ...) is
/// skipped unparsed.
const READ_OPS: [u8; 4] = [op::SCHEMA, op::CHANNEL, op::MESSAGE, op::METADATA];

/// Whether every length prefix `mcap::parse_record` reads in a record of `opcode` fits
/// inside `body`. mcap 0.26 reserves a string's length before checking it against the
/// record, so one corrupt prefix in a small file asked for 2.5 GB (found by
/// `fuzz/fuzz_targets/mcap.rs`).
fn prefixes_fit(opcode: u8, body: &[u8]) -> bool {
    let mut r = Prefixes { rest: body };
    match opcode {
        // id; name, encoding; data.
        op::SCHEMA => r.skip(2) && r.sized() && r.sized() && r.sized(),
        // id, schema id; topic, message encoding; metadata.
        op::CHANNEL => r.skip(4) && r.sized() && r.sized() && r.map(),
        // name; metadata.
        op::METADATA => r.sized() && r.map(),
        // channel, sequence, log and publish times, then the payload to the end.
        op::MESSAGE => r.skip(22),
        _ => false,
    }
}

/// A cursor over a record's fields that only checks their lengths.
struct Prefixes<'a> {
    rest: &'a [u8],
}

impl Prefixes<'_> {
    fn skip(&mut self, n: usize) -> bool {
        match self.rest.get(n..) {
            Some(rest) => {
                self.rest = rest;
                true
            }
            None => false,
        }
    }

    /// A `u32` little-endian length prefix.
    fn length(&mut self) -> Option<usize> {
        let b = self.rest.get(..4)?;
        let n = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
        self.skip(4).then_some(n)
    }

    /// A `u32` length, then that many bytes.
    fn sized(&mut self) -> bool {
        self.length().is_some_and(|n| self.skip(n))
    }

    /// A string-to-string map: a `u32` byte length, then (key, value) strings filling it.
    fn map(&mut self) -> bool {
        let Some(n) = self.length() else {
            return false;
        };
        let Some(entries) = self.rest.get(..n) else {
            return false;
        };
        let mut inner = Prefixes { rest: entries };
        while !inner.rest.is_empty() {
            if !(inner.sized() && inner.sized()) {
                return false;
            }
        }
        self.skip(n)
    }
}

/// A channel of eft messages: its topic, the runs each message holds (one for the
/// `period` layout), their mass count and precision.
struct Channel {
    topic: String,
    variants: Vec<String>,
    masses: usize,
    precision: Precision,
}

/// A variant's `eft.summary` as stored.
enum Stored {
    /// A whole run's summary.
    Run(RunSummary),
    /// A streamed run's summary (peaks and trip only).
    Stream(crate::stream::StreamSummary),
}
