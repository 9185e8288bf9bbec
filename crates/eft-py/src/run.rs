//! Runs, the comparison set, MCAP output, the envelope and sweeps.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use eft_lab::batch::NUMERIC_METRICS;
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::mcap_out::{McapOptions, McapRun, McapStats};
use eft_lab::run::{ActuatorSignals, MassSignals, RunOutput, RunSummary, Signals, Variant};

use crate::config::PyConfig;
use crate::record::{PyRecord, frozen_array};
use crate::{guard, lab_err};

/// Names of the per-actuator and per-mass signals, in `RunResult.actuators[i]` and
/// `masses[i]`: eft-lab's, declared once.
const ACTUATOR_SIGNALS: &[&str] = ActuatorSignals::NAMES;
const MASS_SIGNALS: &[&str] = MassSignals::NAMES;

/// One finished run: every signal as a read-only numpy array (handed over from Rust
/// without a copy), its summary and metrics, and `to_mcap(path)`.
///
/// Signals are sampled at the controller rate: `time`, `ground_accel`, `tripped`, and per
/// actuator (`actuators[i]`: force_cmd, command_volts, correction_volts, drive_volts,
/// spool, flow, pressure, force) and per mass (`masses[i]`: x, v, a, x_expected,
/// v_expected). `result["force"]` is `actuators[0]["force"]` (likewise every name of
/// actuator 0 and mass 0), handy for the SDOF.
#[pyclass(module = "eft._eft", frozen, name = "RunResult")]
pub(crate) struct PyRunResult {
    summary: RunSummary,
    config: LabConfig,
    record: eft_io::Record,
    dt: f64,
    time: Py<PyArray1<f64>>,
    ground_accel: Py<PyArray1<f64>>,
    tripped: Py<PyArray1<bool>>,
    actuators: Vec<Vec<Py<PyArray1<f64>>>>,
    masses: Vec<Vec<Py<PyArray1<f64>>>>,
}

impl PyRunResult {
    /// Move the signals of `out` into numpy arrays (no copy).
    fn new(
        py: Python<'_>,
        out: RunOutput,
        config: LabConfig,
        record: eft_io::Record,
    ) -> PyResult<Self> {
        let RunOutput { summary, signals } = out;
        let Signals {
            dt,
            time,
            ground_accel,
            actuators,
            masses,
            tripped,
        } = signals;
        let arr = |v: Vec<f64>| frozen_array(py, v).map(Bound::unbind);
        let actuators = actuators
            .into_iter()
            .map(|a| {
                a.into_columns()
                    .into_iter()
                    .map(arr)
                    .collect::<PyResult<Vec<_>>>()
            })
            .collect::<PyResult<Vec<_>>>()?;
        let masses = masses
            .into_iter()
            .map(|m| {
                m.into_columns()
                    .into_iter()
                    .map(arr)
                    .collect::<PyResult<Vec<_>>>()
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(PyRunResult {
            summary,
            config,
            record,
            dt,
            time: arr(time)?,
            ground_accel: arr(ground_accel)?,
            tripped: frozen_array(py, tripped)?.unbind(),
            actuators,
            masses,
        })
    }

    /// The signals back as eft-lab's `RunOutput` (a copy), for the MCAP writer.
    fn output(&self, py: Python<'_>) -> PyResult<RunOutput> {
        let v = |a: &Py<PyArray1<f64>>| -> PyResult<Vec<f64>> {
            Ok(a.bind(py).readonly().as_slice()?.to_vec())
        };
        let columns = |set: &Vec<Py<PyArray1<f64>>>| -> PyResult<Vec<Vec<f64>>> {
            set.iter().map(v).collect()
        };
        let missing = || crate::internal_err("a signal set lost a column".into());
        let actuators = self
            .actuators
            .iter()
            .map(|a| ActuatorSignals::from_columns(columns(a)?).ok_or_else(missing))
            .collect::<PyResult<Vec<_>>>()?;
        let masses = self
            .masses
            .iter()
            .map(|m| MassSignals::from_columns(columns(m)?).ok_or_else(missing))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(RunOutput {
            summary: self.summary.clone(),
            signals: Signals {
                dt: self.dt,
                time: v(&self.time)?,
                ground_accel: v(&self.ground_accel)?,
                actuators,
                masses,
                tripped: self.tripped.bind(py).readonly().as_slice()?.to_vec(),
            },
        })
    }
}

/// The metrics of a summary by batch column name (worst over actuators).
fn metrics_dict<'py>(py: Python<'py>, s: &RunSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let numbers = eft_lab::batch::metric_numbers(s);
    for (name, value) in eft_lab::batch::METRIC_COLUMNS.iter().zip(numbers) {
        d.set_item(*name, value)?;
    }
    d.set_item("interlock", s.interlock.as_ref().map(|t| t.limit.name()))?;
    d.set_item("interlock_time_s", s.interlock.as_ref().map(|t| t.time_s))?;
    Ok(d)
}

#[pymethods]
impl PyRunResult {
    /// Variant name (its field in the MCAP messages).
    #[getter]
    fn variant(&self) -> &str {
        &self.summary.variant
    }

    /// The run's summary exactly as one entry of `runs` in `eft run --summary` JSON.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(pythonize::pythonize(py, &self.summary)?)
    }

    /// The metrics by name, as the columns of a sweep: force/displacement delay_ms,
    /// normalised_error_pct, peak_error_pct, fourier_ratio_near_fn, peaks (worst over
    /// actuators), `interlock` (the tripped limit or None) and `interlock_time_s`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, &self.summary)
    }

    /// The configuration of the run.
    #[getter]
    fn config(&self) -> PyConfig {
        PyConfig {
            inner: self.config.clone(),
        }
    }

    /// The record of the run.
    #[getter]
    fn record(&self) -> PyRecord {
        PyRecord {
            inner: self.record.clone(),
        }
    }

    /// Sample interval of the signals: the controller period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// Time of each sample (s).
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.time.bind(py).clone()
    }

    /// Ground acceleration at each sample (m/s^2).
    #[getter]
    fn ground_accel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.ground_accel.bind(py).clone()
    }

    /// Whether the interlock had tripped at each sample.
    #[getter]
    fn tripped<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.tripped.bind(py).clone()
    }

    /// Per actuator, a dict of its signals (force_cmd N, command_volts V,
    /// correction_volts V, drive_volts V, spool, flow m^3/s, pressure Pa, force N).
    #[getter]
    fn actuators<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.actuators
            .iter()
            .map(|a| {
                let d = PyDict::new(py);
                for (name, arr) in ACTUATOR_SIGNALS.iter().zip(a) {
                    d.set_item(*name, arr.bind(py))?;
                }
                Ok(d)
            })
            .collect()
    }

    /// Per mass, a dict of its signals (x m, v m/s, a m/s^2, x_expected m, v_expected m/s).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.masses
            .iter()
            .map(|m| {
                let d = PyDict::new(py);
                for (name, arr) in MASS_SIGNALS.iter().zip(m) {
                    d.set_item(*name, arr.bind(py))?;
                }
                Ok(d)
            })
            .collect()
    }

    /// Write this run to an MCAP file (the same topics, schemas and metadata as `eft run
    /// --single --out`); keep every `decimate`-th sample, values as `precision` ("f32" or
    /// "f64"), chunks compressed with `compression` ("lz4", "zstd" in a wheel built with the `zstd` feature, or "none"). Returns the
    /// writer's statistics. Raises `OutputExistsError` if `path` exists and not `overwrite`.
    #[pyo3(signature = (path, *, decimate=1, overwrite=false, precision="f32", compression="lz4"))]
    fn to_mcap<'py>(
        &self,
        py: Python<'py>,
        path: PathBuf,
        decimate: usize,
        overwrite: bool,
        precision: &str,
        compression: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let out = self.output(py)?;
            let options = mcap_options(decimate, overwrite, precision, compression)?;
            let stats = py
                .detach(|| {
                    eft_lab::mcap_out::write_run(&path, &self.record, &self.config, &out, &options)
                })
                .map_err(lab_err)?;
            stats_dict(py, &stats)
        })
    }

    /// Every signal as columns of one table, in order: `ground_accel`, `tripped`, then
    /// each actuator signal and each mass signal suffixed by its index (`force_0`,
    /// `x_0`, ...). The arrays are the result's own (read-only, no copy).
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("ground_accel", self.ground_accel.bind(py))?;
        d.set_item("tripped", self.tripped.bind(py))?;
        for (i, a) in self.actuators.iter().enumerate() {
            for (name, arr) in ACTUATOR_SIGNALS.iter().zip(a) {
                d.set_item(format!("{name}_{i}"), arr.bind(py))?;
            }
        }
        for (i, m) in self.masses.iter().enumerate() {
            for (name, arr) in MASS_SIGNALS.iter().zip(m) {
                d.set_item(format!("{name}_{i}"), arr.bind(py))?;
            }
        }
        Ok(d)
    }

    /// The signals as a `pandas.DataFrame` indexed by `time` (s), one column per signal
    /// and actuator or mass (see `columns`). Needs pandas.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = optional_import(py, "pandas", "to_pandas")?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("name", "time")?;
        let index = pd.call_method("Index", (self.time.bind(py),), Some(&kwargs))?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("index", index)?;
        pd.call_method("DataFrame", (self.columns(py)?,), Some(&kwargs))
    }

    /// The signals as a `polars.DataFrame`: a `time` column (s) first, then the columns
    /// of `columns`. Needs polars.
    fn to_polars<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pl = optional_import(py, "polars", "to_polars")?;
        let d = PyDict::new(py);
        d.set_item("time", self.time.bind(py))?;
        d.update(self.columns(py)?.as_mapping())?;
        pl.call_method1("DataFrame", (d,))
    }

    /// The result in a Jupyter cell: variant, rate, duration and the metrics table.
    fn _repr_html_(&self) -> String {
        let s = &self.summary;
        let mut rows = String::new();
        for (name, value) in eft_lab::batch::METRIC_COLUMNS
            .iter()
            .zip(eft_lab::batch::metric_numbers(s))
        {
            rows.push_str(&format!(
                "<tr><td>{}</td><td style=\"text-align:right\">{}</td></tr>",
                html_escape(name),
                html_number(value)
            ));
        }
        let trip = match &s.interlock {
            Some(t) => format!(
                "tripped: {} at {:.4} s",
                html_escape(t.limit.name()),
                t.time_s
            ),
            None => "no interlock trip".into(),
        };
        format!(
            "<div><b>eft RunResult</b> {} &mdash; {} masses, {} Hz, {} samples ({:.3} s), {}\
             <table><thead><tr><th>metric</th><th>value</th></tr></thead><tbody>{rows}</tbody></table></div>",
            html_escape(&s.variant),
            self.masses.len(),
            s.rate_hz,
            s.steps,
            s.steps as f64 * self.dt,
            trip
        )
    }

    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match name {
            "time" => return Ok(self.time.bind(py).clone().into_any()),
            "ground_accel" => return Ok(self.ground_accel.bind(py).clone().into_any()),
            "tripped" => return Ok(self.tripped.bind(py).clone().into_any()),
            _ => {}
        }
        if let Some(i) = ACTUATOR_SIGNALS.iter().position(|n| *n == name) {
            if let Some(a) = self.actuators.first() {
                return Ok(a[i].bind(py).clone().into_any());
            }
        }
        if let Some(i) = MASS_SIGNALS.iter().position(|n| *n == name) {
            if let Some(m) = self.masses.first() {
                return Ok(m[i].bind(py).clone().into_any());
            }
        }
        Err(pyo3::exceptions::PyKeyError::new_err(name.to_string()))
    }

    /// Pickling (Dask, multiprocessing, `copy`): the summary as JSON, the configuration
    /// as TOML, the record, and every signal as an array.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, RunState<'py>)> {
        let py = slf.py();
        let r = slf.get();
        let summary =
            serde_json::to_string(&r.summary).map_err(|e| crate::internal_err(e.to_string()))?;
        let config = eft_lab::config::to_toml(&r.config).map_err(lab_err)?;
        let sets = |s: &Vec<Vec<Py<PyArray1<f64>>>>| -> Vec<Vec<Py<PyArray1<f64>>>> {
            s.iter()
                .map(|cols| cols.iter().map(|c| c.clone_ref(py)).collect())
                .collect()
        };
        Ok((
            slf.get_type().getattr("_restore")?,
            (
                summary,
                config,
                PyRecord {
                    inner: r.record.clone(),
                },
                r.dt,
                [r.time.clone_ref(py), r.ground_accel.clone_ref(py)],
                r.tripped.clone_ref(py),
                sets(&r.actuators),
                sets(&r.masses),
            ),
        ))
    }

    /// The result `__reduce__` describes; the signal sets must have their names' number
    /// of columns, every signal one value per sample.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn _restore(
        py: Python<'_>,
        summary: &str,
        config: &str,
        record: PyRef<'_, PyRecord>,
        dt: f64,
        clock: [Bound<'_, PyAny>; 2],
        tripped: Vec<bool>,
        actuators: Vec<Vec<Bound<'_, PyAny>>>,
        masses: Vec<Vec<Bound<'_, PyAny>>>,
    ) -> PyResult<Self> {
        guard(|| {
            let bad = |what: &str| crate::internal_err(format!("a pickled RunResult {what}"));
            let summary: RunSummary = serde_json::from_str(summary)
                .map_err(|e| bad(&format!("has an unreadable summary: {e}")))?;
            let config =
                eft_lab::config::parse_config(config, "<pickled RunResult>").map_err(lab_err)?;
            let [time, ground] = clock;
            let time = crate::record::f64_vec(&time)?;
            let n = time.len();
            // Each set's columns, every one a value per sample.
            let columns = |set: &Vec<Bound<'_, PyAny>>, names: &[&str]| {
                let cols = set
                    .iter()
                    .map(crate::record::f64_vec)
                    .collect::<PyResult<Vec<_>>>()?;
                if cols.len() != names.len() || cols.iter().any(|c| c.len() != n) {
                    return Err(bad("has a signal set of the wrong shape"));
                }
                Ok(cols)
            };
            let missing = || bad("lost a column");
            let actuators = actuators
                .iter()
                .map(|a| {
                    ActuatorSignals::from_columns(columns(a, ACTUATOR_SIGNALS)?).ok_or_else(missing)
                })
                .collect::<PyResult<Vec<_>>>()?;
            let masses = masses
                .iter()
                .map(|m| MassSignals::from_columns(columns(m, MASS_SIGNALS)?).ok_or_else(missing))
                .collect::<PyResult<Vec<_>>>()?;
            if tripped.len() != n
                || actuators.len() != masses.len()
                || actuators.len() != summary.actuators.len()
            {
                return Err(bad("has signals of different lengths"));
            }
            let signals = Signals {
                dt,
                time,
                ground_accel: crate::record::f64_vec(&ground)?,
                actuators,
                masses,
                tripped,
            };
            let record = record.inner.clone();
            PyRunResult::new(py, RunOutput { summary, signals }, config, record)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "RunResult(variant={:?}, steps={}, rate_hz={}, masses={})",
            self.summary.variant,
            self.summary.steps,
            self.summary.rate_hz,
            self.masses.len()
        )
    }
}

/// What a pickled result holds: summary JSON, configuration TOML, record, dt, time and
/// ground acceleration, tripped flags, and the actuator and mass signal sets.
type RunState<'py> = (
    String,
    String,
    PyRecord,
    f64,
    [Py<PyArray1<f64>>; 2],
    Py<PyArray1<bool>>,
    Vec<Vec<Py<PyArray1<f64>>>>,
    Vec<Vec<Py<PyArray1<f64>>>>,
);

/// `module`, or an `ImportError` saying which method needs it.
fn optional_import<'py>(
    py: Python<'py>,
    module: &str,
    method: &str,
) -> PyResult<Bound<'py, PyModule>> {
    py.import(module).map_err(|_| {
        pyo3::exceptions::PyImportError::new_err(format!(
            "RunResult.{method}() needs {module}: pip install {module}"
        ))
    })
}

/// `text` with the HTML special characters escaped.
pub(crate) fn html_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A metric for a table cell: four decimals, an en dash for NaN (not measured).
pub(crate) fn html_number(v: f64) -> String {
    if v.is_nan() {
        "&ndash;".into()
    } else {
        format!("{v:.4}")
    }
}

fn stats_dict<'py>(py: Python<'py>, s: &McapStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("path", &s.path)?;
    d.set_item("bytes", s.bytes)?;
    d.set_item("messages", s.messages.clone())?;
    d.set_item("total_messages", s.total_messages)?;
    d.set_item("bytes_per_message", s.bytes_per_message)?;
    d.set_item("chunks", s.chunks)?;
    Ok(d)
}

/// Run `config` (default: the built-in default) on `record` for the record's duration,
/// with the GIL released; `variant` names the run. Returns a `RunResult`.
///
/// With `raise_on_trip`, an interlock trip raises `InterlockError` instead of returning a
/// result whose `metrics["interlock"]` names the limit. Raises `ConfigError`,
/// `NumericalError` (an unstable substep, divergence).
#[pyfunction]
#[pyo3(signature = (record, config=None, *, variant="run", raise_on_trip=false))]
fn run(
    py: Python<'_>,
    record: PyRef<'_, PyRecord>,
    config: Option<PyRef<'_, PyConfig>>,
    variant: &str,
    raise_on_trip: bool,
) -> PyResult<PyRunResult> {
    guard(|| {
        // The variant names an MCAP field in `to_mcap`: refused here, not there.
        eft_lab::mcap_out::check_variant(variant).map_err(lab_err)?;
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let rec = record.inner.clone();
        let out = py
            .detach(|| eft_lab::run::run(&rec, &cfg, variant))
            .map_err(lab_err)?;
        if raise_on_trip {
            check_trip(&out.summary)?;
        }
        PyRunResult::new(py, out, cfg, rec)
    })
}

/// An interlock trip of `s` as `InterlockError`.
fn check_trip(s: &RunSummary) -> PyResult<()> {
    let Some(t) = &s.interlock else {
        return Ok(());
    };
    Err(lab_err(LabError::Interlock(eft_core::Trip {
        limit: t.limit,
        actuator: t.actuator,
        time: t.time_s,
        value: t.value,
        threshold: t.threshold,
    })))
}

/// `[(name, Config)]` as eft-lab variants.
fn variants_of(variants: &Bound<'_, PyAny>) -> PyResult<Vec<Variant>> {
    let mut out = Vec::new();
    for item in variants.try_iter()? {
        let (name, cfg): (String, PyRef<'_, PyConfig>) = item?.extract()?;
        out.push(Variant {
            name,
            config: cfg.inner.clone(),
        });
    }
    Ok(out)
}

/// Run several named configurations on `record` in parallel in Rust (GIL released):
/// `variants` is a list of (name, Config), e.g. `comparison_set(config)`; by default the
/// comparison set of the built-in default, as `eft run` runs it. Returns one `RunResult`
/// per variant, in order.
#[pyfunction]
#[pyo3(signature = (record, variants=None))]
fn run_all(
    py: Python<'_>,
    record: PyRef<'_, PyRecord>,
    variants: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PyRunResult>> {
    guard(|| {
        let variants = match variants {
            Some(v) => variants_of(v)?,
            None => eft_lab::run::comparison_set(&LabConfig::default()),
        };
        let rec = record.inner.clone();
        let outs = py
            .detach(|| eft_lab::run::run_all(&rec, &variants))
            .map_err(lab_err)?;
        outs.into_iter()
            .zip(variants)
            .map(|(o, v)| PyRunResult::new(py, o, v.config, rec.clone()))
            .collect()
    })
}

/// The comparison set of `config` (no correction, linear correction, best) on `record`,
/// run in parallel, as `eft run` does without --single. Checks the configuration first.
#[pyfunction]
#[pyo3(signature = (record, config=None))]
fn compare(
    py: Python<'_>,
    record: PyRef<'_, PyRecord>,
    config: Option<PyRef<'_, PyConfig>>,
) -> PyResult<Vec<PyRunResult>> {
    guard(|| {
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let rec = record.inner.clone();
        let variants = eft_lab::run::comparison_set(&cfg);
        let outs = py
            .detach(|| {
                eft_lab::config::validate(&cfg)?;
                eft_lab::run::run_all(&rec, &variants)
            })
            .map_err(lab_err)?;
        outs.into_iter()
            .zip(variants)
            .map(|(o, v)| PyRunResult::new(py, o, v.config, rec.clone()))
            .collect()
    })
}

fn results_of<'a>(results: &'a [PyRef<'a, PyRunResult>]) -> Vec<RunSummary> {
    results.iter().map(|r| r.summary.clone()).collect()
}

/// The `eft run --summary` JSON of `results` on `record`, as a dict: eft_version,
/// record (provenance), runs (one summary per result).
#[pyfunction]
fn summary<'py>(
    py: Python<'py>,
    record: PyRef<'_, PyRecord>,
    results: Vec<PyRef<'py, PyRunResult>>,
) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let s = eft_lab::report::Summary::new(&record.inner, results_of(&results));
        Ok(pythonize::pythonize(py, &s)?)
    })
}

/// The at-a-glance table `eft run` prints for `results` on `record`.
#[pyfunction]
fn table(record: PyRef<'_, PyRecord>, results: Vec<PyRef<'_, PyRunResult>>) -> PyResult<String> {
    guard(|| Ok(eft_lab::report::Summary::new(&record.inner, results_of(&results)).table()))
}

/// Write several runs of one record (e.g. a comparison set) to one MCAP file, one topic
/// per time grid with a field per variant, as `eft run --out` does (`precision` and `compression` as `to_mcap`).
/// Returns the writer's statistics.
#[pyfunction]
#[pyo3(signature = (path, results, *, decimate=1, overwrite=false, precision="f32", compression="lz4"))]
fn write_mcap<'py>(
    py: Python<'py>,
    path: PathBuf,
    results: Vec<PyRef<'py, PyRunResult>>,
    decimate: usize,
    overwrite: bool,
    precision: &str,
    compression: &str,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let first = results.first().ok_or_else(|| {
            pyo3::exceptions::PyValueError::new_err("write_mcap needs at least one result")
        })?;
        let record = first.record.clone();
        let outputs = results
            .iter()
            .map(|r| r.output(py))
            .collect::<PyResult<Vec<_>>>()?;
        let configs: Vec<LabConfig> = results.iter().map(|r| r.config.clone()).collect();
        let options = mcap_options(decimate, overwrite, precision, compression)?;
        let stats = py
            .detach(|| {
                let runs: Vec<McapRun<'_>> = configs
                    .iter()
                    .zip(&outputs)
                    .map(|(config, output)| McapRun { config, output })
                    .collect();
                eft_lab::mcap_out::write(&path, &record, &runs, &options)
            })
            .map_err(lab_err)?;
        stats_dict(py, &stats)
    })
}

/// The MCAP options of `to_mcap` and `write_mcap`; a bad name raises `ValueError`.
fn mcap_options(
    decimate: usize,
    overwrite: bool,
    precision: &str,
    compression: &str,
) -> PyResult<McapOptions> {
    let encoding = eft_lab::mcap_out::Encoding {
        precision: eft_lab::mcap_out::Precision::parse("precision", precision).map_err(lab_err)?,
        compression: eft_lab::mcap_out::Compression::parse("compression", compression)
            .map_err(lab_err)?,
        ..Default::default()
    };
    Ok(McapOptions {
        decimate,
        encoding,
        overwrite,
    })
}

/// The servovalve sizing of the paper's Fig. 5, as `eft envelope`: the demand of `record`
/// on the specimen and actuator of `config` against each valve of `valves` (preset names
/// or Configs whose valve section is used; default: the catalogue 15gpm, 30gpm, 90gpm, or
/// with `configured` only the configured valve), with largest spool opening `alpha`.
/// Returns the report (as `eft envelope --summary` writes it) as a dict.
#[pyfunction]
#[pyo3(signature = (record, config=None, *, valves=None, alpha=0.8, configured=false))]
fn envelope<'py>(
    py: Python<'py>,
    record: PyRef<'_, PyRecord>,
    config: Option<PyRef<'_, PyConfig>>,
    valves: Option<&Bound<'py, PyAny>>,
    alpha: f64,
    configured: bool,
) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let valves = match valves {
            Some(list) => {
                let mut out = Vec::new();
                for item in list.try_iter()? {
                    let item = item?;
                    if let Ok(name) = item.extract::<String>() {
                        out.push(eft_lab::config::ValveConfig::preset(&name).ok_or_else(|| {
                            lab_err(LabError::field(
                                "valve.preset",
                                format!("\"{name}\" is unknown; see eft.presets()"),
                            ))
                        })?);
                    } else {
                        let c: PyRef<'_, PyConfig> = item.extract()?;
                        out.push(c.inner.valve.clone());
                    }
                }
                out
            }
            None if configured => vec![cfg.valve.clone()],
            None => eft_lab::envelope::catalogue(),
        };
        let rec = record.inner.clone();
        let report = py
            .detach(|| eft_lab::envelope::analyse(&rec, &cfg, &valves, alpha))
            .map_err(lab_err)?;
        Ok(pythonize::pythonize(py, &report)?)
    })
}

/// A column of values as a numpy array: int64, float64 or bool when every value is one,
/// else str.
fn param_column<'py>(py: Python<'py>, values: &[&toml::Value]) -> PyResult<Bound<'py, PyAny>> {
    if values.iter().all(|v| v.is_integer()) {
        let v: Vec<i64> = values.iter().filter_map(|v| v.as_integer()).collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    if values.iter().all(|v| v.is_integer() || v.is_float()) {
        let v: Vec<f64> = values
            .iter()
            .filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    if values.iter().all(|v| v.is_bool()) {
        let v: Vec<bool> = values.iter().filter_map(|v| v.as_bool()).collect();
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    let v: Vec<String> = values
        .iter()
        .map(|v| match v {
            toml::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
        .collect();
    str_array(py, v)
}

/// A numpy str array (dtype `<U`), so a DataFrame of the columns has no object column.
fn str_array<'py, S: AsRef<str>>(py: Python<'py>, values: Vec<S>) -> PyResult<Bound<'py, PyAny>> {
    let list = PyList::new(py, values.iter().map(|s| s.as_ref()))?;
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "str")?;
    np.call_method("array", (list,), Some(&kwargs))
}

/// A sweep, as `eft batch` runs one, in parallel in Rust (GIL released), writing no file:
/// every record of `records` (a Record or a list) times the cartesian product of `sweep`
/// (config key "section.key" or "record.scale" -> list of values) on `config` (default:
/// the built-in default), `threads` at once (0 = every core; the numbers do not depend on
/// it). Returns a dict of typed numpy columns in run-id order: id (int64), record (str),
/// each swept key in the order given (int64, float64, bool or str), the metrics (float64,
/// as `RunResult.metrics`, NaN for a failed run), interlock (str, the tripped limit or "")
/// and error (str, "" when the run succeeded). Runs are numbered records outermost, then
/// the keys in the order given, the last varying fastest. Every combination is checked
/// before anything runs (`ConfigError`).
#[pyfunction]
#[pyo3(signature = (records, sweep, config=None, *, threads=0))]
fn batch<'py>(
    py: Python<'py>,
    records: &Bound<'py, PyAny>,
    sweep: &Bound<'py, PyDict>,
    config: Option<PyRef<'_, PyConfig>>,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let recs: Vec<eft_io::Record> = match records.cast::<PyRecord>() {
            Ok(r) => vec![r.get().inner.clone()],
            Err(_) => {
                let mut v = Vec::new();
                for item in records.try_iter()? {
                    v.push(item?.cast::<PyRecord>()?.get().inner.clone());
                }
                v
            }
        };
        // In the dict's order: the order of the runs and of the columns.
        let mut keys: Vec<(String, Vec<toml::Value>)> = Vec::new();
        for (k, values) in sweep.iter() {
            let k: String = k.extract()?;
            // A string is iterable, but a sweep of its characters is never what was meant.
            let values = if values.hasattr("tolist")? {
                values.call_method0("tolist")?
            } else {
                values
            };
            if !(values.is_instance_of::<PyList>()
                || values.is_instance_of::<pyo3::types::PyTuple>())
            {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "sweep[{k:?}]: expected a list of values, got {}",
                    values.get_type().name()?
                )));
            }
            let mut vals = Vec::new();
            for v in values.try_iter()? {
                vals.push(
                    pythonize::depythonize::<toml::Value>(&v?)
                        .map_err(|e| pyo3::exceptions::PyTypeError::new_err(e.to_string()))?,
                );
            }
            keys.push((k, vals));
        }
        let base = config.map(|c| c.inner.clone()).unwrap_or_default();
        let (sweep, rows) = py
            .detach(|| {
                let sweep = eft_lab::batch::Sweep::from_parts(recs, base, &keys)?;
                let rows = sweep.run_rows(threads)?;
                Ok::<_, LabError>((sweep, rows))
            })
            .map_err(lab_err)?;
        let out = PyDict::new(py);
        out.set_item(
            "id",
            PyArray1::from_vec(py, rows.iter().map(|r| r.id as i64).collect()),
        )?;
        out.set_item(
            "record",
            str_array(py, rows.iter().map(|r| r.record.as_str()).collect())?,
        )?;
        for (j, key) in sweep.keys.iter().enumerate() {
            let values: Vec<&toml::Value> =
                rows.iter().map(|r| &sweep.runs[r.id].params[j].1).collect();
            out.set_item(key, param_column(py, &values)?)?;
        }
        let numbers: Vec<[f64; NUMERIC_METRICS]> = rows
            .iter()
            .map(|r| {
                r.summary
                    .as_ref()
                    .map(eft_lab::batch::metric_numbers)
                    .unwrap_or([f64::NAN; NUMERIC_METRICS])
            })
            .collect();
        for (c, name) in eft_lab::batch::METRIC_COLUMNS
            .iter()
            .take(NUMERIC_METRICS)
            .enumerate()
        {
            out.set_item(
                *name,
                PyArray1::from_vec(py, numbers.iter().map(|n| n[c]).collect()),
            )?;
        }
        let interlock: Vec<&str> = rows
            .iter()
            .map(|r| {
                r.summary
                    .as_ref()
                    .and_then(|s| s.interlock.as_ref().map(|t| t.limit.name()))
                    .unwrap_or("")
            })
            .collect();
        out.set_item("interlock", str_array(py, interlock)?)?;
        out.set_item(
            "interlock_time_s",
            PyArray1::from_vec(
                py,
                rows.iter()
                    .map(|r| {
                        r.summary
                            .as_ref()
                            .and_then(|s| s.interlock.as_ref().map(|t| t.time_s))
                            .unwrap_or(f64::NAN)
                    })
                    .collect(),
            ),
        )?;
        let errors: Vec<&str> = rows
            .iter()
            .map(|r| r.error.as_deref().unwrap_or(""))
            .collect();
        out.set_item("error", str_array(py, errors)?)?;
        Ok(out)
    })
}

/// Read back an MCAP file eft wrote (`eft run --out`, `RunResult.to_mcap`,
/// `write_mcap`) with the reader `eft report` uses: one `RunResult` per run, in the
/// order written, with its configuration and summary as stored and its signals at the
/// kept samples (every `decimate`-th). `record` of each result is the ground
/// acceleration as stored (at the kept samples), labelled with the original record's
/// path. Raises `EftFileNotFoundError`, or `ConfigError` naming what is malformed.
#[pyfunction]
fn read_mcap(py: Python<'_>, path: PathBuf) -> PyResult<Vec<PyRunResult>> {
    guard(|| {
        let file = py
            .detach(|| eft_lab::mcap_in::read(&path))
            .map_err(lab_err)?;
        let source = file
            .record
            .get("path")
            .cloned()
            .unwrap_or_else(|| "record".into());
        file.runs
            .into_iter()
            .map(|run| {
                let s = &run.signals;
                let label = format!("{source} (as stored in {})", path.display());
                let record = eft_io::Record::from_samples(
                    s.dt,
                    s.ground_accel.clone(),
                    &label,
                    eft_io::record::Units::MPerS2,
                )
                .map_err(|e| lab_err(e.into()))?;
                let out = RunOutput {
                    summary: run.summary,
                    signals: run.signals,
                };
                PyRunResult::new(py, out, run.config, record)
            })
            .collect()
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_class::<PyRunResult>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(run_all, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(summary, m)?)?;
    m.add_function(wrap_pyfunction!(table, m)?)?;
    m.add_function(wrap_pyfunction!(write_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(envelope, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    Ok(())
}
