"""Config behaves as a collections.abc.MutableMapping over dotted keys (numpy-aware, one
error type for unknown keys), and inputs that would give NaN results or surprises later
are refused where they are given, naming the argument, without CLI flags."""

import collections.abc
import pathlib

import numpy as np
import pytest

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")


def test_config_is_a_mutable_mapping_over_dotted_keys():
    cfg = eft.Config()
    assert isinstance(cfg, collections.abc.MutableMapping)
    keys = cfg.keys()
    assert list(cfg) == keys and len(cfg) == len(keys)
    assert "valve.preset" in cfg and "valve.nope" not in cfg and 3 not in cfg
    assert dict(cfg.items())["valve.preset"] == cfg["valve.preset"]
    assert cfg.values() == [cfg[k] for k in keys]
    assert cfg.get("valve.nope") is None and cfg.get("valve.nope", 7) == 7
    assert cfg.get("controller.rate_hz") == 4096.0
    assert cfg.setdefault("controller.rate_hz", 1.0) == 4096.0
    cfg.update({"controller.rate_hz": 2048}, **{})
    cfg.update([("valve.preset", "30gpm")])
    assert cfg["controller.rate_hz"] == 2048.0 and cfg["valve.preset"] == "30gpm"
    for op in (lambda: cfg.pop("valve.preset"), cfg.popitem, cfg.clear):
        with pytest.raises(TypeError, match="cannot be removed"):
            op()
    with pytest.raises(TypeError, match="cannot be removed"):
        del cfg["valve.preset"]


def test_an_unknown_key_is_one_error_type_on_get_set_and_delete():
    cfg = eft.Config()
    for op in (
        lambda: cfg["valve.nope"],
        lambda: cfg.__setitem__("valve.nope", 1.0),
        lambda: cfg.__delitem__("valve.nope"),
        lambda: cfg.update({"nope.x": 1}),
    ):
        with pytest.raises(eft.UnknownKeyError, match="valve.nope|nope.x") as e:
            op()
        assert isinstance(e.value, KeyError) and isinstance(e.value, eft.ConfigError)
    # A bad value for a real key is a ConfigError, not an unknown key.
    with pytest.raises(eft.ConfigError) as e:
        cfg["controller.rate_hz"] = "fast"
    assert not isinstance(e.value, eft.UnknownKeyError)


def test_update_is_all_or_nothing():
    cfg = eft.Config()
    before = cfg.copy()
    with pytest.raises(eft.UnknownKeyError):
        cfg.update({"controller.rate_hz": 1024.0, "valve.nope": 1})
    assert cfg == before


def test_numpy_scalars_and_arrays_set_keys():
    cfg = eft.Config()
    cfg["controller.rate_hz"] = np.float64(2048.0)
    cfg["controller.substeps"] = np.int64(2)
    cfg["specimen.preset"] = "custom"
    cfg["specimen.masses_kg"] = np.array([7940.0])
    assert cfg["controller.rate_hz"] == 2048.0 and cfg["controller.substeps"] == 2
    assert cfg["specimen.masses_kg"] == [7940.0]
    cfg.validate()


def test_nan_inputs_to_the_stepper_and_the_controller_are_refused_by_name():
    st = eft.Stepper(eft.Config())
    with pytest.raises(ValueError, match="ag: value NaN for actuator 0 is not finite"):
        st.step(float("nan"))
    with pytest.raises(ValueError, match="ag: value NaN at flat index 2"):
        st.step_many(np.array([0.0, 0.1, np.nan]))
    ctrl = eft.Controller(eft.Config())
    with pytest.raises(ValueError, match="velocity = NaN is not finite"):
        ctrl.update(0.0, 0.0, float("nan"))
    with pytest.raises(ValueError, match="force = inf is not finite"):
        ctrl.reference(0.0, float("inf"), 0.0)
    # A one-element array is one value, read without numpy's deprecated conversion
    # (pytest runs with -W error).
    st.step(np.array([0.1]))


def test_a_sweep_value_must_be_a_list_and_a_variant_a_topic_prefix():
    rec = eft.Record.read(ELCENTRO, to_s=0.5)
    with pytest.raises(TypeError, match=r'sweep\["valve.preset"\]: expected a list of values, got str'):
        eft.batch([rec], {"valve.preset": "30gpm"}, eft.Config())
    rows = eft.batch([rec], {"valve.preset": np.array(["30gpm", "90gpm"])}, eft.Config())
    assert len(rows["valve.preset"]) == 2
    with pytest.raises(eft.ConfigError, match="cannot be a topic prefix"):
        eft.run(rec, eft.Config(), variant="my run")


def test_python_errors_name_no_cli_flags(tmp_path):
    res = eft.run(eft.Record.read(ELCENTRO, to_s=0.2), eft.Config())
    out = tmp_path / "a.mcap"
    res.to_mcap(str(out))
    with pytest.raises(eft.OutputExistsError) as e:
        res.to_mcap(str(out))
    with pytest.raises(eft.ConfigError) as e2:
        eft.Record.read(ELCENTRO, scale=2.0, pga_g=0.3)
    for err in (e.value, e2.value):
        assert "--" not in str(err), str(err)


def test_reprs_read_as_python():
    cfg = eft.Config()
    assert "feedforward=False" in repr(cfg)
    st = eft.Stepper(cfg)
    assert repr(st).endswith("tripped=False)")
    assert "tripped=False" in repr(st.step(0.0))
    ctrl = eft.Controller(cfg)
    c = {k.split(".")[1]: v for k, v in cfg.items() if k.startswith("controller.")}
    head, cf = repr(ctrl).rsplit(", cf=", 1)
    assert head == (
        f'Controller(correction="{c["correction"]}", velocity_source="{c["velocity_source"]}", '
        'prediction="none", feedforward=False'
    )
    assert float(cf.removesuffix(" V/N)")) == c["cf_v_per_n"]


def test_a_building_of_the_wrong_shape_is_refused_when_set_and_changed_with_update():
    cfg = eft.Config()  # the paper's SDOF
    before = cfg.copy()
    with pytest.raises(eft.ConfigError, match="story_stiffness_n_per_m.*1 entries for 3 masses.*update"):
        cfg["specimen.masses_kg"] = [2000.0, 2000.0, 2000.0]
    assert cfg == before
    cfg.update(
        {
            "specimen.masses_kg": [2000.0, 2000.0, 2000.0],
            "specimen.story_stiffness_n_per_m": [6e6, 5e6, 4e6],
            "specimen.story_damping_n_s_per_m": [5e3, 4e3, 3e3],
        }
    )
    assert cfg.masses == 3
    cfg.validate()
    with pytest.raises(eft.ConfigError, match="story_damping_n_s_per_m.*2 entries for 3 masses"):
        cfg.update({"specimen.story_damping_n_s_per_m": [1.0, 2.0]})
    assert cfg["specimen.story_damping_n_s_per_m"] == [5e3, 4e3, 3e3]
