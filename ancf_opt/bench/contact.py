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
from ..validation.contact_cases import knife_edge, plane_lift_off
from .common import EA, EI, LENGTH, ROLLING_UP, markdown_table, write_report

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

PRESSED = "pressed on the post (contact_lean)"
"""The inverse case whose targets the robot reaches only pressed on the post."""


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
    report["contact_forward"] = _wall_rows(repeats, compile_functions)
    report["contact_wrap"] = _wrap_rows(repeats, compile_functions)


def _wall_rows(repeats: int, compile_functions: bool) -> list[dict]:
    """problems/contact_wall.toml at scale 1 without the wall, with it out of reach and
    closer than shipped, per mesh: iterations, touching candidates, median solve time."""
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
    return rows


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
    wrap = markdown_table(
        ["elements", "tip error / L", "contact resultant error", "touching", "candidates",
         "complementarity", "solve [ms]"],
        [[r["elements"], r["tip_error_L"], r["contact_force_error"], r["touching"],
          r["candidates"], r["complementarity"], r["solve_ms_median"]]
         for r in report["contact_wrap"]])
    return (_wall_markdown(report["contact_forward"]) +
            "\n\nThe rod pressed over a cylinder (15 N at the tip, cylinder radius 0.3 m, "
            "5 mm below the rod at x = 0.12 m; tests/test_contact.py) against the "
            "shooting solution of validation/contact.py (both ends of the contact "
            "unknown); bend about body y.\n\n" + wrap + "\n")


def _wall_markdown(rows: list[dict]) -> str:
    free = {r["elements"]: r["solve_ms_median"] for r in rows if r["case"] == "no obstacle"}
    table = markdown_table(
        ["elements", "case", "touching candidates", "Newton iterations", "load steps",
         "solve [ms]", "/ no obstacle"],
        [[r["elements"], r["case"], r["touching"], r["newton_iterations"], r["load_steps"],
          r["solve_ms_median"], r["solve_ms_median"] / free[r["elements"]]] for r in rows])
    return ("\n### Obstacles in forward statics\n\n"
            "problems/contact_wall.toml at scale 1 (the tendon robot, 3D element, bent "
            "towards +X by A1 and back by B2; on 32 elements segment 1's cables end at "
            "node 17, the same arc), cold from the straight robot: without the "
            "wall, with the wall out of reach, and 5 mm closer than shipped (X = 0.04 m: "
            "segment 1 leans on it on every mesh). "
            "Medians of the repeated solves of this run; the last column is the ratio to "
            "the same mesh without an obstacle.\n\n" + table)


INVERSE_METHODS = ("newton", "reduced")
"""The inverse methods among obstacles, compared in the same run."""


def _inverse_scene(label: str, n: int) -> tuple[str, dict]:
    """(scene file, scene data) of one inverse case on ``n`` elements: contact_reach's
    trajectory with the post where POSTS puts it, or contact_lean's pressed targets."""
    if label == PRESSED:
        return "contact_lean.toml", _on_mesh("contact_lean.toml", n)
    data = _on_mesh("contact_reach.toml", n)
    x = POSTS[label]
    data["obstacles"] = [] if x is None else [{
        "name": "post", "kind": "capsule", "start": [x, 0.0, 0.05], "end": [x, 0.0, 0.5],
        "radius": 0.015}]
    return "contact_reach.toml", data


def contact_inverse_table(report: dict, repeats: int) -> None:
    """problems/contact_reach.toml's trajectory (warm, in order) per mesh and post, and
    problems/contact_lean.toml's pressed targets, by each of INVERSE_METHODS."""
    rows = []
    for n in MESHES:
        for label in (*POSTS, PRESSED):
            for method in INVERSE_METHODS:
                name, data = _inverse_scene(label, n)
                data["inverse"]["method"] = method
                scene = parse_scene(data, name)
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
                rows.append({"elements": n, "case": label, "method": method,
                             "reached": sum(r.reached for r in results),
                             "targets": len(results), "leaning": leaning,
                             "worst_tip_error_L": max(r.tip_error_L for r in results),
                             "per_target_ms_median": 1e3 * statistics.median(times)})
                print(f"  contact inverse {n} el, {label}, {method}: "
                      f"{rows[-1]['per_target_ms_median']:.0f} ms per target", flush=True)
    report["contact_inverse"] = rows


def contact_inverse_markdown(report: dict) -> str:
    rows = report["contact_inverse"]
    time_of = {(r["elements"], r["case"], r["method"]): r["per_target_ms_median"]
               for r in rows}
    table = markdown_table(
        ["elements", "case", "method", "reached", "leaning on the post", "worst tip error / L",
         "per target [ms]", "/ no obstacle", "/ reduced"],
        [[r["elements"], r["case"], r["method"], f"{r['reached']}/{r['targets']}",
          r["leaning"], r["worst_tip_error_L"], r["per_target_ms_median"],
          "" if r["case"] == PRESSED else
          r["per_target_ms_median"] / time_of[(r["elements"], "no obstacle", r["method"])],
          r["per_target_ms_median"] / time_of[(r["elements"], r["case"], "reduced")]]
         for r in rows])
    return ("\n### Obstacles in inverse statics\n\n"
            "problems/contact_reach.toml's four targets beside and behind the post, warm "
            "in sequence (the tendon robot, six pull-only cables; on 32 elements segment "
            "1's cables end at node 17, the same arc), per mesh: without the "
            "post, with the post out of reach and as shipped; and problems/contact_lean.toml's "
            "three targets that the robot reaches only pressed on the post; each by Newton "
            "and by the reduced method. Median time per target over the repeated "
            "trajectories of this run; the last columns are the ratios to the same mesh "
            "and method without the post, and to the reduced method on the same case.\n\n"
            + table + "\n")


# -- the textbook cases of issue 33 (``bench contact``) -----------------------------------
ROD = {"length": 0.4, "outer_diameter": 2e-3, "youngs_modulus": 100e9}
"""The slender rod of the textbook cases: L = 0.4 m, D = 2 mm, E = 100 GPa."""
ROD_RADIUS = ROD["outer_diameter"] / 2
ROD_EI = ROD["youngs_modulus"] * np.pi * ROD_RADIUS**4 / 4
ROD_EA = ROD["youngs_modulus"] * np.pi * ROD_RADIUS**2
TEXTBOOK = ("knife edge", "lift-off", "wrap")
TEXTBOOK_MESHES = (16, 32, 64, 128)
KNIFE = {"force": 8.0, "centre": (0.2, -0.004), "radius": 2e-3}
"""A capsule across the rod at mid-span, its surface 1 mm below the rod's; 8 N is 4.9x
the 1.64 N (load factor 0.41 of 4 N) at which the fixed candidates' tangent failed."""
LIFT_OFF = {"force": 4.0, "moment": 0.65}
"""The rod clamped lying on the plane z = -rho, pressed by the tip force and lifted by
the tip moment."""
WRAP = {"force": 10.0, "radius": 0.15, "x": 0.12, "clearance": 5e-3}
"""A cylinder under the rod, its surface 5 mm below the rod's at x = 0.12 m."""


def _tip_force(force: float) -> dict:
    return {"kind": "force", "node": "tip", "direction": [0, 0, -1], "magnitude": force}


def _across(centre, radius: float, turn: np.ndarray) -> dict:
    """A capsule along body y through ``centre`` (x, z) [m], turned by ``turn``."""
    point = np.array([centre[0], 0.0, centre[1]])
    return {"kind": "capsule", "radius": radius, "start": (turn @ (point - [0, 1, 0])).tolist(),
            "end": (turn @ (point + [0, 1, 0])).tolist()}


def textbook_scene(name: str, elements: int, turn: np.ndarray = np.eye(3)) -> dict:
    """The scene (a dict) of one textbook case on ``elements`` elements, its base, loads
    (in the body frame) and obstacle turned by ``turn`` (3, 3)."""
    wrap_z = -(WRAP["radius"] + ROD_RADIUS + WRAP["clearance"])
    obstacle, loads = {
        "knife edge": (_across(KNIFE["centre"], KNIFE["radius"], turn),
                       [_tip_force(KNIFE["force"])]),
        "lift-off": ({"kind": "half-space", "point": (turn @ [0, 0, -ROD_RADIUS]).tolist(),
                      "normal": (turn @ [0.0, 0.0, 1.0]).tolist()},
                     # The couple about -body y curls the end up, away from the plane.
                     [_tip_force(LIFT_OFF["force"]),
                      {"kind": "moment", "node": "tip", "direction": [0, -1, 0],
                       "magnitude": LIFT_OFF["moment"]}]),
        "wrap": (_across((WRAP["x"], wrap_z), WRAP["radius"], turn),
                 [_tip_force(WRAP["force"])]),
    }[name]
    return {"name": name.replace(" ", "_"),
            "material": {"youngs_modulus": ROD["youngs_modulus"], "poissons_ratio": 0.3},
            "geometry": {"length": ROD["length"], "outer_diameter": ROD["outer_diameter"]},
            "mesh": {"elements": elements}, "boundary": {"clamp": [1]},
            "base": {"rotation": turn.tolist()}, "elastic": {"model": "structural"},
            "loads": loads, "obstacles": [{"name": name, **obstacle}],
            "cases": {"parameter": "s", "values": [1.0]}, "solver": {"compile": True}}


def textbook_reference(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(tip (3,) [m], contact resultant (3,) [N]) of a textbook case from its independent
    reference (:mod:`..validation.contact_cases`, :mod:`..validation.contact`)."""
    length = ROD["length"]
    if name == "knife edge":
        knife = knife_edge(KNIFE["force"], length, ROD_EI, ROD_EA,
                           KNIFE["radius"] + ROD_RADIUS, KNIFE["centre"])
        return knife.tip, knife.contact_force
    if name == "lift-off":
        lift = plane_lift_off(LIFT_OFF["force"], LIFT_OFF["moment"], length, ROD_EI, ROD_EA)
        return lift.tip, lift.contact_force
    a = WRAP["radius"] + ROD_RADIUS
    wrap = cylinder_wrap(WRAP["force"], length, ROD_EI, ROD_EA, a,
                         (WRAP["x"], -(a + WRAP["clearance"])))
    return wrap.tip, wrap.contact_force


def textbook_applied_force(name: str) -> np.ndarray:
    """(3,) [N]: the tip force of a textbook case (structure frame, unturned)."""
    return np.array([0.0, 0.0, -{"knife edge": KNIFE, "lift-off": LIFT_OFF,
                                 "wrap": WRAP}[name]["force"]])


def _textbook_rows(repeats: int) -> list[dict]:
    rows = []
    for name in TEXTBOOK:
        tip, force = textbook_reference(name)
        for n in TEXTBOOK_MESHES:
            scene = parse_scene(textbook_scene(name, n), name)
            solver = scene_solver(scene, build_model(scene))
            loads = load_cases(scene)[0].loads
            result = solver.solve(loads)
            # A solve that fails is timed once (it runs to its budget).
            times = [solver.solve(loads).solve_time_s for _ in range(repeats)] \
                if result.converged else [result.solve_time_s]
            contact = contact_of(result)
            if contact is None:
                rows.append({"case": name, "elements": n, "converged": False,
                             "status": result.status, "newton_iterations":
                             result.newton_iterations,
                             "solve_ms_median": 1e3 * result.solve_time_s})
                print(f"  {name}, {n} el: {result.status}", flush=True)
                continue
            rows.append({
                "case": name, "elements": n, "converged": result.converged,
                "status": result.status,
                "tip_error_L": float(np.linalg.norm(result.nodal_coordinates[-12:-9] - tip)
                                     / ROD["length"]),
                "contact_force_error": float(np.linalg.norm(contact.resultant - force)
                                             / np.linalg.norm(force)),
                "complementarity": contact.complementarity,
                "smallest_gap_L": contact.smallest_gap / ROD["length"],
                "newton_iterations": result.newton_iterations,
                "solve_ms_median": 1e3 * statistics.median(times)})
            print(f"  {name}, {n} el: tip {rows[-1]['tip_error_L']:.2e} L, "
                  f"{rows[-1]['solve_ms_median']:.1f} ms", flush=True)
    return rows


def _textbook_markdown(rows: list[dict]) -> str:
    body = []
    for r in rows:
        if not r["converged"]:
            body.append([r["case"], r["elements"], "no", "", "", "", "", "", r["newton_iterations"],
                         r["solve_ms_median"], r["status"]])
            continue
        before = [q for q in rows if q["case"] == r["case"] and q["elements"] * 2 == r["elements"]
                  and q["converged"]]
        order = np.log2(before[0]["tip_error_L"] / r["tip_error_L"]) if before else None
        body.append([r["case"], r["elements"], "yes" if r["converged"] else "no",
                     r["tip_error_L"], "" if order is None else f"{order:.2f}",
                     r["contact_force_error"], r["complementarity"], r["smallest_gap_L"],
                     r["newton_iterations"], r["solve_ms_median"],
                     "floor" if "floor" in r["status"] else ""])
    return markdown_table(
        ["case", "elements", "converged", "tip error / L", "order", "resultant error",
         "complementarity", "smallest gap / L", "Newton iterations", "solve [ms]",
         "note"], body)


def run_contact_benchmark(folder, repeats: int = 5) -> dict:
    """``bench contact``: what obstacles cost in forward statics (the tendon robot at the
    wall, open and closed, against no wall), the textbook cases against their
    references, error and time per mesh, and the inverse among obstacles by Newton and
    by the reduced method, into ``folder`` (contact.json, contact.md)."""
    report = {"repeats": repeats, "contact_forward": _wall_rows(repeats, True),
              "textbook": _textbook_rows(max(1, repeats // 2))}
    contact_inverse_table(report, repeats)
    markdown = (
        "# Contact in forward and inverse statics (`ancf-opt bench contact`)\n"
        + _wall_markdown(report["contact_forward"]) + "\n\n"
        "### Textbook cases against independent references\n\n"
        "A slender rod (L = 0.4 m, D = 2 mm, E = 100 GPa, structural model, bend about "
        "body y) pressed over a knife edge at mid-span (8 N at the tip, a capsule of "
        "radius 2 mm 1 mm below the rod), clamped lying on a plane and lifted by a tip "
        "moment of 0.65 N m against 4 N into it, and wrapped over a cylinder (10 N, radius "
        "0.15 m, 5 mm below the rod at x = 0.12 m); against solve_bvp solutions with the "
        "contact's place unknown (validation/contact_cases.py, validation/contact.py). "
        "Cold from the straight rod; medians of the repeated solves of this run; "
        "'floor': converged at the contact floor (the status says so).\n\n"
        + _textbook_markdown(report["textbook"]) + "\n"
        + contact_inverse_markdown(report))
    write_report(folder, "contact", report, markdown)
    return report
