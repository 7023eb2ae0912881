"""Shared scene builders: scenes are dicts checked by the same parser as TOML files."""
import copy
import json
import tomllib
from pathlib import Path

import jsonschema
import pytest

from ancf_opt.scene import parse_scene

LENGTH = 0.4
DIAMETER = 0.02
YOUNG = 40.0e6
NU = 0.4

# The shipped rolling-up problem (paper Section 6.1), solved in the VM with lambda > 0.
BASE = tomllib.loads((Path(__file__).resolve().parents[1] / "problems" / "rolling_up.toml")
                     .read_text())
for key in ("name", "description", "solver", "boundary"):
    BASE.pop(key, None)
BASE["cases"]["values"] = [0.5, 1.0, 2.0]


GOOD_TOML = """
name = "small"
[material]
youngs_modulus = 40.0e6
poissons_ratio = 0.4
[geometry]
length = 0.4
outer_diameter = 0.02
[mesh]
elements = 4
[[loads]]
kind = "moment"
node = "tip"
direction = [0.0, 1.0, 0.0]
magnitude = 1.0
unit = "pi*EI/L"
[cases]
parameter = "lambda"
values = [0.0, 0.5]
"""
"""A small forward scene as a TOML file would hold it (4 elements, two cases)."""


def scene_dict(**changes):
    """BASE with top-level tables replaced or updated: scene_dict(mesh={"elements": 8})."""
    data = copy.deepcopy(BASE)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key].update(value)
        else:
            data[key] = value
    return data


def first_and_rest(quick: int):
    """Two pytest params over the cases of a sweep: slice(0, quick), the first ``quick``
    cases, in the default run, and slice(quick, None), the rest, marked slow (the full
    set, ``-m "slow or not slow"``, runs every case once)."""
    return pytest.mark.parametrize("part", [
        pytest.param(slice(0, quick), id=f"first{quick}"),
        pytest.param(slice(quick, None), id="rest", marks=pytest.mark.slow)])


@pytest.fixture
def make_scene():
    def make(**changes):
        return parse_scene(scene_dict(**changes))
    return make


SCHEMA = json.loads((Path(__file__).resolve().parents[1] / "ancf_opt" / "result.schema.json")
                    .read_text())
CALIBRATION_SCHEMA = json.loads((Path(__file__).resolve().parents[1] / "ancf_opt"
                                 / "calibration.schema.json").read_text())


def validate_result(document: dict) -> None:
    """Raise if ``document`` does not follow the shipped result.json schema."""
    jsonschema.Draft202012Validator(SCHEMA).validate(document)


def validate_calibration(document: dict) -> None:
    """Raise if ``document`` does not follow the shipped calibration.json schema."""
    jsonschema.Draft202012Validator(CALIBRATION_SCHEMA).validate(document)


@pytest.fixture(autouse=True)
def every_result_json_follows_the_schema(monkeypatch):
    """Every result.json and calibration.json the CLI writes during the tests is
    validated before it is written."""
    import ancf_opt.output.files as output
    write = output.write_json_atomically

    def validated(path, document):
        if Path(path).name == "result.json":
            validate_result(document)
        elif Path(path).name == "calibration.json":
            validate_calibration(document)
        write(path, document)

    monkeypatch.setattr(output, "write_json_atomically", validated)


def solve_tip(data: dict):
    """The tip position (3,) [m] of a scene dict's first load case, solved (asserted to
    converge)."""
    from ancf_opt.scene import build_model, load_cases
    from ancf_opt.statics.forward import ForwardSolver
    scene = parse_scene(data)
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    assert result.converged, result.status
    return model.tip_position(result.nodal_coordinates)
