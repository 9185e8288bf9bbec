//! A simulation of any mass count on a record, stepped one controller period at a time
//! behind one object-safe trait.
//!
//! The core's `Simulation<N, ..>` is generic over a compile-time N, and an optimised build
//! compiles every generic function again in each crate that instantiates it. A caller that
//! steps the loop itself (the paced loop of eft-rt) therefore drives it through [`drive`]:
//! the simulation is compiled once, here, for every supported N, and the caller's code is
//! compiled once for all of them. One indirect call per period costs nanoseconds.

use eft_core::{Command, PropagatorStore, Sample, Simulation};

use crate::config::LabConfig;
use crate::dispatch::with_masses;
use crate::error::LabError;
use crate::setup::Setup;
use eft_io::record::Record;

/// Names of the per-actuator (per-mass) values of a sample, in the order
/// [`SampleLoop::step_row`] writes them.
pub const SAMPLE_FIELDS: [&str; 12] = [
    "force_cmd",
    "command_volts",
    "correction_volts",
    "feedback_volts",
    "drive_volts",
    "spool",
    "flow",
    "pressure",
    "force",
    "x",
    "v",
    "a",
];

/// Values in one row of `masses` masses: the time, then [`SAMPLE_FIELDS`] per actuator.
pub const fn row_len(masses: usize) -> usize {
    1 + SAMPLE_FIELDS.len() * masses
}

/// A simulation of some number of masses, one controller period per call.
pub trait SampleLoop {
    /// Masses N.
    fn masses(&self) -> usize;
    /// Step one period and write its sample into `row` ([`row_len`] values): `row[0]`
    /// the time, then field f of [`SAMPLE_FIELDS`] for actuator i at `1 + f N + i`.
    /// Returns whether an interlock has tripped. Allocates nothing.
    fn step_row(&mut self, row: &mut [f64]) -> Result<bool, LabError>;
}

impl<const N: usize, C: Command<N>, S: PropagatorStore<N>> SampleLoop for Simulation<N, C, S> {
    fn masses(&self) -> usize {
        N
    }

    fn step_row(&mut self, row: &mut [f64]) -> Result<bool, LabError> {
        let s: Sample<N> = self.step().map_err(LabError::core)?;
        write_row(&s, row);
        Ok(s.tripped)
    }
}

/// The per-actuator values of `s` in [`SAMPLE_FIELDS`] order.
pub fn sample_fields<const N: usize>(s: &Sample<N>) -> [&[f64; N]; SAMPLE_FIELDS.len()] {
    [
        &s.force_cmd,
        &s.command_volts,
        &s.correction_volts,
        &s.feedback_volts,
        &s.drive_volts,
        &s.spool,
        &s.flow,
        &s.pressure,
        &s.force,
        &s.x,
        &s.v,
        &s.a,
    ]
}

/// Write `s` into `row` in [`SampleLoop::step_row`]'s layout.
pub fn write_row<const N: usize>(s: &Sample<N>, row: &mut [f64]) {
    row[0] = s.time;
    for (chunk, values) in row[1..].chunks_exact_mut(N).zip(sample_fields(s)) {
        chunk.copy_from_slice(values);
    }
}

/// Build the simulation of `config` on `record` over exactly `periods` controller periods
/// (the record's last sample held past its end), with the controller's expected response,
/// and hand it to `body` on a thread with the stack a simulation needs.
pub fn drive(
    config: &LabConfig,
    record: &Record,
    periods: usize,
    body: &mut (dyn FnMut(&mut dyn SampleLoop) -> Result<(), LabError> + Send),
) -> Result<(), LabError> {
    with_masses!(config.masses(), store drive_n(config, record, periods, body))
}

fn drive_n<const N: usize, S: PropagatorStore<N>>(
    config: &LabConfig,
    record: &Record,
    periods: usize,
    body: &mut (dyn FnMut(&mut dyn SampleLoop) -> Result<(), LabError> + Send),
) -> Result<(), LabError> {
    let setup = Setup::<N>::with_periods(config, record, periods)?.with_expected()?;
    let mut sim = setup.simulation::<S>()?;
    body(&mut sim)
}
