"""eft.Stepper and eft.Controller for N masses: parity with eft.run (the CLI's code path)
bit for bit when the stepper holds the record, the per-actuator streamed command, an
independent scipy solution of the corrected 2-mass loop, and every supported mass count."""

import pathlib

import numpy as np
import pytest

import eft
import scipy.signal as signal

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")

MASSES = [4000.0, 3000.0]
STORY_K = [8e6, 5e6]
STORY_C = [8e3, 5e3]
PER_ACTUATOR = [
    ("force_cmd", "force_cmd"),
    ("command_volts", "command_volts"),
    ("correction_volts", "correction_volts"),
    ("drive_volts", "drive_volts"),
    ("spool", "spool"),
    ("flow", "flow"),
    ("pressure", "pressure"),
    ("force", "force"),
]
PER_MASS = ["x", "v", "a"]


def building(masses, k, c, **controller):
    cfg = eft.Config.from_toml(
        f"[specimen]\nmasses_kg = {masses}\nstory_stiffness_n_per_m = {k}\nstory_damping_n_s_per_m = {c}\n"
    )
    for key, value in controller.items():
        cfg[f"controller.{key}"] = value
    return cfg


def two_mass(**controller):
    return building(MASSES, STORY_K, STORY_C, **controller)


def assert_same_as_run(out, res, masses):
    """Every signal of `out` (step_many) equals `res` (eft.run) bit for bit."""
    assert np.array_equal(out["time"], res.time)
    assert np.array_equal(out["tripped"], res.tripped)
    for i in range(masses):
        col = lambda a: a[:, i]  # noqa: E731
        for run_name, step_name in PER_ACTUATOR:
            assert np.array_equal(col(out[step_name]), res.actuators[i][run_name]), (i, step_name)
        for name in PER_MASS:
            assert np.array_equal(col(out[name]), res.masses[i][name]), (i, name)


@pytest.mark.parametrize(
    "cfg",
    [
        pytest.param(lambda: two_mass(prediction=True, feedforward=True), id="2-mass-best"),
        pytest.param(lambda: two_mass(velocity_source="precorrected"), id="2-mass-precorrected"),
        # The controller's expected response from a mis-assumed structure, as eft.run does it.
        pytest.param(lambda: two_mass(velocity_source="precorrected", assumed_stiffness_scale=1.3,
                                      assumed_damping_scale=0.5), id="2-mass-precorrected-mismatched"),
        pytest.param(lambda: two_mass(timing="mixed", correction="none"), id="2-mass-mixed-none"),
        pytest.param(lambda: building([2000.0, 2000.0, 2000.0], [6e6, 5e6, 4e6], [5e3, 4e3, 3e3],
                                      timing="analog", velocity_source="precorrected"), id="3-mass-analog"),
        pytest.param(lambda: building([7940.0], [11.8e6], [12.2e3], velocity_source="precorrected"),
                     id="sdof-precorrected"),
    ],
)
def test_stepper_with_record_is_run_bit_for_bit(cfg):
    cfg = cfg()
    rec = eft.Record.read(ELCENTRO, to_s=3.0)
    res = eft.run(rec, cfg)
    st = eft.Stepper(cfg, record=rec)
    assert st.masses == cfg.masses and st.record_periods == len(res.time)
    out = st.step_many()  # the whole record
    assert st.steps == len(res.time) and st.step_many()["time"].shape == (0,)
    assert_same_as_run(out, res, cfg.masses)
    one = eft.Stepper(cfg, record=rec)
    for k in range(3):  # step() returns the same rows
        for name, value in one.step().as_dict().items():
            assert np.array_equal(np.asarray(value), out[name][k]), (k, name)


def test_precorrected_stepper_needs_the_record_but_the_controller_does_not():
    cfg = two_mass(velocity_source="precorrected")
    with pytest.raises(eft.ConfigError, match="expected response"):
        eft.Stepper(cfg)
    ctrl = eft.Controller(cfg, actuator=1)
    p = ctrl.params
    assert p["velocity_source"] == "precorrected"
    # The precorrected law uses the expected velocity handed in, not the measured one.
    gain = p["area"] / (p["flow_gain"] * p["kc"])
    o = ctrl.update(1000.0, 900.0, 0.5, expected_velocity=0.1)
    assert o.correction_volts == pytest.approx(gain * 0.1)


def test_streamed_two_mass_stepper_scalars_sequences_and_run():
    rate = 4096.0
    rec = eft.Record.read(ELCENTRO, to_s=2.0).resample(1.0 / rate)
    cfg = two_mass(prediction=True, feedforward=True)
    res = eft.run(rec, cfg)
    ag = rec.accel
    n = len(res.time)
    a, b = eft.Stepper(cfg), eft.Stepper(cfg)
    for k in range(5):
        nxt = ag[k + 1]
        ra = a.step(ag[k], nxt)
        rb = b.step([ag[k], ag[k]], (nxt, nxt))
        assert ra.as_dict() == rb.as_dict()
        assert isinstance(ra.force, tuple) and len(ra.force) == 2 and isinstance(ra.time, float)
    out = {name: np.empty((n - 5, 2)) for name in ("force", "x", "v")}
    out["time"] = np.empty(n - 5)
    out["tripped"] = np.ones(n - 5, dtype=bool)
    got = a.step_many(ag[5:n], out=out)
    assert got is out
    per = b.step_many(np.column_stack([ag[5:n], ag[5:n]]))
    assert per["force"].shape == (n - 5, 2) and per["tripped"].shape == (n - 5,)
    for k in ("force", "x", "v", "time", "tripped"):
        assert np.array_equal(out[k], per[k]), k
    for i in range(2):
        for name, sig in (("force", res.actuators[i]["force"]), ("x", res.masses[i]["x"])):
            np.testing.assert_allclose(out[name][:, i], sig[5:], rtol=1e-9, atol=1e-9 * np.max(np.abs(sig)))
    assert not out["tripped"].any()


def test_streamed_per_actuator_commands_match_scipy_for_the_corrected_analog_loop():
    """Analog timing with the linear correction cancels the actuator's velocity feedback
    exactly (docs/model.md), so each actuator force is F_i = a / (s + a) f_cmd_i
    and the building is driven by those forces: a 6-state linear system lsim solves by
    its own method, here with a different command on each actuator."""
    rate = 2048.0
    rec = eft.Record.read(ELCENTRO, to_s=4.0).resample(1.0 / rate)
    cfg = two_mass(timing="analog")
    ag = np.column_stack([rec.accel, -0.5 * rec.accel])  # one ground acceleration per actuator
    st = eft.Stepper(cfg)
    out = st.step_many(ag)
    t = out["time"]
    a = eft.Controller(cfg, actuator=1).loop_pole
    assert a == eft.Controller(cfg).loop_pole == pytest.approx(158.5, rel=2e-3)  # README, 90 gpm
    m = np.diag(MASSES)
    k0, k1 = STORY_K
    c0, c1 = STORY_C
    kk = np.array([[k0 + k1, -k1], [-k1, k1]])
    cc = np.array([[c0 + c1, -c1], [-c1, c1]])
    minv = np.linalg.inv(m)
    # state (x, v, F), input f_cmd
    A = np.zeros((6, 6))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -minv @ kk
    A[2:4, 2:4] = -minv @ cc
    A[2:4, 4:6] = minv
    A[4:6, 4:6] = -a * np.eye(2)
    B = np.zeros((6, 2))
    B[4:6, :] = a * np.eye(2)
    f_cmd = -ag * np.array(MASSES)
    _, _, state = signal.lsim((A, B, np.eye(6), np.zeros((6, 2))), f_cmd, t)
    np.testing.assert_allclose(out["force_cmd"], f_cmd, rtol=1e-12)
    for i in range(2):
        x_ref, f_ref = state[:, i], state[:, 4 + i]
        assert np.max(np.abs(out["x"][:, i] - x_ref)) < 1e-4 * np.max(np.abs(x_ref)), i
        assert np.max(np.abs(out["force"][:, i] - f_ref)) < 1e-4 * np.max(np.abs(f_ref)), i


def test_stepper_supports_every_mass_count():
    for n in eft.SUPPORTED_MASSES:
        cfg = building([2000.0] * n, [2e7] * n, [2e4] * n)
        st = eft.Stepper(cfg)
        out = st.step_many(np.zeros(3))
        assert st.masses == n and st.steps == 3
        assert out["x"].shape == (3, n) and not out["x"].any(), n
        assert st.controller(n - 1).params == eft.Controller(cfg, actuator=n - 1).params
    with pytest.raises(eft.ConfigError, match="supported"):
        eft.Stepper(building([2000.0] * 11, [2e7] * 11, [2e4] * 11))


def test_stepper_rejects_bad_shapes_and_modes():
    st = eft.Stepper(two_mass())
    with pytest.raises(ValueError, match="3 values for 2 actuators"):
        st.step([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="ag is required"):
        st.step()
    with pytest.raises(ValueError, match=r"expected \(4, 2\)"):
        st.step_many(np.zeros(4), out={"force": np.zeros(4)})
    with pytest.raises(ValueError, match=r"expected \(periods,\) or \(periods, 2\)"):
        st.step_many(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="C-contiguous"):
        st.step_many(np.zeros(4), out={"x": np.zeros((2, 4)).T})
    assert st.steps == 0  # nothing stepped by a refused call
    with pytest.raises(IndexError):
        st.controller(2)
    rec = eft.Record.read(ELCENTRO, to_s=0.5)
    held = eft.Stepper(two_mass(), record=rec)
    with pytest.raises(ValueError, match="takes no ag"):
        held.step(0.1)
    with pytest.raises(ValueError, match="takes no ag"):
        held.step_many(np.zeros(3))
    assert held.step_many(periods=7)["force"].shape == (7, 2) and held.steps == 7


def test_twenty_masses_from_a_thread_with_a_small_stack():
    """A 20-mass simulation needs megabytes of stack to set up (the core keeps its arrays
    inline); eft moves that work to a thread of its own, so a Python thread of 512 KiB runs
    it and gets the main thread's numbers bit for bit, and a 2-worker batch runs it too."""
    import threading

    cfg = building([7940.0] * 20, [11.8e6 * 400] * 20, [12.2e3] * 20, rate_hz=1024.0, substeps=16)
    rec = eft.Record.read(ELCENTRO, to_s=0.25)
    main = eft.run(rec, cfg)
    got = {}

    def work():
        try:
            got["run"] = eft.run(rec, cfg)
            got["stepper"] = eft.Stepper(cfg, record=rec).step_many()
            got["batch"] = eft.batch([rec], {"valve.preset": ["30gpm", "90gpm"]}, cfg, threads=2)
        except BaseException as e:  # reported below, in the test's thread
            got["error"] = e

    old = threading.stack_size(512 * 1024)
    try:
        t = threading.Thread(target=work)
        t.start()
        t.join()
    finally:
        threading.stack_size(old)
    assert "error" not in got, got.get("error")
    assert np.array_equal(got["run"].masses[19]["x"], main.masses[19]["x"])
    assert np.array_equal(got["stepper"]["x"][:, 19], main.masses[19]["x"])
    assert len(got["batch"]["error"]) == 2 and all(e == "" for e in got["batch"]["error"])
