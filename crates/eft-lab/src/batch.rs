//! Sweeps: records x any configuration keys, run in parallel, one row per run, resumable,
//! and identical whatever the thread count.
//!
//! A sweep file (TOML):
//!
//! ```toml
//! records = ["records/elcentro.csv"]        # paths relative to the sweep file
//! config = "base.toml"                      # optional base configuration
//! [sweep]                                   # each key: a config key, or record.scale
//! "valve.preset" = ["30gpm", "90gpm"]
//! "controller.correction" = ["none", "linear"]
//! "controller.rate_hz" = [1024.0, 4096.0]
//! "record.scale" = [1.0]
//! ```
//!
//! Optional keys: `from_s`/`to_s` (segment every record), `mcap = true` (write each run to
//! `runs/run{id}.mcap`) and `mcap_decimate = K`.
//!
//! Runs are numbered in a fixed order (records outermost, then the sweep keys in the order
//! they are given, each in the order of its values), so run ids and rows never depend on
//! scheduling.

use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::LabConfig;
use crate::error::LabError;
use crate::inputs::RecordRequest;
use crate::run::{RunSummary, SharedExpected, run, run_summary};
use eft_io::record::Record;

/// A sweep as written in its file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Record files (relative to the sweep file).
    pub records: Vec<PathBuf>,
    /// Base configuration file (relative to the sweep file); default: the built-in default.
    #[serde(default)]
    pub config: Option<PathBuf>,
    /// Keep only this segment of each record (s).
    #[serde(default)]
    pub from_s: Option<f64>,
    /// End of the segment (s).
    #[serde(default)]
    pub to_s: Option<f64>,
    /// Also write every run's signals to `runs/run{id}.mcap` in the output directory.
    #[serde(default)]
    pub mcap: bool,
    /// Keep every K-th sample in those MCAP files.
    #[serde(default = "one")]
    pub mcap_decimate: usize,
    /// Swept keys and their values, in the file's order (the order of the runs and of
    /// the columns).
    #[serde(default, with = "in_order")]
    pub sweep: Vec<(String, Vec<toml::Value>)>,
}

/// A TOML table as (key, value) pairs in the order it was written.
mod in_order {
    use serde::de::{MapAccess, Visitor};
    use serde::ser::SerializeMap;
    use serde::{Deserializer, Serializer};

    type Pairs = Vec<(String, Vec<toml::Value>)>;

    pub(super) fn serialize<S: Serializer>(pairs: &Pairs, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(pairs.len()))?;
        for (k, v) in pairs {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Pairs, D::Error> {
        struct Ordered;
        impl<'de> Visitor<'de> for Ordered {
            type Value = Pairs;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a table of keys, each a list of values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Pairs, A::Error> {
                let mut out = Pairs::new();
                while let Some(entry) = map.next_entry::<String, Vec<toml::Value>>()? {
                    out.push(entry);
                }
                Ok(out)
            }
        }
        d.deserialize_map(Ordered)
    }
}

fn one() -> usize {
    1
}

/// One run of a sweep: its id, record and parameter values.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// 0-based id in the fixed order.
    pub id: usize,
    /// Index into the record list.
    pub record: usize,
    /// (key, value) for every swept key, in the sweep's key order.
    pub params: Vec<(String, toml::Value)>,
}

/// A loaded sweep, ready to run.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Records, loaded once.
    pub records: Vec<Record>,
    /// Base configuration.
    pub base: LabConfig,
    /// Every run.
    pub runs: Vec<RunSpec>,
    /// Swept keys, in the order given.
    pub keys: Vec<String>,
    /// Keep every K-th sample of each run in `runs/run{id}.mcap`; None: no MCAP per run.
    pub mcap_decimate: Option<usize>,
}

/// The result row of one run (worst over actuators for N > 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Run id.
    pub id: usize,
    /// Record path.
    pub record: String,
    /// Swept parameters, as their TOML text.
    pub params: BTreeMap<String, String>,
    /// The run's summary, or None when it failed.
    pub summary: Option<RunSummary>,
    /// The error, when it failed.
    pub error: Option<String>,
    /// Fingerprint of everything that determined this row ([`Sweep::fingerprint`]); a
    /// resumed sweep keeps a finished row only if it still matches.
    #[serde(default)]
    pub key: String,
}

/// Parse a sweep file and load its records and base configuration.
pub fn load_sweep(path: &Path) -> Result<Sweep, LabError> {
    let text = eft_io::input::read_text(path).map_err(|e| LabError::io(path, e))?;
    let file: SweepFile =
        toml::from_str(&text).map_err(|e| LabError::config(&path.display().to_string(), &e))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let base = match &file.config {
        Some(c) => crate::config::load_config(&dir.join(c))?,
        None => LabConfig::default(),
    };
    // Record paths are relative to the sweep file.
    let records = file
        .records
        .iter()
        .map(|r| {
            RecordRequest {
                path: dir.join(r),
                from: file.from_s,
                to: file.to_s,
                ..RecordRequest::default()
            }
            .load()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut sweep = Sweep::from_parts(records, base, &file.sweep)?;
    sweep.mcap_decimate = file.mcap.then_some(file.mcap_decimate);
    Ok(sweep)
}

impl Sweep {
    /// A sweep of `records` over `sweep` (key -> values, as in a sweep file's `[sweep]`
    /// table, in its order) from `base`, numbered as [`load_sweep`] numbers them (records
    /// outermost, then the keys in the given order, the last varying fastest). Every
    /// combination is validated before anything runs.
    pub fn from_parts(
        records: Vec<Record>,
        base: LabConfig,
        sweep: &[(String, Vec<toml::Value>)],
    ) -> Result<Sweep, LabError> {
        if records.is_empty() {
            return Err(LabError::field(
                "records",
                "the sweep names no record".into(),
            ));
        }
        for (k, (key, values)) in sweep.iter().enumerate() {
            if sweep[..k].iter().any(|(earlier, _)| earlier == key) {
                return Err(LabError::field(
                    &format!("sweep.{key}"),
                    "is given twice".into(),
                ));
            }
            if values.is_empty() {
                return Err(LabError::field(
                    &format!("sweep.{key}"),
                    "has no values".into(),
                ));
            }
        }
        let keys: Vec<String> = sweep.iter().map(|(k, _)| k.clone()).collect();
        // The count before building any run: the product of the value counts.
        let count = sweep.iter().fold(records.len() as f64, |n, (_, values)| {
            n * values.len() as f64
        });
        if count > MAX_RUNS as f64 {
            return Err(LabError::field(
                "sweep",
                format!(
                    "{count:.3e} runs ({} record(s) x the values of {} key(s)); at most \
                     {MAX_RUNS} per sweep: split it into several sweeps",
                    records.len(),
                    keys.len()
                ),
            ));
        }
        let mut runs = Vec::new();
        for r in 0..records.len() {
            let mut combos: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
            for (key, values) in sweep {
                combos = combos
                    .into_iter()
                    .flat_map(|c| {
                        values.iter().map(move |v| {
                            let mut c = c.clone();
                            c.push((key.clone(), v.clone()));
                            c
                        })
                    })
                    .collect();
            }
            for params in combos {
                runs.push(RunSpec {
                    id: runs.len(),
                    record: r,
                    params,
                });
            }
        }
        let sweep = Sweep {
            records,
            base,
            runs,
            keys,
            mcap_decimate: None,
        };
        for spec in &sweep.runs {
            let (cfg, _) = sweep.config_of(spec)?;
            crate::config::validate(&cfg)?;
        }
        Ok(sweep)
    }

    /// Run every spec in memory, `threads` at once (0 = all cores), writing no file:
    /// every row in id order, identical whatever the thread count.
    pub fn run_rows(&self, threads: usize) -> Result<Vec<Row>, LabError> {
        let pool = crate::stack::pool(threads)?;
        Ok(pool.install(|| {
            let truths = SharedTruths::of(self, &self.runs.iter().collect::<Vec<_>>());
            self.runs
                .par_iter()
                .with_max_len(1)
                .map(|spec| self.run_row(spec, None, &truths))
                .collect()
        }))
    }

    /// The configuration and record scale of one run.
    pub fn config_of(&self, spec: &RunSpec) -> Result<(LabConfig, f64), LabError> {
        let mut cfg = self.base.clone();
        let mut scale = 1.0;
        for (key, value) in &spec.params {
            if key == "record.scale" {
                scale = value
                    .as_float()
                    .or_else(|| value.as_integer().map(|i| i as f64))
                    .ok_or_else(|| {
                        LabError::field("sweep.record.scale", format!("{value} is not a number"))
                    })?;
                continue;
            }
            cfg.set(key, value.clone()).map_err(|e| match e {
                LabError::Field { key, message } => LabError::Field {
                    key: format!("sweep.{key} (run {})", spec.id),
                    message,
                },
                other => other,
            })?;
        }
        Ok((cfg, scale))
    }

    /// Run one spec; with `mcap_dir`, also write its MCAP file there.
    pub fn run_one(&self, spec: &RunSpec, mcap_dir: Option<&Path>) -> Row {
        self.run_row(spec, mcap_dir, &SharedTruths::NONE)
    }

    /// [`Sweep::run_one`], its expected response read from `truths` when it shares one.
    fn run_row(&self, spec: &RunSpec, mcap_dir: Option<&Path>, truths: &SharedTruths) -> Row {
        let row = self.run_row_alone(spec, mcap_dir, truths);
        truths.done(spec.id);
        row
    }

    fn run_row_alone(&self, spec: &RunSpec, mcap_dir: Option<&Path>, truths: &SharedTruths) -> Row {
        let params = spec
            .params
            .iter()
            .map(|(k, v)| (k.clone(), param_text(v)))
            .collect();
        let record_path = self.records[spec.record].provenance().path.clone();
        let result = self.config_of(spec).and_then(|(cfg, scale)| {
            let rec = if scale == 1.0 {
                self.records[spec.record].clone()
            } else {
                self.records[spec.record].scale(scale)?
            };
            let name = format!("run{}", spec.id);
            let (Some(dir), Some(decimate)) = (mcap_dir, self.mcap_decimate) else {
                // Only the row is kept: no signal is stored beyond what its metrics read.
                return truths.run_summary(spec.id, &rec, &cfg, &name);
            };
            let out = run(&rec, &cfg, &name)?;
            let options = crate::mcap_out::McapOptions {
                decimate,
                overwrite: true,
                ..Default::default()
            };
            crate::mcap_out::write_run(
                dir.join(format!("{name}.mcap")),
                &rec,
                &cfg,
                &out,
                &options,
            )?;
            Ok(out.summary)
        });
        let key = self.fingerprint(spec);
        match result {
            Ok(summary) => Row {
                id: spec.id,
                record: record_path,
                params,
                summary: Some(summary),
                error: None,
                key,
            },
            Err(e) => Row {
                id: spec.id,
                record: record_path,
                params,
                summary: None,
                error: Some(e.to_string()),
                key,
            },
        }
    }

    /// A fingerprint of everything that determines `spec`'s row: its whole resolved
    /// configuration, its record's samples and interval (after processing and scaling),
    /// the MCAP decimation, and the eft version. 64-bit FNV-1a, as 16 hex digits.
    pub fn fingerprint(&self, spec: &RunSpec) -> String {
        let mut h = Fnv::default();
        h.write(env!("CARGO_PKG_VERSION").as_bytes());
        match self.config_of(spec) {
            Ok((cfg, scale)) => {
                h.write(crate::config::to_toml(&cfg).unwrap_or_default().as_bytes());
                h.write(&scale.to_bits().to_le_bytes());
            }
            Err(e) => h.write(e.to_string().as_bytes()),
        }
        if let Some(rec) = self.records.get(spec.record) {
            h.write(&rec.dt().to_bits().to_le_bytes());
            for a in rec.accel() {
                h.write(&a.to_bits().to_le_bytes());
            }
        }
        h.write(&self.mcap_decimate.map_or(0, |d| d as u64 + 1).to_le_bytes());
        format!("{:016x}", h.0)
    }
}

/// 64-bit FNV-1a: a stable, dependency-free hash for [`Sweep::fingerprint`] (not for
/// security: it only tells a changed sweep from the one that wrote the journal).
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
        // A separator, so that ("ab", "c") and ("a", "bc") differ.
        self.0 = (self.0 ^ 0xff).wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// A parameter value as a CSV cell: strings bare, everything else as TOML writes it.
fn param_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Most runs one sweep may hold (each is a configuration built and validated up front).
pub const MAX_RUNS: usize = 1_000_000;

/// Where a sweep writes: `results.csv`, `results.jsonl`, and a journal while running.
#[derive(Clone, Debug)]
pub struct BatchOutput {
    /// The output directory.
    pub dir: PathBuf,
}

impl BatchOutput {
    fn journal(&self) -> PathBuf {
        self.dir.join("journal.jsonl")
    }

    /// Rows already finished by an earlier, interrupted run of the same sweep.
    pub fn finished(&self) -> BTreeMap<usize, Row> {
        let mut done = BTreeMap::new();
        for path in [self.dir.join("results.jsonl"), self.journal()] {
            if let Ok(f) = std::fs::File::open(&path) {
                for line in std::io::BufReader::new(f).lines().map_while(Result::ok) {
                    if let Ok(row) = serde_json::from_str::<Row>(&line) {
                        done.insert(row.id, row);
                    }
                }
            }
        }
        done
    }
}

/// Remove `.run*.mcap.tmp-*` left in `dir` by an interrupted sweep (killed before its
/// temporary files could be removed).
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(".run") && name.contains(".mcap.tmp-") {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Run every spec not yet finished, `threads` at once (0 = all cores), calling `progress`
/// with (finished, total) after each. Returns every row in id order.
pub fn run_sweep(
    sweep: &Sweep,
    out: &BatchOutput,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<Row>, LabError> {
    if out.dir.exists() && !out.dir.is_dir() {
        return Err(LabError::io(
            &out.dir,
            std::io::Error::new(
                std::io::ErrorKind::NotADirectory,
                "is not a directory (the sweep's output directory)",
            ),
        ));
    }
    std::fs::create_dir_all(&out.dir).map_err(|e| LabError::io(&out.dir, e))?;
    let mut done = out.finished();
    // A row is kept only if everything that determined it is unchanged (the whole
    // configuration, the record's samples, the eft version): a changed sweep reruns what
    // changed, and a journal from before the fingerprint reruns everything.
    done.retain(|id, row| {
        sweep
            .runs
            .get(*id)
            .is_some_and(|spec| !row.key.is_empty() && row.key == sweep.fingerprint(spec))
    });
    remove_stale_temporaries(&out.dir.join("runs"));
    let todo: Vec<&RunSpec> = sweep
        .runs
        .iter()
        .filter(|s| !done.contains_key(&s.id))
        .collect();
    let mcap_dir = out.dir.join("runs");
    if sweep.mcap_decimate.is_some() {
        std::fs::create_dir_all(&mcap_dir).map_err(|e| LabError::io(&mcap_dir, e))?;
    }
    let journal = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.journal())
        .map_err(|e| LabError::io(&out.journal(), e))?;
    let journal = Mutex::new(journal);
    let total = sweep.runs.len();
    let finished = std::sync::atomic::AtomicUsize::new(done.len());
    progress(done.len(), total);
    let pool = crate::stack::pool(threads)?;
    let rows: Vec<Row> = pool.install(|| {
        let truths = SharedTruths::of(sweep, &todo);
        // One row per job: rows differ in cost (a row that trips early is cheap), so a
        // worker left idle takes the next row, not half of a long range.
        todo.par_iter()
            .with_max_len(1)
            .map(|spec| {
                let row = sweep.run_row(spec, Some(&mcap_dir), &truths);
                if let Ok(line) = serde_json::to_string(&row) {
                    if let Ok(mut j) = journal.lock() {
                        let _ = writeln!(j, "{line}");
                    }
                }
                let n = finished.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
                progress(n, total);
                row
            })
            .collect()
    });
    for row in rows {
        done.insert(row.id, row);
    }
    let rows: Vec<Row> = done.into_values().collect();
    let mut jsonl = String::new();
    for row in &rows {
        jsonl.push_str(&serde_json::to_string(row).map_err(LabError::internal)?);
        jsonl.push('\n');
    }
    // Both results files committed together (the journal stays until they are).
    let mut results = eft_io::output::Outputs::new(&[], true);
    results.put(&out.dir.join("results.jsonl"), jsonl.into_bytes())?;
    results.put(
        &out.dir.join("results.csv"),
        to_csv(&sweep.keys, &rows).into_bytes(),
    )?;
    results.commit()?;
    let _ = std::fs::remove_file(out.journal());
    Ok(rows)
}

/// The expected responses a sweep's summary rows share. A row's expected response (the
/// true structure under the record) costs about as much as its metrics; rows on one
/// record at one scale whose configurations share it ([`crate::run::shares_expected`]:
/// the specimen, the rate and the substeps, as a sweep over gains, valves or delays does)
/// read one copy instead, computed by the first of them to start and freed when the last
/// has ended. A row that starts while the copy is being computed integrates its own
/// rather than wait. The copy is the same stepper on the same inputs, so every row is the
/// same, bit for bit, whatever the order and the thread count.
struct SharedTruths {
    /// Each run's group, by id (None: it integrates its own).
    group_of: Vec<Option<usize>>,
    groups: Vec<Mutex<Truth>>,
}

/// One group of [`SharedTruths`].
struct Truth {
    shared: CopyState,
    /// Rows of the group still to end.
    left: usize,
}

/// Where a group's copy stands.
enum CopyState {
    /// No row has started it.
    Unstarted,
    /// A row is computing it.
    Computing,
    /// Computed.
    Ready(std::sync::Arc<SharedExpected>),
    /// Computing it failed, or its last row has ended: each row integrates its own (and a
    /// failing one reports its own error).
    Gone,
}

impl SharedTruths {
    /// No row shares.
    const NONE: SharedTruths = SharedTruths {
        group_of: Vec::new(),
        groups: Vec::new(),
    };

    /// The groups of the summary rows `todo` of `sweep` (none where each row keeps every
    /// signal for its MCAP file), their configurations resolved in parallel (in the
    /// caller's pool). A group of one row is no group, and if the copies would hold more
    /// than [`crate::stack::REUSE_BYTES`] together, no row shares.
    fn of(sweep: &Sweep, todo: &[&RunSpec]) -> SharedTruths {
        if sweep.mcap_decimate.is_some() {
            return SharedTruths::NONE;
        }
        // Per row: what its expected response depends on, and that copy's bytes.
        let keyed: Vec<Option<(String, f64)>> = todo
            .par_iter()
            .map(|spec| {
                let (cfg, scale) = sweep.config_of(spec).ok()?;
                let (record, scale) = (spec.record, scale.to_bits());
                let key = format!("{record} {scale:x} {}", crate::run::expected_key(&cfg));
                let periods = sweep.records[spec.record].duration() * cfg.controller.rate_hz;
                Some((key, 8.0 * (periods + 1.0) * cfg.masses() as f64))
            })
            .collect();
        let mut keys = std::collections::HashMap::new();
        // Per group: its rows and the bytes of its copy.
        let mut groups: Vec<(Vec<usize>, f64)> = Vec::new();
        for (spec, keyed) in todo.iter().zip(keyed) {
            let Some((key, bytes)) = keyed else {
                continue;
            };
            let g = *keys.entry(key).or_insert_with(|| {
                groups.push((Vec::new(), bytes));
                groups.len() - 1
            });
            groups[g].0.push(spec.id);
        }
        groups.retain(|(rows, _)| rows.len() > 1);
        let bytes: f64 = groups.iter().map(|(_, b)| b).sum();
        if groups.is_empty() || bytes > crate::stack::REUSE_BYTES as f64 {
            return SharedTruths::NONE;
        }
        let mut group_of = vec![None; sweep.runs.len()];
        for (g, (rows, _)) in groups.iter().enumerate() {
            for &id in rows {
                if let Some(slot) = group_of.get_mut(id) {
                    *slot = Some(g);
                }
            }
        }
        let groups = groups
            .iter()
            .map(|(rows, _)| {
                Mutex::new(Truth {
                    shared: CopyState::Unstarted,
                    left: rows.len(),
                })
            })
            .collect();
        SharedTruths { group_of, groups }
    }

    fn group(&self, id: usize) -> Option<&Mutex<Truth>> {
        let g = self.group_of.get(id).copied().flatten()?;
        self.groups.get(g)
    }

    /// [`run_summary`] of row `id`, its expected response shared if it is in a group.
    fn run_summary(
        &self,
        id: usize,
        rec: &Record,
        cfg: &LabConfig,
        name: &str,
    ) -> Result<RunSummary, LabError> {
        let shared = self.group(id).and_then(|truth| {
            let mut t = lock(truth);
            match &t.shared {
                CopyState::Ready(shared) => return Some(shared.clone()),
                CopyState::Computing | CopyState::Gone => return None,
                CopyState::Unstarted => t.shared = CopyState::Computing,
            }
            // Computed outside the lock: the group's rows that start meanwhile integrate
            // their own.
            drop(t);
            let computed = crate::run::expected_displacement(rec, cfg)
                .ok()
                .map(|x| std::sync::Arc::new(SharedExpected::ready(x)));
            // This row has not ended, so the group has a row left to read it.
            lock(truth).shared = computed.clone().map_or(CopyState::Gone, CopyState::Ready);
            computed
        });
        match shared {
            Some(shared) => crate::run::run_summary_sharing(rec, cfg, name, &shared),
            None => run_summary(rec, cfg, name),
        }
    }

    /// Row `id` has ended: the group's copy is freed after its last row.
    fn done(&self, id: usize) {
        if let Some(truth) = self.group(id) {
            let mut t = lock(truth);
            t.left = t.left.saturating_sub(1);
            if t.left == 0 {
                t.shared = CopyState::Gone;
            }
        }
    }
}

/// `truth` locked, whether or not a row panicked holding it (its state stays valid).
fn lock(truth: &Mutex<Truth>) -> std::sync::MutexGuard<'_, Truth> {
    truth
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// How many of [`METRIC_COLUMNS`] are numbers: all but the last, `interlock`.
pub const NUMERIC_METRICS: usize = 13;

/// Metric columns of the CSV, in order: the numeric ones, then `interlock`.
pub const METRIC_COLUMNS: [&str; NUMERIC_METRICS + 1] = [
    "force_delay_ms",
    "force_normalised_error_pct",
    "force_peak_error_pct",
    "displacement_delay_ms",
    "displacement_normalised_error_pct",
    "displacement_peak_error_pct",
    "fourier_ratio_near_fn",
    "peak_force_n",
    "peak_velocity_m_per_s",
    "peak_flow_m3_per_s",
    "peak_spool",
    "peak_displacement_m",
    "peak_expected_displacement_m",
    "interlock",
];

/// The metric values of a summary in [`METRIC_COLUMNS`] order (worst over actuators).
pub fn metric_values(s: &RunSummary) -> Vec<String> {
    let mut v: Vec<String> = metric_numbers(s)
        .iter()
        // `{:?}` prints the shortest text that parses back to the same f64.
        .map(|x| format!("{x:?}"))
        .collect();
    v.push(
        s.interlock
            .as_ref()
            .map(|t| format!("{}@{:?}", t.limit, t.time_s))
            .unwrap_or_default(),
    );
    v
}

/// The numeric metrics of a summary: the first [`NUMERIC_METRICS`] of [`METRIC_COLUMNS`],
/// worst over actuators (the smallest `fourier_ratio_near_fn`).
pub fn metric_numbers(s: &RunSummary) -> [f64; NUMERIC_METRICS] {
    let worst = |f: &dyn Fn(&crate::run::ActuatorSummary) -> f64| {
        s.actuators.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
    };
    let min = |f: &dyn Fn(&crate::run::ActuatorSummary) -> f64| {
        s.actuators.iter().map(f).fold(f64::INFINITY, f64::min)
    };
    [
        worst(&|a| a.force.delay_ms),
        worst(&|a| a.force.normalised_error_pct),
        worst(&|a| a.force.peak_error_pct),
        worst(&|a| a.displacement.delay_ms),
        worst(&|a| a.displacement.normalised_error_pct),
        worst(&|a| a.displacement.peak_error_pct),
        min(&|a| a.fourier_ratio_near_fn),
        worst(&|a| a.peak_force_n),
        worst(&|a| a.peak_velocity_m_per_s),
        worst(&|a| a.peak_flow_m3_per_s),
        worst(&|a| a.peak_spool),
        worst(&|a| a.peak_displacement_m),
        worst(&|a| a.peak_expected_displacement_m),
    ]
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The rows as CSV: id, record, swept keys, metrics, error.
pub fn to_csv(keys: &[String], rows: &[Row]) -> String {
    let mut out = String::new();
    let mut header: Vec<String> = vec!["id".into(), "record".into()];
    header.extend(keys.iter().cloned());
    header.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
    header.push("error".into());
    out.push_str(
        &header
            .iter()
            .map(|h| csv_field(h))
            .collect::<Vec<_>>()
            .join(","),
    );
    out.push('\n');
    for row in rows {
        let mut cells = vec![row.id.to_string(), row.record.clone()];
        cells.extend(
            keys.iter()
                .map(|k| row.params.get(k).cloned().unwrap_or_default()),
        );
        match &row.summary {
            Some(s) => cells.extend(metric_values(s)),
            None => cells.extend(std::iter::repeat_n(String::new(), METRIC_COLUMNS.len())),
        }
        cells.push(row.error.clone().unwrap_or_default());
        out.push_str(
            &cells
                .iter()
                .map(|c| csv_field(c))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}
