//! `eft run`'s file written while its runs are simulated (`eft_lab::run_file`) against
//! the runs done first and written from their stored signals (`run::run` and
//! `mcap_out::write_into`): the same messages byte for byte in the same order, the same
//! summaries bit for bit, and nothing left behind when a run fails.

use eft_io::output::AtomicFile;
use eft_io::record::Record;
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::mcap_out::{McapOptions, McapRun, write_into};
use eft_lab::run::{Variant, comparison_set, run};
use eft_lab::run_file::{BATCH_ROWS, run_into};

use crate::stream::{elcentro, messages, two_mass_nonlinear};

fn check_same_as_stored(rec: &Record, variants: &[Variant], options: &McapOptions) {
    let dir = tempfile::tempdir().unwrap();
    let live = dir.path().join("live.mcap");
    let out = AtomicFile::create(&live, false).unwrap();
    let done = run_into(&out, rec, variants, options).unwrap();
    out.commit().unwrap();

    let outputs: Vec<_> = variants
        .iter()
        .map(|v| run(rec, &v.config, &v.name).unwrap())
        .collect();
    let runs: Vec<McapRun<'_>> = variants
        .iter()
        .zip(&outputs)
        .map(|(v, o)| McapRun {
            config: &v.config,
            output: o,
        })
        .collect();
    let stored = dir.path().join("stored.mcap");
    let out = AtomicFile::create(&stored, false).unwrap();
    let stats = write_into(&out, rec, &runs, options).unwrap();
    out.commit().unwrap();

    let (a, b) = (
        std::fs::read(&live).unwrap(),
        std::fs::read(&stored).unwrap(),
    );
    assert_eq!(done.stats.bytes, a.len() as u64);
    let (ma, mb) = (messages(&a), messages(&b));
    // The premise: more rows than one hand-over, so the batches' seams are crossed.
    assert!(ma.len() > 2 * BATCH_ROWS, "{} messages", ma.len());
    assert_eq!(ma.len(), mb.len());
    assert!(
        ma == mb,
        "the live file's messages differ from the stored runs'"
    );
    assert_eq!(done.stats.messages, stats.messages);
    // The summaries equal the stored runs', and the file's own `eft.summary` says so.
    let read_back = eft_lab::mcap_in::parse(&a, &live).unwrap();
    for ((s, o), r) in done.summaries.iter().zip(&outputs).zip(&read_back.runs) {
        let json = serde_json::to_string(&o.summary).unwrap();
        assert_eq!(serde_json::to_string(s).unwrap(), json);
        assert_eq!(serde_json::to_string(&r.summary).unwrap(), json);
    }
}

#[test]
fn the_comparison_set_equals_its_stored_runs() {
    let variants = comparison_set(&LabConfig::default());
    check_same_as_stored(&elcentro(3.0), &variants, &McapOptions::default());
}

#[test]
fn runs_of_other_rates_and_mass_counts_interleave_by_time_decimated() {
    // 1024 Hz beside 4096 Hz: every fourth time is shared, where the tie goes to the
    // earlier variant; a tripped two-mass run beside a single mass.
    let mut slow = LabConfig::default();
    slow.controller.rate_hz = 1024.0;
    let variants = [
        Variant {
            name: "fast".into(),
            config: LabConfig::default(),
        },
        Variant {
            name: "slow".into(),
            config: slow,
        },
        Variant {
            name: "tripped".into(),
            config: two_mass_nonlinear(30e3),
        },
    ];
    let options = McapOptions {
        decimate: 3,
        ..McapOptions::default()
    };
    check_same_as_stored(&elcentro(6.0), &variants, &options);
}

#[test]
fn runs_that_trip_early_lend_and_borrow_the_whole_expected_response() {
    // One specimen, so the first run keeps the expected displacement for the others; it
    // trips in the first seconds and must keep it on for the two that trip later or not
    // at all (premises asserted below).
    let v = |name: &str, force_n: f64| Variant {
        name: name.into(),
        config: two_mass_nonlinear(force_n),
    };
    let variants = [v("early", 10e3), v("late", 12e3), v("never", 1e9)];
    let rec = elcentro(6.0);
    let trips: Vec<_> = variants
        .iter()
        .map(|v| {
            let s = eft_lab::run::run_summary(&rec, &v.config, &v.name).unwrap();
            s.interlock.map(|t| t.time_s)
        })
        .collect();
    assert!(
        matches!(trips[..], [Some(a), Some(b), None] if a < b),
        "the premise: {trips:?}"
    );
    check_same_as_stored(&rec, &variants, &McapOptions::default());
}

#[test]
fn a_run_that_fails_gives_its_own_error_and_leaves_no_file() {
    let mut bad = LabConfig::default();
    bad.controller.correction_gain = 20.0;
    bad.interlocks.enabled = false;
    let good = Variant {
        name: "good".into(),
        config: LabConfig::default(),
    };
    let diverges = Variant {
        name: "diverges".into(),
        config: bad,
    };
    // Second, it borrows the good run's expected response; first, it was to lend its own
    // to the good run, which must not wait for it in vain.
    for variants in [[good.clone(), diverges.clone()], [diverges, good]] {
        let dir = tempfile::tempdir().unwrap();
        let out = AtomicFile::create(&dir.path().join("run.mcap"), false).unwrap();
        let e = run_into(&out, &elcentro(10.0), &variants, &McapOptions::default()).unwrap_err();
        assert!(
            matches!(e, LabError::Numerical(eft_core::Error::Diverged { .. })),
            "{e}"
        );
        drop(out);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}

#[test]
fn names_that_cannot_be_topics_are_refused_before_any_run() {
    let v = |name: &str| Variant {
        name: name.into(),
        config: LabConfig::default(),
    };
    let dir = tempfile::tempdir().unwrap();
    for (variants, says) in [
        (vec![], "no runs"),
        (vec![v("a"), v("a")], "appears twice"),
        (vec![v("a/b")], "topic prefix"),
    ] {
        let out = AtomicFile::create(&dir.path().join("run.mcap"), false).unwrap();
        let e = run_into(&out, &elcentro(1.0), &variants, &McapOptions::default()).unwrap_err();
        assert!(e.to_string().contains(says), "{e}");
    }
}
