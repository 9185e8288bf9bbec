//! `eft report`, `eft rate-study` and `eft robustness` through the real binary: outputs
//! written, bad input refused with exit code 2 and nothing left behind.

use std::process::Command;

fn eft() -> Command {
    Command::new(env!("CARGO_BIN_EXE_eft"))
}

fn record() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../records/elcentro.csv").to_string()
}

#[test]
fn a_study_writes_its_csv_and_report_and_the_report_command_reads_it_back() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("rate.csv");
    let html = dir.path().join("rate.html");
    let out = eft()
        .args(["rate-study", "--record", &record(), "--to", "3"])
        .args([
            "--rates",
            "1024,2048",
            "--delays",
            "1",
            "--timings",
            "digital",
        ])
        .args(["--remedies", "correction,feedforward", "--out"])
        .arg(&csv)
        .arg("--report")
        .arg(&html)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 5, "{text}");
    assert!(std::fs::read_to_string(&html).unwrap().contains("<svg"));
    let again = dir.path().join("again.html");
    let figs = dir.path().join("figs");
    let out = eft()
        .arg("report")
        .arg(&csv)
        .arg("--out")
        .arg(&again)
        .arg("--figures")
        .arg(&figs)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(figs.join("force_normalised_error_pct-0.png").exists());
    // Without --force an existing output is refused.
    let out = eft()
        .arg("report")
        .arg(&csv)
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn bad_inputs_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("r.html");
    let out = eft()
        .arg("report")
        .arg(dir.path().join("missing.mcap"))
        .arg("--out")
        .arg(&html)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.mcap"));
    assert!(!html.exists());
    let csv = dir.path().join("r.csv");
    let out = eft()
        .args([
            "robustness",
            "--record",
            &record(),
            "--factors",
            "bogus",
            "--out",
        ])
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus"));
    assert!(!csv.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
