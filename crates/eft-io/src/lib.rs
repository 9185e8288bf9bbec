//! `eft-io`: the file I/O of the effective force testing (EFT) simulation.
//!
//! What eft reads and writes on disk, apart from MCAP (still in `eft-lab`): the
//! ground-motion [`record`] readers (PEER NGA `.AT2`, CSV, single-column text, eqsig; SI on
//! input, with [`record::Provenance`]) and their processing, the reading of any [`input`]
//! file (FIFOs and devices without hanging or unbounded memory), and [`output`] files
//! written atomically (a temporary file renamed onto the target, all of a command's outputs
//! committed together). It knows nothing about configurations or simulations; `eft-lab`
//! builds on it and re-exports [`record`] and [`output`].
//!
//! ```no_run
//! use eft_io::record::{read, ReadOptions};
//!
//! let rec = read("records/elcentro.csv", &ReadOptions::default())?;
//! let short = rec.segment(0.0, 10.0)?.resample(1.0 / 1024.0)?;
//! println!("{} samples, PGA {:.3} m/s^2", short.npts(), short.provenance().pga);
//! # Ok::<(), eft_io::record::RecordError>(())
//! ```
#![deny(missing_docs)]

pub mod input;
pub mod output;
pub mod record;

pub use output::OutputError;
pub use record::{Format, Provenance, ReadOptions, Record, RecordError, Units};
