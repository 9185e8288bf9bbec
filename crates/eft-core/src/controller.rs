//! The force controller and the velocity feedback correction (Figs. 8, 9, 11), per actuator.
//!
//! It sees only what a real controller sees: the command (known before the test) and the
//! measurements, and returns servovalve volts, so the same code can drive real hardware.

use crate::error::{Error, Field, non_negative, positive};
use crate::hydraulics::{Actuator, Valve};
use crate::math::{sgn, sqrt};

/// Which velocity feedback correction the controller adds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Correction {
    /// No correction: the paper's failing baseline.
    None,
    /// Linear (Fig. 9): `Vvfc = A v / (Kv Kc)`.
    Linear,
    /// Nonlinear (Fig. 11): `Vvfc = A v / (q_max Kc sqrt(1 - sgn(alpha) p_meas / ps))`.
    Nonlinear,
}

/// Where the correction's velocity comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VelocitySource {
    /// The velocity transducer, in real time.
    Measured,
    /// The expected velocity, computed before the test (the paper's "precorrected" command).
    Precorrected,
}

/// Controller settings and the controller's own model of its actuator and valve (which may
/// differ from the plant's to study mismatch).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerParams {
    /// Force calibration CF (V/N): `Vc = CF f_cmd`, `Vf = CF F`.
    pub cf: f64,
    /// Velocity feedback correction law.
    pub correction: Correction,
    /// Velocity used by the correction.
    pub velocity_source: VelocitySource,
    /// Predict the velocity across the hold and delay with the acceleration.
    pub prediction: bool,
    /// Feed the command forward through the inverse of the force-loop lag `a / (s + a)`,
    /// looking ahead across the hold and delay.
    pub feedforward: bool,
    /// Scale on the correction volts (1 = matched; 0.8 = 20 % low).
    pub correction_gain: f64,
    /// Assumed piston area A (m^2).
    pub area: f64,
    /// Assumed oil compressibility C12 (m^5/N), for the loop pole of the feedforward.
    pub compressibility: f64,
    /// Assumed valve flow gain Kv (m^3/s).
    pub flow_gain: f64,
    /// Assumed valve maximum flow q_max (m^3/s).
    pub q_max: f64,
    /// Assumed valve drive gain Kc (1/V).
    pub kc: f64,
    /// Assumed supply pressure ps (Pa).
    pub supply_pressure: f64,
    /// Floor on the root `sqrt(1 - sgn(alpha) p / ps)` of the nonlinear correction, which
    /// bounds its gain at `1 / min_root` times the linear one near the supply pressure.
    pub min_root: f64,
    /// How long after sampling the command volts act (s): hold and delay; set by the timing.
    pub command_lead: f64,
    /// How long after the velocity was measured the correction acts (s); set by the timing.
    pub velocity_lead: f64,
}

impl ControllerParams {
    /// A controller whose model matches `actuator` and `valve`, CF = 0.028 V/kN, with the
    /// given correction and everything else off.
    pub fn matched(actuator: &Actuator, valve: &Valve, correction: Correction) -> Self {
        ControllerParams {
            cf: 2.8e-5,
            correction,
            velocity_source: VelocitySource::Measured,
            prediction: false,
            feedforward: false,
            correction_gain: 1.0,
            area: actuator.area,
            compressibility: actuator.compressibility,
            flow_gain: valve.flow_gain,
            q_max: valve.q_max,
            kc: valve.drive.kc(),
            supply_pressure: actuator.supply_pressure,
            min_root: 0.1,
            command_lead: 0.0,
            velocity_lead: 0.0,
        }
    }

    /// Check the parameters of controller `i`.
    pub fn validate(&self, i: usize) -> Result<(), Error> {
        positive(Field::Calibration, i, self.cf)?;
        non_negative(Field::Correction, i, self.correction_gain)?;
        positive(Field::Area, i, self.area)?;
        positive(Field::Compressibility, i, self.compressibility)?;
        positive(Field::ValveFlow, i, self.flow_gain)?;
        positive(Field::ValveFlow, i, self.q_max)?;
        positive(Field::ValveDrive, i, self.kc)?;
        positive(Field::SupplyPressure, i, self.supply_pressure)?;
        if !(self.min_root > 0.0 && self.min_root <= 1.0) {
            return Err(Error::Invalid {
                field: Field::Correction,
                index: i,
                value: self.min_root,
                expected: "a root floor in (0, 1]",
            });
        }
        non_negative(Field::Correction, i, self.command_lead)?;
        non_negative(Field::Correction, i, self.velocity_lead)
    }

    /// The assumed force-loop pole `a = (A / C12) Kv Kc CF` (1/s).
    pub fn loop_pole(&self) -> f64 {
        self.area / self.compressibility * self.flow_gain * self.kc * self.cf
    }
}

/// What the controller reads in one evaluation, for one actuator (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ControllerInput {
    /// Command force f_cmd = -m ag (N).
    pub force_cmd: f64,
    /// Its time derivative (N/s), known from the command file.
    pub force_cmd_rate: f64,
    /// Expected velocity of the attached mass (m/s), for the precorrected source.
    pub expected_velocity: f64,
    /// Expected acceleration (m/s^2), to predict the expected velocity ahead.
    pub expected_acceleration: f64,
    /// Load-cell force (N).
    pub force: f64,
    /// LVDT displacement (m).
    pub displacement: f64,
    /// Velocity transducer (m/s).
    pub velocity: f64,
    /// Accelerometer (m/s^2).
    pub acceleration: f64,
}

/// The controller's volts for one actuator.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ControllerOutput {
    /// Command volts Vc = CF f (with the feedforward term when on).
    pub command_volts: f64,
    /// Velocity feedback correction volts Vvfc.
    pub correction_volts: f64,
    /// Feedback volts Vf = CF F.
    pub feedback_volts: f64,
    /// Servovalve command Ve = Vc + Vvfc - Vf.
    pub drive_volts: f64,
}

/// A validated controller with its derived constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller {
    params: ControllerParams,
    /// Lead applied to the command rate: hold/delay, plus 1/a with feedforward.
    rate_lead: f64,
    /// Linear correction gain `gain A / (Kv Kc)` (V per m/s).
    linear_gain: f64,
    /// Nonlinear correction gain at zero pressure `gain A / (q_max Kc)` (V per m/s).
    nonlinear_gain: f64,
    /// Lead applied to the velocity (s); zero without prediction.
    v_lead: f64,
    /// Lead applied to the expected velocity (s); zero without prediction.
    v_exp_lead: f64,
    min_root_sq: f64,
    inv_area: f64,
    inv_ps: f64,
}

impl Controller {
    /// Validate `params` and derive the constants used on every step.
    pub fn new(params: ControllerParams, index: usize) -> Result<Self, Error> {
        params.validate(index)?;
        Ok(Self::from_validated(params))
    }

    /// Derive the constants of parameters already validated.
    pub(crate) fn from_validated(params: ControllerParams) -> Self {
        let rate_lead = if params.feedforward {
            params.command_lead + 1.0 / params.loop_pole()
        } else {
            0.0
        };
        let (v_lead, v_exp_lead) = if params.prediction {
            (params.velocity_lead, params.command_lead)
        } else {
            (0.0, 0.0)
        };
        Controller {
            params,
            rate_lead,
            linear_gain: params.correction_gain * params.area / (params.flow_gain * params.kc),
            nonlinear_gain: params.correction_gain * params.area / (params.q_max * params.kc),
            v_lead,
            v_exp_lead,
            min_root_sq: params.min_root * params.min_root,
            inv_area: 1.0 / params.area,
            inv_ps: 1.0 / params.supply_pressure,
        }
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The velocity the correction acts on, predicted ahead when prediction is on.
    #[inline]
    fn correction_velocity(&self, inp: &ControllerInput) -> f64 {
        match self.params.velocity_source {
            VelocitySource::Measured => inp.velocity + self.v_lead * inp.acceleration,
            VelocitySource::Precorrected => {
                inp.expected_velocity + self.v_exp_lead * inp.expected_acceleration
            }
        }
    }

    /// Command and correction volts: the part a digital controller may send through a DAC.
    #[inline]
    pub fn reference(&self, inp: &ControllerInput) -> (f64, f64) {
        let cf = self.params.cf;
        let vc = cf * (inp.force_cmd + self.rate_lead * inp.force_cmd_rate);
        let vvfc = match self.params.correction {
            Correction::None => 0.0,
            Correction::Linear => self.linear_gain * self.correction_velocity(inp),
            Correction::Nonlinear => {
                let v = self.correction_velocity(inp);
                // The sign of alpha is taken from the linearly corrected drive, which does
                // not depend on the root being computed.
                let s = sgn(vc - cf * inp.force + self.linear_gain * v);
                let arg = 1.0 - s * inp.force * self.inv_area * self.inv_ps;
                self.nonlinear_gain * v / sqrt(arg.max(self.min_root_sq))
            }
        };
        (vc, vvfc)
    }

    /// Close the force loop around `reference` volts: `Ve = reference - CF F`.
    #[inline]
    pub fn force_loop(&self, reference: f64, force: f64) -> f64 {
        reference - self.params.cf * force
    }

    /// The whole controller: command, correction and force loop.
    #[inline]
    pub fn update(&self, inp: &ControllerInput) -> ControllerOutput {
        let (vc, vvfc) = self.reference(inp);
        let vf = self.params.cf * inp.force;
        ControllerOutput {
            command_volts: vc,
            correction_volts: vvfc,
            feedback_volts: vf,
            drive_volts: vc + vvfc - vf,
        }
    }
}
