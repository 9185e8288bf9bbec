//! The paced real-time loop behind `eft rt`: a simulation (or the controller alone) run
//! against a periodic clock, measuring what a real-time controller would see.
//!
//! Each period sleeps to an absolute deadline (`clock_nanosleep` with `TIMER_ABSTIME` on
//! CLOCK_MONOTONIC), does one period of work, and records its wake-up latency (wake −
//! deadline) and compute time into arrays allocated before the loop. Where the OS permits,
//! the loop thread runs under SCHED_FIFO with all memory locked; otherwise it says so in a
//! warning and carries on. The loop never allocates and never does I/O: each period's
//! samples leave it through a wait-free [`ring`] to a writer thread, which may write them
//! to a CSV file (atomically).

/// The operating-system calls: Linux's absolute-deadline sleeps and real-time scheduling,
/// or std's portable clock elsewhere.
#[cfg_attr(target_os = "linux", path = "os_linux.rs")]
#[cfg_attr(not(target_os = "linux"), path = "os_portable.rs")]
mod os;

/// The portable calls, compiled and tested on Linux too so they cannot rot unseen.
#[cfg(all(test, target_os = "linux"))]
#[path = "os_portable.rs"]
mod os_portable;

#[cfg(all(test, target_os = "linux"))]
mod os_portable_tests {
    use super::os_portable as os;

    #[test]
    fn the_portable_clock_sleeps_to_its_deadline_and_refuses_real_time_calls() {
        let start = os::now_ns();
        os::sleep_until(start + 2_000_000);
        let waited = os::now_ns() - start;
        assert!(waited >= 2_000_000, "woke after {waited} ns of 2 ms");
        assert_eq!(
            os::set_fifo(50).unwrap_err().kind(),
            std::io::ErrorKind::Unsupported
        );
        assert_eq!(
            os::lock_memory().unwrap_err().kind(),
            std::io::ErrorKind::Unsupported
        );
        os::unlock_memory();
        os::set_normal();
    }
}
pub mod ring;
pub mod stats;

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Serialize;

use eft_core::{Command, Controller, ControllerInput};
use eft_io::output::AtomicFile;
use eft_io::record::Record;
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::sample_loop::{SAMPLE_FIELDS, row_len};
use eft_lab::setup::Setup;
use stats::Percentiles;

/// What runs in each period.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// One controller period of the whole closed-loop simulation.
    Simulation,
    /// The controller alone, on synthetic measurements.
    ControllerOnly,
}

/// How to pace the loop.
#[derive(Clone, Debug, PartialEq)]
pub struct RtOptions {
    /// What runs in each period.
    pub mode: Mode,
    /// Run for this long (s); the loop runs `round(rate × duration)` periods.
    pub duration_s: f64,
    /// SCHED_FIFO priority to ask for (1-99); None runs under the normal scheduler.
    pub fifo_priority: Option<i32>,
    /// Whether to try mlockall.
    pub lock_memory: bool,
    /// Records the ring to the writer thread holds.
    pub ring_capacity: usize,
    /// Write the per-period samples to this CSV file.
    pub out: Option<PathBuf>,
    /// Overwrite an existing output.
    pub overwrite: bool,
}

impl Default for RtOptions {
    fn default() -> Self {
        RtOptions {
            mode: Mode::Simulation,
            duration_s: 10.0,
            fifo_priority: Some(80),
            lock_memory: true,
            // Two seconds at 4096 Hz: the writer would have to stall that long to drop.
            ring_capacity: 8192,
            out: None,
            overwrite: false,
        }
    }
}

/// The measurements of one paced run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RtReport {
    /// What ran in each period.
    pub mode: Mode,
    /// Masses (and actuators) simulated.
    pub masses: usize,
    /// Loop rate (Hz), the controller rate of the configuration.
    pub rate_hz: f64,
    /// Period (ns).
    pub period_ns: u64,
    /// Requested duration (s).
    pub duration_s: f64,
    /// Periods run.
    pub periods: u64,
    /// Whether the loop thread ran under SCHED_FIFO.
    pub sched_fifo: bool,
    /// Whether mlockall succeeded.
    pub memory_locked: bool,
    /// What could not be set up (each a one-line message).
    pub warnings: Vec<String>,
    /// Time from wake-up to the end of the period's work (ns).
    pub compute_ns: Percentiles,
    /// Wake-up time minus the deadline (ns).
    pub wake_latency_ns: Percentiles,
    /// Periods whose work ended after the next deadline.
    pub deadline_misses: u64,
    /// Records the ring holds.
    pub ring_capacity: usize,
    /// Records the writer thread received.
    pub samples_streamed: u64,
    /// Records dropped because the ring was full.
    pub samples_dropped: u64,
    /// The CSV file written, if any.
    pub out: Option<String>,
}

impl RtReport {
    /// The report as a table for the terminal (times in µs).
    pub fn table(&self) -> String {
        let us = |ns: u64| ns as f64 / 1000.0;
        let row = |name: &str, p: &Percentiles| {
            format!(
                "{name:<14}{:>10.2}{:>10.2}{:>10.2}{:>10.2}\n",
                us(p.p50),
                us(p.p99),
                us(p.p99_99),
                us(p.max)
            )
        };
        let mode = match self.mode {
            Mode::Simulation => "simulation",
            Mode::ControllerOnly => "controller only",
        };
        let yes = |b: bool| if b { "yes" } else { "no" };
        let mut s = format!(
            "rt      {mode}, {} mass(es), {} Hz (period {:.1} us), {} s, {} periods\n",
            self.masses,
            self.rate_hz,
            us(self.period_ns),
            self.duration_s,
            self.periods
        );
        s += &format!(
            "os      SCHED_FIFO {}, mlockall {}\n\n",
            yes(self.sched_fifo),
            yes(self.memory_locked)
        );
        s += &format!(
            "{:<14}{:>10}{:>10}{:>10}{:>10}\n",
            "us", "p50", "p99", "p99.99", "max"
        );
        s += &row("compute", &self.compute_ns);
        s += &row("wake latency", &self.wake_latency_ns);
        s += &format!(
            "\ndeadline misses {} of {}\nstream  {} samples, {} dropped (ring of {})\n",
            self.deadline_misses,
            self.periods,
            self.samples_streamed,
            self.samples_dropped,
            self.ring_capacity
        );
        if let Some(out) = &self.out {
            s += &format!("out     {out}\n");
        }
        s
    }
}

/// Values in front of the body's own in every streamed record: period index, wake-up
/// latency (ns) and compute time (ns).
const TIMING_COLUMNS: [&str; 3] = ["period", "wake_latency_ns", "compute_ns"];

/// Deepest ring the writer thread may be given (records): 16 s at 65 kHz.
pub const MAX_RING: usize = 1 << 20;

/// Run `config` on `record` paced in real time at the configured controller rate.
pub fn run(record: &Record, config: &LabConfig, options: &RtOptions) -> Result<RtReport, LabError> {
    eft_lab::config::validate(config)?;
    if options.ring_capacity > MAX_RING {
        return Err(LabError::field(
            "ring",
            format!(
                "{} records; at most {MAX_RING} (the writer drains the ring every period, so \
                 a deeper ring only holds memory)",
                options.ring_capacity
            ),
        ));
    }
    let periods = periods_of(config, options)?;
    // On a thread of its own (the loop turns it SCHED_FIFO), where the dispatch below
    // then runs inline.
    eft_lab::stack::on_own_simulation_thread(|| match options.mode {
        Mode::Simulation => simulate(record, config, options, periods),
        Mode::ControllerOnly => {
            eft_lab::with_masses!(
                config.masses(),
                controller_only(record, config, options, periods)
            )
        }
    })
}

/// The periods `options` pace at the configured rate, or the field that is wrong.
fn periods_of(config: &LabConfig, options: &RtOptions) -> Result<usize, LabError> {
    let rate = config.controller.rate_hz;
    let duration = options.duration_s;
    if !(duration.is_finite() && duration > 0.0) {
        return Err(LabError::field(
            "duration",
            format!("{duration} s; expected a duration > 0 s"),
        ));
    }
    if !(rate.is_finite() && rate > 0.0) {
        return Err(LabError::field(
            "controller.rate_hz",
            format!("{rate} Hz; expected a rate > 0 Hz"),
        ));
    }
    let periods = (rate * duration).round() as usize;
    if periods == 0 {
        return Err(LabError::field(
            "duration",
            format!("{duration} s is shorter than one period at {rate} Hz"),
        ));
    }
    Ok(periods)
}

/// The closed loop paced, as `run::run` simulates it: the expected response at the
/// controller rate, computed before the test, covering every period paced. Stepped
/// through eft-lab's [`SampleLoop`], so no simulation is compiled in this crate.
fn simulate(
    record: &Record,
    config: &LabConfig,
    options: &RtOptions,
    periods: usize,
) -> Result<RtReport, LabError> {
    let n = config.masses();
    const STREAMED: [&str; 5] = ["force_cmd", "force", "x", "v", "drive_volts"];
    let mut names = vec!["time_s".to_string()];
    for i in 0..n {
        for name in STREAMED {
            names.push(format!("{name}_{i}"));
        }
    }
    // Where each streamed value sits in a sample row.
    let field = |name: &str| SAMPLE_FIELDS.iter().position(|f| *f == name).unwrap_or(0);
    let picks: Vec<usize> = (0..n)
        .flat_map(|i| STREAMED.map(|name| 1 + field(name) * n + i))
        .collect();
    let mut row = vec![0.0; row_len(n)];
    let mut report = None;
    eft_lab::sample_loop::drive(config, record, periods + 1, &mut |sim| {
        let mut body = |out: &mut [f64]| -> Result<(), LabError> {
            sim.step_row(&mut row)?;
            out[0] = row[0];
            for (o, &k) in out[1..].iter_mut().zip(&picks) {
                *o = row[k];
            }
            Ok(())
        };
        report = Some(pace(
            options,
            n,
            config.controller.rate_hz,
            periods,
            &names,
            &mut body,
        )?);
        Ok(())
    })?;
    report.ok_or_else(|| LabError::internal("the paced loop returned no report"))
}

/// The controller alone paced on synthetic measurements, with exactly the simulation's
/// controllers: the same leads, predictors and feedforward (`Config::controller` sets
/// them).
fn controller_only<const N: usize>(
    record: &Record,
    config: &LabConfig,
    options: &RtOptions,
    periods: usize,
) -> Result<RtReport, LabError> {
    let setup = Setup::<N>::with_periods(config, record, periods + 1)?;
    let (cfg, dt) = (&setup.config, setup.period);
    let command = setup.command()?;
    let mut ctrl = Vec::with_capacity(N);
    for i in 0..N {
        ctrl.push(cfg.controller(i).map_err(LabError::core)?);
    }
    let (s1, s2) = ctrl.first().map_or((0.0, 0.0), Controller::window);
    let mut synth = SyntheticMeasurements::<N>::new(cfg, dt);
    let mut names = vec!["time_s".to_string()];
    for i in 0..N {
        for name in ["force_cmd", "correction_volts", "drive_volts"] {
            names.push(format!("{name}_{i}"));
        }
    }
    let mut k = 0_u64;
    let body = |out: &mut [f64]| -> Result<(), LabError> {
        let t = k as f64 * dt;
        k += 1;
        let c = command.sample(t);
        let window = [command.sample(t + s1), command.sample(t + s2)];
        out[0] = t;
        for i in 0..N {
            let inp = synth
                .input(i, &c.force, &c.force_rate)
                .looking_ahead(&window, i);
            let o = ctrl[i].update(&inp);
            let row = &mut out[1 + 3 * i..4 + 3 * i];
            row[0] = inp.force_cmd;
            row[1] = o.correction_volts;
            row[2] = o.drive_volts;
        }
        synth.advance();
        Ok(())
    };
    pace(
        options,
        N,
        config.controller.rate_hz,
        periods,
        &names,
        &mut { body },
    )
}

/// Measurements for the controller alone: the load cell follows the command through the
/// force-loop lag a/(s+a), and each mass moves as a sine at the first natural frequency
/// with 0.1 m/s amplitude (advanced by rotation, so no libm call per period).
struct SyntheticMeasurements<const N: usize> {
    force: [f64; N],
    /// exp(-a T) per actuator.
    decay: [f64; N],
    /// (sin, cos) of omega t.
    phase: (f64, f64),
    /// (sin, cos) of omega T.
    turn: (f64, f64),
    omega: f64,
}

impl<const N: usize> SyntheticMeasurements<N> {
    fn new(cfg: &eft_core::Config<N>, dt: f64) -> Self {
        let omega = cfg.plant.structure.natural_frequencies()[0];
        let mut decay = [0.0; N];
        for (d, c) in decay.iter_mut().zip(&cfg.controllers) {
            *d = (-c.loop_pole() * dt).exp();
        }
        SyntheticMeasurements {
            force: [0.0; N],
            decay,
            phase: (0.0, 1.0),
            turn: ((omega * dt).sin(), (omega * dt).cos()),
            omega,
        }
    }

    fn input(&mut self, i: usize, f: &[f64; N], df: &[f64; N]) -> ControllerInput {
        self.force[i] = f[i] + self.decay[i] * (self.force[i] - f[i]);
        let (s, c) = self.phase;
        ControllerInput {
            force_cmd: f[i],
            force_cmd_rate: df[i],
            expected_velocity: 0.1 * s,
            expected_acceleration: 0.1 * self.omega * c,
            force: self.force[i],
            displacement: -0.1 / self.omega * c,
            velocity: 0.1 * s,
            acceleration: 0.1 * self.omega * c,
            ..ControllerInput::default()
        }
    }

    fn advance(&mut self) {
        let (s, c) = self.phase;
        let (ts, tc) = self.turn;
        self.phase = (s * tc + c * ts, c * tc - s * ts);
    }
}

/// The paced loop: `periods` periods of `body`, which writes its values into the slice it
/// is given (after the timing columns), each streamed to the writer thread.
// `body` is a trait object so the loop, its threads and its writer are compiled once, not
// once per mass count and mode (that halved eft-rt's release build); one indirect call per
// period costs nanoseconds against a period of hundreds of microseconds.
fn pace(
    options: &RtOptions,
    masses: usize,
    rate: f64,
    periods: usize,
    names: &[String],
    body: &mut dyn FnMut(&mut [f64]) -> Result<(), LabError>,
) -> Result<RtReport, LabError> {
    let period_ns = (1e9 / rate).round() as u64;
    let width = TIMING_COLUMNS.len() + names.len();
    let mut header: Vec<&str> = TIMING_COLUMNS.to_vec();
    header.extend(names.iter().map(String::as_str));
    let file = match &options.out {
        Some(path) => Some(AtomicFile::create(path, options.overwrite)?),
        None => None,
    };
    // Written with a value, not zeros, so every page is touched now and not by the loop.
    let mut compute = vec![u64::MAX; periods];
    let mut latency = vec![u64::MAX; periods];
    let mut values = vec![0.0; width];
    let (mut producer, consumer) = ring::ring(options.ring_capacity, width);
    let mut warnings = Vec::new();
    let mut misses = 0_u64;

    let (loop_result, writer_result, sched_fifo, memory_locked) = std::thread::scope(|scope| {
        // Spawned before the loop thread turns real-time, so it stays under the normal
        // scheduler and cannot preempt the loop.
        let writer = scope.spawn(|| write_samples(consumer, file, &header));
        let memory_locked = options.lock_memory
            && match os::lock_memory() {
                Ok(()) => true,
                Err(e) => {
                    warnings.push(format!("mlockall failed ({e}); memory not locked"));
                    false
                }
            };
        let sched_fifo = match options.fifo_priority {
            Some(p) => match os::set_fifo(p) {
                Ok(()) => true,
                Err(e) => {
                    warnings.push(format!(
                        "SCHED_FIFO {p} refused ({e}); running under the normal scheduler"
                    ));
                    false
                }
            },
            None => false,
        };
        let mut loop_result = Ok(());
        // Deadline k is start + (k + 1) T, rounded from the exact period (1/4096 s is not
        // a whole number of ns), so the grid does not drift.
        let start = os::now_ns();
        let period_exact = 1e9 / rate;
        let deadline_of = |k: usize| start + ((k + 1) as f64 * period_exact).round() as u64;
        for k in 0..periods {
            let deadline = deadline_of(k);
            os::sleep_until(deadline);
            let wake = os::now_ns();
            if let Err(e) = body(&mut values[TIMING_COLUMNS.len()..]) {
                loop_result = Err(e);
                break;
            }
            let done = os::now_ns();
            let late = wake.saturating_sub(deadline);
            let took = done - wake;
            latency[k] = late;
            compute[k] = took;
            if done > deadline_of(k + 1) {
                misses += 1;
            }
            values[0] = k as f64;
            values[1] = late as f64;
            values[2] = took as f64;
            producer.push(&values);
        }
        if sched_fifo {
            os::set_normal();
        }
        if memory_locked {
            os::unlock_memory();
        }
        let dropped = producer.dropped();
        drop(producer);
        let writer_result = writer
            .join()
            .unwrap_or_else(|_| Err(LabError::internal("the sample writer panicked")));
        (
            loop_result,
            writer_result.map(|n| (n, dropped)),
            sched_fifo,
            memory_locked,
        )
    });
    loop_result?;
    let (streamed, dropped) = writer_result?;
    Ok(RtReport {
        mode: options.mode,
        masses,
        rate_hz: rate,
        period_ns,
        duration_s: options.duration_s,
        periods: periods as u64,
        sched_fifo,
        memory_locked,
        warnings,
        compute_ns: Percentiles::of(&mut compute),
        wake_latency_ns: Percentiles::of(&mut latency),
        deadline_misses: misses,
        ring_capacity: options.ring_capacity.max(1),
        samples_streamed: streamed,
        samples_dropped: dropped,
        out: options.out.as_deref().map(|p| p.display().to_string()),
    })
}

/// The writer thread: drain the ring until the producer is gone, writing each record as
/// a CSV row when there is a file. Returns the records received.
fn write_samples(
    mut consumer: ring::Consumer,
    file: Option<AtomicFile>,
    header: &[&str],
) -> Result<u64, LabError> {
    let path = file.as_ref().map(|f| f.path().to_path_buf());
    let io_err = |e| LabError::io(path.as_deref().unwrap_or(Path::new("")), e);
    let mut row = vec![0.0; consumer.width()];
    let mut received = 0_u64;
    let mut error: Option<std::io::Error> = None;
    {
        let mut writer = file.as_ref().map(|f| BufWriter::new(f.file()));
        if let Some(w) = writer.as_mut() {
            if let Err(e) = writeln!(w, "{}", header.join(",")) {
                error = Some(e);
            }
        }
        loop {
            // Read the flag before draining: every record pushed before it was set is
            // then visible to the pops that follow.
            let closed = consumer.is_closed();
            while consumer.pop(&mut row) {
                received += 1;
                if let (Some(w), None) = (writer.as_mut(), &error) {
                    if let Err(e) = write_row(w, &row) {
                        error = Some(e);
                    }
                }
            }
            if closed {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if let (Some(w), None) = (writer, &error) {
            if let Err(e) = w.into_inner() {
                error = Some(e.into_error());
            }
        }
    }
    if let Some(e) = error {
        return Err(io_err(e));
    }
    if let Some(f) = file {
        f.commit()?;
    }
    Ok(received)
}

/// One CSV row: integers for the timing columns, shortest round-trip text for the rest.
fn write_row(w: &mut impl Write, row: &[f64]) -> std::io::Result<()> {
    for (j, v) in row.iter().enumerate() {
        if j > 0 {
            w.write_all(b",")?;
        }
        if j < TIMING_COLUMNS.len() {
            write!(w, "{}", *v as u64)?;
        } else {
            write!(w, "{v}")?;
        }
    }
    w.write_all(b"\n")
}
