//! `eft.sdof_response`: the ideal (base-excited) response of a linear SDOF, the
//! expected response eft computes before every test, exposed for comparisons with other
//! integrators.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use eft_lab::error::LabError;

use crate::{guard, lab_err};

type Arrays<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Relative displacement and velocity of `m x'' + c x' + k x = -m ag(t)` at every sample of
/// `accel` (m/s^2, interval `dt` s, linear between samples), from rest: the exact map of
/// each interval (eft-core's `offline::sdof_exact_response`).
#[pyfunction]
fn sdof_response<'py>(
    py: Python<'py>,
    accel: PyReadonlyArray1<'py, f64>,
    dt: f64,
    mass: f64,
    stiffness: f64,
    damping: f64,
) -> PyResult<Arrays<'py>> {
    guard(|| {
        let samples = accel.as_slice()?;
        let n = samples.len();
        let (x, v) = py
            .detach(|| {
                let (mut x, mut v) = (vec![0.0; n], vec![0.0; n]);
                eft_core::offline::sdof_exact_response(
                    mass, stiffness, damping, samples, dt, &mut x, &mut v,
                )
                .map(|()| (x, v))
            })
            .map_err(|e| lab_err(LabError::core(e)))?;
        Ok((PyArray1::from_vec(py, x), PyArray1::from_vec(py, v)))
    })
}

/// Add the function to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sdof_response, m)?)
}
