"""``ancf-opt bench inverse``: the ten-target trajectory timed cold and warm, both NLP
formulations, the paper's ISM, and an actuator-limited variant.

Writes ``inverse.md``, ``inverse.json`` and ``inverse_times.png``. Times are medians of
``repeats`` runs after the build; tip errors are those of the forward check.
"""
from __future__ import annotations

import dataclasses
import platform
import statistics
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .bench import write_report, _markdown  # noqa: E402
from .inverse import InverseSolver  # noqa: E402
from .scene import Scene, inverse_problem, target_shapes  # noqa: E402


def _solver(scene: Scene, **settings) -> tuple[InverseSolver, float]:
    start = time.perf_counter()
    problem = inverse_problem(scene)
    if settings:
        problem = dataclasses.replace(problem,
                                      settings=dataclasses.replace(problem.settings, **settings))
    solver = InverseSolver(problem)
    return solver, time.perf_counter() - start


def _trajectory_rows(solver: InverseSolver, targets, repeats: int, method: str) -> dict:
    """Per target: median warm solve and check times over ``repeats`` trajectory runs."""
    runs = []
    totals = []
    for _ in range(repeats):
        start = time.perf_counter()
        runs.append(solver.trajectory(targets, method))
        totals.append(time.perf_counter() - start)
    rows = []
    for k, target in enumerate(targets):
        results = [run[k] for run in runs]
        rows.append({"target": target.name, "reached": results[-1].reached,
                     "tip_error_L": results[-1].tip_error_L,
                     "iterations": results[-1].iterations,
                     "solve_ms": 1e3 * statistics.median(r.solve_time_s for r in results),
                     "check_ms": 1e3 * statistics.median(r.forward_time_s for r in results),
                     "max_moment_Nm": float(np.max(np.abs(results[-1].moments))),
                     "active_bounds": results[-1].active_bounds,
                     "status": results[-1].status})
    return {"rows": rows, "total_s_median": statistics.median(totals)}


def run_inverse_benchmark(scene: Scene, out: Path, repeats: int = 5) -> dict:
    """Benchmark the inverse scene ``scene`` (the shipped trajectory by default)."""
    out.mkdir(parents=True, exist_ok=True)
    targets = target_shapes(scene)
    report: dict = {"machine": f"{platform.platform()}, {platform.processor() or 'cpu'}",
                    "repeats": repeats, "scene": scene.name, "targets": len(targets)}
    solver, build = _solver(scene)
    report["build_s"] = build
    print(f"  built in {build:.2f} s; warm trajectories ...", flush=True)
    report["nlp"] = _trajectory_rows(solver, targets, repeats, "nlp")
    report["ism"] = _trajectory_rows(solver, targets, 1, "ism")
    print("  cold solves ...", flush=True)
    report["cold"] = []
    for target in targets:
        times, result = [], None
        for _ in range(repeats):
            result = solver.solve(target)
            times.append(result.solve_time_s)
        report["cold"].append({"target": target.name, "iterations": result.iterations,
                               "solve_ms": 1e3 * statistics.median(times),
                               "tip_error_L": result.tip_error_L, "reached": result.reached})
    print("  penalty formulation and a 0.034 N m bound ...", flush=True)
    penalty, penalty_build = _solver(scene, formulation="penalty")
    report["penalty"] = _trajectory_rows(penalty, targets, 1, "nlp")
    report["penalty"]["build_s"] = penalty_build
    limited_scene = dataclasses.replace(scene, inverse=dataclasses.replace(
        scene.inverse, lower=(-0.034,) * len(scene.inverse.nodes),
        upper=(0.034,) * len(scene.inverse.nodes)))
    limited, _ = _solver(limited_scene)
    report["limited"] = _trajectory_rows(limited, targets, 1, "nlp")
    write_report(out, "inverse", report, _report_markdown(report),
                 lambda: _plot(report, out / "inverse_times.png"))
    return report


def _report_markdown(report: dict) -> str:
    nlp, cold = report["nlp"], report["cold"]
    warm = [r["solve_ms"] for r in nlp["rows"][2:]]
    parts = [f"Machine: {report['machine']}. Produced by `ancf-opt bench inverse` (repeats "
             f"{report['repeats']}, medians). Scene `{report['scene']}`, build (symbolic "
             f"functions, the IPOPT instance, forward solver) {report['build_s']:.2f} s.",
             "",
             f"Whole trajectory with forward checks, warm-started: "
             f"{nlp['total_s_median']:.3f} s; warm solves from target #3 on (secant "
             f"predictor): median {statistics.median(warm):.1f} ms per target.", "",
             "### Per target: NLP (default: equality formulation) against the paper's ISM",
             ""]
    parts.append(_markdown(
        ["target", "cold ms", "cold it.", "warm ms", "warm it.", "check ms",
         "tip error / L", "max moment [N m]", "ISM tip error / L", "ISM max moment [N m]"],
        [[w["target"], c["solve_ms"], c["iterations"], w["solve_ms"], w["iterations"],
          w["check_ms"], w["tip_error_L"], w["max_moment_Nm"], i["tip_error_L"],
          i["max_moment_Nm"]]
         for w, c, i in zip(nlp["rows"], cold, report["ism"]["rows"])]))
    parts += ["", "### Formulations and bounds (warm trajectory, tip error / L after the "
              "forward check)", ""]
    rows = []
    for name, key in (("equality (default)", "nlp"), ("penalty", "penalty"),
                      ("equality, bound 0.034 N m", "limited")):
        data = report[key]["rows"]
        rows.append([name, sum(r["reached"] for r in data),
                     max(r["tip_error_L"] for r in data),
                     sum(r["iterations"] for r in data),
                     sum(r["solve_ms"] for r in data),
                     ", ".join(r["target"] for r in data if not r["reached"]) or "-"])
    parts.append(_markdown(["formulation", "reached of 10", "max tip error / L",
                            "IPOPT it. (sum)", "solve ms (sum)", "not reached"], rows))
    return "\n".join(parts) + "\n"


def _plot(report: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 4.2), layout="constrained")
    names = [r["target"] for r in report["nlp"]["rows"]]
    x = np.arange(len(names))
    ax.bar(x - 0.2, [r["solve_ms"] for r in report["cold"]], 0.4, label="cold (continuation)")
    ax.bar(x + 0.2, [r["solve_ms"] for r in report["nlp"]["rows"]], 0.4, label="warm")
    ax.set_xticks(x, names)
    ax.set_yscale("log")
    ax.set_ylabel("IPOPT solve time [ms] (median)")
    ax.set_title("Inverse statics per target, NLP equality formulation", fontsize=10)
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
