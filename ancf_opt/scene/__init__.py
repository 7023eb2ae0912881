"""Scene files (TOML): read and check once (:mod:`.read`, with :mod:`.table` for typed
keys, :mod:`.robot` for the robot's tables, :mod:`.actions` for loads, cables, targets
and the inverse problem), the checked records
(:mod:`.spec`), their keys (:mod:`.keys`, the scene reference), [[obstacles]]
(:mod:`.obstacles`), and the build of the model, its forward solver, load cases, target
shapes and inverse problem (:mod:`.build`).

Data flows one way: ``load_scene(path) -> Scene -> build_model / load_cases /
target_shapes / inverse_problem``. May import every layer below it (up to
:mod:`ancf_opt.inverse`).
"""
from .build import (average_bending_stiffness, build_model, inverse_problem, is_planar,
                    load_cases, reference_bending_stiffness, scene_solver, target_shapes)
from .read import load_scene, parse_scene, read_scene_file
from .spec import COORDINATE_NAMES, LOAD_UNITS, LoadCase, Scene, SceneError

__all__ = ["COORDINATE_NAMES", "LOAD_UNITS", "LoadCase", "Scene", "SceneError",
           "average_bending_stiffness", "build_model", "inverse_problem", "is_planar",
           "load_cases", "load_scene", "parse_scene", "read_scene_file",
           "reference_bending_stiffness", "scene_solver", "target_shapes"]
