//! Single-column text reader (one value per line, dt and units from the caller).

use super::text::{check_dt, decode, ensure_not_empty, last_line, numbered_lines, parse_si};
use super::{Format, ReadOptions, Record, RecordError, Source};

/// Reads a single-column file held in memory (`path` names it in errors and provenance).
///
/// One value per line; blank lines and lines starting with `#` are ignored.
/// [`ReadOptions::dt`] and [`ReadOptions::units`] are required.
pub fn parse_single_column(
    bytes: &[u8],
    path: &str,
    options: &ReadOptions,
) -> Result<Record, RecordError> {
    let text = decode(bytes);
    ensure_not_empty(&text, path)?;
    let dt = options.dt.ok_or_else(|| RecordError::MissingDt {
        path: path.to_string(),
        line: None,
    })?;
    let dt = check_dt(dt, path, None)?;
    let units = options.units.ok_or_else(|| RecordError::MissingUnits {
        path: path.to_string(),
    })?;
    let factor = units.to_si();
    let mut accel = Vec::new();
    for (n, line) in numbered_lines(&text) {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let mut tokens = t.split_whitespace();
        match (tokens.next(), tokens.next()) {
            (Some(token), None) => accel.push(parse_si(token, factor, path, n, 1)?),
            _ => {
                return Err(RecordError::WrongColumnCount {
                    path: path.to_string(),
                    line: n,
                    expected: 1,
                    found: t.split_whitespace().count(),
                });
            }
        }
    }
    if accel.is_empty() {
        return Err(RecordError::NoData {
            path: path.to_string(),
            line: last_line(&text),
        });
    }
    Ok(Record::from_parts(
        dt,
        accel,
        Source {
            path,
            format: Format::SingleColumn,
            description: None,
            units,
            processing: Vec::new(),
        },
    ))
}
