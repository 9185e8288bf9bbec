//! The modelDescription.xml of each FMU (FMI 2.0, co-simulation) and its GUID, from the
//! same tables the library reads.

use core::fmt::Write as _;

use crate::params::{Access, Flat, Kind, params, real_text, value_text};
use crate::variables::{Causality, PARAM_BASE, UNITS, io};

/// The GUID of an FMU whose resources file is `resources`: two FNV-1a hashes of the text
/// and of this library's version, so the same parameters give the same GUID and the
/// library can tell at `fmi2Instantiate` whether its resources file is the one the
/// modelDescription.xml describes.
pub fn guid(resources: &str) -> String {
    let fnv = |seed: u64| {
        let mut h = seed;
        for b in env!("CARGO_PKG_VERSION")
            .bytes()
            .chain([0])
            .chain(resources.bytes())
        {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// `s` with the XML attribute specials escaped.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The modelDescription.xml of an FMU of `kind` with parameters `flat`, library
/// `model_identifier` and `guid` ([`guid`] of its resources file).
pub fn model_description(kind: Kind, flat: &Flat, model_identifier: &str, guid: &str) -> String {
    let mut x = String::new();
    let ios = io(kind, flat);
    let listed: Vec<(u32, &crate::params::Param)> = params()
        .enumerate()
        .filter(|(_, p)| p.used.by(kind))
        .map(|(i, p)| (PARAM_BASE + i as u32, p))
        .collect();
    let (model_name, description) = match kind {
        Kind::Plant => (
            "eft plant",
            "Effective force testing plant: SDOF specimen, servohydraulic actuator, servovalve, sensors and interlocks under held volts (eft-core)",
        ),
        Kind::Controller => (
            "eft controller",
            "Effective force testing force controller with the velocity feedback correction, its prediction and feedforward (eft-core)",
        ),
    };
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{model_name}" guid="{}" description="{}" generationTool="eft {} (eft fmu)" variableNamingConvention="structured" numberOfEventIndicators="0">"#,
        esc(guid),
        esc(description),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#,
        esc(model_identifier)
    );
    // Only the units a variable uses, in the table's order.
    let used_units: Vec<&str> = UNITS
        .iter()
        .map(|u| u.name)
        .filter(|name| {
            ios.iter().any(|v| v.unit == Some(name))
                || listed.iter().any(|(_, p)| p.unit == Some(name))
        })
        .collect();
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in UNITS.iter().filter(|u| used_units.contains(&u.name)) {
        let mut base = String::new();
        for (name, e) in ["kg", "m", "s", "A"].iter().zip(u.base) {
            if e != 0 {
                let _ = write!(base, r#" {name}="{e}""#);
            }
        }
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
            esc(u.name)
        );
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let mut enums: Vec<&crate::params::EnumType> = Vec::new();
    for (_, p) in &listed {
        if let Access::Enum { ty, .. } = p.access {
            if !enums.iter().any(|e| e.name == ty.name) {
                enums.push(ty);
            }
        }
    }
    if !enums.is_empty() {
        let _ = writeln!(x, "  <TypeDefinitions>");
        for e in &enums {
            let _ = writeln!(x, r#"    <SimpleType name="{}">"#, e.name);
            let _ = writeln!(x, "      <Enumeration>");
            for (i, item) in (0..).map_while(e.item).enumerate() {
                let _ = writeln!(
                    x,
                    r#"        <Item name="{}" value="{}"/>"#,
                    esc(item),
                    i + 1
                );
            }
            let _ = writeln!(x, "      </Enumeration>");
            let _ = writeln!(x, "    </SimpleType>");
        }
        let _ = writeln!(x, "  </TypeDefinitions>");
    }
    let _ = writeln!(x, "  <LogCategories>");
    for (name, what) in [
        (
            "logStatusError",
            "Errors: refused calls, parameters and inputs, a diverged plant.",
        ),
        ("logStatusWarning", "Warnings: an interlock trip."),
        (
            "logEvents",
            "Information: instantiation and initialization (debug logging only).",
        ),
    ] {
        let _ = writeln!(x, r#"    <Category name="{name}" description="{what}"/>"#);
    }
    let _ = writeln!(x, "  </LogCategories>");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stepSize="{}"/>"#,
        real_text(1.0 / flat.controller.clock.rate_hz)
    );
    let _ = writeln!(x, "  <ModelVariables>");
    let mut index = 0usize;
    let mut outputs = Vec::new();
    let mut inputs = Vec::new();
    let mut initial_unknowns = Vec::new();
    for v in &ios {
        index += 1;
        let causality = match v.causality {
            Causality::Input => {
                inputs.push(index);
                r#"causality="input" variability="continuous""#
            }
            Causality::Output => {
                outputs.push(index);
                initial_unknowns.push(index);
                if v.boolean {
                    r#"causality="output" variability="discrete""#
                } else {
                    r#"causality="output" variability="continuous""#
                }
            }
            Causality::CalculatedParameter => {
                initial_unknowns.push(index);
                r#"causality="calculatedParameter" variability="fixed""#
            }
        };
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" {causality} description="{}">"#,
            esc(v.name),
            v.vr,
            esc(v.description)
        );
        // Inputs need a start value; outputs and calculated parameters are calculated.
        let start = if v.causality == Causality::Input {
            r#" start="0""#
        } else {
            ""
        };
        match (v.boolean, v.unit) {
            (true, _) => {
                let _ = writeln!(x, "      <Boolean{start}/>");
            }
            (false, Some(u)) => {
                let _ = writeln!(x, r#"      <Real unit="{}"{start}/>"#, esc(u));
            }
            (false, None) => {
                let _ = writeln!(x, "      <Real{start}/>");
            }
        }
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    for (vr, p) in &listed {
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{vr}" causality="parameter" variability="fixed" initial="exact" description="{}">"#,
            esc(p.name),
            esc(p.description)
        );
        let text = value_text(p, flat);
        let element = match p.access {
            Access::Real { .. } => match p.unit {
                Some(u) => format!(r#"<Real unit="{}" start="{text}"/>"#, esc(u)),
                None => format!(r#"<Real start="{text}"/>"#),
            },
            Access::Integer { .. } => format!(r#"<Integer start="{text}"/>"#),
            Access::Boolean { .. } => format!(r#"<Boolean start="{text}"/>"#),
            Access::Enum { ty, .. } => {
                let value = (0..)
                    .map_while(ty.item)
                    .position(|n| n == text)
                    .map_or(0, |i| i + 1);
                format!(
                    r#"<Enumeration declaredType="{}" start="{value}"/>"#,
                    ty.name
                )
            }
        };
        let _ = writeln!(x, "      {element}");
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let _ = writeln!(x, "    <Outputs>");
    // The plant's outputs are its state and sensors: no direct feedthrough from the volts.
    // The controller's output is the held value computed at a previous step, unless it has
    // no computation delay, when it depends on this communication point's inputs.
    let feedthrough = kind == Kind::Controller && flat.controller.clock.delay_periods == 0;
    for o in &outputs {
        let deps = if feedthrough {
            inputs
                .iter()
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        } else {
            String::new()
        };
        let _ = writeln!(x, r#"      <Unknown index="{o}" dependencies="{deps}"/>"#);
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    for u in &initial_unknowns {
        let _ = writeln!(x, r#"      <Unknown index="{u}"/>"#);
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}
