"""``ancf-opt bench scaling``: build and solve time against element count (forward and
inverse statics), the per-iteration cost exponent, and what each "build only what the
scene needs" measure saves (the planar element, compiled element functions, the disk
cache of compiled code).

Writes ``scaling.md``, ``scaling.json`` and ``scaling.png``. Times are medians of
``repeats`` runs after the build.
"""
from __future__ import annotations

import copy
import platform
import statistics
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..element.element_functions import ElementFunctions
from ..inverse import InverseSolver
from ..model.codegen import temporary_cache
from ..output.files import ResultFolder
from ..scene import build_model, inverse_problem, load_cases, parse_scene, \
    read_scene_file, target_shapes
from ..statics.forward import ForwardSolver
from .common import write_report, ROLLING_UP, markdown_table


def _exponent(counts, costs) -> float:
    return float(np.polyfit(np.log(counts), np.log(costs), 1)[0])


def _forward(elements: int, repeats: int, compile_functions=True, planar="auto",
             lam: float = 1.0) -> dict:
    data = copy.deepcopy(ROLLING_UP)
    data["mesh"] = {"elements": elements, "planar": planar}
    data["cases"]["values"] = [lam]
    data["solver"] = {"compile": compile_functions}
    scene = parse_scene(data)
    ElementFunctions.build.cache_clear()
    start = time.perf_counter()
    model = build_model(scene)
    solver = ForwardSolver(model, scene.solver)
    build = time.perf_counter() - start
    (case,) = load_cases(scene)
    times, result = [], None
    for _ in range(repeats):
        result = solver.solve(case.loads)
        times.append(result.solve_time_s)
    solve = statistics.median(times)
    return {"elements": elements, "free": model.n_free, "build_s": build,
            "solve_ms": 1e3 * solve, "iterations": result.newton_iterations,
            "ms_per_iteration": 1e3 * solve / result.newton_iterations}


def _inverse_scene(trajectory: dict, elements: int, planar="auto") -> dict:
    data = copy.deepcopy(trajectory)
    data["mesh"] = {"elements": elements, "planar": planar}
    data["inverse"]["actuated_nodes"] = list(range(2, elements + 1, 2))
    data["targets"] = data["targets"][:4]
    return data


def _inverse(data: dict, repeats: int) -> dict:
    start = time.perf_counter()
    scene = parse_scene(data)
    solver = InverseSolver(inverse_problem(scene))
    build = time.perf_counter() - start
    targets = target_shapes(scene)
    warm, evaluations = [], []
    for _ in range(repeats):
        results = solver.trajectory(targets)
        warm.append(statistics.median(r.total_time_s for r in results[2:]))
        evaluations.append(statistics.median(r.evaluations for r in results[2:]))
    solve = statistics.median(warm)
    count = statistics.median(evaluations)
    # The unit of work is a forward solve (with its derivatives), for either method.
    return {"elements": scene.n_elements, "free": solver.problem.model.n_free,
            "method": solver.problem.settings.method,
            "build_s": build, "warm_ms": 1e3 * solve, "iterations": count,
            "ms_per_iteration": 1e3 * solve / count,
            "reached": all(r.reached for r in results)}


def _measures(trajectory: dict, repeats: int) -> list[list[str]]:
    """What each measure saves, 16 elements: (measure, with, without)."""
    measures = []
    planar, full = _forward(16, repeats), _forward(16, repeats, planar=False)
    measures.append(["forward: a planar scene on the planar element (4 coordinates per node), "
                     "against the 3D element with all 12 free",
                     f"{planar['solve_ms']:.1f} ms", f"{full['solve_ms']:.1f} ms"])
    vm = _forward(16, repeats, compile_functions=False)
    measures.append(["forward: compiled element functions, called through ctypes",
                     f"{planar['solve_ms']:.1f} ms", f"{vm['solve_ms']:.1f} ms (VM)"])
    closed = _forward(16, repeats, lam=2.0)
    measures.append(["forward: rolling-up lambda = 2 (closed circle), compiled, planar element",
                     f"{closed['solve_ms']:.1f} ms", ""])
    inverse_planar = _inverse(_inverse_scene(trajectory, 16), repeats)
    inverse_full = _inverse(_inverse_scene(trajectory, 16, planar=False), 1)
    measures.append(["inverse: warm target, planar element against the 3D element (all free)",
                     f"{inverse_planar['warm_ms']:.1f} ms",
                     f"{inverse_full['warm_ms']:.1f} ms"])
    measures.append(["inverse: build (planar element / 3D element)", f"{inverse_planar['build_s']:.2f} s",
                     f"{inverse_full['build_s']:.2f} s"])
    with temporary_cache():
        cold = _forward(16, 1)
        cached = _forward(16, 1)
    measures.append(["forward build: compiled code from the disk cache (second run)",
                     f"{cached['build_s']:.3f} s", f"{cold['build_s']:.2f} s (empty cache)"])
    return measures


def run_scaling_benchmark(trajectory_scene: Path, folder: ResultFolder, repeats: int = 5,
                          elements=(4, 8, 16, 32, 64, 128)) -> dict:
    trajectory = read_scene_file(trajectory_scene)
    report: dict = {"machine": platform.platform(), "repeats": repeats}
    report["forward"] = []
    for n in elements:
        report["forward"].append(_forward(n, repeats))
        print(f"  forward {n} el.", flush=True)
    report["inverse"] = []
    for n in (n for n in elements if n >= 8):
        report["inverse"].append(_inverse(_inverse_scene(trajectory, n), repeats))
        print(f"  inverse {n} el.", flush=True)
    report["measures"] = _measures(trajectory, repeats)
    write_report(folder, "scaling", report, _reportmarkdown_table(report),
                 ("scaling.png", lambda path: _plot(report, path)))
    return report


def _exponents(report: dict) -> list[str]:
    fwd, inv = report["forward"], report["inverse"]
    e_fwd = _exponent([r["elements"] for r in fwd], [r["ms_per_iteration"] for r in fwd])
    e_fwd_big = _exponent([r["elements"] for r in fwd if r["elements"] >= 32],
                          [r["ms_per_iteration"] for r in fwd if r["elements"] >= 32])
    e_inv = _exponent([r["elements"] for r in inv], [r["ms_per_iteration"] for r in inv])
    e_inv_big = _exponent([r["elements"] for r in inv if r["elements"] >= 32],
                          [r["ms_per_iteration"] for r in inv if r["elements"] >= 32])
    return [f"Per-iteration cost exponent in element count (log-log slope): forward "
            f"{e_fwd:.2f} over {fwd[0]['elements']}-{fwd[-1]['elements']} elements "
            f"({e_fwd_big:.2f} from 32 on); inverse {e_inv:.2f} over "
            f"{inv[0]['elements']}-{inv[-1]['elements']} ({e_inv_big:.2f} from 32 on)."]


def _forward_table(report: dict) -> list[str]:
    return ["### Forward statics, rolling-up lambda = 1 (structural, compiled, planar)", "",
            markdown_table(["elements", "free coordinates", "build s", "solve ms",
                            "Newton it.", "ms per iteration"],
                           [[r["elements"], r["free"], r["build_s"], r["solve_ms"],
                             r["iterations"], r["ms_per_iteration"]]
                            for r in report["forward"]])]


def _inverse_table(report: dict) -> list[str]:
    return [f"### Inverse statics ({report['inverse'][0]['method']} method), stepped robot, "
            "moments at every even node, warm targets", "",
            markdown_table(["elements", "free coordinates", "build s",
                            "warm ms per target (with check)", "forward solves",
                            "ms per forward solve", "all reached"],
                           [[r["elements"], r["free"], r["build_s"], r["warm_ms"],
                             r["iterations"], r["ms_per_iteration"], r["reached"]]
                            for r in report["inverse"]])]


def _measures_table(report: dict) -> list[str]:
    return ["### Build only what the scene needs (16 elements)", "",
            markdown_table(["measure", "with", "without"], report["measures"])]


TABLES = (_exponents, _forward_table, _inverse_table, _measures_table)
"""The parts of scaling.md, in order: each renders its part of the report."""


def _reportmarkdown_table(report: dict) -> str:
    parts = [f"Machine: {report['machine']}. Produced by `ancf-opt bench scaling` (medians "
             f"of {report['repeats']} runs after the build)."]
    for table in TABLES:
        parts += [""] + table(report)
    return "\n".join(parts) + "\n"


def _plot(report: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 4.5), layout="constrained")
    for key, label in (("forward", "forward (Newton iteration)"),
                       ("inverse", "inverse (forward solve with its derivatives)")):
        rows = report[key]
        n = np.array([r["elements"] for r in rows])
        cost = np.array([r["ms_per_iteration"] for r in rows])
        ax.loglog(n, cost, "o-", label=label)
    n = np.array([r["elements"] for r in report["forward"]])
    ax.loglog(n, report["forward"][-1]["ms_per_iteration"] * n / n[-1], "k--", lw=0.8,
              label="linear")
    ax.set_xlabel("elements")
    ax.set_ylabel("ms per iteration (median)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("Cost per iteration against element count", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
