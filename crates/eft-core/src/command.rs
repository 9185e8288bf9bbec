//! Command sources: what the actuators are told to apply, known before the test.

use core::cell::Cell;

use crate::error::{Error, Field};
use crate::math::{cos, sin};

/// The command and the a-priori expected response at one instant, per actuator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandSample<const N: usize> {
    /// Command force f_cmd (N).
    pub force: [f64; N],
    /// Its rate df_cmd/dt (N/s).
    pub force_rate: [f64; N],
    /// Expected velocity of each mass (m/s); zero when the source has none.
    pub velocity: [f64; N],
    /// Expected acceleration of each mass (m/s^2); zero when the source has none.
    pub acceleration: [f64; N],
}

impl<const N: usize> CommandSample<N> {
    /// All zero.
    pub const ZERO: Self = CommandSample {
        force: [0.0; N],
        force_rate: [0.0; N],
        velocity: [0.0; N],
        acceleration: [0.0; N],
    };

    /// Linear interpolation `a + theta (b - a)` of every field.
    #[inline]
    pub fn lerp(a: &Self, b: &Self, theta: f64) -> Self {
        let mix = |x: &[f64; N], y: &[f64; N]| {
            let mut out = *x;
            for (o, yi) in out.iter_mut().zip(y.iter()) {
                *o += theta * (yi - *o);
            }
            out
        };
        CommandSample {
            force: mix(&a.force, &b.force),
            force_rate: mix(&a.force_rate, &b.force_rate),
            velocity: mix(&a.velocity, &b.velocity),
            acceleration: mix(&a.acceleration, &b.acceleration),
        }
    }
}

/// A source of commands over time.
pub trait Command<const N: usize> {
    /// The command at time `t` (s).
    fn sample(&self, t: f64) -> CommandSample<N>;
    /// Whether [`Command::sample`] carries an expected response.
    fn has_expected_response(&self) -> bool;
}

/// A uniformly sampled signal, linear between samples, zero before the start, ramping to
/// zero over one interval after the last sample (so it stays continuous).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Signal<'a, T> {
    /// Sample interval (s).
    pub dt: f64,
    /// Samples at t = k dt.
    pub samples: &'a [T],
}

/// A ground-acceleration record (m/s^2), SI inside.
pub type Record<'a> = Signal<'a, f64>;

impl<T> Signal<'_, T> {
    /// Check the interval; `finite` tells whether every sample is finite.
    fn check(&self, finite: impl Fn(&T) -> bool) -> Result<(), Error> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::Invalid {
                field: Field::Record,
                index: 0,
                value: self.dt,
                expected: "a sample interval > 0",
            });
        }
        match self.samples.iter().position(|s| !finite(s)) {
            Some(i) => Err(Error::Invalid {
                field: Field::Record,
                index: i,
                value: f64::NAN,
                expected: "finite samples",
            }),
            None => Ok(()),
        }
    }

    /// Samples around `t`: (index k, fraction in [0, 1)) with t = (k + frac) dt.
    #[inline]
    fn locate(&self, t: f64) -> Option<(usize, f64)> {
        let u = t / self.dt;
        if u.is_nan() || u < 0.0 {
            return None;
        }
        // Through i64 both ways, which x86-64 converts in one instruction each (usize takes
        // a sequence); saturating, and capped at isize::MAX (a no-op on 64-bit targets) so
        // that on a 32-bit controller too an index far beyond the end reads as zero and
        // k + 2 cannot overflow.
        let k = (u as i64).min(isize::MAX as i64);
        Some((k as usize, u - k as f64))
    }
}

impl Record<'_> {
    /// Check the interval and that every sample is finite.
    pub fn validate(&self) -> Result<(), Error> {
        self.check(|s| s.is_finite())
    }

    /// Samples `k` and `k + 1`, zero past the end: one bounds check inside the record.
    #[inline]
    fn segment(&self, k: usize) -> (f64, f64) {
        match self.samples.get(k..k + 2) {
            Some(&[a, b]) => (a, b),
            _ => {
                let get = |j: usize| self.samples.get(j).copied().unwrap_or(0.0);
                (get(k), get(k + 1))
            }
        }
    }

    /// Value at time `t` (s).
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match self.locate(t) {
            Some((k, frac)) => {
                let (a, b) = self.segment(k);
                a + frac * (b - a)
            }
            None => 0.0,
        }
    }

    /// Slope (per s) of the segment containing `t` (the right derivative at a sample).
    #[inline]
    pub fn slope(&self, t: f64) -> f64 {
        match self.locate(t) {
            Some((k, _)) => {
                let (a, b) = self.segment(k);
                (b - a) / self.dt
            }
            None => 0.0,
        }
    }

    /// Duration covered by the samples, (len - 1) dt (s).
    pub fn duration(&self) -> f64 {
        self.samples.len().saturating_sub(1) as f64 * self.dt
    }
}

impl<const N: usize> Signal<'_, [f64; N]> {
    /// Check the interval and that every sample is finite.
    pub fn validate(&self) -> Result<(), Error> {
        self.check(|s| s.iter().all(|v| v.is_finite()))
    }

    /// Value of every channel at time `t` (s).
    #[inline]
    pub fn at(&self, t: f64) -> [f64; N] {
        let mut out = [0.0; N];
        if let Some((k, frac)) = self.locate(t) {
            let a = self.samples.get(k).copied().unwrap_or([0.0; N]);
            let b = self.samples.get(k + 1).copied().unwrap_or([0.0; N]);
            for ((o, ai), bi) in out.iter_mut().zip(a.iter()).zip(b.iter()) {
                *o = ai + frac * (bi - ai);
            }
        }
        out
    }
}

/// The expected (ideal, base-excited) response sampled before the test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpectedResponse<'a, const N: usize> {
    /// Expected velocity of each mass (m/s).
    pub velocity: Signal<'a, [f64; N]>,
    /// Expected acceleration of each mass (m/s^2).
    pub acceleration: Signal<'a, [f64; N]>,
}

/// Effective force testing: `f_cmd_i(t) = -m_i ag(t)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundMotion<'a, const N: usize> {
    record: Record<'a>,
    mass: [f64; N],
    expected: Option<ExpectedResponse<'a, N>>,
}

impl<'a, const N: usize> GroundMotion<'a, N> {
    /// Effective forces of `record` on masses `mass` (kg).
    pub fn new(record: Record<'a>, mass: [f64; N]) -> Result<Self, Error> {
        record.validate()?;
        for (i, m) in mass.iter().enumerate() {
            crate::error::positive(Field::Mass, i, *m)?;
        }
        Ok(GroundMotion {
            record,
            mass,
            expected: None,
        })
    }

    /// Attach the expected response (for the precorrected velocity source).
    pub fn with_expected(mut self, expected: ExpectedResponse<'a, N>) -> Result<Self, Error> {
        expected.velocity.validate()?;
        expected.acceleration.validate()?;
        self.expected = Some(expected);
        Ok(self)
    }

    /// The record.
    pub fn record(&self) -> &Record<'a> {
        &self.record
    }
}

impl<const N: usize> Command<N> for GroundMotion<'_, N> {
    // Always inline: the step takes three samples a period and uses few of their fields
    // (a call returns all four arrays through memory).
    #[inline(always)]
    fn sample(&self, t: f64) -> CommandSample<N> {
        let ag = self.record.at(t);
        let dag = self.record.slope(t);
        // Built field by field in place, not from `CommandSample::ZERO` (a constant copied
        // in) nor from arrays moved in (copied).
        let mut s = CommandSample {
            force: self.mass.map(|m| -m * ag),
            force_rate: self.mass.map(|m| -m * dag),
            velocity: [0.0; N],
            acceleration: [0.0; N],
        };
        if let Some(e) = &self.expected {
            s.velocity = e.velocity.at(t);
            s.acceleration = e.acceleration.at(t);
        }
        s
    }

    fn has_expected_response(&self) -> bool {
        self.expected.is_some()
    }
}

/// A sinusoidal force command `amplitude_i sin(omega t)`, for frequency-response tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineForce<const N: usize> {
    /// Amplitude per actuator (N).
    pub amplitude: [f64; N],
    /// Circular frequency (rad/s).
    pub omega: f64,
}

impl<const N: usize> Command<N> for SineForce<N> {
    #[inline]
    fn sample(&self, t: f64) -> CommandSample<N> {
        let (s, c) = (sin(self.omega * t), cos(self.omega * t));
        let mut out = CommandSample::ZERO;
        for ((f, r), a) in out
            .force
            .iter_mut()
            .zip(out.force_rate.iter_mut())
            .zip(self.amplitude.iter())
        {
            *f = a * s;
            *r = a * self.omega * c;
        }
        out
    }

    fn has_expected_response(&self) -> bool {
        false
    }
}

/// Most ground samples a [`StreamedGround`] holds: the period's start and end, and the
/// window of the longest computation delay.
pub const STREAM_CAPACITY: usize = crate::sensors::DELAY_CAPACITY + 2;

/// Ground acceleration handed over one controller period at a time, by a loop that does
/// not know the record ahead (the C ABI's caller, the Python stepper): the samples at
/// `t0, t0 + T, t0 + 2 T, ..` (at least the period's start and end; more feed the
/// feedforward's look-ahead), linear between them like a record and extrapolated linearly
/// past the last; `f_cmd_i = -m_i ag_i` on the controller's assumed masses. The samples sit
/// in `Cell`s because the core samples a command through `&self`: the loop hands them over
/// with [`StreamedGround::hand`] before each step.
#[derive(Debug)]
pub struct StreamedGround<const N: usize> {
    mass: [f64; N],
    period: f64,
    t0: Cell<f64>,
    len: Cell<usize>,
    ahead: [Cell<[f64; N]>; STREAM_CAPACITY],
    caller_supplies_expected: bool,
}

impl<const N: usize> StreamedGround<N> {
    /// No samples yet, for the masses `mass` (kg) at controller period `period` (s).
    /// `caller_supplies_expected`: the caller hands the expected response to the
    /// controller itself (the controller alone), so the precorrected velocity source is
    /// allowed; a simulation driven by this command has none.
    pub fn new(mass: [f64; N], period: f64, caller_supplies_expected: bool) -> Self {
        StreamedGround {
            mass,
            period,
            t0: Cell::new(0.0),
            len: Cell::new(0),
            ahead: core::array::from_fn(|_| Cell::new([0.0; N])),
            caller_supplies_expected,
        }
    }

    /// Hand over the samples from time `t0` on, one per controller period; keeps at most
    /// [`STREAM_CAPACITY`] (no window reads further) and returns how many it kept.
    pub fn hand(&self, t0: f64, samples: impl IntoIterator<Item = [f64; N]>) -> usize {
        let mut used = 0;
        for (cell, a) in self.ahead.iter().zip(samples) {
            cell.set(a);
            used += 1;
        }
        self.len.set(used);
        self.t0.set(t0);
        used
    }
}

impl<const N: usize> Command<N> for StreamedGround<N> {
    #[inline]
    fn sample(&self, t: f64) -> CommandSample<N> {
        let theta = (t - self.t0.get()) / self.period;
        // The segment holding t, or the last one to extrapolate.
        let last = self.len.get().saturating_sub(2);
        let k = if theta > 0.0 {
            (theta as usize).min(last)
        } else {
            0
        };
        let at = |j: usize| self.ahead.get(j).map_or([0.0; N], Cell::get);
        let (a0, a1) = (at(k), at(k + 1));
        let frac = theta - k as f64;
        let mut s = CommandSample::ZERO;
        for i in 0..N {
            let ag = a0[i] + frac * (a1[i] - a0[i]);
            let dag = (a1[i] - a0[i]) / self.period;
            s.force[i] = -self.mass[i] * ag;
            s.force_rate[i] = -self.mass[i] * dag;
        }
        s
    }

    fn has_expected_response(&self) -> bool {
        self.caller_supplies_expected
    }
}
