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
use crate::compensation::{Lead, MassModel};
use crate::controller::{
    Controller, ControllerInput, ControllerOutput, ControllerParams, Correction, VelocitySource,
};
use crate::error::{Error, Field};
use crate::hydraulics::{Actuator, FLOW_ROOT_REGULARISATION, FlowLaw, Hydraulics, Valve};
use crate::integrate::{
    Derivative, HeldPropagator, Propagator, RK4_CHECK_RADIUS, StepInputs, fastest_eigenvalue,
    merged_substeps, rk4_step_with,
};
use crate::interlock::{Limits, Shutdown, Trip};
use crate::math::sqrt;
use crate::plant::Plant;
use crate::sensors::{DELAY_CAPACITY, DelayLine, Sensor, SensorParams};
use crate::state::{PlantState, StateBounds};
use crate::structure::{StoryForces, Structure};

mod held;
pub use held::{HeldPlant, NoCommand, Readings};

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
    /// RK4 substeps per controller period ([`Integrator::Auto`] may take fewer while the
    /// volts are held: [`Simulation::held_substeps`]).
    pub substeps: usize,
    /// Computation delay in controller periods (digital and mixed), at most 64.
    pub delay: usize,
    /// Digital timing: force-loop periods per controller period. 1 closes the force loop in
    /// the controller's own (held, delayed) computation; M > 1 adds an inner force loop at
    /// M times the rate with its own hold and no delay, around the held, delayed command
    /// and correction. `substeps` must be a multiple of it.
    pub force_loop_multiple: usize,
}

/// How the plant is advanced over a substep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// The precomputed propagator for linear models with few masses, RK4 otherwise. Under
    /// digital timing without an inner force loop, with linear stories, that RK4 may take
    /// fewer substeps than [`Clock::substeps`] while the volts are held: the fewest that
    /// divide it and keep the step stable and accurate
    /// ([`crate::integrate::merged_substeps`]; see [`Simulation::held_substeps`]).
    Auto,
    /// RK4 evaluating the derivative four times per substep.
    Rk4,
    /// The precomputed linear map (linear models only).
    Propagator,
}

/// Largest N for which [`Integrator::Auto`] picks the dense propagator (its cost grows as
/// N^2 while RK4 on the tridiagonal structure grows as N). Chosen by measurement (benches/
/// step.rs) for digital and mixed timing, where one composed map advances the whole
/// controller period: it costs 12 N^2 multiply-adds a period against RK4's 16 derivative
/// evaluations, and stays ahead of RK4 up to about N = 28.
pub const PROPAGATOR_MAX_N: usize = 24;

/// Largest N for which [`Integrator::Auto`] picks the dense propagator under analog timing
/// (at most [`PROPAGATOR_MAX_N`]): the command changes within the period, so the map is
/// applied every substep with the command inputs as well, about 84 N^2 multiply-adds a
/// period, and RK4 catches up near N = 8.
pub const PROPAGATOR_MAX_N_ANALOG: usize = 6;

/// Largest `lambda T`, the fastest eigenvalue magnitude times the controller period, for
/// which a tripped period may take the period map. Below it every mode turns by at most
/// half a radian in a period, so the pressure between two samples well below the relief
/// and supply pressures cannot reach them (0.14 for the paper's specimen at 1024 Hz).
pub const TRIPPED_MAP_MAX_PHASE: f64 = 0.5;

/// Most force-loop periods per controller period (an inner loop at 64 x 4096 Hz is 262 kHz,
/// beyond any servo-controller).
pub const MAX_FORCE_LOOP_MULTIPLE: usize = 64;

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
    /// What the valves do once an interlock trips.
    pub shutdown: Shutdown,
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
            controllers: [ControllerParams {
                model: MassModel::of(&Structure::paper_specimen(), 0),
                ..ControllerParams::matched(&actuator, &valve, correction)
            }],
            sensors: [SensorSet::IDEAL],
            limits: [Limits::physical(&actuator, &valve)],
            clock: Clock {
                timing: Timing::Digital,
                rate: 4096.0,
                substeps: 4,
                delay: 1,
                force_loop_multiple: 1,
            },
            integrator: Integrator::Auto,
            seed: 1,
            shutdown: Shutdown::Close,
        }
    }
}

impl<const N: usize> Config<N> {
    /// Controller `i` as the simulation runs it: its parameters with the lead of the clock
    /// and of its velocity channel. The one place the lead is set, for the simulation and
    /// for a controller run alone on real hardware.
    pub fn controller(&self, i: usize) -> Result<Controller, Error> {
        if i >= N {
            return Err(invalid(
                Field::Correction,
                i,
                i as f64,
                "an actuator of the config",
            ));
        }
        Controller::new(self.controller_params(i), i)
    }

    /// The parameters of controller `i < N` with the lead set.
    fn controller_params(&self, i: usize) -> ControllerParams {
        let mut p = self.controllers[i];
        p.lead = Lead::of(&self.clock, self.sensors[i].velocity.delay);
        p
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

/// How the derivative forms the valve drive: one zero-sized type per mode, so each mode is
/// its own monomorphised derivative and no mode falls through to another.
trait DriveMode {
    /// Whether the derivative reads the command, which then changes within the period.
    const READS_COMMAND: bool;
    /// Whether an interlock has tripped: the oil column then has its relief valves and
    /// cavitation bound ([`Hydraulics::tripped_pressure_rate`]).
    const TRIPPED: bool = false;
    /// The drive volts of valve `i`: the held volts unless the mode computes its own.
    #[inline(always)]
    fn volts<const N: usize>(
        _model: &Model<N>,
        i: usize,
        held: &[f64; N],
        _s: &PlantState<N>,
        _acc: &[f64; N],
        _force: &[f64; N],
        _cmd: &CommandSample<N>,
    ) -> f64 {
        held[i]
    }
}

/// Volts held over the period: digital timing, and the inner loop's periods.
struct Held;
/// Every timing once an interlock has tripped: the shutdown's volts, held.
struct Tripped;
/// The mixed timing's analog force loop around held volts.
struct Mixed;
/// The analog controller, evaluated continuously.
struct Analog;

impl DriveMode for Held {
    const READS_COMMAND: bool = false;
}

impl DriveMode for Tripped {
    const READS_COMMAND: bool = false;
    const TRIPPED: bool = true;
}

impl DriveMode for Mixed {
    const READS_COMMAND: bool = false;
    #[inline(always)]
    fn volts<const N: usize>(
        model: &Model<N>,
        i: usize,
        held: &[f64; N],
        _: &PlantState<N>,
        _: &[f64; N],
        force: &[f64; N],
        _: &CommandSample<N>,
    ) -> f64 {
        model.controllers[i].force_loop(held[i], model.sensors[i].force.gain * force[i])
    }
}

impl DriveMode for Analog {
    const READS_COMMAND: bool = true;
    #[inline(always)]
    fn volts<const N: usize>(
        model: &Model<N>,
        i: usize,
        _: &[f64; N],
        s: &PlantState<N>,
        acc: &[f64; N],
        force: &[f64; N],
        cmd: &CommandSample<N>,
    ) -> f64 {
        let inp = model.analog_input(i, s, acc, force, cmd);
        model.controllers[i].continuous(&inp).drive_volts
    }
}

/// The drive mode chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Held,
    Tripped,
    Mixed,
    Analog,
}

impl Mode {
    /// The mode of `timing`, or [`Mode::Tripped`] once an interlock has tripped.
    const fn of(timing: Timing, safe: bool) -> Mode {
        match (safe, timing) {
            (true, _) => Mode::Tripped,
            (false, Timing::Digital) => Mode::Held,
            (false, Timing::Mixed) => Mode::Mixed,
            (false, Timing::Analog) => Mode::Analog,
        }
    }
}

/// `$recv.$f::<mode, LS, LF>($args)` for the mode and model flags chosen at run time: the
/// one place the monomorphised derivatives are enumerated.
///
/// A single mass (the paper's specimen, and every step benchmark but the buildings') gets
/// all fourteen. A building of N > 1 masses gets the four of digital timing (held volts)
/// and one each for the tripped, mixed and analog modes, with the general structure and
/// flow laws: those read each story's and valve's law, which gives the same bits for a
/// linear law (`k u` and eq. 14), at the cost of a branch per story and valve. Every mass
/// count the std layer compiles costs its build seconds per instance (docs/testing.md,
/// "Where the time goes"), and only digital timing is a building's production path.
macro_rules! dispatch {
    ($mode:expr, $ls:expr, $lf:expr, $recv:ident.$f:ident($($arg:expr),*)) => {
        match ($mode, $ls, $lf) {
            (Mode::Held, true, true) => $recv.$f::<Held, true, true>($($arg),*),
            (Mode::Held, true, false) => $recv.$f::<Held, true, false>($($arg),*),
            (Mode::Held, false, true) => $recv.$f::<Held, false, true>($($arg),*),
            (Mode::Held, false, false) => $recv.$f::<Held, false, false>($($arg),*),
            // A constant operand: the branch not taken is not compiled for this N.
            (mode, _, _) if Masses::<N>::BUILDING => match mode {
                Mode::Tripped => $recv.$f::<Tripped, false, false>($($arg),*),
                Mode::Mixed => $recv.$f::<Mixed, false, false>($($arg),*),
                _ => $recv.$f::<Analog, false, false>($($arg),*),
            },
            // The tripped pressure rate reads each valve's law itself: one instance per LS.
            (Mode::Tripped, true, _) => $recv.$f::<Tripped, true, false>($($arg),*),
            (Mode::Tripped, false, _) => $recv.$f::<Tripped, false, false>($($arg),*),
            (Mode::Mixed, true, true) => $recv.$f::<Mixed, true, true>($($arg),*),
            (Mode::Mixed, true, false) => $recv.$f::<Mixed, true, false>($($arg),*),
            (Mode::Mixed, false, true) => $recv.$f::<Mixed, false, true>($($arg),*),
            (Mode::Mixed, false, false) => $recv.$f::<Mixed, false, false>($($arg),*),
            (Mode::Analog, true, true) => $recv.$f::<Analog, true, true>($($arg),*),
            (Mode::Analog, true, false) => $recv.$f::<Analog, true, false>($($arg),*),
            (Mode::Analog, false, true) => $recv.$f::<Analog, false, true>($($arg),*),
            (Mode::Analog, false, false) => $recv.$f::<Analog, false, false>($($arg),*),
        }
    };
}

/// Compile-time facts about a mass count, as constants the compiler folds before it
/// collects what to compile (a computed `N > 1` would not be).
struct Masses<const N: usize>;

impl<const N: usize> Masses<N> {
    /// More than one mass: [`dispatch!`]'s reduced set of instances.
    const BUILDING: bool = N > 1;
}

/// Constants of the derivative derived once from the plant.
#[derive(Clone, Copy, Debug)]
struct Derived<const N: usize> {
    /// The structure's force constants.
    story: StoryForces<N>,
    /// Each actuator's hydraulics (eqs. 13, 14 and 16).
    hyd: Hydraulics<N>,
    /// Every story linear: no hysteretic state.
    linear_structure: bool,
    /// Every valve linear.
    linear_flow: bool,
}

impl<const N: usize> Derived<N> {
    fn new(plant: &Plant<N>) -> Self {
        Derived {
            story: StoryForces::new(&plant.structure),
            hyd: plant.hydraulics(),
            linear_structure: plant.structure.is_linear(),
            linear_flow: plant.valves.iter().all(|v| v.law == FlowLaw::Linear),
        }
    }
}

/// The part of the loop inside the derivative: plant, controllers and analog sensor gains.
#[derive(Clone, Copy, Debug)]
struct Model<const N: usize> {
    plant: Plant<N>,
    controllers: [Controller; N],
    sensors: [SensorSet; N],
    timing: Timing,
    k: Derived<N>,
}

impl<const N: usize> Model<N> {
    fn new(
        plant: Plant<N>,
        controllers: [Controller; N],
        sensors: [SensorSet; N],
        timing: Timing,
    ) -> Self {
        Model {
            plant,
            controllers,
            sensors,
            timing,
            k: Derived::new(&plant),
        }
    }

    /// Controller input from the true state through the analog sensor gains.
    #[inline(always)]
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
            window_force_cmd: [cmd.force[i]; 2],
            window_expected_velocity: cmd.velocity[i],
        }
    }

    /// Mechanical part of the derivative: `x' = v`, `v'` and `z'` (left untouched for a
    /// linear structure, `LS`); returns the actuator forces.
    #[inline(always)]
    fn mechanics<const LS: bool>(&self, s: &PlantState<N>, out: &mut PlantState<N>) -> [f64; N] {
        let k = &self.k;
        let mut f = [0.0; N];
        for i in 0..N {
            f[i] = k.hyd.force(i, s.p[i]);
        }
        out.x = s.v;
        k.story.accelerations::<LS>(
            &self.plant.structure,
            &s.x,
            &s.v,
            &s.z,
            &f,
            &mut out.v,
            &mut out.z,
        );
        f
    }

    /// The derivative of the closed loop in drive mode `M`, for a linear structure (`LS`)
    /// and linear valves (`LF`) or not.
    #[inline(always)]
    fn derivative<M: DriveMode, const LS: bool, const LF: bool>(
        &self,
        s: &PlantState<N>,
        held: &[f64; N],
        cmd: &CommandSample<N>,
        out: &mut PlantState<N>,
    ) {
        let force = self.mechanics::<LS>(s, out);
        for i in 0..N {
            let ve = M::volts(self, i, held, s, &out.v, &force, cmd);
            let h = &self.k.hyd;
            out.p[i] = if M::TRIPPED {
                h.tripped_pressure_rate(i, ve, s.p[i], s.v[i])
            } else if LF {
                h.linear_pressure_rate(i, ve, s.p[i], s.v[i])
            } else {
                h.pressure_rate(i, ve, s.p[i], s.v[i])
            };
        }
    }

    /// The derivative with the mode and model chosen at run time; `safe` once tripped.
    fn derivative_dyn(
        &self,
        s: &PlantState<N>,
        held: &[f64; N],
        cmd: &CommandSample<N>,
        safe: bool,
        out: &mut PlantState<N>,
    ) {
        let (ls, lf) = (self.k.linear_structure, self.k.linear_flow);
        dispatch!(
            Mode::of(self.timing, safe),
            ls,
            lf,
            self.derivative(s, held, cmd, out)
        )
    }
}

/// [`Model::derivative`] in one mode, with its held volts, for [`rk4_step_with`].
struct Stage<'a, const N: usize, M, const LS: bool, const LF: bool> {
    model: &'a Model<N>,
    held: &'a [f64; N],
    mode: core::marker::PhantomData<M>,
}

impl<const N: usize, M: DriveMode, const LS: bool, const LF: bool> Derivative<N>
    for Stage<'_, N, M, LS, LF>
{
    #[inline(always)]
    fn eval(&self, s: &PlantState<N>, cmd: &CommandSample<N>, out: &mut PlantState<N>) {
        self.model.derivative::<M, LS, LF>(s, self.held, cmd, out);
    }
}

/// How a linear model is advanced without RK4.
#[derive(Clone, Copy, Debug)]
pub enum LinearMap<const N: usize> {
    /// One map per substep (analog timing: the command inputs change every substep).
    Substep(Propagator<N>),
    /// One map per controller period (digital and mixed timing: only held volts).
    Period(HeldPropagator<N>),
}

/// Where a [`Simulation`] keeps the dense propagator of a linear model: [`Dense`] inline
/// (36 N^2 floats, 166 kB at N = 24), or nowhere ([`RungeKuttaOnly`], which always integrates
/// with RK4). The storage is a type so that it costs nothing where it is not used.
pub trait PropagatorStore<const N: usize>:
    Clone + core::fmt::Debug + Send + Sync + 'static
{
    /// Whether this store can hold a propagator.
    const HOLDS: bool;
    /// A store holding `map` (`None` from a store that holds none).
    fn holding(map: Option<LinearMap<N>>) -> Self;
    /// The propagator held, if any.
    fn map(&self) -> Option<&LinearMap<N>>;
}

/// A propagator kept inline in the simulation: the default, and what
/// [`Integrator::Propagator`] needs.
#[derive(Clone, Copy, Debug)]
pub struct Dense<const N: usize>(Option<LinearMap<N>>);

impl<const N: usize> PropagatorStore<N> for Dense<N> {
    const HOLDS: bool = true;
    fn holding(map: Option<LinearMap<N>>) -> Self {
        Dense(map)
    }
    #[inline(always)]
    fn map(&self) -> Option<&LinearMap<N>> {
        self.0.as_ref()
    }
}

/// No propagator storage: [`Integrator::Auto`] integrates with RK4 and
/// [`Integrator::Propagator`] is refused. For simulations of many masses, where the dense
/// map would be larger than the rest of the simulation and slower than RK4.
#[derive(Clone, Copy, Debug)]
pub struct RungeKuttaOnly;

impl<const N: usize> PropagatorStore<N> for RungeKuttaOnly {
    const HOLDS: bool = false;
    fn holding(_: Option<LinearMap<N>>) -> Self {
        RungeKuttaOnly
    }
    #[inline(always)]
    fn map(&self) -> Option<&LinearMap<N>> {
        None
    }
}

/// A running closed-loop simulation driven by command source `C`, keeping its propagator
/// in `S` ([`Dense`] unless named).
#[derive(Clone, Debug)]
pub struct Simulation<const N: usize, C, S = Dense<N>> {
    model: Model<N>,
    command: C,
    state: PlantState<N>,
    steps: u64,
    period: f64,
    substep: f64,
    substeps: usize,
    /// RK4 substeps per period while the volts are held and no interlock has tripped
    /// (digital timing, no inner loop): `substeps`, or fewer under [`Integrator::Auto`].
    held_substeps: usize,
    /// Their length, `period / held_substeps` (computed once, off the step path).
    held_substep: f64,
    sensors: [[Sensor; 4]; N],
    /// Actuators whose four sampled channels are all perfect (gain 1, no noise, ADC or
    /// delay): their readings are the true values, bit for bit, without the channel work.
    ideal_sensors: [bool; N],
    output_delay: [DelayLine; N],
    limits: [Limits; N],
    bounds: [StateBounds; N],
    trip: Option<Trip>,
    shutdown: Shutdown,
    /// Each valve's drive volts at the trip, which the shutdown ramps down.
    trip_volts: [f64; N],
    propagator: S,
    fastest_eigenvalue: f64,
    /// Offsets `(s1, s2)` of the window where a sample's output acts.
    window: (f64, f64),
    /// Whether any controller reads the command at the window's ends.
    look_ahead: bool,
    /// Force-loop periods per controller period (digital timing).
    inner: usize,
    /// Whether a tripped period may take the period map ([`Self::advance_tripped`]).
    tripped_by_map: bool,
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
    /// Validate `config`, check RK4 stability, and start at rest at t = 0, with the
    /// propagator's storage inline ([`Dense`]).
    pub fn new(config: &Config<N>, command: C) -> Result<Self, Error> {
        Self::with_store(config, command)
    }
}

impl<const N: usize, C: Command<N>, S: PropagatorStore<N>> Simulation<N, C, S> {
    /// [`Simulation::new`] with the propagator kept in `S`.
    pub fn with_store(config: &Config<N>, command: C) -> Result<Self, Error> {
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
        let inner = clock.force_loop_multiple;
        if inner == 0 || inner > MAX_FORCE_LOOP_MULTIPLE {
            return Err(invalid(
                Field::ForceLoop,
                0,
                inner as f64,
                "a force-loop multiple from 1 to 64",
            ));
        }
        if inner > 1 && clock.timing != Timing::Digital {
            return Err(invalid(
                Field::ForceLoop,
                0,
                inner as f64,
                "a force-loop multiple of 1 unless the timing is digital",
            ));
        }
        if clock.substeps % inner != 0 {
            return Err(invalid(
                Field::Substeps,
                0,
                clock.substeps as f64,
                "substeps a multiple of the force-loop multiple",
            ));
        }
        let period = 1.0 / clock.rate;
        for (i, p) in config.controllers.iter().enumerate() {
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
            config.controller(i)?;
            if p.velocity_source == VelocitySource::Precorrected
                && p.correction != Correction::None
                && !command.has_expected_response()
            {
                return Err(Error::NoExpectedResponse { actuator: i });
            }
        }
        let controllers: [Controller; N] =
            core::array::from_fn(|i| Controller::from_validated(config.controller_params(i)));
        let mut model = Model::new(config.plant, controllers, config.sensors, clock.timing);
        let substep = period / clock.substeps as f64;
        // The relief valves open only after a trip but integrate with the same substep: a
        // relief stiffer than half of what RK4 integrates at this substep is slowed to it.
        model
            .k
            .hyd
            .cap_relief_rate(0.5 * RK4_CHECK_RADIUS / substep);
        let deriv =
            |s: &PlantState<N>, h: &[f64; N], c: &CommandSample<N>, o: &mut PlantState<N>| {
                model.derivative_dyn(s, h, c, false, o);
            };
        config.shutdown.validate()?;
        let tracking = fastest_eigenvalue(&deriv);
        let fastest = tracking.max(worst_flow_eigenvalue(&config.plant));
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
            Integrator::Auto => {
                S::HOLDS
                    && linear
                    && N <= match clock.timing {
                        Timing::Analog => PROPAGATOR_MAX_N_ANALOG,
                        Timing::Digital | Timing::Mixed => PROPAGATOR_MAX_N,
                    }
            }
            Integrator::Propagator if !linear => return Err(Error::PropagatorNeedsLinearModel),
            Integrator::Propagator if !S::HOLDS => return Err(Error::PropagatorNotStored),
            Integrator::Propagator => true,
        };
        let propagator = S::holding(use_propagator.then(|| {
            let step = Propagator::build(substep, &deriv);
            match clock.timing {
                Timing::Analog => LinearMap::Substep(step),
                Timing::Digital | Timing::Mixed => {
                    LinearMap::Period(HeldPropagator::compose(&step, clock.substeps / inner))
                }
            }
        }));
        // RK4 under held volts: as few substeps as stay stable and accurate (Auto only; a
        // tripped loop keeps the configured substep, which the relief rate was capped for).
        // Not for hysteretic stories, whose yielding the Jacobian at rest does not bound.
        let held_substeps = if config.integrator == Integrator::Auto
            && !use_propagator
            && clock.timing == Timing::Digital
            && inner == 1
            && config.plant.structure.is_linear()
        {
            merged_substeps(clock.substeps, period, fastest, tracking)
        } else {
            clock.substeps
        };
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
            held_substeps,
            held_substep: period / held_substeps as f64,
            sensors,
            ideal_sensors: config.sensors.map(|set| {
                [set.force, set.displacement, set.velocity, set.acceleration]
                    .iter()
                    .all(SensorParams::is_perfect)
            }),
            output_delay: [DelayLine::new(clock.delay); N],
            limits: config.limits,
            bounds: core::array::from_fn(|i| {
                StateBounds::of(&config.plant.actuators[i], &config.plant.valves[i])
            }),
            trip: None,
            shutdown: config.shutdown,
            trip_volts: [0.0; N],
            propagator,
            fastest_eigenvalue: fastest,
            window: Lead::of(&clock, 0).window(),
            look_ahead: model.controllers.iter().any(Controller::uses_look_ahead),
            inner,
            // Digital timing only: mixed timing's map holds its analog force loop, which a
            // trip opens.
            tripped_by_map: clock.timing == Timing::Digital
                && inner == 1
                && fastest * period <= TRIPPED_MAP_MAX_PHASE,
        })
    }

    /// The current plant state.
    pub fn state(&self) -> &PlantState<N> {
        &self.state
    }

    /// The current time (s): steps taken times the period.
    pub fn time(&self) -> f64 {
        // Through i64, one instruction on x86-64 (u64 takes a sequence): the same value for
        // any count below 2^63 (70 million years at 4096 Hz).
        self.steps as i64 as f64 * self.period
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

    /// RK4 substeps per controller period while the volts are held and no interlock has
    /// tripped: [`Clock::substeps`], or fewer where [`Integrator::Auto`] merged them
    /// (digital timing, RK4, linear stories; [`crate::integrate::merged_substeps`]). Their
    /// length is the period over this count.
    pub fn held_substeps(&self) -> usize {
        self.held_substeps
    }

    /// Whether the precomputed propagator advances the plant.
    pub fn uses_propagator(&self) -> bool {
        self.propagator.map().is_some()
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

    /// Controller `i`, to change its adaptive state (analysis, tests).
    pub fn controller_mut(&mut self, i: usize) -> Option<&mut Controller> {
        self.model.controllers.get_mut(i)
    }

    /// The derivative RK4 integrates at `state` under held volts `held` and command `cmd`,
    /// in the timing's own mode (not tripped). Off the step path: it lets eft-lab linearise
    /// the very model the simulation runs.
    pub fn derivative(
        &self,
        state: &PlantState<N>,
        held: &[f64; N],
        cmd: &CommandSample<N>,
    ) -> PlantState<N> {
        let mut out = PlantState::ZERO;
        self.model.derivative_dyn(state, held, cmd, false, &mut out);
        out
    }

    /// The volts the controller sends to its hold at a sample of `state` under the command
    /// `cmd` and its look-ahead `window` (at `t + s1`, `t + s2`), before the computation
    /// delay: the drive Ve (digital; analog: the drive applied now), or the reference
    /// Vc + Vvfc (mixed, or digital with an inner force loop). Copies of the controllers
    /// first see the samples of `history` (oldest first, at rest command), so a predictor
    /// with memory can be linearised too. The sensors are taken as perfect apart from
    /// their gains. Off the step path, for linearisation like [`Self::derivative`].
    pub fn sampled_volts(
        &self,
        history: &[PlantState<N>],
        state: &PlantState<N>,
        cmd: &CommandSample<N>,
        window: &[CommandSample<N>; 2],
    ) -> [f64; N] {
        // Copies: linearising must not advance the predictors' state.
        let mut controllers = self.model.controllers;
        let rest = CommandSample::ZERO;
        for past in history {
            self.controller_volts(&mut controllers, past, &rest, &[rest; 2]);
        }
        self.controller_volts(&mut controllers, state, cmd, window)
    }

    fn controller_volts(
        &self,
        controllers: &mut [Controller; N],
        state: &PlantState<N>,
        cmd: &CommandSample<N>,
        window: &[CommandSample<N>; 2],
    ) -> [f64; N] {
        let mut d = PlantState::ZERO;
        let force = if self.model.k.linear_structure {
            self.model.mechanics::<true>(state, &mut d)
        } else {
            self.model.mechanics::<false>(state, &mut d)
        };
        let mut volts = [0.0; N];
        for (i, (v, ctrl)) in volts.iter_mut().zip(controllers.iter_mut()).enumerate() {
            let inp = self.model.analog_input(i, state, &d.v, &force, cmd);
            *v = match self.model.timing {
                Timing::Analog => ctrl.continuous(&inp).drive_volts,
                Timing::Digital if self.inner == 1 => {
                    ctrl.update(&inp.looking_ahead(window, i)).drive_volts
                }
                Timing::Digital | Timing::Mixed => {
                    let (vc, vvfc) = ctrl.reference(&inp.looking_ahead(window, i));
                    vc + vvfc
                }
            };
        }
        volts
    }

    /// Force-loop periods per controller period (digital timing; 1 = no inner loop).
    pub fn force_loop_multiple(&self) -> usize {
        self.inner
    }

    /// The window `(s1, s2)` (s after a sample) over which a sample's output acts.
    pub fn window(&self) -> (f64, f64) {
        self.window
    }

    /// The drive of the inner force loop at `state` around held `reference` volts:
    /// `reference - CF F` through the load cell's gain. The step path's own law, public
    /// for linearisation.
    #[inline]
    pub fn inner_loop_volts(&self, state: &PlantState<N>, reference: &[f64; N]) -> [f64; N] {
        let mut drive = [0.0; N];
        for (i, d) in drive.iter_mut().enumerate() {
            let force = self.model.sensors[i].force.gain * self.model.k.hyd.force(i, state.p[i]);
            *d = self.model.controllers[i].force_loop(reference[i], force);
        }
        drive
    }

    /// Sample the loop at the current time, then advance it by one controller period.
    /// Returns what was observed and applied at the start of the period.
    pub fn step(&mut self) -> Result<Sample<N>, Error> {
        let t = self.time();
        let cmd = self.command.sample(t);
        let mut d = PlantState::ZERO;
        let force = if self.model.k.linear_structure {
            self.model.mechanics::<true>(&self.state, &mut d)
        } else {
            self.model.mechanics::<false>(&self.state, &mut d)
        };
        let acc = d.v;
        let mut held = [0.0; N];
        // The state at the sample is read from here on through the sample's own copy of it
        // (`self.state` is not copied again).
        let mut out = Sample {
            time: t,
            force_cmd: cmd.force,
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
        // The command where this sample's output will act, known before the test.
        let (s1, s2) = self.window;
        let window = if self.look_ahead {
            [self.command.sample(t + s1), self.command.sample(t + s2)]
        } else {
            [cmd, cmd]
        };
        for i in 0..N {
            let (c, drive) = match self.model.timing {
                Timing::Analog => {
                    let inp = self.model.analog_input(i, &self.state, &acc, &force, &cmd);
                    let c = self.model.controllers[i].continuous(&inp);
                    (c, c.drive_volts)
                }
                Timing::Digital if self.inner == 1 => {
                    let inp = self.sampled_input(i, &cmd, &window, &force, &acc);
                    let c = self.model.controllers[i].update(&inp);
                    held[i] = self.output_delay[i].push(c.drive_volts);
                    (c, held[i])
                }
                // An undelayed force loop (analog, or a faster inner one) around the held,
                // delayed command and correction.
                Timing::Digital | Timing::Mixed => {
                    let inp = self.sampled_input(i, &cmd, &window, &force, &acc);
                    let ctrl = &mut self.model.controllers[i];
                    let (vc, vvfc) = ctrl.reference(&inp);
                    held[i] = self.output_delay[i].push(vc + vvfc);
                    let loop_force = self.model.sensors[i].force.gain * force[i];
                    let c = ControllerOutput {
                        command_volts: vc,
                        correction_volts: vvfc,
                        feedback_volts: ctrl.params().cf * loop_force,
                        drive_volts: ctrl.force_loop(held[i], loop_force),
                    };
                    (c, c.drive_volts)
                }
            };
            out.command_volts[i] = c.command_volts;
            out.correction_volts[i] = c.correction_volts;
            out.feedback_volts[i] = c.feedback_volts;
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
        self.advance(t, &cmd, &held, safe);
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

    /// Check every actuator's interlock limits at the sample `out` at `t` (its state,
    /// actuator forces and spool openings) and keep the first trip: one pass without a
    /// branch per actuator or limit, the trip itself sought only once one is outside.
    #[inline(always)]
    fn check_interlocks(&mut self, t: f64, out: &Sample<N>) {
        if self.trip.is_some() {
            return;
        }
        let mut within = true;
        for i in 0..N {
            within &= self.limits[i].within(
                out.force[i],
                out.x[i],
                out.v[i],
                out.spool[i],
                out.pressure[i],
            );
        }
        if !within {
            self.record_trip(t, out);
        }
    }

    /// The trip of the first actuator outside its limits, in index order.
    #[cold]
    #[inline(never)]
    fn record_trip(&mut self, t: f64, out: &Sample<N>) {
        for (i, limits) in self.limits.iter().enumerate() {
            let p = out.pressure[i];
            if let Some((limit, value)) =
                limits.check(out.force[i], out.x[i], out.v[i], out.spool[i], p)
            {
                self.trip = Some(Trip {
                    limit,
                    actuator: i,
                    time: t,
                    value,
                    threshold: limits.threshold(limit, p),
                });
                return;
            }
        }
    }

    /// Measurements of actuator `i` through its sampled sensor channels.
    #[inline]
    fn sampled_input(
        &mut self,
        i: usize,
        cmd: &CommandSample<N>,
        window: &[CommandSample<N>; 2],
        force: &[f64; N],
        acc: &[f64; N],
    ) -> ControllerInput {
        if self.ideal_sensors[i] {
            return ControllerInput {
                force_cmd: cmd.force[i],
                force_cmd_rate: cmd.force_rate[i],
                expected_velocity: cmd.velocity[i],
                expected_acceleration: cmd.acceleration[i],
                force: force[i],
                displacement: self.state.x[i],
                velocity: self.state.v[i],
                acceleration: acc[i],
                ..ControllerInput::default()
            }
            .looking_ahead(window, i);
        }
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
            ..ControllerInput::default()
        }
        .looking_ahead(window, i)
    }

    /// After a trip: the drive of every valve at `t` under the shutdown (closed at once, or
    /// ramped from its value at the trip), into `held` and the sample. Off the tracking
    /// path, and kept out of `step` so its code does not grow the period's loop.
    #[cold]
    #[inline(never)]
    fn shut_down(&mut self, trip: Trip, t: f64, held: &mut [f64; N], out: &mut Sample<N>) {
        if trip.time == t {
            // Tripped at this sample: every actuator's drive is now known.
            self.trip_volts = out.drive_volts;
        }
        let share = self.shutdown.remaining(t - trip.time);
        out.tripped = true;
        for i in 0..N {
            held[i] = share * self.trip_volts[i];
            out.drive_volts[i] = held[i];
            let (alpha, q) = self.model.k.hyd.valve(i, held[i], out.pressure[i]);
            out.spool[i] = alpha;
            out.flow[i] = q;
        }
    }

    /// Integrate the plant over one controller period with `held` volts.
    #[inline(always)]
    fn advance(&mut self, t: f64, cmd: &CommandSample<N>, held: &[f64; N], safe: bool) {
        // The composed map (digital and mixed timing, no inner loop) inline in the step;
        // every other integration out of line.
        match self.propagator.map() {
            Some(LinearMap::Period(p)) if !safe && self.inner == 1 => {
                p.apply(&mut self.state, held)
            }
            _ if safe && self.tripped_by_map => self.advance_tripped(t, cmd, held),
            _ => self.advance_otherwise(t, cmd, held, safe),
        }
    }

    /// A tripped period of digital timing by the period map where the tripped oil column
    /// is the held one: every load pressure well below its relief and supply pressures
    /// ([`Hydraulics::well_below_relief_and_supply`]) at both ends of the period. The map
    /// is the same RK4 substeps composed, so there it gives RK4's state to rounding for
    /// about a third of the work; elsewhere the period is RK4 with the relief valves and
    /// cavitation, from the period's start.
    #[inline(never)]
    fn advance_tripped(&mut self, t: f64, cmd: &CommandSample<N>, held: &[f64; N]) {
        let hyd = &self.model.k.hyd;
        if let Some(LinearMap::Period(p)) = self.propagator.map() {
            if hyd.well_below_relief_and_supply(&self.state.p) {
                let start = self.state;
                p.apply(&mut self.state, held);
                if hyd.well_below_relief_and_supply(&self.state.p) {
                    return;
                }
                self.state = start;
            }
        }
        self.advance_otherwise(t, cmd, held, true);
    }

    /// [`Self::advance`] by the inner loop, the substep map or RK4.
    #[inline(never)]
    fn advance_otherwise(&mut self, t: f64, cmd: &CommandSample<N>, held: &[f64; N], safe: bool) {
        if !safe && self.inner > 1 {
            self.advance_inner(held);
            return;
        }
        // (A period map without an inner loop is `advance`'s own case.)
        if let (false, Some(LinearMap::Substep(p))) = (safe, self.propagator.map()) {
            let mut inputs = StepInputs {
                held: *held,
                start: *cmd,
                end: CommandSample::ZERO,
            };
            for j in 0..self.substeps {
                inputs.end = self.command.sample(t + (j + 1) as f64 * self.substep);
                p.apply(&mut self.state, &inputs);
                inputs.start = inputs.end;
            }
            return;
        }
        let (ls, lf) = (self.model.k.linear_structure, self.model.k.linear_flow);
        // Unmerged, `held_substep` is `substep` bit for bit (the same division).
        let (n, h) = if safe {
            (self.substeps, self.substep)
        } else {
            (self.held_substeps, self.held_substep)
        };
        dispatch!(
            Mode::of(self.model.timing, safe),
            ls,
            lf,
            self.rk4_period(t, *cmd, held, n, h)
        )
    }

    /// The inner force loop of digital timing: `inner` periods, each sampling the load
    /// cell and holding `reference - CF F` over its share of the substeps.
    fn advance_inner(&mut self, reference: &[f64; N]) {
        let substeps = self.substeps / self.inner;
        for _ in 0..self.inner {
            let drive = self.inner_loop_volts(&self.state, reference);
            match self.propagator.map() {
                Some(LinearMap::Period(p)) => p.apply(&mut self.state, &drive),
                _ => self.rk4_held(&drive, substeps),
            }
        }
    }

    /// RK4 over `substeps` substeps with `held` volts on the valves.
    fn rk4_held(&mut self, held: &[f64; N], substeps: usize) {
        let t = self.time();
        let none = CommandSample::ZERO;
        let (ls, lf) = (self.model.k.linear_structure, self.model.k.linear_flow);
        let h = self.substep;
        dispatch!(
            Mode::Held,
            ls,
            lf,
            self.rk4_period(t, none, held, substeps, h)
        )
    }

    /// RK4 over `n` substeps of length `h` in drive mode `M`; the command is sampled at
    /// every substep end only where the derivative reads it (analog mode).
    #[inline(always)]
    fn rk4_period<M: DriveMode, const LS: bool, const LF: bool>(
        &mut self,
        t: f64,
        cmd: CommandSample<N>,
        held: &[f64; N],
        n: usize,
        h: f64,
    ) {
        let Simulation {
            model,
            command,
            state,
            ..
        } = self;
        let deriv = Stage::<N, M, LS, LF> {
            model,
            held,
            mode: core::marker::PhantomData,
        };
        if M::READS_COMMAND {
            let mut start = cmd;
            for j in 0..n {
                let end = command.sample(t + (j + 1) as f64 * h);
                let mid = CommandSample::lerp(&start, &end, 0.5);
                rk4_step_with::<N, LS, _>(state, h, [&start, &mid, &end], &deriv);
                if !LS {
                    model.plant.project(state);
                }
                start = end;
            }
        } else {
            let none = CommandSample::ZERO;
            for _ in 0..n {
                rk4_step_with::<N, LS, _>(state, h, [&none, &none, &none], &deriv);
                if !LS {
                    model.plant.project(state);
                }
            }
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
