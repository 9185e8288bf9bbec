//! Whole runs through the std layer: El Centro at 1024 and 4096 Hz with and without MCAP
//! writing, a batch of 64 runs on 1 and 2 threads, and record parsing throughput.

use std::path::{Path, PathBuf};

use divan::counter::{BytesCount, ItemsCount};
use divan::{Bencher, black_box};
use eft_io::record::{ReadOptions, Record, read};
use eft_lab::batch::Sweep;
use eft_lab::config::LabConfig;
use eft_lab::mcap_out::{McapOptions, McapRun};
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

/// One whole run as `eft run --single --no-mcap` does it: expected response, the loop,
/// every signal kept, the summary metrics. Counter: controller periods.
#[divan::bench(args = [1024.0, 4096.0], sample_count = 10)]
fn elcentro_run(b: Bencher, rate: f64) {
    let rec = elcentro();
    let cfg = config(rate);
    let steps = (rec.duration() * rate).floor() as usize + 1;
    b.counter(ItemsCount::new(steps))
        .bench_local(|| black_box(eft_lab::run::run(&rec, &cfg, "run").unwrap().summary.steps));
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
