//! `eft report`'s inputs and page: an MCAP file read back equals the run that wrote it;
//! the page is self-contained (inline SVG, no script, no external reference) and carries
//! the provenance, the configuration and every variant's numbers.

use eft_io::record::{ReadOptions, read};
use eft_lab::config::LabConfig;
use eft_lab::mcap_out::{Encoding, McapOptions, McapRun, Precision, write};
use eft_lab::run::{comparison_set, run_all};
use eft_report::html::{report, run_report, sweep_report};

#[test]
fn an_mcap_file_reads_back_to_its_runs_and_reports_as_one_self_contained_page() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../records/elcentro.csv");
    let rec = read(path, &ReadOptions::default())
        .unwrap()
        .segment(0.0, 4.0)
        .unwrap();
    let variants = comparison_set(&LabConfig::default());
    let outs = run_all(&rec, &variants).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    let runs: Vec<McapRun<'_>> = variants
        .iter()
        .zip(&outs)
        .map(|(v, o)| McapRun {
            config: &v.config,
            output: o,
        })
        .collect();
    // f64: the signals read back bit for bit.
    let options = McapOptions {
        encoding: Encoding {
            precision: Precision::F64,
            ..Default::default()
        },
        ..Default::default()
    };
    write(&file, &rec, &runs, &options).unwrap();

    // The default f32 file reads back as each value rounded to f32 (`as f32`), widened.
    let file32 = dir.path().join("run32.mcap");
    write(&file32, &rec, &runs, &McapOptions::default()).unwrap();
    let stored32 = eft_lab::mcap_in::read(&file32).unwrap();
    for (s, o) in stored32.runs.iter().zip(&outs) {
        assert_eq!(s.precision, Precision::F32);
        let pairs = s.signals.actuators.iter().zip(&o.signals.actuators);
        let mut n = 0;
        for (a, b) in pairs {
            for (x, y) in a.columns().into_iter().zip(b.columns()) {
                assert_eq!(x.len(), y.len());
                for (p, q) in x.iter().zip(y) {
                    assert_eq!(p.to_bits(), f64::from(*q as f32).to_bits());
                    n += 1;
                }
            }
        }
        for (a, b) in s.signals.masses.iter().zip(&o.signals.masses) {
            for (x, y) in a.columns().into_iter().zip(b.columns()) {
                for (p, q) in x.iter().zip(y) {
                    assert_eq!(p.to_bits(), f64::from(*q as f32).to_bits());
                    n += 1;
                }
            }
        }
        assert_eq!(n, 14 * o.signals.time.len(), "every signal of {}", s.name);
    }

    let stored = eft_lab::mcap_in::read(&file).unwrap();
    assert_eq!(stored.runs.len(), 3);
    for ((s, v), o) in stored.runs.iter().zip(&variants).zip(&outs) {
        assert_eq!(s.name, v.name);
        assert_eq!(s.config, v.config);
        assert_eq!(s.summary, o.summary);
        assert_eq!(s.signals.actuators, o.signals.actuators);
        assert_eq!(s.signals.masses, o.signals.masses);
        assert_eq!(s.signals.time.len(), o.signals.time.len());
        for (a, b) in s.signals.time.iter().zip(&o.signals.time) {
            assert!((a - b).abs() <= 1e-9, "{a} vs {b}");
        }
    }
    assert_eq!(
        stored.runs[0].signals.ground_accel,
        outs[0].signals.ground_accel
    );
    assert!(stored.record["path"].ends_with("elcentro.csv"));

    let page = report(&file).unwrap();
    let html = &page.html;
    for text in [
        "<svg",
        "no-correction",
        "linear",
        "best",
        "elcentro.csv",
        "rate_hz = 4096.0",
        "Fig. 4",
        "Fig. 5",
        "Figs. 6c and 10c",
    ] {
        assert!(html.contains(text), "{text}");
    }
    assert!(!html.contains("<script"));
    assert!(!html.contains("<img"));
    assert!(!html.contains("href="));
    assert_eq!(page.figures.len(), 4);
    for (_, f) in &page.figures {
        assert_eq!(&f.png[..4], b"\x89PNG");
    }
    // The same page from the parsed file, and a bad input names itself.
    assert_eq!(
        run_report(&stored, &file.display().to_string())
            .unwrap()
            .html,
        page.html
    );
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"not an mcap").unwrap();
    let e = report(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.mcap"), "{e}");
}

#[test]
fn a_sweep_csv_reports_its_metric_against_the_parameter_with_the_most_values() {
    let csv = eft_lab::batch::to_csv(&["controller.rate_hz".into()], &[]);
    // A header without rows still parses; the page says so.
    let page = sweep_report(&csv, "empty.csv").unwrap();
    assert!(page.html.contains("0 runs"));
    let e = sweep_report("a,b\n1,2\n", "x.csv").unwrap_err().to_string();
    assert!(e.contains("x.csv") && e.contains("force_delay_ms"), "{e}");
}
