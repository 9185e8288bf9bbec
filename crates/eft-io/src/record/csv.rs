//! Two-column CSV reader (`time,acceleration` with a header row).

use super::text::{
    check_dt, decode, ensure_not_empty, last_line, numbered_lines, parse_number, parse_si,
    parse_value,
};
use super::{Format, ReadOptions, Record, RecordError, Source, Units, check_given_dt};

/// Relative tolerance (of dt) within which every time must lie on the grid `t0 + k * dt`.
pub(crate) const TIME_TOLERANCE: f64 = 1e-6;

/// Reads a two-column CSV held in memory (`path` names it in errors and provenance).
///
/// The first line that is neither blank nor a `#` comment is the header `time,accel_<units>`;
/// the units come from the acceleration column's name (`accel_g`, `accel_m/s2`,
/// `accel (cm/s/s)`, `gal`, ...) unless [`ReadOptions::units`] overrides them. A header-less
/// file (first row numeric) needs [`ReadOptions::units`]. Blank and `#` lines are skipped.
/// dt is `t1 - t0`; every time must lie within 1e-6 dt of `t0 + k * dt`, plus k times the
/// rounding of the times (for clocks far from zero). A time column that
/// does not start at 0 is re-based to 0 (noted in [`super::Provenance::processing`]).
pub fn parse_csv(bytes: &[u8], path: &str, options: &ReadOptions) -> Result<Record, RecordError> {
    let text = decode(bytes);
    ensure_not_empty(&text, path)?;
    let mut rows = numbered_lines(&text).filter(|(_, l)| {
        let t = l.trim();
        !t.is_empty() && !t.starts_with('#')
    });
    let Some((header_line, header)) = rows.next() else {
        return Err(RecordError::NoData {
            path: path.to_string(),
            line: last_line(&text),
        });
    };
    let (time_name, accel_name) = fields(header, path, header_line)?;
    let headerless = parse_number(time_name).is_some() && parse_number(accel_name).is_some();
    let units = match (options.units, headerless) {
        (Some(u), _) => u,
        (None, true) => {
            return Err(RecordError::MissingUnits {
                path: path.to_string(),
            });
        }
        (None, false) => {
            units_from_column_name(accel_name).ok_or_else(|| RecordError::UnknownUnits {
                path: path.to_string(),
                line: Some(header_line),
                text: accel_name.to_string(),
            })?
        }
    };
    let factor = units.to_si();

    let mut accel = Vec::new();
    let mut t0 = 0.0;
    let mut dt = None;
    let mut last_row_line = header_line;
    let data_rows = headerless
        .then_some((header_line, header))
        .into_iter()
        .chain(rows);
    for (k, (n, line)) in data_rows.enumerate() {
        last_row_line = n;
        let (t_tok, a_tok) = fields(line, path, n)?;
        let t = parse_value(t_tok, path, n, 1)?;
        let a = parse_si(a_tok, factor, path, n, 2)?;
        match (k, dt) {
            (0, _) => t0 = t,
            (_, None) => dt = Some(check_dt(t - t0, path, Some(n))?),
            (_, Some(step)) => {
                let expected = t0 + k as f64 * step;
                // Plus the rounding of the times themselves: at 1e9 s a time carries 1e-7 s,
                // so dt = t1 - t0 is off by up to two such roundings and the grid
                // t0 + k dt drifts by k of them (negligible for times near zero).
                let rounding = 2.0 * f64::EPSILON * t0.abs().max(t.abs());
                let tolerance = TIME_TOLERANCE * step + (k as f64 + 1.0) * rounding;
                if (t - expected).abs() > tolerance {
                    return Err(RecordError::NonUniformTime {
                        path: path.to_string(),
                        line: n,
                        expected,
                        found: t,
                    });
                }
            }
        }
        accel.push(a);
    }
    if accel.is_empty() {
        return Err(RecordError::NoData {
            path: path.to_string(),
            line: last_line(&text),
        });
    }
    let dt = dt.ok_or_else(|| RecordError::MissingDt {
        path: path.to_string(),
        line: Some(last_row_line),
    })?;
    check_given_dt(options, dt, path)?;
    let mut processing = Vec::new();
    if t0 != 0.0 {
        processing.push(format!("time column starts at {t0} s; re-based to 0"));
    }
    Ok(Record::from_parts(
        dt,
        accel,
        Source {
            path,
            format: Format::Csv,
            description: None,
            units,
            processing,
        },
    ))
}

/// The two comma-separated fields of a row, trimmed and unquoted.
fn fields<'a>(line: &'a str, path: &str, n: usize) -> Result<(&'a str, &'a str), RecordError> {
    let mut parts = line.split(',').map(|s| s.trim().trim_matches('"').trim());
    match (parts.next(), parts.next(), parts.next()) {
        (Some(a), Some(b), None) => Ok((a, b)),
        _ => Err(RecordError::WrongColumnCount {
            path: path.to_string(),
            line: n,
            expected: 2,
            found: line.split(',').count(),
        }),
    }
}

/// Units named by an acceleration column header: the text in brackets, the whole name, or
/// the part after its first/last `_` or last space (`_` also read as `/`: `accel_cm_s2`).
pub(crate) fn units_from_column_name(name: &str) -> Option<Units> {
    let name = name.trim();
    let mut candidates: Vec<&str> = Vec::new();
    for (open, close) in [('(', ')'), ('[', ']'), ('{', '}')] {
        if let Some(start) = name.find(open) {
            let inner = name.get(start + 1..).unwrap_or("");
            let inner = inner.split(close).next().unwrap_or("");
            candidates.push(inner);
        }
    }
    candidates.push(name);
    if let Some((_, after)) = name.split_once('_') {
        candidates.push(after);
    }
    if let Some((_, after)) = name.rsplit_once('_') {
        candidates.push(after);
    }
    if let Some((_, after)) = name.rsplit_once(char::is_whitespace) {
        candidates.push(after);
    }
    candidates.iter().find_map(|c| {
        Units::parse(c).or_else(|| {
            c.contains('_')
                .then(|| c.replace('_', "/"))
                .and_then(|s| Units::parse(&s))
        })
    })
}
