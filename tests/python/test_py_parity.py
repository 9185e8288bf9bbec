"""The Python package gives the numbers of the `eft` binary bit for bit: the same config,
the same record, the same Rust code (the CLI at $EFT_BIN, its JSON parsed exactly: the
workspace's serde_json writes floats that round-trip)."""

import json
import os
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
EFT = os.environ.get("EFT_BIN", str(ROOT / "target" / "release" / "eft"))
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
AT2 = str(ROOT / "records" / "RSN6_IMPVALL_I-ELC180.AT2")

CONFIG = """
[valve]
preset = "90gpm"
flow = "nonlinear"

[controller]
timing = "mixed"
rate_hz = 2048.0
correction = "nonlinear"
prediction = true
feedforward = true
"""


def cli(*args, cwd):
    r = subprocess.run([EFT, *args], cwd=cwd, capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    return r


def cli_summary(tmp_path, *args):
    cli("run", *args, "--summary", "s.json", "--no-mcap", cwd=tmp_path)
    return json.loads((tmp_path / "s.json").read_text())


def test_single_run_summary_equals_the_cli_bit_for_bit(tmp_path):
    (tmp_path / "c.toml").write_text(CONFIG)
    want = cli_summary(tmp_path, "--record", ELCENTRO, "--to", "12", "--config", "c.toml", "--single")
    rec = eft.Record.read(ELCENTRO, to_s=12.0)
    res = eft.run(rec, eft.Config.load(tmp_path / "c.toml"))
    assert res.summary["interlock"] is None
    assert res.summary == want["runs"][0]  # every number exactly equal
    assert eft.summary(rec, [res]) == want
    m = res.metrics
    a = want["runs"][0]["actuators"][0]
    assert m["force_normalised_error_pct"] == a["force"]["normalised_error_pct"]
    assert m["displacement_delay_ms"] == a["displacement"]["delay_ms"]
    assert m["fourier_ratio_near_fn"] == a["fourier_ratio_near_fn"]
    assert m["peak_spool"] == a["peak_spool"]


def test_comparison_set_equals_the_cli_and_its_table(tmp_path):
    want = cli_summary(tmp_path, "--record", AT2, "--to", "8", "--valve", "90gpm")
    rec = eft.Record.read(AT2, to_s=8.0)
    results = eft.compare(rec, eft.Config())
    assert [r.variant for r in results] == ["no-correction", "linear", "best"]
    assert eft.summary(rec, results) == want
    printed = cli("run", "--record", AT2, "--to", "8", "--no-mcap", cwd=tmp_path).stdout
    assert printed.startswith(eft.table(rec, results))
    names = [n for n, _ in eft.comparison_set(eft.Config())]
    assert names == ["no-correction", "linear", "best"]


def test_record_processing_matches_the_cli_flags(tmp_path):
    want = cli_summary(
        tmp_path, "--record", ELCENTRO, "--from", "1", "--to", "6", "--pga", "0.5", "--resample", "0.005", "--single"
    )
    rec = eft.Record.read(ELCENTRO, from_s=1.0, to_s=6.0, pga_g=0.5, resample_dt=0.005)
    chained = eft.Record.read(ELCENTRO).segment(1.0, 6.0).scale_to_pga(0.5).resample(0.005)
    assert rec == chained
    assert eft.run(rec).summary == want["runs"][0]
    assert eft.summary(rec, [eft.run(rec)])["record"] == want["record"]


def test_a_record_from_numpy_runs_like_the_same_file(tmp_path):
    rec = eft.Record.read(ELCENTRO, to_s=5.0)
    again = eft.Record.from_array(rec.accel / 9.80665, rec.dt, units="g", name="x")
    np.testing.assert_array_equal(again.accel, rec.accel)
    assert eft.run(again).summary == eft.run(rec).summary


def test_config_toml_round_trips_with_the_cli(tmp_path):
    (tmp_path / "c.toml").write_text(CONFIG)
    cfg = eft.Config.from_toml(CONFIG)
    assert cfg.to_toml() == cli("config", "--check", "c.toml", cwd=tmp_path).stdout
    assert eft.Config.from_toml(cfg.to_toml()) == cfg
    (tmp_path / "py.toml").write_text(cfg.to_toml())
    assert cli("config", "--check", "py.toml", cwd=tmp_path).stdout == cfg.to_toml()
    assert eft.default_config_toml() == cli("config", "--dump", cwd=tmp_path).stdout
    assert eft.Config.from_toml(eft.default_config_toml()) == eft.Config()


def test_envelope_equals_the_cli(tmp_path):
    cli("envelope", "--record", ELCENTRO, "--summary", "e.json", cwd=tmp_path)
    want = json.loads((tmp_path / "e.json").read_text())
    got = eft.envelope(eft.Record.read(ELCENTRO))
    assert got == want
    assert [v["adequate"] for v in got["valves"]] == [False, False, True]
    one = eft.envelope(eft.Record.read(ELCENTRO), valves=["30gpm"], alpha=1.0)
    assert [v["name"] for v in one["valves"]] == ["30gpm"]


def test_batch_rows_equal_single_runs_bit_for_bit():
    rec = eft.Record.read(ELCENTRO, to_s=6.0)
    sweep = {"valve.preset": ["30gpm", "90gpm"], "controller.rate_hz": [1024, 4096], "record.scale": [1.0, 2.0]}
    cols = eft.batch(rec, sweep, threads=2)
    assert list(cols["id"]) == list(range(8))
    assert cols["controller.rate_hz"].dtype == np.int64 and cols["record.scale"].dtype == np.float64
    assert all(e == "" for e in cols["error"])
    assert eft.batch([rec], sweep, threads=1)["force_normalised_error_pct"].tolist() == cols["force_normalised_error_pct"].tolist()
    for i in range(8):
        cfg = eft.Config()
        cfg["valve.preset"] = str(cols["valve.preset"][i])
        cfg["controller.rate_hz"] = int(cols["controller.rate_hz"][i])
        single = eft.run(rec.scale(float(cols["record.scale"][i])), cfg).metrics
        for name in ("force_delay_ms", "force_normalised_error_pct", "displacement_peak_error_pct", "fourier_ratio_near_fn", "peak_flow_m3_per_s"):
            assert cols[name][i] == single[name], (i, name)


def test_run_releases_the_gil_and_measures_the_cli_time(tmp_path):
    rec = eft.Record.read(ELCENTRO)
    cfg = eft.Config()
    done = []
    worker = threading.Thread(target=lambda: done.append(eft.run(rec, cfg)))
    count = 0
    t0 = time.perf_counter()
    worker.start()
    while worker.is_alive():
        count += 1
    py_time = time.perf_counter() - t0
    worker.join()
    assert done and done[0].summary["steps"] == 127714
    # With the GIL held by Rust this loop could not run at all while the run lasted.
    assert count > 1000, count
    t0 = time.perf_counter()
    cli("run", "--record", ELCENTRO, "--single", "--no-mcap", cwd=tmp_path)
    cli_time = time.perf_counter() - t0
    print(f"\nEl Centro at 4096 Hz: Python run {py_time:.3f} s (GIL released, {count} loop turns), CLI {cli_time:.3f} s")
