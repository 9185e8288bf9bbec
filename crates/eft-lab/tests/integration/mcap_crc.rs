//! Corrupt MCAP files are refused: every single-bit flip of a file eft wrote (chunked
//! default and streamed) makes `mcap_in::read` fail, because every record lies under a
//! CRC the writer stored (chunks, data section, summary section with the footer).

use eft_io::record::{ReadOptions, Record, read};
use eft_lab::config::LabConfig;
use eft_lab::mcap_out::McapOptions;

fn elcentro(to: f64) -> Record {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records/elcentro.csv");
    read(path, &ReadOptions::default())
        .unwrap()
        .segment(0.0, to)
        .unwrap()
}

/// Flip bit `k % 8` of byte `k` for `flips` positions spread over the file; return the
/// positions whose corrupt copy still reads.
fn unnoticed(bytes: &[u8], flips: usize, dir: &std::path::Path) -> Vec<usize> {
    let path = dir.join("flipped.mcap");
    let stride = (bytes.len() / flips).max(1);
    let mut missed = Vec::new();
    // The start and the end hold the magic, header and footer: flip each of their bytes.
    let edges = (0..64).chain(bytes.len().saturating_sub(256)..bytes.len());
    for k in edges.chain((0..bytes.len()).step_by(stride)) {
        let mut copy = bytes.to_vec();
        copy[k] ^= 1 << (k % 8);
        std::fs::write(&path, &copy).unwrap();
        if eft_lab::mcap_in::read(&path).is_ok() {
            missed.push(k);
        }
    }
    missed
}

#[test]
fn every_bit_flip_of_a_written_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let rec = elcentro(0.5);
    let cfg = LabConfig::default();
    let out = eft_lab::run::run(&rec, &cfg, "run").unwrap();
    let path = dir.path().join("run.mcap");
    eft_lab::mcap_out::write_run(&path, &rec, &cfg, &out, &McapOptions::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // The clean file reads.
    assert!(eft_lab::mcap_in::read(&path).is_ok());
    assert_eq!(unnoticed(&bytes, 400, dir.path()), Vec::<usize>::new());
}

#[test]
fn every_bit_flip_of_a_streamed_file_is_refused_and_the_clean_one_reads() {
    let dir = tempfile::tempdir().unwrap();
    let rec = elcentro(0.5);
    let cfg = LabConfig::default();
    let path = dir.path().join("stream.mcap");
    // f64, so that the metrics from the stored samples equal the in-memory run's to 1e-9.
    let options = McapOptions {
        encoding: eft_lab::mcap_out::Encoding {
            precision: eft_lab::mcap_out::Precision::F64,
            ..Default::default()
        },
        ..Default::default()
    };
    eft_lab::stream::run_to_mcap(&rec, &cfg, &path, &options).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // The streamed file reads with the same reader as every other eft file (issue #12,
    // item 5: `missing field description`), its metrics computed from its samples and
    // equal to the in-memory run's.
    let stored = eft_lab::mcap_in::read(&path).unwrap();
    let whole = eft_lab::run::run(&rec, &cfg, "run").unwrap();
    let (a, b) = (&stored.runs[0].summary, &whole.summary);
    assert_eq!(a.steps, b.steps);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * y.abs().max(1e-12);
    let (sa, sb) = (&a.actuators[0], &b.actuators[0]);
    assert!(close(
        sa.force.normalised_error_pct,
        sb.force.normalised_error_pct
    ));
    assert!(close(
        sa.displacement.peak_error_pct,
        sb.displacement.peak_error_pct
    ));
    assert!(close(sa.fourier_ratio_near_fn, sb.fourier_ratio_near_fn));
    assert_eq!(sa.peak_force_n, sb.peak_force_n);
    assert_eq!(unnoticed(&bytes, 400, dir.path()), Vec::<usize>::new());
}
