"""The Python API itself: records, configs, the stepping object and the controller alone,
docstrings and exception classes (each raised by a real bad input)."""

import inspect
import pathlib

import numpy as np
import pytest

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
AT2 = str(ROOT / "records" / "RSN6_IMPVALL_I-ELC180.AT2")


def test_every_public_name_has_a_docstring():
    for name in eft.__all__:
        obj = getattr(eft, name)
        if inspect.isclass(obj) or callable(obj):
            assert obj.__doc__ and obj.__doc__.strip(), name
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if not attr.startswith("_"):
                    assert member.__doc__ and member.__doc__.strip(), f"{name}.{attr}"


def test_records_read_every_format_with_provenance(tmp_path):
    at2 = eft.Record.read(AT2)
    p = at2.provenance
    assert p["format"] == "PEER NGA AT2" and p["npts"] == at2.npts == len(at2)
    assert at2.accel.dtype == np.float64 and not at2.accel.flags.writeable
    np.savetxt(tmp_path / "a.txt", at2.accel[:100])
    single = eft.Record.read(tmp_path / "a.txt", dt=at2.dt, units="m/s2")
    np.testing.assert_allclose(single.accel, at2.accel[:100], rtol=1e-15)
    seg = eft.Record.read(ELCENTRO).segment(1.0, 3.0)
    assert seg.duration == pytest.approx(2.0) and seg.provenance["processing"]
    assert eft.Record.read(ELCENTRO).scale_to_pga(0.5).provenance["pga"] == pytest.approx(0.5 * 9.80665)
    r = eft.Record.from_array([0.0, 1.0, 0.0], 0.5).resample(0.25)
    np.testing.assert_allclose(r.accel, [0.0, 0.5, 1.0, 0.5, 0.0])
    np.testing.assert_allclose(r.time, [0.0, 0.25, 0.5, 0.75, 1.0])


def test_config_presets_and_editing():
    names = {(s, n) for s, n, _ in eft.presets()}
    assert {("valve", "15gpm"), ("valve", "30gpm"), ("valve", "90gpm"), ("specimen", "paper")} <= names
    cfg = eft.Config()
    cfg["controller.rate_hz"] = 2048
    cfg["valve.flow"] = "nonlinear"
    cfg["valve.preset"] = "30gpm"  # replaces the section, keeps the flow law
    assert cfg["controller.rate_hz"] == 2048.0
    assert cfg["valve"]["rated_flow_gpm"] == 30.0 and cfg["valve.flow"] == "nonlinear"
    cfg["sensors.load_cell.noise_std"] = 10.0
    assert cfg.to_dict()["sensors"]["load_cell"]["noise_std"] == 10.0
    assert eft.Config.from_dict(cfg.to_dict()) == cfg == cfg.copy()
    assert "controller.rate_hz" in cfg.keys() and "sensors.lvdt.bits" in cfg.keys()
    cfg.validate()
    assert set(eft.config_docs()) >= {"controller.rate_hz", "valve.flow"}


def test_stepper_reproduces_run_in_digital_timing():
    rate = 4096.0
    rec = eft.Record.read(ELCENTRO, to_s=4.0).resample(1.0 / rate)
    cfg = eft.Config()
    cfg["controller.feedforward"] = True
    cfg["controller.prediction"] = True
    res = eft.run(rec, cfg)
    n = len(res.time)
    st = eft.Stepper(cfg)
    assert st.period == 1.0 / rate
    first = st.step(rec.accel[0], rec.accel[1])
    out = {"force": np.empty(n - 1), "x": np.empty(n - 1), "tripped": np.zeros(n - 1, dtype=bool)}
    got = st.step_many(rec.accel[1:n], out=out)
    assert got is out and st.steps == n
    assert first.force == (res["force"][0],) and first.time == 0.0
    np.testing.assert_allclose(out["force"], res["force"][1:], rtol=1e-9, atol=1e-9 * np.max(np.abs(res["force"])))
    np.testing.assert_allclose(out["x"], res["x"][1:], rtol=1e-9, atol=1e-9 * np.max(np.abs(res["x"])))
    assert not out["tripped"].any() and st.trip is None
    every = eft.Stepper(cfg).step_many(rec.accel[:10])
    assert set(every) == set(eft.STEP_FIELDS)


def test_controller_alone_is_the_configured_law():
    cfg = eft.Config()
    ctrl = eft.Controller(cfg)
    p = ctrl.params
    assert p["correction"] == "linear" and ctrl.loop_pole == pytest.approx(158.5, rel=2e-3)
    o = ctrl.update(1000.0, 900.0, 0.1)
    gain = p["area"] / (p["flow_gain"] * p["kc"])
    assert o.command_volts == pytest.approx(p["cf"] * 1000.0)
    assert o.correction_volts == pytest.approx(gain * 0.1)
    assert o.drive_volts == pytest.approx(o.command_volts + o.correction_volts - p["cf"] * 900.0)
    vc, vvfc = ctrl.reference(1000.0, 900.0, 0.1)
    assert ctrl.force_loop(vc + vvfc, 900.0) == o.drive_volts
    assert eft.Stepper(cfg).controller().params == p


def test_exception_classes_from_real_bad_inputs(tmp_path):
    with pytest.raises(eft.EftFileNotFoundError) as e:
        eft.Record.read(tmp_path / "missing.csv")
    assert isinstance(e.value, FileNotFoundError) and isinstance(e.value, eft.EftError)
    with pytest.raises(FileNotFoundError):
        eft.Config.load(tmp_path / "missing.toml")
    (tmp_path / "bad.csv").write_text("time,accel_g\n0,0.1\n0.02,oops\n")
    with pytest.raises(eft.RecordError, match="oops"):
        eft.Record.read(tmp_path / "bad.csv")
    with pytest.raises(eft.RecordError):
        eft.Record.from_array([0.0, float("nan")], 0.01)
    with pytest.raises(eft.ConfigError, match="rate_hzz"):
        eft.Config.from_toml("[controller]\nrate_hzz = 1.0\n")
    cfg = eft.Config()
    with pytest.raises(eft.ConfigError):
        cfg["controller.nope"] = 1
    # A value its key can never hold is refused when set, naming the key, and leaves
    # the configuration as it was.
    with pytest.raises(eft.ConfigError, match="controller.timing"):
        cfg["controller.timing"] = "quantum"
    assert cfg["controller.timing"] == "digital"
    slow = eft.Config()
    slow["controller.rate_hz"] = 20.0
    slow["controller.substeps"] = 1
    with pytest.raises(eft.NumericalError, match="substep"):
        eft.run(eft.Record.read(ELCENTRO, to_s=1.0), slow)
    tight = eft.Config()
    tight["interlocks.force_n"] = 1000.0
    rec = eft.Record.read(ELCENTRO, to_s=4.0)
    assert eft.run(rec, tight).metrics["interlock"] == "force"
    with pytest.raises(eft.InterlockError) as trip:
        eft.run(rec, tight, raise_on_trip=True)
    assert trip.value.limit == "force" and trip.value.threshold == 1000.0
    res = eft.run(rec)
    (tmp_path / "x.mcap").write_bytes(b"")
    with pytest.raises(eft.OutputExistsError) as exists:
        res.to_mcap(tmp_path / "x.mcap")
    assert isinstance(exists.value, FileExistsError)
    with pytest.raises(eft.EftIOError):
        res.to_mcap(tmp_path / "no" / "such" / "dir.mcap")
    precorrected = eft.Config()
    precorrected["controller.velocity_source"] = "precorrected"
    with pytest.raises(eft.ConfigError, match="expected response"):
        eft.Stepper(precorrected)  # the look-ahead needs the record: Stepper(cfg, record=rec)
    with pytest.raises(eft.ConfigError):
        eft.batch(rec, {"controller.nope": [1]})
