//! Sensor channels: gain, seeded Gaussian noise, ADC quantisation and delay.
//!
//! Noise, quantisation and delay model the sampled (ADC) path of a digital controller; an
//! analog path sees only the gain.

use crate::error::{Error, Field, non_negative, positive};
use crate::math::{cos, ln, round, sqrt};

/// Longest delay (in samples) a sensor or the controller output can have.
pub const DELAY_CAPACITY: usize = 64;

/// SplitMix64: a tiny, seedable, allocation-free generator (period 2^64).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// A generator from `seed`.
    pub const fn new(seed: u64) -> Self {
        Rng { state: seed }
    }

    /// Next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on (0, 1], never zero (safe for a logarithm).
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal by Box-Muller (one value per call; the sine half is discarded to
    /// keep the generator stateless beyond its counter).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform();
        let u2 = self.uniform();
        sqrt(-2.0 * ln(u1)) * cos(core::f64::consts::TAU * u2)
    }
}

/// Parameters of one sensor channel, in the channel's SI unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorParams {
    /// Calibration gain (1 = exact).
    pub gain: f64,
    /// Standard deviation of additive white noise per sample.
    pub noise_std: f64,
    /// ADC bits (0 = no quantisation).
    pub bits: u32,
    /// ADC full-scale range +-range; readings beyond it clip. Needed when `bits > 0`.
    pub range: f64,
    /// Delay in controller samples (at most [`DELAY_CAPACITY`]).
    pub delay: usize,
}

impl SensorParams {
    /// A perfect sensor.
    pub const IDEAL: SensorParams = SensorParams {
        gain: 1.0,
        noise_std: 0.0,
        bits: 0,
        range: 0.0,
        delay: 0,
    };

    /// True when a sampled reading equals the true value bit for bit: gain 1, no noise,
    /// no ADC, no delay.
    pub fn is_perfect(&self) -> bool {
        self.gain == 1.0 && self.noise_std <= 0.0 && self.bits == 0 && self.delay == 0
    }

    /// Check the parameters of a channel of actuator `i`.
    pub fn validate(&self, i: usize) -> Result<(), Error> {
        positive(Field::Sensor, i, self.gain)?;
        non_negative(Field::Sensor, i, self.noise_std)?;
        if self.bits > 0 {
            positive(Field::Sensor, i, self.range)?;
        }
        if self.bits > 52 {
            return Err(Error::Invalid {
                field: Field::Sensor,
                index: i,
                value: self.bits as f64,
                expected: "at most 52 ADC bits",
            });
        }
        if self.delay > DELAY_CAPACITY {
            return Err(Error::Invalid {
                field: Field::Sensor,
                index: i,
                value: self.delay as f64,
                expected: "a delay within the 64-sample buffer",
            });
        }
        Ok(())
    }
}

/// A fixed-capacity delay line of `delay` samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayLine {
    /// A ring of the last `DELAY_CAPACITY` samples, indexed modulo its length by a mask.
    buf: [f64; DELAY_CAPACITY],
    head: usize,
    delay: usize,
}

/// The ring's index mask: a power-of-two length wraps with `&` (no division, no compare).
const RING_MASK: usize = DELAY_CAPACITY - 1;
const _: () = assert!(DELAY_CAPACITY.is_power_of_two());

impl DelayLine {
    /// A delay line of `delay` samples (clamped to the capacity), initially zero.
    pub const fn new(delay: usize) -> Self {
        DelayLine {
            buf: [0.0; DELAY_CAPACITY],
            head: 0,
            delay: if delay > DELAY_CAPACITY {
                DELAY_CAPACITY
            } else {
                delay
            },
        }
    }

    /// Push `x` and return the value pushed `delay` samples ago.
    #[inline]
    pub fn push(&mut self, x: f64) -> f64 {
        if self.delay == 0 {
            return x;
        }
        // Read before writing, so a full delay of `DELAY_CAPACITY` reads the slot `x` is
        // about to take. Masked indices are in range: neither access is checked.
        let out = self
            .buf
            .get(self.head.wrapping_sub(self.delay) & RING_MASK)
            .copied()
            .unwrap_or(0.0);
        if let Some(slot) = self.buf.get_mut(self.head & RING_MASK) {
            *slot = x;
        }
        self.head = (self.head + 1) & RING_MASK;
        out
    }
}

/// One sensor channel with its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    params: SensorParams,
    lsb: f64,
    line: DelayLine,
    rng: Rng,
}

impl Sensor {
    /// A channel with parameters `params` and noise seed `seed`.
    pub fn new(params: SensorParams, seed: u64) -> Self {
        let lsb = if params.bits > 0 {
            2.0 * params.range / (1u64 << params.bits) as f64
        } else {
            0.0
        };
        Sensor {
            params,
            lsb,
            line: DelayLine::new(params.delay),
            rng: Rng::new(seed),
        }
    }

    /// The analog reading: the gain alone.
    #[inline]
    pub fn analog(&self, value: f64) -> f64 {
        self.params.gain * value
    }

    /// Sample `value` through gain, noise, ADC and delay.
    #[inline]
    pub fn sample(&mut self, value: f64) -> f64 {
        let mut y = self.params.gain * value;
        if self.params.noise_std > 0.0 {
            y += self.params.noise_std * self.rng.normal();
        }
        if self.params.bits > 0 {
            y = round(y.clamp(-self.params.range, self.params.range) / self.lsb) * self.lsb;
        }
        self.line.push(y)
    }
}
