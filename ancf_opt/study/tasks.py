"""A study's tasks: one per design and kind (a workspace map, the required actuation),
each keyed by its inputs and the source, solved warm-started, and verified when found
finished on disk."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import warnings
from functools import lru_cache
from pathlib import Path
from typing import Any

import casadi
import numpy as np

from .. import __version__
from ..inverse import ActuatorBounds, InverseResult, InverseSolver
from ..output.files import OutputError
from ..model.beam import BeamModel
from ..scene import inverse_problem, parse_scene, target_shapes
from ..contact.stability import equilibrium_stability
from ..targets.shape import TipTarget, target_shape
from .plan import BOUND_KEYS, COLUMNS, REQUIRED_BOUNDS, REQUIRED_SCALE, RequiredSearch, \
    Study, Workspace, design_id, design_scene

def _target_row(design: dict, k: int, point: np.ndarray, result: InverseResult,
                actuation: str, model: BeamModel) -> dict:
    """One grid target's row; ``model`` the design's (for the equilibrium's stability)."""
    row = {"design": design_id(design), **{key: json.dumps(v) if isinstance(v, list) else v
                                            for key, v in design.items()},
           "target": k, "x": float(point[0]), "y": float(point[1]), "z": float(point[2])}
    stability = equilibrium_stability(model, result.forward)
    row.update(reached=result.reached, outcome=result.outcome,
               stability="" if stability is None else stability.kind,
               tip_error_L=round(result.tip_error_L, 12),
               **{COLUMNS[actuation][2]: round(float(np.max(np.abs(result.actuation))), 12)},
               active_bounds=" ".join(map(str, result.active_bounds)),
               iterations=result.iterations, evaluations=result.evaluations,
               status=result.status)
    return row


SAMPLES = 64
"""Among obstacles, forward samples of the actuation (uniform within the bounds, half at
their corners) that seed every closest-point decision of a workspace map."""

SAMPLE_SEED = 20261224
"""The samples' seed: a map is the same for the same inputs."""

RETRIES = 2
"""Among obstacles, the reached grid targets nearest to a missed one whose answers start
it again before its verdict stands (and, where it still failed, as many of the nearest
unreachable ones)."""


def _retried(solver: InverseSolver, shape, point: np.ndarray, result: InverseResult,
             previous: InverseResult | None, answered: list) -> InverseResult:
    """A grid target missed from the previous answer, solved again from the answers to
    the RETRIES nearest reached targets (among obstacles one actuation has equilibria on
    either side of an obstacle: a neighbour's answer on the other side can be a start
    from which the target cannot be reached, while it is from another); where it still
    failed (no stationary closest point found from those starts: a closest point on a
    contact's kink is found from some starts and missed from others), from the RETRIES
    nearest unreachable targets' closest points. The best outcome stands (reached, then
    unreachable, then the closer tip). ``answered``: (grid index, target point, result)
    of the targets reached or unreachable so far."""
    rank = {"reached": 0, "unreachable": 1, "failed": 2}

    def nearest(outcome: str) -> list:
        return sorted((r for r in answered if r[2] is not previous
                       and r[2].outcome == outcome),
                      key=lambda r: float(np.linalg.norm(r[1] - point)))[:RETRIES]

    for outcome in ("reached", "unreachable"):
        if outcome == "unreachable" and result.outcome != "failed":
            break
        for k, _, start in nearest(outcome):
            retry = solver.solve(shape, start)
            if (rank[retry.outcome], retry.tip_error_L) < (rank[result.outcome],
                                                            result.tip_error_L):
                result = dataclasses.replace(
                    retry, status=f"{retry.status} (started from the answer to grid {k})")
            if result.reached:
                return result
    return result


def workspace_task(base: dict, design: dict, workspace: Workspace) -> dict:
    """Solve every grid target of one design; runs in a worker."""
    start = time.perf_counter()
    scene = parse_scene(design_scene(base, design))
    actuation = scene.inverse.actuation
    solver = InverseSolver(inverse_problem(scene))
    base_point = np.array(scene.base_position)
    rotation = np.array(scene.base_rotation)
    arc = scene.node_arc_positions
    rows, previous, answered = [], None, []
    if scene.obstacles:
        # Among obstacles a closest point is stationary on its branch of equilibria;
        # forward samples are the other branches' starts (``sample_starts``).
        lower, upper = solver.problem.actuation.bounds.arrays
        rng = np.random.default_rng(SAMPLE_SEED)
        samples = rng.uniform(lower, upper, (SAMPLES, lower.size))
        # Half at the corners of the bounds, where closest points sit.
        corners = rng.uniform(size=samples.shape) < 0.5
        samples[::2] = np.where(corners, lower, upper)[::2]
        solver.sample_starts(samples)
    for k, point in enumerate(workspace.points(base_point, rotation)):
        # Every grid target is solved: where the tip-target rule has no curve (on the
        # axis short of L, beyond L) the tip alone is the target, and only the
        # closest-point problem may call it unreachable.
        shape = target_shape(TipTarget(tuple(point), name=f"grid {k}"), base_point,
                             rotation, scene.length, arc)
        result = solver.solve(shape, previous)
        if not result.reached and scene.obstacles:
            result = _retried(solver, shape, point, result, previous, answered)
        rows.append(_target_row(design, k, point, result, actuation, solver.problem.model))
        if result.outcome != "failed":   # a failed solve is no start for the next target
            previous = result
            answered.append((k, point, result))
    return {"kind": "workspace", "design": design, "rows": rows,
            "wall_s": time.perf_counter() - start}


def required_task(base: dict, design: dict, search: RequiredSearch) -> dict:
    """Smallest bound that reaches every [[targets]] entry: one uniform bound, |M| <= b
    [N m] per node or 0 <= T <= b [N] per cable, or (``search.scaled``) the smallest
    factor s on the scene's own per-actuator bounds (each actuator's lower and upper
    times s, their ratios kept). The search starts from the scene's bound (s = 1), doubles
    it until all are reached (at most 4 times), then bisects from 0; the record gives the
    bound of every actuator, the factor where scaled, and the peak moment per node or
    tension per cable of the solution. One solver serves every probe: the bounds are
    solve-time data."""
    start = time.perf_counter()
    scene = parse_scene(design_scene(base, design))
    solver = InverseSolver(inverse_problem(scene))
    targets = target_shapes(scene)
    actuation = solver.problem.actuation
    count = actuation.count
    bound_column, peak_column, _ = COLUMNS[actuation.kind]
    lower, upper = (np.asarray(v, dtype=float) for v in (actuation.lower, actuation.upper))

    def bounds(value: float) -> ActuatorBounds:
        if search.scaled:
            return ActuatorBounds(tuple(value * lower), tuple(value * upper))
        if actuation.pull_only:
            return ActuatorBounds((0.0,) * count, (value,) * count)
        return ActuatorBounds.symmetric(value, count)

    def reaches_all(value: float) -> tuple[bool, list[InverseResult]]:
        results = solver.trajectory(targets, bounds=bounds(value))
        return all(r.reached for r in results), results

    high = 1.0 if search.scaled else float(np.max(actuation.upper)) if actuation.pull_only \
        else float(design_scene(base, design)["inverse"].get("max_moment", 0.1))
    ok, results = reaches_all(high)
    for _ in range(4):
        if ok:
            break
        high *= 2.0
        ok, results = reaches_all(high)
    record = {"kind": "required", "design": design}
    what = "the scene's bounds times" if search.scaled else "a bound of"
    if not ok:
        record.update({bound_column: None, peak_column: None, REQUIRED_SCALE: None,
                       REQUIRED_BOUNDS: None,
                       "status": f"targets not all reached even with {what} {high:g}"
                                 + ("" if search.scaled else f" {actuation.unit}")})
    else:
        low = 0.0
        for _ in range(search.steps):
            middle = 0.5 * (low + high)
            reached, trial = reaches_all(middle)
            if reached:
                high, results = middle, trial
            else:
                low = middle
        peak = np.max(np.abs([r.actuation for r in results]), axis=0)
        each = np.maximum(np.abs(bounds(high).lower), np.abs(bounds(high).upper))
        record.update({bound_column: round(float(each.max()), 12),
                       REQUIRED_SCALE: round(high, 12) if search.scaled else None,
                       REQUIRED_BOUNDS: each.round(12).tolist(),
                       peak_column: peak.round(12).tolist(),
                       "status": f"bisection, {search.steps} steps: bracket [{low:.4g}, "
                                 f"{high:.4g}]" + (" times the scene's bounds" if search.scaled
                                                   else f" {actuation.unit}")})
    record["wall_s"] = time.perf_counter() - start
    return record


def run_task(task: tuple) -> dict:
    kind, base, design, extra, _ = task
    if kind == "workspace":
        return workspace_task(base, design, extra)
    return required_task(base, design, extra)


@lru_cache(maxsize=None)
def source_digest() -> str:
    """SHA-256 of the package's Python source: a task computed by other code of the same
    version (a working copy between releases) is not reused."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]   # all of ancf_opt, not this folder
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _task_key(kind: str, scene: dict, extra: Any) -> str:
    """SHA-256 of everything a task's result depends on: its kind, the design's whole
    scene (material, geometry, mesh, settings, targets), the grid or bisection steps,
    the versions of ancf-opt and CasADi and ancf-opt's source."""
    content = {"kind": kind, "scene": scene,
               "extra": dataclasses.asdict(extra) if dataclasses.is_dataclass(extra) else extra,
               "ancf_opt": __version__, "ancf_opt_source": source_digest(),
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
                            study.required_search)
            if key not in seen:
                seen.add(key)
                tasks.append((f"required_{key[:20]}",
                              ("required", study.base, structure, study.required_search, key)))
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


def finished(path: Path, task: tuple, actuation: str) -> dict | None:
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


