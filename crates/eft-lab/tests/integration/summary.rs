//! `run_summary` (the sweep path: only the four tracked signals kept, peaks folded as the
//! loop runs) against `run` (every signal stored, peaks and metrics over the stored
//! vectors afterwards): two ways of computing the same summary, which must agree bit for
//! bit, with and without an interlock trip, model mismatch or the controller's expected
//! response; and the force command a long run recomputes against the stored one.

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::config::LabConfig;
use eft_lab::metrics::{
    Samples, Tracking, band_amplitude_ratio, band_amplitude_ratio_of, tracking, tracking_of,
};
use eft_lab::run::{ForceCommand, run, run_summary};
use eft_lab::setup::Setup;

fn elcentro(to: f64) -> Record {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records/elcentro.csv");
    read(path, &ReadOptions::default())
        .unwrap()
        .segment(0.0, to)
        .unwrap()
}

fn check(cfg: &LabConfig, to: f64) {
    let rec = elcentro(to);
    let whole = run(&rec, cfg, "v").unwrap().summary;
    // Twice: the second run reuses this thread's buffers from the first.
    for _ in 0..2 {
        let summary = run_summary(&rec, cfg, "v").unwrap();
        assert_eq!(
            serde_json::to_string(&summary).unwrap(),
            serde_json::to_string(&whole).unwrap()
        );
    }
}

#[test]
fn the_default_run() {
    check(&LabConfig::default(), 8.0);
}

#[test]
fn a_tripped_two_mass_nonlinear_run() {
    // A force limit low enough that the first seconds of El Centro trip it (the premise,
    // asserted below).
    let cfg = crate::stream::two_mass_nonlinear(10e3);
    let rec = elcentro(6.0);
    let whole = run(&rec, &cfg, "v").unwrap().summary;
    assert!(whole.interlock.is_some(), "the premise: this run trips");
    check(&cfg, 6.0);
}

#[test]
fn a_mismatched_model_with_the_precorrected_velocity() {
    let mut cfg = LabConfig::default();
    cfg.controller.velocity_source = eft_core::VelocitySource::Precorrected;
    cfg.controller.assumed_stiffness_scale = 1.2;
    cfg.controller.assumed_mass_scale = 0.95;
    check(&cfg, 6.0);
}

/// The force command recomputed from the record (what a summary run longer than
/// `STORED_COMMAND_PERIODS` reads instead of storing it) is the stored command bit for bit,
/// and gives its metrics bit for bit: with the controller assuming other masses than the
/// true ones, and on a tripped two-mass run.
fn check_recomputed_command<const N: usize>(cfg: &LabConfig, to: f64) {
    let rec = elcentro(to);
    let out = run(&rec, cfg, "v").unwrap();
    let setup = Setup::<N>::new(cfg, &rec).unwrap();
    let dt = out.signals.dt;
    for (i, a) in out.signals.actuators.iter().enumerate() {
        let (stored, force) = (&a.force_cmd, &a.force);
        let cmd = ForceCommand::new(&setup, i, stored.len()).unwrap();
        assert_eq!(cmd.len(), stored.len());
        for (k, v) in stored.iter().enumerate() {
            assert_eq!(cmd.at(k).to_bits(), v.to_bits(), "actuator {i}, period {k}");
        }
        let bits =
            |t: Tracking| [t.delay_ms, t.normalised_error_pct, t.peak_error_pct].map(f64::to_bits);
        assert_eq!(
            bits(tracking_of(force, &cmd, dt, 0.1)),
            bits(tracking(force, stored, dt, 0.1))
        );
        let (lo, hi) = (5.0, 7.0);
        assert_eq!(
            band_amplitude_ratio_of(force, &cmd, dt, lo, hi).to_bits(),
            band_amplitude_ratio(force, stored, dt, lo, hi).to_bits()
        );
    }
    assert!(ForceCommand::new(&setup, N, 1).is_none());
}

#[test]
fn the_force_command_recomputed_from_the_record_is_the_stored_one() {
    let mut mismatched = LabConfig::default();
    mismatched.controller.assumed_mass_scale = 0.95;
    check_recomputed_command::<1>(&mismatched, 6.0);
    check_recomputed_command::<2>(&crate::stream::two_mass_nonlinear(10e3), 6.0);
}

#[test]
fn a_sweeps_rows_sharing_an_expected_response_are_the_rows_run_alone() {
    // Two gains (one trips), two record scales, two rates: eight rows in four groups that
    // share one expected response each (the same record, scale and grid). A row that read
    // another group's copy (another scale or rate) would differ.
    let mut cfg = LabConfig::default();
    cfg.controller.correction = eft_core::Correction::Linear;
    let sweep = [
        (
            "controller.correction_gain".to_string(),
            vec![toml::Value::Float(0.9), toml::Value::Float(1.3)],
        ),
        (
            "record.scale".to_string(),
            vec![toml::Value::Float(1.0), toml::Value::Float(2.0)],
        ),
        (
            "controller.rate_hz".to_string(),
            vec![toml::Value::Integer(1024), toml::Value::Integer(2048)],
        ),
    ];
    let sweep = eft_lab::batch::Sweep::from_parts(vec![elcentro(6.0)], cfg, &sweep).unwrap();
    let alone: Vec<String> = sweep
        .runs
        .iter()
        .map(|spec| {
            let (cfg, scale) = sweep.config_of(spec).unwrap();
            let rec = sweep.records[spec.record].scale(scale).unwrap();
            let s = run_summary(&rec, &cfg, &format!("run{}", spec.id)).unwrap();
            serde_json::to_string(&s).unwrap()
        })
        .collect();
    let trips = sweep
        .run_rows(1)
        .unwrap()
        .iter()
        .filter(|r| r.summary.as_ref().unwrap().interlock.is_some())
        .count();
    assert_eq!(trips, 4, "the premise: the higher gain trips");
    for threads in [1, 2] {
        let rows = sweep.run_rows(threads).unwrap();
        for (row, alone) in rows.iter().zip(&alone) {
            let shared = serde_json::to_string(row.summary.as_ref().unwrap()).unwrap();
            assert_eq!(&shared, alone, "row {} on {threads} threads", row.id);
        }
    }
}
