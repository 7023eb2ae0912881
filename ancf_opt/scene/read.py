"""Reading a scene: TOML to a checked :class:`.Scene`, every error naming its key.

``read_scene_file(path) -> dict`` (the TOML document), ``parse_scene(dict) -> Scene``
(all checks happen here, once), ``load_scene(path) -> Scene`` (both).
"""
from __future__ import annotations

import math
import os
import re
import stat
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from ..cables import CHANNEL_POINTS, Cable
from ..cross_section import AVERAGE_SECOND_MOMENTS, CircularSection
from ..elastic import LOCKING_REMEDIES, ContinuumModel, ElasticModel, StructuralModel
from ..settings import ForwardSettings
from ..inverse import ActuatorBounds, InverseSettings
from ..loads import MOMENT_FRAMES, unit_direction
from ..material import Material
from ..target import PARAMETERIZATIONS, TargetError, TipTarget, control_points
from .build import is_planar, load_cases
from .spec import (COORDINATE_NAMES, LOAD_UNITS, CableSpec, CaseSpec, InverseSpec, LoadSpec,
                   Scene, SceneError)

LIMITS = {"geometry.length": (1e-4, 1e2, "m"),
          "geometry.outer_diameter": (1e-6, 10.0, "m"),
          "geometry.inner_diameter": (0.0, 10.0, "m"),
          "mesh.elements": (1, 1000, "")}
"""Accepted ranges [low, high] of the scene's physical numbers: beyond them the robot is
not a slender body of this toolkit's kind, or its numbers overflow in double precision
(a 1e300 m diameter, a 1e-300 m length). mesh.elements is capped so that a scene cannot
ask for gigabytes of compiled code."""

MAX_COORDINATE = 1e6
"""Largest position coordinate [m] of a base, tip target or via-point."""

MAX_LOAD = 1e12
"""Largest load vector component [N, N m, m/s^2] a scene may produce (loads beyond it
overflow the residual's squares)."""

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
"""A scene name: it becomes a folder name under results/, so no separators, no '..',
no leading dot, at most 100 characters."""

CONTINUUM_MAX_POISSON = 0.49
"""The largest Poisson's ratio at which the continuum element is measured (`bench
forward`, the continuum table across Poisson's ratios: with the section's in-plane
strains on their 2-point rule it converges at second order at every nu up to 0.49, 8.5e-3
L from its director-rod limit at 16 elements and 8.6e-4 L at 32, rolling-up lambda = 1).
Before that rule it locked on coarse meshes above 0.4 (5.6e-2 L at 16 elements, 0.49)."""


# -- reading helpers ------------------------------------------------------------------
class _Table:
    """A TOML table that hands out keys once and complains about the ones left over."""

    read: list | None = None
    """When a list: every (key, default, kind) handed out is appended (the tests compare
    them with :mod:`.keys`, the scene reference's table)."""

    def __init__(self, data: Any, path: str):
        if not isinstance(data, dict):
            raise SceneError(f"{path}: expected a table")
        self.data, self.path, self.used = data, path, set()

    def _key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def get(self, key: str, default: Any = ..., kind: str = "any") -> Any:
        self.used.add(key)
        if _Table.read is not None:
            _Table.read.append((self._key(key), default, kind))
        if key not in self.data:
            if default is ...:
                raise SceneError(f"{self._key(key)}: missing required key")
            return default
        return _check_type(self.data[key], kind, self._key(key))

    def table(self, key: str, required: bool = False) -> "_Table":
        self.used.add(key)
        if key not in self.data:
            if required:
                raise SceneError(f"{self._key(key)}: missing required table")
            return _Table({}, self._key(key))
        return _Table(self.data[key], self._key(key))

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise SceneError(f"{self._key(unknown[0])}: unknown key"
                             + (f" (also {', '.join(unknown[1:])})" if len(unknown) > 1 else ""))


def _check_type(value: Any, kind: str, key: str) -> Any:
    if kind == "number":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise SceneError(f"{key}: must be finite, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{key}: expected an integer, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise SceneError(f"{key}: expected a string, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"{key}: expected true or false, got {value!r}")
        return value
    if kind == "point":
        point = _check_type(value, "vector", key)
        if max(abs(v) for v in point) > MAX_COORDINATE:
            raise SceneError(f"{key}: coordinates beyond {MAX_COORDINATE:g} m, got {value!r}")
        return point
    if kind == "vector":
        if (not isinstance(value, list) or len(value) != 3
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
                or not all(math.isfinite(v) for v in value)):
            raise SceneError(f"{key}: expected three finite numbers, got {value!r}")
        return tuple(float(v) for v in value)
    return value


def _in_range(value: float, key: str) -> float:
    """value within LIMITS[key], else SceneError naming the key and the range."""
    low, high, unit = LIMITS[key]
    if not low <= value <= high:
        raise SceneError(f"{key}: must lie in [{low:g}, {high:g}] {unit}".rstrip()
                         + f", got {value:g}")
    return value


def _direction(value: Any, key: str) -> tuple[float, float, float]:
    """A direction of any finite size as the unit vector along it."""
    vector = _check_type(value, "vector", key)
    try:
        return tuple(unit_direction(vector).tolist())
    except ValueError as err:
        raise SceneError(f"{key}: {err}") from None


def _per_element(value: Any, n: int, key: str) -> list[float]:
    """A number for every element, or a list repeated along the mesh as a pattern."""
    if isinstance(value, list):
        values = [_check_type(v, "number", f"{key}[{i}]") for i, v in enumerate(value)]
        if not values or n % len(values):
            raise SceneError(f"{key}: a list is a pattern repeated along the mesh, so its "
                             f"length ({len(values)}) must divide mesh.elements ({n})")
        return values * (n // len(values))
    return [_check_type(value, "number", key)] * n


# -- the sections of a scene ------------------------------------------------------------
def _read_material(t: _Table) -> Material:
    try:
        material = Material(youngs_modulus=t.get("youngs_modulus", kind="number"),
                            poissons_ratio=t.get("poissons_ratio", kind="number"),
                            density=t.get("density", 0.0, kind="number"))
    except ValueError as err:
        raise SceneError(str(err)) from None
    t.finish()
    return material


def _read_sections(t: _Table, n: int) -> tuple[float, tuple[CircularSection, ...], str]:
    length = _in_range(t.get("length", kind="number"), "geometry.length")
    outer = [_in_range(v, "geometry.outer_diameter")
             for v in _per_element(t.get("outer_diameter"), n, "geometry.outer_diameter")]
    inner = [_in_range(v, "geometry.inner_diameter")
             for v in _per_element(t.get("inner_diameter", 0.0), n, "geometry.inner_diameter")]
    average = t.get("average_second_moment", "mean_diameter", kind="str")
    if average not in AVERAGE_SECOND_MOMENTS:
        raise SceneError(f"geometry.average_second_moment: unknown {average!r}; choose one "
                         f"of {', '.join(AVERAGE_SECOND_MOMENTS)}")
    t.finish()
    sections = []
    for j, (do, di) in enumerate(zip(outer, inner)):
        try:
            sections.append(CircularSection(do, di))
        except ValueError as err:
            raise SceneError(f"geometry (element {j + 1}): {err}") from None
    return length, tuple(sections), average


def _read_base(t: _Table):
    position = t.get("position", (0.0, 0.0, 0.0), kind="point")
    rotation = t.get("rotation", [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    t.finish()
    try:
        a = np.array(rotation, dtype=float)
    except (TypeError, ValueError):
        raise SceneError("base.rotation: expected a 3 x 3 matrix of numbers") from None
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise SceneError("base.rotation: expected a 3 x 3 matrix of numbers")
    # Entries beyond 1 cannot be a rotation's (and would overflow the products below).
    if np.max(np.abs(a)) > 1.0 + 1e-9 or not (
            np.allclose(a.T @ a, np.eye(3), atol=1e-9) and np.linalg.det(a) > 0):
        raise SceneError("base.rotation: must be a rotation (orthonormal, det = +1); its "
                         "columns are the body axes in the structure frame (A_o, Eq. 2)")
    return position, tuple(tuple(row) for row in a.tolist())


def _read_boundary(t: _Table, n_nodes: int):
    clamped = t.get("clamp", [1])
    if not isinstance(clamped, list) or not all(isinstance(k, int) and not isinstance(k, bool)
                                                for k in clamped):
        raise SceneError("boundary.clamp: expected a list of node numbers")
    fixed = []
    for i, entry in enumerate(t.get("fix", [])):
        ft = _Table(entry, f"boundary.fix[{i}]")
        node = ft.get("node", kind="int")
        names = ft.get("coordinates")
        ft.finish()
        if not isinstance(names, list) or not names:
            raise SceneError(f"boundary.fix[{i}].coordinates: expected a list such as "
                             f"['r', 'r_x']")
        for name in names:
            if name not in COORDINATE_NAMES:
                raise SceneError(f"boundary.fix[{i}].coordinates: unknown {name!r}; use "
                                 f"{', '.join(COORDINATE_NAMES)}")
            fixed.append((node, name))
    t.finish()
    for node in list(clamped) + [nd for nd, _ in fixed]:
        if not 1 <= node <= n_nodes:
            raise SceneError(f"boundary: node {node} does not exist (nodes 1..{n_nodes})")
    if not clamped and not fixed:
        raise SceneError("boundary: nothing is fixed, the robot would float freely")
    return tuple(clamped), tuple(fixed)


def _read_elastic(t: _Table) -> ElasticModel:
    try:
        model = _elastic_model(t)
    except ValueError as err:   # a model's own range checks name their elastic.* key
        raise SceneError(str(err)) from None
    t.finish()
    return model


def _elastic_model(t: _Table) -> ElasticModel:
    kind = t.get("model", "structural", kind="str")
    if kind == "structural":
        model = StructuralModel(axial_points=t.get("axial_points", 3, kind="int"),
                                penalty_factor=t.get("penalty_factor", 1e3, kind="number"))
    elif kind == "continuum":
        remedy = t.get("locking_remedy", "fibre_stretch", kind="str")
        if remedy not in LOCKING_REMEDIES:
            raise SceneError(f"elastic.locking_remedy: unknown {remedy!r}; choose one of "
                             f"{', '.join(LOCKING_REMEDIES)}")
        frame = t.get("moment_frame", "section", kind="str")
        if frame not in MOMENT_FRAMES:
            raise SceneError(f"elastic.moment_frame: unknown {frame!r}; choose one of "
                             f"{', '.join(MOMENT_FRAMES)}")
        model = ContinuumModel(locking_remedy=remedy,
                               axial_points=t.get("axial_points", 5, kind="int"),
                               radial_points=t.get("radial_points", 3, kind="int"),
                               angular_points=t.get("angular_points", 5, kind="int"),
                               moment_frame=frame,
                               in_plane_points=t.get("in_plane_points", None, kind="int"))
    else:
        raise SceneError(f"elastic.model: unknown {kind!r}; choose structural or continuum")
    return model


def _node_number(raw: Any, key: str, first: int, last: int) -> int:
    """A node number in first..last, or the tip (``"tip"`` = last)."""
    if raw == "tip":
        return last
    if not isinstance(raw, int) or isinstance(raw, bool):
        raise SceneError(f"{key}: expected a node number or 'tip', got {raw!r}")
    if not first <= raw <= last:
        raise SceneError(f"{key}: node {raw} does not exist (nodes {first}..{last})")
    return raw


def _read_load(t: _Table, index: int, n_elements: int) -> LoadSpec:
    key = f"loads[{index}]"
    kind = t.get("kind", kind="str")
    if kind not in ("force", "moment", "gravity"):
        raise SceneError(f"{key}.kind: unknown {kind!r}; choose force, moment or gravity")
    direction = _direction(t.get("direction"), f"{key}.direction")
    magnitude = t.get("magnitude", kind="number")
    unit = t.get("unit", "1", kind="str")
    if unit not in LOAD_UNITS:
        raise SceneError(f"{key}.unit: unknown {unit!r}; choose one of {', '.join(LOAD_UNITS)}")
    frame = t.get("frame", "body", kind="str")
    frames = LOAD_FRAMES if kind == "force" else LOAD_FRAMES[:2]
    if frame not in frames:
        raise SceneError(f"{key}.frame: choose {', '.join(frames)}"
                         + (" (section: forces only)" if frame == "section" else "")
                         + f", got {frame!r}")
    node = element = None
    xi = y = z = 0.0
    if kind != "gravity":
        raw_node = t.get("node", None)
        if raw_node is not None:
            node = _node_number(raw_node, f"{key}.node", 1, n_elements + 1)
        else:
            element = t.get("element", kind="int")
            if not 1 <= element <= n_elements:
                raise SceneError(f"{key}.element: element {element} does not exist "
                                 f"(elements 1..{n_elements})")
            xi = t.get("xi", 0.0, kind="number")
            if not 0 <= xi <= 1:
                raise SceneError(f"{key}.xi: must lie in [0, 1], got {xi}")
        if kind == "force":
            y = t.get("y", 0.0, kind="number")
            z = t.get("z", 0.0, kind="number")
    scaled = t.get("scaled", kind != "gravity", kind="bool")
    name = t.get("name", f"{kind} {index + 1}", kind="str")
    t.finish()
    return LoadSpec(kind, direction, magnitude, unit, frame, node, element, xi, y, z, scaled, name)


def _read_cases(t: _Table) -> CaseSpec:
    parameter = t.get("parameter", "scale", kind="str")
    values = t.get("values", [1.0])
    if not isinstance(values, list) or not values:
        raise SceneError("cases.values: expected a non-empty list of numbers")
    values = tuple(_check_type(v, "number", f"cases.values[{i}]") for i, v in enumerate(values))
    t.finish()
    return CaseSpec(parameter, values)


def _read_cable(t: _Table, index: int, length: float,
                sections: tuple[CircularSection, ...], cable_actuated: bool) -> CableSpec:
    """One [[cables]] entry, checked against the mesh and the sections it runs through."""
    key = f"cables[{index}]"
    n = len(sections)
    name = t.get("name", f"cable {index + 1}", kind="str")
    offset = t.get("offset", kind="number")
    offset_end = t.get("offset_end", offset, kind="number")
    angle_deg = t.get("angle", 0.0, kind="number")
    if not abs(angle_deg) <= MAX_CABLE_ANGLE:
        raise SceneError(f"{key}.angle: {angle_deg:g} deg; give the place in the section "
                         f"within +-{MAX_CABLE_ANGLE:g} deg")
    twist_deg = t.get("twist", 0.0, kind="number")
    max_twist = MAX_TURN_PER_ELEMENT * n / length
    if not abs(twist_deg) <= max_twist:
        raise SceneError(f"{key}.twist: {twist_deg:g} deg/m is more than one turn per element "
                         f"length ({max_twist:g} deg/m on this mesh), which the channel's "
                         f"{CHANNEL_POINTS} Gauss points per element cannot follow")
    angle, twist = math.radians(angle_deg), math.radians(twist_deg)
    node = _node_number(t.get("termination", "tip"), f"{key}.termination", 2, n + 1)
    termination = length * (node - 1) / n
    raw_guides = t.get("guides", "nodes")
    if raw_guides == "nodes":
        guides = tuple(length * k / n for k in range(1, node))
    elif raw_guides == "channel":
        guides = "channel"
    elif isinstance(raw_guides, list):
        if not raw_guides:
            raise SceneError(f"{key}.guides: a cable needs at least one guide; give arc "
                             f"positions [m], \"nodes\" or \"channel\"")
        values = [_check_type(v, "number", f"{key}.guides[{i}]")
                  for i, v in enumerate(raw_guides)]
        if any(not 0 < v <= termination * (1 + 1e-12) for v in values) or \
                any(b <= a for a, b in zip(values, values[1:])):
            raise SceneError(f"{key}.guides: arc positions must increase within (0, "
                             f"{termination:g}] m (the termination)")
        # The termination is the cable's last guide, whether listed or not.
        guides = tuple(values[:-1]) + (termination,) if math.isclose(
            values[-1], termination, rel_tol=1e-12) else tuple(values) + (termination,)
    else:
        raise SceneError(f"{key}.guides: expected \"nodes\", \"channel\" or a list of arc "
                         f"positions [m], got {raw_guides!r}")
    tension = t.get("tension", None, kind="number")
    if cable_actuated and tension is not None:
        raise SceneError(f"{key}.tension: the tensions are the unknowns when "
                         f"inverse.actuation = \"cables\"; remove it")
    if not cable_actuated and tension is None:
        raise SceneError(f"{key}.tension: missing required key (the cable's tension [N])")
    if tension is not None and not (0 <= tension <= MAX_LOAD):
        raise SceneError(f"{key}.tension: a cable can only pull: 0 <= tension <= "
                         f"{MAX_LOAD:g} N, got {tension:g}")
    max_tension = t.get("max_tension", math.inf if not cable_actuated else ..., kind="number")
    if not max_tension > 0 or (cable_actuated and not math.isfinite(max_tension)) \
            or (math.isfinite(max_tension) and max_tension > MAX_LOAD):
        raise SceneError(f"{key}.max_tension: must be a finite number in (0, {MAX_LOAD:g}] N, "
                         f"got {max_tension:g}")
    if tension is not None and tension > max_tension:
        raise SceneError(f"{key}.tension: {tension:g} N exceeds max_tension = "
                         f"{max_tension:g} N")
    scaled = t.get("scaled", True, kind="bool")
    t.finish()
    try:
        cable = Cable(offset=offset, termination=termination, angle=angle, twist=twist,
                      offset_end=offset_end, guides=guides, name=name)
    except ValueError as err:
        raise SceneError(f"{key}: {err}") from None
    _check_cable_inside(cable, sections, length, key)
    return CableSpec(cable, tension, scaled, max_tension)


def _check_cable_inside(cable: Cable, sections: tuple[CircularSection, ...], length: float,
                        key: str) -> None:
    """The cable's offset within every section it runs through (the offset is linear in
    s, so the ends of each element's stretch decide)."""
    n = len(sections)
    for j, section in enumerate(sections):
        start = length * j / n
        if start >= cable.termination * (1 - 1e-12):
            break
        for s in (start, min(length * (j + 1) / n, cable.termination)):
            rho = float(cable.radius(s))
            which = "offset_end" if s > 0.5 * cable.termination else "offset"
            if rho < 0 or rho >= section.outer_radius:
                raise SceneError(f"{key}.{which}: the cable runs {rho:g} m off the centre line "
                                 f"at s = {s:g} m, outside the section of element {j + 1} "
                                 f"(outer radius {section.outer_radius:g} m)")
            if section.inner_radius > 0 and rho <= section.inner_radius:
                raise SceneError(f"{key}.{which}: the cable runs {rho:g} m off the centre line "
                                 f"at s = {s:g} m, inside the bore of element {j + 1} "
                                 f"(inner radius {section.inner_radius:g} m)")


def _read_targets(raw: Any, base, rotation, length: float) -> tuple[TipTarget, ...]:
    """[[targets]] entries; each is checked against the tip-target rule here, once."""
    if not isinstance(raw, list):
        raise SceneError("targets: expected [[targets]] entries")
    targets = []
    for i, entry in enumerate(raw):
        key = f"targets[{i}]"
        t = _Table(entry, key)
        tip = t.get("tip", kind="point")
        direction = t.get("tip_direction", None)
        if direction is not None:
            direction = _direction(direction, f"{key}.tip_direction")
        via = t.get("intermediate_points", [])
        if not isinstance(via, list):
            raise SceneError(f"{key}.intermediate_points: expected a list of points")
        via = tuple(_check_type(p, "point", f"{key}.intermediate_points[{k}]")
                    for k, p in enumerate(via))
        parameterization = t.get("parameterization", "arc_length", kind="str")
        if parameterization not in PARAMETERIZATIONS:
            raise SceneError(f"{key}.parameterization: unknown {parameterization!r}; choose "
                             f"one of {', '.join(PARAMETERIZATIONS)}")
        target = TipTarget(tip, direction, via, t.get("name", f"target {i + 1}", kind="str"),
                           parameterization)
        t.finish()
        try:
            control_points(target, np.array(base), np.array(rotation), length)
        except TargetError as err:
            raise SceneError(f"{key}.tip: {err}") from None
        targets.append(target)
    return tuple(targets)


def _bounds(value: Any, n: int, key: str) -> tuple[float, ...]:
    if isinstance(value, list):
        if len(value) != n:
            raise SceneError(f"{key}: expected one bound per actuated node ({n}), "
                             f"got {len(value)}")
        return tuple(_check_type(v, "number", f"{key}[{i}]") for i, v in enumerate(value))
    return (_check_type(value, "number", key),) * n


def _read_inverse(t: _Table, n_elements: int, cables: tuple[CableSpec, ...]) -> InverseSpec:
    actuation = _actuation_choice(t.data)
    t.get("actuation", "moments", kind="str")
    if actuation == "cables":
        if not cables:
            raise SceneError("inverse.actuation: \"cables\" needs [[cables]] entries")
        nodes, axes, frame = (), (), "body"
        lower = (0.0,) * len(cables)
        upper = tuple(c.max_tension for c in cables)
    else:
        nodes, axes, frame, lower, upper = _read_moment_actuation(t, n_elements)
    kinds = {"str": "str", "float": "number", "int": "int", "bool": "bool",
             "Method": "str", "Formulation": "str"}
    kwargs = {f.name: t.get(f.name, kind=kinds.get(f.type, "str"))
              for f in fields(InverseSettings) if f.name in t.data}
    compare = t.get("compare_ism", actuation == "moments", kind="bool")
    t.finish()
    try:
        settings = InverseSettings(**kwargs)
    except ValueError as err:
        raise SceneError(str(err)) from None
    return InverseSpec(actuation, tuple(nodes), axes, frame, lower, upper, settings, compare)


def _actuation_choice(inverse: Any) -> str | None:
    """inverse.actuation (None without an [inverse] table), checked: the cables of a scene
    are read by what it says."""
    if not isinstance(inverse, dict):
        return None
    actuation = inverse.get("actuation", "moments")
    if actuation not in ACTUATIONS:
        raise SceneError(f"inverse.actuation: choose {' or '.join(ACTUATIONS)}, got "
                         f"{actuation!r}")
    return actuation


def _read_moment_actuation(t: _Table, n_elements: int):
    """(nodes, axes, frame, lower, upper) of moment actuation."""
    nodes = t.get("actuated_nodes")
    if (not isinstance(nodes, list) or not nodes
            or not all(isinstance(k, int) and not isinstance(k, bool) for k in nodes)):
        raise SceneError("inverse.actuated_nodes: expected a list of node numbers")
    for node in nodes:
        if not 2 <= node <= n_elements + 1:
            raise SceneError(f"inverse.actuated_nodes: node {node} is not a free node "
                             f"(2..{n_elements + 1})")
    raw_axis = t.get("axis", [0.0, 1.0, 0.0])
    if isinstance(raw_axis, list) and raw_axis and all(isinstance(a, list) for a in raw_axis):
        if len(raw_axis) != len(nodes):
            raise SceneError(f"inverse.axis: give one axis for all nodes or one per actuated "
                             f"node ({len(nodes)}), got {len(raw_axis)}")
        axes = tuple(_direction(a, f"inverse.axis[{k}]") for k, a in enumerate(raw_axis))
    else:
        axes = (_direction(raw_axis, "inverse.axis"),) * len(nodes)
    frame = t.get("frame", "body", kind="str")
    if frame not in ("body", "structure"):
        raise SceneError(f"inverse.frame: choose body or structure, got {frame!r}")
    n = len(nodes)
    if "max_moment" in t.data:
        if "lower" in t.data or "upper" in t.data:
            raise SceneError("inverse.max_moment: give either max_moment or lower/upper")
        limit = _bounds(t.get("max_moment"), n, "inverse.max_moment")
        if any(not v > 0 for v in limit):
            raise SceneError("inverse.max_moment: must be > 0 N m")
        lower, upper = tuple(-v for v in limit), limit
    else:
        lower = _bounds(t.get("lower", -math.inf), n, "inverse.lower")
        upper = _bounds(t.get("upper", math.inf), n, "inverse.upper")
    try:
        ActuatorBounds(lower, upper)   # the bounds' own check, named by actuator
    except ValueError as err:
        raise SceneError(str(err)) from None
    return tuple(nodes), axes, frame, lower, upper


_SETTING_KINDS = {"str": "str", "float": "number", "int": "int", "Method": "str", "Predictor": "str",
                 "Element": "str"}


def _read_solver(t: _Table) -> tuple[ForwardSettings, bool]:
    kwargs = {f.name: t.get(f.name, kind=_SETTING_KINDS[f.type])
              for f in fields(ForwardSettings) if f.name in t.data}
    compile_functions = t.get("compile", False, kind="bool")
    t.finish()
    try:
        return ForwardSettings(**kwargs), compile_functions
    except ValueError as err:
        raise SceneError(str(err)) from None


TOP_LEVEL_KEYS = ("name", "description", "material", "mesh", "geometry", "base", "boundary",
                  "elastic", "loads", "cables", "cases", "targets", "solver", "inverse")
"""The tables and keys a scene may hold at its top level."""

ACTUATIONS = ("moments", "cables")
"""The choices of inverse.actuation."""

LOAD_FRAMES = ("body", "structure", "section")
"""The frames of a load's direction: the base's body frame, the structure frame, or (a
force only) the deformed section's frame (t, n2, n3): a force that follows the section."""


def parse_scene(data: dict, name: str = "scene", source: str = "") -> Scene:
    """Check a scene given as a TOML-like dict; raises SceneError naming the bad key.
    The keys a user wrote are checked before what their values imply: a misspelt table
    or choice is named, not the key its misreading would then miss."""
    top = _Table(data, "")
    if "study" in data:
        raise SceneError("study: this is a design study scene; run `ancf-opt study SCENE`")
    unknown = sorted(set(data) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise SceneError(f"{unknown[0]}: unknown key" + (
            f" (also {', '.join(unknown[1:])})" if len(unknown) > 1 else "")
            + "; a scene's tables and keys: " + ", ".join(TOP_LEVEL_KEYS))
    actuation = _actuation_choice(data.get("inverse"))
    if "name" in data:
        scene_name = top.get("name", kind="str")
        if not NAME_PATTERN.fullmatch(scene_name):
            raise SceneError(f"name: {scene_name[:40]!r} cannot name a results folder; use "
                             f"1-100 letters, digits, '.', '_' or '-', starting with a "
                             f"letter or digit")
    else:   # the file's stem, made folder-safe
        scene_name = re.sub(r"[^A-Za-z0-9._-]", "_", name)[:100].lstrip(".") or "scene"
    top.get("description", "", kind="str")
    material = _read_material(top.table("material", required=True))
    mesh = top.table("mesh", required=True)
    n_elements = int(_in_range(mesh.get("elements", kind="int"), "mesh.elements"))
    planar = mesh.get("planar", "auto")
    if planar not in ("auto", True, False):
        raise SceneError(f"mesh.planar: choose \"auto\", true or false, got {planar!r}")
    mesh.finish()
    length, sections, average = _read_sections(top.table("geometry", required=True),
                                               n_elements)
    base_position, base_rotation = _read_base(top.table("base"))
    clamped, fixed = _read_boundary(top.table("boundary"), n_elements + 1)
    elastic = _read_elastic(top.table("elastic"))
    if isinstance(elastic, ContinuumModel) and material.poissons_ratio > CONTINUUM_MAX_POISSON:
        raise SceneError(
            f"material.poissons_ratio: the continuum model is measured up to nu = "
            f"{CONTINUUM_MAX_POISSON:g} (it converges there; beyond, a nearly incompressible "
            f"section locks on coarse meshes); use elastic.model = \"structural\" for nu = "
            f"{material.poissons_ratio:g}")
    raw_loads = top.get("loads", [])
    raw_cables = top.get("cables", [])
    if not isinstance(raw_cables, list):
        raise SceneError("cables: expected [[cables]] entries")
    if not isinstance(raw_loads, list) or not (raw_loads or raw_cables or top.data.get("targets")):
        raise SceneError("loads: at least one [[loads]] (or [[cables]] or [[targets]]) entry "
                         "is required")
    cables = tuple(_read_cable(_Table(entry, f"cables[{i}]"), i, length, sections,
                               actuation == "cables") for i, entry in enumerate(raw_cables))
    names = [c.cable.name for c in cables]
    for i, cable_name in enumerate(names):
        if cable_name in names[:i]:
            raise SceneError(f"cables[{i}].name: {cable_name!r} is also cables"
                             f"[{names.index(cable_name)}]'s name; results list cables by name")
    loads = tuple(_read_load(_Table(entry, f"loads[{i}]"), i, n_elements)
                  for i, entry in enumerate(raw_loads))
    if any(l.kind == "gravity" for l in loads) and material.density <= 0:
        raise SceneError("material.density: gravity needs a density > 0 kg/m^3")
    cases = _read_cases(top.table("cases"))
    targets = _read_targets(top.get("targets", []), base_position, base_rotation, length)
    solver, compile_functions = _read_solver(top.table("solver"))
    inverse = None
    if "inverse" in top.data:
        inverse = _read_inverse(top.table("inverse"), n_elements, cables)
        if not targets:
            raise SceneError("inverse: needs [[targets]] to solve for")
        if "cases" in top.data:
            raise SceneError("cases: not used by inverse statics (its [[loads]] act as "
                             "constant loads); remove the [cases] table")
    top.finish()
    scene = Scene(scene_name, material, length, sections, average, base_position,
                  base_rotation, clamped, fixed, elastic, loads, cases, targets, solver,
                  compile_functions, str(planar) if isinstance(planar, str) else planar,
                  inverse, source, cables)
    if planar is True and not is_planar(scene):
        raise SceneError("mesh.planar: the loads or moment axes leave the body x-z plane, "
                         "or body y is not a structure axis; use planar = \"auto\"")
    _check_load_sizes(scene)
    return scene


def _check_load_sizes(scene: Scene) -> None:
    """Every case's load vectors finite and within MAX_LOAD, so that no load overflows
    into inf or rounds to zero in the solvers; the error names the load."""
    with np.errstate(over="ignore", invalid="ignore"):
        for case in load_cases(scene):
            for k, spec in enumerate(scene.loads):
                u = case.vectors[k]
                if not (np.all(np.isfinite(u)) and np.max(np.abs(u)) <= MAX_LOAD):
                    raise SceneError(
                        f"loads[{k}].magnitude: {spec.magnitude:g} {spec.unit} gives a load "
                        f"of {np.max(np.abs(u)):.3g} in case {case.name}, beyond "
                        f"{MAX_LOAD:g} (N, N m or m/s^2)")
            for (k, spec), tension in zip(scene.loaded_cables, case.tensions):
                if not (np.isfinite(tension) and 0 <= tension <= MAX_LOAD):
                    raise SceneError(f"cables[{k}].tension: {spec.tension:g} N gives "
                                     f"{tension:.3g} N in case {case.name}; a case needs "
                                     f"0 <= tension <= {MAX_LOAD:g} N")


MAX_SCENE_BYTES = 10_000_000
MAX_CABLE_ANGLE = 720.0
"""[deg] A cable's angle in the section: any place is within one turn; two allow
routings written from -360 to 360."""
MAX_TURN_PER_ELEMENT = 360.0
"""[deg] of twist per element length at the most."""
"""A scene file larger than this is not a scene (10 MB)."""


def read_scene_file(path: str | Path) -> dict:
    """The TOML document of a scene (or study) file; SceneError naming the cause if it is
    missing, not a file, unreadable, not UTF-8, too large, too deeply nested or not TOML."""
    path = Path(path)
    too_large = SceneError(f"{path}: larger than {MAX_SCENE_BYTES // 1_000_000} MB, not a "
                           f"scene file")
    try:
        info = path.stat()
        if stat.S_ISDIR(info.st_mode):
            raise SceneError(f"{path}: is a folder, not a scene file")
        # A pipe or a device would block the read or never end: only regular files.
        if not stat.S_ISREG(info.st_mode):
            raise SceneError(f"{path}: not a regular file (a pipe, socket or device); give "
                             f"a scene file")
        if info.st_size > MAX_SCENE_BYTES:
            raise too_large
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise SceneError(f"{path}: not a regular file; give a scene file")
            data = f.read(MAX_SCENE_BYTES + 1)   # bounded: the file may grow meanwhile
        if len(data) > MAX_SCENE_BYTES:
            raise too_large
        text = data.decode("utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except PermissionError:
        raise SceneError(f"{path}: not readable (permission denied)") from None
    except UnicodeDecodeError as err:
        raise SceneError(f"{path}: not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise SceneError(f"{path}: cannot be read: {err.strerror or err}") from None
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise SceneError(f"{path}: not a scene: tables or arrays nested too deeply") from None
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {_toml_error(err, text)}") from None


def _toml_error(err: tomllib.TOMLDecodeError, text: str) -> str:
    """tomllib's message, with the key named where it reports a redefinition."""
    message = str(err)
    where = re.search(r"line (\d+)", message)
    if ("overwrite" in message or "twice" in message) and where:
        line = text.splitlines()[int(where.group(1)) - 1]
        key = line.split("=")[0].strip().strip("[]").strip()
        return f"key {key!r} is defined twice ({message})"
    return message


def load_scene(path: str | Path) -> Scene:
    """Read and check a TOML scene file."""
    path = Path(path)
    return parse_scene(read_scene_file(path), name=path.stem, source=str(path))


