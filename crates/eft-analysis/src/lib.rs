//! Linear analysis of the closed loop (faer): the linearised state-space model taken from
//! the simulation itself, its eigenvalues and RK4 limits, and frequency responses with the
//! digital hold and delay in exact form, and the force spectra of a run ([`spectra`]).
//! docs/analysis.md explains the choices.

#![deny(missing_docs)]

pub mod compensators;
pub mod discrete;
pub mod model;
pub mod modes;
pub mod report;
pub mod response;
pub mod rk4;
pub mod spectra;

/// The complex number type of every response (re-exported so callers need no faer).
pub use faer::c64;
pub use model::LinearModel;
pub use modes::{ModeKind, Modes, Pole, force_zeros, modes};
pub use report::{Analysis, analyse, frequency_grid};
pub use response::{
    Bode, BodeCurve, MAX_POINTS, Method, Quantity, actuator_response, curves, log_grid,
};
