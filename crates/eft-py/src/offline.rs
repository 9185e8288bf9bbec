//! `eft.sdof_response`: the ideal (base-excited) response of a linear SDOF, the
//! expected response eft computes before every test, exposed for comparisons with other
//! integrators.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use eft_core::{Rayleigh, Record, Story, Structure};
use eft_lab::error::LabError;

use crate::{guard, lab_err};

type Arrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// Relative displacement, velocity and acceleration of `m x'' + c x' + k x = -m ag(t)`
/// at every sample of `accel` (m/s^2, interval `dt` s, linear between samples), by RK4
/// with `substeps` steps per sample, from rest.
#[pyfunction]
#[pyo3(signature = (accel, dt, mass, stiffness, damping, substeps = 1))]
fn sdof_response<'py>(
    py: Python<'py>,
    accel: PyReadonlyArray1<'py, f64>,
    dt: f64,
    mass: f64,
    stiffness: f64,
    damping: f64,
    substeps: usize,
) -> PyResult<Arrays<'py>> {
    guard(|| {
        let samples = accel.as_slice()?;
        let structure = Structure {
            mass: [mass],
            stories: [Story::linear(stiffness, damping)],
            rayleigh: Rayleigh {
                mass_coeff: 0.0,
                stiffness_coeff: 0.0,
            },
        };
        let n = samples.len();
        let (x, v, a) = py
            .detach(|| {
                let (mut x, mut v, mut a) = (vec![[0.0]; n], vec![[0.0]; n], vec![[0.0]; n]);
                eft_core::offline::expected_response(
                    &structure,
                    &Record { dt, samples },
                    dt,
                    substeps,
                    &mut x,
                    &mut v,
                    &mut a,
                )
                .map(|()| (x, v, a))
            })
            .map_err(|e| lab_err(LabError::core(e)))?;
        // [f64; 1] -> f64 has the same layout, so these collects reuse the allocation.
        let flat = |b: Vec<[f64; 1]>| b.into_iter().map(|[s]| s).collect::<Vec<f64>>();
        Ok((
            PyArray1::from_vec(py, flat(x)),
            PyArray1::from_vec(py, flat(v)),
            PyArray1::from_vec(py, flat(a)),
        ))
    })
}

/// Add the function to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sdof_response, m)?)
}
