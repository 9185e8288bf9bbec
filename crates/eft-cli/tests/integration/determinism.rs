//! Same inputs, same bytes: `eft run` twice, and `eft batch` on 1, 2 and 8 threads, give
//! byte-identical MCAP, summary and result files (compared by a 64-bit FNV-1a digest of
//! every file, and then byte for byte).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn eft(args: &[&str], dir: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_eft"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn record(name: &str) -> String {
    let p: PathBuf = [env!("CARGO_MANIFEST_DIR"), "..", "..", "records", name]
        .iter()
        .collect();
    p.display().to_string()
}

/// FNV-1a, 64 bits: a stable digest (the same on every platform and run).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Digest of every file under `dir`, by relative path.
fn digests(dir: &Path) -> BTreeMap<String, (u64, usize)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.insert(rel, (fnv1a(&bytes), bytes.len()));
            }
        }
    }
    out
}

#[test]
fn two_runs_write_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = record("elcentro.csv");
    for n in ["a", "b"] {
        std::fs::create_dir(d.join(n)).unwrap();
        // Sensor noise on, so the seeded noise stream is part of what must repeat.
        std::fs::write(
            d.join(n).join("noise.toml"),
            "[sensors.load_cell]\nnoise_std = 50.0\n[sensors.velocity]\nnoise_std = 1e-4\n",
        )
        .unwrap();
        eft(
            &[
                "run",
                "--record",
                &rec,
                "--to",
                "3",
                "--config",
                "noise.toml",
                "--out",
                "run.mcap",
                "--summary",
                "summary.json",
            ],
            &d.join(n),
        );
    }
    let a = digests(&d.join("a"));
    let b = digests(&d.join("b"));
    assert_eq!(a.len(), 3, "{a:?}");
    assert_eq!(a, b);
    for f in ["run.mcap", "summary.json"] {
        assert_eq!(
            std::fs::read(d.join("a").join(f)).unwrap(),
            std::fs::read(d.join("b").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn batch_files_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = format!(
        "records = [\"{}\", \"{}\"]\nconfig = \"noise.toml\"\nto_s = 2.0\nmcap = true\nmcap_decimate = 4\n[sweep]\n\"controller.correction\" = [\"none\", \"linear\"]\n\"controller.rate_hz\" = [1024, 2048]\n\"controller.seed\" = [1, 2]\n",
        record("elcentro.csv"),
        record("RSN6_IMPVALL_I-ELC180.AT2"),
    );
    std::fs::write(d.join("sweep.toml"), sweep).unwrap();
    // Seeded sensor noise in the base configuration: the seed is swept.
    std::fs::write(
        d.join("noise.toml"),
        "[sensors.load_cell]\nnoise_std = 30.0\n",
    )
    .unwrap();
    let mut seen = Vec::new();
    for threads in ["1", "2", "8"] {
        let out = format!("t{threads}");
        eft(
            &["batch", "sweep.toml", "--out", &out, "--threads", threads],
            d,
        );
        seen.push((threads, digests(&d.join(&out))));
    }
    let (_, one) = &seen[0];
    // 16 runs: results.csv, results.jsonl and one MCAP per run.
    assert_eq!(one.len(), 18, "{one:?}");
    for (threads, other) in &seen[1..] {
        assert_eq!(one, other, "1 thread vs {threads}");
    }
}
