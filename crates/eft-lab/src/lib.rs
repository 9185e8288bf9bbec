//! `eft-lab`: the std layer of the effective force testing (EFT) simulation.
//!
//! The `no_std` engine (`eft-core`) knows nothing about files. This crate is the shared
//! std layer that the command-line front end and the Python bindings both call, so that
//! they read, check and prepare inputs in exactly the same way.
//!
//! It holds what both front ends need, one implementation each: the [`config`] (TOML,
//! presets, dotted keys), the one construction path from a configuration and a record to a
//! simulation ([`setup`]), runs and their [`metrics`], the valve [`envelope`], [`batch`]
//! sweeps and [`studies`], and MCAP output ([`mcap_out`], [`run_file`], [`stream`]) and input
//! ([`mcap_in`]). The record readers and atomic outputs live in `eft-io` (re-exported here
//! as [`record`] and [`output`]); the linear analysis, the figures and HTML reports, and the
//! paced real-time loop live in `eft-analysis`, `eft-report` and `eft-rt`, which the Python
//! bindings do not compile.
//!
//! ```no_run
//! use eft_lab::inputs::RecordRequest;
//!
//! let request = RecordRequest {
//!     path: "records/elcentro.csv".into(),
//!     to: Some(10.0),
//!     resample_dt: Some(1.0 / 1024.0),
//!     ..RecordRequest::default()
//! };
//! let rec = request.load()?;
//! println!("{} samples, PGA {:.3} m/s^2", rec.npts(), rec.provenance().pga);
//! # Ok::<(), eft_lab::error::LabError>(())
//! ```
#![deny(missing_docs)]

pub mod batch;
pub mod config;
mod dispatch;
pub mod envelope;
pub mod error;
pub mod inputs;
pub mod mcap_float;
pub mod mcap_in;
pub mod mcap_out;
pub mod metrics;
mod pages;
pub mod report;
pub mod run;
pub mod run_file;
pub mod sample_loop;
pub mod setup;
pub mod stack;
pub mod stream;
pub mod studies;

/// The record readers and atomic outputs, now in `eft-io`, re-exported so that code
/// written against `eft_lab::record::...` and `eft_lab::output::...` keeps compiling; the
/// workspace's own callers import from `eft_io`.
pub use eft_io::{output, record};

/// The core, for the paths in [`with_masses!`]' expansion.
#[doc(hidden)]
pub use eft_core as __core;
pub use record::{Format, Provenance, ReadOptions, Record, RecordError, Units};
