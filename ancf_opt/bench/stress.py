"""``ancf-opt bench stress``: the scenes a user's hardest problems would hit.

Every case ends in one of three verdicts: ``ok`` (converged, and within its tolerance
where an exact answer exists), ``reported`` (not converged or not reached, with the
solver's reason) or ``WRONG`` (converged but outside the tolerance of the exact answer:
a silently wrong result, which the grid exists to catch). Each solve runs under an
iteration and time budget. Writes ``stress.md`` and ``stress.json``.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import platform
import time
from typing import Callable

import numpy as np

from ..inverse import InverseSolver
from ..output.files import ResultFolder
from ..scene import SceneError, build_model, inverse_problem, load_cases, parse_scene, \
    target_shapes
from ..statics.forward import ForwardSolver
from ..validation.references import circular_arc_tip, director_rod_arc_tip, \
    elastica_tip_force
from .common import write_report, EA, EI, LENGTH, ROLLING_UP, markdown_table

BUDGET = {"max_iterations": 2000, "time_limit_s": 60.0}
HANGING = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]


@dataclasses.dataclass(frozen=True)
class StressCase:
    """A scene dict, its exact tip per case value (or None) and the tolerance / L."""

    name: str
    scene: dict
    exact: Callable[[float, dict], np.ndarray] | None = None
    tolerance: float = 1e-3


def _rolling(elements=16, values=(1.0,), elastic=None, material=None, geometry=None):
    data = copy.deepcopy(ROLLING_UP)
    data["mesh"] = {"elements": elements}
    data["cases"]["values"] = list(values)
    data["solver"] = {"compile": elastic is None, **BUDGET}
    if elastic:
        data["elastic"] = elastic
    data["material"].update(material or {})
    data["geometry"].update(geometry or {})
    return data


def _arc(value, data):
    length = data["geometry"]["length"]
    return circular_arc_tip(value * np.pi / length, length)


def _director_rod(value, data):
    """The continuum element's own limit (fibre stretch, section stretch) under the
    rolling-up moment: its reference, not the rod's arc (see docs/model.md)."""
    material, geometry = data["material"], data["geometry"]
    length, radius = geometry["length"], geometry["outer_diameter"] / 2
    young = material["youngs_modulus"]
    moment = value * np.pi * young * np.pi * radius**4 / 4 / length
    return director_rod_arc_tip(moment, young, material["poissons_ratio"], radius, 0.0,
                                length)[0]


def forward_cases() -> list[StressCase]:
    cases = []
    for lam in (3.0, 4.0):
        for n in (16, 32):
            cases.append(StressCase(f"rolling-up lambda={lam:g}, {n} el.",
                                    _rolling(n, (lam,)), _arc, 2e-3 if n == 16 else 1e-4))
    for alpha in (20.0, 50.0):
        data = _rolling(16, (alpha,))
        data["loads"] = [{"kind": "force", "node": "tip", "direction": [0.0, 0.0, -1.0],
                          "magnitude": 1.0, "unit": "EI/L^2"}]
        data["cases"]["parameter"] = "alpha"
        cases.append(StressCase(f"tip force alpha={alpha:g}", data,
                                lambda v, d: elastica_tip_force(v * EI / LENGTH**2, LENGTH,
                                                                EI, EA), 1e-3))
    for nu in (0.0, 0.3, 0.45, 0.49):
        cases.append(StressCase(f"nu={nu:g}, structural, lambda=1",
                                _rolling(16, material={"poissons_ratio": nu}), _arc, 1e-4))
        cases.append(StressCase(
            f"nu={nu:g}, continuum, 32 el., lambda=1 (against its director-rod limit)",
            _rolling(32, elastic={"model": "continuum"}, material={"poissons_ratio": nu}),
            _director_rod, 2e-3))
    for slenderness in (5, 20, 50, 200):
        cases.append(StressCase(f"L/D={slenderness}, lambda=1",
                                _rolling(16, geometry={"outer_diameter": LENGTH / slenderness}),
                                _arc, 1e-4))
    for wall in (0.001, 0.002):
        cases.append(StressCase(f"tube D=20 mm, wall {wall * 1e3:g} mm, lambda=1",
                                _rolling(16, geometry={"inner_diameter": 0.02 - 2 * wall}),
                                _arc, 1e-4))
    combined = _rolling(16)
    combined["loads"] = [
        {"kind": "moment", "node": "tip", "direction": [0.0, 1.0, 0.0], "magnitude": 1.0,
         "unit": "pi*EI/L"},
        {"kind": "moment", "node": "tip", "direction": [1.0, 0.0, 0.0], "magnitude": 0.5,
         "unit": "pi*EI/L"},
        {"kind": "force", "node": "tip", "direction": [0.0, 1.0, 0.0], "magnitude": 2.0,
         "unit": "EI/L^2"}]
    cases.append(StressCase("bending + torsion + out-of-plane force", combined))
    for name, rotation, g in (("hanging", HANGING, [0.0, 0.0, -9.81]),
                              ("horizontal", None, [0.0, 0.0, -9.81])):
        data = _rolling(16)
        data["material"]["density"] = 1200.0 * 20   # heavy: tip deflection ~ L / 2
        data["loads"] = [{"kind": "gravity", "direction": g, "magnitude": 1.0,
                          "frame": "structure"}]
        if rotation:
            data["base"] = {"rotation": rotation}
        cases.append(StressCase(f"gravity, {name}, 20x polyurethane density", data))
    return cases


def _run_forward(case: StressCase) -> dict:
    try:
        scene = parse_scene(case.scene)
    except SceneError as err:
        return {"verdict": "reported", "status": f"scene rejected: {err}"}
    solver = ForwardSolver(build_model(scene), scene.solver)
    (load_case,) = load_cases(scene)
    result = solver.solve(load_case.loads)
    record = {"converged": result.converged, "status": result.status,
              "newton_iterations": result.newton_iterations,
              "load_steps": result.load_steps, "failed_steps": result.failed_steps,
              "residual": result.residual_norm, "solve_s": result.solve_time_s,
              "finite": bool(np.all(np.isfinite(result.nodal_coordinates)))}
    if case.exact is not None:
        record["error_L"] = float(np.linalg.norm(
            result.nodal_coordinates[-12:-9] - case.exact(load_case.value, case.scene))
            / case.scene["geometry"]["length"])
        record["tolerance_L"] = case.tolerance
    if not result.converged:
        record["verdict"] = "reported"
    elif not record["finite"] or record.get("error_L", 0.0) > case.tolerance:
        record["verdict"] = "WRONG"
    else:
        record["verdict"] = "ok"
    return record


def inverse_cases(trajectory: dict) -> list[tuple[str, dict, bool]]:
    """(name, scene dict, expected reachable) for targets near and beyond the workspace."""
    cases = []
    first = copy.deepcopy(trajectory)
    first["targets"] = [trajectory["targets"][0]]
    cases.append(("near the workspace boundary (#1, tip 0.9994 L from the base)", first, True))
    near = copy.deepcopy(trajectory)
    near["targets"] = [{"name": "0.98 L out, 60 deg", "tip": [
        0.98 * LENGTH * math.sin(math.radians(60)), 0.0,
        0.98 * LENGTH * math.cos(math.radians(60))]}]
    cases.append(("at the workspace boundary (tip 0.98 L from the base, 60 deg off the axis)", near,
                  True))
    limited = copy.deepcopy(trajectory)
    limited["inverse"]["max_moment"] = 0.01
    limited["targets"] = [trajectory["targets"][-1]]
    cases.append(("outside the bounded workspace (bound 0.01 N m, target #10)", limited,
                  False))
    beyond = copy.deepcopy(trajectory)
    beyond["targets"] = [{"name": "beyond L", "tip": [0.3, 0.0, 0.3]}]
    cases.append(("beyond the robot length (tip 1.06 L from the base)", beyond, False))
    return cases


def _run_inverse(scene_dict: dict, reachable: bool) -> dict:
    try:
        scene = parse_scene(scene_dict)
    except SceneError as err:
        return {"verdict": "reported" if not reachable else "WRONG",
                "status": f"scene rejected: {err}"}
    solver = InverseSolver(inverse_problem(scene))
    (result,) = solver.trajectory(target_shapes(scene))
    record = {"converged": result.reached, "outcome": result.outcome, "status": result.status,
              "newton_iterations": result.iterations, "error_L": result.tip_error_L,
              "solve_s": result.total_time_s, "active_bounds": result.active_bounds,
              "finite": bool(np.all(np.isfinite(result.actuation)))}
    # Reached where expected, or decided unreachable where expected: ok. Reached where
    # the target is known to be out of reach: wrong. Anything else is reported.
    expected = result.reached if reachable else result.outcome == "unreachable"
    wrong = not reachable and result.reached
    record["verdict"] = "WRONG" if wrong else "ok" if expected else "reported"
    return record


def run_stress_benchmark(trajectory_scene: dict, folder: ResultFolder) -> dict:
    rows = []
    for case in forward_cases():
        start = time.perf_counter()
        record = _run_forward(case)
        rows.append({"case": case.name, "kind": "forward",
                     "wall_s": time.perf_counter() - start, **record})
        print(f"  {case.name}: {record['verdict']}", flush=True)
    for name, data, reachable in inverse_cases(trajectory_scene):
        start = time.perf_counter()
        record = _run_inverse(data, reachable)
        rows.append({"case": name, "kind": "inverse", "wall_s": time.perf_counter() - start,
                     **record})
        print(f"  {name}: {record['verdict']}", flush=True)
    report = {"machine": platform.platform(), "rows": rows,
              "ok": sum(r["verdict"] == "ok" for r in rows),
              "reported": sum(r["verdict"] == "reported" for r in rows),
              "wrong": sum(r["verdict"] == "WRONG" for r in rows)}
    write_report(folder, "stress", report, _reportmarkdown_table(report))
    return report


def _reportmarkdown_table(report: dict) -> str:
    rows = report["rows"]
    parts = [f"Machine: {report['machine']}. Produced by `ancf-opt bench stress`. "
             f"{len(rows)} cases: {report['ok']} ok, {report['reported']} reported as not "
             f"converged or not reached (with the reason), {report['wrong']} wrong.", ""]
    parts.append(markdown_table(
        ["case", "verdict", "iterations", "load steps", "residual", "error / L",
         "tolerance / L", "wall s", "status"],
        [[r["case"], r["verdict"], r.get("newton_iterations", ""), r.get("load_steps", ""),
          r.get("residual", ""), r.get("error_L", ""), r.get("tolerance_L", ""),
          r["wall_s"], r["status"].replace("|", "/")] for r in rows]))
    return "\n".join(parts) + "\n"
