"""The bad-input catalogue (docs/bad-input.md) through the Python API: every record and
configuration row raises its exception class with the file, line or key in the message,
and never crashes the interpreter (a Rust panic would surface as eft.InternalError, which
no row may raise). Row ids match the doc and crates/eft-cli/tests/integration/bad_input.rs."""

import pathlib
import re

import pytest

import eft

ROOT = pathlib.Path(__file__).resolve().parents[2]
ELCENTRO = str(ROOT / "records" / "elcentro.csv")

G_UNITS = "ACCELERATION TIME SERIES IN UNITS OF G"


def at2(units, npts_dt, data):
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", "TEST, STATION, 000", units, npts_dt]
    return "\n".join(lines + list(data)) + "\n"


def garbage():
    # The same xorshift byte string as the Rust row R04.
    x, out = 0x9E3779B97F4A7C15, bytearray()
    mask = (1 << 64) - 1
    for _ in range(4096):
        x ^= (x << 13) & mask
        x ^= x >> 7
        x ^= (x << 17) & mask
        out.append(x >> 56)
    return bytes(out)


# (row id, file name, contents, read() keywords, words the message must hold)
RECORD_ROWS = [
    ("R01", "empty.csv", b"", {}, ["empty.csv", "file is empty"]),
    ("R02", "hdr.csv", b"time_s,accel_g\n", {}, ["hdr.csv:1:", "no data values"]),
    ("R03", "hdr.AT2", at2(G_UNITS, "NPTS=    3, DT=   .0100 SEC,", []).encode(), {},
     ["hdr.AT2:4:", "no data values"]),
    ("R04", "garbage.AT2", garbage(), {}, ["garbage.AT2:"]),
    ("R07", "token.AT2",
     at2(G_UNITS, "NPTS=    6, DT=   .0100 SEC,",
         [" .1E-01 .2E-01 .3E-01", " .4E-01 .5E-0x .6E-01"]).encode(), {},
     ["token.AT2:6:", "column 2", '".5E-0x" is not a number']),
    ("R08", "nan.csv", b"time_s,accel_g\n0.0,0.1\n0.02,nan\n0.04,0.2\n", {}, ["nan.csv:3:"]),
    ("R09", "inf.AT2", at2(G_UNITS, "NPTS=    3, DT=   .0100 SEC,", [" .1E-01 1E+999 .3E-01"]).encode(),
     {}, ["inf.AT2:5:", "1E+999"]),
    ("R10", "short.AT2", at2(G_UNITS, "NPTS=    5, DT=   .0100 SEC,", [" .1E-01 .2E-01 .3E-01"]).encode(),
     {}, ["short.AT2:"]),
    ("R11", "long.AT2", at2(G_UNITS, "NPTS=    2, DT=   .0100 SEC,", [" .1E-01 .2E-01", " .3E-01"]).encode(),
     {}, ["long.AT2:6:"]),
    ("R12", "huge.AT2",
     at2(G_UNITS, "NPTS= 1000000000000, DT=   .0100 SEC,", [" .1E-01 .2E-01 .3E-01"]).encode(), {},
     ["huge.AT2:", "1000000000000"]),
    ("R13", "dt0.AT2", at2(G_UNITS, "NPTS=    3, DT=   .0000 SEC,", [" .1E-01 .2E-01 .3E-01"]).encode(),
     {}, ["dt0.AT2:4:"]),
    ("R14", "neg.txt", b"3 -0.01\n0.1 0.2 0.3\n", {"units": "g"}, ["neg.txt:1:", "-0.01"]),
    ("R15", "single.txt", b"0.1\n0.2\n0.3\n", {"units": "g"}, ["single.txt:", "dt"]),
    ("R16", "uneven.csv", b"time_s,accel_g\n0.0,0.1\n0.02,0.2\n0.05,0.3\n0.06,0.2\n", {},
     ["uneven.csv:4:"]),
    ("R17", "units.AT2",
     at2("ACCELERATION TIME SERIES IN UNITS OF FURLONGS", "NPTS=    3, DT=   .0100 SEC,",
         [" .1E-01 .2E-01 .3E-01"]).encode(), {}, ["units.AT2:3:", "FURLONGS"]),
    ("R19", "single.txt", b"0.1\n0.2\n0.3\n", {"dt": 0.01}, ["single.txt:", "units"]),
    ("R20", "one.csv", b"time_s,accel_g\n0.0,0.1\n0.02\n0.04,0.2\n", {}, ["one.csv:3:"]),
]


@pytest.mark.parametrize("row,name,data,kw,words", RECORD_ROWS, ids=[r[0] for r in RECORD_ROWS])
def test_record_rows_raise_record_error(tmp_path, row, name, data, kw, words):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(eft.RecordError) as e:
        eft.Record.read(path, **kw)
    assert not isinstance(e.value, eft.InternalError)
    for w in words:
        assert w in str(e.value), (row, str(e.value))


@pytest.mark.parametrize(
    "row,contents",
    [
        ("R05", "\ufefftime_s,accel_g\n0.0,0.0\n0.01,0.1\n0.02,-0.2\n0.03,0.0\n"),
        ("R06", at2(G_UNITS, "NPTS=    4, DT=   .0100 SEC,", [" .0 .1E+00 -.2E+00 .0"]).replace("\n", "\r\n")),
    ],
)
def test_bom_and_crlf_read_normally(tmp_path, row, contents):
    path = tmp_path / ("r.csv" if row == "R05" else "r.AT2")
    path.write_bytes(contents.encode())
    rec = eft.Record.read(path)
    assert rec.npts == 4 and rec.dt == 0.01
    assert rec.accel[2] == pytest.approx(-0.2 * 9.80665, rel=1e-12)


def test_r18_unknown_units_argument(tmp_path):
    with pytest.raises(eft.RecordError, match="furlongs"):
        eft.Record.read(ELCENTRO, units="furlongs")


# (row id, TOML, words); every one raises eft.ConfigError from from_toml or validate.
CONFIG_ROWS = [
    ("R21", "[controller]\nrate_hz = 2048.0\nwarp_drive = true\n", ["line 3", "warp_drive"]),
    ("R22", "[controller]\nrate_hz = = 2048.0\n", ["line 2"]),
    ("R23", '[controller]\nrate_hz = "fast"\n', ["line 2", "rate_hz"]),
    ("R24", '[[specimen.hysteresis]]\nstory = 0\nlaw = "bilinear"\nyield_drift_m = 0.01\n',
     ["post_yield_ratio"]),
    ("R25", "[specimen]\nmasses_kg = [0.0]\n", ["specimen.masses_kg"]),
    ("R26", "[specimen]\nstory_stiffness_n_per_m = [-11.8e6]\n", ["specimen.story_stiffness_n_per_m"]),
    ("R27", "[actuator]\narea_m2 = 0.0\n", ["actuator.area_m2"]),
    ("R28", "[actuator]\ncompressibility_m5_per_n = -1.93e-12\n", ["actuator.compressibility_m5_per_n"]),
    ("R29", "[actuator]\nsupply_pressure_pa = 0.0\n", ["actuator.supply_pressure_pa"]),
    ("R30", "[valve]\ngain1 = -1.0\n", ["gain1"]),
    ("R31", "[controller]\ncf_v_per_n = -2.8e-5\n", ["controller.cf_v_per_n"]),
    ("R33", "[controller]\nrate_hz = 0.0\n", ["controller.rate_hz"]),
    ("R34", "[controller]\nsubsteps = 0\n", ["controller.substeps"]),
    ("R35", "[controller]\ndelay_periods = 65\n", ["controller.delay_periods", "64-period buffer"]),
    ("R36", "[sensors.lvdt]\ndelay_periods = 65\n", ["sensors"]),
    ("R37", "[interlocks]\nforce_n = nan\n", ["interlocks", "NaN"]),
    ("R38", "[specimen]\nmasses_kg = [7940.0, 7940.0]\nstory_stiffness_n_per_m = [11.8e6]\n",
     ["specimen.story_stiffness_n_per_m"]),
    ("R39", '[valve]\npreset = "45gpm"\n', ["45gpm"]),
    ("R40", "[specimen]\nrayleigh_zeta = 1.5\n", ["specimen.rayleigh_zeta"]),
    ("R60", '[controller]\nprediction = "cubic"\n', ["line 2", '"cubic" is not true, false']),
    ("R61", '[controller]\ntiming = "mixed"\nforce_loop_multiple = 2\n',
     ["controller.force_loop_multiple", "unless the timing is digital"]),
    ("R62", "[controller]\nforce_loop_multiple = 65\nsubsteps = 65\n",
     ["controller.force_loop_multiple", "from 1 to 64"]),
    ("R63", "[controller]\nforce_loop_multiple = 3\nsubsteps = 4\n",
     ["controller.substeps", "a multiple of the force-loop multiple"]),
    ("R66", "[actuator]\nbulk_modulus_pa = nan\n", ["actuator.bulk_modulus_pa"]),
    ("R66b", "[actuator]\nbulk_modulus_pa = -5.0\n", ["actuator.bulk_modulus_pa"]),
    ("R67", '[controller]\ntiming = "digitl"\n',
     ["line 2", '"digitl" is not one of "analog", "digital", "mixed"']),
]


def test_r64_a_huge_dt_is_refused_before_any_allocation():
    rec = eft.Record.from_array([0.1, 0.2], 1e10)
    with pytest.raises(eft.ConfigError, match="at most 4294967296"):
        eft.run(rec, eft.Config())


@pytest.mark.parametrize(
    "samples, dt, words",
    [
        ([0.1], 0.01, "1 sample(s)"),
        ([0.1, 0.2, 0.1, 0.0], 1e-300, "shorter than one controller period"),
        ([0.0] * 100, 0.01, "peak ground acceleration 0e0"),
        ([1e-170] * 100, 0.01, "at least 1e-9 m/s^2"),
    ],
)
def test_r76_records_without_a_finite_metric_are_refused(samples, dt, words):
    rec = eft.Record.from_array(samples, dt)
    with pytest.raises(eft.ConfigError, match=re.escape(words)):
        eft.run(rec, eft.Config())


@pytest.mark.parametrize("row,text,words", CONFIG_ROWS, ids=[r[0] for r in CONFIG_ROWS])
def test_config_rows_raise_config_error(row, text, words):
    with pytest.raises(eft.ConfigError) as e:
        eft.Config.from_toml(text, "c.toml").validate()
    for w in words:
        assert w in str(e.value), (row, str(e.value))


def test_r32_unstable_substep_is_a_numerical_error():
    cfg = eft.Config.from_toml('[controller]\nintegrator = "rk4"\nrate_hz = 32.0\nsubsteps = 1\n')
    with pytest.raises(eft.NumericalError, match="RK4 substep 3.125e-2 s is unstable"):
        cfg.validate()


def test_r41_r44_missing_paths_and_directories(tmp_path):
    with pytest.raises(FileNotFoundError):
        eft.Record.read(tmp_path / "missing.csv")
    with pytest.raises(FileNotFoundError):
        eft.Config.load(tmp_path / "nope.toml")
    (tmp_path / "rec.csv").mkdir()
    (tmp_path / "cfg.toml").mkdir()
    for call in (lambda: eft.Record.read(tmp_path / "rec.csv"),
                 lambda: eft.Config.load(tmp_path / "cfg.toml")):
        with pytest.raises(OSError) as e:
            call()
        assert isinstance(e.value, eft.EftError) and "directory" in str(e.value)


def test_r47_r50_outputs(tmp_path):
    res = eft.run(eft.Record.read(ELCENTRO, to_s=0.2))
    out = tmp_path / "out.mcap"
    out.write_bytes(b"keep me")
    with pytest.raises(FileExistsError):
        res.to_mcap(out)
    assert out.read_bytes() == b"keep me"
    with pytest.raises(OSError, match="No space left on device"):
        res.to_mcap("/dev/full", overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap"]


def test_r56_divergence_and_r57_trip():
    rec = eft.Record.read(ELCENTRO, to_s=10.0)
    cfg = eft.Config.from_toml("[controller]\ncorrection_gain = 20.0\n[interlocks]\nenabled = false\n")
    with pytest.raises(eft.NumericalError, match=r"diverged at t = \d+\.\d{6} s: \w+ of index 0"):
        eft.run(rec, cfg)
    tight = eft.Config.from_toml("[interlocks]\nforce_n = 20000.0\n")
    with pytest.raises(eft.InterlockError) as trip:
        eft.run(eft.Record.read(ELCENTRO, to_s=4.0), tight, raise_on_trip=True)
    assert trip.value.limit == "force" and trip.value.threshold == 20000.0
