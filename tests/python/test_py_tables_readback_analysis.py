"""RunResult as DataFrames, MCAP read-back, typed batch columns in the sweep's order, one
per-actuator shape, the vectorised controller, Jupyter reprs, and the linear analysis
against scipy and python-control (second methods, not eft's own earlier output)."""

import pathlib

import control
import numpy as np
import pandas as pd
import polars as pl
import pytest
import scipy.linalg

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
ACTUATOR = [
    "force_cmd",
    "command_volts",
    "correction_volts",
    "feedback_volts",
    "drive_volts",
    "spool",
    "flow",
    "pressure",
    "force",
]
MASS = ["x", "v", "a", "x_expected", "v_expected"]


def three_story(rate_hz=1024.0):
    """A 3-story shear building, stiffer below."""
    return eft.Config.from_toml(
        "[specimen]\nmasses_kg = [2000.0, 2000.0, 2000.0]\n"
        "story_stiffness_n_per_m = [6e6, 5e6, 4e6]\nstory_damping_n_s_per_m = [5e3, 4e3, 3e3]\n"
        f"[controller]\nrate_hz = {rate_hz}\n"
    )


@pytest.fixture(scope="module")
def rec():
    return eft.Record.read(ELCENTRO)


@pytest.fixture(scope="module")
def res(rec):
    cfg = eft.Config()
    cfg["controller.rate_hz"] = 1024.0
    return eft.run(rec, cfg)


def test_to_pandas_has_a_time_index_and_one_column_per_signal_and_actuator(res):
    df = res.to_pandas()
    assert df.index.name == "time" and np.array_equal(df.index.to_numpy(), res.time)
    want = ["ground_accel", "tripped"] + [f"{n}_0" for n in ACTUATOR] + [f"{n}_0" for n in MASS]
    assert list(df.columns) == want
    assert df["tripped"].dtype == bool
    assert all(df[c].dtype == np.float64 for c in want if c != "tripped")
    for n in ACTUATOR:
        assert np.array_equal(df[f"{n}_0"].to_numpy(), res.actuators[0][n]), n
    for n in MASS:
        assert np.array_equal(df[f"{n}_0"].to_numpy(), res.masses[0][n]), n
    # pandas' own reduction gives the summary's peak force.
    assert df["force_0"].abs().max() == pytest.approx(res.metrics["peak_force_n"], rel=1e-12)
    # A 3-mass run has a column per actuator and mass.
    r3 = eft.run(eft.Record.read(ELCENTRO).segment(0.0, 2.0), three_story())
    df3 = r3.to_pandas()
    for i in range(3):
        assert np.array_equal(df3[f"force_{i}"].to_numpy(), r3.actuators[i]["force"])
        assert np.array_equal(df3[f"x_{i}"].to_numpy(), r3.masses[i]["x"])


def test_to_polars_has_time_first_and_the_same_columns(res):
    df = res.to_polars()
    assert df.columns[0] == "time" and df.height == len(res.time)
    assert df.columns[1:] == list(res.columns())
    assert df["tripped"].dtype == pl.Boolean
    assert np.array_equal(df["force_0"].to_numpy(), res["force"])
    assert np.array_equal(df["time"].to_numpy(), res.time)


def test_feedback_volts_are_the_load_cell_force_times_cf_and_drive_is_the_analog_law(rec):
    cfg = eft.Config()
    cfg["controller.timing"] = "analog"
    cfg["controller.rate_hz"] = 1024.0
    r = eft.run(rec, cfg)
    a = r.actuators[0]
    cf = cfg["controller.cf_v_per_n"]
    # Ideal sensors (the default): the feedback is CF times the actuator force.
    np.testing.assert_allclose(a["feedback_volts"], cf * a["force"], rtol=1e-12, atol=1e-15)
    # Ve = Vc + Vvfc - Vf, the paper's analog controller.
    np.testing.assert_allclose(
        a["drive_volts"],
        a["command_volts"] + a["correction_volts"] - a["feedback_volts"],
        rtol=1e-12,
        atol=1e-12,
    )


def test_read_mcap_gives_back_every_signal_config_and_summary(res, rec, tmp_path):
    path = tmp_path / "one.mcap"
    # f64: the values bit for bit (the default f32 is checked below).
    res.to_mcap(path, precision="f64")
    (back,) = eft.read_mcap(path)
    assert back.variant == res.variant and back.config == res.config
    assert back.summary == res.summary and back.metrics == res.metrics
    # MCAP log times are integer nanoseconds: round(t * 1e9).
    np.testing.assert_allclose(back.time, res.time, rtol=0, atol=0.50001e-9)
    assert back.dt == res.dt
    assert np.array_equal(back.tripped, res.tripped)
    for i, a in enumerate(res.actuators):
        for n in ACTUATOR:
            assert np.array_equal(back.actuators[i][n], a[n]), n
    for i, m in enumerate(res.masses):
        for n in MASS:
            assert np.array_equal(back.masses[i][n], m[n]), n
    assert np.array_equal(back.record.accel, res.ground_accel)

    # Decimated, default f32: every 4th sample rounded to float32, and the values an
    # independent CDR decoder reads.
    path4 = tmp_path / "four.mcap"
    res.to_mcap(path4, decimate=4)
    (d,) = eft.read_mcap(path4)
    np.testing.assert_allclose(d.time, res.time[::4], rtol=0, atol=0.50001e-9)
    assert np.array_equal(d["force"], res["force"][::4].astype(np.float32))
    import struct

    from mcap.reader import make_reader

    with open(path4, "rb") as f:
        forces = []
        for schema, channel, message in make_reader(f).iter_messages(topics=["/runs"]):
            # One run of one mass: ground_accel, then the actuator's 9 fields (force last).
            assert schema.data.decode().split("\n")[:1] == ["eft/Period run"]
            assert "MSG: eft/Period\nfloat32 ground_accel\neft/Actuator[1] actuator\n" in schema.data.decode()
            forces.append(struct.unpack_from("<f", message.data, 4 + 4 * 9)[0])
    assert np.array_equal(np.array(forces), d["force"])


def test_read_mcap_reads_a_comparison_set_in_order_and_refuses_other_files(rec, tmp_path):
    cfg = eft.Config()
    cfg["controller.rate_hz"] = 1024.0
    runs = eft.compare(rec.segment(0.0, 3.0), cfg)
    path = tmp_path / "set.mcap"
    eft.write_mcap(path, runs, precision="f64")
    back = eft.read_mcap(path)
    assert [b.variant for b in back] == [r.variant for r in runs]
    for b, r in zip(back, runs):
        assert np.array_equal(b["force"], r["force"]) and b.config == r.config
    text = tmp_path / "not.mcap"
    text.write_text("time,accel\n0,0\n")
    with pytest.raises(eft.ConfigError, match="not.mcap"):
        eft.read_mcap(text)
    with pytest.raises(eft.EftFileNotFoundError, match="missing.mcap"):
        eft.read_mcap(tmp_path / "missing.mcap")


def test_batch_columns_are_typed_and_in_the_order_the_sweep_was_given(rec):
    seg = rec.segment(0.0, 4.0)
    cfg = eft.Config()
    sweep = {"valve.preset": ["90gpm", "30gpm"], "controller.rate_hz": [1024.0, 2048.0]}
    out = eft.batch(seg, sweep, cfg)
    assert list(out)[:4] == ["id", "record", "valve.preset", "controller.rate_hz"]
    assert out["interlock"].dtype.kind == "U" and out["error"].dtype.kind == "U"
    assert out["record"].dtype.kind == "U" and out["valve.preset"].dtype.kind == "U"
    assert all(e == "" for e in out["error"])
    assert not any(col.dtype == object for col in out.values())
    assert pd.DataFrame(out).shape == (4, len(out))
    # The last key varies fastest; each row equals its run done alone.
    combos = [(v, r) for v in sweep["valve.preset"] for r in sweep["controller.rate_hz"]]
    for k, (valve, rate) in enumerate(combos):
        assert out["valve.preset"][k] == valve and out["controller.rate_hz"][k] == rate
        one = cfg.copy()
        one["valve.preset"] = valve
        one["controller.rate_hz"] = rate
        alone = eft.run(seg, one).metrics
        assert out["force_normalised_error_pct"][k] == alone["force_normalised_error_pct"]
    # A trip is named in the str column.
    hard = eft.batch(rec, {"record.scale": [1.0, 6.0]}, cfg)
    assert hard["interlock"][0] == "" and hard["interlock"][1] != ""


def test_per_actuator_values_have_one_shape_for_every_mass_count():
    sdof = eft.Stepper(eft.Config())
    r = sdof.step(0.1)
    assert isinstance(r.force, tuple) and len(r.force) == 1 and isinstance(r.force[0], float)
    assert sdof.step_many(np.zeros(5))["force"].shape == (5, 1)
    three = eft.Stepper(three_story())
    r3 = three.step(0.1)
    assert isinstance(r3.x, tuple) and len(r3.x) == 3
    assert three.step_many(np.zeros(5))["x"].shape == (5, 3)


def test_controller_update_many_equals_update_sample_by_sample():
    cfg = eft.Config()
    cfg["controller.timing"] = "analog"
    many, one = eft.Controller(cfg), eft.Controller(cfg)
    rng = np.random.default_rng(7)
    n = 200
    fc = 1e5 * np.sin(np.linspace(0, 20, n))
    f = fc + 1e3 * rng.standard_normal(n)
    v = 0.1 * np.cos(np.linspace(0, 20, n))
    x = rng.standard_normal(n)
    # Arrays and a float broadcast over the samples: identical to update, sample by sample.
    got = many.update_many(fc, f, v, force_cmd_rate=1e4, displacement=x)
    for k in range(n):
        o = one.update(fc[k], f[k], v[k], force_cmd_rate=1e4, displacement=x[k])
        for name in ("command_volts", "correction_volts", "feedback_volts", "drive_volts"):
            assert got[name][k] == getattr(o, name), (k, name)
    a = eft.Controller(cfg)
    # The analog force loop: Ve = Vc + Vvfc - CF F.
    cf = a.params["cf"]
    np.testing.assert_allclose(
        got["drive_volts"], got["command_volts"] + got["correction_volts"] - cf * f, rtol=1e-12
    )
    bad = f.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"sample 3: force = NaN|sample 3: force = nan"):
        a.update_many(fc, bad, v)
    with pytest.raises(ValueError, match="velocity has 5 samples but force_cmd has 200"):
        a.update_many(fc, f, v[:5])


def test_results_and_tables_render_as_html_in_jupyter(res, rec):
    html = res._repr_html_()
    assert "<table>" in html and f"{res.metrics['force_normalised_error_pct']:.4f}" in html
    runs = eft.compare(rec.segment(0.0, 3.0))
    t = eft.table(rec, runs)
    assert isinstance(t, str) and "no-correction" in t
    h = t._repr_html_()
    assert h.count("<tr>") == 1 + len(runs)
    for r in runs:
        assert f"<td>{r.variant}</td>" in h


def _analog_linear():
    cfg = eft.Config()
    cfg["controller.timing"] = "analog"
    cfg["valve.flow"] = "linear"
    return cfg


def test_analyze_poles_are_the_eigenvalues_scipy_finds(rec):
    cfg = _analog_linear()
    a = eft.analyze(cfg, points=50)
    m = eft.linear_model(cfg)
    assert a["stable"] and a["timing"] == "analog" and m["a"].shape == (3, 3)
    ev = scipy.linalg.eigvals(m["a"])
    upper = sorted((z for z in ev if z.imag >= 0), key=abs)
    got = [p["s"] for p in a["poles"]]
    np.testing.assert_allclose(got, upper, rtol=1e-9)
    kinds = [p["kind"] for p in a["poles"]]
    assert "structure mode 1" in kinds and "force loop" in kinds
    # The structure pole sits near the specimen's natural frequency.
    fn = m["natural_frequencies"][0] / (2 * np.pi)
    s1 = next(p for p in a["poles"] if p["kind"] == "structure mode 1")
    assert abs(s1["freq_hz"] - fn) < 0.2 * fn
    # The default (digital) loop has sampled poles inside the unit circle.
    d = eft.analyze(points=10)
    assert d["stable"] and all(p["z"] is not None and abs(p["z"]) < 1 for p in d["poles"])


def test_state_space_frequency_response_is_the_analysis_bode_data():
    cfg = _analog_linear()
    ss = eft.state_space(cfg)
    assert isinstance(ss, control.StateSpace) and ss.nstates == 3
    a = eft.analyze(cfg, fmin=0.5, fmax=50.0, points=40)
    np.testing.assert_allclose(np.sort_complex(ss.poles()), np.sort_complex(
        np.concatenate([[p["s"], np.conj(p["s"])] if p["s"].imag > 0 else [p["s"]] for p in a["poles"]])
    ), rtol=1e-9)
    curve = next(
        c for c in a["bode"]["curves"]
        if c["label"] == "configured" and c["quantity"] == "force" and c["actuator"] == 0
    )
    w = 2 * np.pi * a["bode"]["freq_hz"]
    resp = ss(1j * w)  # outputs x inputs x frequencies
    names_in, names_out = ss.input_labels, ss.output_labels
    fi = names_in.index("force_0")
    h = np.zeros(len(w), dtype=complex)
    # The command's fields for f_cmd = e^{jwt}: force 1, rate jw; the measured velocity
    # source reads no expected velocity or acceleration (their columns are zero).
    assert np.all(eft.linear_model(cfg)["b_cmd"]["velocity"] == 0)
    assert np.all(eft.linear_model(cfg)["b_cmd"]["acceleration"] == 0)
    h = resp[names_out.index("F_0"), fi, :] + 1j * w * resp[
        names_out.index("F_0"), names_in.index("force_rate_0"), :
    ]
    np.testing.assert_allclose(h, curve["response"], rtol=1e-7)
    # Near the paper's result: without correction F/f_cmd has a notch at fn, with it ~1.
    assert abs(curve["response"][0]) == pytest.approx(1.0, abs=0.05)
    with pytest.raises(ValueError, match="controller.timing = 'digital'"):
        eft.state_space(eft.Config())
