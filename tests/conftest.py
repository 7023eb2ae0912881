"""Shared scene builders: scenes are dicts checked by the same parser as TOML files."""
import copy

import pytest

from ancf_opt.scene import parse_scene

LENGTH = 0.4
DIAMETER = 0.02
YOUNG = 40.0e6
NU = 0.4

BASE = {
    "material": {"youngs_modulus": YOUNG, "poissons_ratio": NU, "density": 1200.0},
    "geometry": {"length": LENGTH, "outer_diameter": DIAMETER},
    "mesh": {"elements": 16},
    "elastic": {"model": "structural"},
    "loads": [{"kind": "moment", "node": "tip", "direction": [0.0, 1.0, 0.0],
               "magnitude": 1.0, "unit": "pi*EI/L"}],
    "cases": {"parameter": "lambda", "values": [0.5, 1.0, 2.0]},
}


def scene_dict(**changes):
    """BASE with top-level tables replaced or updated: scene_dict(mesh={"elements": 8})."""
    data = copy.deepcopy(BASE)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key].update(value)
        else:
            data[key] = value
    return data


@pytest.fixture
def make_scene():
    def make(**changes):
        return parse_scene(scene_dict(**changes))
    return make
