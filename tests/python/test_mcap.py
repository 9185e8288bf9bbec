"""The MCAP files the `eft` binary and the eft package write, read with the `mcap` Python
package and decoded with mcap-ros2-support (the same ros2msg/CDR rules Foxglove applies):
one `/runs` topic of `eft/msg/Runs` messages per time grid, an `eft/Period` field per
variant (float32 by default, nested `actuator[i]` and `mass[i]` arrays), lz4 chunks."""

import json
import math
import os
import pathlib
import subprocess
import sys
import tomllib

import eft as eftpkg
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = pathlib.Path(__file__).resolve().parents[2]
EFT = os.environ.get("EFT_BIN", str(ROOT / "target" / "release" / "eft"))
CHECK = pathlib.Path(__file__).with_name("check_mcap.py")
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
RATE = 4096.0


def eft(*args, cwd):
    return subprocess.run([EFT, *args], cwd=cwd, capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    r = eft("run", "--record", ELCENTRO, "--summary", "s.json", "--out", "run.mcap", cwd=d)
    assert r.returncode == 0, r.stderr
    summary = json.loads((d / "s.json").read_text())
    return d / "run.mcap", summary


def test_the_checker_accepts_the_default_run(default_run):
    path, summary = default_run
    steps = summary["runs"][0]["steps"]
    expect = [f"/runs={steps}"]
    r = subprocess.run(
        [sys.executable, str(CHECK), str(path), *sum((["--expect", e] for e in expect), [])],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    counts = json.loads(r.stdout)
    assert counts == {"/runs": steps}


def decoded(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages():
            yield schema, channel, message, msg


def test_ros2_decoding_gives_the_summary_numbers(default_run):
    path, summary = default_run
    best = summary["runs"][2]
    assert best["variant"] == "best"
    peak_force = 0.0
    peak_x_expected = 0.0
    seen = 0
    for schema, channel, message, msg in decoded(path):
        assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        assert channel.topic == "/runs" and schema.name == "eft/msg/Runs"
        assert json.loads(channel.metadata["variants"]) == ["no-correction", "linear", "best"]
        # log_time is the simulation time in ns, sample k at k / rate, rounded half away
        # from zero (Python's round() would round half to even).
        assert message.log_time == math.floor(message.sequence / RATE * 1e9 + 0.5)
        # The three runs share the record: one ground acceleration in every field.
        assert msg.no_correction.ground_accel == msg.linear.ground_accel == msg.best.ground_accel
        best_msg = msg.best
        assert len(best_msg.actuator) == 1 and len(best_msg.mass) == 1
        peak_force = max(peak_force, abs(best_msg.actuator[0].force))
        peak_x_expected = max(peak_x_expected, abs(best_msg.mass[0].x_expected))
        seen += 1
    assert seen == best["steps"]
    # float32 rounding is monotonic, so the peak of the stored values is the summary's
    # peak rounded to float32, to the bit.
    assert peak_force == float(np.float32(best["actuators"][0]["peak_force_n"]))
    # The exact base-excited peak of records/README.md: 6.86076 mm.
    assert abs(peak_x_expected * 1e3 - 6.86076) / 6.86076 < 5e-4


def test_metadata_carries_config_provenance_and_summary(default_run):
    path, summary = default_run
    with open(path, "rb") as f:
        reader = make_reader(f)
        meta = list(reader.iter_metadata())
    names = [m.name for m in meta]
    assert "eft.record" in names and names.count("eft.config") == 3 and names.count("eft.summary") == 3
    record = next(m.metadata for m in meta if m.name == "eft.record")
    assert record["npts"] == "1560" and float(record["dt_s"]) == 0.02
    configs = [tomllib.loads(m.metadata["toml"]) for m in meta if m.name == "eft.config"]
    assert {c["controller"]["correction"] for c in configs} == {"none", "linear"}
    assert all(c["controller"]["rate_hz"] == RATE for c in configs)
    summaries = [json.loads(m.metadata["json"]) for m in meta if m.name == "eft.summary"]
    assert [s["variant"] for s in summaries] == [r["variant"] for r in summary["runs"]]


def test_decimate_keeps_every_kth_sample(tmp_path):
    r = eft("run", "--record", ELCENTRO, "--to", "5", "--single", "--decimate", "10", "--out", "d.mcap", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    n = int(5 * RATE) + 1
    counts = {}
    for _, channel, message, _ in decoded(tmp_path / "d.mcap"):
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        assert message.sequence % 10 == 0
    assert counts == {"/runs": math.ceil(n / 10)}


def test_batch_writes_one_readable_mcap_per_run(tmp_path):
    (tmp_path / "sweep.toml").write_text(
        f'records = ["{ELCENTRO}"]\nto_s = 2.0\nmcap = true\n[sweep]\n"controller.correction" = ["none", "linear"]\n'
    )
    r = eft("batch", "sweep.toml", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = sorted((tmp_path / "out" / "runs").glob("*.mcap"))
    assert [f.name for f in files] == ["run0.mcap", "run1.mcap"]
    for f in files:
        channels = {channel.topic: channel for _, channel, _, _ in decoded(f)}
        assert list(channels) == ["/runs"]
        assert json.loads(channels["/runs"].metadata["variants"]) == [f.stem]


ACTUATOR = ["force_cmd", "command_volts", "correction_volts", "feedback_volts", "drive_volts", "spool", "flow", "pressure", "force"]
MASS = ["x", "v", "a", "x_expected", "v_expected"]


def test_zstd_is_refused_before_the_run_by_a_build_without_it(tmp_path):
    """The release binary and wheel are built without the `zstd` cargo feature: asking
    for zstd is an error naming the feature, from the CLI before the simulation (no table
    printed, no file left) and from Python before anything is written."""
    r = eft("run", "--record", str(ELCENTRO), "--mcap-compression", "zstd", cwd=tmp_path)
    assert r.returncode != 0
    assert "zstd" in r.stderr and "cargo feature" in r.stderr, r.stderr
    assert "F/f_cmd" not in r.stdout, "the run was simulated before the refusal"
    assert list(tmp_path.iterdir()) == []
    res = eftpkg.run(eftpkg.Record.read(ELCENTRO, to_s=0.5), eftpkg.Config())
    with pytest.raises(ValueError, match="zstd.*cargo feature"):
        res.to_mcap(tmp_path / "z.mcap", compression="zstd")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("precision,compression", [("f32", "lz4"), ("f64", "lz4"), ("f32", "none")])
def test_every_signal_of_eft_run_decodes_with_mcap_ros2(tmp_path, precision, compression):
    """A two-story run from the Python package: every field of every message, decoded by
    mcap_ros2, equals the run's value rounded to the file's precision (numpy's float32
    cast for f32, the value itself for f64)."""
    cfg = eftpkg.Config()
    cfg.update(
        {
            "specimen.preset": "custom",
            "specimen.masses_kg": [7940.0, 7940.0],
            "specimen.story_stiffness_n_per_m": [11.8e6, 11.8e6],
            "specimen.story_damping_n_s_per_m": [12.2e3, 12.2e3],
            "controller.rate_hz": 1024.0,
        }
    )
    res = eftpkg.run(eftpkg.Record.read(ELCENTRO, to_s=2.0), cfg, variant="two")
    path = tmp_path / "two.mcap"
    stats = res.to_mcap(path, precision=precision, compression=compression)
    n = len(res.time)
    assert stats["messages"] == {"/runs": n}
    cast = (lambda a: np.asarray(a, dtype=np.float32).astype(np.float64)) if precision == "f32" else np.asarray
    got = {"ground_accel": []}
    k = 0
    for schema, channel, message, runs in decoded(path):
        assert channel.topic == "/runs" and message.sequence == k
        msg = runs.two
        assert len(msg.actuator) == 2 and len(msg.mass) == 2
        got["ground_accel"].append(msg.ground_accel)
        for i in range(2):
            for f in ACTUATOR:
                got.setdefault(("a", i, f), []).append(getattr(msg.actuator[i], f))
            for f in MASS:
                got.setdefault(("m", i, f), []).append(getattr(msg.mass[i], f))
        k += 1
    assert k == n
    assert np.array_equal(np.array(got["ground_accel"]), cast(res.ground_accel))
    for i in range(2):
        for f in ACTUATOR:
            assert np.array_equal(np.array(got[("a", i, f)]), cast(res.actuators[i][f])), (i, f)
        for f in MASS:
            assert np.array_equal(np.array(got[("m", i, f)]), cast(res.masses[i][f])), (i, f)
    with open(path, "rb") as f:
        reader = make_reader(f)
        output = next(m.metadata for m in reader.iter_metadata() if m.name == "eft.output")
        chunks = {c.compression for c in reader.get_summary().chunk_indexes}
    assert output["precision"] == precision and output["compression"] == compression
    assert chunks == {"" if compression == "none" else compression}
