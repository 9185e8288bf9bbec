//! One FMU instance: its parameters, inputs, model and the FMI 2.0 co-simulation state
//! machine, in safe Rust (the exported C functions in `lib.rs` only convert pointers).

use std::ffi::CString;

use crate::log::{CallbackFunctions, Sink};
use crate::model::{IO_SLOTS, Model};
use crate::params::{Access, Flat, Kind, Param, params};
use crate::variables::*;

/// `fmi2OK`.
pub(crate) const OK: i32 = 0;
/// `fmi2Warning`.
pub(crate) const WARNING: i32 = 1;
/// `fmi2Discard`.
pub(crate) const DISCARD: i32 = 2;
/// `fmi2Error`.
pub(crate) const ERROR: i32 = 3;
/// `fmi2Fatal`.
pub(crate) const FATAL: i32 = 4;

/// The log category of errors.
pub(crate) const CAT_ERROR: &core::ffi::CStr = c"logStatusError";
/// The log category of warnings.
pub(crate) const CAT_WARNING: &core::ffi::CStr = c"logStatusWarning";
/// The log category of information, sent only with debug logging on.
pub(crate) const CAT_EVENTS: &core::ffi::CStr = c"logEvents";

/// The FMI 2.0 co-simulation states an instance passes through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`: parameters may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Ready for `fmi2DoStep`.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// A step failed (the plant diverged, an input was not finite): reset or free it.
    Error,
    /// A panic was caught: only `fmi2FreeInstance` is left.
    Fatal,
}

/// The relative tolerance on the communication point and step (the step must be one
/// controller period, the point the instance's own time).
const TIME_TOLERANCE: f64 = 1e-6;

/// One instance of either FMU.
pub(crate) struct Instance {
    pub(crate) name: CString,
    pub(crate) callbacks: CallbackFunctions,
    /// Debug logging (the `logEvents` category) on.
    pub(crate) debug: bool,
    pub(crate) state: State,
    kind: Kind,
    /// The parameters of the resources file, for `fmi2Reset`.
    file_flat: Flat,
    /// The parameters now.
    flat: Flat,
    /// `fmi2SetupExperiment`'s start time: the instance's time is start + steps T.
    start: f64,
    /// Built from `flat` (None after a parameter changed, until it is needed).
    model: Option<Model>,
    /// The inputs (and the plant's volts) by value reference.
    io: [f64; IO_SLOTS],
    /// The time the last successful step ended at.
    last_time: f64,
}

impl Instance {
    /// An instance of `kind` with parameters `flat`, built and checked now: a bad
    /// parameter is refused at `fmi2Instantiate`.
    pub(crate) fn new(
        name: CString,
        callbacks: CallbackFunctions,
        debug: bool,
        kind: Kind,
        flat: Flat,
    ) -> Result<Self, String> {
        let model = Model::new(kind, &flat)?;
        Ok(Instance {
            name,
            callbacks,
            debug,
            state: State::Instantiated,
            kind,
            file_flat: flat,
            flat,
            start: 0.0,
            model: Some(model),
            io: [0.0; IO_SLOTS],
            last_time: 0.0,
        })
    }

    pub(crate) fn sink(&self) -> Sink<'_> {
        Sink {
            callbacks: &self.callbacks,
            name: &self.name,
        }
    }

    /// Log an error and return `fmi2Error` (its message buffer stays out of the callers'
    /// frames).
    #[cold]
    #[inline(never)]
    pub(crate) fn error(&self, args: core::fmt::Arguments<'_>) -> i32 {
        self.sink().log(ERROR, CAT_ERROR, args);
        ERROR
    }

    /// Log information when debug logging is on.
    pub(crate) fn event(&self, args: core::fmt::Arguments<'_>) {
        if self.debug {
            self.sink().log(OK, CAT_EVENTS, args);
        }
    }

    /// `fmi2Error` unless the instance is in one of `states`.
    fn expect(&self, call: &str, states: &[State]) -> Result<(), i32> {
        if states.contains(&self.state) {
            return Ok(());
        }
        Err(self.error(format_args!(
            "{call} is not allowed in the {:?} state (FMI 2.0 co-simulation state machine)",
            self.state
        )))
    }

    /// The parameter behind value reference `vr`, if this FMU lists it.
    fn param(&self, vr: u32) -> Option<&'static Param> {
        let i = usize::try_from(vr.checked_sub(PARAM_BASE)?).ok()?;
        params().nth(i).filter(|p| p.used.by(self.kind))
    }

    /// The model, built from the parameters if one changed since.
    #[inline]
    fn model(&mut self) -> Result<&mut Model, i32> {
        if self.model.is_none() {
            self.build()?;
        }
        self.model.as_mut().ok_or(ERROR)
    }

    /// Build the model from the parameters. Apart from the step path: building puts
    /// kilobytes on the stack, which the step path's frame should not carry (measured:
    /// 10 % of a coupled period when this was inlined into it).
    #[cold]
    #[inline(never)]
    fn build(&mut self) -> Result<(), i32> {
        match Model::new(self.kind, &self.flat) {
            Ok(m) => {
                self.model = Some(m);
                Ok(())
            }
            Err(e) => Err(self.error(format_args!("invalid parameters: {e}"))),
        }
    }

    fn no_variable(&self, ty: &str, vr: u32) -> i32 {
        self.error(format_args!(
            "no {ty} variable of this FMU has value reference {vr}"
        ))
    }

    fn check_parameter_settable(&self, p: &Param) -> Result<(), i32> {
        if matches!(self.state, State::Instantiated | State::Initialization) {
            Ok(())
        } else {
            Err(self.error(format_args!(
                "parameter {} is fixed: set it before fmi2ExitInitializationMode",
                p.name
            )))
        }
    }

    fn check_input_settable(&self) -> Result<(), i32> {
        match self.state {
            State::Terminated | State::Error | State::Fatal => Err(self.error(format_args!(
                "inputs cannot be set in the {:?} state",
                self.state
            ))),
            _ => Ok(()),
        }
    }

    /// `fmi2GetReal` of one variable.
    pub(crate) fn get_real(&mut self, vr: u32) -> Result<f64, i32> {
        if let Some(p) = self.param(vr) {
            return match p.access {
                Access::Real { get, .. } => Ok(get(&self.flat)),
                _ => Err(self.no_variable("Real", vr)),
            };
        }
        match (self.kind, vr) {
            (Kind::Plant, P_VOLTS) => Ok(self.io[0]),
            (Kind::Plant, P_FORCE..=P_SENSOR_ACCELERATION) => match self.model()? {
                Model::Plant(p) => p.real(vr).ok_or(ERROR),
                Model::Controller(_) => Err(ERROR),
            },
            (Kind::Controller, C_VOLTS) => {
                let io = self.io;
                match self.model()? {
                    Model::Controller(c) => Ok(c.output(&io)),
                    Model::Plant(_) => Err(ERROR),
                }
            }
            (Kind::Controller, C_SENSOR_FORCE..=C_GROUND_S2) => Ok(self.io[vr as usize]),
            (Kind::Controller, C_WINDOW_S1 | C_WINDOW_S2) => match self.model()? {
                Model::Controller(c) => {
                    let ((s1, s2), _) = c.window();
                    Ok(if vr == C_WINDOW_S1 { s1 } else { s2 })
                }
                Model::Plant(_) => Err(ERROR),
            },
            _ => Err(self.no_variable("Real", vr)),
        }
    }

    /// `fmi2SetReal` of one variable.
    pub(crate) fn set_real(&mut self, vr: u32, v: f64) -> Result<(), i32> {
        if let Some(p) = self.param(vr) {
            let Access::Real { set, .. } = p.access else {
                return Err(self.no_variable("Real", vr));
            };
            self.check_parameter_settable(p)?;
            if v.is_nan() {
                return Err(self.error(format_args!("parameter {}: NaN", p.name)));
            }
            set(&mut self.flat, v);
            self.model = None;
            return Ok(());
        }
        let input = match self.kind {
            Kind::Plant => vr == P_VOLTS,
            Kind::Controller => (C_SENSOR_FORCE..=C_GROUND_S2).contains(&vr),
        };
        if !input {
            let what = if vr < IO_SLOTS as u32 {
                "an output or calculated parameter: it cannot be set"
            } else {
                "not a variable of this FMU"
            };
            return Err(self.error(format_args!("value reference {vr} is {what}")));
        }
        self.check_input_settable()?;
        self.io[vr as usize] = v;
        Ok(())
    }

    /// `fmi2GetInteger` of one variable (Integer and Enumeration parameters).
    pub(crate) fn get_integer(&mut self, vr: u32) -> Result<i32, i32> {
        let Some(p) = self.param(vr) else {
            return Err(self.no_variable("Integer or Enumeration", vr));
        };
        match p.access {
            Access::Integer { get, .. } => {
                let v = get(&self.flat);
                i32::try_from(v).map_err(|_| {
                    self.error(format_args!(
                        "parameter {} = {v} does not fit an FMI Integer",
                        p.name
                    ))
                })
            }
            Access::Enum { ty, get, .. } => {
                let name = get(&self.flat);
                let i = (0..)
                    .map_while(ty.item)
                    .position(|n| n == name)
                    .unwrap_or(0);
                Ok(i32::try_from(i + 1).unwrap_or(0))
            }
            _ => Err(self.no_variable("Integer or Enumeration", vr)),
        }
    }

    /// `fmi2SetInteger` of one variable.
    pub(crate) fn set_integer(&mut self, vr: u32, v: i32) -> Result<(), i32> {
        let Some(p) = self.param(vr) else {
            return Err(self.no_variable("Integer or Enumeration", vr));
        };
        self.check_parameter_settable(p)?;
        match p.access {
            Access::Integer { set, .. } => set(&mut self.flat, i64::from(v)).map_err(|e| {
                self.error(format_args!("parameter {}: {v} (expected {e})", p.name))
            })?,
            Access::Enum { ty, set, .. } => {
                let name = usize::try_from(v)
                    .ok()
                    .and_then(|v| v.checked_sub(1))
                    .and_then(ty.item);
                match name {
                    Some(n) if set(&mut self.flat, n) => {}
                    _ => {
                        return Err(self.error(format_args!(
                            "parameter {}: {v} is not an item of the enumeration {}",
                            p.name, ty.name
                        )));
                    }
                }
            }
            _ => return Err(self.no_variable("Integer or Enumeration", vr)),
        }
        self.model = None;
        Ok(())
    }

    /// `fmi2GetBoolean` of one variable.
    pub(crate) fn get_boolean(&mut self, vr: u32) -> Result<bool, i32> {
        if let Some(p) = self.param(vr) {
            return match p.access {
                Access::Boolean { get, .. } => Ok(get(&self.flat)),
                _ => Err(self.no_variable("Boolean", vr)),
            };
        }
        match (self.kind, vr) {
            (Kind::Plant, P_TRIPPED) => match self.model()? {
                Model::Plant(p) => Ok(p.tripped()),
                Model::Controller(_) => Err(ERROR),
            },
            (Kind::Controller, C_LOOK_AHEAD) => match self.model()? {
                Model::Controller(c) => Ok(c.window().1),
                Model::Plant(_) => Err(ERROR),
            },
            _ => Err(self.no_variable("Boolean", vr)),
        }
    }

    /// `fmi2SetBoolean` of one variable.
    pub(crate) fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), i32> {
        let Some(p) = self.param(vr) else {
            return Err(self.no_variable("settable Boolean", vr));
        };
        let Access::Boolean { set, .. } = p.access else {
            return Err(self.no_variable("Boolean", vr));
        };
        self.check_parameter_settable(p)?;
        set(&mut self.flat, v);
        self.model = None;
        Ok(())
    }

    /// `fmi2SetupExperiment`.
    pub(crate) fn setup_experiment(&mut self, start: f64) -> i32 {
        if let Err(s) = self.expect("fmi2SetupExperiment", &[State::Instantiated]) {
            return s;
        }
        if !start.is_finite() {
            return self.error(format_args!("startTime {start} is not finite"));
        }
        self.start = start;
        self.last_time = start;
        OK
    }

    /// `fmi2EnterInitializationMode`.
    pub(crate) fn enter_initialization(&mut self) -> i32 {
        if let Err(s) = self.expect("fmi2EnterInitializationMode", &[State::Instantiated]) {
            return s;
        }
        self.state = State::Initialization;
        OK
    }

    /// `fmi2ExitInitializationMode`: the model is built from the parameters as set.
    pub(crate) fn exit_initialization(&mut self) -> i32 {
        if let Err(s) = self.expect("fmi2ExitInitializationMode", &[State::Initialization]) {
            return s;
        }
        if let Err(s) = self.model() {
            self.state = State::Error;
            return s;
        }
        self.state = State::StepComplete;
        let (kind, period) = (self.kind.name(), 1.0 / self.flat.controller.clock.rate_hz);
        self.event(format_args!(
            "{kind} initialized: communication step {period} s, start {} s",
            self.start
        ));
        OK
    }

    /// `fmi2DoStep`: one controller period from `t`. Allocation-free.
    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> i32 {
        if let Err(s) = self.expect("fmi2DoStep", &[State::StepComplete]) {
            return s;
        }
        let start = self.start;
        let io = self.io;
        let (steps, period) = match self.model() {
            Ok(m) => (m.steps(), m.period()),
            Err(s) => return s,
        };
        // NaN fails the check too.
        if (h - period).abs().is_nan() || (h - period).abs() > TIME_TOLERANCE * period {
            return self.error(format_args!(
                "communicationStepSize {h} s: this FMU steps one controller period, {period} s \
                 (canHandleVariableCommunicationStepSize is false)"
            ));
        }
        let now = start + steps as f64 * period;
        if (t - now).abs().is_nan() || (t - now).abs() > TIME_TOLERANCE * period {
            return self.error(format_args!(
                "currentCommunicationPoint {t} s: the FMU is at {now} s (step {steps})"
            ));
        }
        let outcome = match self.model.as_mut() {
            Some(Model::Plant(p)) => match p.step(io[P_VOLTS as usize]) {
                Ok(trip) => Outcome::Stepped(trip),
                Err(e) => Outcome::Failed(e),
            },
            Some(Model::Controller(c)) => match c.bad_input(&io) {
                Some((vr, value)) => Outcome::BadInput(vr, value),
                None => {
                    c.step(&io);
                    Outcome::Stepped(None)
                }
            },
            None => return ERROR,
        };
        match outcome {
            Outcome::Stepped(trip) => {
                self.last_time = t + h;
                if let Some(trip) = trip {
                    self.sink().log(
                        WARNING,
                        CAT_WARNING,
                        format_args!(
                            "interlock tripped at t = {} s on the {} limit: {} beyond {}; the \
                             valve is shutting down",
                            start + trip.time,
                            trip.limit.name(),
                            trip.value,
                            trip.threshold
                        ),
                    );
                }
                OK
            }
            Outcome::BadInput(vr, value) => {
                // fmi2Error ends the instance's run (FMI 2.0): nothing was computed, so
                // fmi2Reset starts it again.
                self.state = State::Error;
                self.error(format_args!(
                    "input {} (value reference {vr}) is {value} at t = {t} s: not finite; \
                     nothing was computed",
                    input_name(vr)
                ))
            }
            Outcome::Failed(e) => {
                self.state = State::Error;
                self.error(format_args!("step from t = {t} s failed: {e}"))
            }
        }
    }

    /// `fmi2Terminate`.
    pub(crate) fn terminate(&mut self) -> i32 {
        if let Err(s) = self.expect("fmi2Terminate", &[State::StepComplete, State::Error]) {
            return s;
        }
        self.state = State::Terminated;
        OK
    }

    /// `fmi2Reset`: as if just instantiated, with the resources file's parameters.
    pub(crate) fn reset(&mut self) -> i32 {
        if let Err(s) = self.expect(
            "fmi2Reset",
            &[
                State::Instantiated,
                State::Initialization,
                State::StepComplete,
                State::Terminated,
                State::Error,
            ],
        ) {
            return s;
        }
        self.flat = self.file_flat;
        self.model = None;
        self.io = [0.0; IO_SLOTS];
        self.start = 0.0;
        self.last_time = 0.0;
        self.state = State::Instantiated;
        match self.model() {
            Ok(_) => OK,
            Err(s) => s,
        }
    }

    /// The end of the last successful step (`fmi2LastSuccessfulTime`).
    pub(crate) fn last_successful_time(&self) -> f64 {
        self.last_time
    }
}

/// What a step did.
enum Outcome {
    /// Stepped; an interlock trip to report, once.
    Stepped(Option<eft_core::Trip>),
    /// A controller input is not finite (value reference, value).
    BadInput(u32, f64),
    /// The plant diverged.
    Failed(eft_core::Error),
}

/// The controller input called by value reference `vr`.
fn input_name(vr: u32) -> &'static str {
    match vr {
        C_SENSOR_FORCE => "sensor.force",
        C_SENSOR_DISPLACEMENT => "sensor.displacement",
        C_SENSOR_VELOCITY => "sensor.velocity",
        C_SENSOR_ACCELERATION => "sensor.acceleration",
        C_GROUND => "ground_acceleration",
        C_GROUND_S1 => "ground_acceleration_window_start",
        C_GROUND_S2 => "ground_acceleration_window_end",
        _ => "?",
    }
}
