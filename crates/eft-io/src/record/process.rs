//! Processing helpers on [`Record`]: segment, scale, scale to a PGA, resample.

use super::{Record, RecordError};

/// Bounds and sample times closer than this many samples count as equal (guards against
/// `k * dt` rounding, e.g. `102 * 0.02` versus `2.04`).
const SNAP: f64 = 1e-9;

/// Most samples [`Record::resample`] will produce (2^28, 2 GiB of `f64`).
pub const MAX_RESAMPLED_NPTS: usize = 1 << 28;

/// A number as `{:.decimals$}` if that is exact, else in full (shortest round-trip form).
fn num(x: f64, decimals: usize) -> String {
    let short = format!("{x:.decimals$}");
    if short.parse::<f64>() == Ok(x) {
        short
    } else {
        format!("{x}")
    }
}

/// An [`RecordError::InvalidArgument`] for `operation`.
fn invalid(operation: &'static str, reason: String) -> RecordError {
    RecordError::InvalidArgument { operation, reason }
}

impl Record {
    /// The samples with `from_s <= t <= to_s` (to within 1e-9 dt), times re-based to 0.
    ///
    /// Errors if a bound is not finite, if `from_s >= to_s`, or if no sample lies between.
    pub fn segment(&self, from_s: f64, to_s: f64) -> Result<Record, RecordError> {
        if !(from_s.is_finite() && to_s.is_finite()) {
            return Err(invalid(
                "segment",
                format!("bounds {from_s} s and {to_s} s must be finite"),
            ));
        }
        if from_s >= to_s {
            return Err(invalid(
                "segment",
                format!("start {from_s} s is not before end {to_s} s"),
            ));
        }
        let dt = self.dt;
        let last = self.accel.len().saturating_sub(1);
        let first_k = (from_s / dt - SNAP).ceil().max(0.0);
        let last_k = (to_s / dt + SNAP).floor();
        if last_k < 0.0 || first_k > last as f64 || first_k > last_k {
            return Err(invalid(
                "segment",
                format!(
                    "{from_s} s to {to_s} s holds no sample of a record of {} s",
                    self.duration()
                ),
            ));
        }
        // Both are whole numbers in 0..=last here, so the casts are exact.
        let first_k = first_k as usize;
        let last_k = (last_k as usize).min(last);
        let accel = self
            .accel
            .get(first_k..=last_k)
            .map(<[f64]>::to_vec)
            .unwrap_or_default();
        if accel.is_empty() {
            return Err(invalid("segment", "no samples selected".to_string()));
        }
        // The segment as taken: `--to 1000` on a 31 s record ends at the record's end.
        // (Within a sample of the end asked for, the end asked for is shown.)
        let taken_to = (first_k + accel.len() - 1) as f64 * dt;
        let shown_to = if to_s - taken_to < dt { to_s } else { taken_to };
        let step = format!("segment {}-{} s", num(from_s, 3), num(shown_to, 3));
        Ok(self.derived(dt, accel, step))
    }

    /// Every sample multiplied by `factor`; errors if `factor` or a result is not finite.
    pub fn scale(&self, factor: f64) -> Result<Record, RecordError> {
        let accel = self.scaled(factor, "scale")?;
        Ok(self.derived(self.dt, accel, format!("scale x{}", num(factor, 3))))
    }

    /// Scaled so that the PGA is exactly `target_m_s2` (m/s²); the sign is kept.
    ///
    /// The factor is `target / pga`; the peak sample is then set to exactly `±target` and no
    /// sample is left above it (a correction of at most an ulp or two from rounding).
    /// Errors if `target_m_s2` is not positive and finite or the record is all zeros.
    pub fn scale_to_pga(&self, target_m_s2: f64) -> Result<Record, RecordError> {
        if !(target_m_s2.is_finite() && target_m_s2 > 0.0) {
            return Err(invalid(
                "scale_to_pga",
                format!("target PGA {target_m_s2} m/s^2 must be positive and finite"),
            ));
        }
        let pga = self.provenance.pga;
        if pga <= 0.0 {
            return Err(invalid(
                "scale_to_pga",
                "the record is all zeros, so no factor reaches a PGA".to_string(),
            ));
        }
        let factor = target_m_s2 / pga;
        let mut accel = self.scaled(factor, "scale_to_pga")?;
        for a in &mut accel {
            if a.abs() > target_m_s2 {
                *a = target_m_s2.copysign(*a);
            }
        }
        if let Some(a) = accel.get_mut(self.provenance.pga_index) {
            *a = target_m_s2 * self.provenance.pga_sign;
        }
        let step = format!(
            "scale to PGA {} m/s^2 (x{})",
            num(target_m_s2, 3),
            num(factor, 3)
        );
        Ok(self.derived(self.dt, accel, step))
    }

    /// The record sampled every `new_dt` s by linear interpolation between its samples
    /// (sample `k` at `k * dt`), over the same span: from 0 to the last new sample time not
    /// beyond `(npts - 1) * dt`. New sample times within 1e-9 dt of an old one take that
    /// sample's value exactly.
    ///
    /// Errors if `new_dt` is not positive and finite or would give more than
    /// [`MAX_RESAMPLED_NPTS`] samples.
    pub fn resample(&self, new_dt: f64) -> Result<Record, RecordError> {
        if !(new_dt.is_finite() && new_dt > 0.0) {
            return Err(invalid(
                "resample",
                format!("new dt {new_dt} s must be positive and finite"),
            ));
        }
        let dt = self.dt;
        let span = self.duration();
        let count = (span / new_dt + SNAP).floor() + 1.0;
        if count > MAX_RESAMPLED_NPTS as f64 {
            return Err(invalid(
                "resample",
                format!(
                    "dt {new_dt} s over {span} s would give {count} samples (at most {MAX_RESAMPLED_NPTS})"
                ),
            ));
        }
        let count = count as usize;
        let a = &self.accel;
        let last = a.len().saturating_sub(1);
        let at = |k: usize| a.get(k.min(last)).copied().unwrap_or(0.0);
        let accel: Vec<f64> = (0..count)
            .map(|j| {
                let pos = j as f64 * new_dt / dt;
                let nearest = pos.round();
                if (pos - nearest).abs() <= SNAP {
                    return at(nearest as usize);
                }
                let k = (pos.floor() as usize).min(last.saturating_sub(1));
                let frac = (pos - k as f64).min(1.0);
                let (lo, hi) = (at(k), at(k + 1));
                lo + frac * (hi - lo)
            })
            .collect();
        Ok(self.derived(new_dt, accel, format!("resample dt {} s", num(new_dt, 6))))
    }

    /// The samples times `factor`, checked finite (errors name `operation`).
    fn scaled(&self, factor: f64, operation: &'static str) -> Result<Vec<f64>, RecordError> {
        if !factor.is_finite() {
            return Err(invalid(
                operation,
                format!("factor {factor} must be finite"),
            ));
        }
        let accel: Vec<f64> = self.accel.iter().map(|a| a * factor).collect();
        if accel.iter().all(|a| a.is_finite()) {
            Ok(accel)
        } else {
            Err(invalid(
                operation,
                format!("factor {factor} overflows the record"),
            ))
        }
    }
}
