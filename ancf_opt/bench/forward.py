"""``ancf-opt bench forward``: accuracy against exact solutions and run time.

Writes ``forward.md`` (tables), ``forward.json`` (all numbers) and
``forward_error_vs_time.png`` to the output folder. Times are medians of ``repeats``
solves after the build (symbolic build and compilation are reported separately).
"""
from __future__ import annotations

import copy
import dataclasses
import platform
import statistics
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from . import exudyn_reference
from .common import DIAMETER, EA, EI, LENGTH, NU, ROLLING_UP, YOUNG, markdown_table, \
    observed_order, write_report
from ..output import ResultFolder
from ..forward import BandedLU, ForwardSolver
from ..settings import ForwardSettings
from ..codegen import DEFAULT_FLAGS, NATIVE_FLAGS, NativeFunction, temporary_cache
from ..model import ElementFunctions
from ..cross_section import AVERAGE_SECOND_MOMENTS
from ..validation.paper_problems import stepped_robot_director_rod_tip, \
    stepped_robot_exact_strain_range, stepped_robot_exact_tip, stepped_robot_scene
from ..validation.references import circular_arc_tip, director_rod_arc_tip, \
    elastica_tip_force
from ..strain import outer_surface_axial_strain
from ..scene import build_model, load_cases, parse_scene

MODELS = {"structural": {"model": "structural"},
          "continuum": {"model": "continuum"}}
CONTINUUM_CANDIDATES = (("none", "section", None), ("split_axial", "gradients", 5),
                        ("split_axial", "section", 5), ("split_axial", "section", 2),
                        ("centreline_poisson", "section", None),
                        ("fibre_stretch", "gradients", 5), ("fibre_stretch", "section", 5),
                        ("fibre_stretch", "section", 2))
"""(locking remedy, moment frame, Gauss points of the section's in-plane strains; None
where the remedy integrates them with the rest) measured under refinement; split_axial
with the paper's G was the default before issue 14, fibre_stretch with the section frame
and the full rule in 0.6.0, on the 2-point in-plane rule now."""
SLENDER_DIAMETERS = (0.02, 0.01, 0.005, 0.0025)
"""Solid sections [m] of the slenderness table (L = 0.4 m: L / D = 20 .. 160)."""
IN_PLANE_RULES = (2, 5)
"""Gauss points of the in-plane strains compared in the slenderness table."""
CONTINUUM_SECTIONS = (("solid D = 20 mm", 0.3, 0.01, 0.0), ("solid D = 20 mm", 0.4, 0.01, 0.0),
                      ("solid D = 20 mm", 0.45, 0.01, 0.0), ("solid D = 20 mm", 0.49, 0.01, 0.0),
                      ("tube D = 16, d = 10 mm", 0.4, 0.008, 0.005))
"""(label, Poisson's ratio, outer and inner radius [m]) of the default continuum element's
materials-and-sections table."""
DIRECTOR_ROD_AXIAL = {"split_axial": "green_lagrange", "fibre_stretch": "stretch"}
"""The axial strain of each remedy's director-rod limit (the others have none)."""
PATHS = (("structural", "planar"), ("structural", "spatial"), ("continuum", "spatial"))
"""(elastic model, solver.element) of the timed rows: the structural model on the planar
element (the default for these planar scenes) and on the 3D element, the continuum model."""
ELEMENT_LABELS = {"planar": "planar", "spatial": "3D"}
TIMED_LAMBDAS = (1.0, 2.0)
"""The rolling-up cases whose cold solves are timed (issue 13's must-show)."""
TIMING_ROUNDS = 5
"""Rounds of the timed solves and of the per-iteration breakdown (medians over them are
reported)."""
ELEMENT_TANGENT_ROWS = (
    ("structural", "structural", None, NATIVE_FLAGS),
    ("continuum (closed-form section)", "continuum", None, NATIVE_FLAGS),
    # a point per volume point: minutes to compile at -O1, so -O0 shows the point
    ("continuum (section quadrature)", "continuum", "quadrature", DEFAULT_FLAGS))
"""(label, model, section_integral or None for the default, gcc flags) of the element
tangent table."""


def _scene(elements: int, elastic: dict, compile_functions: bool, **changes):
    data = copy.deepcopy(ROLLING_UP)
    data["mesh"] = {"elements": elements}
    data["elastic"] = elastic
    data["solver"] = {"compile": compile_functions}
    data.update(changes)
    return parse_scene(data)


def _tip_error(result, exact) -> float:
    return float(np.linalg.norm(result.nodal_coordinates[-12:-9] - exact) / LENGTH)


def _built(scene, case_index: int, settings: ForwardSettings | None = None):
    """(solver, loads, build_s, prepare_s, first result) of one case: the symbolic build
    and the solver's preparation timed, then a first solve, which also fills what a
    solver caches on first use."""
    ElementFunctions.build.cache_clear()  # time the symbolic build itself, not a cache hit
    start = time.perf_counter()
    model = build_model(scene)
    model.element_functions
    build = time.perf_counter() - start
    start = time.perf_counter()
    solver = ForwardSolver(model, settings or scene.solver)
    prepare = time.perf_counter() - start
    loads = load_cases(scene)[case_index].loads
    return solver, loads, build, prepare, solver.solve(loads)


def _timed(scene, case_index: int, repeats: int, settings: ForwardSettings | None = None):
    """(result, build_s, prepare_s, first solve_s, median solve_s, min solve_s) of one
    case; the median and min are of the ``repeats`` solves after the first."""
    solver, loads, build, prepare, first = _built(scene, case_index, settings)
    times, result = [], None
    for _ in range(repeats):
        result = solver.solve(loads)
        times.append(result.solve_time_s)
    return result, build, prepare, first.solve_time_s, statistics.median(times), min(times)


def _median_call(function, args, repeats: int, calls: int = 20) -> float:
    """Median over ``repeats`` of the mean time [s] of ``calls`` evaluations."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            function(*args)
        samples.append((time.perf_counter() - start) / calls)
    return statistics.median(samples)


def run_forward_benchmark(folder: ResultFolder, repeats: int = 5,
                          elements=(4, 8, 16, 32, 64),
                          compile_functions: bool = True) -> dict:
    """Run all forward benchmarks and write their tables and figure into ``folder``."""
    elements = list(elements)
    report: dict = {"machine": platform.platform(), "repeats": repeats, "timing": [],
                    "accuracy": [], "remedies": [], "methods": [], "validation": []}

    # 0. Cold compilation (empty cache) of the structural element functions.
    if compile_functions:
        ElementFunctions.build.cache_clear()
        with temporary_cache():
            start = time.perf_counter()
            ForwardSolver(build_model(_scene(16, MODELS["structural"], True)))
            report["cold_compile_s"] = time.perf_counter() - start

    # 1. Rolling-up lambda = 1 and 2: error, iterations, build and solve time per mesh and
    # path.
    # All solvers are built first, then timed in rounds that sweep every row, so that a
    # burst of load on this shared machine falls on one round of every row, not on all
    # the solves of a few rows; each row reports the median of its rounds' medians.
    built = []
    for lam in TIMED_LAMBDAS:
        for name, element in PATHS:
            for n in elements:
                scene = _scene(n, MODELS[name], compile_functions)
                case = ROLLING_UP["cases"]["values"].index(lam)
                built.append((lam, name, element, n, *_built(
                    scene, case, dataclasses.replace(scene.solver, element=element))))
    rounds: list[list[list[float]]] = [[] for _ in built]
    for _ in range(TIMING_ROUNDS):
        for times, (_, _, _, _, solver, loads, _, _, _) in zip(rounds, built):
            times.append([solver.solve(loads).solve_time_s for _ in range(repeats)])
    for times, (lam, name, element, n, solver, loads, build, prepare, first) in zip(rounds,
                                                                                  built):
        result = solver.solve(loads)
        median = statistics.median(statistics.median(t) for t in times)
        report["timing"].append({
            "lambda": lam, "model": name, "element": element, "elements": n,
            "compiled": compile_functions,
            "tip_error_L": _tip_error(result, circular_arc_tip(lam * np.pi / LENGTH, LENGTH)),
            "newton_iterations": result.newton_iterations, "load_steps": result.load_steps,
            "failed_steps": result.failed_steps, "build_s": build, "compile_s": prepare,
            "first_solve_ms": 1e3 * first.solve_time_s, "solve_ms_median": 1e3 * median,
            "solve_ms_min": 1e3 * min(min(t) for t in times), "converged": result.converged})
        print(f"  rolling-up lambda={lam:g} {name:10s} {element:7s} {n:3d} el: "
              f"{report['timing'][-1]['tip_error_L']:.2e} L, {1e3 * median:.1f} ms", flush=True)

    # 2. Every lambda for every path and all meshes (one solve each, VM).
    for name, element in PATHS:
        for n in elements:
            scene = _scene(n, MODELS[name], False)
            solver = ForwardSolver(build_model(scene),
                                   dataclasses.replace(scene.solver, element=element))
            for case in load_cases(scene):
                result = solver.solve(case.loads)
                report["accuracy"].append({
                    "model": name, "element": element, "elements": n, "lambda": case.value,
                    "tip_error_L": _tip_error(result, circular_arc_tip(case.value * np.pi / LENGTH,
                                                                       LENGTH)),
                    "newton_iterations": result.newton_iterations})

    # 3. Continuum candidates under refinement, against the rod's arc and against the
    # limit of the element's own kinematics and material (the director rod).
    for remedy, frame, points in CONTINUUM_CANDIDATES:
        rule = {} if points is None else {"in_plane_points": points}
        for n in [n for n in elements if n >= 8]:
            scene = _scene(n, {"model": "continuum", "locking_remedy": remedy,
                               "moment_frame": frame, **rule}, False)
            solver = ForwardSolver(build_model(scene), scene.solver)
            for case in load_cases(scene):
                result = solver.solve(case.loads)
                moment = case.value * np.pi * EI / LENGTH
                axial = DIRECTOR_ROD_AXIAL.get(remedy)
                limit = None if axial is None else _tip_error(result, director_rod_arc_tip(
                    moment, YOUNG, NU, DIAMETER / 2, 0.0, LENGTH, axial)[0])
                report["remedies"].append({
                    "remedy": remedy, "moment_frame": frame, "in_plane_points": points,
                    "elements": n,
                    "lambda": case.value, "converged": result.converged,
                    "tip_error_L": _tip_error(result, circular_arc_tip(moment / EI, LENGTH)),
                    "limit_error_L": limit})
            print(f"  continuum {remedy} ({frame}, {points}) {n} el.", flush=True)

    # 3b. The default continuum element across Poisson's ratios and on a tube: rolling-up
    # against the arc and its director-rod limit, tip forces against the elastica.
    report["continuum_sections"] = []
    meshes = elements
    for label, nu, outer, inner in CONTINUUM_SECTIONS:
        geometry = {"length": LENGTH, "outer_diameter": 2 * outer, "inner_diameter": 2 * inner}
        section_ei = YOUNG * np.pi * (outer**4 - inner**4) / 4
        section_ea = YOUNG * np.pi * (outer**2 - inner**2)
        for n in meshes:
            for load in ("moment", "force"):
                changes = {"geometry": geometry,
                           "material": {**ROLLING_UP["material"], "poissons_ratio": nu}}
                if load == "force":
                    changes.update(loads=[{"kind": "force", "node": "tip",
                                           "direction": [0.0, 0.0, -1.0], "magnitude": 1.0,
                                           "unit": "EI/L^2"}],
                                   cases={"parameter": "alpha", "values": [1.0, 5.0, 10.0]})
                scene = _scene(n, MODELS["continuum"], compile_functions, **changes)
                solver = ForwardSolver(build_model(scene), scene.solver)
                for case in load_cases(scene):
                    result = solver.solve(case.loads)
                    if load == "moment":
                        moment = case.value * np.pi * section_ei / LENGTH
                        exact = circular_arc_tip(moment / section_ei, LENGTH)
                        limit = _tip_error(result, director_rod_arc_tip(
                            moment, YOUNG, nu, outer, inner, LENGTH, "stretch")[0])
                    else:
                        force = case.value * section_ei / LENGTH**2
                        exact = elastica_tip_force(force, LENGTH, section_ei, section_ea)
                        # The element's directors shear against r_x: uniform shear, GA.
                        limit = _tip_error(result, elastica_tip_force(
                            force, LENGTH, section_ei, section_ea,
                            section_ea / (2 * (1 + nu))))
                    report["continuum_sections"].append({
                        "section": label, "poissons_ratio": nu, "load": load,
                        "value": case.value, "elements": n, "converged": result.converged,
                        "tip_error_L": _tip_error(result, exact), "limit_error_L": limit})
            print(f"  continuum {label} {n} el.", flush=True)

    # 3c. Slender sections: the in-plane rule against the full one, rolling-up against
    # the arc and the director rod, and the two references' own distance.
    report["slender"] = []
    for diameter in SLENDER_DIAMETERS:
        radius = diameter / 2
        section_ei = YOUNG * np.pi * radius**4 / 4
        for points in IN_PLANE_RULES:
            for n in [n for n in elements if n >= 8]:
                scene = _scene(n, {"model": "continuum", "in_plane_points": points},
                               compile_functions,
                               geometry={"length": LENGTH, "outer_diameter": diameter})
                solver = ForwardSolver(build_model(scene), scene.solver)
                for case in load_cases(scene):
                    result = solver.solve(case.loads)
                    moment = case.value * np.pi * section_ei / LENGTH
                    arc = circular_arc_tip(moment / section_ei, LENGTH)
                    limit = director_rod_arc_tip(moment, YOUNG, NU, radius, 0.0, LENGTH,
                                                 "stretch")[0]
                    report["slender"].append({
                        "diameter_m": diameter, "in_plane_points": points, "elements": n,
                        "lambda": case.value, "converged": result.converged,
                        "tip_error_L": _tip_error(result, arc),
                        "limit_error_L": _tip_error(result, limit),
                        "limit_vs_arc_L": float(np.linalg.norm(limit - arc) / LENGTH)})
            print(f"  slender D = {1e3 * diameter:g} mm, {points} in-plane points", flush=True)

    # 4. Inner iterations at 16 elements, lambda = 2 (structural, VM for a fair ratio).
    for method in ("mip", "displacement", "rootfinder"):
        result, _, prepare, _, median, _ = _timed(_scene(16, MODELS["structural"], False), 2,
                                               repeats, ForwardSettings(method=method))
        report["methods"].append({"method": method, "newton_iterations": result.newton_iterations,
                                  "load_steps": result.load_steps,
                                  "failed_steps": result.failed_steps,
                                  "solve_ms_median": 1e3 * median, "converged": result.converged})

    # 5. Other exact references at 16 (and 32) elements, structural model.
    for alpha in (1.0, 5.0, 10.0):
        scene = _scene(16, MODELS["structural"], False,
                       loads=[{"kind": "force", "node": "tip", "direction": [0.0, 0.0, -1.0],
                               "magnitude": alpha, "unit": "EI/L^2"}],
                       cases={"parameter": "alpha", "values": [1.0]})
        result = ForwardSolver(build_model(scene), scene.solver).solve(load_cases(scene)[0].loads)
        force = alpha * EI / LENGTH**2
        report["validation"].append({
            "case": f"tip force alpha={alpha:g}", "elements": 16,
            "error_vs_extensible_elastica_L": _tip_error(
                result, elastica_tip_force(force, LENGTH, EI, EA)),
            "error_vs_inextensible_elastica_L": _tip_error(
                result, elastica_tip_force(force, LENGTH, EI))})

    # 5b. The stepped robot (Section 6.2): every I_ave rule, refined, with the strain range.
    report["stepped"] = []
    for rule in AVERAGE_SECOND_MOMENTS:
        for per_segment, elastic in ((1, MODELS["structural"]), (2, MODELS["structural"]),
                                     (4, MODELS["structural"]), (1, MODELS["continuum"]),
                                     (2, MODELS["continuum"]), (4, MODELS["continuum"]),
                                     (8, MODELS["continuum"])):
            if elastic is MODELS["continuum"] and rule != "mean_diameter":
                continue
            data = stepped_robot_scene(per_segment, rule, elastic=elastic)
            data["solver"] = {"compile": compile_functions}
            scene = parse_scene(data)
            model = build_model(scene)
            solver = ForwardSolver(model, scene.solver)
            for case in load_cases(scene):
                result = solver.solve(case.loads)
                moment = float(case.loads[1])
                strain = outer_surface_axial_strain(model, result.nodal_coordinates).range
                report["stepped"].append({
                    "average_second_moment": rule, "model": scene.elastic.name,
                    "elements": scene.n_elements, "lambda": case.value, "moment_Nm": moment,
                    "converged": result.converged,
                    "tip_error_L": _tip_error(result, stepped_robot_exact_tip(moment)),
                    "director_rod_error_L": _tip_error(
                        result, stepped_robot_director_rod_tip(moment))
                    if scene.elastic.name == "continuum" else None,
                    "strain_min": strain[0], "strain_max": strain[1],
                    "exact_strain_min": stepped_robot_exact_strain_range(moment)[0],
                    "exact_strain_max": stepped_robot_exact_strain_range(moment)[1]})

    # 6. One mapped element-tangent call over 16 elements: VM against compiled (cold cache).
    report["element_tangent"] = []
    for label, model_name, integral, flags in ELEMENT_TANGENT_ROWS:
        scene = _scene(16, MODELS[model_name], False)
        elastic = scene.elastic if integral is None else \
            dataclasses.replace(scene.elastic, section_integral=integral)
        functions = ElementFunctions.build(elastic)
        model = build_model(scene)
        e = model.reference_coordinates[model.element_dofs].T
        args = (e, e, model.properties.T,
                np.zeros((functions.tangent.size1_in(3), model.n_elements)))
        vm = functions.tangent.map(model.n_elements)
        with temporary_cache():
            start = time.perf_counter()
            native = NativeFunction(functions.tangent, flags)
            compile_s = time.perf_counter() - start
        report["element_tangent"].append({
            "model": label, "instructions": functions.tangent.n_instructions(),
            "flags": " ".join(flags), "vm_ms": 1e3 * _median_call(vm, args, repeats),
            "compiled_ms": 1e3 * _median_call(native, args, repeats), "compile_s": compile_s})

    # 7. Where a Newton iteration goes: 16 elements, lambda = 2, on the planar element, on
    # the 3D element with the out-of-plane coordinates fixed, and with all of them free.
    # Five rounds, spread over the bench's last seconds: this shared machine's noise comes
    # in bursts longer than one round, so each figure is the median of the rounds.
    rounds = {key: [] for key in (("planar", "auto"), ("spatial", "auto"), ("spatial", False))}
    for _ in range(TIMING_ROUNDS):
        for (element, planar), records in rounds.items():
            records.append(_iteration_breakdown(element, planar, repeats, compile_functions))
    report["iteration"] = [_median_record(records) for records in rounds.values()]

    # 8. Exudyn's planar ANCF cable on the same closed circle, in the same run (optional).
    if exudyn_reference.available():
        report["exudyn"] = [exudyn_reference.rolling_up(n, 2.0, max(repeats, 7))
                            for n in elements]

    write_report(folder, "forward", report, _reportmarkdown_table(report, elements),
                 ("forward_error_vs_time.png", lambda path: _plot(report, path)))
    return report


def _iteration_breakdown(element: str, planar, repeats: int, compile_functions: bool) -> dict:
    """Per Newton iteration [us] of the cold closed-circle solve at 16 elements: the
    element loop (compiled: the one call that gathers, evaluates and scatters into the
    band; VM: the mapped tangent), the rest of the assembly (moment loads, constant
    loads, buffers), the banded LU and solve, the stresses update, and the loop
    (everything else: step control, convergence checks)."""
    scene = _scene(16, MODELS["structural"], compile_functions,
                   mesh={"elements": 16, "planar": planar})
    solver = ForwardSolver(build_model(scene), dataclasses.replace(scene.solver, element=element))
    loads = load_cases(scene)[2].loads
    solver.solve(loads)   # first use fills the solver's caches, as in _timed
    times = []
    for _ in range(repeats):
        result = solver.solve(loads)
        times.append(result.solve_time_s)
    model = solver.kernel
    p = solver._kernel_coordinates(result.free_coordinates)
    e = model.nodal_coordinates(p)
    sigma = model.stresses(e)
    element_e = e[model.element_dofs].T
    r, band = model.residual_and_tangent(p, loads, sigma)
    if model.assembly is not None:
        # The compiled element loop: gather, evaluate, scatter into the band, in C.
        kernel = _median_call(model.assembly.element_tangent,
                              (np.asfortranarray(sigma), r.copy(), band.copy(order="F")),
                              repeats)
    else:
        kernel = _median_call(model.numeric_tangent, (element_e, model.element_reference,
                                                      model.properties.T, sigma), repeats)
    assembly = _median_call(model.residual_and_tangent, (p, loads, sigma), repeats) - kernel
    solve = _median_call(lambda: BandedLU.factorize(np.array(band, order="F"),
                                                    model.half_bandwidth).solve(-r), (), repeats)
    stresses = _median_call(model.stresses, (e, np.zeros_like(e)), repeats)
    iteration = statistics.median(times) / result.newton_iterations
    return {"element": ELEMENT_LABELS[element], "planar": planar == "auto",
            "coordinates_per_node": model.coordinates_per_node, "free_coordinates": model.n_free,
            "half_bandwidth": model.half_bandwidth, "solve_ms": 1e3 * statistics.median(times),
            "newton_iterations": result.newton_iterations, "load_steps": result.load_steps,
            "failed_steps": result.failed_steps, "iteration_us": 1e6 * iteration,
            "kernel_us": 1e6 * kernel, "assembly_us": 1e6 * assembly, "solve_us": 1e6 * solve,
            "stresses_us": 1e6 * stresses,
            "loop_us": 1e6 * (iteration - kernel - assembly - solve - stresses)}


def _median_record(records: list[dict]) -> dict:
    """The first record with every timing replaced by its median over the records, and
    the range of the time per iteration."""
    out = dict(records[0])
    for key, value in out.items():
        if key.endswith(("_us", "_ms")) and isinstance(value, float):
            out[key] = statistics.median(r[key] for r in records)
    out["iteration_us_range"] = [min(r["iteration_us"] for r in records),
                                 max(r["iteration_us"] for r in records)]
    return out


def _refinement_cells(cells: list[dict]) -> list:
    """A refinement row's cells from its records (one per mesh, in order): the errors
    against the rod ('n.c.' where not converged), against the second reference ('-'
    where there is none), and the observed order against the second from 16 elements on
    (only where every one of those meshes converged)."""
    first = [r["tip_error_L"] if r["converged"] else "n.c." for r in cells]
    second = [("-" if r["limit_error_L"] is None else r["limit_error_L"])
              if r["converged"] else "n.c." for r in cells]
    tail = [r for r in cells if r["elements"] >= 16]
    order = observed_order([r["elements"] for r in tail], [r["limit_error_L"] for r in tail]) \
        if len(tail) > 1 and all(r["converged"] and r["limit_error_L"] for r in tail) else "-"
    return [*first, *second, order]


def _reportmarkdown_table(report: dict, elements: list[int]) -> str:
    parts = [f"Machine: {report['machine']}; a solve time is the median over "
             f"{TIMING_ROUNDS} rounds, spread over the run, of the median of "
             f"{report['repeats']} solves, after the build and a first solve (its time is "
             "its own column). Produced by `ancf-opt bench forward`.", ""]
    if "cold_compile_s" in report:
        parts += [f"Symbolic build plus compilation of the structural element functions with an "
                  f"empty cache (`gcc {' '.join(NATIVE_FLAGS)}`, called through ctypes): "
                  f"{report['cold_compile_s']:.2f} s; with the cache filled (every later run) "
                  "the `compile s` column applies.", ""]
    parts += ["### Rolling-up, lambda = 1 and 2 (2: the closed circle)", ""]
    parts.append(markdown_table(
        ["lambda", "model", "element", "elements", "compiled", "tip error / L", "Newton it.",
         "load steps", "failed steps", "build s", "compile s", "first solve ms",
         "solve ms (median)", "solve ms (min)"],
        [[r["lambda"], r["model"], ELEMENT_LABELS[r["element"]], r["elements"], r["compiled"],
          r["tip_error_L"], r["newton_iterations"],
          r["load_steps"], r["failed_steps"], r["build_s"], r["compile_s"], r["first_solve_ms"],
          r["solve_ms_median"], r["solve_ms_min"]] for r in report["timing"]]))
    parts += ["", "### Rolling-up tip error / L against element count", ""]
    rows = []
    for model, element in PATHS:
        for lam in (0.5, 1.0, 2.0):
            errs = [r["tip_error_L"] for r in report["accuracy"]
                    if (r["model"], r["element"], r["lambda"]) == (model, element, lam)]
            mid = [e for n, e in zip(elements, errs) if 8 <= n <= 32]
            order = observed_order([n for n in elements if 8 <= n <= 32], mid) if len(mid) > 1 else np.nan
            rows.append([model, ELEMENT_LABELS[element], lam, *errs, order])
    parts.append(markdown_table(["model", "element", "lambda", *[f"{n} el." for n in elements],
                            "order (8-32)"], rows))
    parts += ["", "### Continuum model under refinement: tip error / L against the rod's arc "
              "and against the element's own limit", "",
              "The limit is the director rod (`validation/references.py`, "
              "`director_rod_arc_tip`): plane sections with uniform transverse stretch, the "
              "element's axial strain measure and the split's transverse elasticity; "
              "'-' where the remedy has no such limit. 'n.c.': not converged. Order: "
              "observed, against the limit, from 16 to 64 elements ('-' if one of them "
              "did not converge).", ""]
    meshes = sorted({r["elements"] for r in report["remedies"]})
    rows = []
    for remedy, frame, points in CONTINUUM_CANDIDATES:
        for lam in (0.5, 1.0, 2.0):
            cells = [r for r in report["remedies"]
                     if (r["remedy"], r["moment_frame"], r["in_plane_points"], r["lambda"])
                     == (remedy, frame, points, lam)]
            rows.append([remedy, frame, "axial" if points is None else points, lam,
                         *_refinement_cells(cells)])
    parts.append(markdown_table(
        ["locking remedy", "moment frame", "in-plane points", "lambda",
         *[f"arc, {n} el." for n in meshes],
         *[f"limit, {n} el." for n in meshes], "order (limit)"], rows))
    parts += ["", "### The continuum element (fibre_stretch, section frame) across Poisson's "
              "ratios and on a tube", "",
              "'rod': rolling-up (lambda) against the exact arc, tip force (alpha = F L^2 / "
              "EI) against the extensible elastica. 'nearest': rolling-up against the "
              "element's limit (the director rod of that section and ratio), tip force "
              "against the shearable (Reissner) elastica with GA (the element's directors "
              "shear uniformly over the section); no closed-form limit of this element is "
              "known for a force, whose section also narrows with the curvature. Order: "
              "observed against 'nearest' from 16 to 64 elements.", ""]
    rows = []
    sections = report.get("continuum_sections", [])
    meshes = sorted({r["elements"] for r in sections})
    keys = list(dict.fromkeys((r["section"], r["poissons_ratio"], r["load"], r["value"])
                              for r in sections))
    for section, nu, load, value in keys:
        cells = [r for r in sections if (r["section"], r["poissons_ratio"], r["load"],
                                         r["value"]) == (section, nu, load, value)]
        rows.append([section, nu, ("lambda = " if load == "moment" else "alpha = ") + f"{value:g}",
                     *_refinement_cells(cells)])
    parts.append(markdown_table(
        ["section", "nu", "case", *[f"rod, {n} el." for n in meshes],
         *[f"nearest, {n} el." for n in meshes], "order"], rows))
    parts += ["", "### Slender sections: the in-plane rule of the continuum element", "",
              f"Rolling-up, solid sections, L = {LENGTH:g} m, nu = {NU:g}, the default "
              "element (fibre_stretch, section frame) with the section's in-plane strains "
              "on 2 Gauss points (the default) or on the full 5-point rule. 'arc': against "
              "the exact arc; 'limit': against the director rod; 'limit vs arc': the two "
              "references' distance (closed form), the part of the error that is the "
              "continuum's material and section stretch, O((k R)^2). Order against the "
              "limit from 16 to 64 elements.", ""]
    slender = report.get("slender", [])
    meshes = sorted({r["elements"] for r in slender})
    rows = []
    for key in dict.fromkeys((r["diameter_m"], r["in_plane_points"], r["lambda"])
                             for r in slender):
        cells = [r for r in slender
                 if (r["diameter_m"], r["in_plane_points"], r["lambda"]) == key]
        rows.append([f"{1e3 * key[0]:g}", key[1], key[2], *_refinement_cells(cells),
                     cells[0]["limit_vs_arc_L"]])
    parts.append(markdown_table(
        ["D mm", "in-plane points", "lambda", *[f"arc, {n} el." for n in meshes],
         *[f"limit, {n} el." for n in meshes], "order (limit)", "limit vs arc"], rows))
    parts += ["", "### Inner Newton iteration, structural, 16 elements, lambda = 2 (VM)", ""]
    base = report["methods"][0]["solve_ms_median"]
    parts.append(markdown_table(["method", "Newton it.", "load steps", "failed steps",
                            "solve ms (median)", "time / mip"],
                           [[r["method"], r["newton_iterations"], r["load_steps"],
                             r["failed_steps"], r["solve_ms_median"],
                             r["solve_ms_median"] / base] for r in report["methods"]]))
    parts += ["", "### Other exact references (structural model)", ""]
    rows = [[r["case"], r["elements"], r["error_vs_extensible_elastica_L"],
             r["error_vs_inextensible_elastica_L"]] for r in report["validation"]]
    parts.append(markdown_table(["case", "elements", "vs extensible elastica / L",
                            "vs inextensible elastica / L"], rows))
    parts += ["", "### Stepped robot (Section 6.2): tip error / L against the chain of arcs, "
              "outer-surface axial strain", "",
              "Paper, lambda = 1/2: ANCF -0.0908 .. +0.0901, ANSYS -0.08877 .. +0.08596. "
              "'exact' is the chain of arcs' outer fibre, +-k R + (k R)^2 / 2. 'director-rod "
              "chain': the continuum element's limit (a director-rod arc per segment, "
              "`stepped_robot_director_rod_tip`).", ""]
    parts.append(markdown_table(
        ["I_ave", "model", "elements", "lambda", "M [N m]", "tip error / L",
         "vs director-rod chain / L", "strain min", "strain max", "exact min", "exact max"],
        [[r["average_second_moment"], r["model"], r["elements"], r["lambda"], r["moment_Nm"],
          r["tip_error_L"] if r["converged"] else "not converged",
          "-" if r.get("director_rod_error_L") is None else r["director_rod_error_L"],
          r["strain_min"], r["strain_max"], r["exact_strain_min"], r["exact_strain_max"]]
         for r in report["stepped"]]))
    parts += ["", "### Element tangent, one mapped call over 16 elements", ""]
    structural = report["element_tangent"][0]["compiled_ms"]
    parts.append(markdown_table(["model", "SX instructions per element", "VM ms", "gcc flags",
                                 "compiled ms", "compiled / structural compiled",
                                 "compile s (empty cache)"],
                                [[r["model"], r["instructions"], r["vm_ms"], r["flags"],
                                  r["compiled_ms"], r["compiled_ms"] / structural, r["compile_s"]]
                                 for r in report["element_tangent"]]))
    parts += ["", "### Where a Newton iteration goes (structural, 16 elements, lambda = 2, "
              "cold from the straight robot)", "",
              f"Medians over {TIMING_ROUNDS} rounds (each: a first solve, then "
              f"{report['repeats']} timed ones and the parts timed alone); the range is "
              "that of the rounds' time per iteration.", ""]
    parts.append(markdown_table(
        ["element", "out-of-plane coordinates", "free", "half-bandwidth", "solve ms",
         "Newton it.", "load steps", "failed steps", "us per iteration", "range us",
         "element loop us", "rest of assembly us", "banded LU + solve us", "stresses us",
         "loop us"],
        [[r["element"], "none" if r["element"] == "planar" else
          "fixed" if r["planar"] else "free", r["free_coordinates"], r["half_bandwidth"],
          r["solve_ms"], r["newton_iterations"], r["load_steps"], r["failed_steps"],
          r["iteration_us"], "%.0f-%.0f" % tuple(r["iteration_us_range"]), r["kernel_us"],
          r["assembly_us"], r["solve_us"], r["stresses_us"], r["loop_us"]]
         for r in report["iteration"]]))
    parts += ["", "### Exudyn's ANCFCable2D on the same problem (same run)", ""]
    if "exudyn" not in report:
        parts.append("Exudyn is not installed (`pip install -e \".[compare]\"`); not compared.")
    else:
        rows = []
        for r in report["exudyn"]:
            row = [r["elements"], r["tip_error_L"], r["solve_ms"]]
            for element in ("planar", "spatial"):
                mine = next(t for t in _closed_circle(report) if t["model"] == "structural"
                            and t["element"] == element and t["elements"] == r["elements"])
                row += [mine["tip_error_L"], mine["solve_ms_median"],
                        mine["solve_ms_median"] / r["solve_ms"],
                        _time_at_error(_closed_circle(report), element, r["tip_error_L"])
                        / r["solve_ms"]]
            rows.append(row)
        parts += ["Cold closed circle (lambda = 2); Exudyn 1 load step, Newton to relative "
                  "tolerance 1e-10, EigenSparse; ancf-opt the structural model on the planar "
                  "element and on the 3D element (out-of-plane coordinates fixed), compiled. "
                  "Medians; a ratio is ancf-opt's time over Exudyn's, at equal elements and "
                  "at Exudyn's error (interpolated along ancf-opt's error-time curve).", ""]
        parts.append(markdown_table(
            ["elements", "Exudyn tip error / L", "Exudyn ms",
             "planar: tip error / L", "planar ms", "planar ratio, equal elements",
             "planar ratio, equal error", "3D: tip error / L", "3D ms",
             "3D ratio, equal elements", "3D ratio, equal error"], rows))
    return "\n".join(parts) + "\n"


def _closed_circle(report: dict) -> list[dict]:
    """The timed rows of lambda = 2 (what Exudyn is compared on and the figure shows)."""
    return [r for r in report["timing"] if r["lambda"] == 2.0]


def _time_at_error(timing: list[dict], element: str, error: float | None) -> float:
    """ancf-opt's structural solve time [ms] on ``element`` at ``error`` (log-log
    interpolation over its meshes; nan outside the errors it reached)."""
    rows = sorted((r for r in timing if r["model"] == "structural" and r["element"] == element
                   and r["converged"]),
                  key=lambda r: -r["tip_error_L"])
    if error is None or not rows:
        return float("nan")
    log_e = np.log([r["tip_error_L"] for r in rows])
    log_t = np.log([r["solve_ms_median"] for r in rows])
    # Outside ancf-opt's range of errors there is nothing to interpolate: nan, not a clamp.
    return float(np.exp(np.interp(-np.log(error), -log_e, log_t, left=np.nan,
                                  right=np.nan)))


def _plot(report: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for (model, element), marker in zip(PATHS, ("o", "^", "s")):
        rows = [r for r in _closed_circle(report)
                if (r["model"], r["element"]) == (model, element)]
        ax.loglog([r["solve_ms_median"] for r in rows], [r["tip_error_L"] for r in rows],
                  marker=marker, label=f"{model}, {ELEMENT_LABELS[element]} element "
                                       f"({'compiled' if rows[0]['compiled'] else 'VM'})")
        for r in rows:
            ax.annotate(f"{r['elements']}", (r["solve_ms_median"], r["tip_error_L"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xlabel("solve time after build [ms] (median)")
    ax.set_ylabel("tip error / L")
    ax.set_title("Rolling-up lambda = 2: error against solve time (labels: elements)",
                 fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
