//! `eft.analyze` and `eft.linear_model`: what `eft analyze` computes, from Python.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyComplex, PyDict, PyList};

use eft_analysis::{LinearModel, Method, Quantity, analyse, frequency_grid};
use faer::{Mat, c64};

use crate::config::PyConfig;
use crate::{guard, lab_err};

fn complex<'py>(py: Python<'py>, z: c64) -> Bound<'py, PyComplex> {
    PyComplex::from_doubles(py, z.re, z.im)
}

fn matrix<'py>(py: Python<'py>, m: &Mat<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect();
    if m.nrows() == 0 {
        return Ok(PyArray2::zeros(py, [0, m.ncols()], false));
    }
    Ok(PyArray2::from_vec2(py, &rows)?)
}

/// The linear analysis of `config` (default: the built-in default), as `eft analyze`
/// prints it: the closed-loop poles (one of each conjugate pair, ascending in frequency,
/// each with `s` (1/s), `z` (sampled loops, else None), `freq_hz`, `damping` and `kind`,
/// e.g. "structure mode 1"), `stable`, the RK4 limits (`fastest_eigenvalue` 1/s,
/// `substep` s, `max_stable_substep` s or None, `core_rule_substep` s), the `zeros` of
/// F_i/f_cmd_i per actuator (None where not defined: sampled loops, precorrected
/// velocity), and the Bode data over `points` log-spaced frequencies from `fmin` to `fmax`
/// Hz (default: the Nyquist rate, 200 Hz if analog) of the configuration and its
/// comparison set: `bode["freq_hz"]` and `bode["curves"]`, each with `label`,
/// `actuator`, `quantity` ("force" F/f_cmd N/N, "displacement" x/f_cmd m/N) and the
/// complex `response`. `hold_delay` represents a sampled loop as the continuous plant
/// times ZOH and delay instead of exactly at the samples.
#[pyfunction]
#[pyo3(signature = (config=None, *, fmin=0.1, fmax=None, points=400, hold_delay=false))]
fn analyze<'py>(
    py: Python<'py>,
    config: Option<PyRef<'_, PyConfig>>,
    fmin: f64,
    fmax: Option<f64>,
    points: usize,
    hold_delay: bool,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let method = if hold_delay {
            Method::HoldDelay
        } else {
            Method::Sampled
        };
        let a = py
            .detach(|| {
                let grid = frequency_grid(&cfg, fmin, fmax, points)?;
                analyse(&cfg, &grid, method)
            })
            .map_err(lab_err)?;
        let out = PyDict::new(py);
        let poles = PyList::empty(py);
        for p in &a.modes.poles {
            let d = PyDict::new(py);
            d.set_item("s", complex(py, p.s))?;
            d.set_item("z", p.z.map(|z| complex(py, z)))?;
            d.set_item("freq_hz", p.freq_hz)?;
            d.set_item("damping", p.damping)?;
            d.set_item("kind", p.kind.to_string())?;
            poles.append(d)?;
        }
        out.set_item("poles", poles)?;
        out.set_item("stable", a.modes.stable)?;
        out.set_item("fastest_eigenvalue", a.modes.fastest)?;
        out.set_item("substep", a.modes.substep)?;
        out.set_item("max_stable_substep", a.modes.max_stable_substep)?;
        out.set_item("core_rule_substep", a.modes.core_rule_substep)?;
        let zeros = PyList::empty(py);
        for z in &a.zeros {
            match z {
                Some(z) => zeros.append(PyList::new(py, z.iter().map(|v| complex(py, *v)))?)?,
                None => zeros.append(py.None())?,
            }
        }
        out.set_item("zeros", zeros)?;
        let bode = PyDict::new(py);
        bode.set_item("freq_hz", PyArray1::from_slice(py, &a.bode.freq_hz))?;
        let curves = PyList::empty(py);
        for c in &a.bode.curves {
            let d = PyDict::new(py);
            d.set_item("label", &c.label)?;
            d.set_item("actuator", c.actuator)?;
            d.set_item(
                "quantity",
                match c.quantity {
                    Quantity::Force => "force",
                    Quantity::Displacement => "displacement",
                },
            )?;
            let values: Vec<numpy::Complex64> = c
                .values
                .iter()
                .map(|z| numpy::Complex64::new(z.re, z.im))
                .collect();
            d.set_item("response", PyArray1::from_vec(py, values))?;
            curves.append(d)?;
        }
        bode.set_item("curves", curves)?;
        out.set_item("bode", bode)?;
        out.set_item("timing", cfg.controller.timing.name())?;
        Ok(out)
    })
}

/// The linearised loop of `config` as state-space matrices, taken from the simulation
/// itself (its derivative and sampled controller, probed around rest). State order: x
/// (N, m), v (N, m/s), p (N, Pa). `a` (3N x 3N) is the Jacobian of the derivative RK4
/// integrates: the whole analog loop, or the plant under held volts (digital) or with its
/// analog force loop (mixed); `b_cmd[kind]` (3N x N) the derivative per command field
/// (`force` N, `force_rate` N/s, `velocity` m/s, `acceleration` m/s^2; zero unless
/// analog); `b_held` (3N x N) per held volt; `c_volts` (N x 3N) and `d_volts[kind]` (N x
/// N) the sampled controller's volts per state and per command field; `areas` (m^2, F =
/// A p); `timing`, `period` (s), `delay` (periods), `masses`.
#[pyfunction]
#[pyo3(signature = (config=None))]
fn linear_model<'py>(
    py: Python<'py>,
    config: Option<PyRef<'_, PyConfig>>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
        let m = py.detach(|| LinearModel::build(&cfg)).map_err(lab_err)?;
        let out = PyDict::new(py);
        out.set_item("a", matrix(py, &m.a)?)?;
        out.set_item("b_held", matrix(py, &m.b_held)?)?;
        let b_cmd = PyDict::new(py);
        let d_volts = PyDict::new(py);
        for (k, kind) in eft_analysis::model::COMMAND_KINDS.iter().enumerate() {
            b_cmd.set_item(*kind, matrix(py, &m.b_cmd[k])?)?;
            d_volts.set_item(*kind, matrix(py, &m.d_volts[k])?)?;
        }
        out.set_item("b_cmd", b_cmd)?;
        out.set_item("c_volts", matrix(py, &m.c_volts)?)?;
        out.set_item("d_volts", d_volts)?;
        out.set_item("areas", PyArray1::from_slice(py, &m.areas))?;
        out.set_item(
            "natural_frequencies",
            PyArray1::from_slice(py, &m.natural_frequencies),
        )?;
        out.set_item("timing", m.timing.name())?;
        out.set_item("period", m.period)?;
        out.set_item("delay", m.delay)?;
        out.set_item("masses", m.masses)?;
        Ok(out)
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(linear_model, m)?)?;
    Ok(())
}
