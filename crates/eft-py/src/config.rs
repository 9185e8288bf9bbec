//! `eft.Config`: the run configuration (eft-lab's `LabConfig`), edited by dotted keys.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use eft_lab::config::LabConfig;
use eft_lab::error::LabError;

use crate::{guard, lab_err};

/// The configuration of a run: specimen, actuator, valve, controller, sensors, interlocks,
/// in SI units (units in the key names), the same schema as the `eft` command's TOML.
///
/// `Config()` is the built-in default (the paper's specimen and 90 gpm valve, digital
/// controller at 4096 Hz). Read and write keys as `cfg["controller.rate_hz"]`; setting a
/// section's `preset` (e.g. `cfg["valve.preset"] = "30gpm"`) replaces the whole section
/// by the preset, keeping the valve's flow law, as the `--valve` flag does.
/// `Config.from_toml(text)` / `cfg.to_toml()` round-trip with `eft config`.
#[pyclass(module = "eft._eft", name = "Config")]
#[derive(Clone)]
pub(crate) struct PyConfig {
    pub(crate) inner: LabConfig,
}

/// `obj` as a TOML value (via serde).
fn to_toml_value(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    pythonize::depythonize::<toml::Value>(obj)
        .map_err(|e| pyo3::exceptions::PyTypeError::new_err(e.to_string()))
}

#[pymethods]
impl PyConfig {
    /// The built-in default configuration (what `eft run` uses without --config).
    #[new]
    fn new() -> Self {
        PyConfig {
            inner: LabConfig::default(),
        }
    }

    /// Parse TOML text as `eft run --config` parses a file (presets expanded, unknown
    /// keys rejected); `path` names the text in errors. Raises `ConfigError`.
    #[staticmethod]
    #[pyo3(signature = (text, path="<string>"))]
    fn from_toml(text: &str, path: &str) -> PyResult<Self> {
        guard(|| {
            Ok(PyConfig {
                inner: eft_lab::config::parse_config(text, path).map_err(lab_err)?,
            })
        })
    }

    /// Read a TOML configuration file. Raises `EftFileNotFoundError` or `ConfigError`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        guard(|| {
            Ok(PyConfig {
                inner: eft_lab::config::load_config(&path).map_err(lab_err)?,
            })
        })
    }

    /// A configuration from a dict of sections (as `to_dict` gives); missing keys take
    /// their defaults. Raises `ConfigError`.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        guard(|| {
            let value = to_toml_value(d.as_any())?;
            let text =
                toml::to_string(&value).map_err(|e| lab_err(LabError::Internal(e.to_string())))?;
            Ok(PyConfig {
                inner: eft_lab::config::parse_config(&text, "<dict>").map_err(lab_err)?,
            })
        })
    }

    /// The resolved configuration as TOML (every key; presets expanded).
    fn to_toml(&self) -> PyResult<String> {
        guard(|| eft_lab::config::to_toml(&self.inner).map_err(lab_err))
    }

    /// The configuration as a dict of sections.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        guard(|| Ok(pythonize::pythonize(py, &self.inner)?))
    }

    /// Check every value and that RK4 can integrate the loop (as `eft config --check`).
    /// Raises `ConfigError` or `NumericalError` (an unstable substep).
    fn validate(&self, py: Python<'_>) -> PyResult<()> {
        guard(|| {
            let cfg = self.inner.clone();
            py.detach(|| eft_lab::config::validate(&cfg))
                .map_err(lab_err)
        })
    }

    /// Pickling (Dask, multiprocessing, `copy`): the resolved TOML, parsed back as
    /// `from_toml` parses it.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (String, &'static str))> {
        let text = slf.borrow().to_toml()?;
        Ok((
            slf.get_type().getattr("from_toml")?,
            (text, "<pickled Config>"),
        ))
    }

    /// Every key, as "section.key".
    fn keys(&self) -> PyResult<Vec<String>> {
        guard(|| self.inner.keys().map_err(lab_err))
    }

    /// Number of masses of the specimen.
    #[getter]
    fn masses(&self) -> usize {
        self.inner.masses()
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            let node = self
                .inner
                .get(key)
                .map_err(|_| pyo3::exceptions::PyKeyError::new_err(key.to_string()))?;
            Ok(pythonize::pythonize(py, &node)?)
        })
    }

    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            let value = to_toml_value(value)?;
            self.inner.set(key, value).map_err(lab_err)
        })
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyConfig>()
            .is_ok_and(|o| o.borrow().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "Config(masses={}, valve={:?} {}, timing=\"{}\" {} Hz, correction=\"{}\", prediction={}, feedforward={})",
            c.masses(),
            c.valve.preset,
            c.valve.flow,
            c.controller.timing,
            c.controller.rate_hz,
            c.controller.correction,
            c.controller.prediction.name(),
            c.controller.feedforward
        )
    }
}

/// The built-in presets as (section, name, description) tuples, as `eft presets` lists.
#[pyfunction]
fn presets() -> Vec<(String, String, String)> {
    eft_lab::config::presets()
        .into_iter()
        .map(|(s, n, d)| (s.to_string(), n.to_string(), d))
        .collect()
}

/// The full default configuration as TOML, every key documented (`eft config --dump`).
#[pyfunction]
fn default_config_toml() -> PyResult<String> {
    guard(|| eft_lab::config::dump_default().map_err(lab_err))
}

/// One line of documentation per configuration key ("section.key").
#[pyfunction]
fn config_docs<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in eft_lab::config::field_docs() {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// The comparison set of `config` (default: the built-in default) as the `eft run`
/// command builds it: [(name, Config)] for "no-correction", "linear" and "best".
#[pyfunction]
#[pyo3(signature = (config=None))]
fn comparison_set<'py>(
    py: Python<'py>,
    config: Option<PyRef<'_, PyConfig>>,
) -> PyResult<Bound<'py, PyList>> {
    let base = config.map(|c| c.inner.clone()).unwrap_or_default();
    let items: Vec<(String, PyConfig)> = eft_lab::run::comparison_set(&base)
        .into_iter()
        .map(|v| (v.name, PyConfig { inner: v.config }))
        .collect();
    PyList::new(py, items)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(default_config_toml, m)?)?;
    m.add_function(wrap_pyfunction!(config_docs, m)?)?;
    m.add_function(wrap_pyfunction!(comparison_set, m)?)?;
    Ok(())
}
