//! One error type for set-up and stepping; every variant carries the facts a user needs.

use core::fmt;

/// Which quantity of a configuration or of the state an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Lumped mass of a floor (kg).
    Mass,
    /// Story stiffness (N/m).
    StoryStiffness,
    /// Story dashpot (N s/m).
    StoryDamping,
    /// Rayleigh damping coefficient.
    Rayleigh,
    /// Hysteresis parameter of a story (post-yield ratio, yield drift, exponent, beta share).
    Hysteresis,
    /// Piston area (m^2).
    Area,
    /// Oil compressibility C12 = V / (4 beta) (m^5/N).
    Compressibility,
    /// Actuator leakage G (m^5/(N s)).
    Leakage,
    /// Hydraulic supply pressure (Pa).
    SupplyPressure,
    /// Oil bulk modulus (Pa).
    BulkModulus,
    /// Cross-port relief pressure (Pa).
    ReliefPressure,
    /// Ramp-down time after a trip (s).
    Shutdown,
    /// Valve drive chain gain (Kd, Gain1, Gain2, Ksp, R).
    ValveDrive,
    /// Valve flow gain Kv or maximum flow q_max (m^3/s).
    ValveFlow,
    /// Valve flow-pressure coefficient Gv (m^5/(N s)).
    ValvePressureCoefficient,
    /// Force-to-volts calibration CF (V/N).
    Calibration,
    /// A correction parameter (gain scale, bound of the nonlinear root, lead times).
    Correction,
    /// Controller rate (Hz).
    Rate,
    /// Plant substeps per controller period.
    Substeps,
    /// Computation delay (controller periods).
    Delay,
    /// Force-loop periods per controller period (the inner force loop).
    ForceLoop,
    /// A sensor parameter (gain, noise, bits, range, delay).
    Sensor,
    /// An interlock limit.
    Interlock,
    /// A record or command sample.
    Record,
    /// An output buffer passed by the caller.
    Buffer,
}

impl Field {
    /// The field's name as it reads in docs and configs.
    pub const fn name(self) -> &'static str {
        match self {
            Field::Mass => "mass",
            Field::StoryStiffness => "story stiffness",
            Field::StoryDamping => "story damping",
            Field::Rayleigh => "rayleigh coefficient",
            Field::Hysteresis => "hysteresis parameter",
            Field::Area => "piston area",
            Field::Compressibility => "oil compressibility C12",
            Field::Leakage => "actuator leakage",
            Field::SupplyPressure => "supply pressure",
            Field::BulkModulus => "oil bulk modulus",
            Field::ReliefPressure => "relief pressure",
            Field::Shutdown => "ramp-down time",
            Field::ValveDrive => "valve drive gain",
            Field::ValveFlow => "valve flow gain",
            Field::ValvePressureCoefficient => "valve flow-pressure coefficient",
            Field::Calibration => "force calibration CF",
            Field::Correction => "correction parameter",
            Field::Rate => "controller rate",
            Field::Substeps => "substeps",
            Field::Delay => "computation delay",
            Field::ForceLoop => "force-loop multiple",
            Field::Sensor => "sensor parameter",
            Field::Interlock => "interlock limit",
            Field::Record => "record sample",
            Field::Buffer => "output buffer",
        }
    }
}

/// Which part of the integrated state left its bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateVar {
    /// Displacement of a mass relative to the ground.
    Displacement,
    /// Velocity of a mass.
    Velocity,
    /// Actuator load pressure.
    Pressure,
    /// Hysteretic variable of a story.
    Hysteretic,
}

impl StateVar {
    /// The SI unit of the variable.
    pub const fn unit(self) -> &'static str {
        match self {
            StateVar::Displacement | StateVar::Hysteretic => "m",
            StateVar::Velocity => "m/s",
            StateVar::Pressure => "Pa",
        }
    }
}

/// Everything that can go wrong in eft-core.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// A parameter is out of its valid range; `index` is the mass, story or actuator (0-based).
    Invalid {
        /// The parameter.
        field: Field,
        /// Mass, story or actuator index it belongs to.
        index: usize,
        /// The rejected value.
        value: f64,
        /// What was expected, in words.
        expected: &'static str,
    },
    /// The RK4 substep is too long for the fastest eigenvalue of the linearised loop.
    UnstableStep {
        /// The substep asked for (s).
        substep: f64,
        /// Magnitude of the fastest eigenvalue found (1/s).
        fastest_eigenvalue: f64,
        /// The longest substep RK4 integrates stably (s).
        max_substep: f64,
    },
    /// The precorrected velocity source needs an expected response the command does not have.
    NoExpectedResponse {
        /// The actuator whose controller asked for it.
        actuator: usize,
    },
    /// The state became non-finite or left its divergence bounds
    /// ([`crate::state::StateBounds`]): the run diverged.
    Diverged {
        /// Simulation time (s) at the end of the controller period in which it happened.
        time: f64,
        /// The state variable that left its bounds.
        var: StateVar,
        /// The mass, story or actuator index.
        index: usize,
        /// Its value (SI unit of `var`; possibly NaN or infinite).
        value: f64,
        /// The bound it passed (infinite where only finiteness is required).
        bound: f64,
    },
    /// The propagator was asked for, but the model is nonlinear (nonlinear flow, hysteretic
    /// stories, or the nonlinear correction inside an analog loop).
    PropagatorNeedsLinearModel,
    /// The propagator was asked for, but the simulation was built without its storage
    /// ([`crate::sim::RungeKuttaOnly`], the std layer's choice above 24 masses).
    PropagatorNotStored,
    /// A caller-provided buffer has the wrong length.
    BufferLength {
        /// Which buffer (its argument name).
        name: &'static str,
        /// The length needed.
        expected: usize,
        /// The length given.
        got: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Invalid {
                field,
                index,
                value,
                expected,
            } => write!(
                f,
                "invalid {} at index {index}: {value} (expected {expected})",
                field.name()
            ),
            Error::UnstableStep {
                substep,
                fastest_eigenvalue,
                max_substep,
            } => write!(
                f,
                "RK4 substep {substep:.3e} s is unstable: the fastest eigenvalue of the linearised loop is \
                 {fastest_eigenvalue:.4e} 1/s, so the substep must be at most {max_substep:.3e} s \
                 (raise the substeps or the controller rate)"
            ),
            Error::NoExpectedResponse { actuator } => write!(
                f,
                "actuator {actuator} uses the precorrected velocity, but the command carries no expected response"
            ),
            Error::Diverged {
                time,
                var,
                index,
                value,
                bound,
            } if value.is_finite() => write!(
                f,
                "the simulation diverged at t = {time:.6} s: {var:?} of index {index} reached \
                 {value:.4e} {unit}, beyond {bound:.4e} {unit} (a thousand times its physical limit)",
                unit = var.unit()
            ),
            Error::Diverged {
                time, var, index, ..
            } => write!(
                f,
                "the simulation diverged at t = {time:.6} s: {var:?} of index {index} is not finite"
            ),
            Error::PropagatorNeedsLinearModel => write!(
                f,
                "the propagator integrates linear models only; use the RK4 integrator for \
                 nonlinear flow, hysteretic stories or an analog nonlinear correction"
            ),
            Error::PropagatorNotStored => write!(
                f,
                "the propagator is kept only for simulations of at most {} masses (above, \
                 RK4 is faster); use the auto or RK4 integrator",
                crate::sim::PROPAGATOR_MAX_N
            ),
            Error::BufferLength {
                name,
                expected,
                got,
            } => write!(f, "buffer `{name}` has length {got}, expected {expected}"),
        }
    }
}

impl core::error::Error for Error {}

/// Check that `value` is finite and strictly positive.
pub(crate) fn positive(field: Field, index: usize, value: f64) -> Result<(), Error> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Invalid {
            field,
            index,
            value,
            expected: "a finite value > 0",
        })
    }
}

/// Check that `value` is finite and not negative.
pub(crate) fn non_negative(field: Field, index: usize, value: f64) -> Result<(), Error> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::Invalid {
            field,
            index,
            value,
            expected: "a finite value >= 0",
        })
    }
}
