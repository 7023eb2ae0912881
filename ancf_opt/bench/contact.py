"""What obstacles cost (issue 25), as tables of ``bench forward`` and ``bench inverse``:
the same scene solved without an obstacle, with one it never touches (contacts open)
and with one it leans on (contacts closed), at 16 and 32 elements, each timed as the
median of ``repeats`` solves in the same run (ratios to the run without the obstacle);
and the rod pressed over a cylinder against the shooting solution, error against time.
"""
from __future__ import annotations

import copy
import statistics
import time
import tomllib
from pathlib import Path

import numpy as np

from ..contact import contact_of
from ..inverse import InverseSolver
from ..scene import build_model, inverse_problem, load_cases, parse_scene, scene_solver, \
    target_shapes
from ..validation.contact import cylinder_wrap
from .common import EA, EI, LENGTH, ROLLING_UP, markdown_table

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
MESHES = (16, 32)

WALL = {"name": "wall", "kind": "half-space", "normal": [-1.0, 0.0, 0.0]}
WALLS = {"no obstacle": None, "wall at X = 0.2 m (open)": [0.2, 0.0, 0.0],
         "wall at X = 0.04 m (closed)": [0.04, 0.0, 0.0]}
"""The forward cases: problems/contact_wall.toml (scale 1) without its wall, with the
wall moved out of reach, and moved 5 mm closer than shipped (so that it closes on every mesh)."""

POSTS = {"no obstacle": None, "post at X = 0.3 m (open)": 0.3,
         "post at X = 0.07 m (as shipped)": 0.07}
"""The inverse cases: problems/contact_reach.toml's trajectory without the post, with
it out of reach, and as shipped."""


def _on_mesh(name: str, elements: int) -> dict:
    """A shipped scene on ``elements`` elements, with every cable's termination node
    moved to the same arc position (the shipped scenes have 16 elements; on 32 a
    termination at node 9 would end a segment at L/4, another robot)."""
    data = tomllib.loads((PROBLEMS / name).read_text())
    shipped = data["mesh"]["elements"]
    data["mesh"]["elements"] = elements
    for cable in data.get("cables", []):
        node = cable.get("termination", "tip")
        if node != "tip":
            cable["termination"] = (node - 1) * elements // shipped + 1
    return data


def contact_forward_table(report: dict, elements, repeats: int,
                          compile_functions: bool) -> None:
    """Forward solves of the tendon robot at scale 1 beside the wall; then the wrap."""
    rows = []
    for n in MESHES:
        for label, point in WALLS.items():
            data = _on_mesh("contact_wall.toml", n)
            data["cases"]["values"] = [1.0]
            data["solver"] = {"compile": compile_functions}
            data["obstacles"] = [] if point is None else [{**WALL, "point": point}]
            scene = parse_scene(data, "contact_wall")
            solver = scene_solver(scene, build_model(scene))
            loads = load_cases(scene)[0].loads
            result = solver.solve(loads)
            times = [solver.solve(loads).solve_time_s for _ in range(repeats)]
            contact = contact_of(result)
            rows.append({"elements": n, "case": label, "converged": result.converged,
                         "newton_iterations": result.newton_iterations,
                         "load_steps": result.load_steps,
                         "touching": 0 if contact is None else int(contact.active.sum()),
                         "solve_ms_median": 1e3 * statistics.median(times)})
            print(f"  contact forward {n} el, {label}: {rows[-1]['solve_ms_median']:.1f} ms",
                  flush=True)
    report["contact_forward"] = rows
    report["contact_wrap"] = _wrap_rows(repeats, compile_functions)


def _wrap_rows(repeats: int, compile_functions: bool) -> list[dict]:
    """The rod pressed over a cylinder by 15 N (tests/test_contact.py) against
    validation/contact.py: tip error and solve time per mesh."""
    force, radius, clearance, x = 15.0, 0.3, 0.005, 0.12
    wrap = radius + 0.01
    reference = cylinder_wrap(force, LENGTH, EI, EA, wrap, (x, -(wrap + clearance)))
    obstacle = {"kind": "capsule", "start": [x, -1.0, -(wrap + clearance)],
                "end": [x, 1.0, -(wrap + clearance)], "radius": radius}
    rows = []
    for n in (8, 16, 32, 64):
        data = copy.deepcopy(ROLLING_UP)
        data.update(mesh={"elements": n}, obstacles=[obstacle],
                    solver={"compile": compile_functions},
                    loads=[{"kind": "force", "node": "tip", "direction": [0, 0, -1],
                            "magnitude": force}],
                    cases={"parameter": "s", "values": [1.0]})
        scene = parse_scene(data, "wrap")
        solver = scene_solver(scene, build_model(scene))
        loads = load_cases(scene)[0].loads
        result = solver.solve(loads)
        times = [solver.solve(loads).solve_time_s for _ in range(max(1, repeats // 2))]
        contact = contact_of(result)
        rows.append({
            "elements": n, "converged": result.converged,
            "tip_error_L": float(np.linalg.norm(result.nodal_coordinates[-12:-9]
                                                - reference.tip) / LENGTH),
            "contact_force_error": float(np.linalg.norm(contact.resultant
                                                        - reference.contact_force)
                                         / np.linalg.norm(reference.contact_force)),
            "touching": int(contact.active.sum()), "candidates": int(contact.points.size),
            "complementarity": contact.complementarity,
            "solve_ms_median": 1e3 * statistics.median(times)})
    return rows


def contact_forward_markdown(report: dict) -> str:
    rows = report["contact_forward"]
    free = {r["elements"]: r["solve_ms_median"] for r in rows if r["case"] == "no obstacle"}
    table = markdown_table(
        ["elements", "case", "touching candidates", "Newton iterations", "load steps",
         "solve [ms]", "/ no obstacle"],
        [[r["elements"], r["case"], r["touching"], r["newton_iterations"], r["load_steps"],
          r["solve_ms_median"], r["solve_ms_median"] / free[r["elements"]]] for r in rows])
    wrap = markdown_table(
        ["elements", "tip error / L", "contact resultant error", "touching", "candidates",
         "complementarity", "solve [ms]"],
        [[r["elements"], r["tip_error_L"], r["contact_force_error"], r["touching"],
          r["candidates"], r["complementarity"], r["solve_ms_median"]]
         for r in report["contact_wrap"]])
    return ("\n### Obstacles in forward statics\n\n"
            "problems/contact_wall.toml at scale 1 (the tendon robot, 3D element, bent "
            "towards +X by A1 and back by B2; on 32 elements segment 1's cables end at "
            "node 17, the same arc), cold from the straight robot: without the "
            "wall, with the wall out of reach, and 5 mm closer than shipped (X = 0.04 m: "
            "segment 1 leans on it on every mesh). "
            "Medians of the repeated solves of this run; the last column is the ratio to "
            "the same mesh without an obstacle.\n\n" + table +
            "\n\nThe rod pressed over a cylinder (15 N at the tip, cylinder radius 0.3 m, "
            "5 mm below the rod at x = 0.12 m; tests/test_contact.py) against the "
            "shooting solution of validation/contact.py (both ends of the contact "
            "unknown); bend about body y.\n\n" + wrap + "\n")


def contact_inverse_table(report: dict, repeats: int) -> None:
    """problems/contact_reach.toml's trajectory (warm, in order) per mesh and post."""
    rows = []
    for n in MESHES:
        for label, x in POSTS.items():
            data = _on_mesh("contact_reach.toml", n)
            data["inverse"]["method"] = "reduced"   # the same method in every row
            data["obstacles"] = [] if x is None else [{
                "name": "post", "kind": "capsule", "start": [x, 0.0, 0.05],
                "end": [x, 0.0, 0.5], "radius": 0.015}]
            scene = parse_scene(data, "contact_reach")
            solver = InverseSolver(inverse_problem(scene))
            targets = target_shapes(scene)
            solver.trajectory(targets)   # builds and caches what a first solve needs
            times, results = [], []
            for _ in range(max(1, repeats // 2)):
                start = time.perf_counter()
                results = solver.trajectory(targets)
                times.append((time.perf_counter() - start) / len(targets))
            leaning = sum(bool(contact_of(r.forward) is not None
                               and contact_of(r.forward).active.any()) for r in results)
            rows.append({"elements": n, "case": label, "method": results[0].method,
                         "reached": sum(r.reached for r in results), "targets": len(results),
                         "leaning": leaning,
                         "worst_tip_error_L": max(r.tip_error_L for r in results),
                         "per_target_ms_median": 1e3 * statistics.median(times)})
            print(f"  contact inverse {n} el, {label}: "
                  f"{rows[-1]['per_target_ms_median']:.0f} ms per target", flush=True)
    report["contact_inverse"] = rows


def contact_inverse_markdown(report: dict) -> str:
    rows = report["contact_inverse"]
    free = {r["elements"]: r["per_target_ms_median"] for r in rows
            if r["case"] == "no obstacle"}
    table = markdown_table(
        ["elements", "case", "method", "reached", "leaning on the post", "worst tip error / L",
         "per target [ms]", "/ no obstacle"],
        [[r["elements"], r["case"], r["method"], f"{r['reached']}/{r['targets']}",
          r["leaning"], r["worst_tip_error_L"], r["per_target_ms_median"],
          r["per_target_ms_median"] / free[r["elements"]]] for r in rows])
    return ("\n### Obstacles in inverse statics\n\n"
            "problems/contact_reach.toml's four targets beside and behind the post, warm "
            "in sequence (the tendon robot, six pull-only cables; on 32 elements segment "
            "1's cables end at node 17, the same arc), per mesh: without the "
            "post, with the post out of reach and as shipped, all by the reduced method "
            "(obstacles take reduced or ism). Median time per target over the repeated "
            "trajectories of this run; the last column is the ratio to the same mesh "
            "without the post.\n\n" + table + "\n")
