//! A long run streamed to MCAP while it is simulated, in memory that does not grow with
//! its length: the soak path (`eft run --single --stream`, `scripts/soak`).
//!
//! `eft run` without `--stream` ([`crate::run_file`]) also writes each period during the
//! run, but keeps the signals its tracking metrics read over the whole run (force,
//! displacement and expected displacement, and the command of shorter runs: 24 bytes per
//! controller period and actuator, 354 MB for an hour at 4096 Hz). Here each
//! controller period is written as soon as it is computed, the
//! expected response is integrated alongside ([`eft_core::offline::ExpectedStepper`]), and
//! the summary keeps only running peaks and the trip. The file is written by the same
//! code as [`crate::mcap_out`]'s (`RunFile`), so it has the same topic, schema, messages
//! and metadata as a whole run named `run` (the messages are byte-identical; a test checks
//! it), except that its `eft.summary` is a [`StreamSummary`] written at the end and
//! `eft.output` has `streamed = true`. Chunks are compressed as they fill, so memory stays
//! one chunk. The precorrected velocity source needs the whole expected response before
//! the run and is refused.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::LabConfig;
use crate::error::LabError;
use crate::mcap_float::nanos;
use crate::mcap_out::{McapOptions, RunFile, RunHead};
use crate::run::TripSummary;
use crate::sample_loop::sample_fields;
use eft_io::record::Record;

/// The variant name (its field in the MCAP messages) of a streamed run.
pub const VARIANT: &str = "run";

/// What a streamed run keeps: running peaks per actuator and mass, and the trip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StreamSummary {
    /// Variant name, [`VARIANT`] (its field in the MCAP messages).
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

fn run_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    out: &eft_io::output::AtomicFile,
    options: &McapOptions,
) -> Result<(StreamSummary, u64), LabError> {
    crate::mcap_out::check_options(options)?;
    // Streamed: the metrics' expected response is stepped alongside, not stored, so the
    // command carries none (a precorrected velocity source is refused by the core).
    let setup = crate::setup::Setup::<N>::new(config, record)?;
    let (cfg, dt, steps) = (&setup.config, setup.period, setup.periods);
    let core_record = setup.record();
    let mut expected = setup.true_stepper()?;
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

/// One controller sample as the stream writes it: per actuator the fields of
/// [`ACTUATOR`], per mass those of [`MASS`], each a slice over the masses.
struct Row<'s> {
    time: f64,
    tripped: bool,
    ground_accel: f64,
    actuator: [&'s [f64]; 9],
    mass: [&'s [f64]; 5],
}

/// The streamed file being written: the MCAP file and the summary's running peaks. Not
/// generic over the mass count, so that only the stepping loop of [`run_n`] is compiled
/// once per supported count.
struct Stream<'a> {
    file: RunFile<'a>,
    masses: usize,
    summary: StreamSummary,
    decimate: usize,
}

impl<'a> Stream<'a> {
    /// Start the file: metadata, the schema and the run's channel (`n` masses, `steps`
    /// periods at `rate` Hz of `dt` s).
    fn open(
        record: &Record,
        config: &LabConfig,
        out: &'a eft_io::output::AtomicFile,
        options: &McapOptions,
        n: usize,
        steps: usize,
        (rate, dt): (f64, f64),
    ) -> Result<Self, LabError> {
        let head = RunHead {
            variant: VARIANT,
            config,
            masses: n,
            rate_hz: rate,
        };
        let file = RunFile::open(
            out,
            record,
            &[head],
            &[],
            options,
            &[("streamed", "true".into())],
        )?;
        Ok(Stream {
            file,
            masses: n,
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
            decimate: options.decimate,
        })
    }

    /// Keep sample `k`'s peaks, and write it unless the decimation drops it.
    fn sample(&mut self, k: usize, row: &Row<'_>) -> Result<(), LabError> {
        let keep = |peak: &mut f64, x: f64| *peak = peak.max(x.abs());
        let [force_cmd, _, _, _, _, spool, _, _, force] = row.actuator;
        let [x, _, _, x_exp, _] = row.mass;
        let s = &mut self.summary;
        for i in 0..self.masses {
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
        let t = nanos(row.time).ok_or_else(|| {
            LabError::internal(format!(
                "time {} s at sample {k} is not a valid MCAP time",
                row.time
            ))
        })?;
        self.file.period(
            0,
            k,
            t,
            row.ground_accel,
            |f, i| row.actuator[f][i],
            |f, i| row.mass[f][i],
        )?;
        self.summary.messages = self.file.messages();
        Ok(())
    }

    /// Write the summary with `trip`, close the file; returns the summary and its size.
    fn finish(mut self, trip: Option<TripSummary>) -> Result<(StreamSummary, u64), LabError> {
        self.summary.interlock = trip;
        let json = serde_json::to_string(&self.summary).map_err(LabError::internal)?;
        self.file.summary(0, json)?;
        let (bytes, _, _) = self.file.finish()?;
        Ok((self.summary, bytes))
    }
}
