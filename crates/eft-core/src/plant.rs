//! The plant: the structure with one servovalve-driven actuator on each mass.

use crate::error::Error;
use crate::hydraulics::{Actuator, FlowLaw, Hydraulics, Valve};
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

    /// The hydraulics of each actuator with its valve.
    pub fn hydraulics(&self) -> Hydraulics<N> {
        Hydraulics::new(&self.actuators, &self.valves)
    }

    /// Project hysteretic states back onto their yield surfaces after a step.
    #[inline]
    pub fn project(&self, s: &mut PlantState<N>) {
        for (z, story) in s.z.iter_mut().zip(self.structure.stories.iter()) {
            *z = story.law.project(*z);
        }
    }
}
