//! `eft-py`: the Python package `eft` over the same Rust code as the `eft` command.
//!
//! This crate holds no simulation logic. It converts between Python objects (numpy arrays,
//! dicts, floats) and the types of `eft-lab` and `eft-core`, releases the GIL while Rust
//! works, maps every `LabError` to a Python exception class of its kind, and turns any Rust
//! panic into `eft.InternalError` so that no panic ever reaches Python.
//!
//! The compiled module is `eft._eft`; `python/eft/__init__.py` re-exports it.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

use eft_io::record::RecordError;
use eft_lab::error::LabError;

mod analysis;
mod config;
mod offline;
mod record;
mod run;
mod stepper;

/// The exception classes, created once per interpreter.
struct Exceptions {
    eft: Py<PyType>,
    record: Py<PyType>,
    config: Py<PyType>,
    unknown_key: Py<PyType>,
    numerical: Py<PyType>,
    interlock: Py<PyType>,
    io: Py<PyType>,
    not_found: Py<PyType>,
    exists: Py<PyType>,
    internal: Py<PyType>,
}

static EXCEPTIONS: PyOnceLock<Exceptions> = PyOnceLock::new();

/// `type(name, bases, {"__module__": "eft", "__doc__": doc})`.
fn make_type(
    py: Python<'_>,
    name: &str,
    bases: Vec<Bound<'_, PyAny>>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let ns = PyDict::new(py);
    ns.set_item("__module__", "eft")?;
    ns.set_item("__doc__", doc)?;
    let ty = py
        .get_type::<PyType>()
        .call1((name, PyTuple::new(py, bases)?, ns))?;
    Ok(ty.cast_into::<PyType>()?.unbind())
}

fn exceptions(py: Python<'_>) -> PyResult<&Exceptions> {
    EXCEPTIONS.get_or_try_init(py, || {
        let builtins = py.import("builtins")?;
        let b = |name: &str| builtins.getattr(name);
        let eft = make_type(
            py,
            "EftError",
            vec![b("Exception")?],
            "Base class of every error eft raises.",
        )?;
        let sub = |name: &str, extra: Option<&str>, doc: &str| -> PyResult<Py<PyType>> {
            let mut bases = vec![eft.bind(py).clone().into_any()];
            if let Some(extra) = extra {
                bases.push(b(extra)?);
            }
            make_type(py, name, bases, doc)
        };
        let record = sub(
            "RecordError",
            Some("ValueError"),
            "A ground-motion record could not be read or processed (the message names the file, line, column and token).",
        )?;
        let config = sub(
            "ConfigError",
            Some("ValueError"),
            "A configuration does not parse, has an unknown key, or a value out of range (the message names the key).",
        )?;
        let unknown_key = make_type(
            py,
            "UnknownKeyError",
            vec![config.bind(py).clone().into_any(), b("KeyError")?],
            "A configuration key that does not exist, on get, set or delete (also a KeyError, as a mapping raises).",
        )?;
        let numerical = sub(
            "NumericalError",
            None,
            "The run stopped: the state diverged, or RK4 cannot integrate the substep (the message names the longest stable one).",
        )?;
        let interlock = sub(
            "InterlockError",
            None,
            "An interlock tripped and the caller asked for trips to be errors (attributes limit, actuator, time_s, value, threshold).",
        )?;
        let io = sub(
            "EftIOError",
            Some("OSError"),
            "Reading or writing a file failed.",
        )?;
        let not_found = make_type(
            py,
            "EftFileNotFoundError",
            vec![io.bind(py).clone().into_any(), b("FileNotFoundError")?],
            "A file to read does not exist (also a FileNotFoundError).",
        )?;
        let exists = make_type(
            py,
            "OutputExistsError",
            vec![io.bind(py).clone().into_any(), b("FileExistsError")?],
            "An output file exists and overwrite was not asked for (also a FileExistsError).",
        )?;
        let internal = sub(
            "InternalError",
            None,
            "A bug in eft (including a Rust panic, which never reaches Python as such).",
        )?;
        Ok(Exceptions {
            eft,
            record,
            config,
            unknown_key,
            numerical,
            interlock,
            io,
            not_found,
            exists,
            internal,
        })
    })
}

/// A `PyErr` of class `ty` built from `args`.
fn raise<'py>(py: Python<'py>, ty: &Py<PyType>, args: impl IntoPyObject<'py>) -> PyErr {
    match ty.bind(py).call1((args,)) {
        Ok(obj) => PyErr::from_value(obj),
        Err(e) => e,
    }
}

/// `OSError`-style exception `(errno, strerror, filename)`.
fn raise_os(py: Python<'_>, ty: &Py<PyType>, errno: Option<i32>, msg: String, path: &str) -> PyErr {
    let args = (errno, msg, path);
    match ty.bind(py).call1(args) {
        Ok(obj) => PyErr::from_value(obj),
        Err(e) => e,
    }
}

/// Map a `LabError` to the Python exception of its kind.
pub(crate) fn lab_err(e: LabError) -> PyErr {
    Python::attach(|py| {
        let ex = match exceptions(py) {
            Ok(ex) => ex,
            Err(err) => return err,
        };
        match e {
            LabError::Record(RecordError::Io { path, source }) => io_err(py, ex, &path, source),
            LabError::Record(r) => raise(py, &ex.record, r.to_string()),
            LabError::Config { .. } | LabError::Field { .. } => {
                raise(py, &ex.config, e.to_string())
            }
            LabError::Numerical(_) => raise(py, &ex.numerical, e.to_string()),
            LabError::Interlock(t) => {
                let err = raise(py, &ex.interlock, e.to_string());
                let v = err.value(py);
                let _ = v.setattr("limit", t.limit.name());
                let _ = v.setattr("actuator", t.actuator);
                let _ = v.setattr("time_s", t.time);
                let _ = v.setattr("value", t.value);
                let _ = v.setattr("threshold", t.threshold);
                err
            }
            LabError::Io { path, source } => io_err(py, ex, &path, source),
            LabError::OutputExists { ref path } => {
                let msg = e.to_string();
                raise_os(py, &ex.exists, Some(17), msg, path)
            }
            LabError::SameFile { .. } => pyo3::exceptions::PyValueError::new_err(e.to_string()),
            LabError::Internal(m) => raise(py, &ex.internal, format!("internal error: {m}")),
        }
    })
}

fn io_err(py: Python<'_>, ex: &Exceptions, path: &str, source: std::io::Error) -> PyErr {
    let ty = if source.kind() == std::io::ErrorKind::NotFound {
        &ex.not_found
    } else {
        &ex.io
    };
    let errno = source
        .raw_os_error()
        .or((source.kind() == std::io::ErrorKind::NotFound).then_some(2));
    raise_os(py, ty, errno, source.to_string(), path)
}

/// A record error as a Python exception.
pub(crate) fn record_err(e: RecordError) -> PyErr {
    lab_err(LabError::Record(e))
}

/// `eft.UnknownKeyError` for configuration key `key`.
pub(crate) fn unknown_key_err(key: &str) -> PyErr {
    Python::attach(|py| match exceptions(py) {
        Ok(ex) => raise(
            py,
            &ex.unknown_key,
            format!("`{key}` is not a configuration key"),
        ),
        Err(e) => e,
    })
}

/// A bool as Python prints it, for reprs.
pub(crate) fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

/// `eft.InternalError(msg)`.
pub(crate) fn internal_err(msg: String) -> PyErr {
    lab_err(LabError::Internal(msg))
}

/// Run `f`, turning a Rust panic into `eft.InternalError`: no panic reaches Python.
pub(crate) fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(internal_err(format!("Rust panic: {msg}")))
        }
    }
}

/// The compiled part of the `eft` package.
#[pymodule]
fn _eft(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let ex = exceptions(py)?;
    for (name, ty) in [
        ("EftError", &ex.eft),
        ("RecordError", &ex.record),
        ("ConfigError", &ex.config),
        ("UnknownKeyError", &ex.unknown_key),
        ("NumericalError", &ex.numerical),
        ("InterlockError", &ex.interlock),
        ("EftIOError", &ex.io),
        ("EftFileNotFoundError", &ex.not_found),
        ("OutputExistsError", &ex.exists),
        ("InternalError", &ex.internal),
    ] {
        m.add(name, ty.clone_ref(py))?;
    }
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "SUPPORTED_MASSES",
        PyTuple::new(py, eft_lab::run::SUPPORTED_MASSES)?,
    )?;
    m.add(
        "STEP_FIELDS",
        PyTuple::new(py, stepper::step_fields().collect::<Vec<_>>())?,
    )?;
    record::register(m)?;
    analysis::register(m)?;
    config::register(m)?;
    run::register(m)?;
    stepper::register(m)?;
    offline::register(m)?;
    Ok(())
}
