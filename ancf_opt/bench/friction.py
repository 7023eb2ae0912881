"""The friction part of ``ancf-opt bench tendon``: the pull-release path of
``problems/tendon_friction.toml`` solved with friction (the semismooth step of
:mod:`..friction.step`) and without (the same scene at mu = 0, plain warm-started forward
solves) in the same run, and the smooth alternative (friction as tanh of the slip over a
length delta) against the Coulomb answer: its tip error and its cost.

Times are medians over ``repeats`` walks of the path, each step warm-started from the
last; the first walk builds (and compiles) the functions and is not timed.
"""
from __future__ import annotations

import copy
import os
import statistics
import time

import numpy as np

from ..friction import FrictionSteps, SmoothLaw
from ..scene import build_model, load_cases, parse_scene
from ..statics.forward import ForwardSolver
from .common import markdown_table

REGULARIZATIONS = (1e-5, 1e-6, 1e-7)
"""delta [m] of the smooth law measured: 25, 2.5 and 0.25 um of slip per 1/L."""


def _walk_friction(steps: FrictionSteps, cases) -> tuple[list, list[float]]:
    out, times, states, forward = [], [], None, None
    for case in cases:
        start = time.perf_counter()
        step = steps.solve(case.loads, states, forward)
        times.append(time.perf_counter() - start)
        out.append(step)
        if not step.converged:
            break
        states, forward = step.states, step.forward
    return out, times


def _walk_plain(solver: ForwardSolver, cases) -> list[float]:
    times, forward = [], None
    for case in cases:
        start = time.perf_counter()
        forward = solver.solve(case.loads, forward)
        times.append(time.perf_counter() - start)
        if not forward.converged:
            raise RuntimeError(f"friction bench: frictionless solve failed: {forward.status}")
    return times


def _against_reference(model, tension_path: list, solver: ForwardSolver) -> dict:
    """Largest tip difference / L from the subsegment rod with capstan friction
    (:mod:`..validation.friction_subsegment`) over its tension path (the scene's) and its
    length path, and whether every hole state agrees."""
    from ..statics.length_control import LengthCommand
    from ..validation.friction_subsegment import FRICTION_EXAMPLE, friction_subsegment_path
    x = FRICTION_EXAMPLE
    rest = model.cable_lengths(model.reference_coordinates)
    ea = [t["stiffness"] for t in x["tendons"]]
    length_path, steps, states, forward = [], None, None, None
    for displacements in x["length_path"]:
        commands = tuple(LengthCommand(k, float(rest[k]), d, ea[k])
                         for k, d in enumerate(displacements))
        steps = steps or FrictionSteps(solver, commands)
        step = steps.solve(np.zeros(model.n_load_parameters), states, forward, commands)
        length_path.append(step)
        states, forward = step.states, step.forward
    out = {}
    for command, ours in (("tension", tension_path), ("length", length_path)):
        theirs = friction_subsegment_path(x["tendons"], x["discs"], *x["stiffness"],
                                          x[f"{command}_path"], command=command)
        out[command] = {
            "max_tip_error_L": max(float(np.linalg.norm(
                model.tip_position(a.forward.nodal_coordinates) - b["tip"]))
                for a, b in zip(ours, theirs)) / model.length,
            "hole_states_equal": all(list(c.states) == list(s) for a, b in zip(ours, theirs)
                                     for c, s in zip(a.chains, b["states"]))}
    return out


def run_friction_benchmark(data: dict, repeats: int) -> dict:
    """The report of the friction section on the scene ``data`` (a friction scene)."""
    scene = parse_scene(data)
    model = build_model(scene)
    solver = ForwardSolver(model, scene.solver)
    cases = load_cases(scene)
    stiffness = np.array([spec.stiffness for spec in scene.cables])
    frictionless = copy.deepcopy(data)
    for cable in frictionless["cables"]:
        cable["friction"] = 0.0
    plain_scene = parse_scene(frictionless)
    plain = ForwardSolver(build_model(plain_scene), plain_scene.solver)
    plain_cases = load_cases(plain_scene)
    steps = FrictionSteps(solver, stiffness=stiffness)
    exact, _ = _walk_friction(steps, cases)
    _walk_plain(plain, plain_cases)
    with_times, without_times = [], []
    for _ in range(repeats):
        _, times = _walk_friction(steps, cases)
        with_times.append(times)
        without_times.append(_walk_plain(plain, plain_cases))
    with_step = np.median(np.array(with_times), axis=0)
    without_step = np.median(np.array(without_times), axis=0)
    tips = np.array([model.tip_position(s.forward.nodal_coordinates) for s in exact])
    reversal = int(np.argmax([s.state_changes for s in exact]))
    smooth = []
    for delta in REGULARIZATIONS:
        walked, times = _walk_friction(FrictionSteps(solver, stiffness=stiffness,
                                                     law=SmoothLaw(delta)), cases)
        converged = all(s.converged for s in walked) and len(walked) == len(cases)
        errors = [np.linalg.norm(model.tip_position(s.forward.nodal_coordinates) - tip)
                  for s, tip in zip(walked, tips) if s.converged]
        states_equal = converged and all(
            a.states == b.states for s, e in zip(walked, exact)
            for a, b in zip(s.chains, e.chains))
        smooth.append({"delta_m": delta, "converged": converged,
                       "max_tip_error_L": (float(max(errors)) / model.length
                                           if converged else None),
                       "step_ms_median": 1e3 * statistics.median(times),
                       "iterations_median": statistics.median(s.iterations for s in walked),
                       "forward_solves_total": sum(s.forward_solves for s in walked),
                       "hole_states_equal": states_equal})
    return {"scene": scene.name, "steps": len(cases), "repeats": repeats,
            "reference": _against_reference(model, exact, solver),
            "load_average": os.getloadavg()[0],
            "pieces": [c.n_pieces for c in steps.chains],
            "with_friction_ms": (1e3 * with_step).tolist(),
            "without_friction_ms": (1e3 * without_step).tolist(),
            "median_ratio": float(np.median(with_step / without_step)),
            "reversal_step": reversal + 1,
            "iterations": [s.iterations for s in exact],
            "forward_solves": [s.forward_solves for s in exact],
            "state_changes": [s.state_changes for s in exact],
            "hysteresis_mm": 1e3 * float(np.linalg.norm(tips[1] - tips[-2])),
            "smooth": smooth}


def friction_tables(report: dict) -> list[str]:
    """The friction section of tendon.md."""
    f = report["friction"]
    per_step = [[k + 1, f["iterations"][k], f["forward_solves"][k], f["state_changes"][k],
                 f["with_friction_ms"][k], f["without_friction_ms"][k],
                 f["with_friction_ms"][k] / f["without_friction_ms"][k]]
                for k in range(f["steps"])]
    return ["### Tendon friction: cost per step, with friction against without", "",
            f"`problems/{f['scene']}.toml` (two tendons, {f['pieces']} pieces, mu = 0.2), "
            f"its {f['steps']} cases walked in order, each warm-started from the last, "
            f"against the same scene at mu = 0 (plain forward solves), in the same run; "
            f"medians of {f['repeats']} walks (load average {f['load_average']:.2f}). "
            f"Median ratio {f['median_ratio']:.1f}x; step {f['reversal_step']} is the "
            f"reversal. Tip out and back at the same command: {f['hysteresis_mm']:.1f} mm "
            "apart.", "",
            markdown_table(["step", "friction iterations", "forward solves",
                            "hole state changes", "with friction ms", "without ms", "ratio"],
                           per_step), "",
            "### Tendon friction: against the independent model", "",
            "The same robot in `ancf_opt/validation/friction_subsegment.py` (a subsegment "
            "Cosserat rod with capstan friction at each hole, its own active-set solver), "
            "40 elements here (two per disc span); the pull-release path by tension (the "
            "scene's) and by motor displacement (6 / 3 mm peaks, out and back to half).", "",
            markdown_table(["commands", "max tip difference / L", "every hole state equal"],
                           [[k, v["max_tip_error_L"], v["hole_states_equal"]]
                            for k, v in f["reference"].items()]), "",
            "### Tendon friction: the smooth law against the Coulomb cone", "",
            "The same path with T_{k-1} = T_k exp(mu theta tanh(-Dm / delta)) at every hole "
            "instead of the cone (`FrictionSteps(law=SmoothLaw(delta))`): the largest tip "
            "difference from the Coulomb path over its steps, and its cost.", "",
            markdown_table(["delta m", "all converged", "max tip difference / L",
                            "step ms (median, one walk)", "iterations (median)",
                            "forward solves (path)", "hole states as Coulomb's"],
                           [[s["delta_m"], s["converged"], s["max_tip_error_L"],
                             s["step_ms_median"], s["iterations_median"],
                             s["forward_solves_total"], s["hole_states_equal"]]
                            for s in f["smooth"]])]
