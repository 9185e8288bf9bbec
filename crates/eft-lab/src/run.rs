//! One run of the closed loop on a record, its signals, and its summary; and the default
//! comparison set (no correction, linear correction, best available).

use serde::{Deserialize, Serialize};

use crate::config::{LabConfig, PredictionChoice};
use crate::error::LabError;
use crate::metrics::{RthsCriteria, Tracking, band_amplitude_ratio, tracking};
use crate::setup::Setup;
use eft_core::{Correction, Timing, VelocitySource};
use eft_io::record::Record;

/// Masses the std layer can simulate (the core is generic over a compile-time N, and each
/// count is compiled at every dispatch site): every count a lab's actuators can make up
/// to 10, then 12, 20 and 50 for studies of taller buildings. Each count adds about 7 s of
/// CPU to eft-lab's release build (155 s with 18 counts, 118 s with these 13: `touch
/// crates/eft-lab/src/lib.rs; time cargo build --release -p eft-lab`), so the set stops there.
pub const SUPPORTED_MASSES: &[usize] = &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 20, 50];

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
    /// Name (also the MCAP topic prefix).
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

/// Refuse a run whose signals would not fit [`MAX_RUN_BYTES`].
fn check_memory(periods: usize, n: usize) -> Result<(), LabError> {
    let bytes = run_bytes(periods, n);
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

/// Each actuator's tracking metrics and peaks over `sig` (sample interval `dt`) up to the
/// first tripped sample, and its peaks from there on apart.
fn actuator_summaries<const N: usize>(
    cfg: &eft_core::Config<N>,
    sig: &Signals,
    dt: f64,
    fn_hz: f64,
) -> Vec<ActuatorSummary> {
    let peak = |v: &[f64]| v.iter().map(|x| x.abs()).fold(0.0, f64::max);
    // The tracking stops where the interlock tripped: after it the valves shut down and
    // nothing follows the command.
    let trip = sig.tripped.iter().position(|&t| t);
    let cut = trip.unwrap_or(usize::MAX);
    fn upto(v: &[f64], cut: usize) -> &[f64] {
        &v[..cut.min(v.len())]
    }
    let after = |v: &Vec<f64>| peak(&v[cut.min(v.len())..]);
    (0..N)
        .map(|i| {
            let (a, m) = (&sig.actuators[i], &sig.masses[i]);
            let post_trip = trip.map(|_| PostTripPeaks {
                peak_force_n: after(&a.force),
                peak_pressure_pa: after(&a.pressure),
                peak_velocity_m_per_s: after(&m.v),
                peak_displacement_m: after(&m.x),
            });
            let act = &cfg.plant.actuators[i];
            let valve = &cfg.plant.valves[i];
            let (force, force_cmd) = (upto(&a.force, cut), upto(&a.force_cmd, cut));
            let (x, x_expected) = (upto(&m.x, cut), upto(&m.x_expected, cut));
            let force = tracking(force, force_cmd, dt, 0.1);
            let displacement = tracking(x, x_expected, dt, 0.1);
            ActuatorSummary {
                force,
                displacement,
                rths_force: RthsCriteria::from_tracking(&force, dt),
                rths_displacement: RthsCriteria::from_tracking(&displacement, dt),
                fourier_ratio_near_fn: band_amplitude_ratio(
                    upto(&a.force, cut),
                    upto(&a.force_cmd, cut),
                    dt,
                    0.9 * fn_hz,
                    1.1 * fn_hz,
                ),
                peak_force_n: peak(upto(&a.force, cut)),
                force_capacity_n: act.force_capacity(),
                peak_velocity_m_per_s: peak(upto(&m.v, cut)),
                velocity_capacity_m_per_s: valve.q_max / act.area,
                peak_flow_m3_per_s: peak(upto(&a.flow, cut)),
                flow_capacity_m3_per_s: valve.q_max,
                peak_spool: peak(upto(&a.spool, cut)),
                peak_displacement_m: peak(upto(&m.x, cut)),
                peak_expected_displacement_m: peak(upto(&m.x_expected, cut)),
                post_trip,
            }
        })
        .collect()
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

fn run_n<const N: usize, S: eft_core::PropagatorStore<N>>(
    record: &Record,
    config: &LabConfig,
    variant: &str,
) -> Result<RunOutput, LabError> {
    let setup = Setup::<N>::new(config, record)?;
    check_memory(setup.periods, N)?;
    let setup = setup.with_expected()?;
    let (cfg, dt, steps) = (&setup.config, setup.period, setup.periods);
    let rate = cfg.clock.rate;
    let core_record = setup.record();
    // The metrics compare with the true structure's expected response.
    let truth = setup.true_response()?;
    let (x_exp, v_exp, _) = &*truth;
    let mut sim = setup.simulation::<S>()?;
    let mut sig = Signals {
        dt,
        time: Vec::with_capacity(steps),
        ground_accel: Vec::with_capacity(steps),
        actuators: vec![ActuatorSignals::default(); N],
        masses: vec![MassSignals::default(); N],
        tripped: Vec::with_capacity(steps),
    };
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
            v.reserve_exact(steps);
        }
    }
    for k in 0..steps {
        let s = sim.step().map_err(LabError::core)?;
        sig.time.push(s.time);
        sig.ground_accel.push(core_record.at(s.time));
        sig.tripped.push(s.tripped);
        for i in 0..N {
            let a = &mut sig.actuators[i];
            a.force_cmd.push(s.force_cmd[i]);
            a.command_volts.push(s.command_volts[i]);
            a.correction_volts.push(s.correction_volts[i]);
            a.feedback_volts.push(s.feedback_volts[i]);
            a.drive_volts.push(s.drive_volts[i]);
            a.spool.push(s.spool[i]);
            a.flow.push(s.flow[i]);
            a.pressure.push(s.pressure[i]);
            a.force.push(s.force[i]);
            let m = &mut sig.masses[i];
            m.x.push(s.x[i]);
            m.v.push(s.v[i]);
            m.a.push(s.a[i]);
            m.x_expected.push(x_exp[k][i]);
            m.v_expected.push(v_exp[k][i]);
        }
    }
    let fn_hz = first_frequency_hz(cfg);
    let actuators = actuator_summaries(cfg, &sig, dt, fn_hz);
    let interlock = sim.trip().map(|t| TripSummary {
        limit: t.limit,
        actuator: t.actuator,
        time_s: t.time,
        value: t.value,
        threshold: t.threshold,
    });
    Ok(RunOutput {
        summary: RunSummary {
            variant: variant.into(),
            description: describe(config),
            steps,
            rate_hz: rate,
            duration_s: steps as f64 * dt,
            natural_frequency_hz: fn_hz,
            propagator: sim.uses_propagator(),
            fastest_eigenvalue_per_s: sim.fastest_eigenvalue(),
            actuators,
            interlock,
        },
        signals: sig,
    })
}
