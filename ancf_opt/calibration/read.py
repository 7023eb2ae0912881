"""Reading a calibration scene: a forward scene with a [calibration] table (keys in
:mod:`..scene.calibration_keys`); every error names its key."""
from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.mesh import node_at
from ..scene import Scene, SceneError, parse_scene
from ..scene.read import read_scene_file
from ..scene.table import Table, check_type
from .fit import FitSettings
from .measurements import Columns
from .parameters import Parameter

UNITS = {"m": 1.0, "mm": 1e-3, "N": 1.0}
"""The command and position units a [calibration] table may name, in SI."""

AXES = ("x", "y", "z")

CABLE_QUANTITIES = ("motor_zero", "tendon_stiffness", "tendon_angle", "tendon_offset",
                    "pretension", "tendon_friction")
"""The parameter kinds set per cable."""


@dataclass(frozen=True)
class Calibration:
    """A checked calibration scene: the robot (``scene``, the file without its
    [calibration] table; ``document`` that TOML document), the parameters, the two
    CSV files (validation None when not given), how their columns map, whether the
    commands are by length, the fit's settings and the training stride."""

    scene: Scene
    document: dict
    parameters: tuple[Parameter, ...]
    train: Path
    validation: Path | None
    columns: Columns
    by_length: bool
    sigma: tuple[float, ...]
    settings: FitSettings
    train_stride: int


def load_calibration(path: str | Path) -> Calibration:
    """The calibration scene at ``path``; SceneError naming the key."""
    path = Path(path)
    document = read_scene_file(path)
    if "calibration" not in document:
        raise SceneError("calibration: the scene has no [calibration] table; `ancf-opt "
                         "solve SCENE` solves a scene without one")
    robot = {k: v for k, v in document.items() if k != "calibration"}
    scene = parse_scene(copy.deepcopy(robot), name=path.stem, source=str(path))
    if scene.inverse is not None:
        raise SceneError("inverse: a calibration scene is a forward scene; remove [inverse]")
    t = Table(document["calibration"], "calibration")
    folder = path.parent
    train = folder / check_type(t.get("train"), "str", "calibration.train")
    validation_name = t.get("validation")
    by_length = t.get("commands") == "displacement"
    names = [c.cable.name for c in scene.cables]
    template = t.get("command_columns")
    if "{cable}" not in template:
        raise SceneError(f"calibration.command_columns: {template!r} has no {{cable}} (where "
                         f"each cable's name goes)")
    unit = t.get("command_unit")
    if (unit == "N") == by_length:
        raise SceneError(f"calibration.command_unit: {unit!r} does not fit commands = "
                         f"{t.get('commands')!r} (m or mm for displacements, N for tensions)")
    if by_length:
        missing = [n for n, c in zip(names, scene.cables) if c.displacement is None]
        if missing:
            raise SceneError(f"cables: {missing[0]!r} has no displacement; commanded by "
                             f"length, each cable's displacement is its motor's zero (0.0 "
                             f"for none)")
    marker_names = [m.name for m in scene.markers]
    markers, sigmas = _measured_markers(t, marker_names)
    ignored = t.get("ignore_columns")
    if not isinstance(ignored, list) or not all(isinstance(c, str) for c in ignored):
        raise SceneError("calibration.ignore_columns: expected a list of column names")
    columns = Columns(tuple((template.replace("{cable}", n), k) for k, n in enumerate(names)),
                      UNITS[unit], markers, UNITS[t.get("position_unit")],
                      t.get("pattern_column"), tuple(ignored))
    settings = FitSettings(t.get("loss"), t.get("max_evaluations"), t.get("tolerance"))
    stride = t.get("train_stride")
    parameters, seen = [], {}
    for i, entry in enumerate(t.entries("parameters")):
        for p in _parameters(entry, i, scene, names, marker_names, by_length):
            if p.name in seen:
                raise SceneError(f"calibration.parameters[{i}]: {p.name} is also fitted by "
                                 f"calibration.parameters[{seen[p.name]}]")
            seen[p.name] = i
            parameters.append(p)
    if not parameters:
        raise SceneError("calibration.parameters: at least one [[calibration.parameters]] "
                         "entry (what to fit)")
    t.finish()
    return Calibration(scene, robot, tuple(parameters), train,
                       folder / validation_name if validation_name else None, columns,
                       by_length, sigmas, settings, stride)


def _measured_markers(t: Table, marker_names: list[str]):
    """The [[calibration.markers]]: ((marker index, its three columns), ...) and every
    scene marker's sigma [m] (calibration.sigma unless its entry gives its own)."""
    sigma = t.get("sigma")
    sigmas = [sigma] * len(marker_names)
    markers = []
    for i, m in enumerate(t.entries("markers")):
        key = f"calibration.markers[{i}]"
        name = m.get("marker")
        if name not in marker_names:
            raise SceneError(f"{key}.marker: {name!r} is not a [[markers]] name (the scene's: "
                             f"{', '.join(marker_names) or 'none'})")
        if marker_names.index(name) in [k for k, _ in markers]:
            raise SceneError(f"{key}.marker: {name!r} is measured by another entry too")
        columns = m.get("columns")
        if not (isinstance(columns, list) and len(columns) == 3
                and all(isinstance(c, str) for c in columns)):
            raise SceneError(f"{key}.columns: expected three column names (x, y, z)")
        markers.append((marker_names.index(name), tuple(columns)))
        if "sigma" in m.data:
            own = check_type(m.get("sigma"), "number", f"{key}.sigma")
            if not own > 0:
                raise SceneError(f"{key}.sigma: must be > 0 m, got {own:g}")
            sigmas[marker_names.index(name)] = own
        m.finish()
    if not markers:
        raise SceneError("calibration.markers: at least one [[calibration.markers]] entry "
                         "(which columns measure which marker)")
    return tuple(markers), tuple(sigmas)


def _pair(value, key: str, what: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2):
        raise SceneError(f"{key}: expected {what}, two numbers")
    return tuple(check_type(v, "number", f"{key}[{i}]") for i, v in enumerate(value))


def _parameters(t: Table, i: int, scene: Scene, cables: list[str], markers: list[str],
                by_length: bool) -> list[Parameter]:
    """The parameters of one [[calibration.parameters]] entry."""
    key = f"calibration.parameters[{i}]"
    kind = t.get("kind")
    if "bounds" not in t.data:
        raise SceneError(f"{key}.bounds: missing required key; every fitted parameter needs "
                         f"[lower, upper]")
    lower, upper = _pair(t.get("bounds"), f"{key}.bounds", "[lower, upper]")
    if not lower < upper:
        raise SceneError(f"{key}.bounds: lower {lower:g} is not below upper {upper:g}")
    prior = _pair(t.get("prior", None), f"{key}.prior", "[mean, sigma]") \
        if "prior" in t.data else None
    if prior is not None and not prior[1] > 0:
        raise SceneError(f"{key}.prior: sigma must be > 0, got {prior[1]:g}")
    start = check_type(t.get("start", None), "number", f"{key}.start") \
        if "start" in t.data else None
    if start is not None and not lower <= start <= upper:
        raise SceneError(f"{key}.start: {start:g} is outside the bounds [{lower:g}, {upper:g}]")
    shared = t.get("shared")
    groups: list[tuple[str, tuple[int, ...]]] = []
    if kind == "youngs_modulus":
        nodes = scene.node_arc_positions
        default = [0.0, float(nodes[-1])]
        start_s, end_s = _pair(t.get("between", default), f"{key}.between", "[start, end] m")
        first, last = node_at(nodes, start_s), node_at(nodes, end_s)
        if first is None or last is None or not first < last:
            raise SceneError(f"{key}.between: [{start_s:g}, {end_s:g}] m must start and end "
                             f"at nodes, in order (mesh.nodes_at places nodes)")
        groups = [(f"youngs_modulus[{start_s:g}:{end_s:g} m]", tuple(range(first, last)))]
    elif kind == "disc_mass":
        if scene.discs is None:
            raise SceneError(f"{key}.kind: disc_mass needs a [discs] table")
        count = len(scene.discs.positions)
        listed = t.get("discs", list(range(1, count + 1))) if "discs" in t.data \
            else list(range(1, count + 1))
        if not isinstance(listed, list) or not listed or any(
                isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= count
                for k in listed) or len(set(listed)) != len(listed):
            raise SceneError(f"{key}.discs: disc numbers 1..{count}, each once")
        groups = [(f"disc_mass[{k}]", (k - 1,)) for k in listed]
        if shared:
            groups = [(f"disc_mass[{', '.join(map(str, listed))}]",
                       tuple(k - 1 for k in listed))]
    elif kind in CABLE_QUANTITIES:
        if kind == "pretension" and by_length:
            raise SceneError(f"{key}.kind: a pretension adds to tension commands; commanded "
                             f"by length, fit motor_zero (what a motor has reeled in at 0)")
        if kind == "motor_zero" and not by_length:
            raise SceneError(f"{key}.kind: a motor's zero adds to length commands; commanded "
                             f"by tension, fit pretension")
        listed = t.get("cables", None) if "cables" in t.data else None
        if not isinstance(listed, list) or not listed:
            raise SceneError(f"{key}.cables: {kind} needs the cables' names")
        for name in listed:
            if name not in cables:
                raise SceneError(f"{key}.cables: {name!r} is not a cable of the scene")
        if kind == "tendon_stiffness" and any(
                not np.isfinite(scene.cables[cables.index(n)].stiffness) for n in listed):
            raise SceneError(f"{key}.cables: a tendon's EA can be fitted only where the scene "
                             f"gives one (cables[].stiffness)")
        if kind == "tendon_friction" and any(
                not scene.cables[cables.index(n)].cable.friction > 0 for n in listed):
            raise SceneError(f"{key}.cables: a tendon's friction can be fitted only where the "
                             f"scene gives one (cables[].friction > 0, its start)")
        if kind in ("tendon_angle", "tendon_offset") and any(
                scene.cables[cables.index(n)].cable.friction > 0 for n in listed):
            raise SceneError(f"{key}.kind: {kind} of a cable with friction is not fitted yet "
                             f"(its pieces' derivatives by the routing are not built)")
        if kind == "tendon_offset" and any(
                scene.cables[cables.index(n)].cable.offset == 0.0 for n in listed):
            raise SceneError(f"{key}.cables: a cable on the centre line (offset 0) has no "
                             f"radius to scale; fit its offset from a start off the axis")
        groups = [(f"{kind}[{name}]", (cables.index(name),)) for name in listed]
        if shared:
            groups = [(f"{kind}[{', '.join(listed)}]", tuple(cables.index(n) for n in listed))]
    else:
        if kind == "gravity" and not any(spec.kind == "gravity" for spec in scene.loads):
            raise SceneError(f"{key}.kind: gravity needs a [[loads]] entry of kind gravity "
                             f"(its vector is what is fitted)")
        axes = t.get("axes")
        if not isinstance(axes, list) or not axes or any(a not in AXES for a in axes) \
                or len(set(axes)) != len(axes):
            raise SceneError(f"{key}.axes: a list of x, y, z, each once")
        offset = 0
        label = kind
        if kind == "marker_offset":
            marker = t.get("marker", None) if "marker" in t.data else None
            if marker not in markers:
                raise SceneError(f"{key}.marker: {marker!r} is not a [[markers]] name")
            offset, label = 3 * markers.index(marker), f"marker_offset[{marker}]"
        groups = [(f"{label}.{a}", (offset + AXES.index(a),)) for a in axes]
        if shared:
            groups = [(f"{label}.{''.join(axes)}", tuple(offset + AXES.index(a) for a in axes))]
    t.finish()
    return [Parameter(name, kind, index, lower, upper, prior, start) for name, index in groups]
