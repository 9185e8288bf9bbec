//! `run_summary` (the sweep path: only the four tracked signals kept, peaks folded as the
//! loop runs) against `run` (every signal stored, peaks and metrics over the stored
//! vectors afterwards): two ways of computing the same summary, which must agree bit for
//! bit, with and without an interlock trip, model mismatch or the controller's expected
//! response.

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::config::LabConfig;
use eft_lab::run::{run, run_summary};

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
