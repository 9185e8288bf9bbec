//! `eft run` with its MCAP file: every run (the single run, or each variant of the
//! comparison set) is simulated on a thread of its own while the calling thread writes
//! their periods into the file, so no run's signals are held whole.
//!
//! A run keeps what its summary reads ([`crate::run::run_summary`]: force and displacement
//! per actuator up to a trip, the force command unless several runs longer than
//! [`crate::run::STORED_COMMAND_PERIODS`] run side by side, and running peaks; the first
//! of the runs with one true structure also keeps the expected displacement for all of
//! them) and hands each period to the writer as a row of values, [`BATCH_ROWS`] rows at a
//! time through a queue of [`QUEUE`] batches, so memory grows with the record by 16 or 24
//! bytes a period and actuator, plus 8 for the shared expected displacement (not about 190
//! with every signal kept, [`crate::run::run`]), and the file's compression overlaps the
//! simulation instead of following it.
//!
//! The file is the one [`crate::mcap_out::write_into`] writes from stored signals: the
//! same messages in the same order (by log time, ties in variant order), so its bytes do
//! not depend on the thread count or on which run is ahead. The one difference is that
//! each run's `eft.summary` follows the messages, as the summary is known only at the end
//! (as in a streamed file, [`crate::stream`]).
//!
//! Each run's thread has [`crate::stack::SIMULATION_STACK`]; the runs and the writer share
//! the machine's cores, which the simulation keeps busy anyway.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::time::{Duration, Instant};

use crate::error::LabError;
use crate::mcap_float::nanos;
use crate::mcap_out::{McapOptions, McapStats, RunFile, RunHead, check_options};
use crate::run::{
    Expected, LENDER_FAILED, RunSummary, SharedExpected, Sink, Tick, Variant, shares_expected,
};
use crate::sample_loop::sample_fields;
use eft_io::output::AtomicFile;
use eft_io::record::Record;

/// Rows a run hands to the writer at once: few enough messages to keep the queue small
/// (2048 rows of one mass are 240 KB), enough that the hand-over costs nothing per row.
pub const BATCH_ROWS: usize = 2048;

/// Batches a run may have queued ahead of the writer before it waits.
pub const QUEUE: usize = 4;

/// What [`run_into`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// Each run's summary, in the variants' order.
    pub summaries: Vec<RunSummary>,
    /// The file written.
    pub stats: McapStats,
    /// Time the writer spent encoding, compressing and writing (s), most of it while the
    /// runs were simulated.
    pub writer_busy_s: f64,
    /// Time from the last run's last period to the file's end (s): what writing added to
    /// the runs (the summaries' metrics included).
    pub after_runs_s: f64,
}

/// Simulate `variants` on `record` and write them into `out` (see the module
/// documentation); `out` is left for the caller to commit with its other outputs.
pub fn run_into(
    out: &AtomicFile,
    record: &Record,
    variants: &[Variant],
    options: &McapOptions,
) -> Result<Written, LabError> {
    check_options(options)?;
    crate::mcap_out::check_topics(variants.iter().map(|v| v.name.as_str()))?;
    let heads: Vec<RunHead<'_>> = variants
        .iter()
        .map(|v| RunHead {
            variant: &v.name,
            config: &v.config,
            masses: v.config.masses(),
            rate_hz: v.config.controller.rate_hz,
        })
        .collect();
    let mut file = RunFile::open(out, record, &heads, &[], options, &[])?;
    // The variants of one true structure on one grid (the whole comparison set) hold one
    // expected displacement between them: the first keeps it for the others.
    let shared: Vec<SharedExpected> = variants.iter().map(|_| SharedExpected::default()).collect();
    let expected: Vec<Expected<'_>> = (0..variants.len())
        .map(|i| {
            let same = |j: &usize| shares_expected(&variants[i].config, &variants[*j].config);
            match (0..i).find(same) {
                Some(j) => Expected::Borrow(&shared[j]),
                None if (i + 1..variants.len()).any(|j| same(&j)) => Expected::Lend(&shared[i]),
                None => Expected::Own,
            }
        })
        .collect();
    let stored_command = crate::run::stored_command_periods(variants.len());
    // When the last run's loop ended (each run's rows set it at their end).
    let last_period = std::sync::Mutex::new(None);
    let (merged, results) = std::thread::scope(|scope| {
        let mut queues = Vec::with_capacity(variants.len());
        let mut handles = Vec::with_capacity(variants.len());
        for (i, v) in variants.iter().enumerate() {
            let (tx, rx) = sync_channel(QUEUE);
            // The row's time, then the message's values.
            let width = 1 + file.row_len(i);
            let rows = Rows {
                tx: Some(tx),
                batch: Vec::with_capacity(BATCH_ROWS * width),
                width,
                decimate: options.decimate,
                k: 0,
                ended: &last_period,
            };
            let expected = expected[i];
            handles.push(crate::stack::spawn_scoped(scope, "eft-run", move || {
                crate::dispatch::with_masses!(
                    v.config.masses(),
                    store run_n(record, &v.config, &v.name, rows, expected, stored_command)
                )
            })?);
            queues.push(Queue {
                rx,
                batch: Vec::new(),
                at: 0,
                width,
                done: false,
            });
        }
        let merged = merge(&mut file, &mut queues, options.decimate);
        // A run still stepping (the writer failed) stops at its next hand-over.
        drop(queues);
        let results: Vec<Result<RunSummary, LabError>> = handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect();
        Ok::<_, LabError>((merged, results))
    })?;
    // A run's own error first: the runs sharing its topic then wait for it in vain, which
    // the writer reports, and those borrowing its expected response report that. Then the
    // writer's: the runs it stopped only report that.
    let mut results = results;
    let own = results
        .iter()
        .position(|r| r.as_ref().is_err_and(|e| !is_consequence(e)));
    if let Some(Err(e)) = own.map(|i| results.swap_remove(i)) {
        return Err(e);
    }
    let merged = merged?;
    let summaries = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    let t0 = Instant::now();
    for (i, s) in summaries.iter().enumerate() {
        file.summary(i, serde_json::to_string(s).map_err(LabError::internal)?)?;
    }
    let (bytes, chunks, messages) = file.finish()?;
    let end = Instant::now();
    Ok(Written {
        summaries,
        stats: crate::mcap_out::stats(out.path(), bytes, messages, chunks),
        writer_busy_s: (merged.busy + (end - t0)).as_secs_f64(),
        after_runs_s: {
            let ended = last_period
                .into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            (end - ended.unwrap_or(merged.drained)).as_secs_f64()
        },
    })
}

/// One run on its thread: the summary run with its rows handed to the writer.
fn run_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &crate::config::LabConfig,
    variant: &str,
    mut rows: Rows<'_>,
    expected: Expected<'_>,
    stored: usize,
) -> Result<RunSummary, LabError> {
    crate::run::summary_run_with::<N, S>(record, config, variant, &mut rows, expected, stored)
}

/// The sink that hands a run's kept periods to the writer.
struct Rows<'a> {
    /// None once the loop has ended (the writer then sees the run's end).
    tx: Option<SyncSender<Vec<f64>>>,
    batch: Vec<f64>,
    width: usize,
    decimate: usize,
    /// The next period's index.
    k: usize,
    /// Set to the time the loop ended, if later than what it holds.
    ended: &'a std::sync::Mutex<Option<Instant>>,
}

/// What a run reports when the writer stopped taking its rows.
const WRITER_STOPPED: &str = "the MCAP writer stopped before the run ended";

fn writer_stopped() -> LabError {
    LabError::internal(WRITER_STOPPED)
}

/// Whether `e` only reports another's failure: the writer's, or the lending run's.
fn is_consequence(e: &LabError) -> bool {
    matches!(e, LabError::Internal(m) if m == WRITER_STOPPED || m == LENDER_FAILED)
}

impl Rows<'_> {
    fn send(&mut self) -> Result<(), LabError> {
        let full = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH_ROWS * self.width));
        match &self.tx {
            Some(tx) if tx.send(full).is_ok() => Ok(()),
            _ => Err(writer_stopped()),
        }
    }
}

impl<const N: usize> Sink<N> for Rows<'_> {
    fn bytes_per_period(&self) -> f64 {
        // At most QUEUE + 2 batches, whatever the run's length.
        0.0
    }

    #[inline]
    fn push(&mut self, t: &Tick<'_, N>) -> Result<(), LabError> {
        let (s, ag, x_exp, v_exp) = (t.s, t.ag(), t.x_exp, t.v_exp);
        let keep = self.k % self.decimate == 0;
        self.k += 1;
        if !keep {
            return Ok(());
        }
        // The message's order (`crate::mcap_out`): ground acceleration, each actuator's
        // fields (the sample's fields up to the force), each mass's motion and its
        // expected part.
        let fields = sample_fields(s);
        let (actuator, motion) = fields.split_at(crate::mcap_out::ACTUATOR.fields.len());
        self.batch.push(s.time);
        self.batch.push(ag);
        for i in 0..N {
            self.batch.extend(actuator.iter().map(|f| f[i]));
        }
        for i in 0..N {
            self.batch.extend(motion.iter().map(|f| f[i]));
            self.batch.push(x_exp[i]);
            self.batch.push(v_exp[i]);
        }
        if self.batch.len() >= BATCH_ROWS * self.width {
            self.send()?;
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), LabError> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.tx = None;
        let now = Instant::now();
        let mut ended = self
            .ended
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        *ended = Some(ended.map_or(now, |t: Instant| t.max(now)));
        Ok(())
    }
}

/// The writer's end of one run's queue.
struct Queue {
    rx: Receiver<Vec<f64>>,
    batch: Vec<f64>,
    /// Start of the next row in `batch`.
    at: usize,
    width: usize,
    done: bool,
}

impl Queue {
    /// The next row, waiting for the next batch when this one is used up (the wait is
    /// added to `waited`); None once the run has ended.
    fn head(&mut self, waited: &mut Duration) -> Option<&[f64]> {
        while self.at + self.width > self.batch.len() {
            if self.done {
                return None;
            }
            let t0 = Instant::now();
            match self.rx.recv() {
                Ok(b) => (self.batch, self.at) = (b, 0),
                Err(_) => self.done = true,
            }
            *waited += t0.elapsed();
        }
        Some(&self.batch[self.at..self.at + self.width])
    }
}

/// What [`merge`] wrote.
struct Merged {
    busy: Duration,
    /// When the last row was written.
    drained: Instant,
}

/// Write every run's rows in log-time order (ties in run order) until all have ended.
fn merge(
    file: &mut RunFile<'_>,
    queues: &mut [Queue],
    decimate: usize,
) -> Result<Merged, LabError> {
    let start = Instant::now();
    let mut waited = Duration::ZERO;
    let mut next = vec![0usize; queues.len()];
    loop {
        let mut best: Option<(usize, u64)> = None;
        for (i, q) in queues.iter_mut().enumerate() {
            if let Some(row) = q.head(&mut waited) {
                let t = nanos(row[0]).ok_or_else(|| {
                    LabError::internal(format!(
                        "time {} s at sample {} is not a valid MCAP time",
                        row[0], next[i]
                    ))
                })?;
                if best.is_none_or(|(_, b)| t < b) {
                    best = Some((i, t));
                }
            }
        }
        let Some((i, log_time)) = best else { break };
        let q = &mut queues[i];
        let row = &q.batch[q.at + 1..q.at + q.width];
        file.period_row(i, next[i], log_time, row)?;
        q.at += q.width;
        next[i] = next[i].saturating_add(decimate);
    }
    let drained = Instant::now();
    Ok(Merged {
        busy: (drained - start).saturating_sub(waited),
        drained,
    })
}
