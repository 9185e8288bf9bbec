//! A long run streamed to MCAP while it is simulated, in memory that does not grow with
//! its length: the soak path (`eft run --single --stream`, `scripts/soak`).
//!
//! [`crate::run::run`] keeps every signal (about 150 bytes per controller period for one
//! mass) and computes the tracking metrics over the whole run, so an hour at 4096 Hz would
//! need gigabytes. Here each controller period is written as soon as it is computed, the
//! expected response is integrated alongside ([`eft_core::offline::ExpectedStepper`]), and
//! the summary keeps only running peaks and the trip. The file has the same topics,
//! schemas, messages and metadata as [`crate::mcap_out`] writes for one run named `run`
//! (the messages are byte-identical; a test checks it), except that its `eft.summary` is
//! a [`StreamSummary`]. The precorrected velocity source needs the whole expected response
//! before the run and is refused.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek};
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use serde::{Deserialize, Serialize};

use crate::config::LabConfig;
use crate::error::LabError;
use crate::mcap_out::{
    ACTUATOR, CDR_LE_HEADER, CHUNK_SIZE, MASS, MESSAGE_ENCODING, McapOptions, MessageType,
    actuator_topic, mass_topic,
};
use crate::run::TripSummary;
use crate::sample_loop::sample_fields;
use eft_io::record::Record;

/// The variant name (topic prefix) of a streamed run.
pub const VARIANT: &str = "run";

/// What a streamed run keeps: running peaks per actuator and mass, and the trip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamSummary {
    /// Variant name, [`VARIANT`] (the topic prefix).
    pub variant: String,
    /// Controller periods simulated.
    pub steps: usize,
    /// Controller rate (Hz).
    pub rate_hz: f64,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// Peak |F| per actuator (N).
    pub peak_force_n: Vec<f64>,
    /// Peak |F - f_cmd| per actuator (N).
    pub peak_force_error_n: Vec<f64>,
    /// Peak |alpha| per actuator.
    pub peak_spool: Vec<f64>,
    /// Peak |x| per mass (m).
    pub peak_displacement_m: Vec<f64>,
    /// Peak |x - x_expected| per mass (m).
    pub peak_displacement_error_m: Vec<f64>,
    /// Peak |F| per actuator after the interlock trip (N); the peaks above stop at it.
    #[serde(default)]
    pub post_trip_peak_force_n: Vec<f64>,
    /// Peak |x| per mass after the interlock trip (m).
    #[serde(default)]
    pub post_trip_peak_displacement_m: Vec<f64>,
    /// The interlock trip, if any.
    pub interlock: Option<TripSummary>,
    /// Messages written.
    pub messages: u64,
}

/// Run `config` on `record` and stream every kept sample to the MCAP file `path`; returns
/// the summary and the file size in bytes.
pub fn run_to_mcap(
    record: &Record,
    config: &LabConfig,
    path: &Path,
    options: &McapOptions,
) -> Result<(StreamSummary, u64), LabError> {
    let out = eft_io::output::AtomicFile::create(path, options.overwrite)?;
    let done = run_into(record, config, &out, options)?;
    out.commit()?;
    Ok(done)
}

/// [`run_to_mcap`] into `out`, left for the caller to commit with its other outputs
/// ([`eft_io::output::Outputs`]).
pub fn run_into(
    record: &Record,
    config: &LabConfig,
    out: &eft_io::output::AtomicFile,
    options: &McapOptions,
) -> Result<(StreamSummary, u64), LabError> {
    crate::dispatch::with_masses!(config.masses(), store run_n(record, config, out, options))
}

/// The MCAP writer over the temporary output file.
type Writer<'a> = mcap::Writer<NoSeek<BufWriter<&'a std::fs::File>>>;

fn mcap_error(path: &Path, e: mcap::McapError) -> LabError {
    match e {
        mcap::McapError::Io(source) => LabError::io(path, source),
        other => LabError::internal(format!("{}: MCAP writer: {other}", path.display())),
    }
}

fn run_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    out: &eft_io::output::AtomicFile,
    options: &McapOptions,
) -> Result<(StreamSummary, u64), LabError> {
    check_options(options)?;
    // Streamed: the metrics' expected response is stepped alongside, not stored, so the
    // command carries none (a precorrected velocity source is refused by the core).
    let setup = crate::setup::Setup::<N>::new(config, record)?;
    let (cfg, dt, steps) = (&setup.config, setup.period, setup.periods);
    let core_record = setup.record();
    let mut expected = eft_core::offline::ExpectedStepper::new(
        &cfg.plant.structure,
        core_record,
        dt,
        cfg.clock.substeps.max(1),
    )
    .map_err(LabError::core)?;
    let mut sim = setup.simulation::<S>()?;
    let mut stream = Stream::open(record, config, out, options, N, steps, (cfg.clock.rate, dt))?;
    for k in 0..steps {
        let s = sim.step().map_err(LabError::core)?;
        let (x_exp, v_exp, _) = expected.next_sample();
        // The actuator message carries the sample's fields up to the force, in order; the
        // mass message the motion and its expected part.
        let [f0, f1, f2, f3, f4, f5, f6, f7, f8, x, v, a] = sample_fields(&s);
        stream.sample(
            k,
            &Row {
                time: s.time,
                tripped: s.tripped,
                ground_accel: core_record.at(s.time),
                actuator: [f0, f1, f2, f3, f4, f5, f6, f7, f8],
                mass: [x, v, a, &x_exp, &v_exp],
            },
        )?;
    }
    let trip = sim.trip().map(|t| TripSummary {
        limit: t.limit,
        actuator: t.actuator,
        time_s: t.time,
        value: t.value,
        threshold: t.threshold,
    });
    stream.finish(trip)
}

fn check_options(options: &McapOptions) -> Result<(), LabError> {
    if options.decimate == 0 {
        return Err(LabError::field(
            "mcap.decimate",
            "0; keeping every K-th sample needs K >= 1".into(),
        ));
    }
    if options.compression {
        return Err(LabError::field(
            "mcap.compression",
            "a streamed run is written uncompressed; decimate it to shrink it".into(),
        ));
    }
    Ok(())
}

/// One controller sample as the stream writes it: per actuator the fields of
/// [`ACTUATOR`], per mass those of [`MASS`], each a slice over the masses.
struct Row<'s> {
    time: f64,
    tripped: bool,
    ground_accel: f64,
    actuator: [&'s [f64]; 9],
    mass: [&'s [f64]; 5],
}

/// The streamed file being written: the MCAP writer, its channels and the summary's
/// running peaks. Not generic over the mass count, so that only the stepping loop of
/// [`run_n`] is compiled once per supported count.
struct Stream<'a> {
    w: Writer<'a>,
    path: &'a Path,
    ground: u16,
    /// (actuator, mass) channel of each mass.
    channels: Vec<(u16, u16)>,
    summary: StreamSummary,
    buf: Vec<u8>,
    decimate: usize,
}

impl<'a> Stream<'a> {
    /// Start the file: metadata, schemas and one actuator and one mass channel per mass
    /// (`n` masses, `steps` periods at `rate` Hz of `dt` s).
    fn open(
        record: &Record,
        config: &LabConfig,
        out: &'a eft_io::output::AtomicFile,
        options: &McapOptions,
        n: usize,
        steps: usize,
        (rate, dt): (f64, f64),
    ) -> Result<Self, LabError> {
        let path = out.path();
        let err = |e| mcap_error(path, e);
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(CHUNK_SIZE))
            .disable_seeking(true)
            .library(format!("eft-lab {}", env!("CARGO_PKG_VERSION")))
            .create(NoSeek::new(BufWriter::with_capacity(1 << 16, out.file())))
            .map_err(err)?;
        w.write_metadata(&crate::mcap_out::record_metadata(record.provenance()))
            .map_err(err)?;
        let toml = toml::to_string(config).map_err(LabError::internal)?;
        w.write_metadata(&meta(
            "eft.config",
            &[("variant", VARIANT.into()), ("toml", toml)],
        ))
        .map_err(err)?;
        w.write_metadata(&meta(
            "eft.output",
            &[
                ("decimate", options.decimate.to_string()),
                ("compression", "none".into()),
                ("ground_motion_variant", VARIANT.into()),
                ("writer", format!("eft-lab {}", env!("CARGO_PKG_VERSION"))),
                ("streamed", "true".into()),
            ],
        ))
        .map_err(err)?;
        let crate::mcap_out::Layout {
            actuator_schema,
            mass_schema,
            ground_channel: ground,
        } = crate::mcap_out::add_layout(&mut w).map_err(err)?;
        let mut channels = Vec::with_capacity(n);
        for i in 0..n {
            let channel_meta = |t: &MessageType| {
                BTreeMap::from([
                    ("units".to_string(), t.units()),
                    ("variant".to_string(), VARIANT.to_string()),
                    ("index".to_string(), i.to_string()),
                ])
            };
            let act = w
                .add_channel(
                    actuator_schema,
                    &actuator_topic(VARIANT, i),
                    MESSAGE_ENCODING,
                    &channel_meta(&ACTUATOR),
                )
                .map_err(err)?;
            let mass = w
                .add_channel(
                    mass_schema,
                    &mass_topic(VARIANT, i),
                    MESSAGE_ENCODING,
                    &channel_meta(&MASS),
                )
                .map_err(err)?;
            channels.push((act, mass));
        }
        Ok(Stream {
            w,
            path,
            ground,
            channels,
            summary: StreamSummary {
                variant: VARIANT.into(),
                steps,
                rate_hz: rate,
                duration_s: steps as f64 * dt,
                peak_force_n: vec![0.0; n],
                peak_force_error_n: vec![0.0; n],
                peak_spool: vec![0.0; n],
                peak_displacement_m: vec![0.0; n],
                peak_displacement_error_m: vec![0.0; n],
                post_trip_peak_force_n: vec![0.0; n],
                post_trip_peak_displacement_m: vec![0.0; n],
                interlock: None,
                messages: 0,
            },
            buf: Vec::with_capacity(ACTUATOR.payload_len().max(MASS.payload_len())),
            decimate: options.decimate,
        })
    }

    /// Keep sample `k`'s peaks, and write it unless the decimation drops it.
    fn sample(&mut self, k: usize, row: &Row<'_>) -> Result<(), LabError> {
        let keep = |peak: &mut f64, x: f64| *peak = peak.max(x.abs());
        let [force_cmd, _, _, _, _, spool, _, _, force] = row.actuator;
        let [x, _, _, x_exp, _] = row.mass;
        let s = &mut self.summary;
        for i in 0..self.channels.len() {
            if row.tripped {
                keep(&mut s.post_trip_peak_force_n[i], force[i]);
                keep(&mut s.post_trip_peak_displacement_m[i], x[i]);
                continue;
            }
            keep(&mut s.peak_force_n[i], force[i]);
            keep(&mut s.peak_force_error_n[i], force[i] - force_cmd[i]);
            keep(&mut s.peak_spool[i], spool[i]);
            keep(&mut s.peak_displacement_m[i], x[i]);
            keep(&mut s.peak_displacement_error_m[i], x[i] - x_exp[i]);
        }
        if k % self.decimate != 0 {
            return Ok(());
        }
        if !(row.time.is_finite() && row.time >= 0.0 && row.time * 1e9 < u64::MAX as f64) {
            return Err(LabError::internal(format!(
                "time {} s at sample {k} is not a valid MCAP time",
                row.time
            )));
        }
        let t = (row.time * 1e9).round() as u64;
        self.write(self.ground, k, t, &mut [row.ground_accel].into_iter())?;
        for i in 0..self.channels.len() {
            let (act, mass) = self.channels[i];
            self.write(act, k, t, &mut row.actuator.iter().map(|f| f[i]))?;
            self.write(mass, k, t, &mut row.mass.iter().map(|f| f[i]))?;
        }
        self.summary.messages += 1 + 2 * self.channels.len() as u64;
        Ok(())
    }

    /// One message of `fields` on `channel` at log time `t` (ns).
    fn write(
        &mut self,
        channel: u16,
        k: usize,
        t: u64,
        fields: &mut dyn Iterator<Item = f64>,
    ) -> Result<(), LabError> {
        self.buf.clear();
        self.buf.extend_from_slice(&CDR_LE_HEADER);
        for f in fields {
            self.buf.extend_from_slice(&f.to_le_bytes());
        }
        let header = MessageHeader {
            channel_id: channel,
            sequence: k as u32,
            log_time: t,
            publish_time: t,
        };
        self.w
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| mcap_error(self.path, e))
    }

    /// Write the summary with `trip`, close the file; returns the summary and its size.
    fn finish(mut self, trip: Option<TripSummary>) -> Result<(StreamSummary, u64), LabError> {
        let path = self.path;
        let err = |e| mcap_error(path, e);
        self.summary.interlock = trip;
        let json = serde_json::to_string(&self.summary).map_err(LabError::internal)?;
        self.w
            .write_metadata(&meta(
                "eft.summary",
                &[("variant", VARIANT.into()), ("json", json)],
            ))
            .map_err(err)?;
        self.w.finish().map_err(err)?;
        let mut inner = self.w.into_inner();
        let bytes = inner.stream_position().map_err(|e| LabError::io(path, e))?;
        inner
            .into_inner()
            .into_inner()
            .map_err(|e| LabError::io(path, e.into_error()))?;
        Ok((self.summary, bytes))
    }
}

/// A metadata record `name` holding `pairs`.
fn meta(name: &str, pairs: &[(&str, String)]) -> Metadata {
    Metadata {
        name: name.into(),
        metadata: pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect(),
    }
}
