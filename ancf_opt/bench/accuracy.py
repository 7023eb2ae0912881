"""``ancf-opt bench accuracy``: error against an exact reference versus build and solve
time, over element count, elastic model and quadrature order.

Cases: the rolling-up (lambda = 0.5, 1, 2; exact arc), the tip force (alpha = 1, 5, 10;
extensible elastica by scipy's solve_bvp) and the stepped robot (lambda = 0.5, 1; exact
chain of arcs), all bending about body y; and, on the 3D structural element, the
rolling-up and straight channel cables' arcs turned about the robot's axis (TURNS), so
that an accuracy figure cannot hold for one bending direction only. Writes
``accuracy.md``, ``accuracy.json`` and ``accuracy_pareto.png``.
Solve times are medians of ``repeats`` solves after the build; the structural model runs
compiled, the continuum model in CasADi's VM (compiling it does not pay, see
``forward.md``).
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
from ..output.files import ResultFolder
from ..scene import build_model, load_cases, parse_scene
from ..statics.forward import ForwardSolver
from ..validation.paper_problems import stepped_robot_exact_tip, stepped_robot_scene
from ..validation.references import chain_of_arcs_tip, circular_arc_tip, elastica_tip_force
from .common import write_report, EA, EI, LENGTH, ROLLING_UP, markdown_table, observed_order

FORMULATIONS = {
    "structural, 3 Gauss points (default)": ({"model": "structural"}, True),
    "structural, 5 Gauss points": ({"model": "structural", "axial_points": 5}, True),
    "continuum (fibre_stretch), 3 axial points": (
        {"model": "continuum", "axial_points": 3}, False),
    "continuum (fibre_stretch), 5 axial points": ({"model": "continuum"}, False),
}
CONTINUUM_MAX_ELEMENTS = 16
TURNS = (0.0, 15.0, 30.0, 45.0, 60.0, 90.0, 120.0)
"""Angles [deg] about the robot's axis, from body y towards body z, of the turned cases."""
TURN_ELEMENTS = (8, 16, 32, 64)
CABLE_OFFSET = 0.008
"""[m] of the turned channel cables (inside the 10 mm radius)."""
TURN_TOLERANCES = {"residual_tolerance": 1e-11, "step_tolerance": 1e-11}
"""Below the 64-element errors (about 1e-9 L), so the table shows discretization."""


def _cases():
    """(family, scene dict without mesh/elastic/solver, exact tip per case value)."""
    rolling = copy.deepcopy(ROLLING_UP)
    yield "rolling-up", rolling, lambda value, loads: circular_arc_tip(
        value * np.pi / LENGTH, LENGTH)
    force = copy.deepcopy(ROLLING_UP)
    force["loads"] = [{"kind": "force", "node": "tip", "direction": [0.0, 0.0, -1.0],
                       "magnitude": 1.0, "unit": "EI/L^2"}]
    force["cases"] = {"parameter": "alpha", "values": [1.0, 5.0, 10.0]}
    yield "tip force", force, lambda value, loads: elastica_tip_force(
        value * EI / LENGTH**2, LENGTH, EI, EA)
    yield "stepped", stepped_robot_scene(1), lambda value, loads: stepped_robot_exact_tip(
        float(loads[1]))


def _scene(data: dict, elements: int, elastic: dict, compile_functions: bool,
           stepped: bool) -> dict:
    data = copy.deepcopy(data)
    if stepped:
        per_segment = elements // 16
        data["geometry"]["outer_diameter"] = [0.02] * per_segment + [0.01] * per_segment
    data["mesh"] = {"elements": elements}
    data["elastic"] = elastic
    data["solver"] = {"compile": compile_functions}
    return parse_scene(data)


def _turned_cases():
    """(case, scene dict for a turn [deg], exact tip (3,) [m] for a turn): the rolling-up
    at lambda = 1 and 2 with the moment about (0, cos, sin) of the turn, and a straight
    channel cable at the turn's angle bending the robot into a quarter and a half circle
    (every section carries T d and the compression T: curvature T d / EI per reference
    length, stretch 1 - T / EA)."""
    def turn_of(angle):
        c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])

    for value in (1.0, 2.0):
        def scene(angle, value=value):
            data = copy.deepcopy(ROLLING_UP)
            c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
            data["loads"][0]["direction"] = [0.0, float(c), float(s)]
            data["cases"] = {"parameter": "lambda", "values": [value]}
            return data
        yield (f"rolling-up lambda={value:g}", scene,
               lambda angle, value=value: turn_of(angle) @ circular_arc_tip(
                   value * np.pi / LENGTH, LENGTH))
    for name, turns in (("quarter", 0.25), ("half", 0.5)):
        tension = 2 * np.pi * turns * EI / (LENGTH * CABLE_OFFSET)

        def scene(angle, tension=tension):
            data = copy.deepcopy(ROLLING_UP)
            del data["loads"], data["cases"]
            data["cables"] = [{"offset": CABLE_OFFSET, "angle": angle, "guides": "channel",
                               "tension": tension}]
            return data

        def exact(angle, tension=tension):
            planar = chain_of_arcs_tip(np.array([tension * CABLE_OFFSET / EI]),
                                       np.array([LENGTH]))
            # Bending towards the cable's side: body y turned by the angle.
            return (1 - tension / EA) * (turn_of(angle) @ np.array([planar[0], -planar[2], 0.0]))
        yield f"channel cable, {name} circle", scene, exact


def _turned_rows() -> list[dict]:
    rows = []
    for case, scene_of, exact in _turned_cases():
        for angle in TURNS:
            for n in TURN_ELEMENTS:
                data = scene_of(angle)
                data["mesh"] = {"elements": n, "planar": False}
                data["solver"] = dict(TURN_TOLERANCES, compile=True)
                scene = parse_scene(data)
                model = build_model(scene)
                result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
                rows.append({"case": case, "turn_deg": angle, "elements": n,
                             "converged": result.converged,
                             "tip_error_L": float(np.linalg.norm(
                                 model.tip_position(result.nodal_coordinates) - exact(angle))
                                 / LENGTH),
                             "newton_iterations": result.newton_iterations})
        print(f"  turned: {case}", flush=True)
    return rows


def _turned_table(rows: list[dict]) -> str:
    cells = []
    for case in dict.fromkeys(r["case"] for r in rows):
        for angle in TURNS:
            sel = [r for r in rows if r["case"] == case and r["turn_deg"] == angle]
            errors = [r["tip_error_L"] if r["converged"] else "n.c." for r in sel]
            fit = [r for r in sel if r["converged"] and 8 <= r["elements"] <= 32]
            order = observed_order([r["elements"] for r in fit],
                                   [r["tip_error_L"] for r in fit]) if len(fit) > 1 else ""
            cells.append([case, f"{angle:g}", *errors, order])
    return markdown_table(["case", "turn deg", *[f"{n} el." for n in TURN_ELEMENTS],
                           "order (8-32)"], cells)


def _convergence_rows(repeats: int, elements) -> list[dict]:
    """Every case, formulation and mesh: tip error / L against the exact reference, build
    time and median solve time."""
    rows = []
    for family, data, exact in _cases():
        stepped = family == "stepped"
        counts = [n for n in elements if not stepped or n % 16 == 0]
        for name, (elastic, compile_functions) in FORMULATIONS.items():
            for n in counts:
                if not compile_functions and n > CONTINUUM_MAX_ELEMENTS:
                    continue
                scene = _scene(data, n, elastic, compile_functions, stepped)
                ElementFunctions.build.cache_clear()   # time the symbolic build itself
                start = time.perf_counter()
                model = build_model(scene)
                solver = ForwardSolver(model, scene.solver)
                build = time.perf_counter() - start
                for case in load_cases(scene):
                    times, result = [], None
                    for _ in range(repeats):
                        result = solver.solve(case.loads)
                        times.append(result.solve_time_s)
                    error = float(np.linalg.norm(result.nodal_coordinates[-12:-9]
                                                 - exact(case.value, case.loads)) / LENGTH)
                    rows.append({"case": f"{family} {case.name}", "family": family,
                                 "formulation": name, "elements": n,
                                 "converged": result.converged, "tip_error_L": error,
                                 "newton_iterations": result.newton_iterations,
                                 "build_s": build,
                                 "solve_ms": 1e3 * statistics.median(times)})
                print(f"  {family:10s} {name:40s} {n:3d} el.", flush=True)
    return rows


def run_accuracy_benchmark(folder: ResultFolder, repeats: int = 5,
                           elements=(4, 8, 16, 32, 64)) -> dict:
    report = {"machine": platform.platform(), "repeats": repeats,
              "rows": _convergence_rows(repeats, elements), "turned": _turned_rows()}
    write_report(folder, "accuracy", report, _reportmarkdown_table(report),
                 ("accuracy_pareto.png", lambda path: _plot(report, path)))
    return report


def _pareto(rows: list[dict]) -> list[dict]:
    """Rows that no other row beats in both error and solve time."""
    return [r for r in rows if not any(o["tip_error_L"] <= r["tip_error_L"]
                                       and o["solve_ms"] < r["solve_ms"] for o in rows)]


def _order_table(report: dict) -> list[str]:
    rows = report["rows"]
    order_rows = []
    for case in dict.fromkeys(r["case"] for r in rows):
        cells = [case]
        for name in FORMULATIONS:
            sel = [r for r in rows if r["case"] == case and r["formulation"] == name
                   and r["converged"] and (8 <= r["elements"] <= 32 or r["family"] == "stepped")]
            cells.append(observed_order([r["elements"] for r in sel], [r["tip_error_L"] for r in sel])
                         if len(sel) > 1 and min(r["tip_error_L"] for r in sel) > 0 else "")
        order_rows.append(cells)
    return ["### Observed convergence order (slope of log error against log elements, "
            "8 to 32 elements; stepped: 16 to 64; continuum: 8 to 16, against the "
            "rod's references, which it does not converge to beyond: forward.md has it "
            "under refinement against its own limit)", "",
            markdown_table(["case", *FORMULATIONS], order_rows)]


def _turned_section(report: dict) -> list[str]:
    return ["### Turned about the robot's axis (3D structural element, compiled)", "",
            "The cases above all bend about body y. Here the rolling-up's moment is about "
            "(0, cos a, sin a) in the section and the channel cable (offset "
            f"{1e3 * CABLE_OFFSET:g} mm, straight) sits at angle a from body y, against "
            "the exact arc turned by a; tip error / L, tolerances "
            f"{TURN_TOLERANCES['step_tolerance']:g}.", "",
            _turned_table(report["turned"])]


def _pareto_table(report: dict) -> list[str]:
    rows = report["rows"]
    front_rows = []
    for case in dict.fromkeys(r["case"] for r in rows):
        for r in sorted(_pareto([x for x in rows if x["case"] == case and x["converged"]]),
                        key=lambda x: x["solve_ms"]):
            front_rows.append([case, r["formulation"], r["elements"], r["tip_error_L"],
                               r["solve_ms"]])
    return ["### Pareto front per case (no other run is both faster and more accurate)", "",
            markdown_table(["case", "formulation", "elements", "tip error / L", "solve ms"],
                           front_rows)]


def _all_runs_table(report: dict) -> list[str]:
    return ["### All runs", "", markdown_table(
        ["case", "formulation", "elements", "tip error / L", "Newton it.", "build s",
         "solve ms"],
        [[r["case"], r["formulation"], r["elements"],
          r["tip_error_L"] if r["converged"] else "not converged", r["newton_iterations"],
          r["build_s"], r["solve_ms"]] for r in report["rows"]])]


TABLES = (_order_table, _turned_section, _pareto_table, _all_runs_table)
"""The tables of accuracy.md, in order: each renders its part of the report."""


def _reportmarkdown_table(report: dict) -> str:
    parts = [f"Machine: {report['machine']}. Produced by `ancf-opt bench accuracy` (solve "
             f"times: median of {report['repeats']} solves after the build; structural "
             f"compiled, continuum in the VM)."]
    for table in TABLES:
        parts += [""] + table(report)
    return "\n".join(parts) + "\n"


def _plot(report: dict, path: Path) -> None:
    families = list(dict.fromkeys(r["family"] for r in report["rows"]))
    fig, axes = plt.subplots(1, len(families), figsize=(5.0 * len(families), 4.6),
                             squeeze=False, layout="constrained")
    markers = dict(zip(FORMULATIONS, "os^DP"))
    for ax, family in zip(axes[0], families):
        # The hardest case of each family (lambda = 2, alpha = 10, stepped lambda = 1).
        case = [r["case"] for r in report["rows"] if r["family"] == family][-1]
        rows = [r for r in report["rows"] if r["case"] == case and r["converged"]]
        for name in FORMULATIONS:
            sel = [r for r in rows if r["formulation"] == name]
            if sel:
                ax.loglog([r["solve_ms"] for r in sel],
                          [max(r["tip_error_L"], 1e-12) for r in sel], markers[name],
                          ms=4, alpha=0.7, label=name)
        front = sorted(_pareto(rows), key=lambda r: r["solve_ms"])
        ax.loglog([r["solve_ms"] for r in front], [r["tip_error_L"] for r in front], "k-",
                  lw=1, label="Pareto front")
        ax.set_title(case, fontsize=10)
        ax.set_xlabel("solve time after build [ms] (median)")
        ax.set_ylabel("tip error / L")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Error against solve time, hardest case of each family", fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
