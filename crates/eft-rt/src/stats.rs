//! Percentiles of per-period timings.

use serde::Serialize;

/// The nearest-rank percentile `p` (0 < p <= 100) of `sorted` (ascending): the smallest
/// value with at least p % of the samples at or below it. None for an empty slice.
pub fn percentile(sorted: &[u64], p: f64) -> Option<u64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    // Nearest rank: ceil(p/100 n), 1-based. Computed in integers of parts per million so
    // p = 99.99 on 10,000 samples gives rank 9,999 exactly, free of float rounding.
    let ppm = (p.clamp(0.0, 100.0) * 10_000.0).round() as u128;
    let rank = (ppm * n as u128).div_ceil(1_000_000) as usize;
    Some(sorted[rank.clamp(1, n) - 1])
}

/// p50, p99, p99.99 and the maximum of one timing, in nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Percentiles {
    /// Median (ns).
    pub p50: u64,
    /// 99th percentile (ns).
    pub p99: u64,
    /// 99.99th percentile (ns).
    pub p99_99: u64,
    /// Largest (ns).
    pub max: u64,
}

impl Percentiles {
    /// The percentiles of `samples`, which it sorts in place; all zero when empty.
    pub fn of(samples: &mut [u64]) -> Self {
        samples.sort_unstable();
        let at = |p| percentile(samples, p).unwrap_or(0);
        Percentiles {
            p50: at(50.0),
            p99: at(99.0),
            p99_99: at(99.99),
            max: samples.last().copied().unwrap_or(0),
        }
    }
}
