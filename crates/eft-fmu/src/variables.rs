//! The inputs and outputs of each FMU, with their value references, and the SI units the
//! modelDescription.xml declares. Parameters take the value references from
//! [`PARAM_BASE`] on, in the order of [`crate::params::params`].

use crate::params::{Flat, Kind, holds_reference};

/// The first parameter's value reference.
pub const PARAM_BASE: u32 = 1000;

/// Plant input: the volts held over the step (valve drive, or the force loop's reference).
pub const P_VOLTS: u32 = 0;
/// Plant output: actuator force A p (N).
pub const P_FORCE: u32 = 1;
/// Plant output: displacement of the mass (m).
pub const P_DISPLACEMENT: u32 = 2;
/// Plant output: velocity (m/s).
pub const P_VELOCITY: u32 = 3;
/// Plant output: acceleration (m/s^2).
pub const P_ACCELERATION: u32 = 4;
/// Plant output: load pressure (Pa).
pub const P_PRESSURE: u32 = 5;
/// Plant output: the load cell's reading (N).
pub const P_SENSOR_FORCE: u32 = 6;
/// Plant output: the LVDT's reading (m).
pub const P_SENSOR_DISPLACEMENT: u32 = 7;
/// Plant output: the velocity transducer's reading (m/s).
pub const P_SENSOR_VELOCITY: u32 = 8;
/// Plant output: the accelerometer's reading (m/s^2).
pub const P_SENSOR_ACCELERATION: u32 = 9;
/// Plant output (Boolean): an interlock has tripped.
pub const P_TRIPPED: u32 = 10;

/// Controller output: the volts its hold applies from now to the next communication point.
pub const C_VOLTS: u32 = 0;
/// Controller input: the load cell's reading (N).
pub const C_SENSOR_FORCE: u32 = 1;
/// Controller input: the LVDT's reading (m).
pub const C_SENSOR_DISPLACEMENT: u32 = 2;
/// Controller input: the velocity transducer's reading (m/s).
pub const C_SENSOR_VELOCITY: u32 = 3;
/// Controller input: the accelerometer's reading (m/s^2).
pub const C_SENSOR_ACCELERATION: u32 = 4;
/// Controller input: ground acceleration now (m/s^2); the command is `-m ag`.
pub const C_GROUND: u32 = 5;
/// Controller input: ground acceleration at the window's start, `t + s1` (m/s^2).
pub const C_GROUND_S1: u32 = 6;
/// Controller input: ground acceleration at the window's end, `t + s2` (m/s^2).
pub const C_GROUND_S2: u32 = 7;
/// Controller calculated parameter: the window's start s1 (s after a sample).
pub const C_WINDOW_S1: u32 = 8;
/// Controller calculated parameter: the window's end s2 (s after a sample).
pub const C_WINDOW_S2: u32 = 9;
/// Controller calculated parameter (Boolean): whether the window inputs are read.
pub const C_LOOK_AHEAD: u32 = 10;

/// What an input or output is to the importer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the master before each step.
    Input,
    /// Computed by the FMU.
    Output,
    /// Computed once at initialization from the parameters.
    CalculatedParameter,
}

/// One input, output or calculated parameter.
#[derive(Clone, Copy, Debug)]
pub struct Io {
    /// Value reference.
    pub vr: u32,
    /// Name.
    pub name: &'static str,
    /// Boolean (else Real).
    pub boolean: bool,
    /// Its role.
    pub causality: Causality,
    /// SI unit (None for a Boolean).
    pub unit: Option<&'static str>,
    /// What it is.
    pub description: &'static str,
}

const fn real(
    vr: u32,
    name: &'static str,
    causality: Causality,
    unit: &'static str,
    description: &'static str,
) -> Io {
    Io {
        vr,
        name,
        boolean: false,
        causality,
        unit: Some(unit),
        description,
    }
}

/// The name of the volts exchanged between the two FMUs: what the controller's hold
/// carries.
pub fn volts_name(flat: &Flat) -> &'static str {
    if holds_reference(flat) {
        "reference_volts"
    } else {
        "valve_volts"
    }
}

fn volts_description(kind: Kind, flat: &Flat) -> &'static str {
    match (kind, holds_reference(flat)) {
        (Kind::Plant, false) => {
            "Servovalve drive Ve, held from this communication point to the next."
        }
        (Kind::Plant, true) => {
            "Reference Vc + Vvfc, held to the next communication point; the plant closes the force loop Ve = ref - CF F."
        }
        (Kind::Controller, false) => {
            "Servovalve drive Ve the hold applies from this communication point to the next (after the computation delay)."
        }
        (Kind::Controller, true) => {
            "Reference Vc + Vvfc the hold applies from this communication point to the next (after the computation delay)."
        }
    }
}

/// The inputs, outputs and calculated parameters of an FMU of `kind`, in the order of the
/// modelDescription.xml (before the parameters).
pub fn io(kind: Kind, flat: &Flat) -> Vec<Io> {
    use Causality::*;
    let volts = |causality| {
        real(
            0,
            volts_name(flat),
            causality,
            "V",
            volts_description(kind, flat),
        )
    };
    match kind {
        Kind::Plant => vec![
            volts(Input),
            real(P_FORCE, "force", Output, "N", "Actuator force A p."),
            real(
                P_DISPLACEMENT,
                "displacement",
                Output,
                "m",
                "Displacement of the mass relative to the ground.",
            ),
            real(
                P_VELOCITY,
                "velocity",
                Output,
                "m/s",
                "Velocity of the mass relative to the ground.",
            ),
            real(
                P_ACCELERATION,
                "acceleration",
                Output,
                "m/s2",
                "Acceleration of the mass relative to the ground.",
            ),
            real(
                P_PRESSURE,
                "pressure",
                Output,
                "Pa",
                "Actuator load pressure p.",
            ),
            real(
                P_SENSOR_FORCE,
                "sensor.force",
                Output,
                "N",
                "Load cell reading (gain, noise, ADC, delay).",
            ),
            real(
                P_SENSOR_DISPLACEMENT,
                "sensor.displacement",
                Output,
                "m",
                "LVDT reading.",
            ),
            real(
                P_SENSOR_VELOCITY,
                "sensor.velocity",
                Output,
                "m/s",
                "Velocity transducer reading.",
            ),
            real(
                P_SENSOR_ACCELERATION,
                "sensor.acceleration",
                Output,
                "m/s2",
                "Accelerometer reading.",
            ),
            Io {
                vr: P_TRIPPED,
                name: "tripped",
                boolean: true,
                causality: Output,
                unit: None,
                description: "An interlock has tripped: the valve is being shut down.",
            },
        ],
        Kind::Controller => vec![
            volts(Output),
            real(
                C_SENSOR_FORCE,
                "sensor.force",
                Input,
                "N",
                "Load cell reading.",
            ),
            real(
                C_SENSOR_DISPLACEMENT,
                "sensor.displacement",
                Input,
                "m",
                "LVDT reading.",
            ),
            real(
                C_SENSOR_VELOCITY,
                "sensor.velocity",
                Input,
                "m/s",
                "Velocity transducer reading.",
            ),
            real(
                C_SENSOR_ACCELERATION,
                "sensor.acceleration",
                Input,
                "m/s2",
                "Accelerometer reading.",
            ),
            real(
                C_GROUND,
                "ground_acceleration",
                Input,
                "m/s2",
                "Ground acceleration ag at this communication point: the command is f_cmd = -m ag.",
            ),
            real(
                C_GROUND_S1,
                "ground_acceleration_window_start",
                Input,
                "m/s2",
                "Ground acceleration at t + window_start (known before the test); read with the feedforward or the model prediction.",
            ),
            real(
                C_GROUND_S2,
                "ground_acceleration_window_end",
                Input,
                "m/s2",
                "Ground acceleration at t + window_end (known before the test); read with the feedforward or the model prediction.",
            ),
            real(
                C_WINDOW_S1,
                "window_start",
                CalculatedParameter,
                "s",
                "Start s1 = d T of the window where a sample's output acts.",
            ),
            real(
                C_WINDOW_S2,
                "window_end",
                CalculatedParameter,
                "s",
                "End s2 = (d + 1) T of that window.",
            ),
            Io {
                vr: C_LOOK_AHEAD,
                name: "uses_look_ahead",
                boolean: true,
                causality: CalculatedParameter,
                unit: None,
                description: "Whether the controller reads the window inputs.",
            },
        ],
    }
}

/// An SI unit by its exponents of kg, m, s and A (the FMI `BaseUnit` attributes).
#[derive(Clone, Copy, Debug)]
pub struct Unit {
    /// Name, as the variables' `unit` attribute gives it.
    pub name: &'static str,
    /// Exponents of kg, m, s, A.
    pub base: [i32; 4],
}

/// Every unit a variable or parameter uses.
pub const UNITS: &[Unit] = &[
    Unit {
        name: "kg",
        base: [1, 0, 0, 0],
    },
    Unit {
        name: "m",
        base: [0, 1, 0, 0],
    },
    Unit {
        name: "s",
        base: [0, 0, 1, 0],
    },
    Unit {
        name: "1/s",
        base: [0, 0, -1, 0],
    },
    Unit {
        name: "Hz",
        base: [0, 0, -1, 0],
    },
    Unit {
        name: "m/s",
        base: [0, 1, -1, 0],
    },
    Unit {
        name: "m/s2",
        base: [0, 1, -2, 0],
    },
    Unit {
        name: "N",
        base: [1, 1, -2, 0],
    },
    Unit {
        name: "N/m",
        base: [1, 0, -2, 0],
    },
    Unit {
        name: "N.s/m",
        base: [1, 0, -1, 0],
    },
    Unit {
        name: "Pa",
        base: [1, -1, -2, 0],
    },
    Unit {
        name: "1/Pa",
        base: [-1, 1, 2, 0],
    },
    Unit {
        name: "m2",
        base: [0, 2, 0, 0],
    },
    Unit {
        name: "m3/s",
        base: [0, 3, -1, 0],
    },
    Unit {
        name: "m5/N",
        base: [-1, 4, 2, 0],
    },
    Unit {
        name: "m5/(N.s)",
        base: [-1, 4, 1, 0],
    },
    Unit {
        name: "V",
        base: [1, 2, -3, -1],
    },
    Unit {
        name: "1/V",
        base: [-1, -2, 3, 1],
    },
    Unit {
        name: "V/N",
        base: [0, 1, -1, -1],
    },
    Unit {
        name: "1/A",
        base: [0, 0, 0, -1],
    },
    Unit {
        name: "Ohm",
        base: [1, 2, -3, -2],
    },
];
