"""The scene reference cannot drift: docs/scene-reference.md is generated from the key
table (scene/keys.py), which the reader reads its keys, defaults, ranges and choices
through, and which lists exactly the keys the reader reads."""
import copy
import re
import tomllib

import pytest
from pathlib import Path


from ancf_opt.scene import read as scene_module
from ancf_opt.scene import table as table_module
from ancf_opt.scene import SceneError, parse_scene
from ancf_opt.scene.keys import STUDY_KEYS, all_keys, scene_keys
from ancf_opt.scene.reference import reference_markdown

from conftest import scene_dict

ROOT = Path(__file__).resolve().parents[1]
TRAJECTORY = tomllib.loads((ROOT / "problems" / "inverse_trajectory.toml").read_text())


def every_key_scenes() -> list[dict]:
    """Scenes that between them use every key the reader knows."""
    forward = scene_dict(
        name="every_key", description="d",
        material={"youngs_modulus": 4e7, "poissons_ratio": 0.3, "density": 1200.0},
        geometry={"length": 0.4, "outer_diameter": [0.02, 0.01], "inner_diameter": 0.002,
                  "average_second_moment": "arithmetic"},
        mesh={"elements": 4, "planar": "auto", "nodes_at": [0.1]},
        base={"position": [0.0, 0.0, 0.0], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
        boundary={"clamp": [1], "fix": [{"node": 2, "coordinates": ["r_y"]}]},
        discs={"at": "nodes", "radius": 0.012, "mass": 0.0},
        elastic={"model": "structural", "axial_points": 3, "penalty_factor": 1e3},
        loads=[{"kind": "force", "element": 2, "xi": 0.5, "y": 0.0, "z": 0.0,
                "direction": [0, 0, 1], "magnitude": 0.01, "unit": "1", "frame": "body",
                "scaled": True, "name": "f"},
               {"kind": "moment", "node": "tip", "direction": [0, 1, 0], "magnitude": 0.1}],
        cables=[{"name": "A", "offset": 0.004, "offset_end": 0.003, "angle": 90.0,
                 "twist": 0.0, "termination": "tip", "guides": "nodes", "tension": 0.1,
                 "max_tension": 1.0, "scaled": True},
                {"name": "B", "offset": 0.004, "displacement": 1e-4, "stiffness": 1e4,
                 "in_bore": False}],
        cases={"parameter": "lambda", "values": [0.5]},
        markers=[{"name": "m", "at": 0.2, "offset": [0.0, 0.001, 0.0]}],
        targets=[{"tip": [0.3, 0.0, -0.2], "tip_direction": [1, 0, 0],
                  "intermediate_points": [], "parameterization": "arc_length", "name": "t"}],
        solver={"compile": False, "element": "auto", "method": "mip", "predictor": "tangent", "predictor_order": 1,
                "step_tolerance": 1e-9, "residual_tolerance": 1e-8, "path_tolerance": 1e-5,
                "initial_load_step": 0.5, "min_load_step": 1e-4,
                "max_step_iterations": 15, "grow_below": 8, "max_iterations": 2000,
                "time_limit_s": 120.0, "length_tolerance": 1e-12,
                "max_length_iterations": 50})
    continuum = scene_dict(elastic={"model": "continuum", "locking_remedy": "split_axial",
                                    "axial_points": 5, "radial_points": 3,
                                    "angular_points": 5, "moment_frame": "section",
                                    "section_integral": "auto", "in_plane_points": 2})
    inverse = copy.deepcopy(TRAJECTORY)
    inverse["inverse"] = {"actuated_nodes": [2, 4], "axis": [0, 1, 0], "frame": "body",
                          "lower": -0.1, "upper": 0.1, "compare_ism": False,
                          **{k.name.split(".")[1]: k.default for k in all_keys()
                             if k.name.startswith("inverse.") and k.meaning
                             and k.name.split(".")[1] not in
                             ("actuated_nodes", "axis", "frame", "max_moment", "lower",
                              "upper", "compare_ism")}}
    bounded = copy.deepcopy(TRAJECTORY)
    cable_actuated = copy.deepcopy(TRAJECTORY)
    cable_actuated["inverse"] = {"actuation": "cables"}
    cable_actuated["cables"] = [{"offset": 0.004, "max_tension": 10.0}]
    gravity = scene_dict(material={"density": 1200.0},
                         loads=[{"kind": "gravity", "direction": [0, 0, -1],
                                 "magnitude": 9.81}])
    obstacles = scene_dict(
        obstacles=[{"kind": "half-space", "name": "floor", "point": [0, 0, -0.5],
                    "normal": [0, 0, 1]},
                   {"kind": "sphere", "centre": [0.2, 0.0, 0.3], "radius": 0.05},
                   {"kind": "capsule", "start": [0.3, -0.1, 0.2], "end": [0.3, 0.1, 0.2],
                    "radius": 0.02},
                   {"kind": "box", "centre": [0.2, 0.0, -0.3], "size": [0.1, 0.1, 0.1],
                    "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}],
        solver={"contact_points": 4, "gap_tolerance": 1e-10})
    return [forward, continuum, inverse, bounded, gravity, cable_actuated, obstacles]


def read_keys() -> list[str]:
    """The keys the reader reads from the every-key scenes, as the table names them."""
    table_module.Table.read = []
    try:
        for data in every_key_scenes():
            parse_scene(data)
        return [re.sub(r"\[\d+\]", "[]", key) for key in table_module.Table.read]
    finally:
        table_module.Table.read = None


def test_the_reference_lists_exactly_the_keys_the_reader_reads():
    read = set(read_keys())
    listed = {key.name for key in scene_keys()}
    assert read - listed == set(), "read but not in scene/keys.py"
    assert listed - read == set(), "in scene/keys.py but never read"


def test_the_reader_takes_its_defaults_from_the_table():
    """An omitted key is the documented default (one copy: the table, or the settings
    field it is generated from)."""
    documented = {key.name: key.default for key in all_keys()}
    data = scene_dict(cables=[{"offset": 0.004, "tension": 0.1}])
    del data["cases"]
    scene = parse_scene(data)
    assert scene.sections[0].inner_radius == documented["geometry.inner_diameter"] / 2
    assert scene.average_second_moment == documented["geometry.average_second_moment"]
    assert list(scene.base_position) == documented["base.position"]
    assert list(scene.cases.values) == documented["cases.values"]
    assert scene.cables[0].cable.angle == documented["cables[].angle"]
    assert scene.cables[0].scaled is documented["cables[].scaled"]
    assert scene.elastic.axial_points == 3 and "3 (structural)" in \
        documented["elastic.axial_points"]
    for name, value in vars(scene.solver).items():
        assert value == documented[f"solver.{name}"], name


def test_the_reader_can_read_only_documented_keys_and_their_defaults_are_the_tables():
    table = table_module.Table({"offset": 0.001}, "cables[0]")
    with pytest.raises(KeyError, match=r"cables\[\].no_such_key: read by the scene reader "
                                       "but not in scene/keys.py"):
        table.get("no_such_key")
    with pytest.raises(TypeError, match=r"cables\[\].angle: its default is in "
                                        "scene/keys.py"):
        table.get("angle", 0.0)


def test_the_reference_page_is_generated_from_the_table():
    page = (ROOT / "docs" / "scene-reference.md").read_text()
    assert page == reference_markdown(), \
        "regenerate: python -m ancf_opt.scene.reference > docs/scene-reference.md"


def test_the_top_level_keys_the_reader_accepts_are_the_documented_tables():
    documented = {key.name.split(".")[0].split("[]")[0] for key in scene_keys()}
    assert set(scene_module.TOP_LEVEL_KEYS) == documented


def test_the_reference_lists_exactly_the_study_keys_the_study_reader_accepts():
    """The [study] keys were shown only by example (issue 22)."""
    from ancf_opt.study import SWEEPS, parse_study
    documented = {key.name.split(".", 1)[1] for key in STUDY_KEYS}
    accepted = set(SWEEPS) | {"required_actuation", "bisection_steps", "required_bounds"} | {
        f"workspace.{axis}" for axis in ("radius", "angle", "polar", "azimuth", "X", "Y",
                                         "Z")}
    assert documented == accepted
    data = copy.deepcopy(TRAJECTORY)
    data["study"] = {"max_moment": [0.05], "workspace": {"radius": [0.3, 0.39, 2],
                                                         "angle": [0.0, 30.0, 2]}}
    study = parse_study(data)   # the defaults the reader uses are the documented ones
    defaults = {key.name: key.default for key in STUDY_KEYS}
    assert study.required == defaults["study.required_actuation"]
    assert study.bisection_steps == defaults["study.bisection_steps"]
    data["study"]["no_such_key"] = [1]
    with pytest.raises(SceneError, match="study.no_such_key: unknown key"):
        parse_study(data)
