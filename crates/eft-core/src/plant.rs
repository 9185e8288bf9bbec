//! The plant: the structure with one servovalve-driven actuator on each mass.

use crate::error::Error;
use crate::hydraulics::{Actuator, FlowLaw, Valve};
use crate::state::PlantState;
use crate::structure::Structure;

/// Structure, actuators and valves (actuator `i` pushes mass `i`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant<const N: usize> {
    /// The specimen.
    pub structure: Structure<N>,
    /// One actuator per mass.
    pub actuators: [Actuator; N],
    /// One servovalve per actuator.
    pub valves: [Valve; N],
}

impl<const N: usize> Plant<N> {
    /// Check every parameter.
    pub fn validate(&self) -> Result<(), Error> {
        self.structure.validate()?;
        for (i, (a, v)) in self.actuators.iter().zip(self.valves.iter()).enumerate() {
            a.validate(i)?;
            v.validate(i)?;
        }
        Ok(())
    }

    /// True when the plant is linear in state and drive (linear flow, linear stories).
    pub fn is_linear(&self) -> bool {
        self.structure.is_linear() && self.valves.iter().all(|v| v.law == FlowLaw::Linear)
    }

    /// Actuator forces `A p` (N).
    #[inline]
    pub fn forces(&self, s: &PlantState<N>) -> [f64; N] {
        let mut f = [0.0; N];
        for ((fi, a), p) in f.iter_mut().zip(self.actuators.iter()).zip(s.p.iter()) {
            *fi = a.area * p;
        }
        f
    }

    /// Mechanical part of the derivative: `x' = v`, `v'`, `z'`; returns the forces used.
    #[inline]
    pub fn mechanics(&self, s: &PlantState<N>, out: &mut PlantState<N>) -> [f64; N] {
        let f = self.forces(s);
        out.x = s.v;
        self.structure
            .accelerations(&s.x, &s.v, &s.z, &f, &mut out.v, &mut out.z);
        f
    }

    /// Spool opening and flow of actuator `i`'s valve under error volts `ve`.
    #[inline]
    pub fn valve_flow(&self, i: usize, ve: f64, p: f64) -> (f64, f64) {
        match (self.valves.get(i), self.actuators.get(i)) {
            (Some(valve), Some(act)) => {
                let alpha = valve.opening(ve);
                (alpha, valve.flow(alpha, p, act.supply_pressure))
            }
            _ => (0.0, 0.0),
        }
    }

    /// Project hysteretic states back onto their yield surfaces after a step.
    #[inline]
    pub fn project(&self, s: &mut PlantState<N>) {
        for (z, story) in s.z.iter_mut().zip(self.structure.stories.iter()) {
            *z = story.law.project(*z);
        }
    }
}
