//! The one construction path (`Setup`) and the one dotted-key setter (`LabConfig::set`).

use eft_io::{Record, Units};
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::setup::{MAX_PERIODS, Setup};

fn record(dt: f64, n: usize) -> Record {
    let accel = (0..n).map(|k| (k as f64 * 0.37).sin()).collect();
    Record::from_samples(dt, accel, "test", Units::MPerS2).unwrap()
}

fn field_key(e: LabError) -> String {
    match e {
        LabError::Field { key, .. } => key,
        other => panic!("expected a field error, got {other}"),
    }
}

#[test]
fn a_record_of_one_second_takes_rate_plus_one_periods() {
    // 101 samples at 10 ms span exactly 1 s: samples at t = 0, T, ..., 1 s.
    let rec = record(0.01, 101);
    for rate in [512.0, 1024.0, 4096.0] {
        let mut cfg = LabConfig::default();
        cfg.controller.rate_hz = rate;
        let setup = Setup::<1>::new(&cfg, &rec).unwrap();
        assert_eq!(setup.periods, rate as usize + 1);
        assert_eq!(setup.period, 1.0 / rate);
    }
}

#[test]
fn the_expected_response_is_the_static_one_under_a_constant_acceleration() {
    // Constant ground acceleration ag on an SDOF: x settles at -m ag / k (relative).
    let accel = vec![1.0; 20_001];
    let rec = Record::from_samples(1e-3, accel, "step", Units::MPerS2).unwrap();
    let cfg = LabConfig::default();
    let setup = Setup::<1>::new(&cfg, &rec)
        .unwrap()
        .with_expected()
        .unwrap();
    let truth = setup.true_response().unwrap();
    let (m, k) = (
        cfg.specimen.masses_kg[0],
        cfg.specimen.story_stiffness_n_per_m[0],
    );
    let settled = truth.0.last().unwrap()[0];
    assert!(
        (settled - (-m / k)).abs() < 1e-3 * m / k,
        "{settled} vs {}",
        -m / k
    );
}

#[test]
fn periods_beyond_the_limit_are_refused_before_anything_is_allocated() {
    // Two samples 1e10 s apart at 4096 Hz would be 4e13 periods (hundreds of terabytes).
    let rec = record(1e10, 2);
    let e = Setup::<1>::new(&LabConfig::default(), &rec).unwrap_err();
    assert_eq!(field_key(e), "controller.rate_hz");
    let e = Setup::<1>::with_periods(&LabConfig::default(), &rec, MAX_PERIODS + 1).unwrap_err();
    assert_eq!(field_key(e), "duration");
}

#[test]
fn set_coerces_integers_where_the_key_holds_floats() {
    let mut cfg = LabConfig::default();
    cfg.set("controller.rate_hz", toml::Value::Integer(2048))
        .unwrap();
    assert_eq!(cfg.controller.rate_hz, 2048.0);
    cfg.set(
        "specimen.masses_kg",
        toml::Value::Array(vec![1000.into(), 2000.into()]),
    )
    .unwrap();
    assert_eq!(cfg.specimen.masses_kg, vec![1000.0, 2000.0]);
    cfg.set("sensors.lvdt.noise_std", toml::Value::Float(1e-5))
        .unwrap();
    assert_eq!(cfg.sensors.lvdt.noise_std, 1e-5);
    assert_eq!(
        cfg.get("sensors.lvdt.noise_std").unwrap(),
        toml::Value::Float(1e-5)
    );
}

#[test]
fn a_valve_preset_replaces_the_section_and_keeps_the_flow_law() {
    let mut cfg = LabConfig::default();
    cfg.set("valve.flow", "nonlinear".into()).unwrap();
    cfg.set("valve.preset", "30gpm".into()).unwrap();
    assert_eq!(cfg.valve.rated_flow_gpm, 30.0);
    assert_eq!(cfg.valve.stages, eft_lab::config::Stages::Two);
    assert_eq!(cfg.valve.flow, eft_core::FlowLaw::Nonlinear);
}

#[test]
fn bad_keys_and_values_name_the_key_and_change_nothing() {
    let mut cfg = LabConfig::default();
    let before = cfg.clone();
    for (key, value) in [
        ("controller.no_such_key", toml::Value::Float(1.0)),
        ("no_section.rate_hz", toml::Value::Float(1.0)),
        ("controller", toml::Value::Float(1.0)),
        ("controller.rate_hz", toml::Value::from("fast")),
        ("valve.preset", toml::Value::from("7gpm")),
    ] {
        let e = cfg.set(key, value).unwrap_err();
        assert_eq!(field_key(e), key);
        assert_eq!(cfg, before, "{key} changed the configuration");
    }
    assert!(cfg.get("controller.no_such_key").is_err());
}

#[test]
fn every_listed_key_reads_back_and_sets_to_itself() {
    let cfg = LabConfig::default();
    let keys = cfg.keys().unwrap();
    assert!(keys.contains(&"controller.rate_hz".to_string()));
    assert!(keys.contains(&"sensors.load_cell.bits".to_string()));
    for key in keys {
        let mut c = cfg.clone();
        let v = c.get(&key).unwrap();
        c.set(&key, v).unwrap_or_else(|e| panic!("{key}: {e}"));
        assert_eq!(c, cfg, "{key}");
    }
}

/// A linear shear building of `n` masses with the paper's story at every floor.
fn building(n: usize) -> LabConfig {
    let mut c = LabConfig::default();
    c.set("specimen.preset", toml::Value::from("custom"))
        .unwrap();
    let s = &mut c.specimen;
    s.masses_kg = vec![7940.0; n];
    s.story_stiffness_n_per_m = vec![11.8e6 * (n * n) as f64; n];
    s.story_damping_n_s_per_m = vec![12200.0; n];
    c
}

#[test]
fn the_propagator_is_stored_up_to_twenty_masses_and_fifty_are_refused_by_name() {
    let rec = record(0.01, 5);
    // Auto picks the propagator for a linear building under digital timing up to
    // PROPAGATOR_MAX_N = 24, so where the 20-mass run does not use it, it was not stored.
    let twenty = eft_lab::run::run(&rec, &building(20), "run").unwrap();
    assert!(twenty.summary.propagator);
    let mut rk4 = building(20);
    rk4.set("controller.integrator", toml::Value::from("rk4"))
        .unwrap();
    let by_rk4 = eft_lab::run::run(&rec, &rk4, "run").unwrap();
    assert!(!by_rk4.summary.propagator);
    // The two integrate the same RK4 map, so they agree to rounding (independent paths:
    // a precomputed 60 x 60 map against four derivative evaluations per substep).
    let (a, b) = (&twenty.signals.masses[19].x, &by_rk4.signals.masses[19].x);
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.0);
    for (p, q) in a.iter().zip(b) {
        assert!((p - q).abs() <= 1e-9 * scale, "{p} vs {q}");
    }
    // No count above 20 is compiled (a count above 24 would carry no propagator: eft-core's
    // tests/integration/integrator.rs): 50 masses are refused naming the key and the counts.
    let e = eft_lab::run::run(&rec, &building(50), "run").unwrap_err();
    assert!(e.to_string().contains("supported: [1, 2"), "{e}");
    assert_eq!(field_key(e), "specimen.masses_kg");
}

#[test]
fn every_key_has_its_doc_comment_and_nothing_else_is_documented() {
    let docs = eft_lab::config::field_docs();
    let keys = LabConfig::default().keys().unwrap();
    let documented: Vec<&String> = docs.keys().collect();
    let mut listed: Vec<&String> = keys.iter().collect();
    listed.sort();
    assert_eq!(documented, listed);
    for (key, doc) in &docs {
        assert!(doc.len() > 8, "{key}: {doc:?}");
    }
    // The text is the field's doc comment, lines joined (config/mod.rs, ControllerConfig
    // and SensorConfig), under every sensor channel alike.
    assert_eq!(
        docs["controller.seed"], "Seed of the sensor noise.",
        "controller.seed"
    );
    assert_eq!(
        docs["sensors.lvdt.bits"],
        docs["sensors.accelerometer.bits"]
    );
    assert!(docs["sensors.lvdt.bits"].starts_with("ADC bits"));
}
