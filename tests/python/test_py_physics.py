"""Independent checks of the numbers the Python package hands over: the ideal response
against scipy's lsim, the linear closed-loop transfer function against numpy-evaluated
docs/model.md, and an MCAP written from Python read back with the `mcap` reader."""

import math
import pathlib
import struct

import numpy as np
import pytest
from mcap.reader import make_reader

import eft
import scipy.signal as signal

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
M, K, C = 7940.0, 11.8e6, 12.2e3  # the paper's SDOF (Table 1)
GPM = 3.785411784e-3 / 60.0  # m^3/s per gallon per minute


def test_expected_response_matches_lsim_on_the_resampled_record():
    rec = eft.Record.read(ELCENTRO).resample(1.0 / 4096.0)
    res = eft.run(rec, eft.Config())
    t = res.time
    # The record is linear between its samples; lsim's default (linear) interpolation of
    # the input on the controller grid integrates that exactly, by a different method.
    ag = np.interp(t, rec.time, rec.accel)
    sys = signal.lti([1.0], [1.0, C / M, K / M])
    _, x, _ = signal.lsim(sys, -ag, t)
    x_exp = res["x_expected"]
    peak = np.max(np.abs(x))
    assert abs(peak - 6.86076e-3) / 6.86076e-3 < 5e-4  # records/README.md
    assert np.max(np.abs(x_exp - x)) < 1e-6 * peak
    assert t[np.argmax(np.abs(x_exp))] == pytest.approx(5.6957, abs=3e-3)


def loop_pole(cfg):
    """a = (A / C12) Kv Kc CF from the configuration's numbers (docs/model.md)."""
    v = cfg["valve"]
    a_area, c12 = cfg["actuator.area_m2"], cfg["actuator.compressibility_m5_per_n"]
    ps = cfg["actuator.supply_pressure_pa"]
    kv = v["rated_flow_gpm"] * GPM * math.sqrt(ps / v["rating_drop_pa"])
    kd_r = v["kd_per_a"] / v["r_ohm"]
    if v["stages"] == "two":
        kc = kd_r * v["gain1"]
    else:
        kc = v["gain1"] * v["gain2"] * kd_r / (1.0 + v["gain2"] * kd_r / v["ksp_per_v"])
    return a_area / c12 * kv * kc * cfg["controller.cf_v_per_n"], a_area**2 / c12


def measured_ratio(cfg, f_hz, amplitude=10e3):
    """F / f_cmd from a steady-state sine: least squares over whole cycles at the end."""
    rate = cfg["controller.rate_hz"]
    cycles = max(12, math.ceil(3.0 * f_hz))
    duration = cycles / f_hz + 3.0
    t = np.arange(int(duration * rate) + 1) / rate
    ag = -amplitude / M * np.sin(2 * np.pi * f_hz * t)
    res = eft.run(eft.Record.from_array(ag, 1.0 / rate), cfg)
    assert not res.tripped.any()
    keep = res.time >= res.time[-1] - math.floor(2.0 * f_hz) / f_hz
    tt = res.time[keep]
    basis = np.column_stack([np.sin(2 * np.pi * f_hz * tt), np.cos(2 * np.pi * f_hz * tt)])
    (f_s, f_c), *_ = np.linalg.lstsq(basis, res["force"][keep], rcond=None)
    (c_s, c_c), *_ = np.linalg.lstsq(basis, res["force_cmd"][keep], rcond=None)
    return complex(f_s, f_c) / complex(c_s, c_c)


@pytest.mark.parametrize("valve", ["30gpm", "90gpm"])
def test_closed_loop_transfer_function_matches_physics(valve):
    cfg = eft.Config()
    cfg["valve.preset"] = valve
    cfg["controller.timing"] = "analog"
    cfg["controller.correction"] = "none"
    a, kh = loop_pole(cfg)
    assert a == pytest.approx({"30gpm": 377.0, "90gpm": 158.5}[valve], rel=2e-3)  # README
    for f_hz in [0.5, 2.0, 5.0, 6.136, 8.0, 15.0, 30.0]:
        s = 2j * np.pi * f_hz
        z = M * s**2 + C * s + K
        want = a * z / ((s + a) * z + kh * s)
        got = measured_ratio(cfg, f_hz)
        assert abs(got - want) <= 0.01 * abs(want) + 1e-4, (f_hz, got, want)


def test_linear_correction_leaves_the_force_loop_lag():
    cfg = eft.Config()
    cfg["controller.timing"] = "analog"
    cfg["controller.correction"] = "linear"
    a, _ = loop_pole(cfg)
    for f_hz in [2.0, 6.136, 20.0]:
        want = a / (2j * np.pi * f_hz + a)
        got = measured_ratio(cfg, f_hz, amplitude=1e3)  # stays inside the velocity limit at fn
        assert abs(got - want) <= 0.01 * abs(want), (f_hz, got, want)


def test_mcap_from_python_reads_back_with_the_mcap_reader(tmp_path):
    rec = eft.Record.read(ELCENTRO, to_s=3.0)
    res = eft.run(rec, eft.Config(), variant="py")
    stats = res.to_mcap(tmp_path / "py.mcap", decimate=4)
    n = len(res.time[::4])
    assert stats["messages"] == {"/runs": n}
    force, x_exp, meta = [], [], {}
    with open(tmp_path / "py.mcap", "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            assert message.data[:4] == b"\x00\x01\x00\x00" and channel.topic == "/runs"
            # One run of one mass, f32: ground_accel, the 9 actuator fields, the 5 mass fields.
            assert schema.data.decode().startswith("eft/Period py\n")
            assert "\nMSG: eft/Period\nfloat32 ground_accel\n" in schema.data.decode()
            values = struct.unpack("<15f", message.data[4:])
            force.append(values[1 + 8])
            x_exp.append(values[1 + 9 + 3])
        for m in reader.iter_metadata():
            meta.setdefault(m.name, []).append(m.metadata)
    # Bit for bit, the run's values rounded to float32.
    assert force == res["force"][::4].astype(np.float32).astype(np.float64).tolist()
    assert x_exp == res["x_expected"][::4].astype(np.float32).astype(np.float64).tolist()
    assert eft.Config.from_toml(meta["eft.config"][0]["toml"]) == res.config
    assert meta["eft.record"][0]["npts"] == str(rec.npts)
    with pytest.raises(eft.OutputExistsError):
        res.to_mcap(tmp_path / "py.mcap")
    results = eft.compare(rec)
    stats = eft.write_mcap(tmp_path / "all.mcap", results, decimate=8)
    assert stats["messages"] == {"/runs": len(results[0].time[::8])}


def test_tracking_metrics_stop_at_the_trip_and_post_trip_peaks_are_apart():
    """A three-story building trips (90 gpm, El Centro x 3): the summary's NRMS and peaks
    are numpy's over the samples before the first tripped one, the post-trip peaks numpy's
    over the rest, and the relief valves (1.1 ps) hold the force near 1.1 A ps."""
    cfg = eft.Config()
    cfg.update(
        {
            "specimen.preset": "custom",
            "specimen.masses_kg": [M, M, M],
            "specimen.story_stiffness_n_per_m": [K, K, K],
            "specimen.story_damping_n_s_per_m": [C, C, C],
        }
    )
    cfg["controller.correction"] = "linear"
    res = eft.run(eft.Record.read(ELCENTRO).scale(3.0), cfg)
    cut = int(np.argmax(res.tripped))
    assert res.tripped[cut] and not res.tripped[:cut].any()
    s = res.summary
    assert s["interlock"]["time_s"] == res.time[cut]
    capacity = cfg["actuator.area_m2"] * cfg["actuator.supply_pressure_pa"]
    for i, a in enumerate(res.actuators):
        f, fc = a["force"], a["force_cmd"]
        e = f[:cut] - fc[:cut]
        nrms = 100.0 * np.std(e) / np.std(fc[:cut])
        got = s["actuators"][i]
        assert got["force"]["normalised_error_pct"] == pytest.approx(nrms, rel=1e-9)
        assert got["peak_force_n"] == np.max(np.abs(f[:cut]))
        post = got["post_trip"]
        assert post["peak_force_n"] == np.max(np.abs(f[cut:]))
        assert post["peak_pressure_pa"] == np.max(np.abs(a["pressure"][cut:]))
        assert post["peak_force_n"] < 1.1 * 1.1 * capacity
