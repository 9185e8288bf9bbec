//! `eft.Record`: a ground-motion record (eft-lab's `Record`) with numpy views.

use std::path::PathBuf;

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use eft_io::record::{Format, Units};
use eft_lab::inputs::RecordRequest;

use crate::{guard, lab_err, record_err};

/// A uniformly sampled ground-acceleration record in SI units (m/s^2, s).
///
/// Sample k is at t = k * dt; between samples the record is linear. Build one with
/// `Record.read(path, ...)` (PEER .AT2, two-column CSV, eqsig or single-column text,
/// exactly as the `eft` command reads it) or `Record.from_array(accel, dt)`. Records are
/// immutable: `segment`, `scale`, `scale_to_pga` and `resample` return new records whose
/// provenance lists the processing.
#[pyclass(module = "eft._eft", frozen, name = "Record")]
#[derive(Clone)]
pub(crate) struct PyRecord {
    pub(crate) inner: eft_io::Record,
}

fn parse_format(s: Option<&str>) -> PyResult<Option<Format>> {
    s.map(|s| s.parse::<Format>().map_err(record_err))
        .transpose()
}

fn parse_units(s: Option<&str>) -> PyResult<Option<Units>> {
    s.map(|s| s.parse::<Units>().map_err(record_err))
        .transpose()
}

/// A 1-D float64 copy of any array-like.
pub(crate) fn f64_vec(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    // Contiguous and aligned: an array unpickled from an out-of-band buffer (Dask's
    // protocol 5) may start at any byte.
    let arr = np.call_method1("require", (obj, "float64", ("C", "A")))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "expected a 1-D array, got {ndim} dimensions"
        )));
    }
    let ro: PyReadonlyArray1<'_, f64> = arr.extract()?;
    Ok(ro.as_slice()?.to_vec())
}

/// A numpy array that owns `v` (no copy), made read-only.
pub(crate) fn frozen_array<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
) -> PyResult<Bound<'py, PyArray1<T>>> {
    let arr = PyArray1::from_vec(py, v);
    arr.getattr("flags")?.setattr("writeable", false)?;
    Ok(arr)
}

#[pymethods]
impl PyRecord {
    /// Read a record file and prepare it as `eft run` does with the same flags: read
    /// (format from the extension and contents unless `format` is given: "at2", "csv",
    /// "single", "eqsig"; `units`: "g", "cm/s2", "gal", "m/s2"; `dt` in s for
    /// single-column files), then segment [`from_s`, `to_s`], scale by `scale` or to a
    /// PGA of `pga_g` (in g), and resample to `resample_dt` s.
    ///
    /// Raises `EftFileNotFoundError` (a `FileNotFoundError`) for a missing file and
    /// `RecordError` for a malformed one.
    #[staticmethod]
    #[pyo3(signature = (path, *, format=None, units=None, dt=None, from_s=None, to_s=None, scale=None, pga_g=None, resample_dt=None))]
    #[allow(clippy::too_many_arguments)]
    fn read(
        py: Python<'_>,
        path: PathBuf,
        format: Option<&str>,
        units: Option<&str>,
        dt: Option<f64>,
        from_s: Option<f64>,
        to_s: Option<f64>,
        scale: Option<f64>,
        pga_g: Option<f64>,
        resample_dt: Option<f64>,
    ) -> PyResult<Self> {
        guard(|| {
            let request = RecordRequest {
                path,
                format: parse_format(format)?,
                units: parse_units(units)?,
                dt,
                from: from_s,
                to: to_s,
                scale,
                pga_g,
                resample_dt,
            };
            let inner = py.detach(|| request.load()).map_err(lab_err)?;
            Ok(PyRecord { inner })
        })
    }

    /// A record from samples in memory: `accel` (any 1-D array-like) in `units`
    /// (default m/s^2), sample interval `dt` s; `name` stands for the file in the
    /// provenance. Raises `RecordError` for a bad dt, no samples or a non-finite sample.
    #[staticmethod]
    #[pyo3(signature = (accel, dt, *, units="m/s2", name="<array>"))]
    fn from_array(accel: &Bound<'_, PyAny>, dt: f64, units: &str, name: &str) -> PyResult<Self> {
        guard(|| {
            let units = parse_units(Some(units))?.unwrap_or(Units::MPerS2);
            let samples = f64_vec(accel)?;
            let inner =
                eft_io::Record::from_samples(dt, samples, name, units).map_err(record_err)?;
            Ok(PyRecord { inner })
        })
    }

    /// Sample interval (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// The acceleration samples (m/s^2), a new read-only float64 array.
    #[getter]
    fn accel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        frozen_array(py, self.inner.accel().to_vec())
    }

    /// Time of each sample (s), k * dt.
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let dt = self.inner.dt();
        frozen_array(py, (0..self.inner.npts()).map(|k| k as f64 * dt).collect())
    }

    /// Number of samples (never 0).
    #[getter]
    fn npts(&self) -> usize {
        self.inner.npts()
    }

    /// Duration (npts - 1) * dt (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// Where the record came from and what was done to it: path, format, description,
    /// source_units, npts, dt, pga (m/s^2, absolute), pga_sign, pga_index, pga_time,
    /// processing (one line per step).
    #[getter]
    fn provenance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.inner.provenance();
        let d = PyDict::new(py);
        d.set_item("path", &p.path)?;
        d.set_item("format", p.format.to_string())?;
        d.set_item("description", &p.description)?;
        d.set_item("source_units", p.source_units.to_string())?;
        d.set_item("npts", p.npts)?;
        d.set_item("dt", p.dt)?;
        d.set_item("pga", p.pga)?;
        d.set_item("pga_sign", p.pga_sign)?;
        d.set_item("pga_index", p.pga_index)?;
        d.set_item("pga_time", p.pga_time)?;
        d.set_item("processing", &p.processing)?;
        Ok(d)
    }

    /// The samples with from_s <= t <= to_s, times re-based to 0.
    fn segment(&self, from_s: f64, to_s: f64) -> PyResult<Self> {
        guard(|| {
            Ok(PyRecord {
                inner: self.inner.segment(from_s, to_s).map_err(record_err)?,
            })
        })
    }

    /// Every sample times `factor`.
    fn scale(&self, factor: f64) -> PyResult<Self> {
        guard(|| {
            Ok(PyRecord {
                inner: self.inner.scale(factor).map_err(record_err)?,
            })
        })
    }

    /// Scaled so that its peak ground acceleration is `pga_g` (in g).
    fn scale_to_pga(&self, pga_g: f64) -> PyResult<Self> {
        guard(|| {
            Ok(PyRecord {
                inner: self
                    .inner
                    .scale_to_pga(pga_g * eft_io::record::G)
                    .map_err(record_err)?,
            })
        })
    }

    /// Resampled to interval `dt` (s), linearly (the record's own interpretation).
    fn resample(&self, dt: f64) -> PyResult<Self> {
        guard(|| {
            Ok(PyRecord {
                inner: self.inner.resample(dt).map_err(record_err)?,
            })
        })
    }

    fn __len__(&self) -> usize {
        self.inner.npts()
    }

    /// Pickling (Dask, multiprocessing, `copy`): the samples and where they came from;
    /// npts, dt and the PGA are recomputed when the record is rebuilt.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, RecordState<'py>)> {
        let py = slf.py();
        let r = &slf.get().inner;
        let p = r.provenance();
        Ok((
            slf.get_type().getattr("_restore")?,
            (
                r.dt(),
                frozen_array(py, r.accel().to_vec())?,
                p.path.clone(),
                p.format.to_string(),
                p.description.clone(),
                p.source_units.to_string(),
                p.processing.clone(),
            ),
        ))
    }

    /// The record `__reduce__` describes (samples in m/s^2), checked as `from_array`
    /// checks its input.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn _restore(
        dt: f64,
        accel: &Bound<'_, PyAny>,
        path: String,
        format: &str,
        description: Option<String>,
        units: &str,
        processing: Vec<String>,
    ) -> PyResult<Self> {
        guard(|| {
            let provenance = eft_io::record::Provenance::origin(
                path,
                format.parse().map_err(record_err)?,
                description,
                units.parse().map_err(record_err)?,
                processing,
            );
            let inner =
                eft_io::Record::restore(dt, f64_vec(accel)?, provenance).map_err(record_err)?;
            Ok(PyRecord { inner })
        })
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyRecord>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        let p = self.inner.provenance();
        format!(
            "Record(path={:?}, format={:?}, npts={}, dt={}, pga={:.6} m/s^2 at {:.3} s)",
            p.path,
            p.format.to_string(),
            p.npts,
            p.dt,
            p.pga,
            p.pga_time
        )
    }
}

/// What a pickled record holds: dt, samples (m/s^2), path, format, description, source
/// units and processing steps.
type RecordState<'py> = (
    f64,
    Bound<'py, PyArray1<f64>>,
    String,
    String,
    Option<String>,
    String,
    Vec<String>,
);

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRecord>()
}
