//! `eft analyze` through the real binary: the Bode CSV against the closed form of
//! docs/model.md, and the output rules.

use std::path::Path;
use std::process::{Command, Output};

fn eft(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eft"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("eft runs")
}

#[test]
fn analog_bode_csv_is_the_closed_form_and_outputs_are_not_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["analyze", "--timing", "analog", "--out", "bode.csv"];
    let out = eft(&args, dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("stable: yes"), "{table}");
    assert!(
        table.contains("force loop") && table.contains("structure mode 1"),
        "{table}"
    );
    let csv = std::fs::read_to_string(dir.path().join("bode.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = head
        .iter()
        .position(|h| *h == "no-correction.F0/f.mag")
        .unwrap();
    // Paper specimen, 90 gpm valve (a = (A / C12) Kv Kc CF), no correction:
    // F/f = a (m s^2 + c s + k) / ((s + a)(m s^2 + c s + k) + kh s).
    let (m, k, c) = (7940.0_f64, 11.8e6_f64, 12.2e3_f64);
    let (area, c12, cf, kc) = (0.0174_f64, 1.93e-12_f64, 2.8e-5_f64, 0.07_f64);
    let kv = 90.0 * 3.785_411_784e-3 / 60.0 * (17.2e6_f64 / (1000.0 * 6_894.757_293_168)).sqrt();
    let a = area / c12 * kv * kc * cf;
    let kh = area * area / c12;
    let mut rows = 0;
    let mut deepest = f64::INFINITY;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let w = 2.0 * std::f64::consts::PI * v[0];
        // s = i w: m s^2 + c s + k = (k - m w^2) + i c w.
        let (sr, si) = (k - m * w * w, c * w);
        // (s + a) S + kh s = (a + i w)(sr + i si) + i kh w.
        let (dr, di) = (a * sr - w * si, a * si + w * sr + kh * w);
        let exact = a * (sr.hypot(si)) / dr.hypot(di);
        assert!(
            (v[col] - exact).abs() < 1e-6 * exact,
            "{} Hz: {} vs {exact}",
            v[0],
            v[col]
        );
        deepest = deepest.min(v[col]);
        rows += 1;
    }
    assert_eq!(rows, 400);
    // The dip at fn (the paper's Fig. 6).
    assert!(deepest < 0.1, "{deepest}");
    // An existing output is refused (exit 2) and left alone without --force.
    let again = eft(&args, dir.path());
    assert_eq!(again.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("bode.csv")).unwrap(),
        csv
    );
}

#[test]
fn default_digital_loop_is_stable_with_its_delay_line_pole() {
    let dir = tempfile::tempdir().unwrap();
    let out = eft(&["analyze"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("stable: yes") && table.contains("delay line"),
        "{table}"
    );
}

#[test]
fn bode_plots_are_written_with_the_variants_and_the_natural_frequency() {
    let dir = tempfile::tempdir().unwrap();
    let out = eft(
        &["analyze", "--timing", "analog", "--plot", "bode"],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // fn of the paper's specimen: sqrt(k/m) / 2 pi with k = 11.8 MN/m, m = 7940 kg.
    let fn_hz = (11.8e6_f64 / 7940.0).sqrt() / (2.0 * std::f64::consts::PI);
    let marker = format!("fn = {fn_hz:.3} Hz");
    for what in ["force", "displacement"] {
        let svg = std::fs::read_to_string(dir.path().join(format!("bode-{what}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{what}");
        for text in ["no-correction", "linear", "best", marker.as_str()] {
            assert!(svg.contains(text), "{what}: no {text:?}");
        }
        let png = std::fs::read(dir.path().join(format!("bode-{what}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000,
            "{what}"
        );
    }
    // The plots follow the output rules: refused when present, unless --force.
    let again = eft(&["analyze", "--plot", "bode"], dir.path());
    assert_eq!(again.status.code(), Some(2));
}
