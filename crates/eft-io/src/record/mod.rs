//! Ground-motion record readers and processing.
//!
//! # Formats
//!
//! | [`Format`] | file | time step | units |
//! |---|---|---|---|
//! | [`Format::PeerAt2`] | PEER NGA `.AT2`: 4 header lines (title; event, station, component; units line such as `ACCELERATION TIME SERIES IN UNITS OF G`; `NPTS=   5372, DT=   .0100 SEC,`, the same without the trailing comma, or the older `3930   0.00500   NPTS, DT`), then values in E-notation, where a `-`/`+` directly after a digit (fixed-width output gluing `.1234E-02-.5678E-03`) starts a new value | `DT` from line 4; `NPTS` checked exactly | from line 3 |
//! | [`Format::Csv`] | two columns, `time,acceleration`, with a header row | from the time column, which must be uniform | from the acceleration column's name (`accel_g`, `accel_m/s2`, `accel (cm/s/s)`, `gal`, ...) |
//! | [`Format::SingleColumn`] | one value per line; blank lines and lines starting with `#` ignored | [`ReadOptions::dt`], required | [`ReadOptions::units`], required |
//! | [`Format::Eqsig`] | first line `npts dt` (or a label line, then `npts dt`, as eqsig's `save_values_and_dt` writes), then whitespace-separated values | from the header; `npts` checked exactly | [`ReadOptions::units`], required |
//!
//! [`read`] picks the reader from the extension (`.AT2`/`.at2` → PEER, `.csv` → CSV),
//! else eqsig if the first line (or the second, after a label line) parses as
//! `integer float`, else single-column; [`ReadOptions::format`] overrides the choice.
//!
//! # Units
//!
//! Every [`Record`] holds acceleration in m/s² and time in s. Input units ([`Units`]) are
//! g (× [`G`] = 9.80665 m/s²), cm/s² (= gal, × 0.01; spelled `CM/S/S`, `CM/S^2`, `CM/S2`,
//! `CM/SEC/SEC`, `GAL`, ...) and m/s² (`M/S/S`, `M/S2`, `M/S^2`, ...). An explicit
//! [`ReadOptions::units`] overrides whatever the file says. Units the reader cannot
//! recognise are an error naming the line, never a guess.
//!
//! # Robustness
//!
//! A UTF-8 byte-order mark and CRLF line endings are accepted; invalid UTF-8 is read
//! lossily (and then fails as a non-number if it sits in the data). Readers never panic
//! and never reserve memory from a header count beyond what the file's size can hold.
//! Every failure is a [`RecordError`] variant that names the file, the 1-based line and,
//! for values, the 1-based column (the value's index on its line) and the token.
//!
//! # Processing
//!
//! [`Record::segment`], [`Record::scale`], [`Record::scale_to_pga`] and
//! [`Record::resample`] return a new record whose [`Provenance`] (npts, dt, PGA) is
//! brought up to date and whose [`Provenance::processing`] list gains one line.

mod at2;
mod csv;
mod eqsig;
mod error;
mod process;
mod single;
mod text;

use std::fmt;
use std::path::Path;
use std::str::FromStr;

pub use at2::parse_at2;
pub use csv::parse_csv;
pub use eqsig::parse_eqsig;
pub use error::RecordError;
pub use process::MAX_RESAMPLED_NPTS;
pub use single::parse_single_column;

/// Standard gravity in m/s², used to convert records given in g.
pub const G: f64 = 9.80665;

/// Relative tolerance within which a dt given in [`ReadOptions::dt`] must match a file's dt.
pub const DT_MATCH_TOLERANCE: f64 = 1e-6;

/// The file format a record was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// PEER NGA strong-motion `.AT2` file.
    PeerAt2,
    /// Two-column CSV, `time,acceleration`, with a header row.
    Csv,
    /// One value per line; dt and units given by the caller.
    SingleColumn,
    /// eqsig's text format: `npts dt` header, then the values.
    Eqsig,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::PeerAt2 => "PEER NGA AT2",
            Format::Csv => "CSV",
            Format::SingleColumn => "single-column",
            Format::Eqsig => "eqsig",
        })
    }
}

impl FromStr for Format {
    type Err = RecordError;

    /// Parses `at2`/`peer`, `csv`, `single`/`single-column`/`txt`, `eqsig` (any case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "at2" | "peer" | "peer-at2" | "peer_at2" | "peerat2" | "peer nga at2" => {
                Ok(Format::PeerAt2)
            }
            "csv" => Ok(Format::Csv),
            "single" | "single-column" | "single_column" | "singlecolumn" | "txt" => {
                Ok(Format::SingleColumn)
            }
            "eqsig" => Ok(Format::Eqsig),
            _ => Err(RecordError::UnknownFormat {
                text: s.to_string(),
            }),
        }
    }
}

/// Acceleration units a file can be in; everything is converted to m/s² on input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Units {
    /// Standard gravity, 1 g = 9.80665 m/s².
    G,
    /// Centimetres per second squared, the same as gal (1 gal = 0.01 m/s²).
    CmPerS2,
    /// Metres per second squared (SI).
    MPerS2,
}

impl Units {
    /// Factor that converts a value in these units to m/s².
    pub fn to_si(self) -> f64 {
        match self {
            Units::G => G,
            Units::CmPerS2 => 0.01,
            Units::MPerS2 => 1.0,
        }
    }

    /// Recognises a units spelling (`G`, `CM/S/S`, `CM/SEC^2`, `gal`, `m/s2`, ...), or `None`.
    pub fn parse(text: &str) -> Option<Units> {
        let mut s: String = text
            .trim()
            .trim_matches(|c: char| "()[]{}\"'.,;:".contains(c))
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect::<String>()
            .to_ascii_lowercase();
        s = s
            .replace("**", "")
            .replace('^', "")
            .replace('²', "2")
            .replace("sec", "s");
        match s.as_str() {
            "g" | "gs" | "g's" => Some(Units::G),
            "cm/s/s" | "cm/s2" | "cm/ss" | "cm/s.s" | "cms-2" | "gal" | "gals" => {
                Some(Units::CmPerS2)
            }
            "m/s/s" | "m/s2" | "m/ss" | "m/s.s" | "ms-2" => Some(Units::MPerS2),
            _ => None,
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Units::G => "g",
            Units::CmPerS2 => "cm/s^2",
            Units::MPerS2 => "m/s^2",
        })
    }
}

impl FromStr for Units {
    type Err = RecordError;

    /// Same spellings as [`Units::parse`]; an unknown one is [`RecordError::UnknownUnits`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Units::parse(s).ok_or_else(|| RecordError::UnknownUnits {
            path: String::new(),
            line: None,
            text: s.to_string(),
        })
    }
}

/// Options for [`read`] and the `parse_*` readers.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReadOptions {
    /// Force this format instead of choosing one from the extension and contents.
    pub format: Option<Format>,
    /// Time step in s: required for single-column files; for the other formats, if given,
    /// it must match the file's own dt to [`DT_MATCH_TOLERANCE`] (relative).
    pub dt: Option<f64>,
    /// Input units: required for single-column and eqsig files; overrides the file's own.
    pub units: Option<Units>,
}

impl ReadOptions {
    /// Returns these options with the format forced to `format`.
    pub fn with_format(mut self, format: Format) -> Self {
        self.format = Some(format);
        self
    }

    /// Returns these options with the time step set to `dt` seconds.
    pub fn with_dt(mut self, dt: f64) -> Self {
        self.dt = Some(dt);
        self
    }

    /// Returns these options with the input units set to `units`.
    pub fn with_units(mut self, units: Units) -> Self {
        self.units = Some(units);
        self
    }
}

/// Where a record came from and what was done to it; npts, dt and PGA describe the
/// record as it is now (after any processing).
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// Path of the file the record was read from, as given to the reader.
    pub path: String,
    /// Format of that file.
    pub format: Format,
    /// Event/station/component line (AT2 line 2, eqsig label line), if the file has one.
    pub description: Option<String>,
    /// Units the file's values were in (converted to m/s² on input).
    pub source_units: Units,
    /// Number of samples.
    pub npts: usize,
    /// Time step in s.
    pub dt: f64,
    /// Peak ground acceleration in m/s²: the absolute value of the sample with largest |a|.
    pub pga: f64,
    /// Sign of that sample: `1.0` or `-1.0`.
    pub pga_sign: f64,
    /// 0-based index of that sample (the first one, if several share the peak).
    pub pga_index: usize,
    /// Time of that sample in s (`pga_index * dt`).
    pub pga_time: f64,
    /// What was done to the record since it was read, one line per step.
    pub processing: Vec<String>,
}

impl Provenance {
    /// Where a record came from and what was done to it, with its npts, dt and PGA left
    /// for the record to fill in from its samples.
    pub fn origin(
        path: String,
        format: Format,
        description: Option<String>,
        source_units: Units,
        processing: Vec<String>,
    ) -> Provenance {
        Provenance {
            path,
            format,
            description,
            source_units,
            npts: 0,
            dt: 0.0,
            pga: 0.0,
            pga_sign: 1.0,
            pga_index: 0,
            pga_time: 0.0,
            processing,
        }
    }
}

/// A uniformly sampled ground-acceleration record in SI units.
///
/// Sample `k` is at `t = k * dt`; between samples the record is linear.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    dt: f64,
    accel: Vec<f64>,
    provenance: Provenance,
}

/// Facts a reader hands over to build a [`Record`].
pub(crate) struct Source<'a> {
    pub(crate) path: &'a str,
    pub(crate) format: Format,
    pub(crate) description: Option<String>,
    pub(crate) units: Units,
    pub(crate) processing: Vec<String>,
}

impl Record {
    /// Builds a record from already-checked parts (dt > 0 finite, accel non-empty, finite).
    pub(crate) fn from_parts(dt: f64, accel: Vec<f64>, source: Source<'_>) -> Record {
        let mut provenance = Provenance::origin(
            source.path.to_string(),
            source.format,
            source.description,
            source.units,
            source.processing,
        );
        refresh(&mut provenance, dt, &accel);
        Record {
            dt,
            accel,
            provenance,
        }
    }

    /// Builds a processed copy: new samples and dt, provenance refreshed, one step logged.
    pub(crate) fn derived(&self, dt: f64, accel: Vec<f64>, step: String) -> Record {
        let mut provenance = self.provenance.clone();
        provenance.processing.push(step);
        refresh(&mut provenance, dt, &accel);
        Record {
            dt,
            accel,
            provenance,
        }
    }

    /// Builds a record from samples already in memory (e.g. a numpy array from Python):
    /// `accel` in `units`, converted to m/s², sample `k` at `t = k * dt`. `label` stands
    /// for the file name in the provenance and in errors.
    ///
    /// Errors: [`RecordError::InvalidDt`] unless `dt` is positive and finite,
    /// [`RecordError::NoData`] for no samples, [`RecordError::NonFinite`] for a NaN or
    /// infinite sample (column 1, `line` the 1-based sample index).
    pub fn from_samples(
        dt: f64,
        accel: Vec<f64>,
        label: &str,
        units: Units,
    ) -> Result<Record, RecordError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RecordError::InvalidDt {
                path: label.to_string(),
                line: None,
                dt,
            });
        }
        if accel.is_empty() {
            return Err(RecordError::NoData {
                path: label.to_string(),
                line: 0,
            });
        }
        let factor = units.to_si();
        let mut accel = accel;
        for (k, a) in accel.iter_mut().enumerate() {
            *a *= factor;
            if !a.is_finite() {
                return Err(RecordError::NonFinite {
                    path: label.to_string(),
                    line: k + 1,
                    column: 1,
                    token: a.to_string(),
                });
            }
        }
        Ok(Record::from_parts(
            dt,
            accel,
            Source {
                path: label,
                format: Format::SingleColumn,
                description: None,
                units,
                processing: Vec::new(),
            },
        ))
    }

    /// A record again from the parts [`Record::into_parts`] gave (e.g. a Python pickle):
    /// `accel` already in m/s^2, checked as [`Record::from_samples`] checks it; npts, dt
    /// and the PGA are recomputed from the samples, not taken from `provenance`.
    pub fn restore(
        dt: f64,
        accel: Vec<f64>,
        provenance: Provenance,
    ) -> Result<Record, RecordError> {
        let label = provenance.path.clone();
        // Errors name the samples, not a line of the original file.
        let samples = format!("{label} (restored samples)");
        let checked = Record::from_samples(dt, accel, &samples, Units::MPerS2)?;
        Ok(Record::from_parts(
            dt,
            checked.accel,
            Source {
                path: &label,
                format: provenance.format,
                description: provenance.description,
                units: provenance.source_units,
                processing: provenance.processing,
            },
        ))
    }

    /// Time step in s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Acceleration samples in m/s², sample `k` at `t = k * dt`.
    pub fn accel(&self) -> &[f64] {
        &self.accel
    }

    /// Number of samples (never 0).
    pub fn npts(&self) -> usize {
        self.accel.len()
    }

    /// Duration in s from the first to the last sample, `(npts - 1) * dt`.
    pub fn duration(&self) -> f64 {
        self.accel.len().saturating_sub(1) as f64 * self.dt
    }

    /// Where the record came from and what was done to it.
    pub fn provenance(&self) -> &Provenance {
        &self.provenance
    }

    /// Consumes the record, returning the samples in m/s² and the provenance.
    pub fn into_parts(self) -> (Vec<f64>, Provenance) {
        (self.accel, self.provenance)
    }
}

/// Recomputes npts, dt and the PGA facts of `p` from the samples.
fn refresh(p: &mut Provenance, dt: f64, accel: &[f64]) {
    let (index, value) = peak(accel);
    p.npts = accel.len();
    p.dt = dt;
    p.pga = value.abs();
    p.pga_sign = if value < 0.0 { -1.0 } else { 1.0 };
    p.pga_index = index;
    p.pga_time = index as f64 * dt;
}

/// Index and value of the first sample with the largest absolute value (`(0, 0.0)` if empty).
pub(crate) fn peak(accel: &[f64]) -> (usize, f64) {
    let mut best = (0usize, 0.0f64);
    for (k, &a) in accel.iter().enumerate() {
        if a.abs() > best.1.abs() {
            best = (k, a);
        }
    }
    best
}

/// The format [`read`] would use for a file named `path` with contents `bytes`.
///
/// `.AT2`/`.at2` → [`Format::PeerAt2`], `.csv` (any case) → [`Format::Csv`]; otherwise
/// [`Format::Eqsig`] if the first line, or the second after a label line, is
/// `integer float`, else [`Format::SingleColumn`].
pub fn detect_format(path: &str, bytes: &[u8]) -> Format {
    let ext = Path::new(path)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("at2") => Format::PeerAt2,
        Some("csv") => Format::Csv,
        _ => {
            let text = text::decode(bytes);
            if eqsig::find_header(&text).is_some() {
                Format::Eqsig
            } else {
                Format::SingleColumn
            }
        }
    }
}

/// Reads a record from the file at `path` (format from [`ReadOptions::format`] or
/// [`detect_format`]).
///
/// I/O failures are [`RecordError::Io`], which keeps the [`std::io::ErrorKind`].
pub fn read(path: impl AsRef<Path>, options: &ReadOptions) -> Result<Record, RecordError> {
    let path = path.as_ref();
    let label = path.to_string_lossy();
    let bytes = crate::input::read_file(path).map_err(|source| RecordError::Io {
        path: label.to_string(),
        source,
    })?;
    parse(&bytes, &label, options)
}

/// Parses a record held in memory; `path` names it in errors and the provenance and, when
/// no format is forced, its extension takes part in [`detect_format`].
pub fn parse(bytes: &[u8], path: &str, options: &ReadOptions) -> Result<Record, RecordError> {
    let format = options.format.unwrap_or_else(|| detect_format(path, bytes));
    match format {
        Format::PeerAt2 => parse_at2(bytes, path, options),
        Format::Csv => parse_csv(bytes, path, options),
        Format::SingleColumn => parse_single_column(bytes, path, options),
        Format::Eqsig => parse_eqsig(bytes, path, options),
    }
}

/// Checks a dt read from a file against [`ReadOptions::dt`], if one was given.
pub(crate) fn check_given_dt(
    options: &ReadOptions,
    file_dt: f64,
    path: &str,
) -> Result<(), RecordError> {
    let Some(given) = options.dt else {
        return Ok(());
    };
    let agrees = (given - file_dt).abs() <= DT_MATCH_TOLERANCE * file_dt.abs();
    if agrees {
        Ok(())
    } else {
        Err(RecordError::DtConflict {
            path: path.to_string(),
            file_dt,
            given_dt: given,
        })
    }
}
