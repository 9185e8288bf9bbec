//! PEER NGA `.AT2` reader.

use super::text::{
    capacity_hint, check_count, check_dt, decode, ensure_not_empty, numbered_lines, parse_count,
    parse_number, parse_si, split_glued,
};
use super::{Format, ReadOptions, Record, RecordError, Source, Units, check_given_dt};

/// What line 4 of an AT2 file must hold.
const NPTS_DT_EXPECTED: &str = "`NPTS=  n, DT=  dt SEC` or `n  dt  NPTS, DT` on the NPTS/DT line";

/// Reads a PEER NGA `.AT2` file held in memory (`path` names it in errors and provenance).
///
/// Line 1 is the title, line 2 the event/station/component (kept as the description),
/// line 3 names the units (`... IN UNITS OF G`, `CM/S/S`, `GAL`, `M/S/S`, ...), line 4
/// gives NPTS and DT in any of the known layouts; the values follow, any number per line,
/// glued negatives split. Exactly NPTS values must follow.
pub fn parse_at2(bytes: &[u8], path: &str, options: &ReadOptions) -> Result<Record, RecordError> {
    let text = decode(bytes);
    ensure_not_empty(&text, path)?;
    let mut lines = numbered_lines(&text);
    let mut header = |line: usize, expected: &'static str| {
        lines
            .next()
            .map(|(_, l)| l)
            .ok_or_else(|| RecordError::TruncatedHeader {
                path: path.to_string(),
                line,
                expected,
            })
    };
    let _title = header(1, "title line (line 1)")?;
    let description = header(2, "event/station/component line (line 2)")?;
    let units_line = header(3, "units line (line 3)")?;
    let npts_line = header(4, "NPTS/DT line (line 4)")?;

    let units = match options.units {
        Some(u) => u,
        None => units_from_line(units_line).ok_or_else(|| RecordError::UnknownUnits {
            path: path.to_string(),
            line: Some(3),
            text: units_line.trim().to_string(),
        })?,
    };
    let (npts, dt) = npts_dt(npts_line, path, 4)?;
    check_given_dt(options, dt, path)?;

    let factor = units.to_si();
    let mut accel = Vec::with_capacity(capacity_hint(npts, bytes.len()));
    let mut found = 0usize;
    let mut first_extra_line = None;
    let mut last = 4;
    for (n, line) in lines {
        last = n;
        for (i, token) in line.split_whitespace().flat_map(split_glued).enumerate() {
            let v = parse_si(token, factor, path, n, i + 1)?;
            found += 1;
            if found <= npts {
                accel.push(v);
            } else if first_extra_line.is_none() {
                first_extra_line = Some(n);
            }
        }
    }
    check_count(path, npts, found, first_extra_line, last)?;
    let description = Some(description.trim().to_string()).filter(|d| !d.is_empty());
    Ok(Record::from_parts(
        dt,
        accel,
        Source {
            path,
            format: Format::PeerAt2,
            description,
            units,
            processing: Vec::new(),
        },
    ))
}

/// Units named on an AT2 units line: the word after `UNITS OF` if present, else the first
/// word of the line that is a units spelling.
fn units_from_line(line: &str) -> Option<Units> {
    let upper = line.to_ascii_uppercase();
    if let Some(pos) = upper.find("UNITS OF") {
        let rest = upper.get(pos + "UNITS OF".len()..).unwrap_or("");
        return rest.split_whitespace().next().and_then(Units::parse);
    }
    if let Some(pos) = upper.find("UNITS:") {
        let rest = upper.get(pos + "UNITS:".len()..).unwrap_or("");
        return rest.split_whitespace().next().and_then(Units::parse);
    }
    upper.split_whitespace().find_map(Units::parse)
}

/// NPTS and DT from the NPTS/DT line, keyed (`NPTS= 5372, DT= .0100 SEC`, in either order,
/// with or without trailing comma) or positional (`3930   0.00500   NPTS, DT`).
fn npts_dt(line: &str, path: &str, n: usize) -> Result<(usize, f64), RecordError> {
    let bad = || RecordError::BadHeader {
        path: path.to_string(),
        line: n,
        expected: NPTS_DT_EXPECTED,
        text: line.trim().to_string(),
    };
    let upper = line.to_ascii_uppercase();
    let (npts_token, dt_token) = match keyed_value(&upper, "NPTS") {
        Some(npts) => (npts, keyed_value(&upper, "DT")),
        None => {
            let words: Vec<&str> = upper
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|w| !w.is_empty())
                .collect();
            let numbers: Vec<&str> = words
                .iter()
                .copied()
                .filter(|w| parse_number(w).is_some())
                .collect();
            let npts_at = words.iter().position(|w| *w == "NPTS");
            let dt_at = words.iter().position(|w| *w == "DT");
            let swapped = matches!((npts_at, dt_at), (Some(a), Some(b)) if b < a);
            let first = numbers.first().copied().ok_or_else(bad)?;
            let second = numbers.get(1).copied();
            match (swapped, second) {
                (true, Some(s)) => (s, Some(first)),
                _ => (first, second),
            }
        }
    };
    let npts = parse_count(npts_token).ok_or_else(bad)?;
    let dt_token = dt_token.ok_or_else(|| RecordError::MissingDt {
        path: path.to_string(),
        line: Some(n),
    })?;
    let dt = parse_number(dt_token).ok_or_else(bad)?;
    let dt = check_dt(dt, path, Some(n))?;
    Ok((npts, dt))
}

/// The token after `KEY=` (or `KEY =`, `KEY:`) in an upper-cased line, where `KEY` is a
/// whole word; the token ends at whitespace or a comma.
fn keyed_value<'a>(upper: &'a str, key: &str) -> Option<&'a str> {
    let mut from = 0;
    while let Some(off) = upper.get(from..).and_then(|s| s.find(key)) {
        let start = from + off;
        let end = start + key.len();
        from = end;
        let word_start = upper
            .get(..start)
            .and_then(|s| s.chars().next_back())
            .is_none_or(|c| !c.is_ascii_alphanumeric());
        if !word_start {
            continue;
        }
        let after = upper.get(end..).unwrap_or("").trim_start();
        let Some(after) = after.strip_prefix('=').or_else(|| after.strip_prefix(':')) else {
            continue;
        };
        let value = after
            .trim_start()
            .split(|c: char| c.is_whitespace() || c == ',')
            .next()
            .unwrap_or("");
        return Some(value).filter(|v| !v.is_empty());
    }
    None
}
