"""The inverse at control rate, part of ``ancf-opt bench inverse``: Newton (``newton``,
the default) side by side with the reduced trust region (``reduced``) on

* a 1,000-target path per robot: a circle of tip targets 1 mm apart, warm in sequence
  (the paper's stepped robot: centre (0.2, 0, 0.3) m, radius 0.02 m in the x-z plane; the
  tendon robot: its shipped circle, centre (0, 0, 0.38) m, radius 0.1 m, in the x-y
  plane): the sustained rate, the median and worst target, the shares over 1 ms and 5 ms;
* the shipped targets warm (the paper's trajectory, the tendon robot's circle) and random
  targets of the tendon robot spread over its workspace, cold;
* Exudyn's forward solve of the 16-element closed circle (the rolling-up at lambda = 2),
  measured in the same run, as the yardstick every time is divided by;
* on the random sets of both robots: the outcomes of both methods, Newton's first-order
  residual, and its actuation against IPOPT on the full-space NLP with the tip as a
  constraint (tol 1e-12, started from the reduced method's solution);
* the optimality residual per Newton iteration of a warm and a cold target, and where
  Newton's time goes per iteration.
"""
from __future__ import annotations

import dataclasses
import statistics
import time

import numpy as np

from ..inverse import InverseSolver, Weights
from ..inverse.nlp import FullSpaceNlp
from ..scene import Scene, inverse_problem, load_scene, target_shapes
from ..targets.shape import TargetShape, TipTarget, target_shape
from . import exudyn_reference
from .common import markdown_table

TENDON_SCENE = "problems/tendon_robot.toml"
"""The tendon robot of the rate path and the random cold set."""

PATH_TARGETS = 1000
PATH_SPACING = 1e-3
"""[m] between consecutive targets of the rate path."""

CIRCLES = {"paper": ((0.2, 0.0, 0.3), 0.02, (0, 2)), "tendon": ((0.0, 0.0, 0.38), 0.1, (0, 1))}
"""Per robot: the path's centre [m], radius [m] and the two structure axes of its plane."""

TENDON_RANDOM = 30
"""Random cold targets of the tendon robot (tensions uniform in 0.8 x the bounds)."""

IPOPT_WEIGHT_FACTOR = 1e4
"""With the tip a constraint the optimum does not move when the objective is scaled;
IPOPT gets it times this, O(1), because its tolerance is absolute."""

METHODS = {"Newton": "newton", "reduced": "reduced"}


def circle_path(scene: Scene, centre, radius: float, axes, count: int = PATH_TARGETS,
                spacing: float = PATH_SPACING) -> list[TargetShape]:
    """``count`` tip targets ``spacing`` apart on a circle (going round as often as it
    takes), each with the B-spline target shape of the scene's robot."""
    a, b = np.eye(3)[axes[0]], np.eye(3)[axes[1]]
    step = spacing / radius
    return [target_shape(TipTarget(tuple(np.asarray(centre) + radius * (
        np.cos(k * step) * a + np.sin(k * step) * b)), name=f"path {k}"),
        np.array(scene.base_position), np.array(scene.base_rotation), scene.length,
        scene.node_arc_positions) for k in range(count)]


def _solver(scene: Scene, method: str, **settings) -> InverseSolver:
    problem = inverse_problem(scene)
    return InverseSolver(dataclasses.replace(
        problem, settings=dataclasses.replace(problem.settings, method=method, **settings)))


def _second_starts(scene: Scene, targets) -> dict:
    """Newton cold on ``targets`` with the second start (``inverse.second_start``) and
    without, alternating target by target: how many took one, how many kept it, the
    largest objective ratio (first over kept) and the median and mean times [ms]."""
    on, off = _solver(scene, "newton"), _solver(scene, "newton", second_start=False)
    times: dict[str, list[float]] = {"on": [], "off": []}
    taken = kept = 0
    ratio = 1.0
    for target in targets:
        with_it, without = on.solve(target), off.solve(target)
        times["on"].append(1e3 * with_it.total_time_s)
        times["off"].append(1e3 * without.total_time_s)
        record = with_it.second_start
        if record is not None:
            taken += 1
            if record.kept == "second":
                kept += 1
                ratio = max(ratio, record.objective_first / record.objective_second)
    return {"targets": len(targets), "taken": taken, "kept": kept,
            "largest_objective_ratio": ratio,
            **{f"{k}_median_ms": statistics.median(v) for k, v in times.items()},
            **{f"{k}_mean_ms": statistics.mean(v) for k, v in times.items()}}


def _exudyn_ms(repeats: int) -> float | None:
    if not exudyn_reference.available():
        return None
    return exudyn_reference.rolling_up(16, 2.0, repeats)["solve_ms"]


def _times(results) -> dict:
    ms = [1e3 * r.total_time_s for r in results]
    return {"targets": len(ms), "median_ms": statistics.median(ms), "max_ms": max(ms),
            "over_1ms": sum(t > 1 for t in ms) / len(ms),
            "over_5ms": sum(t > 5 for t in ms) / len(ms),
            "outcomes": {o: sum(r.outcome == o for r in results)
                         for o in ("reached", "unreachable", "failed")},
            "worst_tip_error_L": max(r.tip_error_L for r in results),
            "median_iterations": statistics.median(r.iterations for r in results)}


def _path(solver: InverseSolver, path) -> dict:
    """The path warm in sequence after one cold solve of its first target (not timed)."""
    first = solver.solve(path[0])
    previous, results = first, []
    start = time.perf_counter()
    for target in path:
        result = solver.solve(target, previous)
        results.append(result)
        previous = result if result.outcome != "failed" else previous
    wall = time.perf_counter() - start
    return {**_times(results), "rate_per_s": len(path) / wall, "wall_s": wall}


def _breakdown(solver: InverseSolver, path) -> dict:
    """Where Newton's time goes on ``path`` (warm), per iteration [ms]."""
    newton, equilibria = solver.newton, solver.equilibria
    previous = solver.solve(path[0])
    forward0 = equilibria.forward_time_s
    parts0 = (newton.times.derivatives, newton.times.curvature, newton.times.step)
    iterations, start = 0, time.perf_counter()
    for target in path:
        previous = solver.solve(target, previous)
        iterations += previous.iterations
    total = time.perf_counter() - start
    per = 1e3 / max(iterations, 1)
    parts = {"forward solves": equilibria.forward_time_s - forward0,
             "derivatives (tangent, LU, dp/dx)": newton.times.derivatives - parts0[0],
             "curvature (adjoint, element and load Hessians)": newton.times.curvature
             - parts0[1],
             "quadratic model and active set": newton.times.step - parts0[2]}
    parts["Python and the rest"] = total - sum(parts.values())
    return {"targets": len(path), "iterations_per_target": iterations / len(path),
            "ms_per_iteration": {k: per * v for k, v in parts.items()},
            "ms_per_target": 1e3 * total / len(path)}


def _answers(newton: InverseSolver, reduced: InverseSolver, targets) -> dict:
    """Both methods cold on ``targets``: outcomes, Newton's first-order residual and its
    distance to IPOPT's tip-constrained optimum (relative to the largest actuator)."""
    problem = newton.problem
    ipopt = FullSpaceNlp(dataclasses.replace(problem, settings=dataclasses.replace(
        problem.settings, tolerance=1e-12)), tip_constraint=True)
    w = problem.settings.weights
    weights = Weights(w.tip, IPOPT_WEIGHT_FACTOR * w.shape, IPOPT_WEIGHT_FACTOR * w.effort)
    lower, upper = problem.actuation.bounds.arrays
    rows = {"targets": len(targets), "different_outcomes": 0, "reached": 0,
            "max_first_order_residual": 0.0, "max_ipopt_difference": 0.0,
            "ipopt_failures": 0, "newton_ms": [], "reduced_ms": []}
    for target in targets:
        mine, theirs = newton.solve(target), reduced.solve(target)
        rows["newton_ms"].append(1e3 * mine.total_time_s)
        rows["reduced_ms"].append(1e3 * theirs.total_time_s)
        rows["different_outcomes"] += mine.outcome != theirs.outcome
        if mine.outcome != "reached":
            continue
        rows["reached"] += 1
        rows["max_first_order_residual"] = max(
            rows["max_first_order_residual"],
            newton.newton.optimality(target.nodal_coordinates, w, mine.actuation,
                                     mine.forward, lower, upper))
        check = ipopt.solve(target.nodal_coordinates, weights, lower, upper,
                            ipopt.primal(theirs.forward.free_coordinates, theirs.actuation),
                            None)
        if not check.success:
            rows["ipopt_failures"] += 1
            continue
        rows["max_ipopt_difference"] = max(
            rows["max_ipopt_difference"],
            float(np.max(np.abs(check.moments - mine.actuation))
                  / np.max(np.abs(mine.actuation))))
    for key in ("newton_ms", "reduced_ms"):
        rows[key.replace("_ms", "_median_ms")] = statistics.median(rows.pop(key))
    return rows


def run_rate_benchmark(paper: Scene, randoms: list[TargetShape], repeats: int) -> dict:
    """Every measurement of the rate tables; ``randoms``: the paper robot's random set of
    ``bench inverse``."""
    tendon = load_scene(TENDON_SCENE)
    scenes = {"paper": paper, "tendon": tendon}
    report: dict = {"exudyn_ms": [_exudyn_ms(repeats)], "robots": {}}
    from .inverse import random_reachable_targets
    for robot, scene in scenes.items():
        print(f"  control rate, {robot} robot ...", flush=True)
        solvers = {name: _solver(scene, method) for name, method in METHODS.items()}
        path = circle_path(scene, *CIRCLES[robot])
        shipped = target_shapes(scene)
        random_set = randoms if robot == "paper" else random_reachable_targets(
            solvers["reduced"], scene, TENDON_RANDOM, 2026)
        entry = {"path": {}, "shipped_warm": {}, "random_cold": {}}
        for name, solver in solvers.items():
            entry["path"][name] = _path(solver, path)
            entry["shipped_warm"][name] = _times(solver.trajectory(shipped)[1:])
        entry["answers"] = _answers(solvers["Newton"], solvers["reduced"], random_set)
        entry["second_start"] = _second_starts(scene, random_set)
        newton = solvers["Newton"]
        warm = newton.trajectory(path[:2])[1]
        cold = newton.solve(random_set[0])
        entry["convergence"] = {"warm (1 mm on)": list(warm.optimality_history),
                                "cold (random 0)": list(cold.optimality_history)}
        entry["breakdown"] = _breakdown(newton, path[:200])
        report["robots"][robot] = entry
    report["exudyn_ms"].append(_exudyn_ms(repeats))
    return report


def _yardstick(report: dict) -> float | None:
    known = [t for t in report["exudyn_ms"] if t is not None]
    return statistics.median(known) if known else None


def _ratio(ms: float, report: dict) -> str:
    reference = _yardstick(report)
    return "-" if reference is None else f"{ms / reference:.2f}x"


def rate_table(report: dict) -> list[str]:
    rows = []
    for robot, entry in report["robots"].items():
        for name, s in entry["path"].items():
            rows.append([robot, name, f"{s['rate_per_s']:.0f}", s["median_ms"],
                         _ratio(s["median_ms"], report), s["max_ms"],
                         f"{100 * s['over_1ms']:.0f} %", f"{100 * s['over_5ms']:.0f} %",
                         f"{s['outcomes']['reached']}/{s['targets']}",
                         s["worst_tip_error_L"], s["median_iterations"]])
    reference = _yardstick(report)
    return [f"### Control rate: {PATH_TARGETS} targets {1e3 * PATH_SPACING:g} mm apart, "
            f"warm in sequence", "",
            "Circles: " + "; ".join(f"{robot} robot centre {list(c)} m, radius {r} m, "
                                    f"structure axes {a}" for robot, (c, r, a) in
                                    CIRCLES.items()) + ". Ratios to Exudyn's forward "
            "solve of the 16-element closed circle in the same run: " + (
                f"{reference:.3f} ms (median of the start and the end: "
                + ", ".join(f"{t:.3f}" for t in report["exudyn_ms"]) + " ms)."
                if reference is not None else "Exudyn is not installed (the `compare` "
                                              "extra), so no ratios."), "",
            markdown_table(["robot", "method", "targets / s", "median ms", "x Exudyn",
                            "worst ms", "> 1 ms", "> 5 ms", "reached",
                            "worst tip error / L", "median it."], rows)]


def targets_table(report: dict) -> list[str]:
    rows = []
    for robot, entry in report["robots"].items():
        for name in METHODS:
            shipped = entry["shipped_warm"][name]
            answers = entry["answers"]
            cold = answers["newton_median_ms" if name == "Newton" else "reduced_median_ms"]
            rows.append([robot, name, shipped["median_ms"],
                         _ratio(shipped["median_ms"], report),
                         entry["path"][name]["median_ms"],
                         _ratio(entry["path"][name]["median_ms"], report), cold,
                         _ratio(cold, report)])
    return ["### Targets against Exudyn's forward solve (same run)", "",
            "Shipped targets warm in sequence (the paper robot's trajectory, the tendon "
            "robot's circle of 12; the first excluded), the 1 mm path, and the random set "
            f"cold ({TENDON_RANDOM} tendon targets from tensions in 0.8 x the bounds; the "
            "paper robot's set of the tables above). Medians [ms].", "",
            markdown_table(["robot", "method", "shipped, warm", "x Exudyn", "1 mm path",
                            "x Exudyn", "random, cold", "x Exudyn"], rows)]


def answers_table(report: dict) -> list[str]:
    rows = []
    for robot, entry in report["robots"].items():
        a = entry["answers"]
        rows.append([robot, a["targets"], a["reached"], a["different_outcomes"],
                     a["max_first_order_residual"], a["max_ipopt_difference"],
                     a["ipopt_failures"]])
    return ["### Same or better answers (random sets, cold)", "",
            "Outcomes of Newton and the reduced method; on Newton's reached targets its "
            "scaled first-order residual (exact derivatives at the answer) and the largest "
            "actuator difference to IPOPT's optimum of the tip-constrained full-space NLP "
            "(tol 1e-12), relative to the largest actuator.", "",
            markdown_table(["robot", "targets", "reached", "outcomes differing",
                            "max first-order residual", "max difference to IPOPT",
                            "IPOPT not converged"], rows)]


def second_start_table(report: dict) -> list[str]:
    rows = []
    for robot, entry in report["robots"].items():
        a = entry["second_start"]
        rows.append([robot, a["targets"], a["taken"], a["kept"],
                     f"{a['largest_objective_ratio']:.3g}", a["on_median_ms"],
                     a["off_median_ms"], a["on_mean_ms"], a["off_mean_ms"]])
    return ["### Second start (random sets, cold)", "",
            "Newton cold with `inverse.second_start` (a cold solve whose optimality "
            "residual rose 100-fold on the way starts again from the reduced method's "
            "answer; the lower objective is kept) and without, alternating target by "
            "target: how many took a second start, how many kept it, the largest ratio of "
            "the first optimum's objective to the kept one, and the times [ms].", "",
            markdown_table(["robot", "targets", "second starts", "kept", "objective ratio",
                            "median, on", "median, off", "mean, on", "mean, off"], rows)]


def convergence_table(report: dict) -> list[str]:
    rows = []
    for robot, entry in report["robots"].items():
        for label, history in entry["convergence"].items():
            rows.append([robot, label, len(history) - 1,
                         " ".join(f"{h:.1e}" for h in history)])
    return ["### Newton's optimality residual per iteration", "",
            "max(scaled stationarity, |tip - target| / L) at each iterate: quadratic "
            "convergence squares it from step to step once it is small.", "",
            markdown_table(["robot", "target", "iterations", "residual per iterate"],
                           rows)]


def breakdown_table(report: dict) -> list[str]:
    rows = []
    for robot, entry in report["robots"].items():
        b = entry["breakdown"]
        rows.append([robot, b["iterations_per_target"], b["ms_per_target"],
                     *b["ms_per_iteration"].values()])
    names = list(next(iter(report["robots"].values()))["breakdown"]["ms_per_iteration"])
    return ["### Where Newton's time goes (first 200 targets of the path, warm)", "",
            markdown_table(["robot", "iterations / target", "ms / target",
                            *[f"{n} [ms / it.]" for n in names]], rows)]


TABLES = (rate_table, targets_table, answers_table, second_start_table, convergence_table,
          breakdown_table)
