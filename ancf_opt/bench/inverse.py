"""``ancf-opt bench inverse``: the inverse methods side by side in one run.

Sets: (a) the scene's target trajectory, warm-started in order (``repeats`` runs,
medians per target); (b) ``random`` reachable targets (forward solves of random moments
inside 0.8 x the bounds, seeded), each solved cold; (c) the same targets in sequence,
warm-started. Methods: Newton (the default), reduced with the trust region, reduced with
IPOPT, the full-space NLP, and, on (a), the paper's ISM. Times include the forward check.
Also the trajectory under a 0.034 N m bound, where the reduced method's time goes, and
the control-rate tables of :mod:`.inverse_rate` (both robots).

Writes ``inverse.md``, ``inverse.json`` and ``inverse_times.png``.
"""
from __future__ import annotations

import dataclasses
import os
import platform
import statistics
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..inverse import ActuatorBounds, InverseResult, InverseSolver
from ..output.files import ResultFolder
from ..scene import Scene, inverse_problem, target_shapes
from ..targets.shape import TargetShape, TipTarget, target_shape
from .common import markdown_table, write_report
from .inverse_rate import TABLES as RATE_TABLES, run_rate_benchmark

METHODS = {"Newton": {"method": "newton"},
           "reduced, trust region": {"method": "reduced", "reduced_solver": "trust-region"},
           "reduced, IPOPT": {"method": "reduced", "reduced_solver": "ipopt"},
           "full-space NLP": {"method": "nlp"}}


REDUCED = {"method": "reduced"}
"""The settings of the tables about the reduced method alone."""


def _solver(scene: Scene, **settings) -> tuple[InverseSolver, float]:
    start = time.perf_counter()
    problem = inverse_problem(scene)
    problem = dataclasses.replace(problem,
                                  settings=dataclasses.replace(problem.settings, **settings))
    solver = InverseSolver(problem)
    if problem.settings.method == "nlp":
        solver.nlp  # built on first use otherwise: count it in the build
    return solver, time.perf_counter() - start


def random_reachable_targets(solver: InverseSolver, scene: Scene, count: int, seed: int,
                             fraction: float = 0.8) -> list[TargetShape]:
    """Tip targets of forward solves under random moments inside ``fraction`` x the
    bounds (reachable by construction)."""
    problem = solver.problem
    rng = np.random.default_rng(seed)
    lower, upper = (fraction * b for b in problem.actuation.bounds.arrays)
    arc = scene.node_arc_positions
    targets = []
    for k in range(count):
        forward = solver.forward.solve(problem.loads(rng.uniform(lower, upper)))
        tip = problem.tip(forward.nodal_coordinates)
        targets.append(target_shape(TipTarget(tuple(tip), name=f"random {k}"),
                                    np.array(scene.base_position),
                                    np.array(scene.base_rotation), scene.length, arc))
    return targets


def _summary(results: list[InverseResult], times_ms: list[float]) -> dict:
    return {"targets": len(results), "reached": sum(r.reached for r in results),
            "outcomes": {o: sum(r.outcome == o for r in results)
                         for o in ("reached", "unreachable", "failed")},
            "worst_tip_error_L": max(r.tip_error_L for r in results),
            "median_ms": statistics.median(times_ms), "max_ms": max(times_ms),
            "median_iterations": statistics.median(r.iterations for r in results),
            "max_iterations": max(r.iterations for r in results),
            "median_evaluations": statistics.median(r.evaluations for r in results)}


def _trajectory(solver: InverseSolver, targets, repeats: int, method: str | None = None):
    """Per-target median total time [ms] over ``repeats`` warm trajectories, and the
    median wall time of a whole trajectory [s]."""
    runs, walls = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        runs.append(solver.trajectory(targets, method))
        walls.append(time.perf_counter() - start)
    times = [1e3 * statistics.median(run[k].total_time_s for run in runs)
             for k in range(len(targets))]
    return runs[-1], times, statistics.median(walls)


def _time_shares(solver: InverseSolver, run) -> dict:
    """Where the time of ``run()`` goes: forward solves, sensitivities, the rest."""
    equilibria = solver.equilibria
    forward0, sensitivity0, evaluations0 = (equilibria.forward_time_s,
                                            equilibria.sensitivity_time_s,
                                            equilibria.evaluations)
    start = time.perf_counter()
    results = run()
    total = time.perf_counter() - start
    forward = equilibria.forward_time_s - forward0
    sensitivity = equilibria.sensitivity_time_s - sensitivity0
    evaluations = equilibria.evaluations - evaluations0
    return {"targets": len(results), "total_ms_per_target": 1e3 * total / len(results),
            "evaluations_per_target": evaluations / len(results),
            "forward_ms_per_evaluation": 1e3 * forward / max(evaluations, 1),
            "sensitivity_ms_per_evaluation": 1e3 * sensitivity / max(evaluations, 1),
            "forward_share": forward / total, "sensitivity_share": sensitivity / total,
            "minimizer_and_glue_share": 1 - (forward + sensitivity) / total}


PRECISION_TOLERANCES = (1e-10, 1e-8, 1e-6)
"""The trust region's tolerances timed against each other (1e-10 is the default)."""

REFERENCE_TOLERANCE = 1e-13
"""The tolerance of the solutions the others' moments are compared with."""


def _precision_sweep(scene: Scene, sets: dict, repeats: int) -> list[dict]:
    """Time per target against the precision of the answer: the reduced method (trust
    region) at each of PRECISION_TOLERANCES, warm in sequence on every set, against its
    own solutions at REFERENCE_TOLERANCE (how far the looser answers' moments are from
    the converged minimizer; the tip error is the forward check's)."""
    rows = []
    reference = {}
    for tolerance in (REFERENCE_TOLERANCE, *PRECISION_TOLERANCES):
        solver, _ = _solver(scene, tolerance=tolerance, **REDUCED)
        for name, targets in sets.items():
            results, times, _ = _trajectory(solver, targets, repeats)
            if tolerance == REFERENCE_TOLERANCE:
                reference[name] = results
                continue
            summary = _summary(results, times)
            rows.append({"tolerance": tolerance, "set": name, "reached": summary["reached"],
                         "targets": summary["targets"], "median_ms": summary["median_ms"],
                         "median_evaluations": summary["median_evaluations"],
                         "worst_tip_error_L": summary["worst_tip_error_L"],
                         "max_moment_difference_Nm": max(
                             float(np.max(np.abs(r.actuation - c.actuation)))
                             for r, c in zip(results, reference[name]))})
    return rows


def _method_entry(scene: Scene, settings: dict, trajectory, randoms, repeats: int) -> dict:
    """One method on the three sets: (a) the trajectory warm, (b) random targets cold,
    (c) the same warm in sequence; with its build time."""
    solver, build = _solver(scene, **settings)
    entry = {"settings": settings, "build_s": build}
    results, times, wall = _trajectory(solver, trajectory, repeats)
    entry["trajectory"] = {**_summary(results, times), "wall_s_median": wall,
                           "per_target": [{"target": r.name, "ms": t,
                                           "iterations": r.iterations,
                                           "evaluations": r.evaluations,
                                           "tip_error_L": r.tip_error_L,
                                           "max_moment_Nm": float(np.max(np.abs(r.actuation))),
                                           "outcome": r.outcome}
                                          for r, t in zip(results, times)]}
    for key, run in (("random_cold", lambda: [solver.solve(t) for t in randoms]),
                     ("random_warm", lambda: solver.trajectory(randoms))):
        solved = run()
        entry[key] = _summary(solved, [1e3 * r.total_time_s for r in solved])
        entry[key]["ms"] = [1e3 * r.total_time_s for r in solved]
    return entry


def _ism_trajectory(solver: InverseSolver, trajectory) -> dict:
    """The paper's ISM on the trajectory, for the per-target table."""
    ism, ism_times, _ = _trajectory(solver, trajectory, 1, "ism")
    return {**_summary(ism, ism_times), "per_target": [
        {"target": r.name, "tip_error_L": r.tip_error_L,
         "max_moment_Nm": float(np.max(np.abs(r.actuation)))} for r in ism]}


BOUND_NM = 0.034
"""The moment bound [N m] of the bounded-trajectory table."""


def _bounded_trajectory(solver: InverseSolver, trajectory) -> list[dict]:
    bound = ActuatorBounds.symmetric(BOUND_NM, solver.problem.actuation.count)
    return [{"target": r.name, "outcome": r.outcome, "tip_error_L": r.tip_error_L,
             "active_bounds": r.active_bounds}
            for r in solver.trajectory(trajectory, bounds=bound)]


def run_inverse_benchmark(scene: Scene, folder: ResultFolder, repeats: int = 5,
                          random: int = 50, seed: int = 2026) -> dict:
    """Benchmark the inverse scene ``scene`` (the shipped trajectory by default): one
    measurement per table of ``inverse.md``."""
    trajectory = target_shapes(scene)
    report: dict = {"machine": f"{platform.platform()}, {platform.processor() or 'cpu'}, "
                               f"{os.cpu_count()} cores",
                    "load_average_start": os.getloadavg()[0], "repeats": repeats,
                    "scene": scene.name, "trajectory_targets": len(trajectory),
                    "random_targets": random, "seed": seed, "methods": {}}
    maker, _ = _solver(scene)
    randoms = random_reachable_targets(maker, scene, random, seed)
    for name, settings in METHODS.items():
        print(f"  {name}: build, trajectory, {random} cold, {random} warm ...", flush=True)
        report["methods"][name] = _method_entry(scene, settings, trajectory, randoms, repeats)
    solver, _ = _solver(scene, **REDUCED)
    report["ism_trajectory"] = _ism_trajectory(solver, trajectory)
    report["time_shares_random_warm"] = _time_shares(solver,
                                                     lambda: solver.trajectory(randoms))
    report["time_shares_trajectory"] = _time_shares(solver,
                                                    lambda: solver.trajectory(trajectory))
    report[f"bound_{BOUND_NM:g}"] = _bounded_trajectory(_solver(scene)[0], trajectory)
    print("  precision sweep ...", flush=True)
    report["precision"] = _precision_sweep(
        scene, {f"(a) trajectory ({len(trajectory)}, warm)": trajectory,
                f"(c) {random} random, warm": randoms}, repeats=3)
    report["control_rate"] = run_rate_benchmark(scene, randoms, repeats)
    report["load_average_end"] = os.getloadavg()[0]
    write_report(folder, "inverse", report, _reportmarkdown_table(report),
                 ("inverse_times.png", lambda path: _plot(report, path)))
    return report


def _methods_table(report: dict) -> list[str]:
    methods = report["methods"]
    rows = []
    for name, entry in methods.items():
        for key, label in (("trajectory", f"(a) trajectory ({report['trajectory_targets']}, "
                                          f"warm)"),
                           ("random_cold", f"(b) {report['random_targets']} random, cold"),
                           ("random_warm", f"(c) {report['random_targets']} random, warm")):
            s = entry[key]
            rows.append([name, label, f"{s['reached']}/{s['targets']}",
                         s["worst_tip_error_L"], s["median_ms"], s["max_ms"],
                         s["median_iterations"], s["max_iterations"],
                         s["median_evaluations"]])
    return ["### Methods side by side", "", markdown_table(
        ["method", "set", "reached", "worst tip error / L", "median ms", "max ms",
         "median it.", "max it.", "median forward solves"], rows), "",
        "Build and whole trajectory (warm, after the build): " + "; ".join(
            f"{name}: build {e['build_s']:.2f} s, trajectory "
            f"{e['trajectory']['wall_s_median']:.3f} s" for name, e in methods.items()) + "."]


def _per_target_table(report: dict) -> list[str]:
    methods = report["methods"]
    names = list(methods)
    ism = report["ism_trajectory"]["per_target"]
    rows = []
    for k, target in enumerate(methods[names[0]]["trajectory"]["per_target"]):
        row = [target["target"]]
        for name in names:
            t = methods[name]["trajectory"]["per_target"][k]
            row += [t["ms"], t["iterations"]]
        row += [target["tip_error_L"], target["max_moment_Nm"], ism[k]["tip_error_L"],
                ism[k]["max_moment_Nm"]]
        rows.append(row)
    header = ["target"]
    for name in names:
        header += [f"{name} ms", "it."]
    header += ["tip error / L", "max moment [N m]", "ISM tip error / L",
               "ISM max moment [N m]"]
    return ["### The trajectory per target", "", markdown_table(header, rows)]


def _time_shares_table(report: dict) -> list[str]:
    rows = []
    for key, label in (("time_shares_trajectory", "(a) trajectory"),
                       ("time_shares_random_warm", "(c) random, warm")):
        s = report[key]
        rows.append([label, s["total_ms_per_target"], s["evaluations_per_target"],
                     s["forward_ms_per_evaluation"], s["sensitivity_ms_per_evaluation"],
                     f"{100 * s['forward_share']:.0f} %", f"{100 * s['sensitivity_share']:.0f} %",
                     f"{100 * s['minimizer_and_glue_share']:.0f} %"])
    return ["### Where the reduced method's time goes (trust region)", "", markdown_table(
        ["set", "ms per target", "forward solves per target", "ms per forward solve",
         "ms per sensitivity", "forward", "sensitivity", "minimizer and glue"], rows)]


def _precision_table(report: dict) -> list[str]:
    return ["### Run time against precision (reduced, trust region)", "",
            f"Each set warm in sequence (3 runs, medians), at the trust region's "
            f"tolerance; moments compared with the solutions at tolerance "
            f"{REFERENCE_TOLERANCE:g}.", "", markdown_table(
                ["tolerance", "set", "reached", "median ms", "median forward solves",
                 "worst tip error / L", "max moment difference [N m]"],
                [[f"{r['tolerance']:g}", r["set"], f"{r['reached']}/{r['targets']}",
                  r["median_ms"], r["median_evaluations"], r["worst_tip_error_L"],
                  r["max_moment_difference_Nm"]] for r in report["precision"]])]


def _bounded_table(report: dict) -> list[str]:
    return [f"### The trajectory with |M| <= {BOUND_NM:g} N m (Newton)", "", markdown_table(
        ["target", "outcome", "tip error / L", "bounds active at nodes"],
        [[r["target"], r["outcome"], r["tip_error_L"],
          " ".join(map(str, r["active_bounds"])) or "-"]
         for r in report[f"bound_{BOUND_NM:g}"]])]


TABLES = (_methods_table, _per_target_table, _time_shares_table, _precision_table,
          _bounded_table)
"""The tables of inverse.md, in order: each renders its part of the report."""


def _reportmarkdown_table(report: dict) -> str:
    parts = [f"Machine: {report['machine']}; load average {report['load_average_start']:.2f} "
             f"at the start, {report['load_average_end']:.2f} at the end. Produced by "
             f"`ancf-opt bench inverse` (trajectory repeats {report['repeats']}, medians; "
             f"{report['random_targets']} random reachable targets, seed {report['seed']}, "
             f"one solve each). Scene `{report['scene']}`. Times include the forward check."]
    for table in TABLES:
        parts += [""] + table(report)
    for table in RATE_TABLES:
        parts += [""] + table(report["control_rate"])
    return "\n".join(parts) + "\n"


def _plot(report: dict, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8.0, 4.4), layout="constrained")
    names = list(report["methods"])
    sets = [("trajectory", "(a) trajectory"), ("random_cold", "(b) random, cold"),
            ("random_warm", "(c) random, warm")]
    width = 0.8 / len(names)
    for j, name in enumerate(names):
        entry = report["methods"][name]
        data = [[t["ms"] for t in entry["trajectory"]["per_target"]],
                entry["random_cold"]["ms"], entry["random_warm"]["ms"]]
        positions = np.arange(len(sets)) + (j - (len(names) - 1) / 2) * width
        box = ax.boxplot(data, positions=positions, widths=0.9 * width, patch_artist=True,
                         showfliers=True)
        for patch in box["boxes"]:
            patch.set_facecolor(f"C{j}")
            patch.set_alpha(0.6)
        ax.plot([], [], "s", color=f"C{j}", label=name)
    ax.set_xticks(range(len(sets)), [label for _, label in sets])
    ax.set_yscale("log")
    ax.set_ylabel("time per target incl. forward check [ms]")
    ax.set_title(f"Inverse statics per target, scene {report['scene']}", fontsize=10)
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
