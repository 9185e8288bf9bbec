"""Digital compensation from Python (docs/compensation.md): every predictor is a config
choice, eft.Controller run alone on the stepper's measurements reproduces the simulated
loop's command and correction volts sample for sample (the stateful predictors too), and
the look-ahead feedforward against the closed-form deadbeat loop, solved here by numpy."""

import pathlib

import numpy as np
import pytest

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")
PREDICTIONS = ["none", "first", "second", "model", "polynomial", "adaptive"]


def config(prediction, rate=1024.0, timing="digital"):
    cfg = eft.Config()
    cfg["controller.rate_hz"] = rate
    cfg["controller.timing"] = timing
    cfg["controller.prediction"] = prediction
    cfg["controller.feedforward"] = True
    return cfg


def test_prediction_is_a_named_choice_and_true_is_the_model():
    cfg = eft.Config()
    cfg["controller.prediction"] = True
    assert cfg["controller.prediction"] == "model"
    cfg["controller.prediction"] = False
    assert cfg["controller.prediction"] == "none"
    for name in PREDICTIONS:
        cfg["controller.prediction"] = name
        assert eft.Controller(cfg).params["prediction"] == name
    with pytest.raises(eft.ConfigError, match="polynomial"):
        cfg["controller.prediction"] = "cubic"


@pytest.mark.parametrize("prediction", PREDICTIONS)
@pytest.mark.parametrize("timing", ["digital", "mixed"])
def test_controller_alone_reproduces_the_loops_controller(prediction, timing):
    rate = 1024.0
    rec = eft.Record.read(ELCENTRO, to_s=2.0).resample(1.0 / rate)
    cfg = config(prediction, rate, timing)
    st = eft.Stepper(cfg)
    out = {k: v[:, 0] if v.ndim == 2 else v for k, v in st.step_many(rec.accel).items()}
    ctrl = eft.Controller(cfg)
    s1, s2 = ctrl.window
    assert (s1, s2) == pytest.approx((1.0 / rate, 2.0 / rate))  # one period of delay
    mass = cfg["specimen.masses_kg"][0]
    t = np.arange(len(rec.accel)) / rate
    ag = np.asarray(rec.accel)
    # The stepper saw the command linear between its rows and held after the last one.
    f_at = lambda time: -mass * np.interp(time, t, ag)  # noqa: E731
    for k in range(len(ag) - 3):
        vc, vvfc = ctrl.reference(
            out["force_cmd"][k],
            out["force"][k],
            out["v"][k],
            force_cmd_rate=-mass * (ag[k + 1] - ag[k]) * rate,
            displacement=out["x"][k],
            acceleration=out["a"][k],
            window_force_cmd=(f_at(t[k] + s1), f_at(t[k] + s2)),
        )
        assert vc == pytest.approx(out["command_volts"][k], rel=1e-12, abs=1e-12), k
        assert vvfc == pytest.approx(out["correction_volts"][k], rel=1e-12, abs=1e-12), k


def test_look_ahead_feedforward_is_deadbeat_on_a_blocked_specimen():
    # A specimen that cannot move leaves the force loop alone: F[k+1] = F[k] + a T (u[k-d]
    # - F[k-d]) with u = f + (f[k+d+1] - f[k+d]) / (a T). numpy solves that recursion; the
    # stepper's sampled force must follow it, and equal the command once started.
    rate = 1024.0
    cfg = eft.Config.from_toml(
        "[specimen]\nmasses_kg = [1e15]\nstory_stiffness_n_per_m = [1e15]\nstory_damping_n_s_per_m = [0.0]\n"
    )
    cfg["controller.rate_hz"] = rate
    cfg["controller.correction"] = "none"
    cfg["controller.feedforward"] = True
    cfg["controller.substeps"] = 8
    st = eft.Stepper(cfg)
    a = eft.Controller(cfg).loop_pole
    n = 1500
    tt = np.arange(n + 3) / rate
    f = 5e4 * np.sin(2 * np.pi * 7.0 * tt)
    ag = -f / 1e15
    out = {"force": st.step_many(ag[:n], next_ag=ag[n])["force"][:, 0]}
    big_t = 1.0 / rate
    want = np.zeros(n)
    fa = np.concatenate([f[: n + 1], f[n : n + 1] + (f[n] - f[n - 1]) * np.arange(1, 3)])
    for k in range(n - 1):
        u = f[k - 1] + (fa[k + 1] - fa[k]) / (a * big_t) if k >= 1 else 0.0
        want[k + 1] = want[k] + a * big_t * (u - want[k - 1] if k >= 1 else 0.0)
    np.testing.assert_allclose(out["force"], want, rtol=1e-6, atol=1e-6 * 5e4)
    late = slice(1000, n)
    np.testing.assert_allclose(out["force"][late], f[:n][late], atol=1e-6 * 5e4)
