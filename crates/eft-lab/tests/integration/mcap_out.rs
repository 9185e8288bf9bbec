//! MCAP output read back with the `mcap` crate's reader and checked against the run's own
//! signals (rounded to f32 with `as f32` for the default precision), configuration and
//! summary; field lists and time rules come from the spec (ROS 2 `.msg` text with nested
//! definitions, CDR little-endian layout, fixed arrays without a length, `round(t * 1e9)`
//! ns), not from the writer.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use eft_io::record::Record;
use eft_lab::config::LabConfig;
use eft_lab::error::LabError;
use eft_lab::mcap_out::{
    Compression, Encoding, McapOptions, McapRun, McapStats, Precision, write, write_run,
};
use eft_lab::run::{RunOutput, RunSummary, Variant, comparison_set, run};

/// `eft/msg/Period` for one mass at float32, as ROS 2 bags write nested definitions.
const PERIOD_TEXT_F32: &str = "float32 ground_accel
eft/Actuator[1] actuator
eft/Mass[1] mass
================================================================================
MSG: eft/Actuator
float32 force_cmd
float32 command_volts
float32 correction_volts
float32 feedback_volts
float32 drive_volts
float32 spool
float32 flow
float32 pressure
float32 force
================================================================================
MSG: eft/Mass
float32 x
float32 v
float32 a
float32 x_expected
float32 v_expected
";

const UNITS: &str = "ground_accel m/s^2, actuator[].force_cmd N, actuator[].command_volts V, \
actuator[].correction_volts V, actuator[].feedback_volts V, actuator[].drive_volts V, \
actuator[].spool 1, actuator[].flow m^3/s, actuator[].pressure Pa, actuator[].force N, \
mass[].x m, mass[].v m/s, mass[].a m/s^2, mass[].x_expected m, mass[].v_expected m/s";

/// The El Centro record and the default comparison set run on it, computed once.
struct Fixture {
    record: Record,
    variants: Vec<Variant>,
    outputs: Vec<RunOutput>,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../records/elcentro.csv");
        let record = eft_io::record::read(&path, &Default::default()).expect("read El Centro");
        let variants = comparison_set(&LabConfig::default());
        let outputs = variants
            .iter()
            .map(|v| run(&record, &v.config, &v.name).expect("run"))
            .collect();
        Fixture {
            record,
            variants,
            outputs,
        }
    })
}

fn runs(f: &Fixture) -> Vec<McapRun<'_>> {
    f.variants
        .iter()
        .zip(&f.outputs)
        .map(|(v, output)| McapRun {
            config: &v.config,
            output,
        })
        .collect()
}

/// The columns a period message of `out` carries, in the spec's order: the ground
/// acceleration, each actuator's fields, each mass's fields.
fn columns(out: &RunOutput) -> Vec<&[f64]> {
    signal_columns(&out.signals)
}

/// [`columns`] of any signals (a run's, or a file's read back).
fn signal_columns(s: &eft_lab::run::Signals) -> Vec<&[f64]> {
    let mut v: Vec<&[f64]> = vec![&s.ground_accel];
    for a in &s.actuators {
        v.extend([
            &a.force_cmd[..],
            &a.command_volts,
            &a.correction_volts,
            &a.feedback_volts,
            &a.drive_volts,
            &a.spool,
            &a.flow,
            &a.pressure,
            &a.force,
        ]);
    }
    for m in &s.masses {
        v.extend([&m.x[..], &m.v, &m.a, &m.x_expected, &m.v_expected]);
    }
    v
}

/// Decodes a CDR little-endian payload of `n` floats of `bytes` each, widened to f64.
fn decode(data: &[u8], n: usize, bytes: usize) -> Vec<f64> {
    assert_eq!(&data[..4], &[0x00, 0x01, 0x00, 0x00], "CDR_LE header");
    assert_eq!(data.len(), 4 + bytes * n, "payload length");
    data[4..]
        .chunks_exact(bytes)
        .map(|b| match bytes {
            4 => f64::from(f32::from_le_bytes(b.try_into().unwrap())),
            _ => f64::from_le_bytes(b.try_into().unwrap()),
        })
        .collect()
}

/// `v` as the file stores it at `precision`: `v as f32` widened back, or `v`.
fn stored(v: f64, precision: Precision) -> f64 {
    match precision {
        Precision::F32 => f64::from(v as f32),
        Precision::F64 => v,
    }
}

fn ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// Every metadata record of the file: (name, map), in file order.
fn metadata(bytes: &[u8]) -> Vec<(String, BTreeMap<String, String>)> {
    let summary = mcap::Summary::read(bytes)
        .expect("summary")
        .expect("file has a summary");
    summary
        .metadata_indexes
        .iter()
        .map(|ix| {
            let m = mcap::read::metadata(bytes, ix).expect("metadata record");
            (m.name, m.metadata)
        })
        .collect()
}

/// Checks a file holding `outs` (with their configs) written with `decimate` at
/// `precision`, message by message; returns the per-topic counts it read.
fn check_file(
    bytes: &[u8],
    f: &Fixture,
    outs: &[(&LabConfig, &RunOutput)],
    decimate: usize,
    precision: Precision,
) -> BTreeMap<String, u64> {
    // One topic (every run here has one mass at one rate), its schema, encoding, metadata.
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let channels: Vec<_> = summary.channels.values().cloned().collect();
    assert_eq!(channels.len(), 1, "one topic for runs on one time grid");
    let c = &channels[0];
    assert_eq!(c.topic, "/runs");
    let variants: Vec<&str> = outs
        .iter()
        .map(|(_, o)| o.summary.variant.as_str())
        .collect();
    // The ROS 2 field names: lower case, `_` for anything else, as the module documents.
    let fields: Vec<String> = variants.iter().map(|v| v.replace('-', "_")).collect();
    let (period, size, name) = match precision {
        Precision::F32 => (PERIOD_TEXT_F32.to_string(), 4, "f32"),
        Precision::F64 => (PERIOD_TEXT_F32.replace("float32", "float64"), 8, "f64"),
    };
    let mut text: String = fields.iter().map(|f| format!("eft/Period {f}\n")).collect();
    text.push_str(&format!("{}\nMSG: eft/Period\n{period}", "=".repeat(80)));
    assert_eq!(c.message_encoding, "cdr");
    let schema = c.schema.as_ref().expect("schema");
    assert_eq!(schema.encoding, "ros2msg");
    assert_eq!(schema.name, "eft/msg/Runs");
    assert_eq!(std::str::from_utf8(&schema.data).unwrap(), text);
    assert_eq!(c.metadata.get("units").map(String::as_str), Some(UNITS));
    assert_eq!(
        serde_json::from_str::<Vec<String>>(&c.metadata["variants"]).unwrap(),
        variants
    );
    assert_eq!(
        serde_json::from_str::<Vec<String>>(&c.metadata["fields"]).unwrap(),
        fields
    );
    assert_eq!(c.metadata["masses"], "1");
    assert_eq!(c.metadata["rate_hz"], "4096");
    assert_eq!(c.metadata["precision"], name);
    assert_eq!(summary.schemas.len(), 1);

    // Messages: counts, times, sequence, every run's values bit for bit in order, time
    // order in the file.
    let mut k_msg = 0usize;
    let mut last_time = 0u64;
    for m in mcap::MessageStream::new(bytes).expect("stream") {
        let m = m.expect("message");
        let k = k_msg * decimate;
        k_msg += 1;
        assert_eq!(m.sequence as usize, k, "sequence");
        let dt = outs[0].1.signals.dt;
        assert_eq!(m.log_time, ns(k as f64 * dt), "log_time at {k}");
        assert_eq!(m.publish_time, m.log_time);
        assert!(m.log_time >= last_time, "file not in time order at {k}");
        last_time = m.log_time;
        let got = decode(&m.data, 15 * outs.len(), size);
        for (r, (_, out)) in outs.iter().enumerate() {
            assert_eq!(m.log_time, ns(out.signals.time[k]), "time at {k}");
            let cols = columns(out);
            assert_eq!(cols.len(), 15, "1 + 9 + 5 values for one mass");
            for (j, col) in cols.iter().enumerate() {
                assert_eq!(
                    got[15 * r + j].to_bits(),
                    stored(col[k], precision).to_bits(),
                    "{} field {j} at {k}",
                    variants[r]
                );
            }
        }
    }
    let n = outs[0].1.signals.time.len();
    assert_eq!(k_msg, n.div_ceil(decimate), "messages");
    let counts = BTreeMap::from([("/runs".to_string(), k_msg as u64)]);

    // Metadata records.
    let meta = metadata(bytes);
    let named = |name: &str| -> Vec<&BTreeMap<String, String>> {
        meta.iter()
            .filter(|(n, _)| n == name)
            .map(|(_, m)| m)
            .collect()
    };
    let rec = named("eft.record");
    assert_eq!(rec.len(), 1);
    let p = f.record.provenance();
    assert_eq!(rec[0]["path"], p.path);
    assert_eq!(rec[0]["format"], "CSV");
    assert_eq!(
        rec[0]["description"],
        p.description.clone().unwrap_or_default()
    );
    assert_eq!(rec[0]["npts"].parse::<usize>().unwrap(), p.npts);
    assert_eq!(rec[0]["dt_s"].parse::<f64>().unwrap(), p.dt);
    assert_eq!(rec[0]["pga_m_s2"].parse::<f64>().unwrap(), p.pga);
    assert_eq!(rec[0]["pga_time_s"].parse::<f64>().unwrap(), p.pga_time);
    assert_eq!(rec[0]["processing"], p.processing.join("; "));
    let configs = named("eft.config");
    let summaries = named("eft.summary");
    assert_eq!(configs.len(), outs.len());
    assert_eq!(summaries.len(), outs.len());
    for (cfg, out) in outs {
        let v = &out.summary.variant;
        let c = configs.iter().find(|m| &m["variant"] == v).expect(v);
        let parsed: LabConfig = toml::from_str(&c["toml"]).expect("config TOML parses");
        assert_eq!(&parsed, *cfg, "{v} config");
        let s = summaries.iter().find(|m| &m["variant"] == v).expect(v);
        // The text is exactly serde_json's (shortest round-trip floats) ...
        assert_eq!(
            s["json"],
            serde_json::to_string(&out.summary).unwrap(),
            "{v} summary"
        );
        // ... and it parses; serde_json without its `float_roundtrip` feature may read a
        // float 1 ULP off, so the floats are compared to 2 ULP here.
        let parsed: RunSummary = serde_json::from_str(&s["json"]).expect("summary JSON parses");
        assert_eq!(parsed.variant, *v);
        assert_eq!(parsed.steps, out.summary.steps);
        assert_eq!(parsed.description, out.summary.description);
        assert_eq!(parsed.interlock.is_some(), out.summary.interlock.is_some());
        json_close(
            &serde_json::to_value(&parsed).unwrap(),
            &serde_json::to_value(&out.summary).unwrap(),
            v,
        );
    }
    let output = named("eft.output");
    assert_eq!(output.len(), 1);
    assert_eq!(output[0]["decimate"], decimate.to_string());
    assert_eq!(output[0]["precision"], name);
    assert_eq!(output[0]["layout"], "runs");
    counts
}

/// `a` and `b` equal, floats to 2 ULP.
fn json_close(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value as V;
    match (a, b) {
        (V::Object(x), V::Object(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (k, v) in x {
                json_close(v, &y[k], &format!("{at}.{k}"));
            }
        }
        (V::Array(x), V::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                json_close(p, q, &format!("{at}[{i}]"));
            }
        }
        (V::Number(p), V::Number(q)) if p.is_f64() || q.is_f64() => {
            let (p, q) = (p.as_f64().unwrap(), q.as_f64().unwrap());
            let ulps = (p.to_bits() as i64 - q.to_bits() as i64).unsigned_abs();
            assert!(ulps <= 2 && p.signum() == q.signum(), "{at}: {p} vs {q}");
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

fn check_stats(stats: &McapStats, bytes: &[u8], counts: &BTreeMap<String, u64>) {
    assert_eq!(stats.bytes, bytes.len() as u64);
    assert_eq!(&stats.messages, counts);
    let total: u64 = counts.values().sum();
    assert_eq!(stats.total_messages, total);
    assert_eq!(stats.bytes_per_message, bytes.len() as f64 / total as f64);
}

/// Names of the entries of `dir`.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Where a file kept for `tests/python/check_mcap.py` goes: under the OS temp dir, never
/// in the repository.
fn kept_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("eft-lab-mcap-test");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The default file: every signal of the comparison set, f32, lz4 chunks, one message
/// per period for the three variants, each chunk with its message indexes.
#[test]
fn comparison_set_default_file_holds_every_signal_as_f32() {
    let f = fixture();
    let path = kept_path("elcentro-comparison.mcap");
    let options = McapOptions {
        overwrite: true,
        ..Default::default()
    };
    let t0 = Instant::now();
    let stats = write(&path, &f.record, &runs(f), &options).expect("write");
    let elapsed = t0.elapsed();
    let bytes = std::fs::read(&path).unwrap();
    let outs: Vec<_> = f
        .variants
        .iter()
        .map(|v| &v.config)
        .zip(&f.outputs)
        .collect();
    let counts = check_file(&bytes, f, &outs, 1, Precision::F32);
    check_stats(&stats, &bytes, &counts);
    assert_eq!(counts.len(), 1, "one topic for the three variants");
    let periods = f.outputs[0].signals.time.len() as u64;
    assert_eq!(stats.total_messages, periods, "one message per kept period");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() > 1);
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "lz4");
        // Foxglove's indexed reader needs a message index per channel of each chunk.
        assert!(!c.message_index_offsets.is_empty(), "chunk without indexes");
    }
    eprintln!(
        "wrote {} in {:.3} s: {} bytes, {} messages, {:.1} bytes/message, {} chunks",
        path.display(),
        elapsed.as_secs_f64(),
        stats.bytes,
        stats.total_messages,
        stats.bytes_per_message,
        stats.chunks
    );
}

#[test]
fn decimate_10_gives_a_tenth_of_the_messages() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("best.mcap");
    let (cfg, out) = (&f.variants[2].config, &f.outputs[2]);
    let options = McapOptions {
        decimate: 10,
        ..Default::default()
    };
    let stats = write_run(&path, &f.record, cfg, out, &options).expect("write");
    let bytes = std::fs::read(&path).unwrap();
    let counts = check_file(&bytes, f, &[(cfg, out)], 10, Precision::F32);
    check_stats(&stats, &bytes, &counts);
    let n = out.signals.time.len() as u64;
    assert_eq!(counts["/runs"], n.div_ceil(10));
    assert_eq!(entries(dir.path()), ["best.mcap"]);
    std::fs::copy(&path, kept_path("elcentro-best-decimate10.mcap")).unwrap();
}

#[test]
fn decimate_zero_is_an_error_naming_the_option() {
    let options = McapOptions {
        decimate: 0,
        ..Default::default()
    };
    refused_naming(&options, "decimate", "decimate");
}

/// Writing with `options` fails with a field error whose key holds `key` and whose message
/// holds `text`, and leaves nothing in the directory.
fn refused_naming(options: &McapOptions, key: &str, text: &str) {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.mcap");
    let e = write(&path, &f.record, &runs(f), options).unwrap_err();
    assert!(
        matches!(&e, LabError::Field { key: k, .. } if k.contains(key)),
        "{e:?}"
    );
    assert!(e.to_string().contains(text), "{e}");
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn decimate_beyond_the_run_keeps_only_sample_zero() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("one.mcap");
    let options = McapOptions {
        decimate: usize::MAX,
        ..Default::default()
    };
    let stats = write(&path, &f.record, &runs(f), &options).expect("write");
    let bytes = std::fs::read(&path).unwrap();
    let outs: Vec<_> = f
        .variants
        .iter()
        .map(|v| &v.config)
        .zip(&f.outputs)
        .collect();
    let counts = check_file(&bytes, f, &outs, usize::MAX, Precision::F32);
    check_stats(&stats, &bytes, &counts);
    assert!(counts.values().all(|&c| c == 1), "{counts:?}");
}

#[test]
fn existing_output_is_refused_without_overwrite_and_replaced_with_it() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.mcap");
    std::fs::write(&path, b"old contents").unwrap();
    let (cfg, out) = (&f.variants[0].config, &f.outputs[0]);
    let options = McapOptions {
        decimate: 64,
        ..Default::default()
    };
    let e = write_run(&path, &f.record, cfg, out, &options).unwrap_err();
    assert!(
        matches!(&e, LabError::OutputExists { path: p } if p.ends_with("out.mcap")),
        "{e:?}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), b"old contents");
    assert_eq!(entries(dir.path()), ["out.mcap"]);

    let replace = McapOptions {
        overwrite: true,
        ..options
    };
    let stats = write_run(&path, &f.record, cfg, out, &replace).expect("overwrite");
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
    let counts = check_file(&bytes, f, &[(cfg, out)], 64, Precision::F32);
    check_stats(&stats, &bytes, &counts);
    assert_eq!(entries(dir.path()), ["out.mcap"], "no temp file left");
}

#[test]
fn missing_directory_fails_and_leaves_nothing_behind() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no-such-dir").join("out.mcap");
    let e = write(&path, &f.record, &runs(f), &McapOptions::default()).unwrap_err();
    match &e {
        LabError::Io { path: p, source } => {
            assert!(p.ends_with("out.mcap"), "{p}");
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected Io, got {other:?}"),
    }
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn dev_full_gives_an_io_error_naming_it_and_stays_a_device() {
    let full = Path::new("/dev/full");
    let Ok(before) = std::fs::metadata(full) else {
        eprintln!("no /dev/full here; skipped");
        return;
    };
    let f = fixture();
    for overwrite in [false, true] {
        let options = McapOptions {
            overwrite,
            ..Default::default()
        };
        let e = write(full, &f.record, &runs(f), &options).unwrap_err();
        match &e {
            LabError::Io { path, source } => {
                assert_eq!(path, "/dev/full");
                assert_eq!(source.kind(), std::io::ErrorKind::StorageFull, "{source}");
            }
            other => panic!("expected Io, got {other:?}"),
        }
        let after = std::fs::metadata(full).unwrap();
        assert_eq!(after.file_type(), before.file_type(), "still a device");
    }
}

#[test]
fn a_directory_as_target_is_an_io_error() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let options = McapOptions {
        overwrite: true,
        ..Default::default()
    };
    let e = write(dir.path(), &f.record, &runs(f), &options).unwrap_err();
    assert!(matches!(&e, LabError::Io { .. }), "{e:?}");
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn duplicate_variant_names_are_refused() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dup.mcap");
    let r = McapRun {
        config: &f.variants[0].config,
        output: &f.outputs[0],
    };
    let e = write(&path, &f.record, &[r, r], &McapOptions::default()).unwrap_err();
    assert!(matches!(&e, LabError::Field { .. }), "{e:?}");
    assert!(entries(dir.path()).is_empty());
}

/// A build without the `zstd` feature (the default build; scripts/test enables it, and
/// tests/python/test_mcap.py checks the release binary and wheel refuse it).
#[cfg(not(feature = "zstd"))]
#[test]
fn compression_without_the_zstd_feature_is_an_error_saying_so() {
    let mut options = McapOptions::default();
    options.encoding.compression = eft_lab::mcap_out::Compression::Zstd;
    refused_naming(&options, "compression", "zstd");
}

/// f64, every codec: the values bit for bit, the chunks as asked.
#[test]
fn f64_files_round_trip_bit_for_bit_with_each_codec() {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    let outs: Vec<_> = f
        .variants
        .iter()
        .map(|v| &v.config)
        .zip(&f.outputs)
        .collect();
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        if !compression.available() {
            eprintln!("{} not built in; skipped", compression.name());
            continue;
        }
        let path = dir.path().join(format!("{}.mcap", compression.name()));
        let options = McapOptions {
            decimate: 4,
            encoding: Encoding {
                precision: Precision::F64,
                compression,
                ..Default::default()
            },
            ..Default::default()
        };
        let stats = write(&path, &f.record, &runs(f), &options).expect("write");
        let bytes = std::fs::read(&path).unwrap();
        let counts = check_file(&bytes, f, &outs, 4, Precision::F64);
        check_stats(&stats, &bytes, &counts);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let chunk_name = match compression {
            Compression::None => "",
            c => c.name(),
        };
        assert!(
            summary
                .chunk_indexes
                .iter()
                .all(|c| c.compression == chunk_name)
        );
        let meta = metadata(&bytes);
        let output = &meta.iter().find(|(n, _)| n == "eft.output").unwrap().1;
        assert_eq!(output["compression"], compression.name());
        if compression == Compression::Zstd {
            std::fs::copy(&path, kept_path("elcentro-comparison-f64-decimate4.mcap")).unwrap();
        }
    }
}

#[test]
fn variant_names_become_ros2_field_names() {
    use eft_lab::mcap_out::field_name;
    for (variant, field) in [
        ("no-correction", "no_correction"),
        ("linear", "linear"),
        ("Best.Of-3", "best_of_3"),
        ("90gpm", "v90gpm"),
        ("--a__b--", "a_b"),
        ("Ünïcode", "n_code"),
        ("___", "v"),
    ] {
        assert_eq!(field_name(variant), field, "{variant:?}");
    }
}

/// `signals` as a file at `precision` stores them, column by column.
fn stored_columns(out: &RunOutput, precision: Precision) -> Vec<Vec<u64>> {
    columns(out)
        .iter()
        .map(|c| c.iter().map(|&v| stored(v, precision).to_bits()).collect())
        .collect()
}

/// Runs on three time grids: one topic per grid in the order of its first run, a later
/// run of the first grid in that grid's messages, two variants whose field names clash
/// told apart, and every value read back by `mcap_in` as the run's own rounded to f32.
#[test]
fn runs_on_other_grids_get_topics_of_their_own() {
    let f = fixture();
    let mut slow = LabConfig::default();
    slow.controller.rate_hz = 1024.0;
    let two = crate::stream::two_mass_nonlinear(1e9);
    let extra = [
        ("Slow.1024", slow),
        ("2-mass", two),
        ("no_correction", LabConfig::default()),
    ];
    let extra_out: Vec<RunOutput> = extra
        .iter()
        .map(|(name, cfg)| run(&f.record, cfg, name).expect("run"))
        .collect();
    let outs: Vec<(&LabConfig, &RunOutput)> = vec![
        (&f.variants[0].config, &f.outputs[0]),
        (&extra[0].1, &extra_out[0]),
        (&extra[1].1, &extra_out[1]),
        (&extra[2].1, &extra_out[2]),
        (&f.variants[2].config, &f.outputs[2]),
    ];
    let runs: Vec<McapRun<'_>> = outs
        .iter()
        .map(|&(config, output)| McapRun { config, output })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grids.mcap");
    let stats = write(&path, &f.record, &runs, &McapOptions::default()).expect("write");
    let bytes = std::fs::read(&path).unwrap();

    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut channels: Vec<_> = summary.channels.values().cloned().collect();
    channels.sort_by_key(|c| c.topic.clone());
    let list = |c: &mcap::Channel, key: &str| -> Vec<String> {
        serde_json::from_str(&c.metadata[key]).unwrap()
    };
    let want = [
        (
            "/runs",
            vec!["no-correction", "no_correction", "best"],
            vec!["no_correction", "no_correction_2", "best"],
            "1",
            "4096",
        ),
        ("/runs_2", vec!["Slow.1024"], vec!["slow_1024"], "1", "1024"),
        ("/runs_3", vec!["2-mass"], vec!["v2_mass"], "2", "4096"),
    ];
    assert_eq!(channels.len(), want.len());
    for (c, (topic, variants, fields, masses, rate)) in channels.iter().zip(&want) {
        assert_eq!(c.topic, *topic);
        assert_eq!(list(c, "variants"), *variants, "{topic}");
        assert_eq!(list(c, "fields"), *fields, "{topic}");
        assert_eq!(c.metadata["masses"], *masses, "{topic}");
        assert_eq!(c.metadata["rate_hz"], *rate, "{topic}");
        let text = std::str::from_utf8(&c.schema.as_ref().unwrap().data).unwrap();
        let heads: Vec<String> = fields.iter().map(|f| format!("eft/Period {f}")).collect();
        assert_eq!(text.lines().take(fields.len()).collect::<Vec<_>>(), heads);
        assert!(text.contains(&format!("eft/Actuator[{masses}] actuator\n")));
        let n = outs
            .iter()
            .find(|(_, o)| o.summary.variant == variants[0])
            .unwrap()
            .1
            .signals
            .time
            .len();
        assert_eq!(stats.messages[*topic], n as u64, "{topic}");
    }

    let back = eft_lab::mcap_in::parse(&bytes, &path).expect("read back");
    assert_eq!(back.runs.len(), outs.len());
    for (r, (_, out)) in back.runs.iter().zip(&outs) {
        assert_eq!(r.name, out.summary.variant);
        let times = |t: &[f64]| t.iter().map(|&t| ns(t)).collect::<Vec<_>>();
        assert!(
            times(&r.signals.time) == times(&out.signals.time),
            "{} times",
            r.name
        );
        let got = columns_of(&r.signals);
        assert!(
            got == stored_columns(out, Precision::F32),
            "{} values",
            r.name
        );
    }
}

/// Every column of `s` in message order, as bits.
fn columns_of(s: &eft_lab::run::Signals) -> Vec<Vec<u64>> {
    signal_columns(s)
        .iter()
        .map(|c| c.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// A file of the previous layout (`period`: one `eft/msg/Period` topic per run, its
/// variant in the channel's metadata), made here from a one-run file of this layout (the
/// payload of a one-run message is the same in both), reads back to the same runs.
#[test]
fn files_of_the_period_layout_still_read() {
    let f = fixture();
    let (cfg, out) = (&f.variants[1].config, &f.outputs[1]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("new.mcap");
    let options = McapOptions {
        decimate: 8,
        ..Default::default()
    };
    write_run(&path, &f.record, cfg, out, &options).expect("write");
    let bytes = std::fs::read(&path).unwrap();

    let mut old = Vec::new();
    {
        let mut w = mcap::Writer::new(std::io::Cursor::new(&mut old)).unwrap();
        for (name, metadata) in metadata(&bytes) {
            w.write_metadata(&mcap::records::Metadata { name, metadata })
                .unwrap();
        }
        let schema = w
            .add_schema("eft/msg/Period", "ros2msg", PERIOD_TEXT_F32.as_bytes())
            .unwrap();
        let meta = BTreeMap::from([
            ("variant".to_string(), "linear".to_string()),
            ("masses".to_string(), "1".to_string()),
        ]);
        let channel = w.add_channel(schema, "/linear", "cdr", &meta).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            };
            w.write_to_known_channel(&header, &m.data).unwrap();
        }
        w.finish().unwrap();
    }
    let a = eft_lab::mcap_in::parse(&bytes, &path).unwrap();
    let b = eft_lab::mcap_in::parse(&old, Path::new("old.mcap")).unwrap();
    assert_eq!(b.runs.len(), 1);
    let (a, b) = (&a.runs[0], &b.runs[0]);
    assert_eq!(b.name, "linear");
    assert!(b.signals.time == a.signals.time, "times");
    assert!(columns_of(&b.signals) == columns_of(&a.signals), "values");
    assert_eq!(
        serde_json::to_string(&b.summary).unwrap(),
        serde_json::to_string(&a.summary).unwrap()
    );
}
