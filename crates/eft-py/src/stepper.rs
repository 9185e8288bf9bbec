//! `eft.Stepper` (the closed loop one controller period at a time) and `eft.Controller`
//! (the controller alone), for the SDOF (N = 1).

use std::cell::Cell;
use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods, PyReadwriteArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use eft_core::{Command, CommandSample, ControllerInput, Sample, Simulation};
use eft_lab::error::LabError;

use crate::config::PyConfig;
use crate::record::f64_vec;
use crate::{guard, internal_err, lab_err};

/// Masses the stepping object and the controller alone support.
const N: usize = 1;

/// Names of the values of one step, in order (`StepResult` attributes, `step_many` keys).
pub(crate) const STEP_FIELDS: [&str; 14] = [
    "time",
    "force_cmd",
    "command_volts",
    "correction_volts",
    "feedback_volts",
    "drive_volts",
    "spool",
    "flow",
    "pressure",
    "force",
    "x",
    "v",
    "a",
    "tripped",
];

/// The ground acceleration handed over by Python, one controller period at a time:
/// linear over the period from `start` (at `t0`) to `end` (at `t0 + period`), like a
/// record between two samples; `f_cmd = -m ag` on the controller's assumed masses.
#[derive(Debug)]
struct StreamCommand {
    mass: [f64; N],
    period: f64,
    t0: Cell<f64>,
    start: Cell<f64>,
    end: Cell<f64>,
}

impl Command<N> for StreamCommand {
    fn sample(&self, t: f64) -> CommandSample<N> {
        let (a0, a1) = (self.start.get(), self.end.get());
        let theta = (t - self.t0.get()) / self.period;
        let ag = a0 + theta * (a1 - a0);
        let dag = (a1 - a0) / self.period;
        let mut s = CommandSample::ZERO;
        for i in 0..N {
            s.force[i] = -self.mass[i] * ag;
            s.force_rate[i] = -self.mass[i] * dag;
        }
        s
    }

    fn has_expected_response(&self) -> bool {
        false
    }
}

fn build(config: &PyConfig) -> PyResult<Simulation<N, StreamCommand>> {
    let (cfg, mass) = eft_lab::config::core_config::<N>(&config.inner).map_err(lab_err)?;
    let command = StreamCommand {
        mass,
        period: 1.0 / cfg.clock.rate,
        t0: Cell::new(0.0),
        start: Cell::new(0.0),
        end: Cell::new(0.0),
    };
    Simulation::new(&cfg, command).map_err(|e| lab_err(LabError::core(e)))
}

/// What one controller period observed and applied, at its start (SI units, volts).
#[pyclass(module = "eft._eft", frozen, get_all, name = "StepResult")]
#[derive(Clone, Copy)]
pub(crate) struct StepResult {
    /// Time of the sample (s).
    time: f64,
    /// Command force f_cmd = -m ag (N).
    force_cmd: f64,
    /// Command volts Vc (V).
    command_volts: f64,
    /// Correction volts Vvfc (V).
    correction_volts: f64,
    /// Feedback volts Vf = CF F (V).
    feedback_volts: f64,
    /// Error volts Ve applied to the valve (after hold, delay and interlock) (V).
    drive_volts: f64,
    /// Spool opening alpha (1 = fully open).
    spool: f64,
    /// Flow into the actuator (m^3/s).
    flow: f64,
    /// Load pressure (Pa).
    pressure: f64,
    /// Actuator force A p (N).
    force: f64,
    /// Displacement of the mass relative to the ground (m).
    x: f64,
    /// Velocity (m/s).
    v: f64,
    /// Acceleration (m/s^2).
    a: f64,
    /// Whether an interlock has tripped (the valve is closed).
    tripped: bool,
}

impl StepResult {
    fn of(s: &Sample<N>) -> Self {
        StepResult {
            time: s.time,
            force_cmd: s.force_cmd[0],
            command_volts: s.command_volts[0],
            correction_volts: s.correction_volts[0],
            feedback_volts: s.feedback_volts[0],
            drive_volts: s.drive_volts[0],
            spool: s.spool[0],
            flow: s.flow[0],
            pressure: s.pressure[0],
            force: s.force[0],
            x: s.x[0],
            v: s.v[0],
            a: s.a[0],
            tripped: s.tripped,
        }
    }

    fn values(&self) -> [f64; 13] {
        [
            self.time,
            self.force_cmd,
            self.command_volts,
            self.correction_volts,
            self.feedback_volts,
            self.drive_volts,
            self.spool,
            self.flow,
            self.pressure,
            self.force,
            self.x,
            self.v,
            self.a,
        ]
    }
}

#[pymethods]
impl StepResult {
    /// The values as a dict keyed by `STEP_FIELDS`.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, v) in STEP_FIELDS.iter().zip(self.values()) {
            d.set_item(*name, v)?;
        }
        d.set_item("tripped", self.tripped)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "StepResult(time={}, force_cmd={}, force={}, x={}, drive_volts={}, tripped={})",
            self.time, self.force_cmd, self.force, self.x, self.drive_volts, self.tripped
        )
    }
}

/// The closed loop (specimen, valve, actuator, controller, sensors, interlocks, timing)
/// advanced one controller period per `step`, for soft real-time loops and teaching.
///
/// Built from a `Config` with one mass (N = 1). The ground acceleration is handed over a
/// period at a time: `step(ag)` samples the loop at the current time with ground
/// acceleration `ag` (m/s^2) and advances it one period, the ground acceleration going
/// linearly to `next_ag` over the period (default: held at `ag`). There is no expected
/// response ahead of time, so the "precorrected" velocity source is refused. The loop is
/// the one `run` integrates, from the same Rust code.
#[pyclass(module = "eft._eft", name = "Stepper")]
pub(crate) struct Stepper {
    sim: Mutex<Simulation<N, StreamCommand>>,
}

impl Stepper {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Simulation<N, StreamCommand>>> {
        self.sim
            .lock()
            .map_err(|_| internal_err("stepper lock poisoned".into()))
    }
}

/// One step of `sim` with the ground going from `ag` to `next` over the period.
fn advance(
    sim: &mut Simulation<N, StreamCommand>,
    ag: f64,
    next: f64,
) -> Result<Sample<N>, LabError> {
    let c = sim.command();
    c.t0.set(sim.time());
    c.start.set(ag);
    c.end.set(next);
    sim.step().map_err(LabError::core)
}

#[pymethods]
impl Stepper {
    /// A stepping loop at rest at t = 0 for `config` (one mass). Raises `ConfigError`
    /// (including for more than one mass or the precorrected velocity source) or
    /// `NumericalError` (a substep RK4 cannot integrate).
    #[new]
    fn new(config: PyRef<'_, PyConfig>) -> PyResult<Self> {
        guard(|| {
            Ok(Stepper {
                sim: Mutex::new(build(&config)?),
            })
        })
    }

    /// Sample the loop at the current time with ground acceleration `ag` (m/s^2), then
    /// advance it one controller period with the ground acceleration going linearly to
    /// `next_ag` (default `ag`). Returns what was observed and applied at the start of the
    /// period. Raises `NumericalError` if the state diverges.
    #[pyo3(signature = (ag, next_ag=None))]
    fn step(&self, ag: f64, next_ag: Option<f64>) -> PyResult<StepResult> {
        guard(|| {
            let mut sim = self.lock()?;
            let s = advance(&mut sim, ag, next_ag.unwrap_or(ag)).map_err(lab_err)?;
            Ok(StepResult::of(&s))
        })
    }

    /// `len(ag)` steps with the GIL released: step k samples at ag[k] and goes linearly to
    /// ag[k + 1] (the last to `next_ag`, default held). Fills the preallocated arrays of
    /// `out` (a dict from any of `STEP_FIELDS` to 1-D float64 arrays, bool for "tripped",
    /// of length len(ag)) and returns it; without `out`, new arrays for every field.
    #[pyo3(signature = (ag, out=None, next_ag=None))]
    fn step_many<'py>(
        &self,
        py: Python<'py>,
        ag: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyDict>>,
        next_ag: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let ag = f64_vec(ag)?;
            let n = ag.len();
            let out = match out {
                Some(d) => d,
                None => {
                    let d = PyDict::new(py);
                    for name in &STEP_FIELDS[..13] {
                        d.set_item(*name, PyArray1::<f64>::zeros(py, n, false))?;
                    }
                    d.set_item("tripped", PyArray1::<bool>::zeros(py, n, false))?;
                    d
                }
            };
            let mut floats: Vec<(usize, PyReadwriteArray1<'py, f64>)> = Vec::new();
            let mut tripped: Option<PyReadwriteArray1<'py, bool>> = None;
            for (k, v) in out.iter() {
                let k: String = k.extract()?;
                let bad = |msg: String| pyo3::exceptions::PyValueError::new_err(msg);
                let Some(idx) = STEP_FIELDS.iter().position(|f| *f == k) else {
                    return Err(bad(format!("out[{k:?}]: not one of {STEP_FIELDS:?}")));
                };
                if k == "tripped" {
                    let a = v
                        .cast::<PyArray1<bool>>()
                        .map_err(|_| bad("out[\"tripped\"] must be a 1-D bool array".into()))?;
                    let len = PyUntypedArrayMethods::len(a);
                    if len != n {
                        return Err(bad(format!(
                            "out[\"tripped\"] has length {len} for {n} steps"
                        )));
                    }
                    tripped = Some(a.try_readwrite()?);
                } else {
                    let a = v
                        .cast::<PyArray1<f64>>()
                        .map_err(|_| bad(format!("out[{k:?}] must be a 1-D float64 array")))?;
                    let len = PyUntypedArrayMethods::len(a);
                    if len != n {
                        return Err(bad(format!("out[{k:?}] has length {len} for {n} steps")));
                    }
                    floats.push((idx, a.try_readwrite()?));
                }
            }
            let mut slices: Vec<(usize, &mut [f64])> = Vec::with_capacity(floats.len());
            for (idx, a) in floats.iter_mut() {
                slices.push((*idx, a.as_slice_mut()?));
            }
            let mut trip_slice = match tripped.as_mut() {
                Some(t) => Some(t.as_slice_mut()?),
                None => None,
            };
            let mut guard = self.lock()?;
            let sim: &mut Simulation<N, StreamCommand> = &mut guard;
            let hold = next_ag;
            py.detach(|| {
                for k in 0..n {
                    let next = ag.get(k + 1).copied().or(hold).unwrap_or(ag[k]);
                    let s = StepResult::of(&advance(sim, ag[k], next)?);
                    let values = s.values();
                    for (idx, slice) in slices.iter_mut() {
                        slice[k] = values[*idx];
                    }
                    if let Some(t) = trip_slice.as_mut() {
                        t[k] = s.tripped;
                    }
                }
                Ok::<(), LabError>(())
            })
            .map_err(lab_err)?;
            drop(guard);
            Ok(out)
        })
    }

    /// The controller period (s).
    #[getter]
    fn period(&self) -> PyResult<f64> {
        Ok(self.lock()?.period())
    }

    /// The current time (s): steps taken times the period.
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self.lock()?.time())
    }

    /// Controller periods taken so far.
    #[getter]
    fn steps(&self) -> PyResult<u64> {
        Ok(self.lock()?.steps())
    }

    /// Whether the precomputed propagator advances the plant.
    #[getter]
    fn uses_propagator(&self) -> PyResult<bool> {
        Ok(self.lock()?.uses_propagator())
    }

    /// The fastest eigenvalue magnitude (1/s) the stability check found.
    #[getter]
    fn fastest_eigenvalue(&self) -> PyResult<f64> {
        Ok(self.lock()?.fastest_eigenvalue())
    }

    /// The interlock trip as a dict (limit, actuator, time_s, value, threshold), or None.
    #[getter]
    fn trip<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let sim = self.lock()?;
        let Some(t) = sim.trip() else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("limit", t.limit.name())?;
        d.set_item("actuator", t.actuator)?;
        d.set_item("time_s", t.time)?;
        d.set_item("value", t.value)?;
        d.set_item("threshold", t.threshold)?;
        Ok(Some(d))
    }

    /// The controller of the loop alone (with the leads the timing sets).
    fn controller(&self) -> PyResult<Controller> {
        let sim = self.lock()?;
        let inner = *sim
            .controller(0)
            .ok_or_else(|| internal_err("no controller 0".into()))?;
        Ok(Controller { inner })
    }

    fn __repr__(&self) -> PyResult<String> {
        let sim = self.lock()?;
        Ok(format!(
            "Stepper(period={}, time={}, steps={}, tripped={})",
            sim.period(),
            sim.time(),
            sim.steps(),
            sim.trip().is_some()
        ))
    }
}

/// The controller's volts for one evaluation.
#[pyclass(module = "eft._eft", frozen, get_all, name = "ControllerOutput")]
#[derive(Clone, Copy)]
pub(crate) struct PyControllerOutput {
    /// Command volts Vc = CF f (with the feedforward term when on).
    command_volts: f64,
    /// Velocity feedback correction volts Vvfc.
    correction_volts: f64,
    /// Feedback volts Vf = CF F.
    feedback_volts: f64,
    /// Servovalve command Ve = Vc + Vvfc - Vf.
    drive_volts: f64,
}

#[pymethods]
impl PyControllerOutput {
    fn __repr__(&self) -> String {
        format!(
            "ControllerOutput(command_volts={}, correction_volts={}, feedback_volts={}, drive_volts={})",
            self.command_volts, self.correction_volts, self.feedback_volts, self.drive_volts
        )
    }
}

/// The force controller with the velocity feedback correction alone: command and
/// measurements in, servovalve volts out, so a lab script can drive real hardware
/// through its own I/O (the hold and delay are then the script's own).
///
/// Built from a `Config` with one mass; it is exactly the controller `run` and `Stepper`
/// use for that config (correction, prediction and feedforward leads set by the timing).
#[pyclass(module = "eft._eft", frozen, name = "Controller")]
pub(crate) struct Controller {
    inner: eft_core::Controller,
}

#[allow(clippy::too_many_arguments)]
fn input(
    force_cmd: f64,
    force: f64,
    velocity: f64,
    force_cmd_rate: f64,
    expected_velocity: f64,
    expected_acceleration: f64,
    displacement: f64,
    acceleration: f64,
) -> ControllerInput {
    ControllerInput {
        force_cmd,
        force_cmd_rate,
        expected_velocity,
        expected_acceleration,
        force,
        displacement,
        velocity,
        acceleration,
    }
}

#[pymethods]
impl Controller {
    /// The controller of `config` (one mass). Raises `ConfigError` or `NumericalError`.
    #[new]
    fn new(config: PyRef<'_, PyConfig>) -> PyResult<Self> {
        guard(|| {
            let sim = build(&config)?;
            let inner = *sim
                .controller(0)
                .ok_or_else(|| internal_err("no controller 0".into()))?;
            Ok(Controller { inner })
        })
    }

    /// The whole controller: command volts, correction volts, feedback volts and the
    /// servovalve command Ve = Vc + Vvfc - Vf, from the command force `force_cmd` (N), the
    /// load cell `force` (N), the velocity transducer `velocity` (m/s) and, as the
    /// configuration needs them, the command rate (N/s), the expected velocity (m/s) and
    /// acceleration (m/s^2), the LVDT displacement (m) and the accelerometer (m/s^2).
    #[pyo3(signature = (force_cmd, force, velocity, *, force_cmd_rate=0.0, expected_velocity=0.0, expected_acceleration=0.0, displacement=0.0, acceleration=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn update(
        &self,
        force_cmd: f64,
        force: f64,
        velocity: f64,
        force_cmd_rate: f64,
        expected_velocity: f64,
        expected_acceleration: f64,
        displacement: f64,
        acceleration: f64,
    ) -> PyControllerOutput {
        let o = self.inner.update(&input(
            force_cmd,
            force,
            velocity,
            force_cmd_rate,
            expected_velocity,
            expected_acceleration,
            displacement,
            acceleration,
        ));
        PyControllerOutput {
            command_volts: o.command_volts,
            correction_volts: o.correction_volts,
            feedback_volts: o.feedback_volts,
            drive_volts: o.drive_volts,
        }
    }

    /// Command and correction volts (Vc, Vvfc): the part a digital controller sends
    /// through a DAC around an analog force loop. Arguments as `update`.
    #[pyo3(signature = (force_cmd, force, velocity, *, force_cmd_rate=0.0, expected_velocity=0.0, expected_acceleration=0.0, displacement=0.0, acceleration=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn reference(
        &self,
        force_cmd: f64,
        force: f64,
        velocity: f64,
        force_cmd_rate: f64,
        expected_velocity: f64,
        expected_acceleration: f64,
        displacement: f64,
        acceleration: f64,
    ) -> (f64, f64) {
        self.inner.reference(&input(
            force_cmd,
            force,
            velocity,
            force_cmd_rate,
            expected_velocity,
            expected_acceleration,
            displacement,
            acceleration,
        ))
    }

    /// Close the force loop around `reference` volts: Ve = reference - CF force.
    fn force_loop(&self, reference: f64, force: f64) -> f64 {
        self.inner.force_loop(reference, force)
    }

    /// The assumed force-loop pole a = (A / C12) Kv Kc CF (1/s).
    #[getter]
    fn loop_pole(&self) -> f64 {
        self.inner.params().loop_pole()
    }

    /// The controller's parameters (its model of the actuator and valve, and the leads).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.inner.params();
        let d = PyDict::new(py);
        d.set_item("cf", p.cf)?;
        d.set_item(
            "correction",
            match p.correction {
                eft_core::Correction::None => "none",
                eft_core::Correction::Linear => "linear",
                eft_core::Correction::Nonlinear => "nonlinear",
            },
        )?;
        d.set_item(
            "velocity_source",
            match p.velocity_source {
                eft_core::VelocitySource::Measured => "measured",
                eft_core::VelocitySource::Precorrected => "precorrected",
            },
        )?;
        d.set_item("prediction", p.prediction)?;
        d.set_item("feedforward", p.feedforward)?;
        d.set_item("correction_gain", p.correction_gain)?;
        d.set_item("area", p.area)?;
        d.set_item("compressibility", p.compressibility)?;
        d.set_item("flow_gain", p.flow_gain)?;
        d.set_item("q_max", p.q_max)?;
        d.set_item("kc", p.kc)?;
        d.set_item("supply_pressure", p.supply_pressure)?;
        d.set_item("min_root", p.min_root)?;
        d.set_item("command_lead", p.command_lead)?;
        d.set_item("velocity_lead", p.velocity_lead)?;
        Ok(d)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Stepper>()?;
    m.add_class::<StepResult>()?;
    m.add_class::<Controller>()?;
    m.add_class::<PyControllerOutput>()?;
    Ok(())
}
