"""`eft config --schema` checked by an independent JSON Schema validator (jsonschema):
the documented default (`eft config --dump`, read with tomllib) and every preset section
validate; an unknown key, a wrong type and a misspelt section do not."""

import json
import os
import pathlib
import subprocess
import tomllib

import jsonschema
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
EFT = os.environ.get("EFT_BIN", str(ROOT / "target" / "release" / "eft"))


def eft(*args):
    return subprocess.run([EFT, *args], check=True, capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def validator():
    schema = json.loads(eft("config", "--schema"))
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_documented_default_validates(validator):
    default = tomllib.loads(eft("config", "--dump"))
    assert set(default) == {"specimen", "actuator", "valve", "controller", "sensors", "interlocks"}
    validator.validate(default)


def test_a_custom_building_with_hysteresis_validates(validator):
    cfg = tomllib.loads(
        """
[specimen]
preset = "custom"
masses_kg = [7940.0, 7940.0]
story_stiffness_n_per_m = [11.8e6, 11.8e6]
story_damping_n_s_per_m = [12.2e3, 12.2e3]
[[specimen.hysteresis]]
story = 0
law = "bilinear"
post_yield_ratio = 0.1
yield_drift_m = 0.01
[controller]
timing = "mixed"
prediction = true
"""
    )
    validator.validate(cfg)


@pytest.mark.parametrize(
    "bad, where",
    [
        ({"controller": {"rate": 4096.0}}, "rate"),
        ({"controller": {"rate_hz": "fast"}}, "rate_hz"),
        ({"contoller": {"rate_hz": 4096.0}}, "contoller"),
        ({"sensors": {"lvdt": {"bits": -1}}}, "bits"),
        ({"specimen": {"masses_kg": 7940.0}}, "masses_kg"),
        ({"controller": {"timing": "digtal"}}, "timing"),
        ({"controller": {"prediction": "models"}}, "prediction"),
    ],
)
def test_wrong_keys_and_types_fail_naming_them(validator, bad, where):
    errors = list(validator.iter_errors(bad))
    assert errors, bad
    assert any(where in (str(e.path) + e.message) for e in errors), [e.message for e in errors]


def test_every_key_carries_its_documentation(validator):
    docs = {}

    def walk(node, prefix):
        for name, prop in node.get("properties", {}).items():
            key = f"{prefix}.{name}" if prefix else name
            ref = prop.get("$ref", "").removeprefix("#/$defs/")
            target = validator.schema["$defs"].get(ref, {})
            if "properties" in target:
                walk(target, key)
            else:
                docs[key] = prop.get("description", "")

    walk(validator.schema, "")
    import eft as eft_py

    assert docs.keys() == eft_py.config_docs().keys()
    assert all(len(d) > 8 for d in docs.values()), [k for k, d in docs.items() if len(d) <= 8]
