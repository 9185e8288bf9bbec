//! Numerical safety of whole runs (docs/numerical-safety.md): random configurations within
//! the documented ranges never put a NaN or infinity into any output (signals, summary,
//! MCAP); a diverging loop stops with an error naming the time and the state; an interlock
//! trip reaches the summary and the MCAP file.

use eft_core::Choice;
use std::collections::BTreeMap;

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::config::{LabConfig, PredictionChoice};
use eft_lab::error::LabError;
use eft_lab::mcap_out::{McapOptions, McapRun};
use eft_lab::run::{RunOutput, run};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn elcentro() -> Record {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("records/elcentro.csv");
    read(path, &ReadOptions::default()).unwrap()
}

/// Every number of a JSON document is finite; serde_json writes NaN and infinity as
/// `null`, so a `null` is allowed only where the schema has an option (`interlock`).
fn all_finite(v: &serde_json::Value, key: &str) -> Result<(), String> {
    match v {
        serde_json::Value::Null if key == "interlock" => Ok(()),
        serde_json::Value::Null => Err(format!("`{key}` is null (a NaN or infinity)")),
        serde_json::Value::Number(n) => match n.as_f64() {
            Some(x) if x.is_finite() => Ok(()),
            _ => Err(format!("`{key}` = {n}")),
        },
        serde_json::Value::Array(a) => a.iter().try_for_each(|x| all_finite(x, key)),
        serde_json::Value::Object(m) => m.iter().try_for_each(|(k, x)| all_finite(x, k)),
        _ => Ok(()),
    }
}

/// Every signal sample of a run is finite.
fn signals_finite(o: &RunOutput) -> Result<(), String> {
    let s = &o.signals;
    let mut columns: Vec<(&str, &[f64])> = vec![("time", &s.time), ("ground", &s.ground_accel)];
    for a in &s.actuators {
        columns.extend([
            ("force_cmd", a.force_cmd.as_slice()),
            ("command_volts", &a.command_volts),
            ("correction_volts", &a.correction_volts),
            ("drive_volts", &a.drive_volts),
            ("spool", &a.spool),
            ("flow", &a.flow),
            ("pressure", &a.pressure),
            ("force", &a.force),
        ]);
    }
    for m in &s.masses {
        columns.extend([
            ("x", m.x.as_slice()),
            ("v", &m.v),
            ("a", &m.a),
            ("x_expected", &m.x_expected),
            ("v_expected", &m.v_expected),
        ]);
    }
    for (name, col) in columns {
        if let Some(k) = col.iter().position(|x| !x.is_finite()) {
            return Err(format!("{name}[{k}] = {}", col[k]));
        }
    }
    Ok(())
}

/// A configuration inside the documented ranges (docs/numerical-safety.md).
#[derive(Clone, Debug)]
struct Draw {
    masses: Vec<(f64, f64, f64)>,
    valve: &'static str,
    nonlinear_flow: bool,
    timing: &'static str,
    rate_hz: f64,
    substeps: usize,
    delay: usize,
    correction: &'static str,
    prediction: PredictionChoice,
    feedforward: bool,
    noise_n: f64,
    bits: u32,
    pga_g: f64,
    interlocks: bool,
}

fn draw() -> impl Strategy<Value = Draw> {
    (
        proptest::collection::vec((1e3f64..2e4, 2e6f64..3e7, 0.0f64..0.05), 1..=3),
        prop_oneof![Just("15gpm"), Just("30gpm"), Just("90gpm")],
        any::<bool>(),
        prop_oneof![Just("analog"), Just("digital"), Just("mixed")],
        1024.0f64..8192.0,
        1usize..=8,
        0usize..=8,
        prop_oneof![Just("none"), Just("linear"), Just("nonlinear")],
        (
            proptest::sample::select(PredictionChoice::ALL.to_vec()),
            any::<bool>(),
        ),
        (0.0f64..200.0, prop_oneof![Just(0u32), 12u32..=16]),
        0.05f64..1.0,
        any::<bool>(),
    )
        .prop_map(
            |(
                masses,
                valve,
                nonlinear_flow,
                timing,
                rate_hz,
                substeps,
                delay,
                correction,
                (prediction, feedforward),
                (noise_n, bits),
                pga_g,
                interlocks,
            )| Draw {
                masses,
                valve,
                nonlinear_flow,
                timing,
                rate_hz,
                substeps,
                delay,
                correction,
                prediction,
                feedforward,
                noise_n,
                bits,
                pga_g,
                interlocks,
            },
        )
}

impl Draw {
    fn config(&self) -> LabConfig {
        let mut c = LabConfig::default();
        let s = &mut c.specimen;
        s.preset = "custom".into();
        s.masses_kg = self.masses.iter().map(|m| m.0).collect();
        s.story_stiffness_n_per_m = self.masses.iter().map(|m| m.1).collect();
        // Damping ratio zeta of each story alone: c = 2 zeta sqrt(k m).
        s.story_damping_n_s_per_m = self
            .masses
            .iter()
            .map(|&(m, k, z)| 2.0 * z * (k * m).sqrt())
            .collect();
        let preset = eft_lab::config::ValveConfig::preset(self.valve).unwrap();
        c.valve = eft_lab::config::ValveConfig {
            flow: if self.nonlinear_flow {
                eft_core::FlowLaw::Nonlinear
            } else {
                eft_core::FlowLaw::Linear
            },
            ..preset
        };
        let k = &mut c.controller;
        k.timing = Choice::from_name(self.timing).unwrap();
        k.rate_hz = self.rate_hz;
        k.substeps = self.substeps;
        k.delay_periods = self.delay;
        k.correction = Choice::from_name(self.correction).unwrap();
        k.prediction = self.prediction;
        k.feedforward = self.feedforward;
        c.sensors.load_cell.noise_std = self.noise_n;
        c.sensors.load_cell.bits = self.bits;
        c.sensors.load_cell.range = 4e5;
        c.interlocks.enabled = self.interlocks;
        c
    }
}

/// The property's configuration: 48 cases from a fixed seed, so that every run of the test
/// command checks the same configurations; `PROPTEST_CASES` and `PROPTEST_RNG_SEED` widen
/// or move the search.
fn property_config() -> ProptestConfig {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    ProptestConfig {
        cases: env("PROPTEST_CASES").map_or(48, |c| c as u32),
        rng_seed: RngSeed::Fixed(env("PROPTEST_RNG_SEED").unwrap_or(0x00ef_7001)),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Why a reported divergence is real, or the reason it is not. A linear loop (linear flow,
/// no nonlinear correction) may diverge only if its closed-loop eigenvalues
/// (eft_analysis) say it is unstable. A nonlinear one (the sqrt correction floors at
/// `min_root` once |p| passes ps, a tenfold gain) may be unstable only away from rest, so
/// its witness is the dynamics: at half the substep the same state must also diverge, or
/// at least grow past a tenth of the bound (a hundred times its physical limit) before the
/// record ends.
fn divergence_witness(cfg: &LabConfig, rec: &Record, e: &eft_core::Error) -> Result<(), String> {
    let linear = cfg.valve.flow == eft_core::FlowLaw::Linear
        && cfg.controller.correction != eft_core::Correction::Nonlinear;
    if linear {
        let model = eft_analysis::LinearModel::build(cfg).unwrap();
        return match eft_analysis::modes(&model).unwrap().stable {
            false => Ok(()),
            true => Err("a linear loop with stable eigenvalues diverged".into()),
        };
    }
    let &eft_core::Error::Diverged {
        var, index, bound, ..
    } = e
    else {
        return Err("not a divergence".into());
    };
    let mut finer = cfg.clone();
    finer.controller.substeps *= 2;
    let out = match run(rec, &finer, "run") {
        Err(LabError::Numerical(eft_core::Error::Diverged { .. })) => return Ok(()),
        Err(e) => return Err(format!("at half the substep: {e}")),
        Ok(out) => out,
    };
    let signal = match var {
        eft_core::StateVar::Displacement => &out.signals.masses[index].x,
        eft_core::StateVar::Velocity => &out.signals.masses[index].v,
        eft_core::StateVar::Pressure => &out.signals.actuators[index].pressure,
        eft_core::StateVar::Hysteretic => return Err("no hysteretic story was drawn".into()),
    };
    let peak = signal.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    match peak >= 0.1 * bound {
        true => Ok(()),
        false => Err(format!(
            "at half the substep {var:?} peaks at {peak:.4e} only"
        )),
    }
}

proptest! {
    #![proptest_config(property_config())]

    #[test]
    fn no_output_holds_a_nan(d in draw()) {
        let rec = elcentro()
            .segment(1.0, 2.5)
            .and_then(|r| r.scale_to_pga(d.pga_g * eft_io::record::G))
            .unwrap();
        let cfg = d.config();
        let out = match run(&rec, &cfg, "run") {
            Ok(o) => o,
            // A substep RK4 cannot integrate is refused before the run: not an output.
            Err(LabError::Numerical(eft_core::Error::UnstableStep { .. })) => return Ok(()),
            // An unstable loop stops with an error, not an output, and only an unstable one.
            Err(LabError::Numerical(e @ eft_core::Error::Diverged { value, bound, .. })) => {
                prop_assert!(!value.is_finite() || value.abs() > bound, "{e}");
                divergence_witness(&cfg, &rec, &e)
                    .map_err(|w| TestCaseError::fail(format!("{e}: {w}")))?;
                return Ok(());
            }
            Err(e) => return Err(TestCaseError::fail(format!("{e}"))),
        };
        signals_finite(&out).map_err(TestCaseError::fail)?;
        let json = serde_json::to_value(&out.summary).unwrap();
        all_finite(&json, "").map_err(TestCaseError::fail)?;
        // The MCAP is written from the same signals; its summary metadata is the same JSON.
        let mcap = tempfile::tempdir().unwrap();
        let path = mcap.path().join("run.mcap");
        eft_lab::mcap_out::write(
            &path,
            &rec,
            &[McapRun { config: &cfg, output: &out }],
            &McapOptions { decimate: 64, ..McapOptions::default() },
        )
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            // CDR: 4-byte header, then little-endian float64 fields.
            for f in m.data[4..].chunks_exact(8) {
                let x = f64::from_le_bytes(f.try_into().unwrap());
                prop_assert!(x.is_finite(), "{} holds {x}", m.channel.topic);
            }
        }
    }
}

/// The summary metadata records of an MCAP file, by variant.
fn mcap_summaries(bytes: &[u8]) -> BTreeMap<String, serde_json::Value> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .metadata_indexes
        .iter()
        .filter(|ix| ix.name == "eft.summary")
        .map(|ix| {
            let m = mcap::read::metadata(bytes, ix).unwrap();
            (
                m.metadata["variant"].clone(),
                serde_json::from_str(&m.metadata["json"]).unwrap(),
            )
        })
        .collect()
}

#[test]
fn an_unstable_loop_stops_naming_the_time_and_the_state() {
    // Twenty times the matched correction, no interlocks: positive velocity feedback that
    // grows until the state overflows.
    let mut cfg = LabConfig::default();
    cfg.controller.correction_gain = 20.0;
    cfg.interlocks.enabled = false;
    let rec = elcentro().segment(0.0, 10.0).unwrap();
    match run(&rec, &cfg, "run") {
        Err(
            e @ LabError::Numerical(eft_core::Error::Diverged {
                time, var, index, ..
            }),
        ) => {
            assert!(
                time > 0.0 && time <= rec.duration() + 1.0 / 4096.0,
                "{time}"
            );
            assert_eq!(index, 0);
            let msg = e.to_string();
            assert!(msg.contains(&format!("t = {time:.6} s")), "{msg}");
            assert!(msg.contains(&format!("{var:?}")), "{msg}");
        }
        Err(e) => panic!("expected a divergence, got {e}"),
        Ok(o) => panic!(
            "expected a divergence, got a run with peak force {} N",
            o.summary.actuators[0].peak_force_n
        ),
    }
}

#[test]
fn an_interlock_trip_reaches_the_summary_and_the_mcap() {
    // A 20 kN force limit; El Centro asks the paper's specimen for m PGA = 24.8 kN.
    let mut cfg = LabConfig::default();
    cfg.interlocks.force_n = 20e3;
    let rec = elcentro().segment(0.0, 4.0).unwrap();
    let out = run(&rec, &cfg, "run").unwrap();
    let trip = out.summary.interlock.clone().expect("no trip");
    assert_eq!(trip.limit, eft_core::Limit::Force);
    assert_eq!(trip.threshold, 20e3);
    assert!(trip.value.abs() > 20e3);
    // The trip comes within one controller period of the first sample beyond the limit,
    // and from then on every valve is closed (the safe state: zero spool).
    let s = &out.signals;
    let dt = s.dt;
    let first = s.actuators[0]
        .force
        .iter()
        .position(|f| f.abs() > 20e3)
        .expect("the force never passed the limit");
    let tripped_at = s.tripped.iter().position(|&t| t).expect("never tripped");
    assert!(
        tripped_at <= first + 1,
        "tripped at {tripped_at}, limit passed at {first}"
    );
    assert!((trip.time_s - s.time[tripped_at]).abs() <= dt * (1.0 + 1e-9));
    assert!(s.tripped[tripped_at..].iter().all(|&t| t));
    assert!(s.actuators[0].spool[tripped_at..].iter().all(|&a| a == 0.0));
    // Summary JSON and the MCAP's summary metadata both carry it.
    let json = serde_json::to_value(&out.summary).unwrap();
    assert_eq!(json["interlock"]["limit"], "force");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trip.mcap");
    eft_lab::mcap_out::write(
        &path,
        &rec,
        &[McapRun {
            config: &cfg,
            output: &out,
        }],
        &McapOptions::default(),
    )
    .unwrap();
    let meta = mcap_summaries(&std::fs::read(&path).unwrap());
    assert_eq!(meta["run"]["interlock"]["limit"], "force");
    assert_eq!(
        meta["run"]["interlock"]["time_s"].as_f64(),
        Some(trip.time_s)
    );
}
