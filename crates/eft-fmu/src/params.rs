//! The parameters of both FMUs: a flat SDOF configuration, its table of named parameters
//! (one entry per value: its name, type, SI unit and meaning), and the `name = value` text
//! of `resources/eft-fmu.txt`. `eft fmu` writes that text and the modelDescription.xml
//! from this table; the library parses the same text at `fmi2Instantiate`, so the two
//! cannot disagree about a name or a unit.

use core::fmt::Write as _;

use eft::{
    Code, EFT_FIELD_STORY_LAW, EFT_FIELD_VALVE_STAGES, EFT_STORY_BILINEAR, EFT_STORY_BOUC_WEN,
    EFT_STORY_LINEAR, EFT_TIMING_MIXED, EFT_VALVE_THREE_STAGE, EFT_VALVE_TWO_STAGE, EftSimParams,
};
use eft_core::{
    Choice, Config, Correction, FlowLaw, Integrator, Prediction, Timing, VelocitySource,
};

/// The file in the FMU's `resources/` directory that holds the kind and every parameter.
pub const RESOURCE_FILE: &str = "eft-fmu.txt";

/// Which FMU a resources file describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Specimen, actuator, valve, sensors and interlocks under held volts.
    Plant,
    /// The force controller with the velocity feedback correction.
    Controller,
}

impl Kind {
    /// The name in the resources file and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Plant => "plant",
            Kind::Controller => "controller",
        }
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<Kind> {
        [Kind::Plant, Kind::Controller]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// The story law of the specimen, by name (the core's [`StoryLaw`] carries its
/// parameters, which are separate parameters here).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StoryKind {
    /// Linear elastic.
    Linear,
    /// Bilinear with kinematic hardening.
    Bilinear,
    /// Bouc-Wen.
    BoucWen,
}

eft_core::choice!(StoryKind { Linear => "linear", Bilinear => "bilinear", BoucWen => "bouc-wen" });

/// The valve's drive chain, by name (the lab config's `valve.stages`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stages {
    /// Two-stage: `alpha = Kd Gain1 / R Ve`.
    Two,
    /// Three-stage, with the inner spool loop.
    Three,
}

eft_core::choice!(Stages { Two => "two", Three => "three" });

/// Every value of an SDOF configuration, each settable on its own: eft-capi's flat C
/// parameters (the core's enums with parameters split into a code and plain numbers),
/// converted to the core's configuration by eft-capi's own conversion ([`config`]). The
/// controller's clock is the FMUs' clock, and its velocity delay is the velocity sensor's
/// (the one parameter `sensors.velocity.delay_periods` sets both).
pub type Flat = EftSimParams;

impl Code for StoryKind {
    const FIELD: u32 = EFT_FIELD_STORY_LAW;
    fn from_code(code: u32) -> Option<Self> {
        match code {
            EFT_STORY_LINEAR => Some(StoryKind::Linear),
            EFT_STORY_BILINEAR => Some(StoryKind::Bilinear),
            EFT_STORY_BOUC_WEN => Some(StoryKind::BoucWen),
            _ => None,
        }
    }
    fn code(self) -> u32 {
        match self {
            StoryKind::Linear => EFT_STORY_LINEAR,
            StoryKind::Bilinear => EFT_STORY_BILINEAR,
            StoryKind::BoucWen => EFT_STORY_BOUC_WEN,
        }
    }
}

impl Code for Stages {
    const FIELD: u32 = EFT_FIELD_VALVE_STAGES;
    fn from_code(code: u32) -> Option<Self> {
        match code {
            EFT_VALVE_TWO_STAGE => Some(Stages::Two),
            EFT_VALVE_THREE_STAGE => Some(Stages::Three),
            _ => None,
        }
    }
    fn code(self) -> u32 {
        match self {
            Stages::Two => EFT_VALVE_TWO_STAGE,
            Stages::Three => EFT_VALVE_THREE_STAGE,
        }
    }
}

/// The core configuration of `flat` (not yet range-checked: the core does that when it
/// builds). eft-capi's conversion refuses only an unknown code, which the parameter table
/// cannot store (it sets choices by name), or a controller velocity delay other than the
/// sensor's, which [`set_text`] and the FMI setters keep equal.
pub fn config(flat: &Flat) -> Result<Config<1>, String> {
    Config::try_from(flat).map_err(|e| e.to_string())
}

/// Which FMUs list a parameter in their modelDescription.xml (every parameter is in the
/// resources file of both, so the library always has a whole configuration to validate).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Used {
    /// The plant only.
    Plant,
    /// The controller only.
    Controller,
    /// Both.
    Both,
}

impl Used {
    /// Whether an FMU of `kind` lists the parameter.
    pub fn by(self, kind: Kind) -> bool {
        matches!(
            (self, kind),
            (Used::Both, _) | (Used::Plant, Kind::Plant) | (Used::Controller, Kind::Controller)
        )
    }
}

/// A choice parameter's names: the FMI enumeration's items, in order (item `i` has the
/// FMI value `i + 1`).
#[derive(Clone, Copy, Debug)]
pub struct EnumType {
    /// The FMI `SimpleType` name.
    pub name: &'static str,
    /// Item `i`'s name, `None` past the last.
    pub item: fn(usize) -> Option<&'static str>,
}

/// How a parameter's value is read and written.
#[derive(Clone, Copy, Debug)]
pub enum Access {
    /// An FMI Real.
    Real {
        /// Read.
        get: fn(&Flat) -> f64,
        /// Write.
        set: fn(&mut Flat, f64),
    },
    /// An FMI Integer (a count or the seed).
    Integer {
        /// Read.
        get: fn(&Flat) -> i64,
        /// Write; refuses a value the field cannot hold.
        set: fn(&mut Flat, i64) -> Result<(), &'static str>,
    },
    /// An FMI Boolean.
    Boolean {
        /// Read.
        get: fn(&Flat) -> bool,
        /// Write.
        set: fn(&mut Flat, bool),
    },
    /// An FMI Enumeration (read and written as its item's name).
    Enum {
        /// The enumeration.
        ty: &'static EnumType,
        /// The current item's name.
        get: fn(&Flat) -> &'static str,
        /// Write the item called `name`; false for an unknown name.
        set: fn(&mut Flat, &str) -> bool,
    },
}

/// One parameter: its name in the resources file and the modelDescription.xml, its type,
/// SI unit (None for a plain number) and meaning.
#[derive(Clone, Copy, Debug)]
pub struct Param {
    /// Name (structured: `section.field`).
    pub name: &'static str,
    /// How it is read and written.
    pub access: Access,
    /// Its SI unit, as declared in the modelDescription's UnitDefinitions.
    pub unit: Option<&'static str>,
    /// What it is.
    pub description: &'static str,
    /// Which FMUs list it.
    pub used: Used,
}

fn item<T: Choice>(i: usize) -> Option<&'static str> {
    T::ALL.get(i).map(|c| c.name())
}

/// The name of the choice stored as `code` ("unknown" for a code no choice has: the table
/// stores only codes of names, so it is never read).
fn code_name<T: Choice + Code>(code: u32) -> &'static str {
    T::from_code(code).map_or("unknown", Choice::name)
}

/// Store the code of the choice called `name`; false for an unknown name.
fn set_code<T: Choice + Code>(slot: &mut u32, name: &str) -> bool {
    match T::from_name(name) {
        Some(c) => {
            *slot = c.code();
            true
        }
        None => false,
    }
}

fn count(n: usize) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

fn to_count(v: i64) -> Result<usize, &'static str> {
    usize::try_from(v).map_err(|_| "a count >= 0")
}

/// The enumerations of the choice parameters.
pub mod enums {
    use super::*;

    /// `clock.timing`.
    pub static TIMING: EnumType = EnumType {
        name: "Timing",
        item: item::<Timing>,
    };
    /// `controller.correction`.
    pub static CORRECTION: EnumType = EnumType {
        name: "Correction",
        item: item::<Correction>,
    };
    /// `controller.velocity_source`.
    pub static VELOCITY_SOURCE: EnumType = EnumType {
        name: "VelocitySource",
        item: item::<VelocitySource>,
    };
    /// `controller.prediction`.
    pub static PREDICTION: EnumType = EnumType {
        name: "Prediction",
        item: item::<Prediction>,
    };
    /// `valve.flow_law`.
    pub static FLOW_LAW: EnumType = EnumType {
        name: "FlowLaw",
        item: item::<FlowLaw>,
    };
    /// `valve.stages`.
    pub static STAGES: EnumType = EnumType {
        name: "ValveStages",
        item: item::<Stages>,
    };
    /// `structure.story_law`.
    pub static STORY_LAW: EnumType = EnumType {
        name: "StoryLaw",
        item: item::<StoryKind>,
    };
    /// `integrator`.
    pub static INTEGRATOR: EnumType = EnumType {
        name: "Integrator",
        item: item::<Integrator>,
    };
}

macro_rules! real {
    ($name:expr, $unit:expr, $used:ident, $desc:literal, $($path:tt)+) => {
        Param {
            name: $name,
            access: Access::Real {
                get: |f| f.$($path)+,
                set: |f, v| f.$($path)+ = v,
            },
            unit: $unit,
            description: $desc,
            used: Used::$used,
        }
    };
}

macro_rules! count_param {
    ($name:expr, $used:ident, $desc:literal, $($path:tt)+) => {
        Param {
            name: $name,
            access: Access::Integer {
                get: |f| count(f.$($path)+ as usize),
                set: |f, v| {
                    f.$($path)+ = to_count(v)?.try_into().map_err(|_| "a smaller count")?;
                    Ok(())
                },
            },
            unit: None,
            description: $desc,
            used: Used::$used,
        }
    };
}

macro_rules! choice_param {
    ($name:literal, $ty:expr, $choice:ty, $used:ident, $desc:literal, $($path:tt)+) => {
        Param {
            name: $name,
            access: Access::Enum {
                ty: &$ty,
                get: |f| code_name::<$choice>(f.$($path)+),
                set: |f, n| set_code::<$choice>(&mut f.$($path)+, n),
            },
            unit: None,
            description: $desc,
            used: Used::$used,
        }
    };
}

macro_rules! sensor_params {
    ($ch:literal, $unit:literal, $used_delay:ident, $($path:tt)+) => {
        [
            real!(concat!("sensors.", $ch, ".gain"), None, Plant, "Calibration gain (1 = exact).", sensors.$($path)+.gain),
            real!(concat!("sensors.", $ch, ".noise_std"), Some($unit), Plant, "White-noise standard deviation per sample.", sensors.$($path)+.noise_std),
            count_param!(concat!("sensors.", $ch, ".bits"), Plant, "ADC bits (0 = no quantisation).", sensors.$($path)+.bits),
            real!(concat!("sensors.", $ch, ".range"), Some($unit), Plant, "ADC full scale +-range (needed when bits > 0).", sensors.$($path)+.range),
            count_param!(concat!("sensors.", $ch, ".delay_periods"), $used_delay, "Delay of the channel (controller samples, at most 64).", sensors.$($path)+.delay_periods),
        ]
    };
}

const S_FORCE: [Param; 5] = sensor_params!("force", "N", Plant, force);
const S_DISPLACEMENT: [Param; 5] = sensor_params!("displacement", "m", Plant, displacement);
// The velocity channel's delay sets the controller's lead too: its one parameter writes
// the sensor's delay and the controller's, which eft-capi's conversion requires equal.
const S_VELOCITY: [Param; 5] = {
    let mut p = sensor_params!("velocity", "m/s", Both, velocity);
    p[4].access = Access::Integer {
        get: |f| count(f.sensors.velocity.delay_periods as usize),
        set: |f, v| {
            let d = to_count(v)?.try_into().map_err(|_| "a smaller count")?;
            f.sensors.velocity.delay_periods = d;
            f.controller.velocity_delay_periods = d;
            Ok(())
        },
    };
    p
};
const S_ACCELERATION: [Param; 5] = sensor_params!("acceleration", "m/s2", Plant, acceleration);

const MAIN: &[Param] = &[
    real!(
        "structure.mass",
        Some("kg"),
        Plant,
        "Mass of the specimen.",
        structure.mass
    ),
    real!(
        "structure.stiffness",
        Some("N/m"),
        Plant,
        "Story stiffness k.",
        structure.stiffness
    ),
    real!(
        "structure.damping",
        Some("N.s/m"),
        Plant,
        "Story dashpot c.",
        structure.damping
    ),
    real!(
        "structure.rayleigh_mass_coeff",
        Some("1/s"),
        Plant,
        "Rayleigh damping mass coefficient a0.",
        structure.rayleigh_mass_coeff
    ),
    real!(
        "structure.rayleigh_stiffness_coeff",
        Some("s"),
        Plant,
        "Rayleigh damping stiffness coefficient a1.",
        structure.rayleigh_stiffness_coeff
    ),
    choice_param!(
        "structure.story_law",
        enums::STORY_LAW,
        StoryKind,
        Plant,
        "Story force law.",
        structure.story_law
    ),
    real!(
        "structure.post_yield_ratio",
        None,
        Plant,
        "Hysteretic laws: post-yield to initial stiffness ratio.",
        structure.post_yield_ratio
    ),
    real!(
        "structure.yield_drift",
        Some("m"),
        Plant,
        "Hysteretic laws: yield drift.",
        structure.yield_drift
    ),
    real!(
        "structure.exponent",
        None,
        Plant,
        "Bouc-Wen: sharpness n (>= 1).",
        structure.exponent
    ),
    real!(
        "structure.beta_share",
        None,
        Plant,
        "Bouc-Wen: share b = beta / (beta + gamma).",
        structure.beta_share
    ),
    real!(
        "actuator.area",
        Some("m2"),
        Plant,
        "Piston area A.",
        actuator.area
    ),
    real!(
        "actuator.compressibility",
        Some("m5/N"),
        Plant,
        "Oil compressibility C12 = V / (4 beta).",
        actuator.compressibility
    ),
    real!(
        "actuator.leakage",
        Some("m5/(N.s)"),
        Plant,
        "Leakage G of eq. 16.",
        actuator.leakage
    ),
    real!(
        "actuator.supply_pressure",
        Some("Pa"),
        Plant,
        "Supply pressure ps.",
        actuator.supply_pressure
    ),
    real!(
        "actuator.bulk_modulus",
        Some("Pa"),
        Plant,
        "Oil bulk modulus beta (the stroke 4 beta C12 / A).",
        actuator.bulk_modulus
    ),
    real!(
        "actuator.relief_pressure",
        Some("Pa"),
        Plant,
        "Cross-port relief pressure, acting after a trip (INF = none).",
        actuator.relief_pressure
    ),
    choice_param!(
        "valve.stages",
        enums::STAGES,
        Stages,
        Plant,
        "Valve drive chain: two or three stages.",
        valve.stages
    ),
    real!(
        "valve.kd",
        Some("1/A"),
        Plant,
        "Mechanical gain Kd (opening per ampere).",
        valve.kd
    ),
    real!(
        "valve.gain1",
        None,
        Plant,
        "Controller gain Gain1 (V/V).",
        valve.gain1
    ),
    real!(
        "valve.gain2",
        None,
        Plant,
        "Inner spool-loop gain Gain2 (V/V, three-stage only).",
        valve.gain2
    ),
    real!(
        "valve.ksp",
        Some("1/V"),
        Plant,
        "Spool LVDT gain Ksp (opening per volt, three-stage only).",
        valve.ksp
    ),
    real!(
        "valve.r_ohm",
        Some("Ohm"),
        Plant,
        "Controller resistance R.",
        valve.r_ohm
    ),
    real!(
        "valve.q_max",
        Some("m3/s"),
        Plant,
        "Maximum flow q_max.",
        valve.q_max
    ),
    real!(
        "valve.flow_gain",
        Some("m3/s"),
        Plant,
        "Linear flow gain Kv.",
        valve.flow_gain
    ),
    real!(
        "valve.pressure_coeff",
        Some("m5/(N.s)"),
        Plant,
        "Linear flow-pressure coefficient Gv.",
        valve.pressure_coeff
    ),
    choice_param!(
        "valve.flow_law",
        enums::FLOW_LAW,
        FlowLaw,
        Plant,
        "Flow law: linear (eq. 14) or nonlinear (eq. 13).",
        valve.flow_law
    ),
    real!(
        "controller.cf",
        Some("V/N"),
        Both,
        "Force calibration CF: Vc = CF f_cmd, Vf = CF F (the plant's force loop under mixed timing).",
        controller.cf
    ),
    choice_param!(
        "controller.correction",
        enums::CORRECTION,
        Correction,
        Controller,
        "Velocity feedback correction.",
        controller.correction
    ),
    choice_param!(
        "controller.velocity_source",
        enums::VELOCITY_SOURCE,
        VelocitySource,
        Controller,
        "Velocity of the correction (the FMU takes the measured one).",
        controller.velocity_source
    ),
    choice_param!(
        "controller.prediction",
        enums::PREDICTION,
        Prediction,
        Controller,
        "Velocity prediction across the hold and delay.",
        controller.prediction
    ),
    Param {
        name: "controller.feedforward",
        access: Access::Boolean {
            get: |f| f.controller.feedforward != 0,
            set: |f, v| f.controller.feedforward = u32::from(v),
        },
        unit: None,
        description: "Feed the command forward with its look-ahead (reads the window inputs).",
        used: Used::Controller,
    },
    real!(
        "controller.correction_gain",
        None,
        Controller,
        "Scale on the correction volts (1 = matched).",
        controller.correction_gain
    ),
    real!(
        "controller.area",
        Some("m2"),
        Controller,
        "Piston area the controller assumes.",
        controller.area
    ),
    real!(
        "controller.compressibility",
        Some("m5/N"),
        Controller,
        "Oil compressibility the controller assumes.",
        controller.compressibility
    ),
    real!(
        "controller.flow_gain",
        Some("m3/s"),
        Controller,
        "Valve flow gain Kv the controller assumes.",
        controller.flow_gain
    ),
    real!(
        "controller.q_max",
        Some("m3/s"),
        Controller,
        "Valve maximum flow the controller assumes.",
        controller.q_max
    ),
    real!(
        "controller.kc",
        Some("1/V"),
        Controller,
        "Valve drive gain Kc the controller assumes.",
        controller.kc
    ),
    real!(
        "controller.supply_pressure",
        Some("Pa"),
        Controller,
        "Supply pressure the controller assumes.",
        controller.supply_pressure
    ),
    real!(
        "controller.min_root",
        None,
        Controller,
        "Floor on the nonlinear correction's root, in (0, 1].",
        controller.min_root
    ),
    real!(
        "controller.model_mass",
        Some("kg"),
        Controller,
        "Mass of the controller's model (0 = none).",
        controller.model_mass
    ),
    real!(
        "controller.model_stiffness",
        Some("N/m"),
        Controller,
        "Stiffness of the controller's model.",
        controller.model_stiffness
    ),
    real!(
        "controller.model_damping",
        Some("N.s/m"),
        Controller,
        "Damping of the controller's model.",
        controller.model_damping
    ),
    choice_param!(
        "clock.timing",
        enums::TIMING,
        Timing,
        Both,
        "Controller timing: digital (held drive) or mixed (held reference, analog force loop in the plant).",
        controller.clock.timing
    ),
    real!(
        "clock.rate_hz",
        Some("Hz"),
        Both,
        "Controller rate: the FMU's communication step is its period.",
        controller.clock.rate_hz
    ),
    count_param!(
        "clock.substeps",
        Plant,
        "RK4 substeps of the plant per controller period.",
        controller.clock.substeps
    ),
    count_param!(
        "clock.delay_periods",
        Controller,
        "Computation delay (controller periods).",
        controller.clock.delay_periods
    ),
    count_param!(
        "clock.force_loop_multiple",
        Both,
        "Digital: inner force-loop periods per controller period (1 = none).",
        controller.clock.force_loop_multiple
    ),
    real!(
        "command.mass",
        Some("kg"),
        Controller,
        "Mass the command f_cmd = -m ag is formed with.",
        command_mass
    ),
    real!(
        "limits.force",
        Some("N"),
        Plant,
        "Interlock |force| limit (INF = off).",
        limits.force
    ),
    real!(
        "limits.stroke",
        Some("m"),
        Plant,
        "Interlock |displacement| limit (INF = off).",
        limits.stroke
    ),
    real!(
        "limits.velocity",
        Some("m/s"),
        Plant,
        "Interlock |velocity| limit at no load (INF = off).",
        limits.velocity
    ),
    real!(
        "limits.spool",
        None,
        Plant,
        "Interlock |spool opening| limit (INF = off).",
        limits.spool
    ),
    real!(
        "limits.pressure",
        Some("Pa"),
        Plant,
        "Interlock |load pressure| limit (INF = off).",
        limits.pressure
    ),
    real!(
        "limits.velocity_assist",
        Some("1/Pa"),
        Plant,
        "Load assistance of the velocity limit (0 = fixed).",
        limits.velocity_assist
    ),
    real!(
        "limits.ramp_down_s",
        Some("s"),
        Plant,
        "After a trip, ramp the drive to zero over this time (0 = close at once).",
        ramp_down_s
    ),
    choice_param!(
        "integrator",
        enums::INTEGRATOR,
        Integrator,
        Plant,
        "Plant integrator: auto, rk4 or propagator.",
        integrator
    ),
    Param {
        name: "seed",
        access: Access::Integer {
            get: |f| i64::try_from(f.seed).unwrap_or(i64::MAX),
            set: |f, v| {
                f.seed = u64::try_from(v).map_err(|_| "a seed >= 0")?;
                Ok(())
            },
        },
        unit: None,
        description: "Seed of the sensor noise.",
        used: Used::Plant,
    },
];

/// Every parameter, in the order of the resources file and the modelDescription.xml.
pub fn params() -> impl Iterator<Item = &'static Param> {
    MAIN.iter()
        .chain(S_FORCE.iter())
        .chain(S_DISPLACEMENT.iter())
        .chain(S_VELOCITY.iter())
        .chain(S_ACCELERATION.iter())
}

/// The parameter called `name`.
pub fn param(name: &str) -> Option<&'static Param> {
    params().find(|p| p.name == name)
}

/// A float as the resources file and the XML write it: the shortest text that reads back
/// to the same bits, and `INF` / `-INF` (the spelling of XML Schema's double) for the
/// limits that are off.
pub fn real_text(v: f64) -> RealText {
    RealText(v)
}

/// See [`real_text`].
#[derive(Clone, Copy, Debug)]
pub struct RealText(f64);

impl core::fmt::Display for RealText {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.0 {
            v if v == f64::INFINITY => f.write_str("INF"),
            v if v == f64::NEG_INFINITY => f.write_str("-INF"),
            v if v.is_nan() => f.write_str("NaN"),
            v => write!(f, "{v:?}"),
        }
    }
}

/// The value of `p` in `flat` as text.
pub fn value_text(p: &Param, flat: &Flat) -> String {
    match p.access {
        Access::Real { get, .. } => real_text(get(flat)).to_string(),
        Access::Integer { get, .. } => get(flat).to_string(),
        Access::Boolean { get, .. } => get(flat).to_string(),
        Access::Enum { get, .. } => get(flat).to_string(),
    }
}

/// Set `p` in `flat` from its text; the error says what was expected.
pub fn set_text(p: &Param, flat: &mut Flat, text: &str) -> Result<(), String> {
    match p.access {
        Access::Real { set, .. } => {
            let v: f64 = text
                .parse()
                .map_err(|_| format!("`{text}` is not a number"))?;
            if v.is_nan() {
                return Err("NaN is not a parameter value".into());
            }
            set(flat, v);
        }
        Access::Integer { set, .. } => {
            let v: i64 = text
                .parse()
                .map_err(|_| format!("`{text}` is not an integer"))?;
            set(flat, v).map_err(|e| format!("{v}: expected {e}"))?;
        }
        Access::Boolean { set, .. } => match text {
            "true" => set(flat, true),
            "false" => set(flat, false),
            _ => return Err(format!("`{text}` is not true or false")),
        },
        Access::Enum { ty, set, .. } => {
            if !set(flat, text) {
                let names: Vec<&str> = (0..).map_while(ty.item).collect();
                return Err(format!("`{text}` is not one of {}", names.join(", ")));
            }
        }
    }
    Ok(())
}

/// The resources file of an FMU of `kind` with the parameters `flat`.
pub fn resources_text(kind: Kind, flat: &Flat) -> String {
    let mut s = String::new();
    s.push_str(
        "# eft FMU: the kind and every parameter (SI units), written by `eft fmu` and read by\n\
         # the library at fmi2Instantiate. The modelDescription.xml's guid is derived from\n\
         # this text: set parameters through the importing tool, not by editing this file.\n",
    );
    let _ = writeln!(s, "kind = {}", kind.name());
    for p in params() {
        let _ = writeln!(s, "{} = {}", p.name, value_text(p, flat));
    }
    s
}

/// Parse a resources file: its kind and parameters. Every parameter must be given once;
/// the error names the line and the key.
pub fn parse_resources(text: &str) -> Result<(Kind, Flat), String> {
    let mut kind = None;
    let mut flat = Flat::default();
    let mut seen = vec![false; params().count()];
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let at = |m: String| format!("line {}: {m}", n + 1);
        let Some((key, value)) = line.split_once('=') else {
            return Err(at(format!("`{line}` is not `name = value`")));
        };
        let (key, value) = (key.trim(), value.trim());
        if key == "kind" {
            if kind.is_some() {
                return Err(at("`kind` given twice".into()));
            }
            kind = Some(
                Kind::from_name(value)
                    .ok_or_else(|| at(format!("kind `{value}` is not `plant` or `controller`")))?,
            );
            continue;
        }
        let Some(i) = params().position(|p| p.name == key) else {
            return Err(at(format!("unknown parameter `{key}`")));
        };
        if std::mem::replace(&mut seen[i], true) {
            return Err(at(format!("`{key}` given twice")));
        }
        let p = params().nth(i).ok_or_else(|| at(format!("`{key}`")))?;
        set_text(p, &mut flat, value).map_err(|e| at(format!("`{key}`: {e}")))?;
    }
    let kind = kind.ok_or("no `kind = plant|controller` line")?;
    if let Some(missing) = params().zip(&seen).find(|(_, s)| !**s) {
        return Err(format!("parameter `{}` is missing", missing.0.name));
    }
    Ok((kind, flat))
}

/// Whether the controller's hold carries the reference `Vc + Vvfc` (mixed timing, or an
/// inner force loop: the plant closes the force loop) rather than the valve drive `Ve`.
pub fn holds_reference(flat: &Flat) -> bool {
    let clock = &flat.controller.clock;
    clock.timing == EFT_TIMING_MIXED || clock.force_loop_multiple > 1
}
