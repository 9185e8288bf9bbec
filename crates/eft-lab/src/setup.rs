//! One construction path from a [`LabConfig`] and a record to a simulation: `run`, `stream`,
//! the paced loop, `batch`, `validate` and the Python bindings all build here, so the step
//! count, the expected response and the command are written once.

use std::borrow::Cow;

use eft_core::{Command, ExpectedResponse, GroundMotion, PropagatorStore, Signal, Simulation};

use crate::config::LabConfig;
use crate::error::LabError;
use eft_io::record::Record;

/// Displacement, velocity and acceleration per controller period.
pub type Trajectory<const N: usize> = (Vec<[f64; N]>, Vec<[f64; N]>, Vec<[f64; N]>);

/// Velocity and acceleration per controller period: what the controller expects.
pub type Expected<const N: usize> = (Vec<[f64; N]>, Vec<[f64; N]>);

/// A configuration resolved for `N` masses on one record: the core configuration, the
/// periods the run takes and the command the controller sees.
#[derive(Clone, Debug)]
pub struct Setup<'r, const N: usize> {
    /// The core configuration.
    pub config: eft_core::Config<N>,
    /// Masses the command is built with (the controller's assumption).
    pub command_masses: [f64; N],
    /// The controller period (s).
    pub period: f64,
    /// Controller periods the run takes.
    pub periods: usize,
    record: eft_core::Record<'r>,
    /// The structure the controller assumes, when `assumed_*_scale` differ from 1.
    assumed: Option<eft_core::Structure<N>>,
    /// The controller's expected response per period, once computed.
    expected: Option<Trajectory<N>>,
}

impl<'r, const N: usize> Setup<'r, N> {
    /// Resolve `config` for `record` over the record's duration: `floor(duration rate) + 1`
    /// periods, the last one at or before the record's end.
    ///
    /// Refuses a record that cannot give a finite result: fewer than two samples, shorter
    /// than one controller period, or a peak ground acceleration below [`MIN_PGA`].
    pub fn new(config: &LabConfig, record: &'r Record) -> Result<Self, LabError> {
        check_record(config, record)?;
        Self::on_samples(config, record.dt(), record.accel())
    }

    /// As [`Setup::new`] for ground acceleration `samples` (m/s^2) at step `dt` (s).
    pub fn on_samples(config: &LabConfig, dt: f64, samples: &'r [f64]) -> Result<Self, LabError> {
        let duration = samples.len().saturating_sub(1) as f64 * dt;
        let rate = config.controller.rate_hz;
        controller_period(rate)?;
        let periods = duration * rate;
        if !(periods.is_finite() && periods < MAX_PERIODS as f64) {
            return Err(LabError::field(
                "controller.rate_hz",
                format!(
                    "{rate} Hz over {duration} s gives {periods:.3e} periods; at most {MAX_PERIODS} fit one run"
                ),
            ));
        }
        Self::build(config, dt, samples, periods.floor() as usize + 1)
    }

    /// The configuration alone, for loops driven by their own command (the Python
    /// stepper's streamed samples, the linear analysis): one period of an empty record.
    pub fn without_record(config: &LabConfig) -> Result<Setup<'static, N>, LabError> {
        Setup::build(config, 1.0, &[], 1)
    }

    /// As [`Setup::new`] over exactly `periods` controller periods (the paced loop, which
    /// runs for a given duration and holds the record's last sample beyond its end).
    pub fn with_periods(
        config: &LabConfig,
        record: &'r Record,
        periods: usize,
    ) -> Result<Self, LabError> {
        if periods > MAX_PERIODS {
            return Err(LabError::field(
                "duration",
                format!("{periods} periods; at most {MAX_PERIODS} fit one run"),
            ));
        }
        Self::build(config, record.dt(), record.accel(), periods)
    }

    fn build(
        config: &LabConfig,
        dt: f64,
        samples: &'r [f64],
        periods: usize,
    ) -> Result<Self, LabError> {
        let parts = config.to_core::<N>()?;
        let period = controller_period(parts.config.clock.rate)?;
        Ok(Setup {
            assumed: assumed_structure(config, &parts.config.plant.structure),
            config: parts.config,
            command_masses: parts.command_masses,
            period,
            periods,
            record: eft_core::Record { dt, samples },
            expected: None,
        })
    }

    /// The record in SI units, as the core reads it.
    pub fn record(&self) -> eft_core::Record<'r> {
        self.record
    }

    /// Compute the controller's expected (base-excited) response at the controller rate, from
    /// the structure it assumes; the command then carries it (the precorrected velocity and
    /// the paced loop read it).
    pub fn with_expected(mut self) -> Result<Self, LabError> {
        let structure = self.assumed.unwrap_or(self.config.plant.structure);
        self.expected = Some(self.response_of(&structure)?);
        Ok(self)
    }

    /// The expected response of the true structure, which the tracking metrics compare
    /// with: the controller's own when it assumes the true structure.
    pub fn true_response(&self) -> Result<Cow<'_, Trajectory<N>>, LabError> {
        match (&self.expected, self.assumed) {
            (Some(e), None) => Ok(Cow::Borrowed(e)),
            _ => Ok(Cow::Owned(self.response_of(&self.config.plant.structure)?)),
        }
    }

    /// Take the controller's expected velocity and acceleration out, once computed, for a
    /// command that owns them (the Python stepper's).
    pub fn take_expected(&mut self) -> Option<Expected<N>> {
        self.expected.take().map(|(_, v, a)| (v, a))
    }

    /// The true structure's expected response one period at a time, which the tracking
    /// metrics compare with: every run's is this stepper on these inputs, so runs that
    /// share the structure, record and grid get the same bits.
    pub fn true_stepper(&self) -> Result<eft_core::offline::ExpectedStepper<'_, N>, LabError> {
        eft_core::offline::ExpectedStepper::new(
            &self.config.plant.structure,
            self.record,
            self.period,
            self.config.clock.substeps.max(1),
        )
        .map_err(LabError::core)
    }

    fn response_of(&self, structure: &eft_core::Structure<N>) -> Result<Trajectory<N>, LabError> {
        let n = self.periods;
        let (mut x, mut v, mut a) = (vec![[0.0; N]; n], vec![[0.0; N]; n], vec![[0.0; N]; n]);
        eft_core::offline::expected_response(
            structure,
            &self.record,
            self.period,
            self.config.clock.substeps.max(1),
            &mut x,
            &mut v,
            &mut a,
        )
        .map_err(LabError::core)?;
        Ok((x, v, a))
    }

    /// The command: the record's effective forces on the assumed masses, with the
    /// controller's expected response once [`Setup::with_expected`] computed it.
    pub fn command(&self) -> Result<GroundMotion<'_, N>, LabError> {
        let command =
            GroundMotion::new(self.record, self.command_masses).map_err(LabError::core)?;
        match &self.expected {
            None => Ok(command),
            Some((_, v, a)) => command
                .with_expected(ExpectedResponse {
                    velocity: Signal {
                        dt: self.period,
                        samples: v,
                    },
                    acceleration: Signal {
                        dt: self.period,
                        samples: a,
                    },
                })
                .map_err(LabError::core),
        }
    }

    /// The simulation on [`Setup::command`], keeping its propagator in `S` (the store
    /// [`with_masses!`](crate::with_masses)`(n, store f(..))` passes for N).
    pub fn simulation<S: PropagatorStore<N>>(
        &self,
    ) -> Result<Simulation<N, GroundMotion<'_, N>, S>, LabError> {
        self.simulation_with(self.command()?)
    }

    /// The simulation of this configuration driven by another `command` (the Python
    /// stepper's streamed and owned commands).
    pub fn simulation_with<S: PropagatorStore<N>, C: Command<N>>(
        &self,
        command: C,
    ) -> Result<Simulation<N, C, S>, LabError> {
        Simulation::with_store(&self.config, command).map_err(LabError::core)
    }
}

/// Smallest peak ground acceleration a run accepts (m/s^2, 1e-10 g): far below any
/// accelerometer's noise floor, and far above the range where `-m ag` and the metrics'
/// squares underflow to zero (a record scaled by 1e-170 made every metric 0/0).
pub const MIN_PGA: f64 = 1e-9;

/// Largest ground acceleration a run accepts (m/s^2, about 1e5 g): far beyond any
/// earthquake, and far below where `-m ag` and its rate overflow (a value of 1e306 g used to
/// surface as a NaN in the core).
pub const MAX_PGA: f64 = 1e6;

/// The record checks of [`Setup::new`], naming the record and what is wrong.
fn check_record(config: &LabConfig, record: &Record) -> Result<(), LabError> {
    let (n, dt) = (record.npts(), record.dt());
    let bad = |message: String| LabError::Config {
        path: format!("record {}", record.provenance().path),
        message,
    };
    if n < 2 {
        return Err(bad(format!(
            "{n} sample(s) after processing; a run needs at least two (one interval)"
        )));
    }
    let duration = (n - 1) as f64 * dt;
    let rate = config.controller.rate_hz;
    if duration * rate < 1.0 {
        return Err(bad(format!(
            "lasts {duration:e} s ({n} samples at dt = {dt:e} s), shorter than one \
             controller period at {rate} Hz"
        )));
    }
    // The provenance keeps the peak of the samples as processed (scaled, segmented).
    let p = record.provenance();
    let pga = p.pga;
    if pga > MAX_PGA {
        return Err(bad(format!(
            "sample {} (t = {} s) is {pga:e} m/s^2 (after any scaling), beyond any ground \
             motion (at most {MAX_PGA:e} m/s^2, about 1e5 g): check the units",
            p.pga_index + 1,
            p.pga_time
        )));
    }
    if pga < MIN_PGA {
        return Err(bad(format!(
            "peak ground acceleration {pga:e} m/s^2 (after any scaling): the command -m ag \
             is zero to rounding and no tracking metric is defined; at least {MIN_PGA:e} m/s^2"
        )));
    }
    Ok(())
}

/// Most controller periods one run may take: 2^32, 12 days at 4096 Hz. Beyond it the step
/// count would not fit the signals of any machine, so it is refused before allocating.
pub const MAX_PERIODS: usize = 1 << 32;

/// Check `config` completely without a record: every value, and that RK4 can integrate its
/// loop (a set-up on two samples of rest).
pub fn validate(config: &LabConfig) -> Result<(), LabError> {
    crate::dispatch::with_masses!(config.masses(), store validate_n(config))
}

fn validate_n<const N: usize, S: PropagatorStore<N>>(config: &LabConfig) -> Result<(), LabError> {
    let rest = [0.0; 2];
    let dt = controller_period(config.controller.rate_hz)?;
    Setup::<N>::on_samples(config, dt, &rest)?
        .with_expected()?
        .simulation::<S>()?;
    Ok(())
}

/// `1 / rate`: the controller period (s), refusing a rate that is not a positive number.
pub fn controller_period(rate: f64) -> Result<f64, LabError> {
    if rate.is_finite() && rate > 0.0 {
        return Ok(1.0 / rate);
    }
    Err(LabError::core(eft_core::Error::Invalid {
        field: eft_core::Field::Rate,
        index: 0,
        value: rate,
        expected: "a rate > 0 Hz",
    }))
}

/// The structure behind the controller's expected response: the true one with the
/// configured `assumed_*_scale`s, or `None` when both are exact.
pub(crate) fn assumed_structure<const N: usize>(
    config: &LabConfig,
    structure: &eft_core::Structure<N>,
) -> Option<eft_core::Structure<N>> {
    let c = &config.controller;
    if c.assumed_stiffness_scale == 1.0 && c.assumed_damping_scale == 1.0 {
        return None;
    }
    let mut s = *structure;
    for story in s.stories.iter_mut() {
        story.stiffness *= c.assumed_stiffness_scale;
        story.damping *= c.assumed_damping_scale;
    }
    Some(s)
}
