//! Tracking metrics (docs/model.md, after the real-time hybrid simulation benchmark)
//! and the Fourier amplitude ratio around the natural frequency.

use serde::{Deserialize, Serialize};

/// How well a measured signal follows its target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    /// Lag maximising the cross-correlation (ms; positive = measured behind target).
    pub delay_ms: f64,
    /// 100 std(m - t) / std(t) (%).
    pub normalised_error_pct: f64,
    /// 100 max|m - t| / max|t| (%).
    pub peak_error_pct: f64,
}

/// A target signal the metrics read sample by sample: stored (`[f64]`), or computed from
/// its index (`crate::run`'s force command, which a run then need not store).
pub trait Samples: Sync {
    /// Number of samples.
    fn len(&self) -> usize;

    /// Sample `i`, for `i < self.len()`.
    fn at(&self, i: usize) -> f64;

    /// Whether there is no sample.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Samples for [f64] {
    fn len(&self) -> usize {
        <[f64]>::len(self)
    }

    #[inline]
    fn at(&self, i: usize) -> f64 {
        self[i]
    }
}

/// All three tracking metrics of `measured` against `target`, sampled at `dt`, searching
/// lags up to `max_lag_s` either way.
pub fn tracking(measured: &[f64], target: &[f64], dt: f64, max_lag_s: f64) -> Tracking {
    tracking_of(measured, target, dt, max_lag_s)
}

/// [`tracking`] of any target: the same sums, in the same order, as of its samples stored.
pub fn tracking_of<T: Samples + ?Sized>(
    measured: &[f64],
    target: &T,
    dt: f64,
    max_lag_s: f64,
) -> Tracking {
    let (delay, normalised_error_pct, peak_error_pct) =
        three_metrics(measured, target, dt, max_lag_s);
    Tracking {
        delay_ms: delay as f64 * dt * 1e3,
        normalised_error_pct,
        peak_error_pct,
    }
}

/// The delay (samples), normalised error and peak error of `measured` against `target`,
/// over their common length, lags up to `max_lag_s` either way. They share their passes
/// over the signals: a target computed per sample is computed five times, not ten.
fn three_metrics<T: Samples + ?Sized>(
    measured: &[f64],
    target: &T,
    dt: f64,
    max_lag_s: f64,
) -> (i64, f64, f64) {
    let max_lag = (max_lag_s / dt).round() as usize;
    let n = measured.len().min(target.len());
    let (m, t) = (&measured[..n], &Prefix { of: target, n });
    let pass = Pass::over(m, t);
    (
        delay_from(m, t, &pass, max_lag),
        pass.normalised_error(m, t),
        pass.peak_error(),
    )
}

/// The sums and peaks of one pass over a measured signal and its target of the same
/// length, in index order (each as its own iterator sum would give it, bit for bit): what
/// the tracking metrics read besides the squares about the means.
struct Pass {
    n: usize,
    /// `sum t` and `sum (m - t)`.
    t_sum: f64,
    e_sum: f64,
    /// `sum m^2` and `sum t^2`.
    m_sq: f64,
    t_sq: f64,
    /// `max |m - t|` and `max |t|`, folded from 0.
    e_peak: f64,
    t_peak: f64,
}

impl Pass {
    fn over<T: Samples + ?Sized>(m: &[f64], t: &T) -> Self {
        // -0.0: the start of Rust's float sums, so an all-zero signal sums alike too.
        let mut p = Pass {
            n: m.len(),
            t_sum: -0.0,
            e_sum: -0.0,
            m_sq: -0.0,
            t_sq: -0.0,
            e_peak: 0.0,
            t_peak: 0.0,
        };
        for (i, &mi) in m.iter().enumerate() {
            let ti = t.at(i);
            let e = mi - ti;
            p.t_sum += ti;
            p.e_sum += e;
            p.m_sq += mi * mi;
            p.t_sq += ti * ti;
            p.e_peak = p.e_peak.max(e.abs());
            p.t_peak = p.t_peak.max(ti.abs());
        }
        p
    }

    /// 100 std(m - t) / std(t), each about its mean in a second pass; NaN for a constant
    /// target.
    fn normalised_error<T: Samples + ?Sized>(&self, m: &[f64], t: &T) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let n = self.n as f64;
        let (t_mean, e_mean) = (self.t_sum / n, self.e_sum / n);
        let (mut t_var, mut e_var) = (-0.0, -0.0);
        for (i, &mi) in m.iter().enumerate() {
            let ti = t.at(i);
            let (d_t, d_e) = (ti - t_mean, (mi - ti) - e_mean);
            t_var += d_t * d_t;
            e_var += d_e * d_e;
        }
        let s = (t_var / n).sqrt();
        if s > 0.0 {
            100.0 * (e_var / n).sqrt() / s
        } else {
            f64::NAN
        }
    }

    /// 100 max|m - t| / max|t|; NaN for a zero target.
    fn peak_error(&self) -> f64 {
        if self.t_peak > 0.0 {
            100.0 * self.e_peak / self.t_peak
        } else {
            f64::NAN
        }
    }
}

/// The evaluation criteria J1-J3 of the real-time hybrid simulation benchmark (Silva et
/// al., 2020) for one tracking pair, in the benchmark's own units.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RthsCriteria {
    /// J1: the lag of maximum cross-correlation in samples times dt (s; positive =
    /// measured behind target).
    pub j1_s: f64,
    /// J2: `100 sigma(e) / sigma(target)` with `e = measured - target` (%).
    pub j2_pct: f64,
    /// J3: `100 max|e| / max|target|` (%).
    pub j3_pct: f64,
}

/// J1-J3 of `measured` against `target` sampled at `dt`, J1 searched over lags up to
/// `max_lag_s` either way (the same lags as [`tracking`]).
pub fn rths_criteria(measured: &[f64], target: &[f64], dt: f64, max_lag_s: f64) -> RthsCriteria {
    let (delay, j2_pct, j3_pct) = three_metrics(measured, target, dt, max_lag_s);
    RthsCriteria {
        j1_s: delay as f64 * dt,
        j2_pct,
        j3_pct,
    }
}

impl RthsCriteria {
    /// The criteria of metrics already computed: the same definitions, J1 in seconds from
    /// the delay in whole samples of `dt` (ms).
    pub fn from_tracking(t: &Tracking, dt: f64) -> Self {
        RthsCriteria {
            j1_s: (t.delay_ms * 1e-3 / dt).round() * dt,
            j2_pct: t.normalised_error_pct,
            j3_pct: t.peak_error_pct,
        }
    }
}

/// The common length of `measured` and `target`, and both cut to it.
fn common<'a>(measured: &'a [f64], target: &'a [f64]) -> (&'a [f64], &'a [f64]) {
    let n = measured.len().min(target.len());
    (&measured[..n], &target[..n])
}

/// Normalised error 100 std(m - t) / std(t) (%); NaN when the target is constant.
pub fn normalised_error(measured: &[f64], target: &[f64]) -> f64 {
    let (m, t) = common(measured, target);
    Pass::over(m, t).normalised_error(m, t)
}

/// Peak error 100 max|m - t| / max|t| (%); NaN when the target is zero.
pub fn peak_error(measured: &[f64], target: &[f64]) -> f64 {
    let (m, t) = common(measured, target);
    Pass::over(m, t).peak_error()
}

/// The lag in samples (`-max_lag..=max_lag`) maximising `sum m[i + lag] t[i]`.
///
/// Long signals are correlated through an FFT (O(n log n) instead of O(n lags)); the
/// lags whose FFT value is within rounding of the best are then summed directly, so the
/// answer is the direct scan's, bit for bit, on every machine.
pub fn delay_samples(measured: &[f64], target: &[f64], max_lag: usize) -> i64 {
    let (m, t) = common(measured, target);
    delay_from(m, t, &Pass::over(m, t), max_lag)
}

/// [`delay_samples`] of `m` and `t` of one length, whose [`Pass`] is `pass`.
fn delay_from<T: Samples + ?Sized>(m: &[f64], t: &T, pass: &Pass, max_lag: usize) -> i64 {
    let n = m.len();
    let max_lag = max_lag.min(n.saturating_sub(1)) as i64;
    let lags = -max_lag..=max_lag;
    // Below about a million multiply-adds the direct scan is as fast as planning an FFT.
    if (n as u64) * (2 * max_lag as u64 + 1) < 1 << 20 {
        return best_lag(lags.map(|lag| (lag, correlation(m, t, lag))));
    }
    let fft_corr = fft_correlation(m, t, max_lag as usize);
    let best = fft_corr
        .iter()
        .map(|&(_, c)| c)
        .fold(f64::NEG_INFINITY, f64::max);
    // The FFT's rounding is a few ulps of |m| |t|; anything within 1e-9 of that of the best
    // is a candidate, summed exactly.
    let slack = 1e-9 * pass.m_sq.sqrt() * pass.t_sq.sqrt();
    let candidates = fft_corr
        .iter()
        .filter(|&&(_, c)| c >= best - slack)
        .map(|&(lag, _)| (lag, correlation(m, t, lag)));
    best_lag(candidates)
}

/// The first `n` samples of a target.
struct Prefix<'a, T: ?Sized> {
    of: &'a T,
    n: usize,
}

impl<T: Samples + ?Sized> Samples for Prefix<'_, T> {
    fn len(&self) -> usize {
        self.n
    }

    #[inline]
    fn at(&self, i: usize) -> f64 {
        self.of.at(i)
    }
}

/// `sum m[i + lag] t[i]` over `m`'s length (`t` as long), summed directly in index order.
fn correlation<T: Samples + ?Sized>(m: &[f64], t: &T, lag: i64) -> f64 {
    let n = m.len();
    let mut c = 0.0;
    if lag >= 0 {
        let l = lag as usize;
        for i in 0..n.saturating_sub(l) {
            c += m[i + l] * t.at(i);
        }
    } else {
        let l = (-lag) as usize;
        for i in 0..n.saturating_sub(l) {
            c += m[i] * t.at(i + l);
        }
    }
    c
}

/// The largest correlation; ties go to the smaller |lag|, then to the earlier lag.
fn best_lag(scan: impl Iterator<Item = (i64, f64)>) -> i64 {
    let mut best = (0i64, f64::NEG_INFINITY);
    for (lag, c) in scan {
        if c > best.1 || (c == best.1 && lag.abs() < best.0.abs()) {
            best = (lag, c);
        }
    }
    best.0
}

/// `(lag, correlation)` for every lag in `-max_lag..=max_lag`, by FFTs of blocks
/// (overlap-add): each block of [`correlation_block`] target samples is correlated with
/// the measured samples it can meet at those lags, in a transform long enough that the
/// circular wrap stays out of them. The blocks' cross spectra are added and transformed
/// back once (the inverse transform is linear), so a block costs one FFT.
///
/// Blocks instead of one transform of the whole signal: the memory is one block's
/// whatever the record's length (a 32-minute record at 4096 Hz needed two buffers of 2^23
/// complex values, 268 MB), and short transforms stay in cache. Each block's two signals
/// go through one complex FFT of `m + i t`, and the inverse transform is the same forward
/// plan on the conjugate (`ifft(x) = conj(fft(conj x)) / len`). The rounding differs from
/// one whole transform, but [`delay_samples`] re-sums its candidates directly, so the lag
/// it returns does not depend on it, which is also why the transform may take the CPU's
/// vector units ([`Planner::Simd`]).
fn fft_correlation<T: Samples + ?Sized>(m: &[f64], t: &T, max_lag: usize) -> Vec<(i64, f64)> {
    use rustfft::num_complex::Complex64;
    use std::cell::RefCell;
    thread_local! {
        /// The cross spectra's sum, kept between calls like [`with_buffers`]' buffers.
        static SUM: RefCell<Vec<Complex64>> = const { RefCell::new(Vec::new()) };
    }
    let zero = Complex64::new(0.0, 0.0);
    let (n, span) = (m.len().min(t.len()), 2 * max_lag);
    let (len, block) = correlation_block(max_lag);
    let fft = plan(len, Planner::Simd);
    let mut sum = SUM.take();
    sum.clear();
    sum.resize(len, zero);
    let correlation = with_buffers(len, fft.get_inplace_scratch_len(), |z, scratch| {
        for start in (0..n).step_by(block) {
            // z_j = m[start - max_lag + j] + i t[start + j]: the measured samples from
            // max_lag before the block to max_lag after it, the block's target samples.
            z.fill(zero);
            let m_from = start.saturating_sub(max_lag);
            let m_to = (start + block + max_lag).min(n);
            let skip = m_from + max_lag - start;
            for (zj, &v) in z[skip..].iter_mut().zip(&m[m_from..m_to]) {
                zj.re = v;
            }
            for (zj, i) in z.iter_mut().zip(start..(start + block).min(n)) {
                zj.im = t.at(i);
            }
            fft.process_with_scratch(z, scratch);
            // M_k = (Z_k + conj Z_{len-k}) / 2 and T_k = (Z_k - conj Z_{len-k}) / 2i; the
            // cross spectrum M_k conj(T_k), conjugated for the inverse below, is added to
            // the blocks' sum bin by bin.
            let cross = |zk: Complex64, zn: Complex64| {
                let mk = (zk + zn.conj()) * 0.5;
                let tk = (zk - zn.conj()) * Complex64::new(0.0, -0.5);
                (mk * tk.conj()).conj()
            };
            sum[0] += cross(z[0], z[0]);
            for k in 1..len {
                sum[k] += cross(z[k], z[len - k]);
            }
        }
        z.copy_from_slice(&sum);
        fft.process_with_scratch(z, scratch);
        // Shift s of the measured segment is lag s - max_lag; conj(fft(conj P)) / len
        // has the real part of fft(conj P) / len.
        let scale = 1.0 / len as f64;
        (0..=span)
            .map(|s| (s as i64 - max_lag as i64, z[s].re * scale))
            .collect()
    });
    if crate::stack::keep_for_reuse(16 * sum.capacity()) {
        SUM.set(sum);
    }
    correlation
}

/// The FFT length and the block of target samples [`fft_correlation`] uses for lags up to
/// `max_lag`: the block and the `2 max_lag` measured samples around it fit the transform
/// without wrapping, and the block is at least three quarters of it.
fn correlation_block(max_lag: usize) -> (usize, usize) {
    let len = (8 * (2 * max_lag + 1)).next_power_of_two().max(1024);
    (len, len - 2 * max_lag)
}

/// Plans kept across runs: the runs of a batch, the variants of `eft run` and a
/// benchmark's repeats share a few lengths, and planning one (its twiddle factors, a
/// `sin_cos` each) cost as much as the transform itself. The same plan gives the same
/// bits as a fresh one. At most [`PLAN_CACHE`] are kept, the oldest dropped first.
type Plans = Vec<((usize, Planner), std::sync::Arc<dyn rustfft::Fft<f64>>)>;

/// Which of rustfft's planners plans a transform.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Planner {
    /// The scalar planner: the same sums on every x86-64 machine, for transforms whose
    /// values reach an output (the band ratio).
    Scalar,
    /// The AVX planner where the CPU has AVX and FMA (about 3x the scalar transform),
    /// else the scalar one: for transforms whose rounding does not reach an output (the
    /// delay's correlation, whose candidates are re-summed directly).
    Simd,
}

/// Most plans [`plan`] keeps (a plan of 2^17 points holds about 4 MB of twiddles).
const PLAN_CACHE: usize = 8;

/// The forward FFT of `len` points by `planner`, planned once per process. rustfft's SSE
/// planner is not compiled (`default-features = false` with only its `avx` feature: the
/// SIMD planners were 29 % of eft-lab's code, docs/testing.md).
fn plan(len: usize, planner: Planner) -> std::sync::Arc<dyn rustfft::Fft<f64>> {
    use std::sync::{Mutex, PoisonError};
    static PLANS: Mutex<Plans> = Mutex::new(Vec::new());
    let find = |plans: &Plans| {
        plans
            .iter()
            .find(|(key, _)| *key == (len, planner))
            .map(|(_, f)| f.clone())
    };
    if let Some(f) = find(&PLANS.lock().unwrap_or_else(PoisonError::into_inner)) {
        return f;
    }
    // Planned outside the lock, so a long plan does not hold up the other workers.
    let fft = match (planner, rustfft::FftPlannerAvx::new()) {
        (Planner::Simd, Ok(mut avx)) => avx.plan_fft_forward(len),
        _ => rustfft::FftPlannerScalar::new().plan_fft_forward(len),
    };
    let mut plans = PLANS.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(f) = find(&plans) {
        return f;
    }
    if plans.len() >= PLAN_CACHE {
        plans.remove(0);
    }
    plans.push(((len, planner), fft.clone()));
    fft
}

/// Run `f` on this thread's FFT buffer of `len` points and scratch of `scratch` points,
/// kept between calls (up to `crate::stack::REUSE_BYTES`) so a worker allocates them once.
fn with_buffers<T>(
    len: usize,
    scratch: usize,
    f: impl FnOnce(&mut [rustfft::num_complex::Complex64], &mut [rustfft::num_complex::Complex64]) -> T,
) -> T {
    use rustfft::num_complex::Complex64;
    use std::cell::RefCell;
    thread_local! {
        static BUFFERS: RefCell<(Vec<Complex64>, Vec<Complex64>)> =
            const { RefCell::new((Vec::new(), Vec::new())) };
    }
    BUFFERS.with(|cell| {
        // A reentrant call (none today) would get fresh buffers instead of a panic.
        let mut fresh = (Vec::new(), Vec::new());
        let mut guard = cell.try_borrow_mut();
        let (z, s) = match guard.as_deref_mut() {
            Ok(b) => b,
            Err(_) => &mut fresh,
        };
        z.resize(len, Complex64::new(0.0, 0.0));
        s.resize(scratch, Complex64::new(0.0, 0.0));
        let out = f(&mut z[..len], &mut s[..scratch]);
        if !crate::stack::keep_for_reuse(16 * (z.capacity() + s.capacity())) {
            (*z, *s) = (Vec::new(), Vec::new());
        }
        out
    })
}

/// Ratio of the Fourier amplitudes of `measured` and `target` over the DFT bins in
/// `[f_lo, f_hi]` Hz: sqrt(sum |M_k|^2 / sum |T_k|^2). 1 means the band is delivered.
///
/// The DFT is of the signals zero-padded to `L`, the power of two at or above their
/// length: bins `f_k = k / (L dt)`, a sampling of the same spectrum at most twice as
/// fine as the unpadded DFT's, by radix-2 transforms whatever the length (a record of
/// 127,714 periods, 2 x a prime, needed Bluestein's algorithm: three transforms of 2^18
/// points and their memory). Only the band's bins are formed, from transforms of at most
/// [`BAND_FFT_POINTS`] points ([`band_spectra`]), so the cost per sample and the memory do
/// not grow with the record.
pub fn band_amplitude_ratio(
    measured: &[f64],
    target: &[f64],
    dt: f64,
    f_lo: f64,
    f_hi: f64,
) -> f64 {
    band_amplitude_ratio_of(measured, target, dt, f_lo, f_hi)
}

/// [`band_amplitude_ratio`] of any target: the same sums as of its samples stored.
pub fn band_amplitude_ratio_of<T: Samples + ?Sized>(
    measured: &[f64],
    target: &T,
    dt: f64,
    f_lo: f64,
    f_hi: f64,
) -> f64 {
    let n = measured.len().min(target.len());
    if n < 2 {
        return f64::NAN;
    }
    let len = n.next_power_of_two();
    let df = 1.0 / (len as f64 * dt);
    let (k0, k1) = ((f_lo / df).ceil() as usize, (f_hi / df).floor() as usize);
    let lo = k0.max(1);
    let hi = k1.max(lo).min(len / 2);
    let (em, et) = band_spectra(&measured[..n], &Prefix { of: target, n }, len, lo, hi);
    if et > 0.0 { (em / et).sqrt() } else { f64::NAN }
}

/// Longest transform [`band_spectra`] takes (2^16 points, 1 MiB): longer records are
/// split into phases of this length.
pub const BAND_FFT_POINTS: usize = 1 << 16;

/// Phases [`band_spectra`] gathers in one pass over the signals (8 transforms' buffers,
/// 8 MiB at [`BAND_FFT_POINTS`]): a 64-byte cache line holds 8 samples.
pub const BAND_PHASE_GROUP: usize = 8;

/// `(sum |M_k|^2, sum |T_k|^2)` over the bins `lo..=hi` (at most `len / 2`) of the DFTs of
/// `m` and `t` zero-padded to `len` points (a power of two).
///
/// Polyphase: with `D = len / P` phases of `P = min(len, BAND_FFT_POINTS)` points,
/// `X_k = sum_r e^{-2 pi i r k / len} Y_r(k mod P)` where `Y_r` is the `P`-point DFT of
/// the samples `r, r + D, r + 2D, ...`; both signals go through one complex FFT of
/// `m + i t` per phase. The same sums as one transform of `len` points, to rounding, in
/// one transform's memory of `P` points and `len log2 P` work.
fn band_spectra<T: Samples + ?Sized>(
    m: &[f64],
    t: &T,
    len: usize,
    lo: usize,
    hi: usize,
) -> (f64, f64) {
    use rustfft::num_complex::Complex64;
    let zero = Complex64::new(0.0, 0.0);
    let points = len.min(BAND_FFT_POINTS);
    let phases = len / points;
    let fft = plan(points, Planner::Scalar);
    let mut xm = vec![zero; hi + 1 - lo];
    let mut xt = xm.clone();
    // Phases are gathered BAND_PHASE_GROUP at a time: phase r's samples are D apart, so
    // gathering one phase loads a cache line per sample and uses one of its 8 samples;
    // the group's phases share those lines. Each phase's transform and its sums are the
    // same, in the same order, as one phase at a time, so the result is bit for bit.
    let group = phases.min(BAND_PHASE_GROUP);
    with_buffers(
        group * points,
        fft.get_inplace_scratch_len(),
        |z, scratch| {
            for r0 in (0..phases).step_by(group) {
                for q in 0..points {
                    let base = q * phases + r0;
                    for j in 0..group {
                        let i = base + j;
                        z[j * points + q] = Complex64::new(
                            m.get(i).copied().unwrap_or(0.0),
                            if i < t.len() { t.at(i) } else { 0.0 },
                        );
                    }
                }
                for (j, z) in z.chunks_exact_mut(points).enumerate() {
                    let r = r0 + j;
                    fft.process_with_scratch(z, scratch);
                    // For real m and t: M = (Z_j + conj Z_{P-j}) / 2, T = (Z_j - conj Z_{P-j}) / 2i.
                    for (b, k) in (lo..=hi).enumerate() {
                        let j = k % points;
                        let (zj, zn) = (z[j], z[(points - j) % points].conj());
                        // r k < len^2 / 2 stays exact in u64 for any record; reduced mod len
                        // before the angle, so the twiddle is as accurate as sin_cos.
                        let turn = ((r as u64 * k as u64) % len as u64) as f64 / len as f64;
                        let (sin, cos) = (-2.0 * std::f64::consts::PI * turn).sin_cos();
                        let w = Complex64::new(cos, sin);
                        xm[b] += w * ((zj + zn) * 0.5);
                        xt[b] += w * ((zj - zn) * Complex64::new(0.0, -0.5));
                    }
                }
            }
        },
    );
    let energy = |x: &[Complex64]| x.iter().map(|v| v.norm_sqr()).sum::<f64>();
    (energy(&xm), energy(&xt))
}
