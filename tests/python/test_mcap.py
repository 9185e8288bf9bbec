"""The MCAP files the `eft` binary writes, read with the `mcap` Python package and decoded
with mcap-ros2-support (the same ros2msg/CDR rules Foxglove applies)."""

import json
import math
import os
import pathlib
import subprocess
import sys
import tomllib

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
    expect = [f"/{v}/{k}0={steps}" for v in ("no-correction", "linear", "best") for k in ("actuator", "mass")]
    r = subprocess.run(
        [sys.executable, str(CHECK), str(path), "--expect", f"/ground_motion={steps}", *sum((["--expect", e] for e in expect), [])],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    counts = json.loads(r.stdout)
    assert len(counts) == 7 and all(c == steps for c in counts.values())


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
        if channel.topic == "/best/actuator0":
            # log_time is the simulation time in ns, sample k at k / rate, rounded half
            # away from zero (Python's round() would round half to even).
            assert message.log_time == math.floor(message.sequence / RATE * 1e9 + 0.5)
            peak_force = max(peak_force, abs(msg.force))
            seen += 1
        elif channel.topic == "/best/mass0":
            peak_x_expected = max(peak_x_expected, abs(msg.x_expected))
    assert seen == best["steps"]
    # float64 through CDR is exact: the same peak as the summary, to the bit.
    assert peak_force == best["actuators"][0]["peak_force_n"]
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
    assert counts == {"/ground_motion": math.ceil(n / 10), "/run/actuator0": math.ceil(n / 10), "/run/mass0": math.ceil(n / 10)}


def test_batch_writes_one_readable_mcap_per_run(tmp_path):
    (tmp_path / "sweep.toml").write_text(
        f'records = ["{ELCENTRO}"]\nto_s = 2.0\nmcap = true\n[sweep]\n"controller.correction" = ["none", "linear"]\n'
    )
    r = eft("batch", "sweep.toml", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = sorted((tmp_path / "out" / "runs").glob("*.mcap"))
    assert [f.name for f in files] == ["run0.mcap", "run1.mcap"]
    for f in files:
        topics = {channel.topic for _, channel, _, _ in decoded(f)}
        assert topics == {"/ground_motion", f"/{f.stem}/actuator0", f"/{f.stem}/mass0"}
