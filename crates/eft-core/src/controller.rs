//! The force controller and the velocity feedback correction (Figs. 8, 9, 11), per actuator.
//!
//! It sees only what a real controller sees: the command (known before the test) and the
//! measurements, and returns servovalve volts, so the same code can drive real hardware.

use crate::compensation::{Feedforward, Lead, MassModel, Prediction, Predictor};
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

impl Correction {
    /// The correction that matches a valve's flow law: nonlinear for eq. 13, linear
    /// otherwise.
    pub const fn matching(law: crate::hydraulics::FlowLaw) -> Correction {
        match law {
            crate::hydraulics::FlowLaw::Linear => Correction::Linear,
            crate::hydraulics::FlowLaw::Nonlinear => Correction::Nonlinear,
        }
    }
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
    /// How the measured velocity is carried across the hold and delay.
    pub prediction: Prediction,
    /// Feed the command forward through the inverse of the force loop, with the command's
    /// known future values over the window where the output acts (the law depends on the
    /// timing; see `docs/compensation.md`).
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
    /// The controller's model of the structure at its mass, for the second-order, model
    /// and adaptive predictions.
    pub model: MassModel,
    /// Where the output acts; set from the clock by [`crate::Config::controller`].
    pub lead: Lead,
}

impl ControllerParams {
    /// A controller whose model matches `actuator` and `valve`, CF = 0.028 V/kN, with the
    /// given correction and everything else off.
    pub fn matched(actuator: &Actuator, valve: &Valve, correction: Correction) -> Self {
        ControllerParams {
            cf: 2.8e-5,
            correction,
            velocity_source: VelocitySource::Measured,
            prediction: Prediction::None,
            feedforward: false,
            correction_gain: 1.0,
            area: actuator.area,
            compressibility: actuator.compressibility,
            flow_gain: valve.flow_gain,
            q_max: valve.q_max,
            kc: valve.drive.kc(),
            supply_pressure: actuator.supply_pressure,
            min_root: 0.1,
            model: MassModel::default(),
            lead: Lead::ANALOG,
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
        let l = &self.lead;
        non_negative(Field::Rate, i, l.period)?;
        non_negative(Field::Sensor, i, l.velocity_delay)?;
        if l.force_loop_multiple == 0 {
            return Err(Error::Invalid {
                field: Field::ForceLoop,
                index: i,
                value: 0.0,
                expected: "at least one force-loop period per controller period",
            });
        }
        if self.prediction.needs_model() {
            let m = &self.model;
            positive(Field::Mass, i, m.mass)?;
            non_negative(Field::StoryStiffness, i, m.stiffness)?;
            non_negative(Field::StoryDamping, i, m.damping)?;
        }
        Ok(())
    }

    /// The assumed force-loop pole `a = (A / C12) Kv Kc CF` (1/s).
    pub fn loop_pole(&self) -> f64 {
        crate::hydraulics::loop_pole(
            self.area,
            self.compressibility,
            self.flow_gain,
            self.kc,
            self.cf,
        )
    }
}

/// What the controller reads in one evaluation, for one actuator (SI units).
// `repr(C)`: the C ABI's `EftControllerInput` has this layout (eft-capi asserts it), so
// `eft_controller_update` hands the caller's struct to `update` without copying it.
#[repr(C)]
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
    /// Command force at the start and end of the window where this sample's output acts,
    /// `f(t + s1)` and `f(t + s2)` with `(s1, s2) =` [`Controller::window`] (N); known
    /// before the test, so exact.
    pub window_force_cmd: [f64; 2],
    /// Mean expected velocity over that window (m/s), for the precorrected source.
    pub window_expected_velocity: f64,
}

impl ControllerInput {
    /// This input with the look-ahead of actuator `i` taken from the command sampled at the
    /// window's ends, `[f(t + s1), f(t + s2)]` ([`Controller::window`]). The expected
    /// velocity is taken as linear over the window, so its mean is the mean of the ends.
    #[inline]
    pub fn looking_ahead<const N: usize>(
        mut self,
        window: &[crate::command::CommandSample<N>; 2],
        i: usize,
    ) -> Self {
        let [w1, w2] = window;
        if let (Some(f1), Some(f2), Some(v1), Some(v2)) = (
            w1.force.get(i),
            w2.force.get(i),
            w1.velocity.get(i),
            w2.velocity.get(i),
        ) {
            self.window_force_cmd = [*f1, *f2];
            self.window_expected_velocity = 0.5 * (v1 + v2);
        }
        self
    }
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

/// A validated controller with its derived constants and the state of its predictor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller {
    params: ControllerParams,
    /// How the command volts are formed from the command and its look-ahead.
    feedforward: Feedforward,
    /// The velocity across the lead (stateful for the polynomial and adaptive choices).
    predictor: Predictor,
    /// Whether the output is sampled and held (it then acts over a window ahead).
    sampled: bool,
    /// `1 / s2`, the window end's reciprocal (0 in analog timing).
    inv_horizon: f64,
    /// `(1, k, c) / m` of the controller's model (zeros without one), for the jerk.
    jerk_coeffs: [f64; 3],
    /// Linear correction gain `gain A / (Kv Kc)` (V per m/s).
    linear_gain: f64,
    /// Nonlinear correction gain at zero pressure `gain A / (q_max Kc)` (V per m/s).
    nonlinear_gain: f64,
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
        let lead = params.lead;
        let (_, s2) = lead.window();
        let sampled = s2 > 0.0;
        // Analog: no window to predict across.
        let prediction = if sampled {
            params.prediction
        } else {
            Prediction::None
        };
        Controller {
            params,
            feedforward: Feedforward::new(
                params.feedforward,
                &lead,
                params.loop_pole(),
                params.area * params.area / params.compressibility,
            ),
            predictor: Predictor::new(
                prediction,
                &lead,
                &params.model,
                params.loop_pole(),
                params.area * params.area / params.compressibility,
            ),
            sampled,
            inv_horizon: if sampled { 1.0 / s2 } else { 0.0 },
            jerk_coeffs: if params.model.mass > 0.0 {
                let m = &params.model;
                [1.0 / m.mass, m.stiffness / m.mass, m.damping / m.mass]
            } else {
                [0.0; 3]
            },
            linear_gain: params.correction_gain * params.area / (params.flow_gain * params.kc),
            nonlinear_gain: params.correction_gain * params.area / (params.q_max * params.kc),
            min_root_sq: params.min_root * params.min_root,
            inv_area: 1.0 / params.area,
            inv_ps: 1.0 / params.supply_pressure,
        }
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The window `(s1, s2)` (s after a sample) where its output acts: where the caller
    /// samples the command for [`ControllerInput::window_force_cmd`].
    pub fn window(&self) -> (f64, f64) {
        self.params.lead.window()
    }

    /// Whether it reads the command's look-ahead ([`ControllerInput::window_force_cmd`] and
    /// the window's expected velocity): with the feedforward, a predictor that uses the
    /// command's rate, or a predicted precorrected velocity. A caller may skip sampling the
    /// command ahead when it does not.
    pub fn uses_look_ahead(&self) -> bool {
        let p = &self.params;
        self.sampled
            && (p.feedforward
                || p.prediction.needs_model()
                || (p.velocity_source == VelocitySource::Precorrected
                    && p.prediction != Prediction::None))
    }

    /// Forget the predictor's history (the adaptive fit starts again from the model).
    pub fn reset(&mut self) {
        self.predictor.reset();
    }

    /// The adaptive predictor's coefficients on `(v, tau a, w f' / m)` (about 1, 1, 1 at
    /// its start from a matched model). Other predictors report that start, unused.
    pub fn adaptive_coefficients(&self) -> [f64; 3] {
        self.predictor.coefficients()
    }

    /// The box `(low, high)` the adaptive coefficients stay in (see
    /// `docs/compensation.md`).
    pub fn adaptive_box(&self) -> ([f64; 3], [f64; 3]) {
        self.predictor.coefficient_box()
    }

    /// Set the adaptive coefficients, clamped to their box: for analysing the loop at any
    /// point the fit may reach.
    pub fn set_adaptive_coefficients(&mut self, theta: [f64; 3]) {
        self.predictor.set_coefficients(theta);
    }

    /// The command rate the predictors use: the secant of the known command from now to
    /// the window's end (the rate itself in analog timing).
    #[inline]
    fn horizon_rate(&self, inp: &ControllerInput) -> f64 {
        if self.sampled {
            (inp.window_force_cmd[1] - inp.force_cmd) * self.inv_horizon
        } else {
            inp.force_cmd_rate
        }
    }

    /// The jerk of the mass from the controller's model and the known command rate,
    /// `(f' - k v - c a) / m`; zero without a model.
    #[inline]
    fn jerk(&self, inp: &ControllerInput) -> f64 {
        let [inv_m, k, c] = self.jerk_coeffs;
        self.horizon_rate(inp) * inv_m - k * inp.velocity - c * inp.acceleration
    }

    /// The velocity the correction acts on at this sample: predicted across the lead by
    /// the configured predictor (advancing its state), or the precorrected one.
    #[inline]
    pub fn correction_velocity(&mut self, inp: &ControllerInput) -> f64 {
        let rate = self.horizon_rate(inp);
        match self.params.velocity_source {
            VelocitySource::Measured => {
                self.predictor
                    .predict(inp.velocity, inp.acceleration, inp.displacement, rate)
            }
            VelocitySource::Precorrected => {
                if self.sampled && self.params.prediction != Prediction::None {
                    inp.window_expected_velocity
                } else {
                    inp.expected_velocity
                }
            }
        }
    }

    /// Command and correction volts for correction velocity `v` (no state is touched).
    // Always inline: called, it needs its input spilled to memory field by field.
    #[inline(always)]
    pub fn reference_at(&self, inp: &ControllerInput, v: f64) -> (f64, f64) {
        let cf = self.params.cf;
        let jerk = self.jerk(inp);
        let command = |slow: f64| {
            cf * self.feedforward.force(
                inp.force_cmd,
                inp.force_cmd_rate,
                inp.window_force_cmd,
                inp.acceleration,
                jerk,
                slow,
            )
        };
        match self.params.correction {
            Correction::None => (command(1.0), 0.0),
            Correction::Linear => (command(1.0), self.linear_gain * v),
            Correction::Nonlinear => {
                // The sign of alpha is taken from the linearly corrected drive, which does
                // not depend on the root being computed.
                let s = sgn(command(1.0) - cf * inp.force + self.linear_gain * v);
                let arg = 1.0 - s * inp.force * self.inv_area * self.inv_ps;
                let root = sqrt(arg.max(self.min_root_sq));
                // Eq. 13's root slows the force loop as it slows the flow: the
                // feedforward's lead grows by the same factor the correction does.
                (command(1.0 / root), self.nonlinear_gain * v / root)
            }
        }
    }

    /// Command and correction volts of one sample: the part a digital controller may send
    /// through a DAC. Advances the predictor.
    #[inline]
    pub fn reference(&mut self, inp: &ControllerInput) -> (f64, f64) {
        let v = self.correction_velocity(inp);
        self.reference_at(inp, v)
    }

    /// Close the force loop around `reference` volts: `Ve = reference - CF F`.
    #[inline]
    pub fn force_loop(&self, reference: f64, force: f64) -> f64 {
        reference - self.params.cf * force
    }

    /// The whole controller at one sample: command, correction and force loop. Advances
    /// the predictor.
    #[inline(always)]
    pub fn update(&mut self, inp: &ControllerInput) -> ControllerOutput {
        let v = self.correction_velocity(inp);
        self.output_at(inp, v)
    }

    /// The whole controller evaluated continuously (analog timing): the velocity as
    /// measured (or expected), no state touched.
    #[inline]
    pub fn continuous(&self, inp: &ControllerInput) -> ControllerOutput {
        let v = match self.params.velocity_source {
            VelocitySource::Measured => inp.velocity,
            VelocitySource::Precorrected => inp.expected_velocity,
        };
        self.output_at(inp, v)
    }

    #[inline]
    fn output_at(&self, inp: &ControllerInput, v: f64) -> ControllerOutput {
        let (vc, vvfc) = self.reference_at(inp, v);
        let vf = self.params.cf * inp.force;
        ControllerOutput {
            command_volts: vc,
            correction_volts: vvfc,
            feedback_volts: vf,
            drive_volts: vc + vvfc - vf,
        }
    }
}
