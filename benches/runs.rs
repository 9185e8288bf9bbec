//! Whole runs through the std layer: El Centro at 1024 and 4096 Hz with and without MCAP
//! writing, records of 0.5 to 32 minutes, the MCAP file of the default comparison set in each layout and encoding, a
//! batch of 64 runs on 1 and 2 threads, and record parsing throughput.

use std::path::{Path, PathBuf};

use divan::counter::{BytesCount, ItemsCount};
use divan::{Bencher, black_box};
use eft_io::record::{ReadOptions, Record, read};
use eft_lab::batch::Sweep;
use eft_lab::config::LabConfig;
use eft_lab::mcap_out::{Compression, Encoding, McapOptions, McapRun, Precision};
use eft_lab::run::Variant;

fn main() {
    divan::main();
}

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("records")
        .join(name)
}

fn elcentro() -> Record {
    read(path("elcentro.csv"), &ReadOptions::default()).unwrap()
}

/// The default configuration (the paper's specimen, 90 gpm valve, digital with
/// prediction and feedforward, linear correction) at `rate` Hz.
fn config(rate: f64) -> LabConfig {
    let mut c = LabConfig::default();
    c.controller.rate_hz = rate;
    c.controller.correction = eft_core::Correction::Linear;
    c.controller.prediction = eft_lab::config::PredictionChoice::BEST;
    c.controller.feedforward = true;
    c
}

/// One whole run keeping every signal (`eft_lab::run::run`, what Python's `eft.run`
/// returns): expected response, the loop, every signal, the summary metrics. Counter:
/// controller periods.
#[divan::bench(args = [1024.0, 4096.0], sample_count = 10)]
fn elcentro_run(b: Bencher, rate: f64) {
    let (rec, cfg) = (elcentro(), config(rate));
    bench_periods(b, &rec, &cfg, || {
        eft_lab::run::run(&rec, &cfg, "run").unwrap().summary
    });
}

/// One whole run as `eft run --single --no-mcap` and a batch row do it
/// (`eft_lab::run::run_summary`): the same summary, bit for bit, keeping only the four
/// signals its metrics read. Counter: controller periods.
#[divan::bench(args = [1024.0, 4096.0], sample_count = 10)]
fn elcentro_run_summary(b: Bencher, rate: f64) {
    let (rec, cfg) = (elcentro(), config(rate));
    bench_summary(b, &rec, &cfg);
}

/// Time `run` (a run of `cfg` on `rec`); counter: controller periods.
fn bench_periods(
    b: Bencher,
    rec: &Record,
    cfg: &LabConfig,
    run: impl Fn() -> eft_lab::run::RunSummary + Sync,
) {
    let steps = eft_lab::setup::Setup::<1>::new(cfg, rec).unwrap().periods;
    b.counter(ItemsCount::new(steps))
        .bench_local(|| black_box(run().steps));
}

/// [`bench_periods`] of `run_summary`.
fn bench_summary(b: Bencher, rec: &Record, cfg: &LabConfig) {
    bench_periods(b, rec, cfg, || {
        eft_lab::run::run_summary(rec, cfg, "run").unwrap()
    });
}

/// The floor of `elcentro_run` in the same run: the eft-core `Simulation` of the same
/// configuration stepped over the same record, built outside the timed region, with no
/// expected response, no signal storage and no metrics (only the peak force is kept, so
/// the loop is not optimised away). `elcentro_run / elcentro_run_core_loop` is what the
/// std layer costs. Counter: controller periods.
#[divan::bench(args = [1024.0, 4096.0], sample_count = 10)]
fn elcentro_run_core_loop(b: Bencher, rate: f64) {
    let rec = elcentro();
    let cfg = config(rate);
    let setup = eft_lab::setup::Setup::<1>::new(&cfg, &rec).unwrap();
    let steps = setup.periods;
    b.counter(ItemsCount::new(steps))
        .with_inputs(|| setup.simulation::<eft_core::Dense<1>>().unwrap())
        .bench_local_values(|mut sim| {
            let mut peak = 0.0_f64;
            for _ in 0..steps {
                peak = peak.max(sim.step().unwrap().force[0].abs());
            }
            black_box(peak)
        });
}

/// El Centro repeated end to end (a seismic record has no quiet tail to lose) until it
/// lasts at least `minutes`.
fn long_record(minutes: f64) -> Record {
    let rec = elcentro();
    let copies = ((minutes * 60.0) / rec.duration()).ceil() as usize;
    let accel: Vec<f64> = (0..copies)
        .flat_map(|_| rec.accel().iter().copied())
        .collect();
    let label = format!("elcentro x{copies}");
    Record::from_samples(rec.dt(), accel, &label, eft_io::record::Units::MPerS2).unwrap()
}

/// `elcentro_run_summary` (`eft run --single --no-mcap`) at 4096 Hz on records of 0.5,
/// 2, 8 and 32 minutes: with controller periods as the counter, the throughput column is
/// the run time per simulated second (issue #14: constant within 20 % across the
/// lengths). Peak memory is measured with the CLI on the same records (benches/README.md,
/// "Long records").
#[divan::bench(args = [0.5, 2.0, 8.0, 32.0], sample_count = 3, sample_size = 1)]
fn long_record_run(b: Bencher, minutes: f64) {
    bench_summary(b, &long_record(minutes), &config(4096.0));
}

/// `eft run --record records/elcentro.csv` without the printing: the comparison set
/// simulated on three threads while this one writes the default MCAP file
/// (`eft_lab::run_file`). Beside it, `elcentro_comparison_then_mcap`: the runs first,
/// every signal kept, then the same file from them (how `eft run` did it before).
#[divan::bench(sample_count = 5)]
fn elcentro_comparison_live_mcap(b: Bencher) {
    let rec = elcentro();
    let variants = eft_lab::run::comparison_set(&LabConfig::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    b.bench_local(|| {
        let out = eft_io::output::AtomicFile::create(&path, true).unwrap();
        let done =
            eft_lab::run_file::run_into(&out, &rec, &variants, &McapOptions::default()).unwrap();
        out.commit().unwrap();
        black_box(done.stats.bytes)
    });
}

/// The comparison set run first (every signal kept), then written: the reference for
/// `elcentro_comparison_live_mcap`.
#[divan::bench(sample_count = 5)]
fn elcentro_comparison_then_mcap(b: Bencher) {
    let rec = elcentro();
    let variants = eft_lab::run::comparison_set(&LabConfig::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let options = McapOptions {
        overwrite: true,
        ..McapOptions::default()
    };
    b.bench_local(|| {
        let outputs = eft_lab::run::run_all(&rec, &variants).unwrap();
        let runs = mcap_runs(&variants, &outputs);
        black_box(
            eft_lab::mcap_out::write(&path, &rec, &runs, &options)
                .unwrap()
                .bytes,
        )
    });
}

/// The same run followed by the MCAP file of every signal (to a temporary directory).
#[divan::bench(args = [1024.0, 4096.0], sample_count = 5)]
fn elcentro_run_and_mcap(b: Bencher, rate: f64) {
    let rec = elcentro();
    let cfg = config(rate);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let options = McapOptions {
        overwrite: true,
        ..McapOptions::default()
    };
    let steps = (rec.duration() * rate).floor() as usize + 1;
    b.counter(ItemsCount::new(steps)).bench_local(|| {
        let run = eft_lab::run::run(&rec, &cfg, "run").unwrap();
        let runs = [McapRun {
            config: &cfg,
            output: &run,
        }];
        black_box(
            eft_lab::mcap_out::write(&out, &rec, &runs, &options)
                .unwrap()
                .bytes,
        )
    });
}

/// Only the MCAP writing of a finished 4096 Hz run (about 300,000 messages).
#[divan::bench(sample_count = 5)]
fn elcentro_mcap_write_only(b: Bencher) {
    let rec = elcentro();
    let cfg = config(4096.0);
    let v = Variant {
        name: "run".into(),
        config: cfg.clone(),
    };
    let run = eft_lab::run::run(&rec, &v.config, &v.name).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let options = McapOptions {
        overwrite: true,
        ..McapOptions::default()
    };
    b.bench_local(|| {
        let runs = [McapRun {
            config: &cfg,
            output: &run,
        }];
        black_box(
            eft_lab::mcap_out::write(&out, &rec, &runs, &options)
                .unwrap()
                .bytes,
        )
    });
}

/// The default comparison set (`eft run --record records/elcentro.csv`: 3 variants,
/// 4096 Hz, 127,714 periods), run once.
fn comparison_set() -> (Record, Vec<Variant>, Vec<eft_lab::run::RunOutput>) {
    let rec = elcentro();
    let variants = eft_lab::run::comparison_set(&LabConfig::default());
    let outputs = eft_lab::run::run_all(&rec, &variants).unwrap();
    (rec, variants, outputs)
}

/// The variants' runs as the MCAP writer takes them.
fn mcap_runs<'a>(
    variants: &'a [Variant],
    outputs: &'a [eft_lab::run::RunOutput],
) -> Vec<McapRun<'a>> {
    variants
        .iter()
        .zip(outputs)
        .map(|(v, output)| McapRun {
            config: &v.config,
            output,
        })
        .collect()
}

/// The encoding named `label`: `{f32|f64}-{none|lz4|zstdL}[-tT]` (zstd level L, T worker
/// threads).
fn encoding(label: &str) -> Encoding {
    let mut parts = label.split('-');
    let precision = Precision::parse("precision", parts.next().unwrap()).unwrap();
    let codec = parts.next().unwrap();
    let (compression, level) = match codec.strip_prefix("zstd") {
        Some(level) => (Compression::Zstd, level.parse().unwrap()),
        None => (Compression::parse("compression", codec).unwrap(), 0),
    };
    let threads = parts
        .next()
        .map_or(0, |t| t.strip_prefix('t').unwrap().parse().unwrap());
    Encoding {
        precision,
        compression,
        level,
        threads,
    }
}

/// The MCAP writing alone of the default comparison set, in the layout of `eft run` (one
/// `eft/msg/Period` message per variant and period) at each encoding. The file size and
/// message count are printed once before the timing.
#[divan::bench(
    args = [
        "f64-none", "f64-zstd3-t0", "f32-none", "f32-lz4",
        "f32-zstd1-t0", "f32-zstd1-t1", "f32-zstd1-t2",
        "f32-zstd3-t0", "f32-zstd3-t1", "f32-zstd3-t2",
    ],
    sample_count = 5
)]
fn comparison_mcap_write(b: Bencher, label: &str) {
    let (rec, variants, outputs) = comparison_set();
    let runs = mcap_runs(&variants, &outputs);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.mcap");
    let options = McapOptions {
        overwrite: true,
        encoding: encoding(label),
        ..McapOptions::default()
    };
    let stats = eft_lab::mcap_out::write(&out, &rec, &runs, &options).unwrap();
    let periods = outputs[0].signals.time.len();
    eprintln!(
        "{label}: {} bytes, {} messages, {:.3} bytes/sample",
        stats.bytes,
        stats.total_messages,
        stats.bytes as f64 / (periods * 43) as f64
    );
    b.bench_local(|| {
        black_box(
            eft_lab::mcap_out::write(&out, &rec, &runs, &options)
                .unwrap()
                .bytes,
        )
    });
}

/// The layout `eft run` wrote before issue #14, as a reference: `/ground_motion` plus one
/// narrow `float64` topic per actuator and per mass of each variant (43 signals in 7
/// topics), uncompressed 1 MiB chunks. The same mcap writer and settings as the old
/// `mcap_out`, without the metadata records (a few kB).
#[divan::bench(sample_count = 5)]
fn comparison_mcap_write_old_narrow_f64(b: Bencher) {
    let (_, _, outputs) = comparison_set();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("old.mcap");
    let write = || {
        let file = std::fs::File::create(&out).unwrap();
        let sink = mcap::write::NoSeek::new(std::io::BufWriter::with_capacity(1 << 16, file));
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(1 << 20))
            .disable_seeking(true)
            .create(sink)
            .unwrap();
        let mut schema = |name: &str, fields: &[&str]| {
            let text: String = fields.iter().map(|f| format!("float64 {f}\n")).collect();
            w.add_schema(name, "ros2msg", text.as_bytes()).unwrap()
        };
        let ground = schema("eft/msg/GroundMotion", &["accel"]);
        let act = schema(
            "eft/msg/Actuator",
            &[
                "force_cmd",
                "command_volts",
                "correction_volts",
                "feedback_volts",
                "drive_volts",
                "spool",
                "flow",
                "pressure",
                "force",
            ],
        );
        let mass = schema("eft/msg/Mass", &["x", "v", "a", "x_expected", "v_expected"]);
        let none = Default::default();
        let g = w
            .add_channel(ground, "/ground_motion", "cdr", &none)
            .unwrap();
        let mut channels = Vec::new();
        for o in &outputs {
            let v = &o.summary.variant;
            let a = w
                .add_channel(act, &format!("/{v}/actuator0"), "cdr", &none)
                .unwrap();
            let m = w
                .add_channel(mass, &format!("/{v}/mass0"), "cdr", &none)
                .unwrap();
            channels.push((a, m));
        }
        let mut buf = Vec::with_capacity(4 + 8 * 9);
        type Old = mcap::Writer<mcap::write::NoSeek<std::io::BufWriter<std::fs::File>>>;
        let mut put = |w: &mut Old, channel: u16, k: usize, t: u64, values: &[f64]| {
            buf.clear();
            buf.extend_from_slice(&[0, 1, 0, 0]);
            for v in values {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: k as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &buf).unwrap();
        };
        let s0 = &outputs[0].signals;
        for k in 0..s0.time.len() {
            let t = (s0.time[k] * 1e9).round() as u64;
            put(&mut w, g, k, t, &[s0.ground_accel[k]]);
            for (o, &(a, m)) in outputs.iter().zip(&channels) {
                let (ac, ms) = (&o.signals.actuators[0], &o.signals.masses[0]);
                let av = [
                    ac.force_cmd[k],
                    ac.command_volts[k],
                    ac.correction_volts[k],
                    ac.feedback_volts[k],
                    ac.drive_volts[k],
                    ac.spool[k],
                    ac.flow[k],
                    ac.pressure[k],
                    ac.force[k],
                ];
                put(&mut w, a, k, t, &av);
                let mv = [
                    ms.x[k],
                    ms.v[k],
                    ms.a[k],
                    ms.x_expected[k],
                    ms.v_expected[k],
                ];
                put(&mut w, m, k, t, &mv);
            }
        }
        let summary = w.finish().unwrap();
        drop(w);
        summary.stats.map_or(0, |s| s.message_count)
    };
    let messages = write();
    let bytes = std::fs::metadata(&out).unwrap().len();
    let periods = outputs[0].signals.time.len();
    eprintln!(
        "old narrow f64 none: {bytes} bytes, {messages} messages, {:.3} bytes/sample",
        bytes as f64 / (periods * 43) as f64
    );
    b.bench_local(|| black_box(write()));
}

/// A sweep of 64 whole El Centro runs at 1024 Hz (64 correction gains) on 1 and 2
/// threads, in memory. Counter: controller periods over all 64 runs.
#[divan::bench(args = [1, 2], sample_count = 3)]
fn batch_64_runs(b: Bencher, threads: usize) {
    let rec = elcentro();
    let gains = (0..64)
        .map(|i| toml::Value::Float(0.5 + i as f64 / 63.0))
        .collect();
    let sweep = [("controller.correction_gain".to_string(), gains)];
    let cfg = config(1024.0);
    let steps = (rec.duration() * 1024.0).floor() as usize + 1;
    let sweep = Sweep::from_parts(vec![rec], cfg, &sweep).unwrap();
    b.counter(ItemsCount::new(64 * steps))
        .bench_local(|| black_box(sweep.run_rows(threads).unwrap().len()));
}

/// Reading and converting a record file. Counter: bytes of the file.
#[divan::bench(args = ["RSN6_IMPVALL_I-ELC180.AT2", "RSN753_LOMAP_CLS000.AT2", "elcentro.csv"])]
fn parse_record(b: Bencher, name: &str) {
    let p = path(name);
    let bytes = std::fs::metadata(&p).unwrap().len();
    b.counter(BytesCount::new(bytes))
        .bench_local(|| black_box(read(&p, &ReadOptions::default()).unwrap().npts()));
}
