//! Interlocks: limits on force, stroke, velocity, spool and pressure, and the trip record.

use crate::error::{Error, Field};
use crate::hydraulics::{Actuator, Valve};

/// The quantity whose limit tripped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// Actuator force |A p| (N).
    Force,
    /// Piston displacement |x| from mid-stroke (m).
    Stroke,
    /// Piston velocity |v| (m/s).
    Velocity,
    /// Spool opening |alpha|.
    Spool,
    /// Load pressure |p| (Pa).
    Pressure,
}

/// Limits of one actuator; `f64::INFINITY` switches a limit off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest |force| (N).
    pub force: f64,
    /// Largest |displacement| from mid-stroke (m).
    pub stroke: f64,
    /// Largest |velocity| (m/s).
    pub velocity: f64,
    /// Largest |spool opening|.
    pub spool: f64,
    /// Largest |load pressure| (Pa).
    pub pressure: f64,
    /// Load assistance of the velocity limit (1/Pa): the limit at load pressure p is
    /// `velocity * sqrt(1 + |p| * velocity_assist)`. A nonlinear valve (eq. 13) delivers
    /// `q_max sqrt(1 - sgn(alpha) p / ps)`, up to `q_max sqrt(1 + |p| / ps)` when the load
    /// assists the motion, so its physical limit has `1 / ps` here; 0 = a fixed limit.
    pub velocity_assist: f64,
}

impl Limits {
    /// Every limit off.
    pub const NONE: Limits = Limits {
        force: f64::INFINITY,
        stroke: f64::INFINITY,
        velocity: f64::INFINITY,
        spool: f64::INFINITY,
        pressure: f64::INFINITY,
        velocity_assist: 0.0,
    };

    /// The physical limits of an actuator and valve: force A ps, half the stroke
    /// (4 beta C12 / A), the velocity the valve can deliver (q_max / A at no load, times
    /// sqrt(1 + |p| / ps) for a nonlinear valve under an assisting load), full spool
    /// opening, supply pressure.
    pub fn physical(actuator: &Actuator, valve: &Valve) -> Self {
        Limits {
            force: actuator.force_capacity(),
            stroke: 0.5 * actuator.stroke(),
            velocity: valve.q_max / actuator.area,
            spool: 1.0,
            pressure: actuator.supply_pressure,
            velocity_assist: match valve.law {
                crate::FlowLaw::Nonlinear => 1.0 / actuator.supply_pressure,
                crate::FlowLaw::Linear => 0.0,
            },
        }
    }

    /// Whether `v` exceeds the velocity limit at load pressure `p` (NaN does): squares
    /// instead of [`Limits::velocity_at`]'s root, to keep a square root off the step path.
    #[inline]
    fn over_velocity(&self, v: f64, p: f64) -> bool {
        if self.velocity_assist > 0.0 {
            let limit2 = self.velocity * self.velocity;
            v.is_nan() || v * v > limit2 * (1.0 + libm::fabs(p) * self.velocity_assist)
        } else {
            v.is_nan() || v.abs() > self.velocity
        }
    }

    /// The velocity limit at load pressure `p` (m/s).
    #[inline]
    pub fn velocity_at(&self, p: f64) -> f64 {
        if self.velocity_assist > 0.0 {
            self.velocity * libm::sqrt(1.0 + libm::fabs(p) * self.velocity_assist)
        } else {
            self.velocity
        }
    }

    /// Check that every limit is positive (infinite allowed).
    pub fn validate(&self, i: usize) -> Result<(), Error> {
        for v in [
            self.force,
            self.stroke,
            self.velocity,
            self.spool,
            self.pressure,
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(Error::Invalid {
                    field: Field::Interlock,
                    index: i,
                    value: v,
                    expected: "a limit > 0 (infinity to switch it off)",
                });
            }
        }
        if !(self.velocity_assist.is_finite() && self.velocity_assist >= 0.0) {
            return Err(Error::Invalid {
                field: Field::Interlock,
                index: i,
                value: self.velocity_assist,
                expected: "a velocity assist >= 0 (1/Pa)",
            });
        }
        Ok(())
    }

    /// Whether `(force, x, v, alpha, p)` is within every limit ([`Limits::check`] is
    /// `None`), without a branch per limit: a comparison with NaN is false, so a NaN is
    /// outside. Where the velocity's `<=` differs from [`Limits::check`]'s (a NaN limit
    /// from a NaN `p`), `p` itself is outside.
    #[inline(always)]
    pub fn within(&self, force: f64, x: f64, v: f64, alpha: f64, p: f64) -> bool {
        let within = |value: f64, limit: f64| value.abs() <= limit;
        let velocity_within = if self.velocity_assist > 0.0 {
            v * v <= self.velocity * self.velocity * (1.0 + libm::fabs(p) * self.velocity_assist)
        } else {
            within(v, self.velocity)
        };
        within(force, self.force)
            & within(x, self.stroke)
            & velocity_within
            & within(alpha, self.spool)
            & within(p, self.pressure)
    }

    /// The first limit that `(force, x, v, alpha, p)` exceeds, with its value.
    #[inline]
    pub fn check(&self, force: f64, x: f64, v: f64, alpha: f64, p: f64) -> Option<(Limit, f64)> {
        if self.within(force, x, v, alpha, p) {
            None
        } else {
            self.first_exceeded(force, x, v, alpha, p)
        }
    }

    /// [`Limits::check`] once some limit is exceeded: which one comes first, in order.
    #[cold]
    #[inline(never)]
    fn first_exceeded(
        &self,
        force: f64,
        x: f64,
        v: f64,
        alpha: f64,
        p: f64,
    ) -> Option<(Limit, f64)> {
        // A NaN also trips.
        let over = |value: f64, limit: f64| value.is_nan() || value.abs() > limit;
        if over(force, self.force) {
            Some((Limit::Force, force))
        } else if over(x, self.stroke) {
            Some((Limit::Stroke, x))
        } else if self.over_velocity(v, p) {
            Some((Limit::Velocity, v))
        } else if over(alpha, self.spool) {
            Some((Limit::Spool, alpha))
        } else if over(p, self.pressure) {
            Some((Limit::Pressure, p))
        } else {
            None
        }
    }

    /// The threshold of `limit` at load pressure `p` (only the velocity limit depends on it).
    pub fn threshold(&self, limit: Limit, p: f64) -> f64 {
        match limit {
            Limit::Force => self.force,
            Limit::Stroke => self.stroke,
            Limit::Velocity => self.velocity_at(p),
            Limit::Spool => self.spool,
            Limit::Pressure => self.pressure,
        }
    }
}

/// What the valves do once an interlock trips.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shutdown {
    /// Every valve closes at once (zero drive volts from the trip's period on).
    Close,
    /// Each valve's drive ramps linearly from its value at the trip to zero over `seconds`,
    /// held over each controller period.
    Ramp {
        /// Ramp-down time (s).
        seconds: f64,
    },
}

impl Shutdown {
    /// The share of the drive at the trip still applied `elapsed` seconds after it.
    #[inline]
    pub fn remaining(&self, elapsed: f64) -> f64 {
        match *self {
            Shutdown::Close => 0.0,
            Shutdown::Ramp { seconds } => (1.0 - elapsed / seconds).clamp(0.0, 1.0),
        }
    }

    /// Check that a ramp's time is finite and positive.
    pub fn validate(&self) -> Result<(), Error> {
        match *self {
            Shutdown::Close => Ok(()),
            Shutdown::Ramp { seconds } => crate::error::positive(Field::Shutdown, 0, seconds),
        }
    }
}

/// A tripped interlock: which limit, on which actuator, when, and the value that tripped it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trip {
    /// The limit.
    pub limit: Limit,
    /// The actuator (0-based).
    pub actuator: usize,
    /// Simulation time of the trip (s).
    pub time: f64,
    /// The value that exceeded the limit.
    pub value: f64,
    /// The limit's threshold.
    pub threshold: f64,
}
