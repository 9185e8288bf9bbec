//! Float channels in MCAP with ROS 2 message schemas: the part of eft's MCAP output that
//! knows nothing of runs, records or configurations ([`crate::mcap_out`] maps a run onto
//! it, [`crate::mcap_in`] reads it back).
//!
//! A message type here is a ROS 2 `.msg` of float fields ([`MessageType`]), or a wide type
//! ([`WideType`]): float scalars followed by fixed-size arrays of nested message types,
//! e.g. `eft/Actuator[2] actuator`. Its schema text (`ros2msg`) is the top-level
//! definition, then each nested definition after a line of 80 `=` and a `MSG: eft/Actuator`
//! line, as ROS 2 bags write it: inside a definition a type is named `package/Type`, without
//! the `msg/` of the schema name (mcap-ros2-support refuses `eft/msg/Actuator` there as an
//! invalid resource name; Foxglove reads both). Every field is a float of one [`Precision`]
//! (`float32` or `float64`), so the CDR payload is the 4-byte encapsulation header
//! [`CDR_LE_HEADER`] followed by the values, little-endian, in definition order: CDR
//! aligns a primitive to its size from the first byte after the header, a fixed array has
//! no length prefix, and a nested struct adds nothing of its own, so values of one size
//! need no padding.
//!
//! Chunks are [`CHUNK_SIZE`] bytes before compression, compressed as [`Compression`] says,
//! each with message indexes (Foxglove's indexed reader refuses a chunk without them).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek};
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;

use crate::error::LabError;

/// Schema encoding of every schema in the file.
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// Message encoding of every channel in the file.
pub const MESSAGE_ENCODING: &str = "cdr";

/// CDR encapsulation header: representation identifier `CDR_LE` (`00 01`), options `00 00`.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Target uncompressed size of one chunk (1 MiB).
pub const CHUNK_SIZE: u64 = 1 << 20;

/// The line between a schema's definitions (80 `=`), as ROS 2 bags write it.
pub const SEPARATOR: &str =
    "================================================================================";

/// The float type of every field in a file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// IEEE 754 single (`float32`): half the bytes, about 7 significant digits.
    #[default]
    F32,
    /// IEEE 754 double (`float64`): the run's values bit for bit.
    F64,
}

impl Precision {
    /// The name in flags and metadata: `f32` or `f64`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }

    /// The ROS 2 primitive type: `float32` or `float64`.
    pub fn ros_type(self) -> &'static str {
        match self {
            Precision::F32 => "float32",
            Precision::F64 => "float64",
        }
    }

    /// Bytes per value.
    pub fn bytes(self) -> usize {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }

    /// Parse [`Precision::name`]; `key` names the field in the error.
    pub fn parse(key: &str, s: &str) -> Result<Self, LabError> {
        match s {
            "f32" => Ok(Precision::F32),
            "f64" => Ok(Precision::F64),
            other => Err(LabError::field(
                key,
                format!("{other:?} is not a precision; expected f32 or f64"),
            )),
        }
    }

    /// Append `v` at this precision, little-endian (f32: `v as f32`, round to nearest).
    pub fn push(self, buf: &mut Vec<u8>, v: f64) {
        match self {
            Precision::F32 => buf.extend_from_slice(&(v as f32).to_le_bytes()),
            Precision::F64 => buf.extend_from_slice(&v.to_le_bytes()),
        }
    }

    /// The value at the start of `b` (at least [`Precision::bytes`] long), widened to f64.
    pub fn read(self, b: &[u8]) -> f64 {
        match self {
            Precision::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Precision::F64 => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
        }
    }
}

/// How the chunks are compressed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    /// zstd (the smallest file; the `zstd` feature of eft-lab, off by default).
    Zstd,
    /// lz4 (the default: fast to write and read; the `lz4` feature, on by default).
    #[default]
    Lz4,
    /// Uncompressed.
    None,
}

impl Compression {
    /// The name in flags and metadata, and the chunk's `compression` field (`""` for none
    /// in the chunk, `none` here).
    pub fn name(self) -> &'static str {
        match self {
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
            Compression::None => "none",
        }
    }

    /// Parse [`Compression::name`]; `key` names the field in the error.
    pub fn parse(key: &str, s: &str) -> Result<Self, LabError> {
        match s {
            "zstd" => Ok(Compression::Zstd),
            "lz4" => Ok(Compression::Lz4),
            "none" => Ok(Compression::None),
            other => Err(LabError::field(
                key,
                format!("{other:?} is not a compression; expected zstd, lz4 or none"),
            )),
        }
    }

    /// The mcap codec, or an error naming the cargo feature this build lacks.
    fn codec(self) -> Result<Option<mcap::Compression>, LabError> {
        match self {
            Compression::None => Ok(None),
            #[cfg(feature = "zstd")]
            Compression::Zstd => Ok(Some(mcap::Compression::Zstd)),
            #[cfg(not(feature = "zstd"))]
            Compression::Zstd => Err(missing("zstd")),
            #[cfg(feature = "lz4")]
            Compression::Lz4 => Ok(Some(mcap::Compression::Lz4)),
            #[cfg(not(feature = "lz4"))]
            Compression::Lz4 => Err(missing("lz4")),
        }
    }

    /// Whether this build can write it.
    pub fn available(self) -> bool {
        self.codec().is_ok()
    }
}

/// The error for a codec this build lacks (unused when both are built in).
#[cfg_attr(all(feature = "zstd", feature = "lz4"), allow(dead_code))]
fn missing(feature: &str) -> LabError {
    LabError::field(
        "mcap.compression",
        format!("{feature} needs eft-lab built with its `{feature}` cargo feature"),
    )
}

/// A message type: a ROS 2 `.msg` of float fields, each with its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageType {
    /// Schema name, `package/msg/Type`.
    pub name: &'static str,
    /// Field names and units, in message order.
    pub fields: &'static [(&'static str, &'static str)],
}

impl MessageType {
    /// The name a definition refers to it by: `package/Type` ([`MessageType::name`]
    /// without its `msg/`).
    pub fn reference(&self) -> String {
        reference(self.name)
    }

    /// The definition: one `{float32|float64} {field}` line per field.
    pub fn schema_text(&self, precision: Precision) -> String {
        self.fields
            .iter()
            .map(|(f, _)| format!("{} {f}\n", precision.ros_type()))
            .collect()
    }
}

/// The name a field of another message refers to the type `name` (`package/msg/Type`)
/// by: `package/Type`.
fn reference(name: &str) -> String {
    name.replacen("/msg/", "/", 1)
}

/// A wide message type: float scalars, then fixed-size arrays (all of one length `n`) of
/// nested [`MessageType`]s.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WideType {
    /// Schema name, `package/msg/Type`.
    pub name: &'static str,
    /// Scalar field names and units, first in the message.
    pub scalars: &'static [(&'static str, &'static str)],
    /// Array field names and their element types, after the scalars.
    pub arrays: &'static [(&'static str, MessageType)],
}

impl WideType {
    /// The name a field of another message refers to it by, `package/Type`.
    pub fn reference(&self) -> String {
        reference(self.name)
    }

    /// The `ros2msg` schema text for arrays of `n` elements: this definition, then each
    /// nested one after [`SEPARATOR`] and `MSG: {name}`.
    pub fn schema_text(&self, n: usize, precision: Precision) -> String {
        let mut s: String = self
            .scalars
            .iter()
            .map(|(f, _)| format!("{} {f}\n", precision.ros_type()))
            .collect();
        for (field, t) in self.arrays {
            s.push_str(&format!("{}[{n}] {field}\n", t.reference()));
        }
        for (_, t) in self.arrays {
            s.push_str(&format!(
                "{SEPARATOR}\nMSG: {}\n{}",
                t.reference(),
                t.schema_text(precision)
            ));
        }
        s
    }

    /// The `units` channel metadata: `"{path} {unit}"` joined by `", "`, an array
    /// element's path as `{array}[].{field}`.
    pub fn units(&self) -> String {
        let scalars = self.scalars.iter().map(|(f, u)| format!("{f} {u}"));
        let nested = self
            .arrays
            .iter()
            .flat_map(|(a, t)| t.fields.iter().map(move |(f, u)| format!("{a}[].{f} {u}")));
        scalars.chain(nested).collect::<Vec<_>>().join(", ")
    }

    /// Values in one message with arrays of `n`.
    pub fn values(&self, n: usize) -> usize {
        self.scalars.len()
            + n * self
                .arrays
                .iter()
                .map(|(_, t)| t.fields.len())
                .sum::<usize>()
    }

    /// Size of one CDR payload in bytes (header included).
    pub fn payload_len(&self, n: usize, precision: Precision) -> usize {
        CDR_LE_HEADER.len() + self.values(n) * precision.bytes()
    }
}

/// How to write the file's chunks and values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Encoding {
    /// The float type of every field.
    pub precision: Precision,
    /// The chunk codec.
    pub compression: Compression,
    /// The codec's level; 0 is its default (zstd 3).
    pub level: u32,
    /// zstd worker threads; 0 compresses on the writing thread.
    pub threads: u32,
}

/// The codec level written by default. lz4 (the default codec) is at its fastest level
/// 1; zstd level 3 made the default file 0.4 % smaller than level 1 for about twice the
/// compression time (benches/README.md, "MCAP size and write time").
pub const DEFAULT_LEVEL: u32 = 1;

/// The zstd worker threads by default: none. One or two workers cost more CPU time than
/// compressing on the writing thread and were not faster on a 2-core machine (see
/// [`DEFAULT_LEVEL`]).
pub const DEFAULT_THREADS: u32 = 0;

impl Default for Encoding {
    fn default() -> Self {
        Encoding {
            precision: Precision::F32,
            compression: Compression::Lz4,
            level: DEFAULT_LEVEL,
            threads: DEFAULT_THREADS,
        }
    }
}

impl Encoding {
    /// Check that this build can write it (the codec's cargo feature).
    pub fn check(&self) -> Result<(), LabError> {
        self.compression.codec().map(|_| ())
    }
}

/// Simulation time in integer nanoseconds, `round(t * 1e9)`, or None when `t` is not a
/// valid MCAP time (negative, not finite, past `u64::MAX` ns).
pub fn nanos(t: f64) -> Option<u64> {
    (t.is_finite() && t >= 0.0 && t * 1e9 < u64::MAX as f64).then(|| (t * 1e9).round() as u64)
}

fn mcap_error(path: &Path, e: mcap::McapError) -> LabError {
    match e {
        mcap::McapError::Io(source) => LabError::io(path, source),
        other => LabError::internal(format!("{}: MCAP writer: {other}", path.display())),
    }
}

/// An MCAP file of float messages being written to an open file, without seeking (chunks
/// are buffered in memory).
pub struct FloatWriter<'a> {
    w: mcap::Writer<NoSeek<BufWriter<&'a File>>>,
    path: &'a Path,
    precision: Precision,
    buf: Vec<u8>,
    messages: u64,
}

impl<'a> FloatWriter<'a> {
    /// Start an MCAP file in `file` (named `path` in errors), written by `library`.
    pub fn create(
        file: &'a File,
        path: &'a Path,
        encoding: &Encoding,
        library: &str,
    ) -> Result<Self, LabError> {
        let codec = encoding.compression.codec()?;
        let options = mcap::WriteOptions::new()
            .compression(codec)
            .chunk_size(Some(CHUNK_SIZE))
            .disable_seeking(true)
            .library(library);
        #[cfg(any(feature = "zstd", feature = "lz4"))]
        let options = options.compression_level(encoding.level);
        #[cfg(feature = "zstd")]
        let options = options.compression_threads(encoding.threads);
        let w = options
            .create(NoSeek::new(BufWriter::with_capacity(1 << 16, file)))
            .map_err(|e| mcap_error(path, e))?;
        Ok(FloatWriter {
            w,
            path,
            precision: encoding.precision,
            buf: Vec::new(),
            messages: 0,
        })
    }

    /// A metadata record `name` holding `pairs`. Each closes the open chunk, so write them
    /// before the messages or after them.
    pub fn metadata(&mut self, name: &str, pairs: &[(&str, String)]) -> Result<(), LabError> {
        let record = Metadata {
            name: name.into(),
            metadata: pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
        };
        self.w
            .write_metadata(&record)
            .map_err(|e| mcap_error(self.path, e))
    }

    /// Add the `ros2msg` schema `name` defined by `text`; returns its id.
    pub fn add_schema(&mut self, name: &str, text: &str) -> Result<u16, LabError> {
        self.w
            .add_schema(name, SCHEMA_ENCODING, text.as_bytes())
            .map_err(|e| mcap_error(self.path, e))
    }

    /// The precision every value is written at.
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Add a channel `topic` of `schema` with `metadata`; returns its id.
    pub fn add_channel(
        &mut self,
        schema: u16,
        topic: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, LabError> {
        self.w
            .add_channel(schema, topic, MESSAGE_ENCODING, metadata)
            .map_err(|e| mcap_error(self.path, e))
    }

    /// One message of `values` on `channel` at `log_time` = `publish_time` (ns).
    pub fn message(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time: u64,
        values: impl IntoIterator<Item = f64>,
    ) -> Result<(), LabError> {
        self.buf.clear();
        self.buf.extend_from_slice(&CDR_LE_HEADER);
        for v in values {
            self.precision.push(&mut self.buf, v);
        }
        let header = MessageHeader {
            channel_id: channel,
            sequence,
            log_time,
            publish_time: log_time,
        };
        self.messages += 1;
        self.w
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| mcap_error(self.path, e))
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Write the summary section and flush; returns the file size (bytes) and the chunk
    /// count.
    pub fn finish(mut self) -> Result<(u64, u32), LabError> {
        let path = self.path;
        let summary = self.w.finish().map_err(|e| mcap_error(path, e))?;
        let chunks = summary.stats.as_ref().map_or(0, |s| s.chunk_count);
        let mut out = self.w.into_inner();
        let bytes = out.stream_position().map_err(|e| LabError::io(path, e))?;
        out.into_inner()
            .into_inner()
            .map_err(|e| LabError::io(path, e.into_error()))?;
        Ok((bytes, chunks))
    }
}

/// The values of a CDR payload of `count` floats at `precision`, or None when its length
/// or header is not that.
pub fn decode(body: &[u8], precision: Precision, count: usize) -> Option<Vec<f64>> {
    let size = precision.bytes();
    if body.len() != CDR_LE_HEADER.len() + count * size || body[..4] != CDR_LE_HEADER {
        return None;
    }
    Some(
        body[4..]
            .chunks_exact(size)
            .map(|b| precision.read(b))
            .collect(),
    )
}
