//! `eft.Stepper` (the closed loop one controller period at a time) and `eft.Controller`
//! (the controller alone), for every supported mass count.
//!
//! The core's `Simulation<N, C>` is generic over a compile-time N; Python sees one class.
//! `Loop` is the object-safe face of a simulation of any N: one step writes a flat row
//! (time, then each per-actuator field for actuators 0..N) so the Python side never needs
//! to know N at compile time.

use std::sync::Mutex;

use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use eft_core::{Command, CommandSample, ControllerInput, Sample, Signal, Simulation};
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::sample_loop::{SAMPLE_FIELDS, row_len};
use eft_lab::setup::Setup;

use crate::config::PyConfig;
use crate::record::PyRecord;
use crate::{guard, internal_err, lab_err};

/// Names of the values of one step, in order (`StepResult` attributes, `step_many` keys,
/// `eft.STEP_FIELDS`): the time, eft-lab's per-actuator sample fields, whether tripped.
pub(crate) fn step_fields() -> impl Iterator<Item = &'static str> {
    std::iter::once("time")
        .chain(SAMPLE_FIELDS)
        .chain(std::iter::once("tripped"))
}

/// A whole record known at construction, with the expected (base-excited) response
/// computed before the test exactly as `eft_lab::run::run` does: the look-ahead the
/// precorrected velocity source needs. Samples like `eft_core::GroundMotion`, which
/// cannot be stored here because it borrows its arrays (the parity test checks the two
/// agree bit for bit).
#[derive(Debug)]
struct RecordCommand<const N: usize> {
    mass: [f64; N],
    accel: Vec<f64>,
    dt: f64,
    expected_dt: f64,
    velocity: Vec<[f64; N]>,
    acceleration: Vec<[f64; N]>,
    /// The periods `run` simulates on this record.
    periods: u64,
}

impl<const N: usize> Command<N> for RecordCommand<N> {
    fn sample(&self, t: f64) -> CommandSample<N> {
        let record = eft_core::Record {
            dt: self.dt,
            samples: &self.accel,
        };
        let (ag, dag) = (record.at(t), record.slope(t));
        let mut s = CommandSample::ZERO;
        for i in 0..N {
            s.force[i] = -self.mass[i] * ag;
            s.force_rate[i] = -self.mass[i] * dag;
        }
        let signal = |samples| Signal {
            dt: self.expected_dt,
            samples,
        };
        s.velocity = signal(&self.velocity).at(t);
        s.acceleration = signal(&self.acceleration).at(t);
        s
    }

    fn has_expected_response(&self) -> bool {
        true
    }
}

/// Where a stepping loop's command comes from.
#[derive(Debug)]
enum LoopCommand<const N: usize> {
    /// The ground acceleration handed over by Python, one controller period at a time.
    Stream(eft_core::StreamedGround<N>),
    Record(RecordCommand<N>),
}

impl<const N: usize> Command<N> for LoopCommand<N> {
    #[inline]
    fn sample(&self, t: f64) -> CommandSample<N> {
        match self {
            LoopCommand::Stream(c) => c.sample(t),
            LoopCommand::Record(c) => c.sample(t),
        }
    }

    fn has_expected_response(&self) -> bool {
        match self {
            LoopCommand::Stream(c) => c.has_expected_response(),
            LoopCommand::Record(c) => c.has_expected_response(),
        }
    }
}

/// The object-safe face of `Simulation<N, LoopCommand<N>>` for any N.
trait Loop: Send {
    /// One step. `ground` is, for a streamed command, the ground acceleration per actuator
    /// (N values a sample) at the period's start and the samples after it (at least the
    /// period's end; the rest feed the look-ahead), `None` for a record. Writes `row`
    /// (length `row_len(N)`) and returns whether an interlock has tripped.
    fn step_row(&mut self, ground: Option<&[f64]>, row: &mut [f64]) -> Result<bool, LabError>;
    /// Samples after a period's start the look-ahead reads (the window's end, rounded up).
    fn samples_ahead(&self) -> usize;
    // The rest forward to the `Simulation` methods of the same names.
    fn period(&self) -> f64;
    fn time(&self) -> f64;
    fn steps(&self) -> u64;
    fn uses_propagator(&self) -> bool;
    fn fastest_eigenvalue(&self) -> f64;
    fn trip(&self) -> Option<eft_core::Trip>;
    fn controller(&self, i: usize) -> Option<eft_core::Controller>;
    /// With a record: the periods `run` simulates on it.
    fn record_periods(&self) -> Option<u64>;
}

impl<const N: usize, S: eft_core::PropagatorStore<N>> Loop for Simulation<N, LoopCommand<N>, S> {
    fn step_row(&mut self, ground: Option<&[f64]>, row: &mut [f64]) -> Result<bool, LabError> {
        let t0 = self.time();
        if let (LoopCommand::Stream(c), Some(samples)) = (self.command(), ground) {
            c.hand(
                t0,
                samples.chunks_exact(N).map(|chunk| {
                    let mut a = [0.0; N];
                    a.copy_from_slice(chunk);
                    a
                }),
            );
        }
        let s: Sample<N> = self.step().map_err(LabError::core)?;
        eft_lab::sample_loop::write_row(&s, row);
        Ok(s.tripped)
    }
    fn period(&self) -> f64 {
        Simulation::period(self)
    }
    fn samples_ahead(&self) -> usize {
        let period = Simulation::period(self);
        ((Simulation::window(self).1 / period).ceil() as usize).max(1)
    }
    fn time(&self) -> f64 {
        Simulation::time(self)
    }
    fn steps(&self) -> u64 {
        Simulation::steps(self)
    }
    fn uses_propagator(&self) -> bool {
        Simulation::uses_propagator(self)
    }
    fn fastest_eigenvalue(&self) -> f64 {
        Simulation::fastest_eigenvalue(self)
    }
    fn trip(&self) -> Option<eft_core::Trip> {
        Simulation::trip(self).copied()
    }
    fn controller(&self, i: usize) -> Option<eft_core::Controller> {
        Simulation::controller(self, i).copied()
    }
    fn record_periods(&self) -> Option<u64> {
        match self.command() {
            LoopCommand::Stream(_) => None,
            LoopCommand::Record(r) => Some(r.periods),
        }
    }
}

/// How to build a loop: streamed ground motion (optionally for the controller alone, whose
/// caller supplies the expected response), or a whole record.
#[derive(Clone, Copy)]
enum Source<'a> {
    Stream { controller_only: bool },
    Record(&'a eft_io::Record),
}

/// The loop of `config` for N masses.
fn build<const N: usize, S: eft_core::PropagatorStore<N>>(
    config: &LabConfig,
    source: Source<'_>,
) -> Result<Box<dyn Loop>, LabError> {
    match source {
        Source::Stream { controller_only } => {
            let setup = Setup::<N>::without_record(config)?;
            let command = LoopCommand::Stream(eft_core::StreamedGround::new(
                setup.command_masses,
                setup.period,
                controller_only,
            ));
            Ok(Box::new(setup.simulation_with::<S, _>(command)?))
        }
        Source::Record(record) => {
            // The same periods and expected response as `eft_lab::run::run`; the command
            // built once to check the record, masses and expected response as it does.
            let mut setup = Setup::<N>::new(config, record)?.with_expected()?;
            setup.command()?;
            let (velocity, acceleration) = setup.take_expected().unwrap_or_default();
            let command = LoopCommand::Record(RecordCommand {
                mass: setup.command_masses,
                accel: record.accel().to_vec(),
                dt: record.dt(),
                expected_dt: setup.period,
                velocity,
                acceleration,
                periods: setup.periods as u64,
            });
            Ok(Box::new(setup.simulation_with::<S, _>(command)?))
        }
    }
}

/// `build::<N>` for the configuration's mass count, through eft-lab's own dispatch (the
/// same supported counts, on a thread with the stack N masses need);
/// `test_stepper_supports_every_mass_count` builds a stepper for each of them.
fn build_any(config: &LabConfig, source: Source<'_>) -> Result<Box<dyn Loop>, LabError> {
    eft_lab::with_masses!(config.masses(), store build(config, source))
}

/// A per-actuator value as Python sees it: a float for one mass, a tuple otherwise.
/// Per-actuator values as a tuple of N floats, actuator (mass) 0 first: one shape for
/// every N, so code written for the SDOF runs unchanged on a building.
fn per_actuator<'py>(py: Python<'py>, values: &[f64]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyTuple::new(py, values)?.into_any())
}

/// What one controller period observed and applied, at its start (SI units, volts).
/// Every per-actuator value is a tuple of N floats, actuator (mass) 0 first (one float
/// for the SDOF: `r.force[0]`).
#[pyclass(module = "eft._eft", frozen, name = "StepResult")]
pub(crate) struct StepResult {
    time: f64,
    tripped: bool,
    masses: usize,
    /// Field-major: field f (0 = force_cmd) of actuator i at `f * masses + i`.
    values: Vec<f64>,
}

impl StepResult {
    fn of_row(row: &[f64], tripped: bool, masses: usize) -> Self {
        StepResult {
            time: row[0],
            tripped,
            masses,
            values: row[1..].to_vec(),
        }
    }

    fn field<'py>(&self, py: Python<'py>, f: usize) -> PyResult<Bound<'py, PyAny>> {
        per_actuator(py, &self.values[f * self.masses..(f + 1) * self.masses])
    }
}

#[pymethods]
impl StepResult {
    /// Time of the sample (s).
    #[getter]
    fn time(&self) -> f64 {
        self.time
    }
    /// Command force f_cmd = -m ag (N).
    #[getter]
    fn force_cmd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 0)
    }
    /// Command volts Vc (V).
    #[getter]
    fn command_volts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 1)
    }
    /// Correction volts Vvfc (V).
    #[getter]
    fn correction_volts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 2)
    }
    /// Feedback volts Vf = CF F (V).
    #[getter]
    fn feedback_volts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 3)
    }
    /// Drive volts Ve applied to the valve (after hold, delay and interlock) (V).
    #[getter]
    fn drive_volts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 4)
    }
    /// Spool opening alpha (1 = fully open).
    #[getter]
    fn spool<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 5)
    }
    /// Flow into the actuator (m^3/s).
    #[getter]
    fn flow<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 6)
    }
    /// Load pressure (Pa).
    #[getter]
    fn pressure<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 7)
    }
    /// Actuator force A p (N).
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 8)
    }
    /// Displacement of the mass relative to the ground (m).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 9)
    }
    /// Velocity (m/s).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 10)
    }
    /// Acceleration (m/s^2).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, 11)
    }
    /// Whether an interlock has tripped (the valves are closed).
    #[getter]
    fn tripped(&self) -> bool {
        self.tripped
    }

    /// The values as a dict keyed by `eft.STEP_FIELDS`.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time", self.time)?;
        for (f, name) in SAMPLE_FIELDS.iter().enumerate() {
            d.set_item(*name, self.field(py, f)?)?;
        }
        d.set_item("tripped", self.tripped)?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let show = |f: usize| -> PyResult<String> { Ok(self.field(py, f)?.repr()?.to_string()) };
        Ok(format!(
            "StepResult(time={}, force_cmd={}, force={}, x={}, drive_volts={}, tripped={})",
            self.time,
            show(0)?,
            show(8)?,
            show(9)?,
            show(4)?,
            crate::py_bool(self.tripped)
        ))
    }
}

/// The closed loop (specimen, valves, actuators, controllers, sensors, interlocks,
/// timing) advanced one controller period per `step`, for soft real-time loops and
/// teaching.
///
/// Built from a `Config` with any supported number of masses N. Without `record`, the
/// ground acceleration is handed over a period at a time: `step(ag)` samples the loop at
/// the current time with ground acceleration `ag` (m/s^2; one float for every mass, or N
/// floats, one per actuator) and advances it one period, the ground acceleration going
/// linearly to `next_ag` over the period (default: held at `ag`). With `record`, the whole
/// command is known at construction, with the expected response computed ahead as `run`
/// does: `step()` takes no ground acceleration, the precorrected velocity source works,
/// and the first `record_periods` steps are `run`'s signals bit for bit. Either way the
/// loop is the one `run` integrates, from the same Rust code.
#[pyclass(module = "eft._eft", name = "Stepper")]
pub(crate) struct Stepper {
    sim: Mutex<Box<dyn Loop>>,
    masses: usize,
    record_periods: Option<u64>,
}

/// The ground acceleration of one period for each of `n` actuators, from a float or a
/// sequence of `n` floats.
fn ground_of(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let expected = || {
        PyValueError::new_err(format!(
            "{what}: expected a float or a sequence of {n} floats"
        ))
    };
    // A float (numpy's float64 is one) first: `hasattr` on a float raises and catches an
    // AttributeError, which cost a microsecond per `step`. Other numpy values are read
    // as arrays: converting a one-element array to a float is deprecated in numpy.
    let v: Vec<f64> = if obj.is_instance_of::<pyo3::types::PyFloat>() {
        vec![obj.extract::<f64>().map_err(|_| expected())?; n]
    } else if obj.hasattr("ndim")? {
        let ndim: usize = obj.getattr("ndim")?.extract()?;
        if ndim == 0 {
            vec![
                obj.call_method0("item")?
                    .extract()
                    .map_err(|_| expected())?;
                n
            ]
        } else {
            crate::record::f64_vec(obj).map_err(|_| expected())?
        }
    } else if let Ok(v) = obj.extract::<f64>() {
        vec![v; n]
    } else {
        obj.extract().map_err(|_| expected())?
    };
    if v.len() != n {
        return Err(PyValueError::new_err(format!(
            "{what}: {} values for {n} actuators",
            v.len()
        )));
    }
    if let Some(i) = v.iter().position(|a| !a.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{what}: value {} for actuator {i} is not finite",
            v[i]
        )));
    }
    Ok(v)
}

/// `step_many`'s ground acceleration: (periods,) for one value per period, or
/// (periods, N) for one per actuator. Returns the rows, each of N values.
fn ground_rows(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("require", (obj, "float64", ("C", "A")))?;
    let arr = arr
        .cast::<PyArrayDyn<f64>>()
        .map_err(|_| PyValueError::new_err("ag: expected a float64 array"))?;
    let ro = arr.try_readonly()?;
    let data = ro.as_slice()?;
    if let Some(k) = data.iter().position(|a| !a.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "ag: value {} at flat index {k} is not finite",
            data[k]
        )));
    }
    match *arr.shape() {
        [_] => Ok(data
            .iter()
            .flat_map(|a| std::iter::repeat_n(*a, n))
            .collect()),
        [_, cols] if cols == n => Ok(data.to_vec()),
        ref shape => Err(PyValueError::new_err(format!(
            "ag: shape {shape:?}; expected (periods,) or (periods, {n})"
        ))),
    }
}

/// One preallocated output array of `step_many`, checked and borrowed for writing.
enum Sink<'py> {
    Time(numpy::PyReadwriteArrayDyn<'py, f64>),
    Field(usize, numpy::PyReadwriteArrayDyn<'py, f64>),
    Tripped(numpy::PyReadwriteArrayDyn<'py, bool>),
}

/// Check `out[name]` (shape for `n` steps of `masses` actuators, dtype, C order) and
/// borrow it for writing.
fn sink<'py>(name: &str, v: &Bound<'py, PyAny>, n: usize, masses: usize) -> PyResult<Sink<'py>> {
    let bad = |msg: String| PyValueError::new_err(format!("out[{name:?}]: {msg}"));
    let Some(idx) = step_fields().position(|f| f == name) else {
        let names: Vec<&str> = step_fields().collect();
        return Err(bad(format!("not one of {names:?}")));
    };
    let check = |shape: &[usize], per_actuator: bool| -> PyResult<()> {
        let ok = match shape {
            [rows] => *rows == n && (!per_actuator || masses == 1),
            [rows, cols] => per_actuator && *rows == n && *cols == masses,
            _ => false,
        };
        if ok {
            return Ok(());
        }
        let want = if !per_actuator {
            format!("({n},)")
        } else if masses == 1 {
            format!("({n},) or ({n}, 1)")
        } else {
            format!("({n}, {masses})")
        };
        Err(bad(format!(
            "shape {shape:?} for {n} steps; expected {want}"
        )))
    };
    let contiguous = |e: PyErr| bad(format!("must be C-contiguous and writeable ({e})"));
    if name == "tripped" {
        let a = v
            .cast::<PyArrayDyn<bool>>()
            .map_err(|_| bad("must be a bool array".into()))?;
        check(a.shape(), false)?;
        if !a.is_c_contiguous() {
            return Err(bad("must be C-contiguous".into()));
        }
        return Ok(Sink::Tripped(
            a.try_readwrite().map_err(|e| contiguous(e.into()))?,
        ));
    }
    let a = v
        .cast::<PyArrayDyn<f64>>()
        .map_err(|_| bad("must be a float64 array".into()))?;
    check(a.shape(), idx != 0)?;
    if !a.is_c_contiguous() {
        return Err(bad("must be C-contiguous".into()));
    }
    let w = a.try_readwrite().map_err(|e| contiguous(e.into()))?;
    Ok(if idx == 0 {
        Sink::Time(w)
    } else {
        Sink::Field(idx - 1, w)
    })
}

impl Stepper {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Box<dyn Loop>>> {
        self.sim
            .lock()
            .map_err(|_| internal_err("stepper lock poisoned".into()))
    }

    fn streamed(&self) -> bool {
        self.record_periods.is_none()
    }
}

#[pymethods]
impl Stepper {
    /// A stepping loop at rest at t = 0 for `config` (any supported number of masses),
    /// driven by `record` if given (else by the ground acceleration handed to `step`).
    /// Raises `ConfigError` (including for the precorrected velocity source without a
    /// record), `RecordError`, or `NumericalError` (a substep RK4 cannot integrate).
    #[new]
    #[pyo3(signature = (config, record=None))]
    fn new(config: PyRef<'_, PyConfig>, record: Option<PyRef<'_, PyRecord>>) -> PyResult<Self> {
        guard(|| {
            let lab = &config.inner;
            let rec = record.as_ref().map(|r| &r.inner);
            let source = match rec {
                Some(r) => Source::Record(r),
                None => Source::Stream {
                    controller_only: false,
                },
            };
            let sim = build_any(lab, source).map_err(lab_err)?;
            Ok(Stepper {
                record_periods: sim.record_periods(),
                masses: lab.masses(),
                sim: Mutex::new(sim),
            })
        })
    }

    /// Sample the loop at the current time, then advance it one controller period.
    /// Without a record: ground acceleration `ag` (m/s^2, a float or N floats) at the
    /// start, going linearly to `next_ag` (default `ag`) over the period. With a record:
    /// no arguments. Returns what was observed and applied at the start of the period.
    /// Raises `NumericalError` if the state diverges.
    #[pyo3(signature = (ag=None, next_ag=None))]
    fn step(
        &self,
        ag: Option<&Bound<'_, PyAny>>,
        next_ag: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<StepResult> {
        guard(|| {
            let n = self.masses;
            let ground = match (self.streamed(), ag) {
                (true, Some(ag)) => {
                    let start = ground_of(ag, n, "ag")?;
                    let end = match next_ag {
                        Some(e) => ground_of(e, n, "next_ag")?,
                        None => start.clone(),
                    };
                    Some((start, end))
                }
                (true, None) => {
                    return Err(PyValueError::new_err(
                        "ag is required: this stepper has no record",
                    ));
                }
                (false, None) if next_ag.is_none() => None,
                (false, _) => {
                    return Err(PyValueError::new_err(
                        "this stepper is driven by its record: step() takes no ag",
                    ));
                }
            };
            let mut row = vec![0.0; row_len(n)];
            let mut sim = self.lock()?;
            let samples: Option<Vec<f64>> = ground.map(|(a, b)| [a, b].concat());
            let tripped = sim
                .step_row(samples.as_deref(), &mut row)
                .map_err(lab_err)?;
            Ok(StepResult::of_row(&row, tripped, n))
        })
    }

    /// Many steps with the GIL released. Without a record: `ag` of shape (periods,) (one
    /// ground acceleration per period) or (periods, N) (one per actuator); step k samples
    /// at ag[k] and goes linearly to ag[k + 1] (the last to `next_ag`, default held).
    /// With a record: no `ag`; `periods` steps (default: the rest of the record, or the
    /// rows of `out`). Fills the preallocated C-contiguous arrays of `out` (a dict from any
    /// of `eft.STEP_FIELDS` to arrays: float64 (periods, N) per actuator ((periods,) is also
    /// accepted for N = 1), float64 (periods,) "time", bool (periods,) "tripped") and
    /// returns it; without `out`, new arrays for every field, (periods, N) per actuator
    /// for every N.
    #[pyo3(signature = (ag=None, out=None, next_ag=None, *, periods=None))]
    fn step_many<'py>(
        &self,
        py: Python<'py>,
        ag: Option<&Bound<'py, PyAny>>,
        out: Option<Bound<'py, PyDict>>,
        next_ag: Option<&Bound<'py, PyAny>>,
        periods: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let masses = self.masses;
            let (ground, n) = match (self.record_periods, ag) {
                (None, Some(ag)) => {
                    let rows = ground_rows(ag, masses)?;
                    let n = rows.len() / masses;
                    if periods.is_some_and(|p| p != n) {
                        return Err(PyValueError::new_err(format!(
                            "periods = {periods:?} but ag has {n} rows"
                        )));
                    }
                    let last = match next_ag {
                        Some(e) => ground_of(e, masses, "next_ag")?,
                        None => rows[rows.len().saturating_sub(masses)..].to_vec(),
                    };
                    (Some((rows, last)), n)
                }
                (None, None) => {
                    return Err(PyValueError::new_err(
                        "ag is required: this stepper has no record",
                    ));
                }
                (Some(total), None) if next_ag.is_none() => {
                    let rows_of_out = match out.as_ref().and_then(|d| d.values().iter().next()) {
                        Some(a) => Some(a.getattr("shape")?.get_item(0)?.extract::<usize>()?),
                        None => None,
                    };
                    let rest = total.saturating_sub(self.lock()?.steps()) as usize;
                    (None, periods.or(rows_of_out).unwrap_or(rest))
                }
                (Some(_), _) => {
                    return Err(PyValueError::new_err(
                        "this stepper is driven by its record: step_many() takes no ag",
                    ));
                }
            };
            let out = match out {
                Some(d) => d,
                None => {
                    let d = PyDict::new(py);
                    d.set_item("time", PyArray1::<f64>::zeros(py, n, false))?;
                    for name in SAMPLE_FIELDS {
                        d.set_item(name, PyArray2::<f64>::zeros(py, [n, masses], false))?;
                    }
                    d.set_item("tripped", PyArray1::<bool>::zeros(py, n, false))?;
                    d
                }
            };
            let mut sinks = Vec::new();
            for (k, v) in out.iter() {
                let k: String = k.extract()?;
                sinks.push(sink(&k, &v, n, masses)?);
            }
            let mut times: Vec<&mut [f64]> = Vec::new();
            let mut fields: Vec<(usize, &mut [f64])> = Vec::new();
            let mut trips: Vec<&mut [bool]> = Vec::new();
            for s in sinks.iter_mut() {
                match s {
                    Sink::Time(a) => times.push(a.as_slice_mut()?),
                    Sink::Field(f, a) => fields.push((*f, a.as_slice_mut()?)),
                    Sink::Tripped(a) => trips.push(a.as_slice_mut()?),
                }
            }
            let mut guard = self.lock()?;
            let sim: &mut Box<dyn Loop> = &mut guard;
            // The rows from each period's start to the look-ahead's end, `next_ag` after
            // the last row: what the simulation of a whole record would see.
            let ahead = sim.samples_ahead();
            let ground = ground.map(|(mut rows, last)| {
                rows.extend_from_slice(&last);
                rows
            });
            py.detach(|| {
                let mut row = vec![0.0; row_len(masses)];
                for k in 0..n {
                    let g = ground.as_ref().map(|rows| {
                        let end = ((k + 1 + ahead) * masses).min(rows.len());
                        &rows[k * masses..end]
                    });
                    let tripped = sim.step_row(g, &mut row)?;
                    for t in times.iter_mut() {
                        t[k] = row[0];
                    }
                    for (f, slice) in fields.iter_mut() {
                        let from = 1 + *f * masses;
                        slice[k * masses..(k + 1) * masses]
                            .copy_from_slice(&row[from..from + masses]);
                    }
                    for t in trips.iter_mut() {
                        t[k] = tripped;
                    }
                }
                Ok::<(), LabError>(())
            })
            .map_err(lab_err)?;
            drop(guard);
            drop(sinks);
            Ok(out)
        })
    }

    /// Number of masses (and actuators) N.
    #[getter]
    fn masses(&self) -> usize {
        self.masses
    }

    /// With a record: the periods `run` simulates on it (stepping further continues with
    /// zero ground acceleration and zero expected response). Without: None.
    #[getter]
    fn record_periods(&self) -> Option<u64> {
        self.record_periods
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
        let Some(t) = self.lock()?.trip() else {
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

    /// The controller of actuator `actuator` of the loop alone (with the leads the timing
    /// sets). Raises `IndexError` for an actuator the loop does not have.
    #[pyo3(signature = (actuator=0))]
    fn controller(&self, actuator: usize) -> PyResult<Controller> {
        let inner = self.lock()?.controller(actuator).ok_or_else(|| {
            pyo3::exceptions::PyIndexError::new_err(format!(
                "actuator {actuator} of {}",
                self.masses
            ))
        })?;
        Ok(Controller { inner })
    }

    fn __repr__(&self) -> PyResult<String> {
        let sim = self.lock()?;
        Ok(format!(
            "Stepper(masses={}, period={}, time={}, steps={}, tripped={})",
            self.masses,
            sim.period(),
            sim.time(),
            sim.steps(),
            crate::py_bool(sim.trip().is_some())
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
/// Built from a `Config` (any supported number of masses) for one of its actuators; it is
/// exactly the controller `run` and `Stepper` use for that actuator (correction,
/// prediction and feedforward leads set by the timing). The precorrected velocity source
/// is allowed: the caller hands the expected velocity to `update`.
#[pyclass(module = "eft._eft", name = "Controller")]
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
    window_force_cmd: Option<(f64, f64)>,
    window_expected_velocity: Option<f64>,
) -> PyResult<ControllerInput> {
    let (f1, f2) = window_force_cmd.unwrap_or((force_cmd, force_cmd));
    let w = window_expected_velocity.unwrap_or(expected_velocity);
    // A NaN measurement would come back as NaN volts: refuse it by name instead.
    for (name, v) in [
        ("force_cmd", force_cmd),
        ("force", force),
        ("velocity", velocity),
        ("force_cmd_rate", force_cmd_rate),
        ("expected_velocity", expected_velocity),
        ("expected_acceleration", expected_acceleration),
        ("displacement", displacement),
        ("acceleration", acceleration),
        ("window_force_cmd", f1),
        ("window_force_cmd", f2),
        ("window_expected_velocity", w),
    ] {
        if !v.is_finite() {
            return Err(PyValueError::new_err(format!("{name} = {v} is not finite")));
        }
    }
    Ok(ControllerInput {
        force_cmd,
        force_cmd_rate,
        expected_velocity,
        expected_acceleration,
        force,
        displacement,
        velocity,
        acceleration,
        window_force_cmd: [f1, f2],
        window_expected_velocity: w,
    })
}

#[pymethods]
impl Controller {
    /// The controller of actuator `actuator` of `config`. Raises `ConfigError`,
    /// `NumericalError`, or `IndexError` for an actuator the config does not have.
    #[new]
    #[pyo3(signature = (config, actuator=0))]
    fn new(config: PyRef<'_, PyConfig>, actuator: usize) -> PyResult<Self> {
        guard(|| {
            let source = Source::Stream {
                controller_only: true,
            };
            let sim = build_any(&config.inner, source).map_err(lab_err)?;
            let inner = sim.controller(actuator).ok_or_else(|| {
                pyo3::exceptions::PyIndexError::new_err(format!(
                    "actuator {actuator} of {}",
                    config.inner.masses()
                ))
            })?;
            Ok(Controller { inner })
        })
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!(
            "Controller(correction=\"{}\", velocity_source=\"{}\", prediction=\"{}\", feedforward={}, cf={} V/N)",
            p.correction,
            p.velocity_source,
            p.prediction.name(),
            crate::py_bool(p.feedforward),
            p.cf
        )
    }

    /// The whole controller: command volts, correction volts, feedback volts and the
    /// servovalve command Ve = Vc + Vvfc - Vf, from the command force `force_cmd` (N), the
    /// load cell `force` (N), the velocity transducer `velocity` (m/s) and, as the
    /// configuration needs them, the command rate (N/s), the expected velocity (m/s) and
    /// acceleration (m/s^2), the LVDT displacement (m) and the accelerometer (m/s^2).
    #[pyo3(signature = (force_cmd, force, velocity, *, force_cmd_rate=0.0, expected_velocity=0.0, expected_acceleration=0.0, displacement=0.0, acceleration=0.0, window_force_cmd=None, window_expected_velocity=None))]
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        force_cmd: f64,
        force: f64,
        velocity: f64,
        force_cmd_rate: f64,
        expected_velocity: f64,
        expected_acceleration: f64,
        displacement: f64,
        acceleration: f64,
        window_force_cmd: Option<(f64, f64)>,
        window_expected_velocity: Option<f64>,
    ) -> PyResult<PyControllerOutput> {
        let o = self.inner.update(&input(
            force_cmd,
            force,
            velocity,
            force_cmd_rate,
            expected_velocity,
            expected_acceleration,
            displacement,
            acceleration,
            window_force_cmd,
            window_expected_velocity,
        )?);
        Ok(PyControllerOutput {
            command_volts: o.command_volts,
            correction_volts: o.correction_volts,
            feedback_volts: o.feedback_volts,
            drive_volts: o.drive_volts,
        })
    }

    /// `update` over arrays, sample after sample (the controller keeps its state between
    /// them): every argument is a 1-D array of one length n or a float used for every
    /// sample; `window_force_cmd` is (n, 2) or a pair. Returns a dict of float64 arrays
    /// (n,): command_volts, correction_volts, feedback_volts, drive_volts. Raises
    /// `ValueError` naming the argument and sample of a non-finite value or a wrong shape.
    #[pyo3(signature = (force_cmd, force, velocity, *, force_cmd_rate=None, expected_velocity=None, expected_acceleration=None, displacement=None, acceleration=None, window_force_cmd=None, window_expected_velocity=None))]
    #[allow(clippy::too_many_arguments)]
    fn update_many<'py>(
        &mut self,
        py: Python<'py>,
        force_cmd: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
        velocity: &Bound<'py, PyAny>,
        force_cmd_rate: Option<&Bound<'py, PyAny>>,
        expected_velocity: Option<&Bound<'py, PyAny>>,
        expected_acceleration: Option<&Bound<'py, PyAny>>,
        displacement: Option<&Bound<'py, PyAny>>,
        acceleration: Option<&Bound<'py, PyAny>>,
        window_force_cmd: Option<&Bound<'py, PyAny>>,
        window_expected_velocity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let given = [
                ("force_cmd", Some(force_cmd)),
                ("force", Some(force)),
                ("velocity", Some(velocity)),
                ("force_cmd_rate", force_cmd_rate),
                ("expected_velocity", expected_velocity),
                ("expected_acceleration", expected_acceleration),
                ("displacement", displacement),
                ("acceleration", acceleration),
                ("window_expected_velocity", window_expected_velocity),
            ];
            let mut cols = Vec::with_capacity(given.len());
            for (name, v) in given {
                cols.push((name, column_of(name, v)?));
            }
            let window = match window_force_cmd {
                None => None,
                Some(w) => Some(window_of(w)?),
            };
            // The length is the arrays'; floats and pairs follow it.
            let lengths = cols
                .iter()
                .filter_map(|(name, c)| match c {
                    Column::Many(v) => Some((*name, v.len())),
                    _ => None,
                })
                .chain(match &window {
                    Some(Column2::Many(v)) => Some(("window_force_cmd", v.len())),
                    _ => None,
                });
            let mut n = None;
            for (name, len) in lengths {
                match n {
                    None => n = Some((name, len)),
                    Some((first, m)) if m != len => {
                        return Err(PyValueError::new_err(format!(
                            "{name} has {len} samples but {first} has {m}"
                        )));
                    }
                    _ => {}
                }
            }
            let n = n.map_or(1, |(_, len)| len);
            let mut out = [(); 4].map(|_| Vec::with_capacity(n));
            for k in 0..n {
                let v: Vec<Option<f64>> = cols.iter().map(|(_, c)| c.at(k)).collect();
                let w = window.as_ref().map(|w| w.at(k));
                let inp = input(
                    v[0].unwrap_or(0.0),
                    v[1].unwrap_or(0.0),
                    v[2].unwrap_or(0.0),
                    v[3].unwrap_or(0.0),
                    v[4].unwrap_or(0.0),
                    v[5].unwrap_or(0.0),
                    v[6].unwrap_or(0.0),
                    v[7].unwrap_or(0.0),
                    w,
                    v[8],
                )
                .map_err(|e| PyValueError::new_err(format!("sample {k}: {}", e.value(py))))?;
                let o = self.inner.update(&inp);
                for (col, value) in out.iter_mut().zip([
                    o.command_volts,
                    o.correction_volts,
                    o.feedback_volts,
                    o.drive_volts,
                ]) {
                    col.push(value);
                }
            }
            let d = PyDict::new(py);
            for (name, col) in [
                "command_volts",
                "correction_volts",
                "feedback_volts",
                "drive_volts",
            ]
            .into_iter()
            .zip(out)
            {
                d.set_item(name, PyArray1::from_vec(py, col))?;
            }
            Ok(d)
        })
    }

    /// Command and correction volts (Vc, Vvfc): the part a digital controller sends
    /// through a DAC around an analog force loop. Arguments as `update`.
    #[pyo3(signature = (force_cmd, force, velocity, *, force_cmd_rate=0.0, expected_velocity=0.0, expected_acceleration=0.0, displacement=0.0, acceleration=0.0, window_force_cmd=None, window_expected_velocity=None))]
    #[allow(clippy::too_many_arguments)]
    fn reference(
        &mut self,
        force_cmd: f64,
        force: f64,
        velocity: f64,
        force_cmd_rate: f64,
        expected_velocity: f64,
        expected_acceleration: f64,
        displacement: f64,
        acceleration: f64,
        window_force_cmd: Option<(f64, f64)>,
        window_expected_velocity: Option<f64>,
    ) -> PyResult<(f64, f64)> {
        Ok(self.inner.reference(&input(
            force_cmd,
            force,
            velocity,
            force_cmd_rate,
            expected_velocity,
            expected_acceleration,
            displacement,
            acceleration,
            window_force_cmd,
            window_expected_velocity,
        )?))
    }

    /// The window `(s1, s2)` (s after a sample) over which this sample's output acts:
    /// sample the command there for `window_force_cmd`.
    #[getter]
    fn window(&self) -> (f64, f64) {
        self.inner.window()
    }

    /// Forget the predictor's history (the polynomial's past samples, the adaptive fit).
    fn reset(&mut self) {
        self.inner.reset();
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
        d.set_item("correction", p.correction.name())?;
        d.set_item("velocity_source", p.velocity_source.name())?;
        d.set_item("prediction", p.prediction.name())?;
        d.set_item("force_loop_multiple", p.lead.force_loop_multiple)?;
        d.set_item("feedforward", p.feedforward)?;
        d.set_item("correction_gain", p.correction_gain)?;
        d.set_item("area", p.area)?;
        d.set_item("compressibility", p.compressibility)?;
        d.set_item("flow_gain", p.flow_gain)?;
        d.set_item("q_max", p.q_max)?;
        d.set_item("kc", p.kc)?;
        d.set_item("supply_pressure", p.supply_pressure)?;
        d.set_item("min_root", p.min_root)?;
        d.set_item("window", p.lead.window())?;
        d.set_item("velocity_delay", p.lead.velocity_delay)?;
        d.set_item("model_mass", p.model.mass)?;
        d.set_item("model_stiffness", p.model.stiffness)?;
        d.set_item("model_damping", p.model.damping)?;
        Ok(d)
    }
}

/// One argument of `update_many`: absent, one float for every sample, or one per sample.
enum Column {
    Absent,
    One(f64),
    Many(Vec<f64>),
}

impl Column {
    fn at(&self, k: usize) -> Option<f64> {
        match self {
            Column::Absent => None,
            Column::One(v) => Some(*v),
            Column::Many(v) => Some(v[k]),
        }
    }
}

fn column_of(name: &str, v: Option<&Bound<'_, PyAny>>) -> PyResult<Column> {
    let Some(v) = v else {
        return Ok(Column::Absent);
    };
    if let Ok(x) = v.extract::<f64>() {
        return Ok(Column::One(x));
    }
    crate::record::f64_vec(v)
        .map(Column::Many)
        .map_err(|e| PyValueError::new_err(format!("{name}: {}", e.value(v.py()))))
}

/// `window_force_cmd` of `update_many`: one pair, or one pair per sample ((n, 2)).
enum Column2 {
    One((f64, f64)),
    Many(Vec<(f64, f64)>),
}

impl Column2 {
    fn at(&self, k: usize) -> (f64, f64) {
        match self {
            Column2::One(w) => *w,
            Column2::Many(v) => v[k],
        }
    }
}

fn window_of(w: &Bound<'_, PyAny>) -> PyResult<Column2> {
    if let Ok(pair) = w.extract::<(f64, f64)>() {
        return Ok(Column2::One(pair));
    }
    let np = w.py().import("numpy")?;
    let arr = np.call_method1("require", (w, "float64", ("C", "A")))?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(PyValueError::new_err(format!(
            "window_force_cmd: expected shape (n, 2), got {shape:?}"
        )));
    }
    let flat = crate::record::f64_vec(&arr.call_method0("ravel")?)?;
    Ok(Column2::Many(
        flat.chunks_exact(2).map(|p| (p[0], p[1])).collect(),
    ))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Stepper>()?;
    m.add_class::<StepResult>()?;
    m.add_class::<Controller>()?;
    m.add_class::<PyControllerOutput>()?;
    Ok(())
}
