"""A study's plan: the sweeps, the designs they make, the workspace grid, all checked
once (:func:`parse_study`)."""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..element.kinematics import AXES
from ..scene import SceneError, parse_scene
from ..scene.table import Table

def _setter(table: str, field: str) -> Callable[[dict, Any], None]:
    def set_value(data: dict, value: Any) -> None:
        data.setdefault(table, {})[field] = value
    return set_value


def _cable_tables(data: dict) -> list[dict]:
    """The scene's [[cables]] entries, checked to be tables before a sweep changes them."""
    cables = data.get("cables", [])
    if not isinstance(cables, list) or not all(isinstance(c, dict) for c in cables):
        raise SceneError("cables: expected [[cables]] tables")
    return cables


def _every_cable(field: str) -> Callable[[dict, Any], None]:
    def set_value(data: dict, value: Any) -> None:
        for cable in _cable_tables(data):
            cable[field] = value
            if field == "offset":
                cable.pop("offset_end", None)
    return set_value


def _cable_count(data: dict, count: Any) -> None:
    """``count`` cables per segment (cables sharing a termination), equally spaced around
    the section from the segment's first cable, each a copy of that first cable."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise SceneError(f"study.cable_count: expected integers >= 1, got {count!r}")
    segments: dict[str, list[dict]] = {}
    for cable in _cable_tables(data):
        segments.setdefault(str(cable.get("termination", "tip")), []).append(cable)
    cables = []
    for s, members in enumerate(segments.values()):
        first = members[0]
        for k in range(count):
            cables.append({**first, "name": f"S{s + 1}-{k + 1}",
                           "angle": first.get("angle", 0.0) + 360.0 * k / count})
    data["cables"] = cables


OBSTACLE_POINTS = ("point", "centre", "start", "end")
"""The keys that place an [[obstacles]] entry: an obstacle shift moves them all."""


def _shift_obstacles(data: dict, shift: Any) -> None:
    """Every [[obstacles]] entry moved by ``shift`` (3 numbers [m] in the structure
    frame)."""
    if (not isinstance(shift, list) or len(shift) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in shift)):
        raise SceneError(f"study.obstacle_shift: expected lists of three numbers [m], got "
                         f"{shift!r}")
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list) or not all(isinstance(o, dict) for o in obstacles):
        raise SceneError("obstacles: expected [[obstacles]] tables")
    if not obstacles:
        raise SceneError("study.obstacle_shift: the scene has no [[obstacles]]")
    for obstacle in obstacles:
        for key in OBSTACLE_POINTS:
            if isinstance(obstacle.get(key), list) and len(obstacle[key]) == 3:
                obstacle[key] = [a + b for a, b in zip(obstacle[key], shift)]


SWEEPS: dict[str, Callable[[dict, Any], None]] = {
    "max_moment": _setter("inverse", "max_moment"),
    "actuated_nodes": _setter("inverse", "actuated_nodes"),
    "youngs_modulus": _setter("material", "youngs_modulus"),
    "outer_diameter": _setter("geometry", "outer_diameter"),
    "elements": _setter("mesh", "elements"),
    "max_tension": _every_cable("max_tension"),
    "cable_offset": _every_cable("offset"),
    "cable_count": _cable_count,
    "obstacle_shift": _shift_obstacles}
"""Sweepable parameters and how each changes the scene."""

STUDY_FILES = ("study.csv", "designs.csv", "study.json", "summary.png", "workspace.png",
               "tasks")
"""What a study writes into its output folder (the folder holds these and nothing else)."""

BOUND_KEYS = {"moments": "max_moment", "cables": "max_tension"}
"""The swept actuator bound of each actuation: the required-actuation task ignores it."""

COLUMNS = {"moments": ("required_bound_Nm", "peak_moment_per_node_Nm", "max_abs_moment_Nm"),
           "cables": ("required_bound_N", "peak_tension_per_cable_N", "max_tension_N")}
"""Result columns per actuation: required bound (the strongest actuator's), peak per
actuator, peak per target."""

REQUIRED_SCALE = "required_scale"
"""designs.csv column: the factor on the scene's bounds (study.required_bounds = "scaled")."""

REQUIRED_BOUNDS = "required_bound_per_actuator"
"""designs.csv column: every actuator's required bound [N m or N], in actuator order."""


@dataclass(frozen=True)
class Workspace:
    """A grid of tip targets [m]: ``cartesian`` along two structure axes of the plane of
    motion (first, second = (min, max, points)); ``polar`` about the base in that plane
    (first = distance [m], second = angle from the robot axis towards body -z [deg]); or
    ``cap``, a spherical cap in 3D (first = distance [m], second = polar angle from the
    robot axis [deg], third = azimuth from body y towards body z [deg])."""

    kind: str
    axes: tuple[int, int]
    first: tuple[float, float, int]
    second: tuple[float, float, int]
    third: tuple[float, float, int] | None = None

    @property
    def size(self) -> int:
        """The number of grid points."""
        return self.first[2] * self.second[2] * (self.third[2] if self.third else 1)

    def points(self, base: np.ndarray, rotation: np.ndarray) -> list[np.ndarray]:
        """Grid points (3,) in serpentine order, so each is next to the one before."""
        a = np.linspace(*self.first[:2], self.first[2])
        b = np.linspace(*self.second[:2], self.second[2])
        c = np.linspace(*self.third[:2], self.third[2]) if self.third else np.zeros(1)
        out = []
        for i, vc in enumerate(c):
            for j, vb in enumerate(b if i % 2 == 0 else b[::-1]):
                for va in (a if (i * len(b) + j) % 2 == 0 else a[::-1]):
                    out.append(self._point(base, rotation, va, vb, vc))
        return out

    def _point(self, base, rotation, va, vb, vc) -> np.ndarray:
        if self.kind == "cartesian":
            p = base.copy()
            p[self.axes[0]], p[self.axes[1]] = va, vb
            return p
        polar = math.radians(vb)
        if self.kind == "polar":
            return base + va * (math.cos(polar) * rotation[:, 0]
                                - math.sin(polar) * rotation[:, 2])
        azimuth = math.radians(vc)
        return base + va * (math.cos(polar) * rotation[:, 0] + math.sin(polar) * (
            math.cos(azimuth) * rotation[:, 1] + math.sin(azimuth) * rotation[:, 2]))


MAX_DESIGNS = 10_000
"""Designs a study may sweep (every one is a scene checked up front, then a task)."""

MAX_TARGET_SOLVES = 200_000
"""Designs x workspace grid points a study may hold: its rows are kept in memory and
written to study.csv (about 450 bytes a row) and study.json (about 700 bytes a row)."""


def _check_grid_size(designs: int, points: int) -> None:
    total = designs * points
    if total > MAX_TARGET_SOLVES:
        raise SceneError(
            f"study.workspace: {designs} design{'s' if designs > 1 else ''} x {points} grid "
            f"points = {total:.3g} target solves, more than {MAX_TARGET_SOLVES} (study.csv and "
            f"study.json would take about {total * 1150 / 1e9:.2g} GB, and every row is held "
            f"in memory); use fewer points or designs, or split the study")


@dataclass(frozen=True)
class Study:
    """A checked study: the base scene (dict), the designs and what to compute."""

    base: dict
    designs: tuple[dict, ...]
    workspace: Workspace
    required: bool
    bisection_steps: int
    name: str
    actuation: str = "moments"
    required_scaled: bool = False
    """Whether the required-actuation search scales the scene's own per-actuator bounds
    (study.required_bounds = "scaled") instead of searching one uniform bound."""

    @property
    def required_search(self) -> "RequiredSearch":
        return RequiredSearch(self.bisection_steps, self.required_scaled)


@dataclass(frozen=True)
class RequiredSearch:
    """How a required-actuation task searches: ``steps`` bisection steps, on one uniform
    bound or (``scaled``) on a factor of the scene's own per-actuator bounds."""

    steps: int
    scaled: bool = False


def design_id(design: dict) -> str:
    return hashlib.sha256(json.dumps(design, sort_keys=True).encode()).hexdigest()[:12]


def design_scene(base: dict, design: dict) -> dict:
    """The scene dict of one design: the base scene with the swept values set."""
    data = copy.deepcopy(base)
    data.pop("study", None)
    for key, value in design.items():
        SWEEPS[key](data, value)
    return data


def _as_written(message: str, base: dict, design: dict) -> str:
    """A design's scene error with its cable indices as the base scene numbers them:
    ``cable_count`` makes copies of each segment's first cable."""
    count = design.get("cable_count")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        return message   # no copies made (or the count itself is the error)
    segments: dict[str, int] = {}
    for index, cable in enumerate(_cable_tables(base)):
        segments.setdefault(str(cable.get("termination", "tip")), index)
    sources = [first for first in segments.values() for _ in range(count)]

    def source(match: re.Match) -> str:
        k = int(match.group(1))
        if k >= len(sources):
            return match.group(0)
        return f"cables[{sources[k]}] (copied by study.cable_count)"
    return re.sub(r"cables\[(\d+)\]", source, message)


SEARCH_KEYS = ("required_actuation", "bisection_steps", "required_bounds")
"""The [study] keys of the required-actuation search (the others are sweeps and the
workspace)."""

MAX_DESIGN_ERRORS = 10
"""Most invalid designs a study's error lists one by one."""


def parse_study(data: dict, name: str = "study") -> Study:
    """Check a study scene once: the base scene, every design's scene and the grid."""
    if "study" not in data:
        raise SceneError("study: a study scene needs a [study] table")
    if not isinstance(data["study"], dict):
        raise SceneError("study: expected a table")
    table = Table(data["study"], "study")
    required, steps = table.get("required_actuation"), table.get("bisection_steps")
    scaled = table.get("required_bounds") == "scaled"
    spec = {k: v for k, v in data["study"].items() if k not in SEARCH_KEYS}
    workspace_spec = spec.pop("workspace", None)
    sweeps = {}
    for key, values in spec.items():
        if key not in SWEEPS:
            raise SceneError(f"study.{key}: unknown key; sweepable: {', '.join(SWEEPS)}, "
                             f"and workspace, {', '.join(SEARCH_KEYS)}")
        if not isinstance(values, list) or not values:
            raise SceneError(f"study.{key}: expected a non-empty list of values to sweep")
        sweeps[key] = values
    count = math.prod(len(values) for values in sweeps.values())
    if count > MAX_DESIGNS:
        raise SceneError(f"study: {' x '.join(f'{len(v)} {k}' for k, v in sweeps.items())} "
                         f"= {count} designs, more than {MAX_DESIGNS} (each is a scene to "
                         f"check and a task to solve); sweep fewer values, or split the study")
    designs = tuple(dict(zip(sweeps, combo)) for combo in itertools.product(*sweeps.values()))
    cable_sweeps = {"max_tension", "cable_offset", "cable_count"} & set(sweeps)
    if cable_sweeps and not _cable_tables(data):
        raise SceneError(f"study.{sorted(cable_sweeps)[0]}: the scene has no [[cables]]")
    scenes, bad = [], {}
    # The required-actuation tasks search the bound from the scene's own: their scenes
    # (each design without its swept bound) are checked here too, before any solving.
    checked = list(designs)
    for design in designs if required else ():
        structure = {k: v for k, v in design.items() if k not in BOUND_KEYS.values()}
        if structure not in checked:
            checked.append(structure)
    for design in checked:
        try:
            scene = parse_scene(design_scene(data, design), name=name)
            if design in designs:
                scenes.append(scene)
        except SceneError as err:
            # Named as the user wrote it (a cable copied by cable_count by its source),
            # and once however many designs it breaks.
            bad.setdefault(_as_written(str(err), data, design), []).append(design)
    if bad:
        # Every distinct error at once, one line each: a user fixing a sweep should not
        # meet them one run at a time.
        shown = [f"study design {broken[0]}: {message}" if len(broken) == 1 else
                 f"study: {'every one' if len(broken) == len(checked) else len(broken)} of "
                 f"the {len(checked)} design scenes: {message}"
                 + ("" if any(b in designs for b in broken) else
                    " (a required-actuation search, which starts from the scene's own bound)")
                 for message, broken in list(bad.items())[:MAX_DESIGN_ERRORS]]
        if len(bad) > len(shown):
            shown.append(f"study: {len(bad) - len(shown)} more errors in the "
                         f"{len(checked)} design scenes")
        raise SceneError("\nerror: ".join(shown))
    scene = scenes[0]
    if scene.inverse is None:
        raise SceneError("inverse: a study needs an [inverse] table")
    if required and not scene.targets:
        raise SceneError("study.required_actuation: needs [[targets]]")
    if scaled and not required:
        raise SceneError("study.required_bounds: needs required_actuation = true")
    if scaled and not np.all(np.isfinite(np.concatenate([scene.inverse.lower,
                                                         scene.inverse.upper]))):
        raise SceneError(f"study.required_bounds: \"scaled\" scales the scene's own "
                         f"bounds, and an actuator has none (give every "
                         f"{'cable a max_tension' if scene.inverse.actuation == 'cables' else 'node a max_moment or lower/upper'})")
    workspace = _read_workspace(workspace_spec, scene) if workspace_spec is not None else None
    if workspace is not None:
        _check_grid_size(len(designs), workspace.size)
    if workspace is None and not required:
        raise SceneError("study: nothing to compute; give study.workspace or "
                         "required_actuation = true")
    bound = BOUND_KEYS[scene.inverse.actuation]
    if workspace is None and len(designs) > 1 and set(sweeps) == {bound}:
        warnings.warn(f"study: without study.workspace the {len(designs)} designs differ "
                      f"only in {bound}, which the required-actuation search does not use "
                      f"(it finds the bound): they share one task and one answer",
                      RuntimeWarning, stacklevel=2)
    # The scene's name rules (a folder-safe name, or the file's stem made one) name the
    # default output folder: a stem such as ".." must not become "results/..".
    return Study(data, designs, workspace, required, steps, scene.name,
                 scene.inverse.actuation, scaled)


def _read_range(values: Any, key: str) -> tuple[float, float, int]:
    if (not isinstance(values, list) or len(values) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in values)
            or not isinstance(values[2], int) or values[2] < 1 or values[0] > values[1]):
        raise SceneError(f"{key}: expected [min, max, points >= 1]")
    return float(values[0]), float(values[1]), int(values[2])


def _read_workspace(spec: Any, scene) -> Workspace:
    if isinstance(spec, dict) and set(spec) == {"radius", "polar", "azimuth"}:
        radius = _read_range(spec["radius"], "study.workspace.radius")
        if radius[0] <= 0 or radius[1] > scene.length:
            raise SceneError(f"study.workspace.radius: must lie in (0, L = {scene.length:g}] m")
        return Workspace("cap", (0, 0), radius,
                         _read_range(spec["polar"], "study.workspace.polar"),
                         _read_range(spec["azimuth"], "study.workspace.azimuth"))
    if isinstance(spec, dict) and set(spec) == {"radius", "angle"}:
        radius = _read_range(spec["radius"], "study.workspace.radius")
        if radius[0] <= 0 or radius[1] > scene.length:
            raise SceneError(f"study.workspace.radius: must lie in (0, L = {scene.length:g}] m")
        return Workspace("polar", (0, 0), radius,
                         _read_range(spec["angle"], "study.workspace.angle"))
    normal = int(np.argmax(np.abs(np.array(scene.base_rotation)[:, 1])))
    in_plane = [a for k, a in enumerate(AXES) if k != normal]
    if not isinstance(spec, dict) or sorted(spec) != in_plane:
        raise SceneError(f"study.workspace: give radius = [m, m, n] and angle = [deg, deg, n], "
                         f"the plane's axes {' and '.join(in_plane)} = [m, m, n], or in 3D "
                         f"radius, polar and azimuth = [deg, deg, n]")
    first, second = (_read_range(spec[a], f"study.workspace.{a}") for a in in_plane)
    return Workspace("cartesian", tuple(AXES.index(a) for a in in_plane), first, second)


