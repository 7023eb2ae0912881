"""``ancf-opt bench tendon``: the tendon robot (``problems/tendon_robot.toml``) at 16 and
32 elements: cold forward solves under random tensions and the same played back by
length, the warm-started 3D trajectory (time per target and in total) and where a
forward solve's time goes.

Then the tendon friction section (:mod:`.friction`): the pull-release path of
``problems/tendon_friction.toml`` with friction against without, in the same run.

Writes ``tendon.md`` and ``tendon.json``. Times are medians; the cables' termination
nodes are moved with the mesh so that the robot stays the same. Accuracy of the cable
model is tested against exact and independent references (``tests/test_cables.py``).
"""
from __future__ import annotations

import copy
import statistics
import time

import numpy as np

from ..inverse import InverseSolver
from ..output.files import ResultFolder
from ..scene import build_model, inverse_problem, load_cases, parse_scene, target_shapes
from ..statics.forward import ForwardSolver
from ..statics.length_control import LengthCommand, solve_by_length
from ..validation.subsegment import RAO_ROBOT, rao_channel_tip, rao_holes, rao_scene, \
    rao_stiffness, subsegment_tendon_tip
from ..scene.read import read_scene_file
from .common import markdown_table, write_report
from .friction import friction_tables, run_friction_benchmark

FRICTION_SCENE = "problems/tendon_friction.toml"
"""The scene of the friction section (its path is walked with and without friction)."""


def _remeshed(data: dict, elements: int) -> dict:
    """The scene on ``elements`` elements, cables ending at the same arc position."""
    out = copy.deepcopy(data)
    base = out["mesh"]["elements"]
    out["mesh"]["elements"] = elements
    for cable in out["cables"]:
        node = cable.get("termination", "tip")
        if node != "tip":
            if (node - 1) * elements % base:
                raise ValueError(f"cable {cable.get('name')}: node {node} of {base} elements "
                                 f"is not a node of {elements}")
            cable["termination"] = 1 + (node - 1) * elements // base
    return out


def _forward(problem, repeats: int, rng) -> dict:
    solver = ForwardSolver(problem.model, problem.forward)
    upper = np.array(problem.actuation.upper)
    times, iterations, steps = [], [], []
    for _ in range(repeats):
        tensions = rng.uniform(0, 1, upper.size) * upper * (rng.uniform(size=upper.size) > 0.5)
        result = solver.solve(problem.loads(tensions))
        if not result.converged:
            raise RuntimeError(f"tendon bench: forward solve failed: {result.status}")
        times.append(result.solve_time_s)
        iterations.append(result.newton_iterations)
        steps.append(result.load_steps)
    # Where a Newton iteration goes: the tangent with and without the cables' share.
    p = problem.model.free_coordinates(result.nodal_coordinates)
    sigma = problem.model.stresses(result.nodal_coordinates)
    u = result.loads
    e = result.nodal_coordinates

    def median_call(function, count=30):
        samples = []
        for _ in range(count):
            start = time.perf_counter()
            function()
            samples.append(time.perf_counter() - start)
        return statistics.median(samples)

    model = problem.model
    r, band = model.residual_and_tangent(p, u, sigma)
    if model.back_ends.assembly is not None:
        # The compiled load loops (gather, T dl/dq and T d2l/dq2, scatter into the band);
        # the tendon robot's only configuration-dependent loads are its cables.
        def cable_terms():
            model.back_ends.assembly.add_load_tangents(r, band)
    else:
        def cable_terms():
            model.load_terms.residual(e, u, True)
    return {"solve_ms": 1e3 * statistics.median(times), "solve_ms_max": 1e3 * max(times),
            "newton_iterations": statistics.median(iterations),
            "load_steps": statistics.median(steps),
            "tangent_ms": 1e3 * median_call(lambda: model.residual_and_tangent(p, u, sigma)),
            "cable_terms_ms": 1e3 * median_call(cable_terms)}


SLACK_MARGIN = 1e-3
"""[m] a cable left at zero tension in a random set is paid out beyond its path by this
much when the set is played by length (a motor path keeps unused cables loose)."""


def _by_length(problem, repeats: int, rng) -> dict:
    """The random tension sets of :func:`_forward` (same seed) played back by length: each
    cable commanded to the length its set gave it (the unused ones paid out by
    SLACK_MARGIN), solved cold from zero tension; the time against the tension solve's
    and the tensions recovered."""
    solver = ForwardSolver(problem.model, problem.forward)
    model = problem.model
    upper = np.array(problem.actuation.upper)
    rest = model.cable_lengths(model.reference_coordinates)
    zero = problem.loads(np.zeros(upper.size))
    times, ratios, iterations, changes, errors = [], [], [], [], []
    for _ in range(repeats):
        tensions = rng.uniform(0, 1, upper.size) * upper * (rng.uniform(size=upper.size) > 0.5)
        by_tension = solver.solve(problem.loads(tensions))
        lengths = model.cable_lengths(by_tension.nodal_coordinates)
        commands = tuple(LengthCommand(k, rest[k], rest[k] - lengths[k]
                                       - (SLACK_MARGIN if tensions[k] == 0 else 0.0))
                         for k in range(upper.size))
        start = time.perf_counter()
        solved = solve_by_length(solver, zero, commands)
        elapsed = time.perf_counter() - start
        if not solved.converged:
            raise RuntimeError(f"tendon bench: length solve failed: {solved.status}")
        times.append(elapsed)
        ratios.append(elapsed / by_tension.solve_time_s)
        iterations.append(solved.iterations)
        changes.append(solved.active_set_changes)
        errors.append(float(np.max(np.abs(solved.tensions - tensions))))
    return {"solve_ms": 1e3 * statistics.median(times), "solve_ms_max": 1e3 * max(times),
            "ratio_to_tension_solve": statistics.median(ratios),
            "tension_iterations": statistics.median(iterations),
            "active_set_changes_max": max(changes),
            "max_tension_error_N": max(errors)}


def _tip_error(data: dict, reference: np.ndarray) -> float:
    scene = parse_scene(data)
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    if not result.converged:
        raise RuntimeError(f"tendon bench: benchmark robot: {result.status}")
    return float(np.linalg.norm(model.tip_position(result.nodal_coordinates) - reference)
                 / RAO_ROBOT["length"])


def _benchmark_robot() -> dict:
    """Rao et al.'s robot under their example against the subsegment Cosserat rod
    (refined, and turned about the axis), and with one disc per element against the
    channel model."""
    discs = RAO_ROBOT["discs"]
    positions = [RAO_ROBOT["length"] * k / discs for k in range(1, discs + 1)]
    reference = subsegment_tendon_tip(rao_holes(), positions, *rao_stiffness())
    refined = [{"elements": n, "tip_error_L": _tip_error(rao_scene(n, discs), reference)}
               for n in (20, 40, 80, 160)]
    turned = []
    for turn in (30.0, 120.0):
        own = subsegment_tendon_tip(rao_holes(turn), positions, *rao_stiffness())
        c, s_ = np.cos(np.radians(turn)), np.sin(np.radians(turn))
        rotated = np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]]) @ reference
        turned.append({"turn_deg": turn, "elements": 40,
                       "tip_error_L": _tip_error(rao_scene(40, discs, turn), own),
                       "references_apart_L": float(np.linalg.norm(own - rotated)
                                                   / RAO_ROBOT["length"])})
    channel = rao_channel_tip()
    limit = [{"discs": n, "tip_error_L": _tip_error(rao_scene(n, n), channel)}
             for n in (20, 40, 80, 160)]
    return {"refined": refined, "turned": turned, "channel": limit}


def _trajectory(problem, targets) -> dict:
    solver = InverseSolver(problem)
    start = time.perf_counter()
    results = solver.trajectory(targets)
    total = time.perf_counter() - start
    warm = [r.total_time_s for r in results[1:]]
    return {"total_s": total, "targets": len(results),
            "reached": sum(r.reached for r in results),
            "worst_tip_error_L": max(r.tip_error_L for r in results),
            "first_ms": 1e3 * results[0].total_time_s,
            "warm_ms_median": 1e3 * statistics.median(warm), "warm_ms_max": 1e3 * max(warm),
            "forward_solves_median": statistics.median(r.evaluations for r in results[1:]),
            "min_tension_N": float(min(r.actuation.min() for r in results)),
            "method": results[0].method}


def run_tendon_benchmark(data: dict, folder: ResultFolder, repeats: int = 7,
                         elements: tuple[int, ...] = (16, 32)) -> dict:
    rows = []
    for n in elements:
        scene = parse_scene(_remeshed(data, n))
        problem = inverse_problem(scene)
        problem.model.prepare()   # compiled (or loaded from the cache) before timing
        forward = _forward(problem, repeats, np.random.default_rng(n))
        by_length = _by_length(problem, repeats, np.random.default_rng(n))
        trajectory = _trajectory(problem, target_shapes(scene))
        rows.append({"elements": n, "free_coordinates": problem.model.n_free,
                     "half_bandwidth": problem.model.half_bandwidth,
                     "forward": forward, "by_length": by_length, "trajectory": trajectory})
        print(f"  {n} elements: forward {forward['solve_ms']:.1f} ms, trajectory "
              f"{trajectory['total_s']:.2f} s ({trajectory['reached']}/"
              f"{trajectory['targets']} reached)", flush=True)
    print("  benchmark robot against the subsegment and channel models ...", flush=True)
    benchmark_robot = _benchmark_robot()
    print("  tendon friction: the pull-release path with and without ...", flush=True)
    report = {"repeats": repeats, "rows": rows, "benchmark_robot": benchmark_robot,
              "friction": run_friction_benchmark(read_scene_file(FRICTION_SCENE), repeats)}
    write_report(folder, "tendon", report, _reportmarkdown_table(report))
    return report


def _forward_table(report: dict) -> list[str]:
    return ["### Tendon robot: forward statics", "",
            f"Cold solves from the straight robot under {report['repeats']} random tension "
            "sets (each cable slack with probability 1/2), medians.", "", markdown_table(
                ["elements", "free coordinates", "cold forward solve ms (median)", "max ms",
                 "Newton iterations", "load steps", "tangent assembly ms",
                 "of which cable terms ms"],
                [[r["elements"], r["free_coordinates"], r["forward"]["solve_ms"],
                  r["forward"]["solve_ms_max"], r["forward"]["newton_iterations"],
                  r["forward"]["load_steps"], r["forward"]["tangent_ms"],
                  r["forward"]["cable_terms_ms"]] for r in report["rows"]])]


def _by_length_table(report: dict) -> list[str]:
    return ["### Tendon robot: forward statics by length", "",
            f"The same {report['repeats']} random tension sets played back by length: every "
            f"cable commanded to the length its set gave it (those at zero tension paid out "
            f"{1e3 * SLACK_MARGIN:g} mm more), solved cold from zero tension by the tensions' "
            "Newton iteration (`ancf_opt/length_control.py`). Medians; the ratio is to the "
            "tension solve of the same set.", "", markdown_table(
                ["elements", "by length ms (median)", "max ms", "ratio to by tension",
                 "tension iterations", "active-set changes (max)", "max tension error N"],
                [[r["elements"], r["by_length"]["solve_ms"], r["by_length"]["solve_ms_max"],
                  r["by_length"]["ratio_to_tension_solve"],
                  r["by_length"]["tension_iterations"],
                  r["by_length"]["active_set_changes_max"],
                  r["by_length"]["max_tension_error_N"]] for r in report["rows"]])]


def _inverse_table(report: dict) -> list[str]:
    return ["### Tendon robot: inverse statics", "",
            "The 12-target circle of `problems/tendon_robot.toml`, warm-started (method "
            f"`{report['rows'][0]['trajectory']['method']}`, the scene's).", "",
            markdown_table(
                ["elements", "reached", "worst tip error / L", "target #1 ms (cold)",
                 "warm target ms (median)", "warm max ms", "forward solves per warm target",
                 "trajectory total s", "lowest tension N"],
                [[r["elements"], f"{r['trajectory']['reached']}/{r['trajectory']['targets']}",
                  r["trajectory"]["worst_tip_error_L"], r["trajectory"]["first_ms"],
                  r["trajectory"]["warm_ms_median"], r["trajectory"]["warm_ms_max"],
                  r["trajectory"]["forward_solves_median"], r["trajectory"]["total_s"],
                  r["trajectory"]["min_tension_N"]] for r in report["rows"]])]


def _benchmark_robot_table(report: dict) -> list[str]:
    b = report["benchmark_robot"]
    return ["### The benchmark robot of Rao et al. (2021) against independent models", "",
            "Their example (4 N and 2 N on two tendons 10 mm out, 20 discs, NiTi backbone "
            "r = 0.7 mm; `problems/tdcr_benchmark.toml` is this robot standing up): tip "
            "error / L against the subsegment Cosserat rod (`ancf_opt/validation/"
            "subsegment.py`), refined; with the tendons turned about the axis (against the "
            "reference solved turned, and how far that is from the unturned one turned); and "
            "with one disc per element against the tendons in channels (Rucker-Webster, the "
            "discs' limit).", "",
            markdown_table(["elements", "tip error / L"],
                           [[r["elements"], r["tip_error_L"]] for r in b["refined"]]), "",
            markdown_table(["turn deg", "elements", "tip error / L",
                            "turned reference from the unturned one, turned / L"],
                           [[f"{r['turn_deg']:g}", r["elements"], r["tip_error_L"],
                             r["references_apart_L"]] for r in b["turned"]]), "",
            markdown_table(["discs = elements", "tip error / L against the channel"],
                           [[r["discs"], r["tip_error_L"]] for r in b["channel"]])]


TABLES = (_forward_table, _by_length_table, _inverse_table, _benchmark_robot_table,
          friction_tables)
"""The tables of tendon.md, in order: each renders its part of the report."""


def _reportmarkdown_table(report: dict) -> str:
    parts = ["# Tendon robot benchmark", "",
             "`ancf-opt bench tendon` (scene `problems/tendon_robot.toml`: six cables with "
             "spacer discs at every node, two segments, gravity; compiled element and cable "
             "functions)."]
    for table in TABLES:
        parts += [""] + table(report)
    return "\n".join(parts) + "\n"
