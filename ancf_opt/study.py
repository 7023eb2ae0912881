"""Actuator-limited design studies: reachable workspace and required actuation per design.

A study scene is an inverse scene with a ``[study]`` table (README, "Design studies"):
the parameters to sweep (moment bound, actuated node sets, Young's modulus, outer
diameter pattern, element count; for cable-actuated robots the tension limit, the cable
offset and the number of cables per segment) and what to compute for each design, namely
the reachable workspace on a grid of tip targets (in the plane of motion, or over a
spherical cap in 3D) and, optionally, the required actuation for the scene's
[[targets]]: the smallest uniform bound (moment or tension limit) that reaches all of
them (bisection) and the peak moment per node or tension per cable.

Designs are independent tasks. Each task builds its solver once and solves its targets
warm-started in a serpentine order over the grid. Tasks run serially, in local worker
processes, or on a Dask cluster, and give the same table. Every finished task is written
to ``OUT/tasks/<id>.json`` atomically, and a re-run skips the tasks it finds there.
"""
from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import threading
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from functools import lru_cache
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Callable

import casadi
import numpy as np

from . import __version__
from .inverse import ActuatorBounds, InverseResult, InverseSolver
from .errors import BadInput
from .output import OutputError, ResultFolder, write_atomically, write_json_atomically
from .scene import SceneError, inverse_problem, parse_scene, target_shapes
from .target import TargetError, TipTarget, target_shape

AXES = "XYZ"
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


SWEEPS: dict[str, Callable[[dict, Any], None]] = {
    "max_moment": _setter("inverse", "max_moment"),
    "actuated_nodes": _setter("inverse", "actuated_nodes"),
    "youngs_modulus": _setter("material", "youngs_modulus"),
    "outer_diameter": _setter("geometry", "outer_diameter"),
    "elements": _setter("mesh", "elements"),
    "max_tension": _every_cable("max_tension"),
    "cable_offset": _every_cable("offset"),
    "cable_count": _cable_count}
"""Sweepable parameters and how each changes the scene."""

STUDY_FILES = ("study.csv", "designs.csv", "study.json", "summary.png", "workspace.png",
               "tasks")
"""What a study writes into its output folder (the folder holds these and nothing else)."""

BOUND_KEYS = {"moments": "max_moment", "cables": "max_tension"}
"""The swept actuator bound of each actuation: the required-actuation task ignores it."""

COLUMNS = {"moments": ("required_bound_Nm", "peak_moment_per_node_Nm", "max_abs_moment_Nm"),
           "cables": ("required_bound_N", "peak_tension_per_cable_N", "max_tension_N")}
"""Result columns per actuation: required bound, peak per actuator, peak per target."""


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


def _design_id(design: dict) -> str:
    return hashlib.sha256(json.dumps(design, sort_keys=True).encode()).hexdigest()[:12]


def design_scene(base: dict, design: dict) -> dict:
    """The scene dict of one design: the base scene with the swept values set."""
    data = copy.deepcopy(base)
    data.pop("study", None)
    for key, value in design.items():
        SWEEPS[key](data, value)
    return data


MAX_DESIGN_ERRORS = 10
"""Most invalid designs a study's error lists one by one."""


def parse_study(data: dict, name: str = "study") -> Study:
    """Check a study scene once: the base scene, every design's scene and the grid."""
    if "study" not in data:
        raise SceneError("study: a study scene needs a [study] table")
    spec = dict(data["study"])
    workspace_spec = spec.pop("workspace", None)
    required = spec.pop("required_actuation", False)
    steps = spec.pop("bisection_steps", 8)
    sweeps = {}
    for key, values in spec.items():
        if key not in SWEEPS:
            raise SceneError(f"study.{key}: unknown key; sweepable: {', '.join(SWEEPS)}, "
                             f"and workspace, required_actuation, bisection_steps")
        if not isinstance(values, list) or not values:
            raise SceneError(f"study.{key}: expected a non-empty list of values to sweep")
        sweeps[key] = values
    if not isinstance(required, bool):
        raise SceneError("study.required_actuation: expected true or false")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise SceneError("study.bisection_steps: expected an integer >= 1")
    designs = tuple(dict(zip(sweeps, combo)) for combo in itertools.product(*sweeps.values()))
    cable_sweeps = {"max_tension", "cable_offset", "cable_count"} & set(sweeps)
    if cable_sweeps and not _cable_tables(data):
        raise SceneError(f"study.{sorted(cable_sweeps)[0]}: the scene has no [[cables]]")
    scenes, bad = [], []
    for design in designs:
        try:
            scenes.append(parse_scene(design_scene(data, design), name=name))
        except SceneError as err:
            bad.append(f"study design {design}: {err}")
    if bad:
        # Every bad design at once, one error line each: a user fixing a sweep should
        # not meet them one run at a time.
        shown = bad[:MAX_DESIGN_ERRORS]
        if len(bad) > len(shown):
            shown.append(f"study: {len(bad) - len(shown)} more of the {len(designs)} "
                         f"designs are not valid scenes")
        raise SceneError("\nerror: ".join(shown))
    scene = scenes[0]
    if scene.inverse is None:
        raise SceneError("inverse: a study needs an [inverse] table")
    if required and not scene.targets:
        raise SceneError("study.required_actuation: needs [[targets]]")
    workspace = _read_workspace(workspace_spec, scene) if workspace_spec is not None else None
    if workspace is not None:
        _check_grid_size(len(designs), workspace.size)
    if workspace is None and not required:
        raise SceneError("study: nothing to compute; give study.workspace or "
                         "required_actuation = true")
    # The scene's name rules (a folder-safe name, or the file's stem made one) name the
    # default output folder: a stem such as ".." must not become "results/..".
    return Study(data, designs, workspace, required, steps, scene.name,
                 scene.inverse.actuation)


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


# -- tasks -----------------------------------------------------------------------------
def _target_row(design: dict, k: int, point: np.ndarray, result: InverseResult | None,
                status: str, actuation: str) -> dict:
    row = {"design": _design_id(design), **{key: json.dumps(v) if isinstance(v, list) else v
                                            for key, v in design.items()},
           "target": k, "x": float(point[0]), "y": float(point[1]), "z": float(point[2])}
    peak = COLUMNS[actuation][2]
    if result is None:
        row.update(reached=False, outcome="unreachable", tip_error_L=None,
                   **{peak: None}, active_bounds="", iterations=0, evaluations=0,
                   status=status)
    else:
        row.update(reached=result.reached, outcome=result.outcome,
                   tip_error_L=round(result.tip_error_L, 12),
                   **{peak: round(float(np.max(np.abs(result.moments))), 12)},
                   active_bounds=" ".join(map(str, result.active_bounds)),
                   iterations=result.iterations, evaluations=result.evaluations,
                   status=result.status)
    return row


def workspace_task(base: dict, design: dict, workspace: Workspace) -> dict:
    """Solve every grid target of one design; runs in a worker."""
    start = time.perf_counter()
    scene = parse_scene(design_scene(base, design))
    actuation = scene.inverse.actuation
    solver = InverseSolver(inverse_problem(scene))
    base_point = np.array(scene.base_position)
    rotation = np.array(scene.base_rotation)
    arc = np.linspace(0.0, scene.length, scene.n_elements + 1)
    rows, previous = [], None
    for k, point in enumerate(workspace.points(base_point, rotation)):
        if np.linalg.norm(point - base_point) > scene.length:
            rows.append(_target_row(design, k, point, None, "beyond the robot length",
                                    actuation))
            continue
        try:
            shape = target_shape(TipTarget(tuple(point), name=f"grid {k}"), base_point,
                                 rotation, scene.length, arc)
        except TargetError as err:
            rows.append(_target_row(design, k, point, None, f"no target shape: {err}",
                                    actuation))
            continue
        result = solver.solve(shape, previous)
        rows.append(_target_row(design, k, point, result, result.status, actuation))
        if result.outcome != "failed":   # a failed solve is no start for the next target
            previous = result
    return {"kind": "workspace", "design": design, "rows": rows,
            "wall_s": time.perf_counter() - start}


def required_task(base: dict, design: dict, steps: int) -> dict:
    """Smallest uniform bound that reaches every [[targets]] entry, |M| <= bound [N m] per
    node or 0 <= T <= bound [N] per cable: the scene's bound doubled until all are
    reached (at most 4 times), then bisection from 0; and the peak moment per node or
    tension per cable of the solution at that bound. One solver serves every probe: the
    bounds are solve-time data."""
    start = time.perf_counter()
    scene = parse_scene(design_scene(base, design))
    solver = InverseSolver(inverse_problem(scene))
    targets = target_shapes(scene)
    actuation = solver.problem.actuation
    count = actuation.count
    bound_column, peak_column, _ = COLUMNS[actuation.kind]

    def bounds(bound: float) -> ActuatorBounds:
        if actuation.pull_only:
            return ActuatorBounds((0.0,) * count, (bound,) * count)
        return ActuatorBounds.symmetric(bound, count)

    def reaches_all(bound: float) -> tuple[bool, list[InverseResult]]:
        results = solver.trajectory(targets, bounds=bounds(bound))
        return all(r.reached for r in results), results

    high = float(np.max(actuation.upper)) if actuation.pull_only else \
        float(design_scene(base, design)["inverse"].get("max_moment", 0.1))
    ok, results = reaches_all(high)
    for _ in range(4):
        if ok:
            break
        high *= 2.0
        ok, results = reaches_all(high)
    record = {"kind": "required", "design": design}
    if not ok:
        record.update({bound_column: None, peak_column: None,
                       "status": f"targets not all reached even with a bound of {high:g} "
                                 f"{actuation.unit}"})
    else:
        low = 0.0
        for _ in range(steps):
            middle = 0.5 * (low + high)
            reached, trial = reaches_all(middle)
            if reached:
                high, results = middle, trial
            else:
                low = middle
        peak = np.max(np.abs([r.moments for r in results]), axis=0)
        record.update({bound_column: round(high, 12), peak_column: peak.round(12).tolist(),
                       "status": f"bisection, {steps} steps: bracket [{low:.4g}, {high:.4g}] "
                                 f"{actuation.unit}"})
    record["wall_s"] = time.perf_counter() - start
    return record


def _run_task(task: tuple) -> dict:
    kind, base, design, extra, _ = task
    if kind == "workspace":
        return workspace_task(base, design, extra)
    return required_task(base, design, extra)


# -- running a study ---------------------------------------------------------------------
@lru_cache(maxsize=None)
def _source_digest() -> str:
    """SHA-256 of the package's Python source: a task computed by other code of the same
    version (a working copy between releases) is not reused."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parent
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _task_key(kind: str, scene: dict, extra: Any) -> str:
    """SHA-256 of everything a task's result depends on: its kind, the design's whole
    scene (material, geometry, mesh, settings, targets), the grid or bisection steps,
    the versions of ancf-opt and CasADi and ancf-opt's source."""
    content = {"kind": kind, "scene": scene,
               "extra": dataclasses.asdict(extra) if dataclasses.is_dataclass(extra) else extra,
               "ancf_opt": __version__, "ancf_opt_source": _source_digest(),
               "casadi": casadi.__version__}
    return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()


def study_tasks(study: Study) -> list[tuple[str, tuple]]:
    """(file id, task) for every task; the required-actuation task ignores the swept bound
    (max_moment or max_tension). The file id carries the task key, so a task file from
    other inputs is another file."""
    tasks = []
    if study.workspace is not None:
        for design in study.designs:
            key = _task_key("workspace", design_scene(study.base, design), study.workspace)
            tasks.append((f"workspace_{key[:20]}",
                          ("workspace", study.base, design, study.workspace, key)))
    if study.required:
        seen = set()
        for design in study.designs:
            structure = {k: v for k, v in design.items() if k != BOUND_KEYS[study.actuation]}
            key = _task_key("required", design_scene(study.base, structure),
                            study.bisection_steps)
            if key not in seen:
                seen.add(key)
                tasks.append((f"required_{key[:20]}",
                              ("required", study.base, structure, study.bisection_steps, key)))
    return tasks


def _grid(task: tuple) -> list[np.ndarray] | None:
    """The target points (3,) [m] of a workspace task, in its rows' order; None for a
    required-actuation task."""
    if task[0] != "workspace":
        return None
    _, base, design, workspace, _ = task
    scene = parse_scene(design_scene(base, design))
    return workspace.points(np.array(scene.base_position), np.array(scene.base_rotation))


def _rows_match(rows, grid: list[np.ndarray]) -> bool:
    """Whether a workspace task's rows are one per grid point, in order, at its point (a
    file of the right key whose rows were cut short or edited is not the task's)."""
    if not isinstance(rows, list) or len(rows) != len(grid):
        return False
    scale = max(1.0, max(float(np.max(np.abs(p))) for p in grid)) if grid else 1.0
    try:
        return all(row["target"] == k and np.allclose(
            [row["x"], row["y"], row["z"]], point, rtol=0, atol=1e-12 * scale)
            for k, (row, point) in enumerate(zip(rows, grid)))
    except (KeyError, TypeError, ValueError):
        return False


def _finished(path: Path, task: tuple, actuation: str) -> dict | None:
    """The record of a finished task file, if it is one: readable JSON of this task's key
    with its results, a workspace task's rows matching its grid; anything else
    (truncated, empty, from other inputs, rows missing) is recomputed, with a warning."""
    if not path.exists():
        return None
    if not path.is_file() or path.is_symlink():
        raise OutputError(f"{path}: not a task file (a folder, link or device stands where "
                          f"a task's result belongs); remove it")
    try:
        record = json.loads(path.read_text())
        complete = isinstance(record, dict) and record.get("task_key") == task[-1] and (
            _rows_match(record.get("rows"), _grid(task)) if task[0] == "workspace"
            else COLUMNS[actuation][0] in record)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        complete = False
    if not complete:
        warnings.warn(f"{path}: not a complete result of this task; computing it again",
                      RuntimeWarning, stacklevel=2)
        return None
    return record


def _exit_with_parent(parent: int) -> None:
    """Worker initializer: end this worker when the process that started it is gone."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


SCHEDULER_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?[A-Za-z0-9._\-]+:\d{1,5}")
"""A Dask scheduler address: an optional protocol, a host name or IPv4 address, a port."""
SCHEDULER_TIMEOUT_S = 10.0
"""How long to try to reach a Dask scheduler before the study is refused."""


def _is_study_folder(out: Path) -> bool:
    """Whether a non-empty ``out`` is a study's: its task folder, or the study.json a
    study wrote (its tables without their task files, as a repository ships them)."""
    if (out / "tasks").is_dir():
        return True
    try:
        document = json.loads((out / "study.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(document, dict) and {"study", "designs", "rows", "wall_s"} <= set(document)


def run_study(study: Study, out: Path, workers: int = 1, scheduler: str | None = None,
              progress: Callable[[int, int, str], None] | None = None,
              figures: bool = False) -> dict:
    """Run the tasks not yet in ``out/tasks``, then write the tables (and, with
    ``figures``, workspace.png and summary.png) as one result set swapped into ``out``;
    ``scheduler`` is a Dask scheduler address or "local" (a distributed.LocalCluster of
    ``workers``). Returns study.json's document.

    The task files are written in place as they finish, so an interrupted study resumes;
    ``out`` must be new, empty or an earlier study's folder (OutputError otherwise)."""
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    if scheduler is not None and scheduler != "local" and \
            not SCHEDULER_ADDRESS.fullmatch(scheduler):
        raise BadInput(f"--scheduler {scheduler!r}: expected 'local' or a Dask scheduler's "
                       f"address such as tcp://host:8786")
    with ResultFolder(out, STUDY_FILES, resumable=("tasks",), signature=_is_study_folder,
                      kind="study") as folder:
        names = _run_tasks(study, folder.state("tasks"), workers, scheduler, progress)
        document = write_tables(study, folder, names)
        if figures:
            draw_figures(study, document, folder)
        folder.commit()
    return document


def _run_tasks(study: Study, folder: Path, workers: int, scheduler: str | None,
               progress: Callable[[int, int, str], None] | None) -> list[str]:
    """Compute the tasks without a finished file in ``folder``; all task names."""
    tasks = study_tasks(study)
    todo = [(name, task) for name, task in tasks
            if _finished(folder / f"{name}.json", task, study.actuation) is None]
    done = len(tasks) - len(todo)
    if progress is not None:
        progress(done, len(tasks), "resumed" if done else "start")

    def finish(name: str, record: dict, key: str) -> None:
        nonlocal done
        write_json_atomically(folder / f"{name}.json", {**record, "task_key": key})
        done += 1
        if progress is not None:
            progress(done, len(tasks), name)

    if scheduler is not None:
        from distributed import Client, LocalCluster, as_completed as dask_completed
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True) \
            if scheduler == "local" else None
        try:
            client = Client(cluster if cluster is not None else scheduler,
                            timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError) as err:
            raise BadInput(f"--scheduler {scheduler}: cannot connect within "
                           f"{SCHEDULER_TIMEOUT_S:g} s ({type(err).__name__}: "
                           f"{str(err)[:120]})") from None
        with client:
            futures = {client.submit(_run_task, task, pure=False): (name, task[-1])
                       for name, task in todo}
            for future in dask_completed(futures):
                name, key = futures[future]
                finish(name, future.result(), key)
        if cluster is not None:
            cluster.close()
    elif workers > 1:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                                 initializer=_exit_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            futures = {pool.submit(_run_task, task): (name, task[-1]) for name, task in todo}
            for future in as_completed(futures):
                name, key = futures[future]
                finish(name, future.result(), key)
    else:
        for name, task in todo:
            finish(name, _run_task(task), task[-1])
    return [name for name, _ in tasks]


def write_tables(study: Study, folder: ResultFolder, names: list[str]) -> dict:
    """study.csv / study.json (one row per design and target), designs.csv (one row per
    design: reachable fraction, required bound), from the task files ``names``."""
    records = [json.loads((folder.state("tasks") / f"{name}.json").read_text())
               for name in names]
    rows = [row for r in records if r["kind"] == "workspace" for row in r["rows"]]
    required = {_design_id(r["design"]): r for r in records if r["kind"] == "required"}
    bound_column, peak_column, _ = COLUMNS[study.actuation]
    summary = []
    for design in study.designs:
        structure = _design_id({k: v for k, v in design.items()
                                if k != BOUND_KEYS[study.actuation]})
        mine = [r for r in rows if r["design"] == _design_id(design)]
        req = required.get(structure, {})
        summary.append({"design": _design_id(design),
                        **{k: json.dumps(v) if isinstance(v, list) else v
                           for k, v in design.items()},
                        "targets": len(mine), "reached": sum(r["reached"] for r in mine),
                        bound_column: req.get(bound_column),
                        peak_column: json.dumps(req.get(peak_column))})
    _write_csv(folder.path("study.csv"), rows)
    _write_csv(folder.path("designs.csv"), summary)
    document = {"study": study.name, "designs": summary, "rows": rows,
                "wall_s": {name: r["wall_s"] for name, r in zip(names, records)}}
    write_json_atomically(folder.path("study.json"), document)
    return document


def draw_figures(study: Study, document: dict, folder: ResultFolder) -> None:
    """workspace.png (where the study maps a workspace) and summary.png."""
    from .plots import plot_study_summary, plot_workspaces, plot_workspaces_3d
    scene = parse_scene(design_scene(study.base, {}))
    tolerance = scene.inverse.settings.tip_tolerance
    title = f"{study.name}: reachable workspace per design"
    if study.workspace is not None and study.workspace.kind == "cap":
        plot_workspaces_3d(document["rows"], document["designs"], folder.path("workspace.png"),
                           title, tolerance, scene.base_position)
    elif study.workspace is not None:
        plot_workspaces(document["rows"], document["designs"], folder.path("workspace.png"),
                        title, tolerance, (scene.base_position[0], scene.base_position[2]))
    plot_study_summary(document["designs"], folder.path("summary.png"),
                       f"{study.name}: workspace and required actuation",
                       BOUND_KEYS[study.actuation], COLUMNS[study.actuation][0],
                       "N" if study.actuation == "cables" else "N m")


def _write_csv(path: Path, rows: list[dict]) -> None:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            if rows:
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    write_atomically(path, write)
