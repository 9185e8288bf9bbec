//! One run of the closed loop on a record, its signals, and its summary; and the default
//! comparison set (no correction, linear correction, best available).

use serde::{Deserialize, Serialize};

use crate::config::{LabConfig, PredictionChoice};
use crate::error::LabError;
use crate::metrics::{RthsCriteria, Samples, Tracking, band_amplitude_ratio_of, tracking_of};
use crate::setup::Setup;
use eft_core::{Correction, Timing, VelocitySource};
use eft_io::record::Record;

/// Masses the std layer can simulate (the core is generic over a compile-time N, and each
/// count is compiled at every dispatch site): every count a lab's actuators can make up
/// to 10, then 12 and 20 for studies of taller buildings. Each count costs eft-lab's
/// release build CPU time, the large ones most (its arrays are unrolled): 50 masses cost
/// 24 s of its 124 s (`touch crates/eft-lab/src/lib.rs; time cargo build --release -p
/// eft-lab`, docs/testing.md), a tenth of a fresh clone's first build, so 50 was dropped.
/// eft-core itself takes any N.
pub const SUPPORTED_MASSES: &[usize] = &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 20];

/// A struct of named signals, declared once: its fields, their names in field order
/// (`NAMES`, the Python and table names) and conversions to and from columns in that order.
macro_rules! signal_set {
    ($(#[$m:meta])* $name:ident { $($(#[$fm:meta])* $field:ident),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct $name {
            $($(#[$fm])* pub $field: Vec<f64>,)+
        }

        impl $name {
            /// The signals' names, in field order.
            pub const NAMES: &'static [&'static str] = &[$(stringify!($field)),+];

            /// The signals as borrowed columns, in [`Self::NAMES`]' order.
            pub fn columns(&self) -> Vec<&[f64]> {
                vec![$(&self.$field),+]
            }

            /// The signals as columns, in [`Self::NAMES`]' order.
            pub fn into_columns(self) -> Vec<Vec<f64>> {
                vec![$(self.$field),+]
            }

            /// The signals from columns in [`Self::NAMES`]' order; `None` for too few.
            pub fn from_columns(columns: Vec<Vec<f64>>) -> Option<Self> {
                let mut it = columns.into_iter();
                Some($name { $($field: it.next()?,)+ })
            }
        }
    };
}

signal_set!(
    /// Signals of one actuator, one value per controller sample.
    ActuatorSignals {
        /// Command force f_cmd (N).
        force_cmd,
        /// Command volts Vc (V).
        command_volts,
        /// Correction volts Vvfc (V).
        correction_volts,
        /// Force feedback volts CF F (V).
        feedback_volts,
        /// Drive volts Ve applied to the valve: command + correction - feedback (V).
        drive_volts,
        /// Spool opening alpha (1 = fully open).
        spool,
        /// Flow into the actuator (m^3/s).
        flow,
        /// Load pressure (Pa).
        pressure,
        /// Actuator force (N).
        force,
    }
);

signal_set!(
    /// Signals of one mass.
    MassSignals {
        /// Displacement relative to the ground (m).
        x,
        /// Velocity (m/s).
        v,
        /// Acceleration (m/s^2).
        a,
        /// Expected displacement: the base-excited structure (m).
        x_expected,
        /// Expected velocity (m/s).
        v_expected,
    }
);

/// Every signal of a run, sampled at the controller rate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signals {
    /// Sample interval (s).
    pub dt: f64,
    /// Time of each sample (s).
    pub time: Vec<f64>,
    /// Ground acceleration at each sample (m/s^2).
    pub ground_accel: Vec<f64>,
    /// Per actuator.
    pub actuators: Vec<ActuatorSignals>,
    /// Per mass.
    pub masses: Vec<MassSignals>,
    /// Whether the interlock had tripped at each sample.
    pub tripped: Vec<bool>,
}

/// The interlock trip of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TripSummary {
    /// The limit that tripped, written as its name ("force", "stroke", ...).
    #[serde(with = "crate::config::choice")]
    pub limit: eft_core::Limit,
    /// Actuator (0-based).
    pub actuator: usize,
    /// Time of the trip (s).
    pub time_s: f64,
    /// The value that tripped it (SI).
    pub value: f64,
    /// The limit (SI).
    pub threshold: f64,
}

/// Peaks of one actuator and its mass after an interlock trip, kept apart from the tracking
/// metrics and peaks, which stop at the trip.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PostTripPeaks {
    /// Peak |F| (N).
    pub peak_force_n: f64,
    /// Peak |p| (Pa).
    pub peak_pressure_pa: f64,
    /// Peak |v| (m/s).
    pub peak_velocity_m_per_s: f64,
    /// Peak |x| (m).
    pub peak_displacement_m: f64,
}

/// The numbers of one actuator and its mass: tracking metrics and peaks up to an interlock
/// trip (over the whole run without one), and the peaks after it apart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActuatorSummary {
    /// Force F against the command f_cmd.
    pub force: Tracking,
    /// Displacement x against the expected x.
    pub displacement: Tracking,
    /// The real-time hybrid simulation benchmark's J1-J3 of F against f_cmd.
    #[serde(default)]
    pub rths_force: RthsCriteria,
    /// The benchmark's J1-J3 of x against the expected x.
    #[serde(default)]
    pub rths_displacement: RthsCriteria,
    /// Fourier amplitude ratio F / f_cmd over fn +- 10 % (fn the first mode).
    pub fourier_ratio_near_fn: f64,
    /// Peak |F| (N).
    pub peak_force_n: f64,
    /// A ps (N).
    pub force_capacity_n: f64,
    /// Peak |v| (m/s).
    pub peak_velocity_m_per_s: f64,
    /// q_max / A (m/s).
    pub velocity_capacity_m_per_s: f64,
    /// Peak |q| (m^3/s).
    pub peak_flow_m3_per_s: f64,
    /// q_max (m^3/s).
    pub flow_capacity_m3_per_s: f64,
    /// Peak |alpha|.
    pub peak_spool: f64,
    /// Peak |x| (m).
    pub peak_displacement_m: f64,
    /// Peak |expected x| (m).
    pub peak_expected_displacement_m: f64,
    /// Peaks after the interlock trip, if one happened (absent from the JSON otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub post_trip: Option<PostTripPeaks>,
}

/// The summary of one run (one variant).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Variant name.
    pub variant: String,
    /// Correction, prediction, feedforward, timing, rate in words.
    pub description: String,
    /// Controller periods simulated.
    pub steps: usize,
    /// Controller rate (Hz).
    pub rate_hz: f64,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// First natural frequency (Hz).
    pub natural_frequency_hz: f64,
    /// Whether the precomputed propagator integrated the plant.
    pub propagator: bool,
    /// Fastest eigenvalue magnitude found by the stability check (1/s).
    pub fastest_eigenvalue_per_s: f64,
    /// Per actuator.
    pub actuators: Vec<ActuatorSummary>,
    /// The interlock trip, if any.
    pub interlock: Option<TripSummary>,
}

/// A finished run: signals and summary.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutput {
    /// Its summary.
    pub summary: RunSummary,
    /// Its signals.
    pub signals: Signals,
}

/// One named configuration of a comparison set.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Name (also its field in the MCAP messages).
    pub name: String,
    /// Its configuration.
    pub config: LabConfig,
}

/// The default comparison: no correction, linear correction, and the best available mode
/// (the correction that matches the valve's flow law, with prediction and feedforward).
pub fn comparison_set(base: &LabConfig) -> Vec<Variant> {
    let with = |correction: Correction, prediction: PredictionChoice, feedforward: bool| {
        let mut c = base.clone();
        c.controller.correction = correction;
        c.controller.prediction = prediction;
        c.controller.feedforward = feedforward;
        c
    };
    let best = Correction::matching(base.valve.flow);
    vec![
        Variant {
            name: "no-correction".into(),
            config: with(Correction::None, PredictionChoice::None, false),
        },
        Variant {
            name: "linear".into(),
            config: with(Correction::Linear, PredictionChoice::None, false),
        },
        Variant {
            name: "best".into(),
            config: with(best, PredictionChoice::BEST, true),
        },
    ]
}

fn describe(c: &LabConfig) -> String {
    let k = &c.controller;
    let mut parts = vec![format!("{} {} Hz", k.timing, k.rate_hz)];
    if k.timing != Timing::Analog {
        parts.push(format!("delay {}", k.delay_periods));
    }
    parts.push(format!("correction {}", k.correction));
    if k.correction != Correction::None && k.velocity_source != VelocitySource::Measured {
        parts.push(k.velocity_source.to_string());
    }
    if k.prediction != PredictionChoice::None {
        parts.push(format!("{} prediction", k.prediction));
    }
    if k.force_loop_multiple > 1 {
        parts.push(format!("force loop x{}", k.force_loop_multiple));
    }
    if k.feedforward {
        parts.push("feedforward".into());
    }
    parts.push(format!("valve {} {}", c.valve.preset, c.valve.flow));
    parts.join(", ")
}

/// Run every variant on `record`, in parallel; the results do not depend on the thread
/// count (each run is independent and deterministic).
pub fn run_all(record: &Record, variants: &[Variant]) -> Result<Vec<RunOutput>, LabError> {
    use rayon::prelude::*;
    variants
        .par_iter()
        .map(|v| run(record, &v.config, &v.name))
        .collect()
}

/// [`run_summary`] of every variant, in parallel (each on its own, so the results do not
/// depend on the thread count): the comparison set when no signal is written. Several,
/// side by side, recompute the command of runs over [`STORED_COMMAND_PERIODS`].
pub fn summary_all(record: &Record, variants: &[Variant]) -> Result<Vec<RunSummary>, LabError> {
    use rayon::prelude::*;
    let stored = stored_command_periods(variants.len());
    variants
        .par_iter()
        .map(|v| summary_storing(record, &v.config, &v.name, stored))
        .collect()
}

/// The longest run whose force command each of `runs` runs side by side stores: all of
/// them alone, up to [`STORED_COMMAND_PERIODS`] among several.
pub(crate) fn stored_command_periods(runs: usize) -> usize {
    if runs > 1 {
        STORED_COMMAND_PERIODS
    } else {
        usize::MAX
    }
}

/// Most memory one in-memory run may hold for its signals and expected responses (bytes,
/// 4 GiB): beyond it a run is refused before it allocates, pointing to `--stream`, whose
/// memory does not grow with the run.
pub const MAX_RUN_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;

/// Bytes a run of `periods` controller periods and `n` masses holds: 13 signals per
/// actuator and mass, time, ground acceleration and the trip flag, and the controller's
/// and the true structure's expected responses (2 x 3 values per mass).
fn run_bytes(periods: usize, n: usize) -> f64 {
    let per_mass = (ActuatorSignals::NAMES.len() + MassSignals::NAMES.len() + 6) as f64;
    periods as f64 * (8.0 * (per_mass * n as f64 + 2.0) + 1.0)
}

/// Refuse a run of `periods` periods of `n` masses whose sink, holding `per_period`
/// bytes a period, would not fit [`MAX_RUN_BYTES`].
fn check_memory(periods: usize, n: usize, per_period: f64) -> Result<(), LabError> {
    let bytes = periods as f64 * per_period;
    if bytes > MAX_RUN_BYTES {
        return Err(LabError::field(
            "controller.rate_hz",
            format!(
                "{periods} periods of {n} mass(es) would hold {:.1} GB of signals in memory \
                 (at most {:.1} GB per run); stream it to MCAP instead, whose memory does \
                 not grow with the run, or lower the rate or shorten the record",
                bytes / 1e9,
                MAX_RUN_BYTES / 1e9
            ),
        ));
    }
    Ok(())
}

/// The first natural frequency of `cfg`'s structure (Hz).
fn first_frequency_hz<const N: usize>(cfg: &eft_core::Config<N>) -> f64 {
    cfg.plant.structure.natural_frequencies()[0] / (2.0 * std::f64::consts::PI)
}

/// Peaks of one actuator and its mass up to an interlock trip (over the whole run without
/// one): what the summary reads besides the tracked signals.
#[derive(Clone, Copy, Debug, Default)]
struct Peaks {
    force: f64,
    velocity: f64,
    flow: f64,
    spool: f64,
    x: f64,
    x_expected: f64,
}

/// What the summary of one actuator reads: the tracked signals up to the trip, the peaks up
/// to it and the peaks after it.
struct Tracked<'a> {
    force: &'a [f64],
    x: &'a [f64],
    x_expected: &'a [f64],
    peaks: Peaks,
    post_trip: Option<PostTripPeaks>,
}

/// `max |v|` over `v`, folded from 0 in index order (the running peaks of
/// [`SummarySink`] fold the same values in the same order, so they are equal bit for bit).
fn peak(v: &[f64]) -> f64 {
    v.iter().map(|x| x.abs()).fold(0.0, f64::max)
}

/// Each actuator's tracking metrics and peaks over `sig` (sample interval `dt`) up to the
/// first tripped sample, and its peaks from there on apart.
fn actuator_summaries<const N: usize>(
    cfg: &eft_core::Config<N>,
    sig: &Signals,
    dt: f64,
    fn_hz: f64,
) -> Vec<ActuatorSummary> {
    // The tracking stops where the interlock tripped: after it the valves shut down and
    // nothing follows the command.
    let trip = sig.tripped.iter().position(|&t| t);
    let cut = trip.unwrap_or(usize::MAX);
    fn upto(v: &[f64], cut: usize) -> &[f64] {
        &v[..cut.min(v.len())]
    }
    let after = |v: &Vec<f64>| peak(&v[cut.min(v.len())..]);
    let tracked = (0..N).map(|i| {
        let (a, m) = (&sig.actuators[i], &sig.masses[i]);
        Tracked {
            force: upto(&a.force, cut),
            x: upto(&m.x, cut),
            x_expected: upto(&m.x_expected, cut),
            peaks: Peaks {
                force: peak(upto(&a.force, cut)),
                velocity: peak(upto(&m.v, cut)),
                flow: peak(upto(&a.flow, cut)),
                spool: peak(upto(&a.spool, cut)),
                x: peak(upto(&m.x, cut)),
                x_expected: peak(upto(&m.x_expected, cut)),
            },
            post_trip: trip.map(|_| PostTripPeaks {
                peak_force_n: after(&a.force),
                peak_pressure_pa: after(&a.pressure),
                peak_velocity_m_per_s: after(&m.v),
                peak_displacement_m: after(&m.x),
            }),
        }
    });
    tracked
        .enumerate()
        .map(|(i, t)| {
            actuator_summary(
                cfg,
                i,
                &t,
                upto(&sig.actuators[i].force_cmd, cut),
                dt,
                fn_hz,
            )
        })
        .collect()
}

/// The summary of actuator `i` from what the run kept of it and its force command, stored
/// (`C = [f64]`) or recomputed ([`ForceCommand`]).
fn actuator_summary<const N: usize, C: Samples + ?Sized>(
    cfg: &eft_core::Config<N>,
    i: usize,
    t: &Tracked<'_>,
    force_cmd: &C,
    dt: f64,
    fn_hz: f64,
) -> ActuatorSummary {
    let act = &cfg.plant.actuators[i];
    let valve = &cfg.plant.valves[i];
    let force = tracking_of(t.force, force_cmd, dt, 0.1);
    let displacement = tracking_of(t.x, t.x_expected, dt, 0.1);
    ActuatorSummary {
        force,
        displacement,
        rths_force: RthsCriteria::from_tracking(&force, dt),
        rths_displacement: RthsCriteria::from_tracking(&displacement, dt),
        fourier_ratio_near_fn: band_amplitude_ratio_of(
            t.force,
            force_cmd,
            dt,
            0.9 * fn_hz,
            1.1 * fn_hz,
        ),
        peak_force_n: t.peaks.force,
        force_capacity_n: act.force_capacity(),
        peak_velocity_m_per_s: t.peaks.velocity,
        velocity_capacity_m_per_s: valve.q_max / act.area,
        peak_flow_m3_per_s: t.peaks.flow,
        flow_capacity_m3_per_s: valve.q_max,
        peak_spool: t.peaks.spool,
        peak_displacement_m: t.peaks.x,
        peak_expected_displacement_m: t.peaks.x_expected,
        post_trip: t.post_trip,
    }
}

/// The summary of a run of `config` from its stored `signals` (a streamed MCAP file, which
/// keeps peaks only): the metrics over the stored samples (every `decimate`-th period),
/// `steps` and `interlock` as the run reported them.
pub fn summary_of_signals(
    config: &LabConfig,
    variant: &str,
    signals: &Signals,
    steps: usize,
    interlock: Option<TripSummary>,
) -> Result<RunSummary, LabError> {
    crate::dispatch::with_masses!(
        config.masses(),
        store summary_n(config, variant, signals, steps, interlock)
    )
}

fn summary_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    config: &LabConfig,
    variant: &str,
    signals: &Signals,
    steps: usize,
    interlock: Option<TripSummary>,
) -> Result<RunSummary, LabError> {
    if signals.actuators.len() != N || signals.masses.len() != N {
        return Err(LabError::internal(format!(
            "{} actuators and {} masses stored for a {N}-mass configuration",
            signals.actuators.len(),
            signals.masses.len()
        )));
    }
    // The simulation of the configuration on rest, for its integrator and stability facts.
    let dt = crate::setup::controller_period(config.controller.rate_hz)?;
    let rest = [0.0; 2];
    let setup = Setup::<N>::on_samples(config, dt, &rest)?.with_expected()?;
    let sim = setup.simulation::<S>()?;
    let cfg = &setup.config;
    let fn_hz = first_frequency_hz(cfg);
    Ok(RunSummary {
        variant: variant.into(),
        description: describe(config),
        steps,
        rate_hz: cfg.clock.rate,
        duration_s: steps as f64 * dt,
        natural_frequency_hz: fn_hz,
        propagator: sim.uses_propagator(),
        fastest_eigenvalue_per_s: sim.fastest_eigenvalue(),
        actuators: actuator_summaries(cfg, signals, signals.dt, fn_hz),
        interlock,
    })
}

/// Run `config` on `record` for the record's duration.
pub fn run(record: &Record, config: &LabConfig, variant: &str) -> Result<RunOutput, LabError> {
    crate::dispatch::with_masses!(config.masses(), store run_n(record, config, variant))
}

/// [`run`]'s summary alone, bit for bit, for sweeps and studies that keep no signal: only
/// what the metrics read (force, displacement, expected displacement and force command per
/// actuator, up to a trip) is stored, in buffers this thread keeps for its next run, and
/// the peaks are kept running.
pub fn run_summary(
    record: &Record,
    config: &LabConfig,
    variant: &str,
) -> Result<RunSummary, LabError> {
    summary_storing(record, config, variant, usize::MAX)
}

/// [`run_summary`] reading the true structure's expected displacement from `shared`
/// ([`expected_displacement`] of a run that [`shares_expected`] with this one, on the same
/// record) instead of integrating it: the same summary, bit for bit.
pub(crate) fn run_summary_sharing(
    record: &Record,
    config: &LabConfig,
    variant: &str,
    shared: &SharedExpected,
) -> Result<RunSummary, LabError> {
    crate::dispatch::with_masses!(
        config.masses(),
        store summary_borrowing_n(record, config, variant, shared)
    )
}

fn summary_borrowing_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    variant: &str,
    shared: &SharedExpected,
) -> Result<RunSummary, LabError> {
    let expected = Expected::Borrow(shared);
    summary_run_with::<N, S>(record, config, variant, &mut NoTap, expected, usize::MAX)
}

/// The true structure's expected displacement of each mass at every period of a run of
/// `config` on `record`: [`Setup::true_stepper`], which [`run_loop`] integrates too.
pub(crate) fn expected_displacement(
    record: &Record,
    config: &LabConfig,
) -> Result<LentExpected, LabError> {
    crate::dispatch::with_masses!(config.masses(), expected_displacement_n(record, config))
}

fn expected_displacement_n<const N: usize>(
    record: &Record,
    config: &LabConfig,
) -> Result<LentExpected, LabError> {
    let setup = Setup::<N>::new(config, record)?;
    let periods = setup.periods;
    check_memory(periods, N, (8 * N) as f64)?;
    let mut truth = setup.true_stepper()?;
    let mut x = vec![Vec::new(); N];
    x.iter_mut().for_each(|v| crate::pages::reserve(v, periods));
    for _ in 0..periods {
        let (xe, _, _) = truth.next_sample();
        for (v, xe) in x.iter_mut().zip(xe) {
            v.push(xe);
        }
    }
    Ok(std::sync::Arc::new(x))
}

/// [`run_summary`], the force command stored for runs of up to `stored_command_periods`
/// periods (recomputed for longer ones).
fn summary_storing(
    record: &Record,
    config: &LabConfig,
    variant: &str,
    stored_command_periods: usize,
) -> Result<RunSummary, LabError> {
    crate::dispatch::with_masses!(
        config.masses(),
        store summary_run_n(record, config, variant, stored_command_periods)
    )
}

/// One controller period as the loop hands it to a [`Sink`]: the sample, the record, and
/// the true structure's expected displacement and velocity at the same instant.
pub(crate) struct Tick<'a, const N: usize> {
    pub(crate) s: &'a eft_core::Sample<N>,
    record: eft_core::Record<'a>,
    pub(crate) x_exp: &'a [f64; N],
    pub(crate) v_exp: &'a [f64; N],
}

impl<const N: usize> Tick<'_, N> {
    /// The record's ground acceleration at the sample (m/s^2), interpolated only for the
    /// sinks that keep it.
    #[inline]
    pub(crate) fn ag(&self) -> f64 {
        self.record.at(self.s.time)
    }
}

/// Where a run's loop puts each sample: every signal ([`Signals`]), what the summary
/// needs ([`SummarySink`]), or the rows of an MCAP file written during the run
/// (`crate::run_file`).
pub(crate) trait Sink<const N: usize> {
    /// Bytes this sink holds per controller period (for [`check_memory`]).
    fn bytes_per_period(&self) -> f64;

    /// Keep one period; an error stops the run (a sink whose reader has gone).
    fn push(&mut self, t: &Tick<'_, N>) -> Result<(), LabError>;

    /// The loop has ended: hand over what is held back.
    fn finish(&mut self) -> Result<(), LabError> {
        Ok(())
    }

    /// Whether it reads the tick's expected response before a trip (`tripped` false) or
    /// after it. Where no sink reads it the loop does not integrate it: a tick then
    /// carries NaN. A sink that reads it after a trip reads it before too.
    fn reads_expected(&self, _tripped: bool) -> bool {
        true
    }
}

/// Two sinks fed the same samples, the first before the second.
impl<const N: usize, A: Sink<N>, B: Sink<N>> Sink<N> for (&mut A, &mut B) {
    fn bytes_per_period(&self) -> f64 {
        self.0.bytes_per_period() + self.1.bytes_per_period()
    }

    #[inline]
    fn push(&mut self, t: &Tick<'_, N>) -> Result<(), LabError> {
        self.0.push(t)?;
        self.1.push(t)
    }

    fn finish(&mut self) -> Result<(), LabError> {
        self.0.finish()?;
        self.1.finish()
    }

    fn reads_expected(&self, tripped: bool) -> bool {
        self.0.reads_expected(tripped) || self.1.reads_expected(tripped)
    }
}

impl<const N: usize> Sink<N> for Signals {
    fn bytes_per_period(&self) -> f64 {
        run_bytes(1, N)
    }

    #[inline]
    fn push(&mut self, t: &Tick<'_, N>) -> Result<(), LabError> {
        let (s, ag, x_exp, v_exp) = (t.s, t.ag(), t.x_exp, t.v_exp);
        self.time.push(s.time);
        self.ground_accel.push(ag);
        self.tripped.push(s.tripped);
        for i in 0..N {
            let a = &mut self.actuators[i];
            a.force_cmd.push(s.force_cmd[i]);
            a.command_volts.push(s.command_volts[i]);
            a.correction_volts.push(s.correction_volts[i]);
            a.feedback_volts.push(s.feedback_volts[i]);
            a.drive_volts.push(s.drive_volts[i]);
            a.spool.push(s.spool[i]);
            a.flow.push(s.flow[i]);
            a.pressure.push(s.pressure[i]);
            a.force.push(s.force[i]);
            let m = &mut self.masses[i];
            m.x.push(s.x[i]);
            m.v.push(s.v[i]);
            m.a.push(s.a[i]);
            m.x_expected.push(x_exp[i]);
            m.v_expected.push(v_exp[i]);
        }
        Ok(())
    }
}

/// The signals a summary run stores of one actuator and its mass: force, displacement,
/// expected displacement and force command, the last two as [`Keeps`] says.
type TrackedSignals = [Vec<f64>; 4];

/// Most periods of a run whose force command a comparison set's runs store (they run side
/// by side: `eft run`'s variants); longer ones recompute it ([`ForceCommand`], a record
/// interpolation each of the five times the metrics read it), a tenth more time for 8
/// bytes less a period and actuator (benches/README.md, "Stop 26"). A single run or a
/// batch row stores it whatever its length. 2^22 periods: 17 minutes at 4096 Hz.
pub const STORED_COMMAND_PERIODS: usize = 1 << 22;

/// What a summary run's sink keeps besides force and displacement.
#[derive(Clone, Copy)]
struct Keeps {
    /// The expected displacement up to the trip...
    expected: bool,
    /// ...and after it too (a lender's).
    expected_after_trip: bool,
    /// The force command (else recomputed).
    command: bool,
}

/// Where a summary run's expected displacement comes from.
#[derive(Clone, Copy)]
pub(crate) enum Expected<'a> {
    /// The run keeps it, up to its trip.
    Own,
    /// The run keeps it over the whole run and lends it to the runs that borrow it.
    Lend(&'a SharedExpected),
    /// The run keeps none: a run of the same true structure on the same record and grid
    /// lends it (the same stepper on the same inputs gives the same bits).
    Borrow(&'a SharedExpected),
}

/// The expected displacement of each mass, as one run lends it to others.
pub(crate) type LentExpected = std::sync::Arc<Vec<Vec<f64>>>;

/// One run's expected displacement per mass, lent to the runs that share it (the variants
/// of `eft run`'s comparison set): one copy in memory instead of one per run.
#[derive(Default)]
pub(crate) struct SharedExpected {
    lent: std::sync::Mutex<Lent>,
    ready: std::sync::Condvar,
}

/// Where a [`SharedExpected`] stands.
#[derive(Default)]
enum Lent {
    /// The lending run has not ended.
    #[default]
    Pending,
    /// Its expected displacement.
    Ready(LentExpected),
    /// It ended without lending (an error or a panic).
    Failed,
}

/// What a borrowing run reports when the run that was to lend it the expected response
/// failed (that run reports why).
pub(crate) const LENDER_FAILED: &str = "the run sharing its expected response failed";

impl SharedExpected {
    /// One lent already: `x`, each mass's expected displacement over the whole run.
    pub(crate) fn ready(x: LentExpected) -> Self {
        SharedExpected {
            lent: std::sync::Mutex::new(Lent::Ready(x)),
            ready: std::sync::Condvar::new(),
        }
    }

    /// Settle it as `to`, unless already settled, and wake the borrowers.
    fn lend(&self, to: Lent) {
        let mut lent = self
            .lent
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if matches!(*lent, Lent::Pending) {
            *lent = to;
        }
        self.ready.notify_all();
    }

    fn borrow(&self) -> Result<LentExpected, LabError> {
        let lent = self
            .lent
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let lent = self
            .ready
            .wait_while(lent, |l| matches!(l, Lent::Pending))
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        match &*lent {
            Lent::Ready(x) => Ok(x.clone()),
            _ => Err(LabError::internal(LENDER_FAILED)),
        }
    }
}

/// Whether runs of `a` and `b` on one record have the same expected response: the same
/// true structure (the specimen) integrated on the same grid (rate and substeps).
pub(crate) fn shares_expected(a: &LabConfig, b: &LabConfig) -> bool {
    expected_key(a) == expected_key(b)
}

/// What a run's expected response depends on besides its record, as text: the specimen,
/// the rate and the substeps (Debug text is exact for floats, so equal text is equal
/// inputs).
pub(crate) fn expected_key(c: &LabConfig) -> String {
    let rate = c.controller.rate_hz.to_bits();
    format!("{:?} {rate:x} {}", c.specimen, c.controller.substeps)
}

/// Tells the borrowers a lending run ended without lending (an error, or a panic
/// unwinding), so none waits for ever; a no-op once lent.
struct LendOnDrop<'a>(Option<&'a SharedExpected>);

impl Drop for LendOnDrop<'_> {
    fn drop(&mut self) {
        if let Some(shared) = self.0 {
            shared.lend(Lent::Failed);
        }
    }
}

/// One actuator's force command as the core's [`eft_core::GroundMotion`] samples it at
/// period `k`, `-m_i ag(k dt)`, computed from `k`: the same operations on the same values,
/// so the same bits as the stored command (what a summary run of a long record reads).
pub struct ForceCommand<'a> {
    record: eft_core::Record<'a>,
    mass: f64,
    period: f64,
    len: usize,
}

impl<'a> ForceCommand<'a> {
    /// Actuator `i`'s command over the first `len` periods of `setup`; None past its
    /// actuators.
    pub fn new<const N: usize>(setup: &Setup<'a, N>, i: usize, len: usize) -> Option<Self> {
        Some(ForceCommand {
            record: setup.record(),
            mass: *setup.command_masses.get(i)?,
            period: setup.period,
            len,
        })
    }
}

impl Samples for ForceCommand<'_> {
    fn len(&self) -> usize {
        self.len
    }

    #[inline]
    fn at(&self, k: usize) -> f64 {
        -self.mass * self.record.at(k as f64 * self.period)
    }
}

/// What [`run_summary`] keeps: the tracked signals up to a trip, running peaks before and
/// after it.
struct SummarySink {
    tracked: Vec<TrackedSignals>,
    keeps: Keeps,
    peaks: Vec<Peaks>,
    post: Vec<PostTripPeaks>,
    tripped: bool,
}

impl SummarySink {
    /// A sink for `n` actuators in `buffers` (cleared, their capacity kept); [`Self::reserve`]
    /// makes room for the run.
    fn new(n: usize, mut buffers: Vec<TrackedSignals>, keeps: Keeps) -> Self {
        buffers.resize_with(n, Default::default);
        buffers.iter_mut().flatten().for_each(Vec::clear);
        let zero = PostTripPeaks {
            peak_force_n: 0.0,
            peak_pressure_pa: 0.0,
            peak_velocity_m_per_s: 0.0,
            peak_displacement_m: 0.0,
        };
        SummarySink {
            tracked: buffers,
            keeps,
            peaks: vec![Peaks::default(); n],
            post: vec![zero; n],
            tripped: false,
        }
    }
}

impl SummarySink {
    /// Room for `periods` samples of each signal it keeps (after [`check_memory`]: the new
    /// pages are mapped at once).
    fn reserve(&mut self, periods: usize) {
        let k = self.keeps;
        for [force, x, x_expected, force_cmd] in &mut self.tracked {
            for (v, kept) in [
                (force, true),
                (x, true),
                (x_expected, k.expected),
                (force_cmd, k.command),
            ] {
                if kept {
                    crate::pages::reserve(v, periods);
                }
            }
        }
    }
}

impl<const N: usize> Sink<N> for SummarySink {
    fn bytes_per_period(&self) -> f64 {
        let k = self.keeps;
        (8 * (2 + usize::from(k.expected) + usize::from(k.command)) * N) as f64
    }

    fn reads_expected(&self, tripped: bool) -> bool {
        match tripped {
            false => self.keeps.expected,
            true => self.keeps.expected_after_trip,
        }
    }

    #[inline]
    fn push(&mut self, t: &Tick<'_, N>) -> Result<(), LabError> {
        let (s, x_exp) = (t.s, t.x_exp);
        // The first tripped sample and every one after it count as after the trip, as
        // `actuator_summaries` cuts at the first tripped sample.
        self.tripped |= s.tripped;
        for i in 0..N {
            if self.tripped {
                let p = &mut self.post[i];
                p.peak_force_n = p.peak_force_n.max(s.force[i].abs());
                p.peak_pressure_pa = p.peak_pressure_pa.max(s.pressure[i].abs());
                p.peak_velocity_m_per_s = p.peak_velocity_m_per_s.max(s.v[i].abs());
                p.peak_displacement_m = p.peak_displacement_m.max(s.x[i].abs());
            } else {
                let [force, x, x_expected, force_cmd] = &mut self.tracked[i];
                let p = &mut self.peaks[i];
                force.push(s.force[i]);
                x.push(s.x[i]);
                if self.keeps.expected {
                    x_expected.push(x_exp[i]);
                    p.x_expected = p.x_expected.max(x_exp[i].abs());
                }
                if self.keeps.command {
                    force_cmd.push(s.force_cmd[i]);
                }
                p.force = p.force.max(s.force[i].abs());
                p.velocity = p.velocity.max(s.v[i].abs());
                p.flow = p.flow.max(s.flow[i].abs());
                p.spool = p.spool.max(s.spool[i].abs());
                p.x = p.x.max(s.x[i].abs());
            }
            if self.tripped && self.keeps.expected_after_trip {
                self.tracked[i][2].push(x_exp[i]);
            }
        }
        Ok(())
    }
}

/// What one run's loop leaves besides its samples.
struct Looped {
    fn_hz: f64,
    propagator: bool,
    fastest_eigenvalue: f64,
    interlock: Option<TripSummary>,
}

/// Step `config` on `record` for `setup.periods` periods into `sink`, the true structure's
/// expected response integrated alongside (the same stepper, in the same order, as
/// [`Setup::true_response`], without storing it whole). The caller has checked the sink's
/// memory ([`check_memory`]) before allocating it.
fn run_loop<const N: usize, S: eft_core::PropagatorStore<N>>(
    config: &LabConfig,
    setup: Setup<'_, N>,
    sink: &mut impl Sink<N>,
) -> Result<Looped, LabError> {
    // The command carries the controller's expected response only where the controller
    // reads it (the precorrected velocity source): the predictors and the feedforward
    // read the command and the measurements, so elsewhere it would only cost two
    // interpolations per command sample.
    let setup = if config.controller.velocity_source == VelocitySource::Precorrected {
        setup.with_expected()?
    } else {
        setup
    };
    let (cfg, steps) = (&setup.config, setup.periods);
    let core_record = setup.record();
    let mut truth = setup.true_stepper()?;
    let mut sim = setup.simulation::<S>()?;
    let before = sink.reads_expected(false);
    let after = before && sink.reads_expected(true);
    let unread = [f64::NAN; N];
    for _ in 0..steps {
        let s = sim.step().map_err(LabError::core)?;
        // Once skipped it is never read again: the trip is for good.
        let reads = if s.tripped { after } else { before };
        let (x_exp, v_exp) = if reads {
            let (x, v, _) = truth.next_sample();
            (x, v)
        } else {
            (unread, unread)
        };
        sink.push(&Tick {
            s: &s,
            record: core_record,
            x_exp: &x_exp,
            v_exp: &v_exp,
        })?;
    }
    sink.finish()?;
    Ok(Looped {
        fn_hz: first_frequency_hz(cfg),
        propagator: sim.uses_propagator(),
        fastest_eigenvalue: sim.fastest_eigenvalue(),
        interlock: sim.trip().map(|t| TripSummary {
            limit: t.limit,
            actuator: t.actuator,
            time_s: t.time,
            value: t.value,
            threshold: t.threshold,
        }),
    })
}

fn run_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    variant: &str,
) -> Result<RunOutput, LabError> {
    let setup = Setup::<N>::new(config, record)?;
    let (cfg, dt, steps) = (setup.config, setup.period, setup.periods);
    // Before the signals are allocated.
    check_memory(steps, N, run_bytes(1, N))?;
    let mut sig = Signals {
        dt,
        time: Vec::new(),
        ground_accel: Vec::new(),
        actuators: vec![ActuatorSignals::default(); N],
        masses: vec![MassSignals::default(); N],
        tripped: Vec::with_capacity(steps),
    };
    crate::pages::reserve(&mut sig.time, steps);
    crate::pages::reserve(&mut sig.ground_accel, steps);
    for a in &mut sig.actuators {
        for v in [
            &mut a.force_cmd,
            &mut a.command_volts,
            &mut a.correction_volts,
            &mut a.feedback_volts,
            &mut a.drive_volts,
            &mut a.spool,
            &mut a.flow,
            &mut a.pressure,
            &mut a.force,
        ] {
            crate::pages::reserve(v, steps);
        }
    }
    for m in &mut sig.masses {
        for v in [
            &mut m.x,
            &mut m.v,
            &mut m.a,
            &mut m.x_expected,
            &mut m.v_expected,
        ] {
            crate::pages::reserve(v, steps);
        }
    }
    let done = run_loop::<N, S>(config, setup, &mut sig)?;
    let actuators = actuator_summaries(&cfg, &sig, dt, done.fn_hz);
    Ok(RunOutput {
        summary: summary_from(config, variant, steps, dt, &cfg, &done, actuators),
        signals: sig,
    })
}

fn summary_run_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    variant: &str,
    stored_command_periods: usize,
) -> Result<RunSummary, LabError> {
    let expected = Expected::Own;
    summary_run_with::<N, S>(
        record,
        config,
        variant,
        &mut NoTap,
        expected,
        stored_command_periods,
    )
}

/// A second sink that keeps nothing.
struct NoTap;

impl<const N: usize> Sink<N> for NoTap {
    fn bytes_per_period(&self) -> f64 {
        0.0
    }

    #[inline(always)]
    fn push(&mut self, _: &Tick<'_, N>) -> Result<(), LabError> {
        Ok(())
    }

    fn reads_expected(&self, _: bool) -> bool {
        false
    }
}

/// [`run_summary`] of N masses with every sample also pushed into `tap` (the MCAP rows of
/// `crate::run_file`), after the summary's sink has kept it, its expected displacement
/// kept, lent or borrowed as `expected` says, its force command stored if the run has at
/// most `stored_command_periods` periods.
pub(crate) fn summary_run_with<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    variant: &str,
    tap: &mut impl Sink<N>,
    expected: Expected<'_>,
    stored_command_periods: usize,
) -> Result<RunSummary, LabError> {
    use std::cell::RefCell;
    thread_local! {
        /// The tracked signals of this thread's last summary run, reused by its next.
        static BUFFERS: RefCell<Vec<TrackedSignals>> = const { RefCell::new(Vec::new()) };
    }
    let lender = LendOnDrop(match expected {
        Expected::Lend(shared) => Some(shared),
        _ => None,
    });
    let setup = Setup::<N>::new(config, record)?;
    let (cfg, dt, steps) = (setup.config, setup.period, setup.periods);
    // Its commands, for when they are not stored (built before the loop takes the setup).
    let commands: Vec<_> = (0..N)
        .filter_map(|i| ForceCommand::new(&setup, i, 0))
        .collect();
    let keeps = Keeps {
        expected: !matches!(expected, Expected::Borrow(_)),
        expected_after_trip: matches!(expected, Expected::Lend(_)),
        command: steps <= stored_command_periods,
    };
    let mut sink = SummarySink::new(N, BUFFERS.take(), keeps);
    // Before the signals are allocated.
    check_memory(
        steps,
        N,
        Sink::<N>::bytes_per_period(&sink) + tap.bytes_per_period(),
    )?;
    sink.reserve(steps);
    let done = run_loop::<N, S>(config, setup, &mut (&mut sink, tap))?;
    let lent = match expected {
        Expected::Own => None,
        Expected::Lend(shared) => {
            let kept = sink.tracked.iter_mut().map(|t| std::mem::take(&mut t[2]));
            let kept = std::sync::Arc::new(kept.collect::<Vec<_>>());
            shared.lend(Lent::Ready(kept.clone()));
            Some(kept)
        }
        Expected::Borrow(shared) => {
            let lent = shared.borrow()?;
            if lent.len() != N || lent.iter().any(|x| x.len() < steps) {
                return Err(LabError::internal(
                    "an expected response lent by a run of another length or mass count",
                ));
            }
            Some(lent)
        }
    };
    drop(lender);
    let actuators = (0..N)
        .map(|i| {
            let [force, x, own_expected, force_cmd] = &sink.tracked[i];
            // Every signal is kept up to the trip: `force`'s length (a lender's expected
            // displacement runs on).
            let len = force.len();
            let x_expected = lent.as_ref().map_or(&own_expected[..], |l| &l[i][..len]);
            let mut peaks = sink.peaks[i];
            if !keeps.expected {
                // The loop did not integrate it: the peak of the lent one over the same span.
                peaks.x_expected = x_expected.iter().fold(0.0, |m, x| m.max(x.abs()));
            }
            let t = Tracked {
                force,
                x,
                x_expected,
                peaks,
                post_trip: sink.tripped.then_some(sink.post[i]),
            };
            if keeps.command {
                actuator_summary(&cfg, i, &t, &force_cmd[..], dt, done.fn_hz)
            } else {
                let force_cmd = ForceCommand { len, ..commands[i] };
                actuator_summary(&cfg, i, &t, &force_cmd, dt, done.fn_hz)
            }
        })
        .collect();
    let bytes: usize = sink
        .tracked
        .iter()
        .flatten()
        .map(|v| 8 * v.capacity())
        .sum();
    if crate::stack::keep_for_reuse(bytes) {
        BUFFERS.set(sink.tracked);
    }
    Ok(summary_from(
        config, variant, steps, dt, &cfg, &done, actuators,
    ))
}

/// The run's summary from its actuator summaries and what its loop left.
fn summary_from<const N: usize>(
    config: &LabConfig,
    variant: &str,
    steps: usize,
    dt: f64,
    cfg: &eft_core::Config<N>,
    done: &Looped,
    actuators: Vec<ActuatorSummary>,
) -> RunSummary {
    RunSummary {
        variant: variant.into(),
        description: describe(config),
        steps,
        rate_hz: cfg.clock.rate,
        duration_s: steps as f64 * dt,
        natural_frequency_hz: done.fn_hz,
        propagator: done.propagator,
        fastest_eigenvalue_per_s: done.fastest_eigenvalue,
        actuators,
        interlock: done.interlock.clone(),
    }
}
