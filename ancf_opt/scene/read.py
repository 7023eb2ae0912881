"""Reading a scene: TOML to a checked :class:`.Scene`, every error naming its key.

``read_scene_file(path) -> dict`` (the TOML document), ``parse_scene(dict) -> Scene``
(all checks happen here, once), ``load_scene(path) -> Scene`` (both).
"""
from __future__ import annotations

import os
import re
import stat
import tomllib
import warnings
from pathlib import Path

import numpy as np

from ..element.elastic import ContinuumModel
from .actions import actuation_choice, read_cable, read_cases, \
    read_inverse, read_load, read_solver, read_targets
from .build import is_planar, load_cases
from .robot import read_base, read_boundary, read_discs, read_elastic, read_material, \
    read_markers, read_nodes_at, read_sections
from .obstacles import check_clear, read_obstacle
from .plausibility import unit_slips
from ..model.mesh import node_arc_positions
from .spec import Scene, SceneError
from .keys import CONTINUUM_MAX_POISSON
from .table import MAX_LOAD, Table

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
"""A scene name: it becomes a folder name under results/, so no separators, no '..',
no leading dot, at most 100 characters."""


TOP_LEVEL_KEYS = ("name", "description", "material", "mesh", "geometry", "base", "boundary",
                  "elastic", "discs", "loads", "cables", "markers", "obstacles", "cases",
                  "targets", "solver", "inverse")
"""The tables and keys a scene may hold at its top level."""


def parse_scene(data: dict, name: str = "scene", source: str = "") -> Scene:
    """Check a scene given as a TOML-like dict; raises SceneError naming the bad key.
    The keys a user wrote are checked before what their values imply: a misspelt table
    or choice is named, not the key its misreading would then miss."""
    if isinstance(data, (str, Path)):
        raise TypeError(f"parse_scene: expected the scene as a dict, got the path {data!r}; "
                        f"load_scene(path) reads a scene file")
    top = Table(data, "")
    if "study" in data:
        raise SceneError("study: this is a design study scene; run `ancf-opt study SCENE`")
    if "calibration" in data:
        raise SceneError("calibration: this is a calibration scene; run `ancf-opt calibrate "
                         "SCENE`")
    unknown = sorted(set(data) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise SceneError(f"{unknown[0]}: unknown key" + (
            f" (also {', '.join(unknown[1:])})" if len(unknown) > 1 else "")
            + "; a scene's tables and keys: " + ", ".join(TOP_LEVEL_KEYS))
    actuation = actuation_choice(data.get("inverse"))
    if "name" in data:
        scene_name = top.get("name")
        if not NAME_PATTERN.fullmatch(scene_name):
            raise SceneError(f"name: {scene_name[:40]!r} cannot name a results folder; use "
                             f"1-100 letters, digits, '.', '_' or '-', starting with a "
                             f"letter or digit")
    else:   # the file's stem, made folder-safe
        scene_name = re.sub(r"[^A-Za-z0-9._-]", "_", name)[:100].lstrip(".") or "scene"
    top.get("description")
    mesh = top.table("mesh", required=True)
    n_elements = mesh.get("elements")
    planar = mesh.get("planar")
    if planar not in ("auto", True, False):
        raise SceneError(f"mesh.planar: choose \"auto\", true or false, got {planar!r}")
    nodes_at = mesh.get("nodes_at")
    mesh.finish()
    material, moduli = read_material(top.table("material", required=True), n_elements)
    length, sections, average = read_sections(top.table("geometry", required=True),
                                               n_elements)
    nodes_at = read_nodes_at(nodes_at, length, n_elements)
    nodes = node_arc_positions(length, n_elements, nodes_at)
    base_position, base_rotation = read_base(top.table("base"))
    clamped, fixed = read_boundary(top.table("boundary"), n_elements + 1)
    elastic = read_elastic(top.table("elastic"))
    if isinstance(elastic, ContinuumModel) and material.poissons_ratio > CONTINUUM_MAX_POISSON:
        raise SceneError(
            f"material.poissons_ratio: the continuum model is measured up to nu = "
            f"{CONTINUUM_MAX_POISSON:g} (it converges there; beyond, a nearly incompressible "
            f"section locks on coarse meshes); use elastic.model = \"structural\" for nu = "
            f"{material.poissons_ratio:g}")
    load_tables, cable_tables = top.entries("loads"), top.entries("cables")
    target_tables = top.entries("targets")
    if not (load_tables or cable_tables or target_tables):
        raise SceneError("loads: at least one [[loads]] (or [[cables]] or [[targets]]) entry "
                         "is required")
    discs = read_discs(top.table("discs"), nodes) if "discs" in data else None
    cables = tuple(read_cable(t, i, nodes, sections, actuation == "cables",
                              "inverse" in data, discs)
                   for i, t in enumerate(cable_tables))
    by_length = [(i, c.cable) for i, c in enumerate(cables) if c.displacement is not None]
    for k, (i, cable) in enumerate(by_length):
        for j, other in by_length[:k]:
            if other.route == cable.route:
                raise SceneError(f"cables[{i}].displacement: cables[{j}] runs through the "
                                 f"same holes; commanded by length, the two tensions are "
                                 f"not determined (only their sum is): command one of "
                                 f"them by length and the other by tension")
    names = [c.cable.name for c in cables]
    for i, cable_name in enumerate(names):
        if cable_name in names[:i]:
            raise SceneError(f"cables[{i}].name: {cable_name!r} is also cables"
                             f"[{names.index(cable_name)}]'s name; results list cables by name")
    loads = tuple(read_load(t, i, n_elements) for i, t in enumerate(load_tables))
    obstacles = tuple(read_obstacle(t, i) for i, t in enumerate(top.entries("obstacles")))
    markers = read_markers(top.entries("markers"), length)
    check_clear(obstacles, base_position, base_rotation, nodes, sections, discs)
    if any(l.kind == "gravity" for l in loads) and material.density <= 0:
        raise SceneError("material.density: gravity needs a density > 0 kg/m^3")
    cases = read_cases(top.table("cases"))
    targets = read_targets(target_tables, base_position, base_rotation, length)
    solver, compile_functions = read_solver(top.table("solver"))
    inverse = None
    if "inverse" in top.data:
        inverse = read_inverse(top.table("inverse"), n_elements, cables, bool(obstacles))
        if not targets:
            raise SceneError("inverse: needs [[targets]] to solve for")
        if "cases" in top.data:
            raise SceneError("cases: not used by inverse statics (its [[loads]] act as "
                             "constant loads); remove the [cases] table")
    top.finish()
    scene = Scene(scene_name, material, length, sections, average, base_position,
                  base_rotation, clamped, fixed, elastic, loads, cases, targets, solver,
                  compile_functions, str(planar) if isinstance(planar, str) else planar,
                  inverse, source, cables, discs, obstacles, nodes_at, markers, moduli)
    if obstacles and solver.element == "planar":
        raise SceneError("solver.element: \"planar\" cannot hold [[obstacles]] (an obstacle "
                         "can push the robot out of any plane: it is solved on the 3D "
                         "element); use \"auto\" or \"spatial\"")
    if planar is True and not is_planar(scene):
        raise SceneError("mesh.planar: the loads or moment axes leave the body x-z plane, "
                         "body y is not a structure axis, or there are [[obstacles]] (solved "
                         "in 3D); use planar = \"auto\"")
    _check_load_sizes(scene)
    _check_friction(scene)
    for slip in unit_slips(scene):
        warnings.warn(slip, UserWarning, stacklevel=2)
    return scene


def _check_friction(scene: Scene) -> None:
    """Friction at the guides is for forward scenes without obstacles (for now)."""
    for k, spec in enumerate(scene.cables):
        if spec.cable.friction > 0 and scene.obstacles:
            raise SceneError(f"cables[{k}].friction: friction with obstacles is not supported "
                             f"yet; set it to 0 or remove the [[obstacles]]")
        if spec.cable.friction > 0 and scene.inverse is not None:
            raise SceneError(f"cables[{k}].friction: the inverse with friction is not in "
                             f"scenes yet (issue 37); set it to 0 for an inverse scene")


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
            if case.displacements is None:
                continue
            for (k, spec), displacement in zip(scene.loaded_cables, case.displacements):
                if not np.isnan(displacement) and not abs(displacement) < spec.cable.termination:
                    raise SceneError(f"cables[{k}].displacement: {spec.displacement:g} m gives "
                                     f"{displacement:.3g} m in case {case.name}, not below the "
                                     f"cable's length ({spec.cable.termination:g} m)")


MAX_SCENE_BYTES = 10_000_000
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


