//! eft-core: the real-time engine of effective force testing (EFT).
//!
//! A structure of N lumped masses (SDOF is N = 1) fixed to the lab floor, one servohydraulic
//! actuator per mass pushing the effective force `-m ag(t)`, a force controller with the
//! velocity feedback correction of Dimig et al. (1999), sensors, interlocks, and the timing
//! of an analog, digital or mixed controller, integrated by fixed-step RK4.
//!
//! The crate is `no_std`, has no `alloc` in its dependency graph, and its step path neither
//! allocates nor panics: every array is `[f64; N]` with a const generic N, every caller
//! buffer is borrowed. SI units throughout (m, kg, s, N, Pa, m^3/s), volts for signals.
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod choice;
pub mod command;
pub mod compensation;
pub mod controller;
pub mod error;
pub mod hydraulics;
pub mod hysteresis;
pub mod integrate;
pub mod interlock;
pub mod math;
pub mod offline;
pub mod plant;
pub mod sensors;
pub mod sim;
pub mod state;
pub mod structure;

pub use choice::Choice;
pub use command::{
    Command, CommandSample, ExpectedResponse, GroundMotion, Record, STREAM_CAPACITY, Signal,
    SineForce, StreamedGround,
};
pub use compensation::{Lead, MassModel, Prediction};
pub use controller::{
    Controller, ControllerInput, ControllerOutput, ControllerParams, Correction, VelocitySource,
};
pub use error::{Error, Field, StateVar};
pub use hydraulics::{Actuator, FlowLaw, Valve, ValveDrive};
pub use hysteresis::StoryLaw;
pub use interlock::{Limit, Limits, Shutdown, Trip};
pub use plant::Plant;
pub use sensors::{DELAY_CAPACITY, SensorParams};
pub use sim::{
    Clock, Config, Dense, HeldPlant, Integrator, LinearMap, NoCommand, PropagatorStore, Readings,
    RungeKuttaOnly, Sample, SensorSet, Simulation, Timing,
};
pub use state::{DIVERGENCE_FACTOR, OutOfBounds, PlantState, StateBounds};
pub use structure::{Rayleigh, Story, Structure};

/// Standard gravity (m/s^2), for records given in g.
pub const G: f64 = 9.806_65;
