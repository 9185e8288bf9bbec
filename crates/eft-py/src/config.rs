//! `eft.Config`: the run configuration (eft-lab's `LabConfig`), edited by dotted keys.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use eft_lab::config::LabConfig;
use eft_lab::error::LabError;

use crate::{guard, lab_err, unknown_key_err};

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

fn no_removal() -> PyErr {
    pyo3::exceptions::PyTypeError::new_err(
        "keys cannot be removed from a configuration; set a value (or a section's preset) instead",
    )
}

/// `obj` as a TOML value (via serde); numpy scalars and arrays as their Python values.
fn to_toml_value(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let module: String = obj.get_type().getattr("__module__")?.extract()?;
    if module == "numpy" && obj.hasattr("tolist")? {
        return to_toml_value(&obj.call_method0("tolist")?);
    }
    pythonize::depythonize::<toml::Value>(obj)
        .map_err(|e| pyo3::exceptions::PyTypeError::new_err(e.to_string()))
}

impl PyConfig {
    /// Set one key, checking its own value only.
    fn set_unchecked(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        guard(|| {
            if !self.inner.has_key(key) {
                return Err(unknown_key_err(key));
            }
            let value = to_toml_value(value)?;
            self.inner.set(key, value).map_err(lab_err)
        })
    }

    /// The building's shape: one story stiffness and damping per mass.
    fn check_shape(&self) -> PyResult<()> {
        self.inner.specimen.check_counts().map_err(|e| {
            lab_err(match e {
                LabError::Field { key, message } => LabError::Field {
                    key,
                    message: format!(
                        "{message}: set specimen.masses_kg, story_stiffness_n_per_m and \
                         story_damping_n_s_per_m together with Config.update"
                    ),
                },
                e => e,
            })
        })
    }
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
            let node = self.inner.get(key).map_err(|_| unknown_key_err(key))?;
            Ok(pythonize::pythonize(py, &node)?)
        })
    }

    /// Set one key (a dotted name); the value is checked at once, and so is the
    /// building's shape (one story stiffness and damping per mass: change the mass count
    /// with `update`, which sets the keys together). Raises `UnknownKeyError` for a key
    /// that does not exist, `ConfigError` for a bad value; the configuration is then
    /// unchanged.
    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut next = self.clone();
        next.set_unchecked(key, value)?;
        next.check_shape()?;
        *self = next;
        Ok(())
    }

    /// Keys cannot be removed (every key has a value); raises `TypeError`, or
    /// `UnknownKeyError` for a key that does not exist.
    fn __delitem__(&mut self, key: &str) -> PyResult<()> {
        if !self.inner.has_key(key) {
            return Err(unknown_key_err(key));
        }
        Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "`{key}` cannot be removed from a configuration; set a value (or a section's preset) instead"
        )))
    }

    fn __contains__(&self, key: &Bound<'_, PyAny>) -> bool {
        key.extract::<String>()
            .is_ok_and(|k| self.inner.get(&k).is_ok())
    }

    fn __iter__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let keys = self.keys()?;
        Ok(pyo3::types::PyList::new(py, keys)?.try_iter()?.into_any())
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(self.keys()?.len())
    }

    /// The value of `key`, or `default` when it is not a key.
    #[pyo3(signature = (key, default=None))]
    fn get<'py>(
        &self,
        py: Python<'py>,
        key: &str,
        default: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        match self.inner.get(key) {
            Ok(node) => Ok(pythonize::pythonize(py, &node)?),
            Err(_) => Ok(default.unwrap_or_else(|| py.None().into_bound(py))),
        }
    }

    /// Set several keys from a mapping (or pairs) and keyword arguments, in order; all or
    /// nothing: on an error the configuration is unchanged.
    #[pyo3(signature = (other=None, **kwargs))]
    fn update(
        &mut self,
        other: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        let mut pairs: Vec<(String, Bound<'_, PyAny>)> = Vec::new();
        if let Some(o) = other {
            let items = if o.hasattr("keys")? {
                o.call_method0("items")?
            } else {
                o.clone()
            };
            for item in items.try_iter()? {
                pairs.push(item?.extract()?);
            }
        }
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                pairs.push((k.extract()?, v));
            }
        }
        let mut next = self.clone();
        for (k, v) in &pairs {
            next.set_unchecked(k, v)?;
        }
        next.check_shape()?;
        *self = next;
        Ok(())
    }

    /// Every (key, value) pair, in `keys()` order.
    fn items<'py>(&self, py: Python<'py>) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
        self.keys()?
            .into_iter()
            .map(|k| {
                let v = self.__getitem__(py, &k)?;
                Ok((k, v))
            })
            .collect()
    }

    /// The value of `key` (every key has one, so `default` is never stored); raises
    /// `UnknownKeyError` for a key that does not exist.
    #[pyo3(signature = (key, default=None))]
    fn setdefault<'py>(
        &self,
        py: Python<'py>,
        key: &str,
        default: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let _ = default;
        self.__getitem__(py, key)
    }

    /// Keys cannot be removed: raises `TypeError` (as `del`).
    #[pyo3(signature = (key, default=None))]
    fn pop(&mut self, key: &str, default: Option<Bound<'_, PyAny>>) -> PyResult<()> {
        let _ = default;
        self.__delitem__(key)
    }

    /// Keys cannot be removed: raises `TypeError`.
    fn popitem(&mut self) -> PyResult<()> {
        Err(no_removal())
    }

    /// Keys cannot be removed: raises `TypeError`.
    fn clear(&mut self) -> PyResult<()> {
        Err(no_removal())
    }

    /// Every value, in `keys()` order.
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        Ok(self.items(py)?.into_iter().map(|(_, v)| v).collect())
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
            crate::py_bool(c.controller.feedforward)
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
