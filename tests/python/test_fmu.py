"""The FMI 2.0 co-simulation FMUs `eft fmu` writes, loaded with FMPy: `fmpy.validate_fmu`
finds no problem in either, and a master loop coupling the plant FMU to the controller FMU
(values exchanged every controller period) reproduces `eft run --single`'s displacement
and force over El Centro to 1e-9 relative. Bad resources, parameters and configurations are
refused with a message, leaving nothing behind."""

import os
import pathlib
import subprocess
import zipfile

import eft
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
EFT = os.environ.get("EFT_BIN", str(ROOT / "target" / "release" / "eft"))
ELCENTRO = str(ROOT / "records" / "elcentro.csv")

# The default (digital, linear correction, no prediction), `best` (model prediction and the
# look-ahead feedforward, which reads the window inputs) and mixed timing (the controller
# holds the reference, the plant closes the analog force loop): one period of delay each.
VARIANTS = {
    "default": [],
    "best": ["--prediction", "model", "--feedforward"],
    "mixed": ["--timing", "mixed"],
}
# The volts the controller's hold carries: the drive, or the reference under mixed timing.
VOLTS = {"default": "valve_volts", "best": "valve_volts", "mixed": "reference_volts"}


def eft_cmd(*args, cwd):
    return subprocess.run([EFT, *args], cwd=cwd, capture_output=True, text=True, check=False)


def write_fmu(kind, out, flags, cwd):
    r = eft_cmd("fmu", "--kind", kind, "--out", str(out), *flags, cwd=cwd)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module", params=list(VARIANTS))
def variant(request, tmp_path_factory):
    """Both FMUs and the CLI run of one configuration."""
    name = request.param
    flags = VARIANTS[name]
    d = tmp_path_factory.mktemp(name)
    plant = write_fmu("plant", d / "plant.fmu", flags, d)
    ctrl = write_fmu("controller", d / "controller.fmu", flags, d)
    # f64 in the file: the comparison below is with the run's own values, not their f32
    # rounding (the MCAP default).
    r = eft_cmd("run", "--record", ELCENTRO, "--single", *flags, "--mcap-precision", "f64", "--out", "run.mcap", cwd=d)
    assert r.returncode == 0, r.stderr
    (run,) = eft.read_mcap(d / "run.mcap")
    return name, d, plant, ctrl, run


class Log:
    """FMI callbacks whose logger keeps every message."""

    def __init__(self):
        self.messages = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(logger)  # kept alive with the callbacks
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger

    def text(self):
        return "\n".join(m for _, _, m in self.messages)


def slave(fmu, unzipdir, name, log=None):
    md = read_model_description(fmu)
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    refs = {v.name: v.valueReference for v in md.modelVariables}
    return md, s, refs


def test_validate_fmu_finds_no_problem_in_either_fmu(variant):
    _, _, plant, ctrl, _ = variant
    for fmu in (plant, ctrl):
        assert validate_fmu(str(fmu)) == [], fmu


def test_the_model_descriptions_follow_the_brief(variant):
    _, _, plant, ctrl, run = variant
    step = 1.0 / run.config["controller.rate_hz"]
    for fmu, kind in ((plant, "plant"), (ctrl, "controller")):
        md = read_model_description(fmu)
        assert md.fmiVersion == "2.0"
        assert md.coSimulation.modelIdentifier == f"eft_{kind}"
        assert md.coSimulation.canHandleVariableCommunicationStepSize is False
        assert float(md.defaultExperiment.stepSize) == step
        units = {u.name for u in md.unitDefinitions}
        for v in md.modelVariables:
            if v.type == "Real":
                assert v.unit is None or v.unit in units, v.name
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
        assert {"modelDescription.xml", "resources/eft-fmu.txt", f"binaries/linux64/eft_{kind}.so"} <= names
    p = {v.name: v for v in read_model_description(plant).modelVariables}
    assert {n: p[n].unit for n in ("force", "displacement", "velocity", "acceleration", "pressure")} == {
        "force": "N",
        "displacement": "m",
        "velocity": "m/s",
        "acceleration": "m/s2",
        "pressure": "Pa",
    }
    volts = VOLTS[variant[0]]
    assert p[volts].causality == "input" and p[volts].unit == "V"
    assert p["structure.mass"].causality == "parameter" and float(p["structure.mass"].start) == 7940.0
    c = {v.name: v for v in read_model_description(ctrl).modelVariables}
    assert c[volts].causality == "output" and c[volts].unit == "V"


def test_the_same_configuration_gives_the_same_guid(variant, tmp_path):
    name, _, plant, _, _ = variant
    again = write_fmu("plant", tmp_path / "again.fmu", VARIANTS[name], tmp_path)
    assert read_model_description(again).guid == read_model_description(plant).guid
    assert again.read_bytes() == plant.read_bytes()


def couple(plant_fmu, ctrl_fmu, volts, ag, n, workdir):
    """A fixed-step master: at each controller period, the plant's sensor readings and the
    ground acceleration (now and at the window the output acts over) to the controller, its
    volts to the plant, then both step. Returns the plant's displacement and force at each
    communication point."""
    mdp, plant, vp = slave(plant_fmu, extract(plant_fmu, workdir / "plant"), "plant")
    mdc, ctrl, vc = slave(ctrl_fmu, extract(ctrl_fmu, workdir / "controller"), "controller")
    h = float(mdp.defaultExperiment.stepSize)
    assert float(mdc.defaultExperiment.stepSize) == h
    for s in (plant, ctrl):
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
    s1, s2 = ctrl.getReal([vc["window_start"], vc["window_end"]])
    d1, d2 = round(s1 / h), round(s2 / h)
    assert (d1 * h, d2 * h) == (s1, s2)
    # Past the run's last sample: a sample's output acts after it, so no compared sample
    # depends on these.
    ahead = np.concatenate([ag, np.zeros(d2 + 1)])
    out = [vp[k] for k in ("sensor.force", "sensor.displacement", "sensor.velocity", "sensor.acceleration", "displacement", "force")]
    inp = [vc[k] for k in ("sensor.force", "sensor.displacement", "sensor.velocity", "sensor.acceleration")]
    inp += [vc["ground_acceleration"], vc["ground_acceleration_window_start"], vc["ground_acceleration_window_end"]]
    volts_c, volts_p = [vc[volts]], [vp[volts]]
    x = np.empty(n)
    f = np.empty(n)
    for k in range(n):
        t = k * h
        y = plant.getReal(out)
        x[k], f[k] = y[4], y[5]
        ctrl.setReal(inp, y[:4] + [ahead[k], ahead[k + d1], ahead[k + d2]])
        plant.setReal(volts_p, ctrl.getReal(volts_c))
        ctrl.doStep(t, h)
        plant.doStep(t, h)
    assert plant.getBoolean([vp["tripped"]]) == [0]
    for s in (plant, ctrl):
        s.terminate()
        s.freeInstance()
    return x, f


def test_plant_and_controller_fmus_coupled_reproduce_eft_run(variant, tmp_path):
    name, _, plant, ctrl, run = variant
    # The command the CLI's run read at each sample: the record, linear between samples.
    ag = np.asarray(run.ground_accel)
    mass = run.masses[0]
    act = run.actuators[0]
    assert np.array_equal(-7940.0 * ag, np.asarray(act["force_cmd"]))
    x, f = couple(plant, ctrl, VOLTS[name], ag, len(ag), tmp_path)
    x_cli, f_cli = np.asarray(mass["x"]), np.asarray(act["force"])
    err_x = np.max(np.abs(x - x_cli)) / np.max(np.abs(x_cli))
    err_f = np.max(np.abs(f - f_cli)) / np.max(np.abs(f_cli))
    print(f"{name}: {len(ag)} periods, relative error displacement {err_x:.3e}, force {err_f:.3e}")
    assert err_x <= 1e-9 and err_f <= 1e-9, (err_x, err_f)


@pytest.fixture(scope="module")
def default_plant(tmp_path_factory):
    d = tmp_path_factory.mktemp("plant")
    return write_fmu("plant", d / "plant.fmu", [], d)


def instantiate_fails(fmu, unzipdir):
    log = Log()
    _, s, _ = slave(fmu, unzipdir, "bad")
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(callbacks=log.callbacks)
    s.freeLibrary()
    return log


def test_a_missing_resources_file_fails_instantiation_with_a_message(default_plant, tmp_path):
    d = extract(default_plant, tmp_path / "x")
    (pathlib.Path(d) / "resources" / "eft-fmu.txt").unlink()
    log = instantiate_fails(default_plant, d)
    assert "cannot read the parameters" in log.text() and "eft-fmu.txt" in log.text()
    assert log.messages[0][0] == 3 and log.messages[0][1] == "logStatusError"


def test_a_bad_parameter_in_the_resources_fails_instantiation_naming_it(default_plant, tmp_path):
    d = pathlib.Path(extract(default_plant, tmp_path / "x"))
    res = d / "resources" / "eft-fmu.txt"
    text = res.read_text()
    assert "structure.mass = 7940.0\n" in text
    res.write_text(text.replace("structure.mass = 7940.0\n", "structure.mass = -7940\n"))
    log = instantiate_fails(default_plant, d)
    assert "invalid mass" in log.text() and "structure.mass" in log.text(), log.text()
    res.write_text(text.replace("structure.mass = 7940.0\n", "structure.mass = heavy\n"))
    log = instantiate_fails(default_plant, d)
    assert "`structure.mass`: `heavy` is not a number" in log.text(), log.text()


def test_an_edited_resources_file_no_longer_matches_the_guid(default_plant, tmp_path):
    d = pathlib.Path(extract(default_plant, tmp_path / "x"))
    res = d / "resources" / "eft-fmu.txt"
    res.write_text(res.read_text().replace("structure.mass = 7940.0\n", "structure.mass = 8000.0\n"))
    log = instantiate_fails(default_plant, d)
    assert "does not match" in log.text(), log.text()


def test_a_bad_parameter_set_through_fmi_fails_initialization(default_plant, tmp_path):
    log = Log()
    _, s, refs = slave(default_plant, extract(default_plant, tmp_path / "x"), "bad")
    s.instantiate(callbacks=log.callbacks)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([refs["structure.mass"]], [-1.0])
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert "invalid mass" in log.text(), log.text()
    # A wrong step size is refused too (the step is the controller period).
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.doStep(0.0, 1e-3)
    assert "communicationStepSize" in log.text(), log.text()
    s.freeInstance()


def leftovers(d):
    return sorted(p.name for p in pathlib.Path(d).iterdir())


def test_a_bad_config_is_refused_naming_it_and_leaves_no_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[controller]\ntiming = "analog"\n')
    r = eft_cmd("fmu", "--config", str(bad), "--kind", "plant", "--out", "x.fmu", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "controller.timing" in r.stderr and "digital or mixed" in r.stderr, r.stderr
    broken = tmp_path / "broken.toml"
    broken.write_text("[controller\n")
    r = eft_cmd("fmu", "--config", str(broken), "--kind", "controller", "--out", "x.fmu", cwd=tmp_path)
    assert r.returncode == 2 and "broken.toml" in r.stderr, r.stderr
    r = eft_cmd("fmu", "--kind", "plant", "--out", "x.fmu", "--binary", str(tmp_path / "none.so"), cwd=tmp_path)
    assert r.returncode == 2 and "cargo build --release -p eft-fmu" in r.stderr, r.stderr
    assert leftovers(tmp_path) == ["bad.toml", "broken.toml"]
