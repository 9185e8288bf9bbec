//! The closed loop: controller, plant, sensors, interlocks and timing, one controller
//! period per [`Simulation::step`].
//!
//! Timing modes:
//! - *analog*: force loop and correction evaluated continuously inside the derivative, like
//!   the paper's summing amplifier;
//! - *digital*: the whole controller runs at `rate`, its output is held (ZOH) and applied
//!   `delay` periods late;
//! - *mixed*: an analog force loop in the servo-controller, with command and correction
//!   computed digitally and added through a held, delayed DAC.

use crate::command::{Command, CommandSample};
use crate::controller::{
    Controller, ControllerInput, ControllerOutput, ControllerParams, Correction, VelocitySource,
};
use crate::error::{Error, Field};
use crate::hydraulics::{Actuator, FLOW_ROOT_REGULARISATION, FlowLaw, Valve};
use crate::integrate::{Propagator, RK4_CHECK_RADIUS, StepInputs, fastest_eigenvalue, rk4_step};
use crate::interlock::{Limits, Trip};
use crate::math::sqrt;
use crate::plant::Plant;
use crate::sensors::{DELAY_CAPACITY, DelayLine, Sensor, SensorParams};
use crate::state::PlantState;
use crate::structure::Structure;

/// Where the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Timing {
    /// Continuous force loop and correction (analog electronics).
    Analog,
    /// Sampled controller with zero-order hold and computation delay.
    Digital,
    /// Analog force loop; command and correction through a held, delayed DAC.
    Mixed,
}

/// Controller rate, plant substeps and computation delay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    /// Timing mode.
    pub timing: Timing,
    /// Controller rate (Hz); in analog mode, the output and interlock-check rate.
    pub rate: f64,
    /// RK4 substeps per controller period.
    pub substeps: usize,
    /// Computation delay in controller periods (digital and mixed), at most 64.
    pub delay: usize,
}

/// How the plant is advanced over a substep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// The precomputed propagator for linear models with few masses, RK4 otherwise.
    Auto,
    /// RK4 evaluating the derivative four times per substep.
    Rk4,
    /// The precomputed linear map (linear models only).
    Propagator,
}

/// Largest N for which [`Integrator::Auto`] picks the dense propagator (its cost grows as
/// N^2 while RK4 on the tridiagonal structure grows as N).
pub const PROPAGATOR_MAX_N: usize = 6;

/// The four sensor channels of one actuator and its mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSet {
    /// Load cell (N).
    pub force: SensorParams,
    /// LVDT (m).
    pub displacement: SensorParams,
    /// Velocity transducer (m/s).
    pub velocity: SensorParams,
    /// Accelerometer (m/s^2).
    pub acceleration: SensorParams,
}

impl SensorSet {
    /// Four perfect sensors.
    pub const IDEAL: SensorSet = SensorSet {
        force: SensorParams::IDEAL,
        displacement: SensorParams::IDEAL,
        velocity: SensorParams::IDEAL,
        acceleration: SensorParams::IDEAL,
    };
}

/// Everything a simulation needs besides the command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const N: usize> {
    /// Structure, actuators, valves.
    pub plant: Plant<N>,
    /// One controller per actuator.
    pub controllers: [ControllerParams; N],
    /// Sensors per actuator.
    pub sensors: [SensorSet; N],
    /// Interlock limits per actuator.
    pub limits: [Limits; N],
    /// Timing.
    pub clock: Clock,
    /// Integrator choice.
    pub integrator: Integrator,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Config<1> {
    /// The paper's specimen and actuator with `valve` and a matched controller applying
    /// `correction`; digital at 4096 Hz, 4 substeps, one period of computation delay, ideal
    /// sensors, physical interlocks.
    pub fn paper(valve: Valve, correction: Correction) -> Self {
        let actuator = Actuator::paper();
        Config {
            plant: Plant {
                structure: Structure::paper_specimen(),
                actuators: [actuator],
                valves: [valve],
            },
            controllers: [ControllerParams::matched(&actuator, &valve, correction)],
            sensors: [SensorSet::IDEAL],
            limits: [Limits::physical(&actuator, &valve)],
            clock: Clock {
                timing: Timing::Digital,
                rate: 4096.0,
                substeps: 4,
                delay: 1,
            },
            integrator: Integrator::Auto,
            seed: 1,
        }
    }
}

/// Everything observable at one controller sample, per actuator (SI units, volts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<const N: usize> {
    /// Time (s).
    pub time: f64,
    /// Command force (N).
    pub force_cmd: [f64; N],
    /// Command volts Vc.
    pub command_volts: [f64; N],
    /// Correction volts Vvfc.
    pub correction_volts: [f64; N],
    /// Feedback volts Vf.
    pub feedback_volts: [f64; N],
    /// Error volts Ve applied to the valve now (after hold, delay and interlock).
    pub drive_volts: [f64; N],
    /// Spool opening alpha.
    pub spool: [f64; N],
    /// Flow into the actuator (m^3/s).
    pub flow: [f64; N],
    /// Load pressure (Pa).
    pub pressure: [f64; N],
    /// Actuator force A p (N).
    pub force: [f64; N],
    /// Displacement of each mass (m).
    pub x: [f64; N],
    /// Velocity of each mass (m/s).
    pub v: [f64; N],
    /// Acceleration of each mass (m/s^2).
    pub a: [f64; N],
    /// Whether an interlock has tripped (the valves are closed).
    pub tripped: bool,
}

/// The part of the loop inside the derivative: plant, controllers and analog sensor gains.
#[derive(Clone, Copy, Debug)]
struct Model<const N: usize> {
    plant: Plant<N>,
    controllers: [Controller; N],
    sensors: [SensorSet; N],
    timing: Timing,
}

impl<const N: usize> Model<N> {
    /// Controller input from the true state through the analog sensor gains.
    #[inline]
    fn analog_input(
        &self,
        i: usize,
        s: &PlantState<N>,
        acc: &[f64; N],
        force: &[f64; N],
        cmd: &CommandSample<N>,
    ) -> ControllerInput {
        let g = &self.sensors[i];
        ControllerInput {
            force_cmd: cmd.force[i],
            force_cmd_rate: cmd.force_rate[i],
            expected_velocity: cmd.velocity[i],
            expected_acceleration: cmd.acceleration[i],
            force: g.force.gain * force[i],
            displacement: g.displacement.gain * s.x[i],
            velocity: g.velocity.gain * s.v[i],
            acceleration: g.acceleration.gain * acc[i],
        }
    }

    /// The derivative of the closed loop; `safe` closes every valve.
    #[inline]
    fn derivative(
        &self,
        s: &PlantState<N>,
        held: &[f64; N],
        cmd: &CommandSample<N>,
        safe: bool,
        out: &mut PlantState<N>,
    ) {
        let force = self.plant.mechanics(s, out);
        for i in 0..N {
            let ve = if safe {
                0.0
            } else {
                match self.timing {
                    Timing::Digital => held[i],
                    Timing::Mixed => self.controllers[i]
                        .force_loop(held[i], self.sensors[i].force.gain * force[i]),
                    Timing::Analog => {
                        let inp = self.analog_input(i, s, &out.v, &force, cmd);
                        self.controllers[i].update(&inp).drive_volts
                    }
                }
            };
            let (_, q) = self.plant.valve_flow(i, ve, s.p[i]);
            out.p[i] = self.plant.actuators[i].pressure_rate(q, s.p[i], s.v[i]);
        }
    }
}

/// A running closed-loop simulation driven by command source `C`.
#[derive(Clone, Debug)]
pub struct Simulation<const N: usize, C> {
    model: Model<N>,
    command: C,
    state: PlantState<N>,
    steps: u64,
    period: f64,
    substep: f64,
    substeps: usize,
    sensors: [[Sensor; 4]; N],
    output_delay: [DelayLine; N],
    limits: [Limits; N],
    trip: Option<Trip>,
    propagator: Option<Propagator<N>>,
    fastest_eigenvalue: f64,
}

fn invalid(field: Field, index: usize, value: f64, expected: &'static str) -> Error {
    Error::Invalid {
        field,
        index,
        value,
        expected,
    }
}

impl<const N: usize, C: Command<N>> Simulation<N, C> {
    /// Validate `config`, check RK4 stability, and start at rest at t = 0.
    pub fn new(config: &Config<N>, command: C) -> Result<Self, Error> {
        config.plant.validate()?;
        let clock = config.clock;
        if !(clock.rate.is_finite() && clock.rate > 0.0) {
            return Err(invalid(Field::Rate, 0, clock.rate, "a rate > 0 Hz"));
        }
        if clock.substeps == 0 {
            return Err(invalid(Field::Substeps, 0, 0.0, "at least one substep"));
        }
        if clock.delay > DELAY_CAPACITY {
            return Err(invalid(
                Field::Delay,
                0,
                clock.delay as f64,
                "a delay within the 64-period buffer",
            ));
        }
        let period = 1.0 / clock.rate;
        // The output acts, on average, half a period after it is held, plus the delay.
        let lead = match clock.timing {
            Timing::Analog => 0.0,
            Timing::Digital | Timing::Mixed => (clock.delay as f64 + 0.5) * period,
        };
        let mut params = config.controllers;
        for (i, p) in params.iter_mut().enumerate() {
            let set = &config.sensors[i];
            for sp in [
                &set.force,
                &set.displacement,
                &set.velocity,
                &set.acceleration,
            ] {
                sp.validate(i)?;
            }
            config.limits[i].validate(i)?;
            p.command_lead = lead;
            p.velocity_lead = match clock.timing {
                Timing::Analog => 0.0,
                _ => lead + set.velocity.delay as f64 * period,
            };
            p.validate(i)?;
            if p.velocity_source == VelocitySource::Precorrected
                && p.correction != Correction::None
                && !command.has_expected_response()
            {
                return Err(Error::NoExpectedResponse { actuator: i });
            }
        }
        let controllers = params.map(Controller::from_validated);
        let model = Model {
            plant: config.plant,
            controllers,
            sensors: config.sensors,
            timing: clock.timing,
        };
        let substep = period / clock.substeps as f64;
        let deriv =
            |s: &PlantState<N>, h: &[f64; N], c: &CommandSample<N>, o: &mut PlantState<N>| {
                model.derivative(s, h, c, false, o);
            };
        let fastest = fastest_eigenvalue(&deriv).max(worst_flow_eigenvalue(&config.plant));
        if fastest * substep > RK4_CHECK_RADIUS {
            return Err(Error::UnstableStep {
                substep,
                fastest_eigenvalue: fastest,
                max_substep: RK4_CHECK_RADIUS / fastest,
            });
        }
        let linear = config.plant.is_linear()
            && (clock.timing != Timing::Analog
                || controllers
                    .iter()
                    .all(|c| c.params().correction != Correction::Nonlinear));
        let use_propagator = match config.integrator {
            Integrator::Rk4 => false,
            Integrator::Auto => linear && N <= PROPAGATOR_MAX_N,
            Integrator::Propagator if linear => true,
            Integrator::Propagator => return Err(Error::PropagatorNeedsLinearModel),
        };
        let propagator = use_propagator.then(|| Propagator::build(substep, &deriv));
        let mut sensors = [[Sensor::new(SensorParams::IDEAL, 0); 4]; N];
        for (i, row) in sensors.iter_mut().enumerate() {
            let set = &config.sensors[i];
            for (c, (slot, p)) in row
                .iter_mut()
                .zip([set.force, set.displacement, set.velocity, set.acceleration])
                .enumerate()
            {
                // One independent stream per channel, fixed by the seed.
                let stream =
                    config.seed ^ ((i as u64) << 8 | c as u64).wrapping_mul(0xA24B_AED4_963E_E407);
                *slot = Sensor::new(p, stream);
            }
        }
        Ok(Simulation {
            model,
            command,
            state: PlantState::ZERO,
            steps: 0,
            period,
            substep,
            substeps: clock.substeps,
            sensors,
            output_delay: [DelayLine::new(clock.delay); N],
            limits: config.limits,
            trip: None,
            propagator,
            fastest_eigenvalue: fastest,
        })
    }

    /// The current plant state.
    pub fn state(&self) -> &PlantState<N> {
        &self.state
    }

    /// The current time (s): steps taken times the period.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.period
    }

    /// Controller periods taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The controller period (s).
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The RK4 substep (s).
    pub fn substep(&self) -> f64 {
        self.substep
    }

    /// Whether the precomputed propagator advances the plant.
    pub fn uses_propagator(&self) -> bool {
        self.propagator.is_some()
    }

    /// The fastest eigenvalue magnitude (1/s) the stability check found.
    pub fn fastest_eigenvalue(&self) -> f64 {
        self.fastest_eigenvalue
    }

    /// The interlock trip, if one happened.
    pub fn trip(&self) -> Option<&Trip> {
        self.trip.as_ref()
    }

    /// The command source.
    pub fn command(&self) -> &C {
        &self.command
    }

    /// Controller `i` as built (with the leads set by the timing).
    pub fn controller(&self, i: usize) -> Option<&Controller> {
        self.model.controllers.get(i)
    }

    /// Sample the loop at the current time, then advance it by one controller period.
    /// Returns what was observed and applied at the start of the period.
    pub fn step(&mut self) -> Result<Sample<N>, Error> {
        let t = self.time();
        let cmd = self.command.sample(t);
        let mut d = PlantState::ZERO;
        let force = self.model.plant.mechanics(&self.state, &mut d);
        let acc = d.v;
        let s = self.state;
        let mut held = [0.0; N];
        let mut out = Sample {
            time: t,
            force_cmd: cmd.force,
            command_volts: [0.0; N],
            correction_volts: [0.0; N],
            feedback_volts: [0.0; N],
            drive_volts: [0.0; N],
            spool: [0.0; N],
            flow: [0.0; N],
            pressure: s.p,
            force,
            x: s.x,
            v: s.v,
            a: acc,
            tripped: false,
        };
        for i in 0..N {
            let ctrl = self.model.controllers[i];
            let (c, drive) = match self.model.timing {
                Timing::Analog => {
                    let c = ctrl.update(&self.model.analog_input(i, &s, &acc, &force, &cmd));
                    (c, c.drive_volts)
                }
                Timing::Digital => {
                    let c = ctrl.update(&self.sampled_input(i, &cmd, &force, &acc));
                    held[i] = self.output_delay[i].push(c.drive_volts);
                    (c, held[i])
                }
                Timing::Mixed => {
                    let (vc, vvfc) = ctrl.reference(&self.sampled_input(i, &cmd, &force, &acc));
                    held[i] = self.output_delay[i].push(vc + vvfc);
                    let analog_force = self.model.sensors[i].force.gain * force[i];
                    let c = ControllerOutput {
                        command_volts: vc,
                        correction_volts: vvfc,
                        feedback_volts: ctrl.params().cf * analog_force,
                        drive_volts: ctrl.force_loop(held[i], analog_force),
                    };
                    (c, c.drive_volts)
                }
            };
            out.command_volts[i] = c.command_volts;
            out.correction_volts[i] = c.correction_volts;
            out.feedback_volts[i] = c.feedback_volts;
            out.drive_volts[i] = drive;
            let (alpha, q) = self.model.plant.valve_flow(i, drive, s.p[i]);
            out.spool[i] = alpha;
            out.flow[i] = q;
            if self.trip.is_none() {
                let limits = &self.limits[i];
                if let Some((limit, value)) = limits.check(force[i], s.x[i], s.v[i], alpha, s.p[i])
                {
                    self.trip = Some(Trip {
                        limit,
                        actuator: i,
                        time: t,
                        value,
                        threshold: limits.threshold(limit),
                    });
                }
            }
        }
        let safe = self.trip.is_some();
        if safe {
            held = [0.0; N];
            out.tripped = true;
            for i in 0..N {
                out.drive_volts[i] = 0.0;
                let (alpha, q) = self.model.plant.valve_flow(i, 0.0, s.p[i]);
                out.spool[i] = alpha;
                out.flow[i] = q;
            }
        }
        self.advance(t, cmd, &held, safe);
        self.steps += 1;
        match self.state.first_non_finite() {
            Some((var, index)) => Err(Error::Diverged {
                time: self.time(),
                var,
                index,
            }),
            None => Ok(out),
        }
    }

    /// Measurements of actuator `i` through its sampled sensor channels.
    #[inline]
    fn sampled_input(
        &mut self,
        i: usize,
        cmd: &CommandSample<N>,
        force: &[f64; N],
        acc: &[f64; N],
    ) -> ControllerInput {
        let [lc, lvdt, vel, accel] = &mut self.sensors[i];
        ControllerInput {
            force_cmd: cmd.force[i],
            force_cmd_rate: cmd.force_rate[i],
            expected_velocity: cmd.velocity[i],
            expected_acceleration: cmd.acceleration[i],
            force: lc.sample(force[i]),
            displacement: lvdt.sample(self.state.x[i]),
            velocity: vel.sample(self.state.v[i]),
            acceleration: accel.sample(acc[i]),
        }
    }

    /// Integrate the plant over one controller period with `held` volts.
    #[inline]
    fn advance(&mut self, t: f64, cmd: CommandSample<N>, held: &[f64; N], safe: bool) {
        let analog = self.model.timing == Timing::Analog;
        let mut inputs = StepInputs {
            held: *held,
            start: if analog { cmd } else { CommandSample::ZERO },
            end: CommandSample::ZERO,
        };
        let model = &self.model;
        let deriv =
            |s: &PlantState<N>, h: &[f64; N], c: &CommandSample<N>, o: &mut PlantState<N>| {
                model.derivative(s, h, c, safe, o);
            };
        for j in 0..self.substeps {
            if analog {
                inputs.end = self.command.sample(t + (j + 1) as f64 * self.substep);
            }
            match (&self.propagator, safe) {
                (Some(p), false) => p.apply(&mut self.state, &inputs),
                _ => {
                    rk4_step(&mut self.state, self.substep, &inputs, &deriv);
                    model.plant.project(&mut self.state);
                }
            }
            inputs.start = inputs.end;
        }
    }
}

/// Worst-case rate (1/s) of the pressure equation through the nonlinear flow law, where the
/// regularised root of eq. 13 is steepest (fully open, load pressure at the supply).
fn worst_flow_eigenvalue<const N: usize>(plant: &Plant<N>) -> f64 {
    let mut worst = 0.0_f64;
    for (v, a) in plant.valves.iter().zip(plant.actuators.iter()) {
        if v.law == FlowLaw::Nonlinear {
            let dq_dp = v.q_max / (a.supply_pressure * sqrt(FLOW_ROOT_REGULARISATION));
            worst = worst.max((dq_dp + a.leakage) / a.compressibility);
        }
    }
    worst
}
