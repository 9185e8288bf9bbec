//! The integrated state of the plant: per mass x, v; per actuator p; per story z.

use crate::error::StateVar;
use crate::hydraulics::{Actuator, Valve};
use crate::interlock::Limits;

/// How many times its physical limit a state may reach before the run counts as diverged.
///
/// A thousand times the supply pressure, half the stroke or the no-load velocity is beyond
/// any servohydraulic test. The margin is wide on purpose: the linear flow law (eq. 14) has
/// no ceiling, so an overdriven valve with the interlocks off legitimately runs its
/// actuator at ten or twenty times the no-load velocity; only a growing instability gets
/// to a thousand, and it crosses the bound within a few e-foldings of the last sane value.
pub const DIVERGENCE_FACTOR: f64 = 1000.0;

/// Magnitudes of one actuator's state that no physical test reaches: the factor times its
/// physical interlock limits ([`Limits::physical`], see [`DIVERGENCE_FACTOR`]); beyond them, or at a non-finite value, the run has diverged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateBounds {
    /// Largest |x| (m): the factor times half the stroke `4 beta C12 / A`.
    pub displacement: f64,
    /// Largest |v| (m/s): the factor times the no-load velocity `q_max / A`.
    pub velocity: f64,
    /// Largest |p| (Pa): the factor times the supply pressure.
    pub pressure: f64,
}

impl StateBounds {
    /// The divergence bounds of an actuator driven by `valve`.
    pub fn of(actuator: &Actuator, valve: &Valve) -> Self {
        let physical = Limits::physical(actuator, valve);
        StateBounds {
            displacement: DIVERGENCE_FACTOR * physical.stroke,
            velocity: DIVERGENCE_FACTOR * physical.velocity,
            pressure: DIVERGENCE_FACTOR * physical.pressure,
        }
    }
}

/// A state entry beyond its divergence bound: which, where, its value and the bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutOfBounds {
    /// The state variable.
    pub var: StateVar,
    /// The mass, story or actuator index.
    pub index: usize,
    /// Its value (possibly NaN or infinite).
    pub value: f64,
    /// The bound it passed (infinite where only finiteness is required).
    pub bound: f64,
}

/// Plant state; all arrays are indexed by mass (= actuator = story below that mass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState<const N: usize> {
    /// Displacement relative to the ground (m).
    pub x: [f64; N],
    /// Velocity relative to the ground (m/s).
    pub v: [f64; N],
    /// Actuator load pressure (Pa); the actuator force is `A p`.
    pub p: [f64; N],
    /// Hysteretic variable of each story (m); zero for linear stories.
    pub z: [f64; N],
}

impl<const N: usize> Default for PlantState<N> {
    fn default() -> Self {
        Self::ZERO
    }
}

impl<const N: usize> PlantState<N> {
    /// The state at rest.
    pub const ZERO: Self = PlantState {
        x: [0.0; N],
        v: [0.0; N],
        p: [0.0; N],
        z: [0.0; N],
    };

    /// `self += h * d`.
    #[inline]
    pub fn add_scaled(&mut self, h: f64, d: &Self) {
        axpy(&mut self.x, h, &d.x);
        axpy(&mut self.v, h, &d.v);
        axpy(&mut self.p, h, &d.p);
        axpy(&mut self.z, h, &d.z);
    }

    /// The first entry that is non-finite or beyond its bound in `bounds` (x, v, p per
    /// actuator; the hysteretic variables need only be finite), in the order x, v, p, z.
    pub fn first_out_of_bounds(&self, bounds: &[StateBounds; N]) -> Option<OutOfBounds> {
        // The step path's check: one branch-free pass, false for NaN and infinities too
        // (every comparison with NaN is false); only a failing state takes the search below.
        let mut inside = true;
        for (i, b) in bounds.iter().enumerate() {
            inside &= (self.x[i].abs() <= b.displacement)
                & (self.v[i].abs() <= b.velocity)
                & (self.p[i].abs() <= b.pressure)
                & self.z[i].is_finite();
        }
        if inside {
            return None;
        }
        // Out of bounds: non-finite (the hysteretic bound is infinite), or beyond the bound.
        let find = |a: &[f64; N], var: StateVar, bound: fn(&StateBounds) -> f64| {
            a.iter()
                .zip(bounds.iter())
                .enumerate()
                .find_map(|(index, (&value, b))| {
                    let bound = bound(b);
                    (!value.is_finite() || value.abs() > bound).then_some(OutOfBounds {
                        var,
                        index,
                        value,
                        bound,
                    })
                })
        };
        find(&self.x, StateVar::Displacement, |b| b.displacement)
            .or_else(|| find(&self.v, StateVar::Velocity, |b| b.velocity))
            .or_else(|| find(&self.p, StateVar::Pressure, |b| b.pressure))
            .or_else(|| find(&self.z, StateVar::Hysteretic, |_| f64::INFINITY))
    }
}

/// `y += h * x` elementwise.
#[inline]
pub(crate) fn axpy<const N: usize>(y: &mut [f64; N], h: f64, x: &[f64; N]) {
    for (yi, xi) in y.iter_mut().zip(x.iter()) {
        *yi += h * xi;
    }
}
