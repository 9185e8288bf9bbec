//! `eft-lab`: the std layer of the effective force testing (EFT) simulation.
//!
//! The `no_std` engine (`eft-core`) knows nothing about files. This crate is the shared
//! std layer that the command-line front end and the Python bindings both call, so that
//! they read, check and prepare inputs in exactly the same way.
//!
//! For now it holds the ground-motion [`record`] readers: PEER NGA `.AT2`, two-column
//! CSV, single-column text and eqsig's text format, all converted to SI (m/s²) on input,
//! with a [`record::Provenance`] describing where every record came from and what was
//! done to it, and one error type, [`record::RecordError`], whose variants carry the file,
//! line, column and offending token.
//!
//! ```no_run
//! use eft_lab::record::{read, ReadOptions};
//!
//! let rec = read("records/elcentro.csv", &ReadOptions::default())?;
//! let short = rec.segment(0.0, 10.0)?.resample(1.0 / 1024.0)?;
//! println!("{} samples, PGA {:.3} m/s^2", short.npts(), short.provenance().pga);
//! # Ok::<(), eft_lab::record::RecordError>(())
//! ```
#![deny(missing_docs)]

pub mod analysis;
pub mod batch;
pub mod config;
mod dispatch;
pub mod envelope;
pub mod error;
pub mod figures;
pub mod inputs;
pub mod mcap_in;
pub mod mcap_out;
pub mod metrics;
pub mod output;
pub mod realtime;
pub mod record;
pub mod report;
pub mod report_html;
pub mod run;
pub mod setup;
pub mod spectra;
pub mod stack;
pub mod stream;
pub mod studies;

pub use record::{Format, Provenance, ReadOptions, Record, RecordError, Units};
