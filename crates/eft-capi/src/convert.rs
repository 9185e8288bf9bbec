//! C structs to eft-core's types and back. Only codes and layouts are translated here; every
//! range check is the core's own (`validate`), reported through `core_error`.

use eft_core::{
    Actuator, Clock, Config, ControllerParams, Correction, FlowLaw, Integrator, Lead, Limits,
    MassModel, Plant, Prediction, Rayleigh, SensorParams, SensorSet, Shutdown, Story, StoryLaw,
    Structure, Timing, Valve, ValveDrive, VelocitySource,
};
// What only the C functions' error reports use (the `c-abi` feature).
#[cfg(feature = "c-abi")]
use eft_core::{Error, Field, Limit, StateVar};

use crate::types::*;

/// The code of a core field (an exhaustive match: a new core field fails to compile here).
#[cfg(feature = "c-abi")]
pub(crate) fn field_code(field: Field) -> u32 {
    match field {
        Field::Mass => EFT_FIELD_MASS,
        Field::StoryStiffness => EFT_FIELD_STORY_STIFFNESS,
        Field::StoryDamping => EFT_FIELD_STORY_DAMPING,
        Field::Rayleigh => EFT_FIELD_RAYLEIGH,
        Field::Hysteresis => EFT_FIELD_HYSTERESIS,
        Field::Area => EFT_FIELD_AREA,
        Field::Compressibility => EFT_FIELD_COMPRESSIBILITY,
        Field::Leakage => EFT_FIELD_LEAKAGE,
        Field::SupplyPressure => EFT_FIELD_SUPPLY_PRESSURE,
        Field::BulkModulus => EFT_FIELD_BULK_MODULUS,
        Field::ReliefPressure => EFT_FIELD_RELIEF_PRESSURE,
        Field::Shutdown => EFT_FIELD_SHUTDOWN,
        Field::ValveDrive => EFT_FIELD_VALVE_DRIVE,
        Field::ValveFlow => EFT_FIELD_VALVE_FLOW,
        Field::ValvePressureCoefficient => EFT_FIELD_VALVE_PRESSURE_COEFF,
        Field::Calibration => EFT_FIELD_CALIBRATION,
        Field::Correction => EFT_FIELD_CORRECTION,
        Field::Rate => EFT_FIELD_RATE,
        Field::Substeps => EFT_FIELD_SUBSTEPS,
        Field::Delay => EFT_FIELD_DELAY,
        Field::ForceLoop => EFT_FIELD_FORCE_LOOP,
        Field::Sensor => EFT_FIELD_SENSOR,
        Field::Interlock => EFT_FIELD_INTERLOCK,
        Field::Record => EFT_FIELD_RECORD,
        Field::Buffer => EFT_FIELD_BUFFER,
    }
}

#[cfg(feature = "c-abi")]
fn state_code(var: StateVar) -> u32 {
    match var {
        StateVar::Displacement => EFT_FIELD_STATE_DISPLACEMENT,
        StateVar::Velocity => EFT_FIELD_STATE_VELOCITY,
        StateVar::Pressure => EFT_FIELD_STATE_PRESSURE,
        StateVar::Hysteretic => EFT_FIELD_STATE_HYSTERETIC,
    }
}

/// A core error as a status and its details.
#[cfg(feature = "c-abi")]
pub(crate) fn core_error(e: Error) -> EftError {
    match e {
        Error::Invalid {
            field,
            index,
            value,
            ..
        } => EftError::named(EFT_ERR_BAD_PARAM, field_code(field), index, value),
        Error::UnstableStep { max_substep, .. } => {
            EftError::named(EFT_ERR_UNSTABLE, EFT_FIELD_SUBSTEPS, 0, max_substep)
        }
        Error::NoExpectedResponse { actuator } => EftError::named(
            EFT_ERR_UNSUPPORTED,
            EFT_FIELD_VELOCITY_SOURCE,
            actuator,
            1.0,
        ),
        Error::Diverged {
            time,
            var,
            index,
            value,
            ..
        } => EftError {
            time,
            ..EftError::named(EFT_ERR_DIVERGED, state_code(var), index, value)
        },
        Error::PropagatorNeedsLinearModel | Error::PropagatorNotStored => EftError::named(
            EFT_ERR_BAD_PARAM,
            EFT_FIELD_INTEGRATOR,
            0,
            f64::from(EFT_INTEGRATOR_PROPAGATOR),
        ),
        Error::BufferLength { got, .. } => {
            EftError::named(EFT_ERR_BAD_PARAM, EFT_FIELD_BUFFER, 0, got as f64)
        }
    }
}

/// The code of a trip's limit.
#[cfg(feature = "c-abi")]
pub(crate) fn limit_code(limit: Limit) -> u32 {
    match limit {
        Limit::Force => EFT_LIMIT_FORCE,
        Limit::Stroke => EFT_LIMIT_STROKE,
        Limit::Velocity => EFT_LIMIT_VELOCITY,
        Limit::Spool => EFT_LIMIT_SPOOL,
        Limit::Pressure => EFT_LIMIT_PRESSURE,
    }
}

/// A core choice with a `uint32_t` code of the C ABI (`EFT_TIMING_*`, ...): the one table
/// between the two, read by this crate's conversions and by eft-fmu's parameter table.
pub trait Code: Copy {
    /// The `EFT_FIELD_*` code an unknown code of this choice is reported under.
    const FIELD: u32;
    /// The choice of `code`, or `None` for a code this ABI does not define.
    fn from_code(code: u32) -> Option<Self>;
    /// The code of the choice.
    fn code(self) -> u32;
}

/// One exhaustive match each way per choice, written once so the two directions cannot
/// disagree (and a new variant of a core choice fails to compile here).
macro_rules! codes {
    ($ty:ty, $field:expr, { $($code:ident => $value:path),+ $(,)? }) => {
        impl Code for $ty {
            const FIELD: u32 = $field;
            fn from_code(code: u32) -> Option<Self> {
                match code {
                    $($code => Some($value),)+
                    _ => None,
                }
            }
            fn code(self) -> u32 {
                match self {
                    $($value => $code,)+
                }
            }
        }
    };
}

codes!(Timing, EFT_FIELD_TIMING, {
    EFT_TIMING_ANALOG => Timing::Analog,
    EFT_TIMING_DIGITAL => Timing::Digital,
    EFT_TIMING_MIXED => Timing::Mixed,
});
codes!(Correction, EFT_FIELD_CORRECTION_LAW, {
    EFT_CORRECTION_NONE => Correction::None,
    EFT_CORRECTION_LINEAR => Correction::Linear,
    EFT_CORRECTION_NONLINEAR => Correction::Nonlinear,
});
codes!(VelocitySource, EFT_FIELD_VELOCITY_SOURCE, {
    EFT_VELOCITY_MEASURED => VelocitySource::Measured,
    EFT_VELOCITY_PRECORRECTED => VelocitySource::Precorrected,
});
codes!(Prediction, EFT_FIELD_PREDICTION, {
    EFT_PREDICTION_NONE => Prediction::None,
    EFT_PREDICTION_FIRST => Prediction::First,
    EFT_PREDICTION_SECOND => Prediction::Second,
    EFT_PREDICTION_MODEL => Prediction::Model,
    EFT_PREDICTION_POLYNOMIAL => Prediction::Polynomial,
    EFT_PREDICTION_ADAPTIVE => Prediction::Adaptive,
});
codes!(FlowLaw, EFT_FIELD_FLOW_LAW, {
    EFT_FLOW_LINEAR => FlowLaw::Linear,
    EFT_FLOW_NONLINEAR => FlowLaw::Nonlinear,
});
codes!(Integrator, EFT_FIELD_INTEGRATOR, {
    EFT_INTEGRATOR_AUTO => Integrator::Auto,
    EFT_INTEGRATOR_RK4 => Integrator::Rk4,
    EFT_INTEGRATOR_PROPAGATOR => Integrator::Propagator,
});

/// The choice of `code`, or the error naming its field.
fn decode<T: Code>(code: u32) -> Result<T, EftError> {
    T::from_code(code).ok_or(EftError::code(T::FIELD, code))
}

fn flag(code: u32, field: u32) -> Result<bool, EftError> {
    match code {
        0 => Ok(false),
        1 => Ok(true),
        other => Err(EftError::code(field, other)),
    }
}

pub(crate) fn clock(c: &EftClock) -> Result<Clock, EftError> {
    Ok(Clock {
        timing: decode(c.timing)?,
        rate: c.rate_hz,
        substeps: c.substeps as usize,
        delay: c.delay_periods as usize,
        force_loop_multiple: c.force_loop_multiple as usize,
    })
}

fn clock_of(c: &Clock) -> EftClock {
    EftClock {
        timing: c.timing.code(),
        rate_hz: c.rate,
        substeps: to_u32(c.substeps),
        delay_periods: to_u32(c.delay),
        force_loop_multiple: to_u32(c.force_loop_multiple),
    }
}

fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The controller's parameters, with the lead of its clock and velocity channel set by
/// the core's [`Lead::of`], the one place the simulation takes it from too. Only the codes
/// are checked here; the ranges are the core's (`ControllerParams::validate`).
impl TryFrom<&EftControllerParams> for ControllerParams {
    type Error = EftError;

    fn try_from(p: &EftControllerParams) -> Result<Self, EftError> {
        let clock = clock(&p.clock)?;
        Ok(ControllerParams {
            cf: p.cf,
            correction: decode(p.correction)?,
            velocity_source: decode(p.velocity_source)?,
            prediction: decode(p.prediction)?,
            feedforward: flag(p.feedforward, EFT_FIELD_FEEDFORWARD)?,
            correction_gain: p.correction_gain,
            area: p.area,
            compressibility: p.compressibility,
            flow_gain: p.flow_gain,
            q_max: p.q_max,
            kc: p.kc,
            supply_pressure: p.supply_pressure,
            min_root: p.min_root,
            model: MassModel {
                mass: p.model_mass,
                stiffness: p.model_stiffness,
                damping: p.model_damping,
            },
            lead: Lead::of(&clock, p.velocity_delay_periods as usize),
        })
    }
}

fn controller_of(
    p: &ControllerParams,
    clock: &Clock,
    velocity_delay: usize,
) -> EftControllerParams {
    EftControllerParams {
        cf: p.cf,
        correction: p.correction.code(),
        velocity_source: p.velocity_source.code(),
        prediction: p.prediction.code(),
        feedforward: u32::from(p.feedforward),
        correction_gain: p.correction_gain,
        area: p.area,
        compressibility: p.compressibility,
        flow_gain: p.flow_gain,
        q_max: p.q_max,
        kc: p.kc,
        supply_pressure: p.supply_pressure,
        min_root: p.min_root,
        model_mass: p.model.mass,
        model_stiffness: p.model.stiffness,
        model_damping: p.model.damping,
        clock: clock_of(clock),
        velocity_delay_periods: to_u32(velocity_delay),
    }
}

fn sensor(s: &EftSensorParams) -> SensorParams {
    SensorParams {
        gain: s.gain,
        noise_std: s.noise_std,
        bits: s.bits,
        range: s.range,
        delay: s.delay_periods as usize,
    }
}

fn sensor_of(s: &SensorParams) -> EftSensorParams {
    EftSensorParams {
        gain: s.gain,
        noise_std: s.noise_std,
        bits: s.bits,
        range: s.range,
        delay_periods: to_u32(s.delay),
    }
}

fn structure(s: &EftStructureParams) -> Result<Structure<1>, EftError> {
    let law = match s.story_law {
        EFT_STORY_LINEAR => StoryLaw::Linear,
        EFT_STORY_BILINEAR => StoryLaw::Bilinear {
            post_yield_ratio: s.post_yield_ratio,
            yield_drift: s.yield_drift,
        },
        EFT_STORY_BOUC_WEN => StoryLaw::BoucWen {
            post_yield_ratio: s.post_yield_ratio,
            yield_drift: s.yield_drift,
            exponent: s.exponent,
            beta_share: s.beta_share,
        },
        other => return Err(EftError::code(EFT_FIELD_STORY_LAW, other)),
    };
    Ok(Structure {
        mass: [s.mass],
        stories: [Story {
            law,
            ..Story::linear(s.stiffness, s.damping)
        }],
        rayleigh: Rayleigh {
            mass_coeff: s.rayleigh_mass_coeff,
            stiffness_coeff: s.rayleigh_stiffness_coeff,
        },
    })
}

fn structure_of(s: &Structure<1>) -> EftStructureParams {
    let story = &s.stories[0];
    let (story_law, post_yield_ratio, yield_drift, exponent, beta_share) = match story.law {
        StoryLaw::Linear => (EFT_STORY_LINEAR, 0.0, 0.0, 0.0, 0.0),
        StoryLaw::Bilinear {
            post_yield_ratio,
            yield_drift,
        } => (EFT_STORY_BILINEAR, post_yield_ratio, yield_drift, 0.0, 0.0),
        StoryLaw::BoucWen {
            post_yield_ratio,
            yield_drift,
            exponent,
            beta_share,
        } => (
            EFT_STORY_BOUC_WEN,
            post_yield_ratio,
            yield_drift,
            exponent,
            beta_share,
        ),
    };
    EftStructureParams {
        mass: s.mass[0],
        stiffness: story.stiffness,
        damping: story.damping,
        rayleigh_mass_coeff: s.rayleigh.mass_coeff,
        rayleigh_stiffness_coeff: s.rayleigh.stiffness_coeff,
        story_law,
        post_yield_ratio,
        yield_drift,
        exponent,
        beta_share,
    }
}

fn actuator(a: &EftActuatorParams) -> Actuator {
    Actuator {
        area: a.area,
        compressibility: a.compressibility,
        leakage: a.leakage,
        supply_pressure: a.supply_pressure,
        bulk_modulus: a.bulk_modulus,
        relief_pressure: a.relief_pressure,
    }
}

fn actuator_of(a: &Actuator) -> EftActuatorParams {
    EftActuatorParams {
        area: a.area,
        compressibility: a.compressibility,
        leakage: a.leakage,
        supply_pressure: a.supply_pressure,
        bulk_modulus: a.bulk_modulus,
        relief_pressure: a.relief_pressure,
    }
}

fn valve(v: &EftValveParams) -> Result<Valve, EftError> {
    let drive = match v.stages {
        EFT_VALVE_TWO_STAGE => ValveDrive::TwoStage {
            kd: v.kd,
            gain1: v.gain1,
            r: v.r_ohm,
        },
        EFT_VALVE_THREE_STAGE => ValveDrive::ThreeStage {
            kd: v.kd,
            gain1: v.gain1,
            gain2: v.gain2,
            ksp: v.ksp,
            r: v.r_ohm,
        },
        other => return Err(EftError::code(EFT_FIELD_VALVE_STAGES, other)),
    };
    Ok(Valve {
        drive,
        q_max: v.q_max,
        flow_gain: v.flow_gain,
        pressure_coeff: v.pressure_coeff,
        law: decode(v.flow_law)?,
    })
}

fn valve_of(v: &Valve) -> EftValveParams {
    let (stages, kd, gain1, gain2, ksp, r_ohm) = match v.drive {
        ValveDrive::TwoStage { kd, gain1, r } => (EFT_VALVE_TWO_STAGE, kd, gain1, 0.0, 0.0, r),
        ValveDrive::ThreeStage {
            kd,
            gain1,
            gain2,
            ksp,
            r,
        } => (EFT_VALVE_THREE_STAGE, kd, gain1, gain2, ksp, r),
    };
    EftValveParams {
        stages,
        kd,
        gain1,
        gain2,
        ksp,
        r_ohm,
        q_max: v.q_max,
        flow_gain: v.flow_gain,
        pressure_coeff: v.pressure_coeff,
        flow_law: v.law.code(),
    }
}

fn limits(l: &EftLimits) -> Limits {
    Limits {
        force: l.force,
        stroke: l.stroke,
        velocity: l.velocity,
        spool: l.spool,
        pressure: l.pressure,
        velocity_assist: l.velocity_assist,
    }
}

fn limits_of(l: &Limits) -> EftLimits {
    EftLimits {
        force: l.force,
        stroke: l.stroke,
        velocity: l.velocity,
        spool: l.spool,
        pressure: l.pressure,
        velocity_assist: l.velocity_assist,
    }
}

/// The core configuration of `p` (its command mass is `p.command_mass`, which the core
/// configuration does not hold). The controller's lead is left to [`Config::controller`],
/// which the simulation calls; the velocity delay the controller parameters carry must
/// agree with the velocity sensor's, which sets it there. Only the codes and that
/// agreement are checked here; the ranges are the core's, when it builds.
impl TryFrom<&EftSimParams> for Config<1> {
    type Error = EftError;

    fn try_from(p: &EftSimParams) -> Result<Self, EftError> {
        let clock = clock(&p.controller.clock)?;
        let ctrl = ControllerParams::try_from(&p.controller)?;
        let sensors = SensorSet {
            force: sensor(&p.sensors.force),
            displacement: sensor(&p.sensors.displacement),
            velocity: sensor(&p.sensors.velocity),
            acceleration: sensor(&p.sensors.acceleration),
        };
        if p.controller.velocity_delay_periods != p.sensors.velocity.delay_periods {
            return Err(EftError::named(
                EFT_ERR_BAD_PARAM,
                EFT_FIELD_SENSOR,
                0,
                f64::from(p.controller.velocity_delay_periods),
            ));
        }
        let shutdown = if p.ramp_down_s == 0.0 {
            Shutdown::Close
        } else {
            // The core refuses a ramp that is not a finite time > 0, naming the field.
            Shutdown::Ramp {
                seconds: p.ramp_down_s,
            }
        };
        Ok(Config {
            plant: Plant {
                structure: structure(&p.structure)?,
                actuators: [actuator(&p.actuator)],
                valves: [valve(&p.valve)?],
            },
            controllers: [ctrl],
            sensors: [sensors],
            limits: [limits(&p.limits)],
            clock,
            integrator: decode(p.integrator)?,
            seed: p.seed,
            shutdown,
        })
    }
}

impl EftSimParams {
    /// The C parameters of an SDOF core configuration whose command is formed on
    /// `command_mass` (kg).
    pub fn of(c: &Config<1>, command_mass: f64) -> EftSimParams {
        let s = &c.sensors[0];
        EftSimParams {
            structure: structure_of(&c.plant.structure),
            actuator: actuator_of(&c.plant.actuators[0]),
            valve: valve_of(&c.plant.valves[0]),
            controller: controller_of(&c.controllers[0], &c.clock, s.velocity.delay),
            command_mass,
            sensors: EftSensorSet {
                force: sensor_of(&s.force),
                displacement: sensor_of(&s.displacement),
                velocity: sensor_of(&s.velocity),
                acceleration: sensor_of(&s.acceleration),
            },
            limits: limits_of(&c.limits[0]),
            integrator: c.integrator.code(),
            seed: c.seed,
            ramp_down_s: match c.shutdown {
                Shutdown::Close => 0.0,
                Shutdown::Ramp { seconds } => seconds,
            },
        }
    }
}

/// The default simulation, what `eft_sim_params_default` writes: the paper's specimen,
/// actuator and 90 gpm three-stage valve (linear flow), a digital controller at 4096 Hz
/// with one period of delay and the linear correction, ideal sensors and physical
/// interlocks, the command formed on the specimen's mass. It is what `eft_lab`'s default
/// configuration resolves to (`tests/integration/controller.rs` compares the two field by
/// field).
impl Default for EftSimParams {
    fn default() -> Self {
        let c = Config::paper(Valve::gpm90(FlowLaw::Linear), Correction::Linear);
        EftSimParams::of(&c, c.plant.structure.mass[0])
    }
}

/// The default simulation's controller, what `eft_controller_params_default` writes.
impl Default for EftControllerParams {
    fn default() -> Self {
        EftSimParams::default().controller
    }
}

/// The record `r` as the core reads it, or `None` for NULL samples with a length, or an
/// interval that is not a finite number > 0.
///
/// # Safety
/// `r.samples` is NULL or points to `r.len` readable doubles that stay unchanged while the
/// returned record is used.
#[cfg(feature = "c-abi")]
pub(crate) unsafe fn record<'a>(r: &EftRecord) -> Option<eft_core::Record<'a>> {
    if !(r.dt.is_finite() && r.dt > 0.0) {
        return None;
    }
    let samples: &[f64] = if r.len == 0 {
        &[]
    } else if r.samples.is_null() {
        return None;
    } else {
        // SAFETY: non-null, and the caller guarantees `len` readable doubles.
        unsafe { core::slice::from_raw_parts(r.samples, r.len) }
    };
    Some(eft_core::Record { dt: r.dt, samples })
}
