//! Text helpers shared by the readers: decoding, line numbering, tokens and numbers.

use std::borrow::Cow;

use super::RecordError;

/// Decodes bytes as UTF-8 (lossily) and drops a leading byte-order mark.
pub(crate) fn decode(bytes: &[u8]) -> Cow<'_, str> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    String::from_utf8_lossy(bytes)
}

/// The lines of `text` with their 1-based numbers (`\n` or `\r\n` endings).
pub(crate) fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().map(|(i, l)| (i + 1, l))
}

/// Number of the last line of `text` (0 if it has none).
pub(crate) fn last_line(text: &str) -> usize {
    text.lines().count()
}

/// Fails with [`RecordError::Empty`] if `text` holds nothing but whitespace.
pub(crate) fn ensure_not_empty(text: &str, path: &str) -> Result<(), RecordError> {
    if text.trim().is_empty() {
        Err(RecordError::Empty {
            path: path.to_string(),
        })
    } else {
        Ok(())
    }
}

/// How many samples to reserve: never more than the file could hold (every value takes at
/// least two bytes, a digit and a separator), whatever a header claims.
pub(crate) fn capacity_hint(npts: usize, file_len: usize) -> usize {
    npts.min(file_len / 2 + 16)
}

/// Splits a whitespace-separated token where fixed-width Fortran output glued two numbers
/// together: a `-` or `+` right after a digit or `.` (not after an exponent letter
/// `E`/`e`/`D`/`d`) starts a new number, so `.1234E-02-.5678E-03` is two values.
pub(crate) fn split_glued(token: &str) -> impl Iterator<Item = &str> {
    let mut rest = token;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let mut prev: Option<char> = None;
        let mut cut = rest.len();
        for (i, c) in rest.char_indices() {
            if (c == '-' || c == '+') && prev.is_some_and(|p| p.is_ascii_digit() || p == '.') {
                cut = i;
                break;
            }
            prev = Some(c);
        }
        let (head, tail) = rest.split_at_checked(cut).unwrap_or((rest, ""));
        rest = tail;
        Some(head)
    })
}

/// Parses one value token; accepts Fortran `D` exponents. `column` is 1-based.
pub(crate) fn parse_value(
    token: &str,
    path: &str,
    line: usize,
    column: usize,
) -> Result<f64, RecordError> {
    match parse_number(token) {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(RecordError::NonFinite {
            path: path.to_string(),
            line,
            column,
            token: token.to_string(),
        }),
        None => Err(RecordError::NotANumber {
            path: path.to_string(),
            line,
            column,
            token: token.to_string(),
        }),
    }
}

/// Parses a value converted to m/s² by `factor`; an overflow to infinity is
/// [`RecordError::NonFinite`].
pub(crate) fn parse_si(
    token: &str,
    factor: f64,
    path: &str,
    line: usize,
    column: usize,
) -> Result<f64, RecordError> {
    let si = parse_value(token, path, line, column)? * factor;
    if si.is_finite() {
        Ok(si)
    } else {
        Err(RecordError::NonFinite {
            path: path.to_string(),
            line,
            column,
            token: token.to_string(),
        })
    }
}

/// A float in Rust syntax or with a Fortran `D`/`d` exponent; `None` if it is not one.
pub(crate) fn parse_number(token: &str) -> Option<f64> {
    let t = token.trim();
    if let Ok(v) = t.parse::<f64>() {
        return Some(v);
    }
    if t.contains(['d', 'D']) && !t.contains(['e', 'E']) {
        let swapped: String = t
            .chars()
            .map(|c| if c == 'd' || c == 'D' { 'E' } else { c })
            .collect();
        return swapped.parse::<f64>().ok();
    }
    None
}

/// A non-negative integer count (`5372`, also `+5372`); `None` otherwise.
pub(crate) fn parse_count(token: &str) -> Option<usize> {
    let t = token.trim();
    let t = t.strip_prefix('+').unwrap_or(t);
    if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    t.parse::<usize>().ok()
}

/// Checks a time step: positive and finite, else [`RecordError::InvalidDt`].
pub(crate) fn check_dt(dt: f64, path: &str, line: Option<usize>) -> Result<f64, RecordError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(dt)
    } else {
        Err(RecordError::InvalidDt {
            path: path.to_string(),
            line,
            dt,
        })
    }
}

/// Check that a header's NPTS matched the values read: some data, none beyond NPTS (the
/// first extra value's line), none missing (reported at the last line).
pub(crate) fn check_count(
    path: &str,
    npts: usize,
    found: usize,
    first_extra_line: Option<usize>,
    last: usize,
) -> Result<(), RecordError> {
    if found == 0 {
        return Err(RecordError::NoData {
            path: path.to_string(),
            line: last,
        });
    }
    if let Some(line) = first_extra_line {
        return Err(RecordError::TooManyValues {
            path: path.to_string(),
            line,
            npts,
            found,
        });
    }
    if found < npts {
        return Err(RecordError::TooFewValues {
            path: path.to_string(),
            line: last,
            npts,
            found,
        });
    }
    Ok(())
}
