//! `eft rt`, the paced loop, through the real binary.

use std::path::Path;
use std::process::Command;

fn elcentro() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../records/elcentro.csv")
        .display()
        .to_string()
}

fn rt(args: &[&str], dir: &Path) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_eft"))
        .arg("rt")
        .args(args)
        .arg("--json")
        .current_dir(dir)
        .output()
        .expect("eft runs");
    assert!(
        out.status.success(),
        "eft rt {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn rt_reports_every_field_and_streams_the_same_signals_as_a_plain_run() {
    let dir = tempfile::tempdir().unwrap();
    let rec = elcentro();
    let j = rt(
        &[
            "--record",
            &rec,
            "--rate",
            "2048",
            "--duration",
            "0.25",
            "--out",
            "rt.csv",
        ],
        dir.path(),
    );
    // 2048 Hz for 0.25 s.
    assert_eq!(j["periods"].as_u64(), Some(512));
    assert_eq!(j["rate_hz"].as_f64(), Some(2048.0));
    assert_eq!(j["period_ns"].as_u64(), Some(488_281));
    assert_eq!(j["mode"].as_str(), Some("simulation"));
    for timing in ["compute_ns", "wake_latency_ns"] {
        let t = &j[timing];
        let p: Vec<u64> = ["p50", "p99", "p99_99", "max"]
            .iter()
            .map(|k| t[k].as_u64().unwrap_or_else(|| panic!("{timing}.{k}")))
            .collect();
        assert!(p.windows(2).all(|w| w[0] <= w[1]), "{timing} {p:?}");
    }
    assert!(j["compute_ns"]["p50"].as_u64().unwrap() > 0);
    for key in ["sched_fifo", "memory_locked"] {
        assert!(j[key].is_boolean(), "{key}");
    }
    assert!(j["warnings"].is_array());
    assert!(j["deadline_misses"].as_u64().unwrap() <= 512);
    assert_eq!(j["samples_streamed"].as_u64(), Some(512));
    assert_eq!(j["samples_dropped"].as_u64(), Some(0));

    // The streamed signals against a plain, unpaced run of the same configuration.
    let mut cfg = eft_lab::config::LabConfig::default();
    cfg.controller.rate_hz = 2048.0;
    let record = eft_io::record::read(&rec, &Default::default()).unwrap();
    let plain = eft_lab::run::run(&record, &cfg, "plain").unwrap().signals;
    let text = std::fs::read_to_string(dir.path().join("rt.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 512);
    let a = &plain.actuators[0];
    let m = &plain.masses[0];
    let checks: [(&str, &[f64]); 6] = [
        ("time_s", &plain.time),
        ("force_cmd_0", &a.force_cmd),
        ("force_0", &a.force),
        ("x_0", &m.x),
        ("v_0", &m.v),
        ("drive_volts_0", &a.drive_volts),
    ];
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[col("period")].parse::<usize>().unwrap(), k);
        for (name, reference) in checks {
            let v: f64 = row[col(name)].parse().unwrap();
            assert_eq!(v, reference[k], "{name} at period {k}");
        }
    }
    // The run moved: the comparison is not of zeros.
    let peak_force = a.force[..512].iter().fold(0.0_f64, |p, f| p.max(f.abs()));
    assert!(peak_force > 100.0, "peak force {peak_force} N");
}

#[test]
fn rt_controller_only_runs_rate_times_duration_periods() {
    let dir = tempfile::tempdir().unwrap();
    let j = rt(
        &[
            "--record",
            &elcentro(),
            "--controller-only",
            "--rate",
            "4096",
            "--duration",
            "0.2",
            "--no-rt",
        ],
        dir.path(),
    );
    // round(4096 × 0.2) = round(819.2).
    assert_eq!(j["periods"].as_u64(), Some(819));
    assert_eq!(j["mode"].as_str(), Some("controller-only"));
    assert_eq!(j["sched_fifo"].as_bool(), Some(false));
    assert_eq!(j["samples_streamed"].as_u64(), Some(819));
}

#[test]
fn rt_refuses_a_non_positive_duration_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_eft"))
        .args([
            "rt",
            "--record",
            &elcentro(),
            "--duration",
            "0",
            "--out",
            "x.csv",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("duration"));
    assert!(!dir.path().join("x.csv").exists(), "nothing written");
}
