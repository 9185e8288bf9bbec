//! Twenty masses from a thread with a small stack: eft-core keeps every array inline, so a
//! 20-mass simulation with its propagator needs megabytes of stack to set up. Every eft-lab entry point must
//! move that work onto a thread with `eft_lab::stack::SIMULATION_STACK`, whatever thread
//! calls it (a Python thread, a rayon worker, a 512 KiB thread here).

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::batch::Sweep;
use eft_lab::config::LabConfig;

fn elcentro(to: f64) -> Record {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("records/elcentro.csv");
    read(path, &ReadOptions::default())
        .unwrap()
        .segment(0.0, to)
        .unwrap()
}

/// A 20-story shear building with the paper's story per floor (stiffened so its first
/// mode stays near the paper's 6 Hz), at 1024 Hz so the test stays short.
fn twenty() -> LabConfig {
    let mut c = LabConfig::default();
    let s = &mut c.specimen;
    s.preset = "custom".into();
    s.masses_kg = vec![7940.0; 20];
    s.story_stiffness_n_per_m = vec![11.8e6 * 20.0 * 20.0; 20];
    s.story_damping_n_s_per_m = vec![12200.0; 20];
    c.controller.rate_hz = 1024.0;
    c.controller.substeps = 16;
    c
}

/// Run `f` on a thread of 512 KiB, far less than setting up one 20-mass `Simulation`.
fn on_small_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .stack_size(512 << 10)
            .spawn_scoped(s, f)
            .unwrap()
            .join()
            .unwrap()
    })
}

#[test]
fn twenty_masses_run_from_a_small_thread_as_from_the_main_one() {
    let rec = elcentro(0.25);
    let cfg = twenty();
    let main = eft_lab::run::run(&rec, &cfg, "run").unwrap();
    let small = on_small_stack(|| eft_lab::run::run(&rec, &cfg, "run").unwrap());
    assert_eq!(main.signals.masses.len(), 20);
    assert_eq!(main.signals.masses[19].x, small.signals.masses[19].x);
    assert_eq!(
        main.signals.actuators[0].force,
        small.signals.actuators[0].force
    );
    // The comparison set runs its variants on rayon's global pool (2 MiB workers).
    let variants = eft_lab::run::comparison_set(&cfg);
    let all = on_small_stack(|| eft_lab::run::run_all(&rec, &variants).unwrap());
    assert_eq!(all.len(), variants.len());
    assert!(all.iter().all(|o| o.signals.masses.len() == 20));
}

#[test]
fn twenty_masses_analyse_validate_and_envelope_from_a_small_thread() {
    let rec = elcentro(0.25);
    let cfg = twenty();
    on_small_stack(|| {
        eft_lab::config::validate(&cfg).unwrap();
        let model = eft_analysis::LinearModel::build(&cfg).unwrap();
        assert_eq!(model.states(), 60);
        eft_lab::envelope::demand(&rec, &cfg).unwrap();
    });
}

#[test]
fn a_twenty_mass_sweep_runs_on_two_workers() {
    let rec = elcentro(0.25);
    let sweep = [(
        "valve.preset".to_string(),
        vec![toml::Value::from("30gpm"), toml::Value::from("90gpm")],
    )];
    let s = Sweep::from_parts(vec![rec], twenty(), &sweep).unwrap();
    let rows = on_small_stack(|| s.run_rows(2).unwrap());
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert!(r.error.is_none(), "{:?}", r.error);
    }
}
