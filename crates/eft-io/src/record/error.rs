//! The one error type of the record readers and processing helpers.

use std::fmt;

/// Everything that can go wrong reading or processing a record.
///
/// `path` is the file as given to the reader, `line` is 1-based, `column` is the 1-based
/// index of the value on its line (after splitting glued AT2 values; in CSV, the field).
/// A `line` of `None` means the fact came from the caller (e.g. [`super::ReadOptions`]).
#[derive(Debug)]
#[non_exhaustive]
pub enum RecordError {
    /// The file could not be read; [`RecordError::io_kind`] gives the [`std::io::ErrorKind`].
    Io {
        /// File path.
        path: String,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The file is empty (nothing but whitespace and perhaps a byte-order mark).
    Empty {
        /// File path.
        path: String,
    },
    /// The file has a header but no data values.
    NoData {
        /// File path.
        path: String,
        /// Last line of the file.
        line: usize,
    },
    /// The file ends before a required header line.
    TruncatedHeader {
        /// File path.
        path: String,
        /// The missing header line's number.
        line: usize,
        /// What that line should hold.
        expected: &'static str,
    },
    /// A header line cannot be understood.
    BadHeader {
        /// File path.
        path: String,
        /// Line number.
        line: usize,
        /// What the line should hold.
        expected: &'static str,
        /// The line as found (trimmed).
        text: String,
    },
    /// A value token does not parse as a number.
    NotANumber {
        /// File path.
        path: String,
        /// Line number.
        line: usize,
        /// 1-based index of the value (or CSV field) on the line.
        column: usize,
        /// The offending token.
        token: String,
    },
    /// A value is NaN or infinite (or overflows when converted to m/s²).
    NonFinite {
        /// File path.
        path: String,
        /// Line number.
        line: usize,
        /// 1-based index of the value (or CSV field) on the line.
        column: usize,
        /// The offending token.
        token: String,
    },
    /// No time step: the header lacks DT, a CSV has a single row, or none was given.
    MissingDt {
        /// File path.
        path: String,
        /// Line where DT was expected, or `None` if the caller had to give it.
        line: Option<usize>,
    },
    /// The time step is zero, negative or not finite.
    InvalidDt {
        /// File path.
        path: String,
        /// Line it came from, or `None` if the caller gave it.
        line: Option<usize>,
        /// The value found.
        dt: f64,
    },
    /// A dt given by the caller disagrees with the file's own.
    DtConflict {
        /// File path.
        path: String,
        /// dt from the file, s.
        file_dt: f64,
        /// dt given in the options, s.
        given_dt: f64,
    },
    /// The units are not recognised.
    UnknownUnits {
        /// File path (empty when parsing a units string on its own).
        path: String,
        /// Line naming the units, or `None` for a string from the caller.
        line: Option<usize>,
        /// The text that was not recognised.
        text: String,
    },
    /// The format carries no units and none were given.
    MissingUnits {
        /// File path.
        path: String,
    },
    /// A format name (e.g. from a command line) is not recognised.
    UnknownFormat {
        /// The text that was not recognised.
        text: String,
    },
    /// Fewer values than the header's NPTS.
    TooFewValues {
        /// File path.
        path: String,
        /// Last line of the file.
        line: usize,
        /// NPTS from the header.
        npts: usize,
        /// Values found.
        found: usize,
    },
    /// More values than the header's NPTS.
    TooManyValues {
        /// File path.
        path: String,
        /// Line of the first value beyond NPTS.
        line: usize,
        /// NPTS from the header.
        npts: usize,
        /// Values found.
        found: usize,
    },
    /// A row has the wrong number of fields.
    WrongColumnCount {
        /// File path.
        path: String,
        /// Line number.
        line: usize,
        /// Fields expected.
        expected: usize,
        /// Fields found.
        found: usize,
    },
    /// A CSV time value is off the uniform grid `t0 + k * dt` by more than 1e-6 dt.
    NonUniformTime {
        /// File path.
        path: String,
        /// Line number.
        line: usize,
        /// Time expected on the grid, s.
        expected: f64,
        /// Time found, s.
        found: f64,
    },
    /// A processing helper was called with an argument it cannot use.
    InvalidArgument {
        /// The helper (`segment`, `scale`, `scale_to_pga`, `resample`).
        operation: &'static str,
        /// Why.
        reason: String,
    },
}

impl RecordError {
    /// The I/O error kind, for an [`RecordError::Io`] (e.g. to map `NotFound` to
    /// Python's `FileNotFoundError`).
    pub fn io_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            RecordError::Io { source, .. } => Some(source.kind()),
            _ => None,
        }
    }

    /// The 1-based line the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            RecordError::NoData { line, .. }
            | RecordError::TruncatedHeader { line, .. }
            | RecordError::BadHeader { line, .. }
            | RecordError::NotANumber { line, .. }
            | RecordError::NonFinite { line, .. }
            | RecordError::TooFewValues { line, .. }
            | RecordError::TooManyValues { line, .. }
            | RecordError::WrongColumnCount { line, .. }
            | RecordError::NonUniformTime { line, .. } => Some(*line),
            RecordError::MissingDt { line, .. }
            | RecordError::InvalidDt { line, .. }
            | RecordError::UnknownUnits { line, .. } => *line,
            _ => None,
        }
    }
}

/// Writes `path:line: ` (or the parts that exist) before a message.
fn at(f: &mut fmt::Formatter<'_>, path: &str, line: Option<usize>) -> fmt::Result {
    match (path.is_empty(), line) {
        (false, Some(l)) => write!(f, "{path}:{l}: "),
        (false, None) => write!(f, "{path}: "),
        (true, Some(l)) => write!(f, "line {l}: "),
        (true, None) => Ok(()),
    }
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Io { path, source } => {
                at(f, path, None)?;
                write!(f, "{source}")
            }
            RecordError::Empty { path } => {
                at(f, path, None)?;
                f.write_str("file is empty")
            }
            RecordError::NoData { path, line } => {
                at(f, path, Some(*line))?;
                f.write_str("no data values after the header")
            }
            RecordError::TruncatedHeader {
                path,
                line,
                expected,
            } => {
                at(f, path, Some(*line))?;
                write!(f, "file ends before the {expected}")
            }
            RecordError::BadHeader {
                path,
                line,
                expected,
                text,
            } => {
                at(f, path, Some(*line))?;
                write!(f, "expected {expected}, found {text:?}")
            }
            RecordError::NotANumber {
                path,
                line,
                column,
                token,
            } => {
                at(f, path, Some(*line))?;
                write!(f, "column {column}: {token:?} is not a number")
            }
            RecordError::NonFinite {
                path,
                line,
                column,
                token,
            } => {
                at(f, path, Some(*line))?;
                write!(
                    f,
                    "column {column}: {token:?} is not finite (NaN, infinity, or overflow in m/s^2)"
                )
            }
            RecordError::MissingDt { path, line } => {
                at(f, path, *line)?;
                match line {
                    Some(_) => f.write_str("no time step (DT) found"),
                    None => f.write_str("no time step: this format needs dt to be given"),
                }
            }
            RecordError::InvalidDt { path, line, dt } => {
                at(f, path, *line)?;
                write!(f, "time step {dt} s is not a positive finite number")
            }
            RecordError::DtConflict {
                path,
                file_dt,
                given_dt,
            } => {
                at(f, path, None)?;
                write!(
                    f,
                    "given dt {given_dt} s differs from the file's dt {file_dt} s"
                )
            }
            RecordError::UnknownUnits { path, line, text } => {
                at(f, path, *line)?;
                write!(
                    f,
                    "unknown units in {text:?} (expected g, cm/s/s, gal or m/s/s)"
                )
            }
            RecordError::MissingUnits { path } => {
                at(f, path, None)?;
                f.write_str("this format carries no units: give them (g, cm/s/s, gal or m/s/s)")
            }
            RecordError::UnknownFormat { text } => write!(
                f,
                "unknown record format {text:?} (expected at2, csv, single-column or eqsig)"
            ),
            RecordError::TooFewValues {
                path,
                line,
                npts,
                found,
            } => {
                at(f, path, Some(*line))?;
                write!(
                    f,
                    "header says NPTS = {npts} but the file has only {found} values"
                )
            }
            RecordError::TooManyValues {
                path,
                line,
                npts,
                found,
            } => {
                at(f, path, Some(*line))?;
                write!(
                    f,
                    "header says NPTS = {npts} but the file has {found} values (the first extra one is on this line)"
                )
            }
            RecordError::WrongColumnCount {
                path,
                line,
                expected,
                found,
            } => {
                at(f, path, Some(*line))?;
                write!(f, "expected {expected} column(s), found {found}")
            }
            RecordError::NonUniformTime {
                path,
                line,
                expected,
                found,
            } => {
                at(f, path, Some(*line))?;
                write!(
                    f,
                    "time {found} s is not on the uniform grid (expected {expected} s)"
                )
            }
            RecordError::InvalidArgument { operation, reason } => {
                write!(f, "{operation}: {reason}")
            }
        }
    }
}

impl std::error::Error for RecordError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RecordError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
