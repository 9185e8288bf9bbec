//! The C example (`examples/c/eft_loop.c`) compiled with the system C compiler against the
//! static library cargo built for this test, run on El Centro, and its printed numbers
//! compared with the Rust run of the same configuration (`eft_lab::run::run`, what
//! `eft run --single` prints, and the core simulation built by `eft_lab::setup::Setup`);
//! then on a constant ground acceleration, against the static equilibrium known without
//! the code. `examples/c/bench.c` is compiled and run briefly so it cannot rot.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use eft_core::{Dense, Simulation};
use eft_io::record::{ReadOptions, read};
use eft_lab::config::LabConfig;
use eft_lab::setup::Setup;

/// The repository root (this crate is `crates/eft-capi`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `libeft.a` as cargo built it for this test run. Building the library for a test builds
/// every crate type it declares in the same compiler run, so the archive in this test's
/// `deps` directory is the code under test. (The copy one directory up is refreshed only by
/// `cargo build` and may be stale, so it is never used.) If the archive is missing (another
/// build layout), build it into this test's own directory: the cargo running this test
/// holds the lock of its own target directory.
fn static_library() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's path");
    let built = exe.parent().expect("deps directory").join("libeft.a");
    if built.is_file() {
        return built;
    }
    let target = Path::new(env!("CARGO_TARGET_TMPDIR")).join("eft-capi-build");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["build", "-p", "eft-capi", "--lib"])
        .env("CARGO_TARGET_DIR", &target)
        .current_dir(root())
        .status()
        .expect("cargo runs");
    assert!(status.success(), "cargo build -p eft-capi failed");
    let lib = target.join("debug/libeft.a");
    assert!(lib.is_file(), "{} missing after the build", lib.display());
    lib
}

/// Compile `source` (in examples/c) into this test's temporary directory.
fn compile(source: &str, name: &str) -> PathBuf {
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_example");
    std::fs::create_dir_all(&out_dir).expect("output directory");
    let exe = out_dir.join(name);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        // No contraction into fused multiply-adds: the C arithmetic of the example (the
        // record's unit, the metrics) rounds as Rust's does.
        .args(["-std=c11", "-O2", "-ffp-contract=off"])
        .args(["-Wall", "-Wextra", "-Wpedantic", "-Werror"])
        .arg("-I")
        .arg(root().join("crates/eft-capi/include"))
        .arg(root().join("examples/c").join(source))
        .arg(static_library())
        // What `rustc --print native-static-libs` lists for a Linux staticlib.
        .args(["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl"])
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("{cc} runs: {e}"));
    assert!(
        out.status.success(),
        "{cc} {source} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// Run `exe` with `args` from the repository root; its `key value` lines.
fn run_c(exe: &Path, args: &[&Path]) -> HashMap<String, f64> {
    let out = Command::new(exe)
        .args(args)
        .current_dir(root())
        .output()
        .expect("the C program runs");
    assert!(
        out.status.success(),
        "{} failed:\n{}",
        exe.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("UTF-8 output")
        .lines()
        .map(|l| {
            let (k, v) = l.split_once(' ').expect("`key value`");
            (k.to_owned(), v.parse().expect("a number"))
        })
        .collect()
}

/// `a` equals `b` to 1e-12 relative (the same code on both sides: in practice bit for bit).
fn assert_close(name: &str, a: f64, b: f64) {
    assert!(
        (a - b).abs() <= 1e-12 * b.abs().max(f64::MIN_POSITIVE),
        "{name}: C {a:e}, Rust {b:e}"
    );
}

/// Run the C loop on El Centro (`--best` or not) and compare every number it prints with
/// the Rust run of `config`: the summary `eft run --single --summary` writes, and the last
/// sample of the core simulation the lab builds. Returns the C program's output.
fn assert_c_loop_matches_rust(best: bool, config: &LabConfig) -> HashMap<String, f64> {
    // One executable per test: the tests run in parallel.
    let exe = compile(
        "eft_loop.c",
        if best { "eft_loop_best" } else { "eft_loop" },
    );
    let record_path = root().join("records/elcentro.csv");
    let flag = Path::new("--best");
    let args: Vec<&Path> = if best {
        vec![flag, &record_path]
    } else {
        vec![&record_path]
    };
    let c = run_c(&exe, &args);

    let record = read(&record_path, &ReadOptions::default()).expect("El Centro reads");
    let run = eft_lab::run::run(&record, config, "run").expect("the Rust run");
    let s = &run.summary;
    let a = &s.actuators[0];
    assert_eq!(c["steps"], s.steps as f64);
    assert_eq!(c["tripped"], 0.0);
    assert!(s.interlock.is_none());
    for (name, rust) in [
        ("peak_force_n", a.peak_force_n),
        ("peak_displacement_m", a.peak_displacement_m),
        ("peak_velocity_m_per_s", a.peak_velocity_m_per_s),
        ("peak_spool", a.peak_spool),
        ("peak_flow_m3_per_s", a.peak_flow_m3_per_s),
        ("force_normalised_error_pct", a.force.normalised_error_pct),
        ("force_peak_error_pct", a.force.peak_error_pct),
    ] {
        assert_close(name, c[name], rust);
    }

    // The last sample, from the core simulation the lab builds for this configuration.
    let setup = Setup::<1>::new(config, &record)
        .and_then(Setup::with_expected)
        .expect("the set-up");
    let mut sim: Simulation<1, _, Dense<1>> = setup.simulation().expect("the simulation");
    let mut last = None;
    for _ in 0..setup.periods {
        last = Some(sim.step().expect("a step"));
    }
    let last = last.expect("at least one period");
    for (name, rust) in [
        ("final_time_s", last.time),
        ("final_force_n", last.force[0]),
        ("final_displacement_m", last.x[0]),
        ("final_velocity_m_per_s", last.v[0]),
        ("final_acceleration_m_per_s2", last.a[0]),
        ("final_pressure_pa", last.pressure[0]),
        ("final_drive_volts", last.drive_volts[0]),
    ] {
        assert_close(name, c[name], rust);
    }
    // The period is 1 / 4096 s, and the run ends at the record's 31.18 s or before.
    assert_eq!(c["period_s"], 1.0 / 4096.0);
    assert!(c["final_time_s"] <= 31.18 && c["final_time_s"] > 31.18 - 1.0 / 4096.0);
    c
}

#[test]
fn the_c_loop_prints_the_rust_runs_numbers_on_el_centro() {
    let c = assert_c_loop_matches_rust(false, &LabConfig::default());
    // The controller alone, fed the simulation's measurements, gave the simulation's volts.
    assert_eq!(c["controller_max_volts_diff"], 0.0);
}

#[test]
fn the_c_loop_with_the_best_compensation_prints_the_rust_runs_numbers() {
    let best = eft_lab::run::comparison_set(&LabConfig::default())
        .into_iter()
        .find(|v| v.name == "best")
        .expect("the comparison set has `best`");
    let c = assert_c_loop_matches_rust(true, &best.config);
    // The controller alone reads the look-ahead at the ground samples t + T, t + 2T
    // directly, the simulation through the streamed command's interpolation at t + s1,
    // t + s2: equal to rounding (volts of order 1).
    assert!(c["controller_max_volts_diff"] <= 1e-12);
}

#[test]
fn the_c_loop_settles_to_the_static_equilibrium_under_a_constant_ground_acceleration() {
    // 0.1 g reached smoothly over 1 s, then held to 60 s, as a record. The paper's specimen
    // (m = 7940 kg, k = 11.8 MN/m, damping 0.63 % of critical) forgets the start within
    // e^(-zeta w t) = 1e-6; then F = -m ag and x = F / k, known without the code.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_example");
    std::fs::create_dir_all(&dir).expect("directory");
    let csv = dir.join("constant.csv");
    let mut text = String::from("time_s,accel_g\n");
    for k in 0..=6000 {
        let t = k as f64 * 0.01;
        let g = if t < 1.0 {
            0.1 * 0.5 * (1.0 - (std::f64::consts::PI * t).cos())
        } else {
            0.1
        };
        text.push_str(&format!("{t:.2},{g:e}\n"));
    }
    std::fs::write(&csv, text).expect("write the record");
    let c = run_c(&compile("eft_loop.c", "eft_loop_constant"), &[&csv]);
    let force = -7940.0 * 0.1 * 9.806_65;
    let x = force / 11.8e6;
    let (f_c, x_c) = (c["final_force_n"], c["final_displacement_m"]);
    assert!(
        (f_c - force).abs() <= 1e-5 * force.abs(),
        "F {f_c} vs {force}"
    );
    assert!((x_c - x).abs() <= 1e-5 * x.abs(), "x {x_c} vs {x}");
    assert_eq!(c["tripped"], 0.0);
}

#[test]
fn the_c_benchmark_builds_and_runs() {
    let c = run_c(&compile("bench.c", "bench"), &[Path::new("20000")]);
    assert_eq!(c["steps"], 20000.0);
    assert!(c["sim_step_ns"] > 0.0 && c["controller_update_ns"] > 0.0);
}
