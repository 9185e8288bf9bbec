//! The integrated state of the plant: per mass x, v; per actuator p; per story z.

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

    /// The first non-finite entry, as (variable, index).
    pub fn first_non_finite(&self) -> Option<(crate::error::StateVar, usize)> {
        use crate::error::StateVar;
        let find = |a: &[f64; N]| a.iter().position(|v| !v.is_finite());
        find(&self.x)
            .map(|i| (StateVar::Displacement, i))
            .or_else(|| find(&self.v).map(|i| (StateVar::Velocity, i)))
            .or_else(|| find(&self.p).map(|i| (StateVar::Pressure, i)))
            .or_else(|| find(&self.z).map(|i| (StateVar::Hysteretic, i)))
    }
}

/// `y += h * x` elementwise.
#[inline]
pub(crate) fn axpy<const N: usize>(y: &mut [f64; N], h: f64, x: &[f64; N]) {
    for (yi, xi) in y.iter_mut().zip(x.iter()) {
        *yi += h * xi;
    }
}
