//! The plant alone under held volts: structure, actuators, valves, sensors and interlocks
//! stepped one controller period at a time with volts a controller outside computed (an
//! FMI co-simulation's controller FMU, a lab's own controller). It is a [`Simulation`]
//! whose controllers are never sampled: the same stability check, propagator, RK4 drive
//! modes, interlocks and shutdown, so a loop closed outside through it is the simulation's
//! own loop to rounding.

use super::{Config, Dense, PropagatorStore, Sample, Simulation, Timing};
use crate::command::{Command, CommandSample};
use crate::controller::VelocitySource;
use crate::error::{Error, Field};
use crate::interlock::Trip;
use crate::state::PlantState;

/// A command that is zero at every instant: the plant alone reads none (its derivative
/// under held volts does not read the command).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoCommand;

impl<const N: usize> Command<N> for NoCommand {
    #[inline]
    fn sample(&self, _t: f64) -> CommandSample<N> {
        CommandSample::ZERO
    }

    fn has_expected_response(&self) -> bool {
        false
    }
}

/// What the sampled sensor channels read at one instant, per actuator (SI units): the
/// controller's inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Readings<const N: usize> {
    /// Load cell (N).
    pub force: [f64; N],
    /// LVDT (m).
    pub displacement: [f64; N],
    /// Velocity transducer (m/s).
    pub velocity: [f64; N],
    /// Accelerometer (m/s^2).
    pub acceleration: [f64; N],
}

/// The plant of a digital or mixed loop stepped under volts held over each controller
/// period; see the [module documentation](self).
///
/// The volts are what the controller's hold applies over the period: the valve drive `Ve`
/// under digital timing without an inner force loop; the reference `Vc + Vvfc` under mixed
/// timing (the analog force loop `Ve = ref - CF F` is part of the servo-controller and so
/// of the plant) and under digital timing with an inner force loop (likewise).
#[derive(Clone, Debug)]
pub struct HeldPlant<const N: usize, S = Dense<N>> {
    sim: Simulation<N, NoCommand, S>,
    /// The sensors' readings at the current time, sampled once when the plant got there.
    readings: Readings<N>,
}

impl<const N: usize> HeldPlant<N> {
    /// Validate `config` as [`Simulation::new`] does and start at rest at t = 0. Refuses
    /// analog timing, which has no held volts (its controller acts inside the derivative).
    /// The controllers' settings matter only for the force loop of mixed timing (CF); the
    /// velocity source is not read.
    pub fn new(config: &Config<N>) -> Result<Self, Error> {
        Self::with_store(config)
    }
}

impl<const N: usize, S: PropagatorStore<N>> HeldPlant<N, S> {
    /// [`HeldPlant::new`] with the propagator kept in `S`.
    pub fn with_store(config: &Config<N>) -> Result<Self, Error> {
        if config.clock.timing == Timing::Analog {
            return Err(Error::Invalid {
                field: Field::Rate,
                index: 0,
                value: config.clock.rate,
                expected: "digital or mixed timing for a plant under held volts (analog timing \
                           has its controller inside the plant's derivative)",
            });
        }
        // The plant never asks a controller for a velocity: a precorrected source, which the
        // simulation refuses without an expected response, is irrelevant here.
        let mut config = *config;
        for c in config.controllers.iter_mut() {
            c.velocity_source = VelocitySource::Measured;
        }
        let mut sim = Simulation::with_store(&config, NoCommand)?;
        let readings = sim.read_sensors();
        Ok(HeldPlant { sim, readings })
    }

    /// What the sensors read at the current time (sampled once, when the plant got there:
    /// the values a controller samples at this instant).
    pub fn readings(&self) -> &Readings<N> {
        &self.readings
    }

    /// Apply `volts` (held over the period; see [`HeldPlant`]) at the current time, then
    /// advance one controller period. Returns what was observed and applied at the start of
    /// the period, as [`Simulation::step`] does (the command and controller volts are zero:
    /// the plant has none; the drive is after the force loop, and after the shutdown once an
    /// interlock has tripped). Allocation-free, bounded.
    pub fn step(&mut self, volts: &[f64; N]) -> Result<Sample<N>, Error> {
        let out = self.sim.step_held(volts);
        // The next instant's readings, whatever the step returned: sampled once per period,
        // as the simulation samples them.
        self.readings = self.sim.read_sensors();
        out
    }

    /// The current plant state.
    pub fn state(&self) -> &PlantState<N> {
        self.sim.state()
    }

    /// The actuator forces `A p` (N) and the accelerations of the masses (m/s^2) at the
    /// current state.
    pub fn forces_and_accelerations(&self) -> ([f64; N], [f64; N]) {
        self.sim.forces_and_accelerations()
    }

    /// The current time (s): steps taken times the period.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Controller periods taken so far.
    pub fn steps(&self) -> u64 {
        self.sim.steps()
    }

    /// The controller period (s).
    pub fn period(&self) -> f64 {
        self.sim.period()
    }

    /// The interlock trip, if one happened.
    pub fn trip(&self) -> Option<&Trip> {
        self.sim.trip()
    }

    /// Whether the precomputed propagator advances the plant.
    pub fn uses_propagator(&self) -> bool {
        self.sim.uses_propagator()
    }
}

impl<const N: usize, C: Command<N>, S: PropagatorStore<N>> Simulation<N, C, S> {
    /// Actuator forces and mass accelerations at the current state.
    #[inline]
    fn forces_and_accelerations(&self) -> ([f64; N], [f64; N]) {
        let mut d = PlantState::ZERO;
        let force = if self.model.k.linear_structure {
            self.model.mechanics::<true>(&self.state, &mut d)
        } else {
            self.model.mechanics::<false>(&self.state, &mut d)
        };
        (force, d.v)
    }

    /// Sample every sensor channel at the current state (advancing their noise and delay
    /// lines, once per period as [`Simulation::step`] does).
    fn read_sensors(&mut self) -> Readings<N> {
        let (force, acc) = self.forces_and_accelerations();
        let none = CommandSample::ZERO;
        let mut r = Readings {
            force: [0.0; N],
            displacement: [0.0; N],
            velocity: [0.0; N],
            acceleration: [0.0; N],
        };
        for i in 0..N {
            let inp = self.sampled_input(i, &none, &[none; 2], &force, &acc);
            r.force[i] = inp.force;
            r.displacement[i] = inp.displacement;
            r.velocity[i] = inp.velocity;
            r.acceleration[i] = inp.acceleration;
        }
        r
    }

    /// [`Simulation::step`] with the controllers' held volts given instead of computed:
    /// the same sample, interlock check, shutdown, integration and divergence check.
    fn step_held(&mut self, volts: &[f64; N]) -> Result<Sample<N>, Error> {
        let t = self.time();
        let (force, acc) = self.forces_and_accelerations();
        let mut held = *volts;
        let mut out = Sample {
            time: t,
            force_cmd: [0.0; N],
            command_volts: [0.0; N],
            correction_volts: [0.0; N],
            feedback_volts: [0.0; N],
            drive_volts: [0.0; N],
            spool: [0.0; N],
            flow: [0.0; N],
            pressure: self.state.p,
            force,
            x: self.state.x,
            v: self.state.v,
            a: acc,
            tripped: false,
        };
        for i in 0..N {
            let drive = match self.model.timing {
                Timing::Digital if self.inner == 1 => held[i],
                // Analog is refused at construction; mixed and the inner loop close the
                // force loop around the held reference, as the simulation's step does.
                _ => {
                    let loop_force = self.model.sensors[i].force.gain * force[i];
                    let ctrl = &self.model.controllers[i];
                    out.feedback_volts[i] = ctrl.params().cf * loop_force;
                    ctrl.force_loop(held[i], loop_force)
                }
            };
            out.drive_volts[i] = drive;
            let (alpha, q) = self.model.k.hyd.valve(i, drive, out.pressure[i]);
            out.spool[i] = alpha;
            out.flow[i] = q;
        }
        self.check_interlocks(t, &out);
        let safe = self.trip.is_some();
        if let Some(trip) = self.trip {
            self.shut_down(trip, t, &mut held, &mut out);
        }
        self.advance(t, &CommandSample::ZERO, &held, safe);
        self.steps += 1;
        match self.state.first_out_of_bounds(&self.bounds) {
            Some(b) => Err(Error::Diverged {
                time: self.time(),
                var: b.var,
                index: b.index,
                value: b.value,
                bound: b.bound,
            }),
            None => Ok(out),
        }
    }
}
