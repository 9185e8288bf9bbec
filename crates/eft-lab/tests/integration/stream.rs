//! The streamed run (`eft_lab::stream`) against the in-memory run and its MCAP writer: the
//! same messages byte for byte, the same peaks, and nothing left behind on an error.

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::mcap_out::{McapOptions, write_run};
use eft_lab::run::run;
use eft_lab::stream::{VARIANT, run_to_mcap};

pub(crate) fn elcentro(to: f64) -> Record {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records/elcentro.csv");
    read(path, &ReadOptions::default())
        .unwrap()
        .segment(0.0, to)
        .unwrap()
}

/// (topic, sequence, log_time, publish_time, payload) of every message, in file order.
pub(crate) fn messages(bytes: &[u8]) -> Vec<(String, u32, u64, u64, Vec<u8>)> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.to_vec(),
            )
        })
        .collect()
}

fn check_same_as_in_memory(cfg: &LabConfig, decimate: usize) {
    let rec = elcentro(3.0);
    let dir = tempfile::tempdir().unwrap();
    let options = McapOptions {
        decimate,
        ..McapOptions::default()
    };
    let streamed = dir.path().join("stream.mcap");
    let (summary, bytes) = run_to_mcap(&rec, cfg, &streamed, &options).unwrap();
    let out = run(&rec, cfg, VARIANT).unwrap();
    let whole = dir.path().join("whole.mcap");
    write_run(&whole, &rec, cfg, &out, &options).unwrap();
    let a = std::fs::read(&streamed).unwrap();
    assert_eq!(a.len() as u64, bytes);
    let (ma, mb) = (messages(&a), messages(&std::fs::read(&whole).unwrap()));
    assert_eq!(ma.len(), mb.len());
    assert!(
        ma == mb,
        "the streamed messages differ from the in-memory ones"
    );
    assert_eq!(summary.messages, ma.len() as u64);
    assert_eq!(summary.steps, out.summary.steps);
    let s = &out.summary.actuators;
    for i in 0..cfg.masses() {
        assert_eq!(summary.peak_force_n[i], s[i].peak_force_n);
        assert_eq!(summary.peak_spool[i], s[i].peak_spool);
        assert_eq!(summary.peak_displacement_m[i], s[i].peak_displacement_m);
        // Peak |F - f_cmd| from the in-memory signals.
        let sig = &out.signals.actuators[i];
        let e = sig
            .force
            .iter()
            .zip(&sig.force_cmd)
            .map(|(f, c)| (f - c).abs())
            .fold(0.0, f64::max);
        assert_eq!(summary.peak_force_error_n[i], e);
    }
    assert_eq!(summary.interlock, out.summary.interlock);
}

#[test]
fn streamed_messages_equal_the_in_memory_run() {
    check_same_as_in_memory(&LabConfig::default(), 1);
}

#[test]
fn streamed_messages_equal_the_in_memory_run_decimated_mdof_tripped() {
    check_same_as_in_memory(&two_mass_nonlinear(30e3), 7);
}

/// A two-mass specimen with nonlinear flow and correction, its force interlock at
/// `force_n` (also `summary.rs`'s tripped run).
pub(crate) fn two_mass_nonlinear(force_n: f64) -> LabConfig {
    let mut cfg = LabConfig::default();
    cfg.specimen.masses_kg = vec![4000.0, 3000.0];
    cfg.specimen.story_stiffness_n_per_m = vec![8e6, 6e6];
    cfg.specimen.story_damping_n_s_per_m = vec![5e3, 4e3];
    cfg.valve.flow = eft_core::FlowLaw::Nonlinear;
    cfg.controller.correction = eft_core::Correction::Nonlinear;
    cfg.interlocks.force_n = force_n;
    cfg
}

#[test]
fn a_stream_that_fails_leaves_no_file() {
    let mut cfg = LabConfig::default();
    cfg.controller.correction_gain = 20.0;
    cfg.interlocks.enabled = false;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("soak.mcap");
    let e = run_to_mcap(&elcentro(10.0), &cfg, &path, &McapOptions::default()).unwrap_err();
    assert!(
        matches!(e, LabError::Numerical(eft_core::Error::Diverged { .. })),
        "{e}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
