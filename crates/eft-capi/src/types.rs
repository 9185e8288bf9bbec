//! The C-visible types and codes: `#[repr(C)]` structs, `uint32_t` choice codes and the
//! status codes. cbindgen writes `include/eft.h` from this file and the function modules.

use core::ffi::CStr;

/// The ABI version: raised whenever a struct, a code or a signature changes.
pub const EFT_ABI_VERSION: u32 = 1;

/// The result of every fallible call: 0 is success, a positive value a valid result with
/// something to note, a negative value an error (nothing written but the error details).
pub type EftStatus = i32;

/// Success.
pub const EFT_OK: EftStatus = 0;
/// The sample is valid, and an interlock has tripped at or before it: the valves are being
/// shut down (`eft_sim_trip` tells which limit, when).
pub const EFT_TRIPPED: EftStatus = 1;
/// A required pointer argument was NULL.
pub const EFT_ERR_NULL: EftStatus = -1;
/// A parameter is out of its range or an unknown code; `EftError` names it (`field`,
/// `index`, `value`).
pub const EFT_ERR_BAD_PARAM: EftStatus = -2;
/// A per-call input is not finite, or too few ground samples were passed; `EftError.field`
/// names it.
pub const EFT_ERR_BAD_INPUT: EftStatus = -3;
/// The memory passed is too small or misaligned; `EftError.value` is the size or alignment
/// needed (bytes).
pub const EFT_ERR_MEMORY: EftStatus = -4;
/// RK4 cannot integrate the loop at this substep; `EftError.value` is the longest stable
/// substep (s): raise the substeps or the rate.
pub const EFT_ERR_UNSTABLE: EftStatus = -5;
/// The state left its divergence bounds (a thousand times its physical limit) or became
/// non-finite: the run diverged. The simulation stays stopped (every later step returns
/// this again); `EftError` names the state variable, time and value.
pub const EFT_ERR_DIVERGED: EftStatus = -6;
/// A combination this ABI does not offer (the precorrected velocity source in the
/// simulation, which needs the expected response computed before the test).
pub const EFT_ERR_UNSUPPORTED: EftStatus = -7;
/// A Rust panic was caught at the boundary (a bug: please report it). The object is
/// poisoned: every later call on it returns this again.
pub const EFT_ERR_PANIC: EftStatus = -100;

/// Timing: continuous force loop and correction (analog electronics).
pub const EFT_TIMING_ANALOG: u32 = 0;
/// Timing: sampled controller, zero-order hold, computation delay.
pub const EFT_TIMING_DIGITAL: u32 = 1;
/// Timing: analog force loop; command and correction through a held, delayed DAC.
pub const EFT_TIMING_MIXED: u32 = 2;

/// Correction: none (the paper's failing baseline).
pub const EFT_CORRECTION_NONE: u32 = 0;
/// Correction: linear, `Vvfc = A v / (Kv Kc)` (Fig. 9).
pub const EFT_CORRECTION_LINEAR: u32 = 1;
/// Correction: nonlinear, matching the flow law of eq. 13 (Fig. 11).
pub const EFT_CORRECTION_NONLINEAR: u32 = 2;

/// Velocity source: the velocity transducer.
pub const EFT_VELOCITY_MEASURED: u32 = 0;
/// Velocity source: the expected velocity computed before the test (controller alone only).
pub const EFT_VELOCITY_PRECORRECTED: u32 = 1;

/// Prediction: the measured velocity as it is.
pub const EFT_PREDICTION_NONE: u32 = 0;
/// Prediction: first order, `v + tau a`.
pub const EFT_PREDICTION_FIRST: u32 = 1;
/// Prediction: second order with the model's jerk.
pub const EFT_PREDICTION_SECOND: u32 = 2;
/// Prediction: the controller's model propagated exactly over the window.
pub const EFT_PREDICTION_MODEL: u32 = 3;
/// Prediction: cubic extrapolation of the last four velocity samples.
pub const EFT_PREDICTION_POLYNOMIAL: u32 = 4;
/// Prediction: second order with coefficients fitted online (recursive least squares).
pub const EFT_PREDICTION_ADAPTIVE: u32 = 5;

/// Story law: linear elastic.
pub const EFT_STORY_LINEAR: u32 = 0;
/// Story law: bilinear with kinematic hardening.
pub const EFT_STORY_BILINEAR: u32 = 1;
/// Story law: Bouc-Wen.
pub const EFT_STORY_BOUC_WEN: u32 = 2;

/// Valve: two-stage drive chain, `alpha = Kd Gain1 / R Ve`.
pub const EFT_VALVE_TWO_STAGE: u32 = 2;
/// Valve: three-stage drive chain with the inner spool loop.
pub const EFT_VALVE_THREE_STAGE: u32 = 3;

/// Flow law: linearised at null, `q = Kv alpha - Gv p` (eq. 14).
pub const EFT_FLOW_LINEAR: u32 = 0;
/// Flow law: `q = q_max alpha sqrt(1 - sgn(alpha) p / ps)` (eq. 13).
pub const EFT_FLOW_NONLINEAR: u32 = 1;

/// Integrator: the precomputed propagator for linear models, RK4 otherwise.
pub const EFT_INTEGRATOR_AUTO: u32 = 0;
/// Integrator: RK4.
pub const EFT_INTEGRATOR_RK4: u32 = 1;
/// Integrator: the precomputed linear map (linear models only).
pub const EFT_INTEGRATOR_PROPAGATOR: u32 = 2;

/// Interlock limit: actuator force |A p|.
pub const EFT_LIMIT_FORCE: u32 = 0;
/// Interlock limit: piston displacement from mid-stroke.
pub const EFT_LIMIT_STROKE: u32 = 1;
/// Interlock limit: piston velocity.
pub const EFT_LIMIT_VELOCITY: u32 = 2;
/// Interlock limit: spool opening.
pub const EFT_LIMIT_SPOOL: u32 = 3;
/// Interlock limit: load pressure.
pub const EFT_LIMIT_PRESSURE: u32 = 4;

// `EftError.field`: 1-25 are eft-core's parameter fields (its `Field`, in order), 40-43
// the state variables of a divergence, 60 and up what only this ABI checks.
/// Field: lumped mass (kg), also the command mass.
pub const EFT_FIELD_MASS: u32 = 1;
/// Field: story stiffness (N/m).
pub const EFT_FIELD_STORY_STIFFNESS: u32 = 2;
/// Field: story dashpot (N s/m).
pub const EFT_FIELD_STORY_DAMPING: u32 = 3;
/// Field: a Rayleigh coefficient.
pub const EFT_FIELD_RAYLEIGH: u32 = 4;
/// Field: a hysteresis parameter.
pub const EFT_FIELD_HYSTERESIS: u32 = 5;
/// Field: piston area (m^2).
pub const EFT_FIELD_AREA: u32 = 6;
/// Field: oil compressibility C12 (m^5/N).
pub const EFT_FIELD_COMPRESSIBILITY: u32 = 7;
/// Field: actuator leakage (m^5/(N s)).
pub const EFT_FIELD_LEAKAGE: u32 = 8;
/// Field: supply pressure (Pa).
pub const EFT_FIELD_SUPPLY_PRESSURE: u32 = 9;
/// Field: oil bulk modulus (Pa).
pub const EFT_FIELD_BULK_MODULUS: u32 = 10;
/// Field: cross-port relief pressure (Pa).
pub const EFT_FIELD_RELIEF_PRESSURE: u32 = 11;
/// Field: ramp-down time after a trip (s).
pub const EFT_FIELD_SHUTDOWN: u32 = 12;
/// Field: a valve drive gain (Kd, Gain1, Gain2, Ksp, R).
pub const EFT_FIELD_VALVE_DRIVE: u32 = 13;
/// Field: valve flow gain Kv or maximum flow q_max (m^3/s).
pub const EFT_FIELD_VALVE_FLOW: u32 = 14;
/// Field: valve flow-pressure coefficient Gv.
pub const EFT_FIELD_VALVE_PRESSURE_COEFF: u32 = 15;
/// Field: force calibration CF (V/N).
pub const EFT_FIELD_CALIBRATION: u32 = 16;
/// Field: a correction parameter (gain scale, root floor).
pub const EFT_FIELD_CORRECTION: u32 = 17;
/// Field: controller rate (Hz).
pub const EFT_FIELD_RATE: u32 = 18;
/// Field: RK4 substeps per period.
pub const EFT_FIELD_SUBSTEPS: u32 = 19;
/// Field: computation delay (periods).
pub const EFT_FIELD_DELAY: u32 = 20;
/// Field: force-loop multiple.
pub const EFT_FIELD_FORCE_LOOP: u32 = 21;
/// Field: a sensor parameter (gain, noise, bits, range, delay).
pub const EFT_FIELD_SENSOR: u32 = 22;
/// Field: an interlock limit.
pub const EFT_FIELD_INTERLOCK: u32 = 23;
/// Field: a record or ground-acceleration sample.
pub const EFT_FIELD_RECORD: u32 = 24;
/// Field: a caller buffer.
pub const EFT_FIELD_BUFFER: u32 = 25;
/// State variable of a divergence: displacement (m).
pub const EFT_FIELD_STATE_DISPLACEMENT: u32 = 40;
/// State variable of a divergence: velocity (m/s).
pub const EFT_FIELD_STATE_VELOCITY: u32 = 41;
/// State variable of a divergence: load pressure (Pa).
pub const EFT_FIELD_STATE_PRESSURE: u32 = 42;
/// State variable of a divergence: hysteretic variable (m).
pub const EFT_FIELD_STATE_HYSTERETIC: u32 = 43;
/// Field: the timing code.
pub const EFT_FIELD_TIMING: u32 = 60;
/// Field: the correction code.
pub const EFT_FIELD_CORRECTION_LAW: u32 = 61;
/// Field: the velocity source code.
pub const EFT_FIELD_VELOCITY_SOURCE: u32 = 62;
/// Field: the prediction code.
pub const EFT_FIELD_PREDICTION: u32 = 63;
/// Field: the feedforward flag (0 or 1).
pub const EFT_FIELD_FEEDFORWARD: u32 = 64;
/// Field: the story law code.
pub const EFT_FIELD_STORY_LAW: u32 = 65;
/// Field: the valve stages code.
pub const EFT_FIELD_VALVE_STAGES: u32 = 66;
/// Field: the flow law code.
pub const EFT_FIELD_FLOW_LAW: u32 = 67;
/// Field: the integrator code (or the propagator asked for a nonlinear model).
pub const EFT_FIELD_INTEGRATOR: u32 = 68;
/// Field: the memory passed to an init call.
pub const EFT_FIELD_MEMORY: u32 = 69;
/// Field: the number of ground samples passed to `eft_sim_step`.
pub const EFT_FIELD_GROUND_COUNT: u32 = 70;
/// Field: a controller input (`index`: 0 force_cmd, 1 force_cmd_rate, 2 expected_velocity,
/// 3 expected_acceleration, 4 force, 5 displacement, 6 velocity, 7 acceleration, 8 and 9
/// window_force_cmd, 10 window_expected_velocity).
pub const EFT_FIELD_CONTROLLER_INPUT: u32 = 71;

/// What went wrong, for the calls that take an `EftError *` (it may be NULL) and for
/// `eft_sim_error`. All zero but `status` when there is nothing to name.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftError {
    /// The status the call returned.
    pub status: EftStatus,
    /// `EFT_FIELD_*`: the parameter, input or state variable.
    pub field: u32,
    /// Its index (mass, story, actuator, sensor channel, input or sample).
    pub index: u32,
    /// The rejected value, or what is needed (bytes, the longest stable substep in s).
    pub value: f64,
    /// Simulation time (s) of a divergence.
    pub time: f64,
}

impl EftError {
    /// `status` with nothing to name.
    #[cfg(feature = "c-abi")]
    pub(crate) fn status(status: EftStatus) -> Self {
        EftError {
            status,
            ..EftError::default()
        }
    }

    /// `status` naming `field`, `index` and `value`.
    pub(crate) fn named(status: EftStatus, field: u32, index: usize, value: f64) -> Self {
        EftError {
            status,
            field,
            index: u32::try_from(index).unwrap_or(u32::MAX),
            value,
            time: 0.0,
        }
    }

    /// A memory argument that is too small or misaligned: `needed` bytes.
    #[cfg(feature = "c-abi")]
    pub(crate) fn memory(needed: f64) -> Self {
        Self::named(EFT_ERR_MEMORY, EFT_FIELD_MEMORY, 0, needed)
    }

    /// An unknown choice code in `field`.
    pub(crate) fn code(field: u32, value: u32) -> Self {
        Self::named(EFT_ERR_BAD_PARAM, field, 0, f64::from(value))
    }
}

/// The status, and the field, index and value it names: for Rust callers (eft-fmu), which
/// report the conversion's refusals as text.
impl core::fmt::Display for EftError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let text = |s: &'static CStr| s.to_str().unwrap_or("?");
        f.write_str(text(status_name(self.status)))?;
        if self.field != 0 {
            write!(
                f,
                ": {} {} (index {})",
                text(field_name(self.field)),
                self.value,
                self.index
            )?;
        }
        Ok(())
    }
}

/// Controller rate, plant substeps and computation delay.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftClock {
    /// `EFT_TIMING_*`.
    pub timing: u32,
    /// Controller rate (Hz); analog: the output and interlock rate.
    pub rate_hz: f64,
    /// RK4 substeps per controller period (the simulation's; the controller alone ignores it).
    pub substeps: u32,
    /// Computation delay (controller periods, at most 64 in the simulation).
    pub delay_periods: u32,
    /// Digital: force-loop periods per controller period (1 = no inner loop).
    pub force_loop_multiple: u32,
}

/// The controller's settings and its own model of the actuator, valve and structure.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftControllerParams {
    /// Force calibration CF (V/N): `Vc = CF f_cmd`, `Vf = CF F`.
    pub cf: f64,
    /// `EFT_CORRECTION_*`.
    pub correction: u32,
    /// `EFT_VELOCITY_*`.
    pub velocity_source: u32,
    /// `EFT_PREDICTION_*`.
    pub prediction: u32,
    /// 1: feed the command forward with its look-ahead; 0: off.
    pub feedforward: u32,
    /// Scale on the correction volts (1 = matched).
    pub correction_gain: f64,
    /// Assumed piston area A (m^2).
    pub area: f64,
    /// Assumed oil compressibility C12 (m^5/N).
    pub compressibility: f64,
    /// Assumed valve flow gain Kv (m^3/s).
    pub flow_gain: f64,
    /// Assumed valve maximum flow q_max (m^3/s).
    pub q_max: f64,
    /// Assumed valve drive gain Kc (1/V).
    pub kc: f64,
    /// Assumed supply pressure ps (Pa).
    pub supply_pressure: f64,
    /// Floor on the nonlinear correction's root, in (0, 1].
    pub min_root: f64,
    /// The model's mass (kg; 0 = no model), for the second, model and adaptive predictions.
    pub model_mass: f64,
    /// The model's stiffness at that mass (N/m).
    pub model_stiffness: f64,
    /// The model's damping at that mass (N s/m).
    pub model_damping: f64,
    /// The loop the controller runs in: where its output acts.
    pub clock: EftClock,
    /// Delay of the velocity channel (controller samples).
    pub velocity_delay_periods: u32,
}

/// One sample of what the controller reads (SI units).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftControllerInput {
    /// Command force f_cmd = -m ag (N).
    pub force_cmd: f64,
    /// Its rate (N/s), known from the command.
    pub force_cmd_rate: f64,
    /// Expected velocity (m/s), for the precorrected source.
    pub expected_velocity: f64,
    /// Expected acceleration (m/s^2).
    pub expected_acceleration: f64,
    /// Load cell (N).
    pub force: f64,
    /// LVDT (m).
    pub displacement: f64,
    /// Velocity transducer (m/s).
    pub velocity: f64,
    /// Accelerometer (m/s^2).
    pub acceleration: f64,
    /// Command force at the window's ends `t + s1`, `t + s2` (`eft_controller_info`), N;
    /// read only when `EftControllerInfo.uses_look_ahead` is 1.
    pub window_force_cmd: [f64; 2],
    /// Mean expected velocity over that window (m/s).
    pub window_expected_velocity: f64,
}

/// The controller's volts for one sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftControllerOutput {
    /// Command volts Vc = CF f (with the feedforward term when on).
    pub command_volts: f64,
    /// Correction volts Vvfc.
    pub correction_volts: f64,
    /// Feedback volts Vf = CF F.
    pub feedback_volts: f64,
    /// Servovalve command Ve = Vc + Vvfc - Vf: what the DAC writes.
    pub drive_volts: f64,
}

/// Facts of a built controller.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftControllerInfo {
    /// Start of the window where a sample's output acts (s after the sample).
    pub window_s1: f64,
    /// End of that window (s after the sample).
    pub window_s2: f64,
    /// 1 when the controller reads `window_force_cmd` / `window_expected_velocity`.
    pub uses_look_ahead: u32,
    /// The assumed force-loop pole a = (A / C12) Kv Kc CF (1/s).
    pub loop_pole: f64,
}

/// The shear-building story of the SDOF specimen and its mass.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftStructureParams {
    /// Mass (kg).
    pub mass: f64,
    /// Story stiffness k (N/m).
    pub stiffness: f64,
    /// Story dashpot c (N s/m).
    pub damping: f64,
    /// Rayleigh mass coefficient a0 (1/s).
    pub rayleigh_mass_coeff: f64,
    /// Rayleigh stiffness coefficient a1 (s).
    pub rayleigh_stiffness_coeff: f64,
    /// `EFT_STORY_*`.
    pub story_law: u32,
    /// Hysteretic laws: post-yield to initial stiffness ratio, in [0, 1).
    pub post_yield_ratio: f64,
    /// Hysteretic laws: yield drift (m).
    pub yield_drift: f64,
    /// Bouc-Wen: sharpness n (>= 1).
    pub exponent: f64,
    /// Bouc-Wen: share b = beta / (beta + gamma), in [0, 1].
    pub beta_share: f64,
}

/// The actuator: piston, oil column, leakage, supply.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftActuatorParams {
    /// Piston area A (m^2).
    pub area: f64,
    /// Oil compressibility C12 = V / (4 beta) (m^5/N).
    pub compressibility: f64,
    /// Leakage G (m^5/(N s)).
    pub leakage: f64,
    /// Supply pressure ps (Pa).
    pub supply_pressure: f64,
    /// Oil bulk modulus beta (Pa).
    pub bulk_modulus: f64,
    /// Cross-port relief pressure (Pa); INFINITY = no relief valves.
    pub relief_pressure: f64,
}

/// The servovalve: drive chain and flow law.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftValveParams {
    /// `EFT_VALVE_TWO_STAGE` or `EFT_VALVE_THREE_STAGE`.
    pub stages: u32,
    /// Mechanical gain Kd (opening per ampere).
    pub kd: f64,
    /// Controller gain Gain1 (V/V).
    pub gain1: f64,
    /// Inner spool-loop gain Gain2 (V/V; three-stage only).
    pub gain2: f64,
    /// Spool LVDT gain Ksp (opening per volt; three-stage only).
    pub ksp: f64,
    /// Controller resistance R (ohm).
    pub r_ohm: f64,
    /// Maximum flow q_max (m^3/s).
    pub q_max: f64,
    /// Linear flow gain Kv (m^3/s).
    pub flow_gain: f64,
    /// Linear flow-pressure coefficient Gv (m^5/(N s)).
    pub pressure_coeff: f64,
    /// `EFT_FLOW_*`.
    pub flow_law: u32,
}

/// One sensor channel, in its SI unit.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftSensorParams {
    /// Calibration gain (1 = exact).
    pub gain: f64,
    /// White-noise standard deviation per sample.
    pub noise_std: f64,
    /// ADC bits (0 = none, at most 52).
    pub bits: u32,
    /// ADC full scale +-range (needed when bits > 0).
    pub range: f64,
    /// Delay (controller samples, at most 64).
    pub delay_periods: u32,
}

/// The four sensor channels.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftSensorSet {
    /// Load cell (N).
    pub force: EftSensorParams,
    /// LVDT (m).
    pub displacement: EftSensorParams,
    /// Velocity transducer (m/s).
    pub velocity: EftSensorParams,
    /// Accelerometer (m/s^2).
    pub acceleration: EftSensorParams,
}

/// Interlock limits; INFINITY switches one off.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftLimits {
    /// Largest |force| (N).
    pub force: f64,
    /// Largest |displacement| from mid-stroke (m).
    pub stroke: f64,
    /// Largest |velocity| (m/s) at no load.
    pub velocity: f64,
    /// Largest |spool opening|.
    pub spool: f64,
    /// Largest |load pressure| (Pa).
    pub pressure: f64,
    /// Load assistance of the velocity limit (1/Pa; 0 = fixed limit).
    pub velocity_assist: f64,
}

/// Everything the SDOF simulation needs besides the ground motion.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EftSimParams {
    /// The specimen.
    pub structure: EftStructureParams,
    /// The actuator.
    pub actuator: EftActuatorParams,
    /// The servovalve.
    pub valve: EftValveParams,
    /// The controller; its clock is the simulation's, and its velocity delay must equal
    /// `sensors.velocity.delay_periods`.
    pub controller: EftControllerParams,
    /// Mass the command `f_cmd = -m ag` is formed with (kg): the controller's assumption.
    pub command_mass: f64,
    /// The sensors.
    pub sensors: EftSensorSet,
    /// The interlock limits.
    pub limits: EftLimits,
    /// `EFT_INTEGRATOR_*`.
    pub integrator: u32,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// After a trip, ramp each valve's drive to zero over this time (s); 0 closes at once.
    pub ramp_down_s: f64,
}

/// What one simulation step observed and applied at the period's start (SI units, volts).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftSample {
    /// Time (s).
    pub time: f64,
    /// Command force f_cmd (N).
    pub force_cmd: f64,
    /// Command volts Vc.
    pub command_volts: f64,
    /// Correction volts Vvfc.
    pub correction_volts: f64,
    /// Feedback volts Vf.
    pub feedback_volts: f64,
    /// Volts applied to the valve now (after hold, delay and interlock).
    pub drive_volts: f64,
    /// Spool opening alpha.
    pub spool: f64,
    /// Flow into the actuator (m^3/s).
    pub flow: f64,
    /// Load pressure (Pa).
    pub pressure: f64,
    /// Actuator force A p (N).
    pub force: f64,
    /// Displacement of the mass relative to the ground (m).
    pub displacement: f64,
    /// Velocity (m/s).
    pub velocity: f64,
    /// Acceleration (m/s^2).
    pub acceleration: f64,
    /// 1 once an interlock has tripped.
    pub tripped: u32,
}

/// Facts of a built simulation.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftSimInfo {
    /// Current time (s): steps times the period.
    pub time: f64,
    /// Controller periods taken.
    pub steps: u64,
    /// Controller period (s).
    pub period: f64,
    /// Ground samples each `eft_sim_step` needs: at t, t + T, ..., covering the window
    /// where the sample's output acts.
    pub ground_samples: u32,
    /// 1 when the precomputed propagator advances the plant.
    pub uses_propagator: u32,
    /// Fastest eigenvalue magnitude the stability check found (1/s).
    pub fastest_eigenvalue: f64,
}

/// An interlock trip.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct EftTrip {
    /// `EFT_LIMIT_*`.
    pub limit: u32,
    /// Actuator (0-based).
    pub actuator: u32,
    /// Time of the trip (s).
    pub time: f64,
    /// The value that exceeded the limit (SI).
    pub value: f64,
    /// The limit (SI).
    pub threshold: f64,
}

/// A ground-acceleration record in caller memory.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct EftRecord {
    /// Samples (m/s^2) at t = k dt.
    pub samples: *const f64,
    /// Number of samples.
    pub len: usize,
    /// Sample interval (s), > 0.
    pub dt: f64,
}

/// The name of `status`.
pub(crate) fn status_name(status: EftStatus) -> &'static CStr {
    match status {
        EFT_OK => c"ok",
        EFT_TRIPPED => c"interlock tripped",
        EFT_ERR_NULL => c"null pointer",
        EFT_ERR_BAD_PARAM => c"bad parameter",
        EFT_ERR_BAD_INPUT => c"bad input",
        EFT_ERR_MEMORY => c"memory too small or misaligned",
        EFT_ERR_UNSTABLE => c"RK4 substep unstable",
        EFT_ERR_DIVERGED => c"simulation diverged",
        EFT_ERR_UNSUPPORTED => c"unsupported",
        EFT_ERR_PANIC => c"internal error (panic caught)",
        _ => c"unknown status",
    }
}

/// The name of field code `field`: eft-core's own name for its fields.
pub(crate) fn field_name(field: u32) -> &'static CStr {
    match field {
        EFT_FIELD_MASS => c"mass",
        EFT_FIELD_STORY_STIFFNESS => c"story stiffness",
        EFT_FIELD_STORY_DAMPING => c"story damping",
        EFT_FIELD_RAYLEIGH => c"rayleigh coefficient",
        EFT_FIELD_HYSTERESIS => c"hysteresis parameter",
        EFT_FIELD_AREA => c"piston area",
        EFT_FIELD_COMPRESSIBILITY => c"oil compressibility C12",
        EFT_FIELD_LEAKAGE => c"actuator leakage",
        EFT_FIELD_SUPPLY_PRESSURE => c"supply pressure",
        EFT_FIELD_BULK_MODULUS => c"oil bulk modulus",
        EFT_FIELD_RELIEF_PRESSURE => c"relief pressure",
        EFT_FIELD_SHUTDOWN => c"ramp-down time",
        EFT_FIELD_VALVE_DRIVE => c"valve drive gain",
        EFT_FIELD_VALVE_FLOW => c"valve flow gain",
        EFT_FIELD_VALVE_PRESSURE_COEFF => c"valve flow-pressure coefficient",
        EFT_FIELD_CALIBRATION => c"force calibration CF",
        EFT_FIELD_CORRECTION => c"correction parameter",
        EFT_FIELD_RATE => c"controller rate",
        EFT_FIELD_SUBSTEPS => c"substeps",
        EFT_FIELD_DELAY => c"computation delay",
        EFT_FIELD_FORCE_LOOP => c"force-loop multiple",
        EFT_FIELD_SENSOR => c"sensor parameter",
        EFT_FIELD_INTERLOCK => c"interlock limit",
        EFT_FIELD_RECORD => c"record sample",
        EFT_FIELD_BUFFER => c"output buffer",
        EFT_FIELD_STATE_DISPLACEMENT => c"displacement",
        EFT_FIELD_STATE_VELOCITY => c"velocity",
        EFT_FIELD_STATE_PRESSURE => c"pressure",
        EFT_FIELD_STATE_HYSTERETIC => c"hysteretic variable",
        EFT_FIELD_TIMING => c"timing",
        EFT_FIELD_CORRECTION_LAW => c"correction",
        EFT_FIELD_VELOCITY_SOURCE => c"velocity source",
        EFT_FIELD_PREDICTION => c"prediction",
        EFT_FIELD_FEEDFORWARD => c"feedforward",
        EFT_FIELD_STORY_LAW => c"story law",
        EFT_FIELD_VALVE_STAGES => c"valve stages",
        EFT_FIELD_FLOW_LAW => c"flow law",
        EFT_FIELD_INTEGRATOR => c"integrator",
        EFT_FIELD_MEMORY => c"memory",
        EFT_FIELD_GROUND_COUNT => c"ground sample count",
        EFT_FIELD_CONTROLLER_INPUT => c"controller input",
        _ => c"unknown field",
    }
}
