"""The abi3 manylinux wheel `scripts/test` builds (`scripts/wheel`) installs into a fresh
venv on a PATH without Rust, imports, and runs El Centro to the CLI's numbers."""

import json
import os
import pathlib
import subprocess
import sys
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
WHEELS = ROOT / "target" / "wheels"
ELCENTRO = str(ROOT / "records" / "elcentro.csv")


def the_wheel():
    found = sorted(WHEELS.glob("eft-*.whl"), key=lambda p: p.stat().st_mtime)
    assert found, f"no wheel in {WHEELS}: build it with scripts/wheel (scripts/test does)"
    return found[-1]


def test_the_wheel_is_abi3_manylinux_and_carries_the_stubs():
    wheel = the_wheel()
    # name-version-cp39-abi3-manylinux_X_Y_arch.whl (PEP 425 / PEP 600 tags)
    tags = wheel.stem.split("-")
    assert tags[2] == "cp39" and tags[3] == "abi3", wheel.name
    assert "manylinux" in tags[4], wheel.name
    names = zipfile.ZipFile(wheel).namelist()
    assert "eft/_eft.pyi" in names and "eft/py.typed" in names and "eft/__init__.py" in names
    assert any(n.startswith("eft/_eft") and n.endswith(".so") for n in names)


def test_the_wheel_installs_and_runs_in_a_fresh_venv_without_rust(tmp_path):
    wheel = the_wheel()
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    # No cargo or rustc on this PATH: the wheel must not build anything.
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    for var in ("PIP_INDEX_URL", "PIP_EXTRA_INDEX_URL", "PIP_CERT", "SSL_CERT_FILE", "PIP_CACHE_DIR"):
        if var in os.environ:
            env[var] = os.environ[var]
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    subprocess.run([*pip, "--only-binary", ":all:", str(wheel)], check=True, env=env)
    code = (
        "import json, eft; "
        f"r = eft.run(eft.Record.read({ELCENTRO!r})); "
        "print(json.dumps(r.summary['actuators'][0]))"
    )
    out = subprocess.run(
        [str(venv / "bin" / "python"), "-c", code], check=True, env=env, capture_output=True, text=True
    )
    got = json.loads(out.stdout)
    # The CLI (the other front end) on the same default: the same numbers to the bit.
    summary = tmp_path / "s.json"
    subprocess.run(
        [os.environ["EFT_BIN"], "run", "--single", "--record", ELCENTRO, "--no-mcap", "--summary", str(summary)],
        check=True,
        capture_output=True,
    )
    want = json.loads(summary.read_text())["runs"][0]["actuators"][0]
    assert got == want
