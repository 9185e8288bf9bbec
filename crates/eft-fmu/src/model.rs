//! What each FMU computes between communication points: the plant under held volts
//! ([`eft_core::HeldPlant`]) and the controller alone ([`eft_core::Config::controller`]),
//! built once from the parameters and stepped without allocating.

use eft_core::sensors::{DELAY_CAPACITY, DelayLine};
use eft_core::{
    Controller, ControllerInput, Error, Field, HeldPlant, Timing, Trip, VelocitySource,
};

use crate::params::{Flat, Kind, config, holds_reference};
use crate::variables::*;

/// The parameters a core field may come from, to name them in an error.
fn field_params(field: Field) -> &'static str {
    match field {
        Field::Mass => "structure.mass, command.mass or controller.model_mass",
        Field::StoryStiffness => "structure.stiffness or controller.model_stiffness",
        Field::StoryDamping => "structure.damping or controller.model_damping",
        Field::Rayleigh => "structure.rayleigh_*",
        Field::Hysteresis => "structure.post_yield_ratio, yield_drift, exponent or beta_share",
        Field::Area => "actuator.area or controller.area",
        Field::Compressibility => "actuator.compressibility or controller.compressibility",
        Field::Leakage => "actuator.leakage",
        Field::SupplyPressure => "actuator.supply_pressure or controller.supply_pressure",
        Field::BulkModulus => "actuator.bulk_modulus",
        Field::ReliefPressure => "actuator.relief_pressure",
        Field::Shutdown => "limits.ramp_down_s",
        Field::ValveDrive => "valve.kd, gain1, gain2, ksp, r_ohm or controller.kc",
        Field::ValveFlow => {
            "valve.q_max, valve.flow_gain, controller.q_max or controller.flow_gain"
        }
        Field::ValvePressureCoefficient => "valve.pressure_coeff",
        Field::Calibration => "controller.cf",
        Field::Correction => "controller.correction_gain or controller.min_root",
        Field::Rate => "clock.rate_hz or clock.timing",
        Field::Substeps => "clock.substeps",
        Field::Delay => "clock.delay_periods",
        Field::ForceLoop => "clock.force_loop_multiple",
        Field::Sensor => "sensors.*",
        Field::Interlock => "limits.*",
        Field::Record | Field::Buffer => "the inputs",
    }
}

/// A core error at build time, naming the parameters it is about.
pub(crate) fn build_error(e: Error) -> String {
    match e {
        Error::Invalid { field, .. } => format!("{e} (parameter {})", field_params(field)),
        _ => e.to_string(),
    }
}

/// The plant FMU's state: the held plant and its outputs at the current time.
#[derive(Clone, Debug)]
pub(crate) struct PlantModel {
    plant: HeldPlant<1>,
    /// Outputs by value reference (`P_FORCE` to `P_SENSOR_ACCELERATION`).
    out: [f64; 10],
    /// Whether the trip has been reported.
    trip_reported: bool,
}

impl PlantModel {
    pub(crate) fn new(flat: &Flat) -> Result<Self, String> {
        let plant = HeldPlant::new(&config(flat)?).map_err(build_error)?;
        let mut m = PlantModel {
            plant,
            out: [0.0; 10],
            trip_reported: false,
        };
        m.refresh();
        Ok(m)
    }

    /// The outputs at the current state and readings.
    fn refresh(&mut self) {
        let s = self.plant.state();
        let (force, acc) = self.plant.forces_and_accelerations();
        let r = self.plant.readings();
        self.out = [
            0.0,
            force[0],
            s.x[0],
            s.v[0],
            acc[0],
            s.p[0],
            r.force[0],
            r.displacement[0],
            r.velocity[0],
            r.acceleration[0],
        ];
    }

    /// Output `vr` (Real).
    pub(crate) fn real(&self, vr: u32) -> Option<f64> {
        match vr {
            P_FORCE..=P_SENSOR_ACCELERATION => self.out.get(vr as usize).copied(),
            _ => None,
        }
    }

    /// Whether an interlock has tripped.
    pub(crate) fn tripped(&self) -> bool {
        self.plant.trip().is_some()
    }

    /// One controller period under `volts`; a trip not reported before is returned once.
    pub(crate) fn step(&mut self, volts: f64) -> Result<Option<Trip>, Error> {
        let result = self.plant.step(&[volts]);
        self.refresh();
        result?;
        match self.plant.trip() {
            Some(t) if !self.trip_reported => {
                self.trip_reported = true;
                Ok(Some(*t))
            }
            _ => Ok(None),
        }
    }

    /// Periods taken.
    pub(crate) fn steps(&self) -> u64 {
        self.plant.steps()
    }

    /// The controller period (s).
    pub(crate) fn period(&self) -> f64 {
        self.plant.period()
    }
}

/// The controller FMU's state: the controller alone, the part of the computation delay its
/// hold adds after the communication step's own period, and the output.
#[derive(Clone, Debug)]
pub(crate) struct ControllerModel {
    /// The controller as of the last step (its predictor's history).
    ctrl: Controller,
    /// `delay - 1` periods: the output computed at a step is on the output one
    /// communication step later, which is one period of the delay.
    line: DelayLine,
    /// The computation delay (periods); 0 puts this instant's result on the output now.
    delay: usize,
    /// The hold carries `Vc + Vvfc` (the plant closes the force loop), not `Ve`.
    reference: bool,
    /// Whether the window inputs are read.
    look_ahead: bool,
    /// Mass of the command `f_cmd = -m ag` (kg).
    mass: f64,
    /// The held output (delay >= 1).
    output: f64,
    period: f64,
    steps: u64,
}

impl ControllerModel {
    pub(crate) fn new(flat: &Flat) -> Result<Self, String> {
        let config = config(flat)?;
        let clock = &config.clock;
        if clock.timing == Timing::Analog {
            return Err(
                "clock.timing: analog timing has no sampling to co-simulate; use \
                        digital or mixed"
                    .into(),
            );
        }
        if !(clock.rate.is_finite() && clock.rate > 0.0) {
            return Err(format!(
                "clock.rate_hz: {} (expected a rate > 0 Hz)",
                clock.rate
            ));
        }
        if clock.delay > DELAY_CAPACITY {
            return Err(format!(
                "clock.delay_periods: {} (expected at most {DELAY_CAPACITY})",
                clock.delay
            ));
        }
        let m = clock.force_loop_multiple;
        if m == 0
            || m > eft_core::sim::MAX_FORCE_LOOP_MULTIPLE
            || (m > 1 && clock.timing != Timing::Digital)
        {
            return Err(format!(
                "clock.force_loop_multiple: {m} (expected 1 to 64, and 1 unless the timing is digital)"
            ));
        }
        if config.controllers[0].velocity_source == VelocitySource::Precorrected {
            return Err(
                "controller.velocity_source: the precorrected velocity needs the \
                        expected response of the whole record, which the FMU does not have; \
                        use measured"
                    .into(),
            );
        }
        if !(flat.command_mass.is_finite() && flat.command_mass > 0.0) {
            return Err(format!(
                "command.mass: {} (expected a finite mass > 0 kg)",
                flat.command_mass
            ));
        }
        let ctrl = config.controller(0).map_err(build_error)?;
        Ok(ControllerModel {
            look_ahead: ctrl.uses_look_ahead(),
            ctrl,
            line: DelayLine::new(clock.delay.saturating_sub(1)),
            delay: clock.delay,
            reference: holds_reference(flat),
            mass: flat.command_mass,
            output: 0.0,
            period: 1.0 / clock.rate,
            steps: 0,
        })
    }

    /// The controller's input from the FMU's inputs (by value reference).
    fn input(&self, io: &[f64; IO_SLOTS]) -> ControllerInput {
        let f = |vr: u32| -self.mass * io[vr as usize];
        let force_cmd = f(C_GROUND);
        ControllerInput {
            force_cmd,
            // Read only by analog timing, which the FMU refuses: sampled timings take the
            // command's rate from the window (the secant to its end).
            force_cmd_rate: 0.0,
            force: io[C_SENSOR_FORCE as usize],
            displacement: io[C_SENSOR_DISPLACEMENT as usize],
            velocity: io[C_SENSOR_VELOCITY as usize],
            acceleration: io[C_SENSOR_ACCELERATION as usize],
            window_force_cmd: if self.look_ahead {
                [f(C_GROUND_S1), f(C_GROUND_S2)]
            } else {
                [force_cmd; 2]
            },
            ..ControllerInput::default()
        }
    }

    /// The volts `ctrl` sends to its hold for `inp` (advancing its predictor).
    fn volts(ctrl: &mut Controller, inp: &ControllerInput, reference: bool) -> f64 {
        if reference {
            let (vc, vvfc) = ctrl.reference(inp);
            vc + vvfc
        } else {
            ctrl.update(inp).drive_volts
        }
    }

    /// The output now: the held volts, or with no computation delay the volts of this
    /// instant's inputs (from a copy, so that reading does not advance the predictor).
    pub(crate) fn output(&self, io: &[f64; IO_SLOTS]) -> f64 {
        if self.delay == 0 {
            let mut ctrl = self.ctrl;
            Self::volts(&mut ctrl, &self.input(io), self.reference)
        } else {
            self.output
        }
    }

    /// The first input that is not finite, if any (the step refuses it).
    pub(crate) fn bad_input(&self, io: &[f64; IO_SLOTS]) -> Option<(u32, f64)> {
        let window: &[u32] = if self.look_ahead {
            &[C_GROUND_S1, C_GROUND_S2]
        } else {
            &[]
        };
        [
            C_SENSOR_FORCE,
            C_SENSOR_DISPLACEMENT,
            C_SENSOR_VELOCITY,
            C_SENSOR_ACCELERATION,
            C_GROUND,
        ]
        .iter()
        .chain(window)
        .map(|&vr| (vr, io[vr as usize]))
        .find(|(_, v)| !v.is_finite())
    }

    /// Sample the inputs and advance one controller period.
    pub(crate) fn step(&mut self, io: &[f64; IO_SLOTS]) {
        let inp = self.input(io);
        let v = Self::volts(&mut self.ctrl, &inp, self.reference);
        if self.delay > 0 {
            self.output = self.line.push(v);
        }
        self.steps += 1;
    }

    /// The window `(s1, s2)` and whether it is read.
    pub(crate) fn window(&self) -> ((f64, f64), bool) {
        (self.ctrl.window(), self.look_ahead)
    }

    /// Periods taken.
    pub(crate) fn steps(&self) -> u64 {
        self.steps
    }

    /// The controller period (s).
    pub(crate) fn period(&self) -> f64 {
        self.period
    }
}

/// Slots of the inputs and outputs kept by value reference (0 to 10).
pub(crate) const IO_SLOTS: usize = 11;

/// Either FMU's model (inside the boxed instance, so the size difference costs one
/// instance a few kB, not a copy).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub(crate) enum Model {
    /// The plant.
    Plant(PlantModel),
    /// The controller.
    Controller(ControllerModel),
}

impl Model {
    /// Build the model of `kind` from `flat`; the error names what is wrong.
    pub(crate) fn new(kind: Kind, flat: &Flat) -> Result<Self, String> {
        Ok(match kind {
            Kind::Plant => Model::Plant(PlantModel::new(flat)?),
            Kind::Controller => Model::Controller(ControllerModel::new(flat)?),
        })
    }

    /// Periods taken.
    pub(crate) fn steps(&self) -> u64 {
        match self {
            Model::Plant(p) => p.steps(),
            Model::Controller(c) => c.steps(),
        }
    }

    /// The controller period (s): the communication step.
    pub(crate) fn period(&self) -> f64 {
        match self {
            Model::Plant(p) => p.period(),
            Model::Controller(c) => c.period(),
        }
    }
}
