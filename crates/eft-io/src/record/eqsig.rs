//! eqsig text reader: `npts dt` header line, then the values.

use super::text::{
    capacity_hint, check_count, check_dt, decode, ensure_not_empty, last_line, numbered_lines,
    parse_count, parse_number, parse_si,
};
use super::{Format, ReadOptions, Record, RecordError, Source, check_given_dt};

/// What the header of an eqsig file must hold.
const HEADER_EXPECTED: &str =
    "`npts dt` (e.g. `1000 0.01`) on line 1, or on line 2 after a label line";

/// Where the `npts dt` header is: its 1-based line, the two tokens, and the label line
/// before it, if any.
pub(crate) struct Header<'a> {
    pub(crate) line: usize,
    pub(crate) npts: &'a str,
    pub(crate) dt: &'a str,
    pub(crate) label: Option<&'a str>,
}

/// `(npts, dt)` tokens if `line` is exactly `integer float`.
fn int_float(line: &str) -> Option<(&str, &str)> {
    let mut t = line.split_whitespace();
    match (t.next(), t.next(), t.next()) {
        (Some(a), Some(b), None) if parse_count(a).is_some() && parse_number(b).is_some() => {
            Some((a, b))
        }
        _ => None,
    }
}

/// Finds the eqsig header: line 1 if it is `integer float`, else line 2 with line 1 as a
/// label (the layout eqsig's `save_values_and_dt` writes).
pub(crate) fn find_header(text: &str) -> Option<Header<'_>> {
    let mut lines = text.lines();
    let first = lines.next()?;
    if let Some((npts, dt)) = int_float(first) {
        return Some(Header {
            line: 1,
            npts,
            dt,
            label: None,
        });
    }
    let second = lines.next()?;
    int_float(second).map(|(npts, dt)| Header {
        line: 2,
        npts,
        dt,
        label: Some(first),
    })
}

/// Reads an eqsig-format file held in memory (`path` names it in errors and provenance).
///
/// Line 1 is `npts dt` (or line 1 is a label and line 2 is `npts dt`); the values follow,
/// separated by any whitespace. Exactly `npts` values must follow. [`ReadOptions::units`]
/// is required (the format carries none).
pub fn parse_eqsig(bytes: &[u8], path: &str, options: &ReadOptions) -> Result<Record, RecordError> {
    let text = decode(bytes);
    ensure_not_empty(&text, path)?;
    let header = find_header(&text).ok_or_else(|| RecordError::BadHeader {
        path: path.to_string(),
        line: 1,
        expected: HEADER_EXPECTED,
        text: text.lines().next().unwrap_or("").trim().to_string(),
    })?;
    let npts = parse_count(header.npts).ok_or_else(|| RecordError::BadHeader {
        path: path.to_string(),
        line: header.line,
        expected: HEADER_EXPECTED,
        text: header.npts.to_string(),
    })?;
    let dt = parse_number(header.dt).unwrap_or(f64::NAN);
    let dt = check_dt(dt, path, Some(header.line))?;
    check_given_dt(options, dt, path)?;
    let units = options.units.ok_or_else(|| RecordError::MissingUnits {
        path: path.to_string(),
    })?;
    let factor = units.to_si();

    let mut accel = Vec::with_capacity(capacity_hint(npts, bytes.len()));
    let mut found = 0usize;
    let mut first_extra_line = None;
    for (n, line) in numbered_lines(&text).skip(header.line) {
        for (i, token) in line.split_whitespace().enumerate() {
            let v = parse_si(token, factor, path, n, i + 1)?;
            found += 1;
            if found <= npts {
                accel.push(v);
            } else if first_extra_line.is_none() {
                first_extra_line = Some(n);
            }
        }
    }
    let last = last_line(&text);
    check_count(path, npts, found, first_extra_line, last)?;
    let description = header
        .label
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty());
    Ok(Record::from_parts(
        dt,
        accel,
        Source {
            path,
            format: Format::Eqsig,
            description,
            units,
            processing: Vec::new(),
        },
    ))
}
