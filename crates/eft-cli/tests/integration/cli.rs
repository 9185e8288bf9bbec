//! The real `eft` binary on the shipped records and on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn eft(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eft"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("eft runs")
}

fn records() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records")
}

fn record(name: &str) -> String {
    records().join(name).display().to_string()
}

fn summary(dir: &Path, args: &[&str]) -> serde_json::Value {
    let mut all = args.to_vec();
    all.extend(["--summary", "s.json", "--no-mcap", "--force"]);
    let out = eft(&all, dir);
    assert!(
        out.status.success(),
        "eft {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap()
}

#[test]
fn default_run_reproduces_the_expected_response_and_correction_restores_fn() {
    let dir = tempfile::tempdir().unwrap();
    let s = summary(dir.path(), &["run", "--record", &record("elcentro.csv")]);
    let runs = s["runs"].as_array().unwrap();
    let names: Vec<&str> = runs
        .iter()
        .map(|r| r["variant"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["no-correction", "linear", "best"]);
    for r in runs {
        let a = &r["actuators"][0];
        // The expected (base-excited) peak: 6.86076 mm exactly (records/README.md).
        let peak = a["peak_expected_displacement_m"].as_f64().unwrap() * 1e3;
        assert!(
            (peak - 6.8608).abs() / 6.8608 < 5e-4,
            "expected peak {peak} mm"
        );
        assert_eq!(r["rate_hz"].as_f64().unwrap(), 4096.0);
    }
    let ratio = |i: usize| {
        runs[i]["actuators"][0]["fourier_ratio_near_fn"]
            .as_f64()
            .unwrap()
    };
    // Without correction the actuator cannot push at fn (Fig. 6c); with it, it can (Fig. 10c).
    assert!(ratio(0) < 0.1, "uncorrected ratio {}", ratio(0));
    assert!(
        ratio(1) > 0.9 && ratio(2) > 0.9,
        "corrected ratios {} {}",
        ratio(1),
        ratio(2)
    );
    // Best mode: force within 2 % and displacement within 3 % (normalised error).
    let best = &runs[2]["actuators"][0];
    assert!(best["force"]["normalised_error_pct"].as_f64().unwrap() < 2.0);
    assert!(
        best["displacement"]["normalised_error_pct"]
            .as_f64()
            .unwrap()
            < 3.0
    );
    assert!(runs.iter().all(|r| r["interlock"].is_null()));
}

#[test]
fn the_table_is_printed() {
    let dir = tempfile::tempdir().unwrap();
    let out = eft(
        &[
            "run",
            "--record",
            &record("elcentro.csv"),
            "--no-mcap",
            "--to",
            "3",
        ],
        dir.path(),
    );
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for word in [
        "no-correction",
        "linear",
        "best",
        "near fn",
        "interlock",
        "PGA",
    ] {
        assert!(text.contains(word), "missing {word} in\n{text}");
    }
}

/// (file, npts, dt, PGA in g, PGA time) from records/README.md.
const SHIPPED: [(&str, usize, f64, f64, f64); 5] = [
    ("elcentro.csv", 1560, 0.02, -0.31882, 2.04),
    ("RSN6_IMPVALL_I-ELC180.AT2", 5372, 0.01, -0.2808, 2.18),
    ("RSN753_LOMAP_CLS000.AT2", 7997, 0.005, 0.6447, 2.62),
    ("RSN1690_NORTH151_SYL360.AT2", 1000, 0.02, -0.0619, 4.66),
    ("RSN77_SFERN_PUL164.AT2", 4172, 0.01, 1.2190, 7.75),
];

#[test]
fn every_shipped_record_reads_with_its_published_facts() {
    let dir = tempfile::tempdir().unwrap();
    for (file, npts, dt, pga, t) in SHIPPED {
        // A short segment keeps the run quick; the facts are of the whole file first.
        let s = summary(
            dir.path(),
            &[
                "run",
                "--record",
                &record(file),
                "--single",
                "--rate",
                "1024",
            ],
        );
        let r = &s["record"];
        assert_eq!(r["npts"].as_u64().unwrap() as usize, npts, "{file}");
        assert!((r["dt_s"].as_f64().unwrap() - dt).abs() < 1e-12, "{file}");
        let got = r["pga_g"].as_f64().unwrap();
        assert!((got - pga).abs() < 5e-5, "{file}: PGA {got} g vs {pga}");
        assert!(
            (r["pga_time_s"].as_f64().unwrap() - t).abs() <= 0.005,
            "{file}"
        );
    }
}

#[test]
fn units_segment_and_scale_flags() {
    let dir = tempfile::tempdir().unwrap();
    let csv = record("elcentro.csv");
    let base = [
        "run",
        "--record",
        csv.as_str(),
        "--single",
        "--rate",
        "1024",
    ];
    // The column read as m/s^2 instead of g: PGA 0.31882 m/s^2 = 0.31882 / 9.80665 g.
    let mut a = base.to_vec();
    a.extend(["--units", "m/s2"]);
    let s = summary(dir.path(), &a);
    assert!((s["record"]["pga_m_s2"].as_f64().unwrap() + 0.31882).abs() < 1e-12);
    let mut a = base.to_vec();
    a.extend(["--units", "gal"]);
    let s = summary(dir.path(), &a);
    assert!((s["record"]["pga_m_s2"].as_f64().unwrap() + 0.0031882).abs() < 1e-12);
    // Segment 1-5 s of a 0.02 s record: 201 samples; the PGA (2.04 s) now at 1.04 s.
    let mut a = base.to_vec();
    a.extend(["--from", "1", "--to", "5"]);
    let s = summary(dir.path(), &a);
    assert_eq!(s["record"]["npts"].as_u64().unwrap(), 201);
    assert!((s["record"]["pga_time_s"].as_f64().unwrap() - 1.04).abs() < 1e-9);
    // Scale and scale-to-PGA.
    let mut a = base.to_vec();
    a.extend(["--to", "5", "--scale", "2"]);
    let s = summary(dir.path(), &a);
    assert!((s["record"]["pga_g"].as_f64().unwrap() + 0.63764).abs() < 1e-9);
    let mut a = base.to_vec();
    a.extend(["--to", "5", "--pga", "0.5"]);
    let s = summary(dir.path(), &a);
    assert!((s["record"]["pga_g"].as_f64().unwrap().abs() - 0.5).abs() < 1e-12);
    // The expected displacement scales with the record (linear specimen).
    let mut a = base.to_vec();
    a.extend(["--to", "5", "--scale", "3"]);
    let three = summary(dir.path(), &a);
    let mut a = base.to_vec();
    a.extend(["--to", "5"]);
    let one = summary(dir.path(), &a);
    let pk = |s: &serde_json::Value| {
        s["runs"][0]["actuators"][0]["peak_expected_displacement_m"]
            .as_f64()
            .unwrap()
    };
    assert!((pk(&three) / pk(&one) - 3.0).abs() < 1e-9);
}

fn fails_with(dir: &Path, args: &[&str], words: &[&str]) {
    let out = eft(args, dir);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    for w in words {
        assert!(err.contains(w), "{args:?}: stderr lacks {w:?}: {err}");
    }
}

#[test]
fn bad_input_names_the_file_and_line_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let write = |name: &str, text: &str| std::fs::write(d.join(name), text).unwrap();
    write(
        "bad.AT2",
        "PEER\nEVENT, STATION, 000\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=    3, DT=   .0100 SEC,\n .1E-01 .2E-0x .3E-01\n",
    );
    write("nan.csv", "time_s,accel_g\n0.0,0.1\n0.02,nan\n0.04,0.2\n");
    write(
        "uneven.csv",
        "time_s,accel_g\n0.0,0.1\n0.02,0.2\n0.05,0.3\n0.06,0.2\n",
    );
    write(
        "units.AT2",
        "PEER\nEVENT, STATION, 000\nACCELERATION TIME SERIES IN UNITS OF FURLONGS\nNPTS=    3, DT=   .0100 SEC,\n .1E-01 .2E-01 .3E-01\n",
    );
    write(
        "key.toml",
        "[controller]\nrate_hz = 2048.0\nwarp_drive = true\n",
    );
    let summary = d.join("out.json").display().to_string();
    let mcap = d.join("out.mcap").display().to_string();
    let common = ["--summary", summary.as_str(), "--out", mcap.as_str()];
    let case = |rec: &str, extra: &[&str], words: &[&str]| {
        let mut args = vec!["run", "--record", rec];
        args.extend(extra);
        args.extend(common);
        fails_with(d, &args, words);
        assert!(
            !d.join("out.json").exists() && !d.join("out.mcap").exists(),
            "{rec}: output left behind"
        );
    };
    case("missing.csv", &[], &["missing.csv"]);
    case("bad.AT2", &[], &["bad.AT2", ":5", "2E-0x"]);
    case("nan.csv", &[], &["nan.csv", ":3"]);
    case("uneven.csv", &[], &["uneven.csv", ":4"]);
    case("units.AT2", &[], &["units.AT2", "FURLONGS"]);
    let elc = record("elcentro.csv");
    case(
        &elc,
        &["--config", "key.toml"],
        &["key.toml", "line 3", "warp_drive"],
    );
    case(&elc, &["--valve", "45gpm"], &["45gpm"]);
    case(&elc, &["--rate", "0"], &["rate"]);
    // Leftover temporary files would be half-written outputs too.
    let leftovers: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn an_existing_output_is_refused_without_force() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.json"), "keep me").unwrap();
    let out = eft(
        &[
            "run",
            "--record",
            &record("elcentro.csv"),
            "--to",
            "2",
            "--summary",
            "s.json",
            "--no-mcap",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("s.json")).unwrap(),
        "keep me"
    );
}

#[test]
fn presets_and_config_dump() {
    let dir = tempfile::tempdir().unwrap();
    let out = eft(&["presets"], dir.path());
    let text = String::from_utf8(out.stdout).unwrap();
    for p in ["paper", "15gpm", "30gpm", "90gpm"] {
        assert!(text.contains(p), "{text}");
    }
    // The force-loop poles of docs/model.md: about 377 /s (30 gpm) and 159 /s (90 gpm).
    assert!(
        text.contains("a = 377 /s") && text.contains("a = 158 /s"),
        "{text}"
    );
    let out = eft(&["config", "--dump"], dir.path());
    assert!(out.status.success());
    let dump = String::from_utf8(out.stdout).unwrap();
    // The dump parses back as a config, and says what every key means.
    std::fs::write(dir.path().join("c.toml"), &dump).unwrap();
    let out = eft(&["config", "--check", "c.toml"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for key in [
        "rate_hz",
        "kd_per_a",
        "compressibility_m5_per_n",
        "correction",
    ] {
        let line = dump
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("{key} missing"));
        assert!(line.contains('#'), "{key} undocumented: {line}");
    }
}

#[test]
fn a_preset_section_with_overrides() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("v.toml"),
        "[valve]\npreset = \"30gpm\"\nflow = \"nonlinear\"\n",
    )
    .unwrap();
    let out = eft(&["config", "--check", "v.toml"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let resolved: toml::Table = toml::from_str(&text).unwrap();
    let v = &resolved["valve"];
    assert_eq!(v["rated_flow_gpm"].as_float(), Some(30.0));
    assert_eq!(v["stages"].as_str(), Some("two"));
    assert_eq!(v["gain1"].as_float(), Some(5.0));
    assert_eq!(v["flow"].as_str(), Some("nonlinear"));
}

fn csv_rows(text: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .map(|h| h.to_string())
                .zip(l.split(',').map(|c| c.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn batch_rows_equal_single_runs_for_any_thread_count_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = format!(
        "records = [\"{}\"]\nto_s = 6.0\n[sweep]\n\"valve.preset\" = [\"30gpm\", \"90gpm\"]\n\"controller.correction\" = [\"none\", \"linear\"]\n\"controller.rate_hz\" = [1024, 2048]\n",
        record("elcentro.csv")
    );
    std::fs::write(d.join("sweep.toml"), sweep).unwrap();
    let run_batch = |out: &str, threads: &str| {
        let o = eft(
            &["batch", "sweep.toml", "--out", out, "--threads", threads],
            d,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(d.join(out).join("results.csv")).unwrap()
    };
    let one = run_batch("t1", "1");
    let two = run_batch("t2", "2");
    let eight = run_batch("t8", "8");
    assert_eq!(one, two);
    assert_eq!(one, eight);
    let rows = csv_rows(&one);
    assert_eq!(rows.len(), 8);
    for row in &rows {
        let s = summary(
            d,
            &[
                "run",
                "--record",
                &record("elcentro.csv"),
                "--to",
                "6",
                "--single",
                "--valve",
                &row["valve.preset"],
                "--correction",
                &row["controller.correction"],
                "--rate",
                &row["controller.rate_hz"],
            ],
        );
        let a = &s["runs"][0]["actuators"][0];
        for (col, json) in [
            (
                "force_normalised_error_pct",
                &a["force"]["normalised_error_pct"],
            ),
            (
                "displacement_peak_error_pct",
                &a["displacement"]["peak_error_pct"],
            ),
            ("fourier_ratio_near_fn", &a["fourier_ratio_near_fn"]),
            ("peak_force_n", &a["peak_force_n"]),
        ] {
            let csv: f64 = row[col].parse().unwrap();
            assert_eq!(
                csv.to_bits(),
                json.as_f64().unwrap().to_bits(),
                "run {} {col}",
                row["id"]
            );
        }
    }
    // Resume: a journal row is taken as finished and not run again.
    let out = d.join("resume");
    std::fs::create_dir_all(&out).unwrap();
    let jsonl = std::fs::read_to_string(d.join("t1/results.jsonl")).unwrap();
    let first = jsonl.lines().next().unwrap().replace(
        "\"fourier_ratio_near_fn\":",
        "\"fourier_ratio_near_fn\":42.0,\"_was\":",
    );
    let first: serde_json::Value = serde_json::from_str(&first).unwrap();
    std::fs::write(out.join("journal.jsonl"), format!("{first}\n")).unwrap();
    let resumed = run_batch("resume", "2");
    let rows = csv_rows(&resumed);
    assert_eq!(rows[0]["fourier_ratio_near_fn"], "42.0");
    assert_eq!(rows[1..], csv_rows(&one)[1..]);
    assert!(!out.join("journal.jsonl").exists());
}

#[test]
fn envelope_verdicts_for_el_centro() {
    let dir = tempfile::tempdir().unwrap();
    let out = eft(
        &[
            "envelope",
            "--record",
            &record("elcentro.csv"),
            "--summary",
            "e.json",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("smallest adequate valve: 90gpm"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("e.json")).unwrap()).unwrap();
    let verdict = |name: &str| {
        report["valves"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["name"] == name)
            .unwrap()["adequate"]
            .as_bool()
            .unwrap()
    };
    // The paper: 90 gpm adequate for El Centro; 15 and 30 gpm not for the full record.
    assert!(verdict("90gpm"));
    assert!(!verdict("15gpm") && !verdict("30gpm"));
    // Why: the 30 gpm valve's usable velocity alpha q_max / A, computed here from its rating
    // (30 gpm at 1000 psi, 17.2 MPa supply, A = 0.0174 m^2, alpha = 0.8), is what eft
    // reports, and it lies below El Centro's peak relative velocity, 0.233 m/s
    // (records/README.md).
    let usable_30 =
        0.8 * 30.0 * 3.785411784e-3 / 60.0 * (17.2e6f64 / 6.894757293168e6).sqrt() / 0.0174;
    let reported = report["valves"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == "30gpm")
        .unwrap()["usable_velocity_m_per_s"]
        .as_f64()
        .unwrap();
    assert!(
        (reported - usable_30).abs() < 1e-9 * usable_30,
        "{reported} vs {usable_30}"
    );
    assert!(reported < 0.233);
    // The configured valve alone.
    let out = eft(
        &[
            "envelope",
            "--record",
            &record("elcentro.csv"),
            "--configured",
            "--valve",
            "30gpm",
        ],
        dir.path(),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("30gpm") && text.contains("INADEQUATE") && !text.contains("90gpm"),
        "{text}"
    );
}

#[test]
fn a_changed_sweep_reruns_into_the_same_directory_and_cleans_temporaries() {
    // Issue #12, item 1: the journal used to match finished runs on the swept keys and the
    // record path only, so changing `to_s` (or a base key) and rerunning into the same
    // --out gave back the old results.csv byte for byte.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = |to_s: f64| {
        format!(
            "records = [\"{}\"]\nto_s = {to_s:?}\n[sweep]\n\"controller.correction\" = [\"none\", \"linear\"]\n",
            record("elcentro.csv")
        )
    };
    // Each row's steps, from results.jsonl's summaries.
    let batch = |text: String| -> Vec<u64> {
        std::fs::write(d.join("sweep.toml"), text).unwrap();
        let o = eft(
            &["batch", "sweep.toml", "--out", "out", "--threads", "1"],
            d,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let jsonl = std::fs::read_to_string(d.join("out/results.jsonl")).unwrap();
        jsonl
            .lines()
            .map(|l| {
                let row: serde_json::Value = serde_json::from_str(l).unwrap();
                row["summary"]["steps"].as_u64().unwrap()
            })
            .collect()
    };
    let short = batch(sweep(2.0));
    // An interrupted sweep's MCAP temporary and a finished journal row of the old sweep.
    std::fs::create_dir_all(d.join("out/runs")).unwrap();
    std::fs::write(d.join("out/runs/.run0.mcap.tmp-1-0"), b"partial").unwrap();
    let jsonl = std::fs::read_to_string(d.join("out/results.jsonl")).unwrap();
    std::fs::write(d.join("out/journal.jsonl"), jsonl).unwrap();
    let long = batch(sweep(4.0));
    assert!(!d.join("out/runs/.run0.mcap.tmp-1-0").exists());
    // Each row is the 4 s run, not the 2 s one: twice the periods at 4096 Hz (8193 against
    // 16385 controller periods: floor(duration x rate) + 1).
    assert_eq!(short, [8193, 8193]);
    assert_eq!(long, [16385, 16385]);
    // Unchanged, a rerun keeps every row (resumed from results.jsonl) and its results.
    let again = batch(sweep(4.0));
    assert_eq!(again, long);
}
