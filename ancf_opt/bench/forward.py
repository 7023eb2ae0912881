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
import numpy as np

from ..element.cross_section import AVERAGE_SECOND_MOMENTS
from ..element.element_functions import ElementFunctions
from ..model.codegen import NativeFunction, temporary_cache
from ..model.strain import outer_surface_axial_strain
from ..output.files import ResultFolder
from ..scene import build_model, load_cases, parse_scene
from ..statics.forward import BandedLU, ForwardSolver
from ..statics.settings import ForwardSettings
from ..validation.paper_problems import stepped_robot_director_rod_tip, \
    stepped_robot_exact_strain_range, stepped_robot_exact_tip, stepped_robot_scene
from ..validation.references import circular_arc_tip, director_rod_arc_tip, \
    elastica_tip_force
from . import exudyn_reference
from .common import DIAMETER, EA, EI, LENGTH, NU, ROLLING_UP, YOUNG, write_report
from .contact import contact_forward_markdown, contact_forward_table
from .forward_cases import (MODELS, CONTINUUM_CANDIDATES, SLENDER_DIAMETERS, IN_PLANE_RULES,
                            CONTINUUM_SECTIONS, DIRECTOR_ROD_AXIAL, PATHS, ELEMENT_LABELS,
                            TIMED_LAMBDAS, TIMING_ROUNDS, ELEMENT_TANGENT_ROWS)
from .forward_report import forward_markdown, plot_error_against_time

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

    # One function per table, in the order of the report.
    for table in (_cold_compile, _rolling_up_timing, _accuracy_every_lambda,
                  _continuum_candidates, _continuum_sections, _slender_sections,
                  _inner_methods, _tip_force_references, _stepped_robot, _element_tangent,
                  _iteration_table, _exudyn, contact_forward_table):
        table(report, elements, repeats, compile_functions)

    write_report(folder, "forward", report,
                 forward_markdown(report, elements) + contact_forward_markdown(report),
                 ("forward_error_vs_time.png", lambda path: plot_error_against_time(report, path)))
    return report


def _cold_compile(report: dict, elements: list[int], repeats: int,
                  compile_functions: bool) -> None:
    """Cold compilation (empty cache) of the structural element functions."""
    if compile_functions:
        ElementFunctions.build.cache_clear()
        with temporary_cache():
            start = time.perf_counter()
            ForwardSolver(build_model(_scene(16, MODELS["structural"], True)))
            report["cold_compile_s"] = time.perf_counter() - start


def _rolling_up_timing(report: dict, elements: list[int], repeats: int,
                       compile_functions: bool) -> None:
    """Rolling-up lambda = 1 and 2: error, iterations, build and solve time per mesh
    and path. All solvers are built first, then timed in rounds that sweep every
    row, so that a burst of load on this shared machine falls on one round of every
    row, not on all the solves of a few rows; each row reports the median of its
    rounds' medians."""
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


def _accuracy_every_lambda(report: dict, elements: list[int], repeats: int,
                           compile_functions: bool) -> None:
    """Every lambda for every path and all meshes (one solve each, VM)."""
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


def _continuum_candidates(report: dict, elements: list[int], repeats: int,
                          compile_functions: bool) -> None:
    """Continuum candidates under refinement, against the rod's arc and against the
    limit of the element's own kinematics and material (the director rod)."""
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


def _continuum_sections(report: dict, elements: list[int], repeats: int,
                        compile_functions: bool) -> None:
    """The default continuum element across Poisson's ratios and on a tube: rolling-
    up against the arc and its director-rod limit, tip forces against the elastica."""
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


def _slender_sections(report: dict, elements: list[int], repeats: int,
                      compile_functions: bool) -> None:
    """Slender sections: the in-plane rule against the full one, rolling-up against
    the arc and the director rod, and the two references' own distance."""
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


def _inner_methods(report: dict, elements: list[int], repeats: int,
                   compile_functions: bool) -> None:
    """Inner iterations at 16 elements, lambda = 2 (structural, VM for a fair
    ratio)."""
    for method in ("mip", "displacement", "rootfinder"):
        result, _, prepare, _, median, _ = _timed(_scene(16, MODELS["structural"], False), 2,
                                               repeats, ForwardSettings(method=method))
        report["methods"].append({"method": method, "newton_iterations": result.newton_iterations,
                                  "load_steps": result.load_steps,
                                  "failed_steps": result.failed_steps,
                                  "solve_ms_median": 1e3 * median, "converged": result.converged})


def _tip_force_references(report: dict, elements: list[int], repeats: int,
                          compile_functions: bool) -> None:
    """Other exact references at 16 (and 32) elements, structural model."""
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


def _stepped_robot(report: dict, elements: list[int], repeats: int,
                   compile_functions: bool) -> None:
    """The stepped robot (Section 6.2): every I_ave rule, refined, with the strain
    range."""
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


def _element_tangent(report: dict, elements: list[int], repeats: int,
                     compile_functions: bool) -> None:
    """One mapped element-tangent call over 16 elements: VM against compiled (cold
    cache)."""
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


def _iteration_table(report: dict, elements: list[int], repeats: int,
                     compile_functions: bool) -> None:
    """Where a Newton iteration goes: 16 elements, lambda = 2, on the planar
    element, on the 3D element with the out-of-plane coordinates fixed, and with all
    of them free. Five rounds, spread over the bench's last seconds: this shared
    machine's noise comes in bursts longer than one round, so each figure is the
    median of the rounds."""
    rounds = {key: [] for key in (("planar", "auto"), ("spatial", "auto"), ("spatial", False))}
    for _ in range(TIMING_ROUNDS):
        for (element, planar), records in rounds.items():
            records.append(_iteration_breakdown(element, planar, repeats, compile_functions))
    report["iteration"] = [_median_record(records) for records in rounds.values()]


def _exudyn(report: dict, elements: list[int], repeats: int,
            compile_functions: bool) -> None:
    """Exudyn's planar ANCF cable on the same closed circle, in the same run
    (optional)."""
    if exudyn_reference.available():
        report["exudyn"] = [exudyn_reference.rolling_up(n, 2.0, max(repeats, 7))
                            for n in elements]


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
    p = solver.kernel_coordinates(result.free_coordinates)
    e = model.nodal_coordinates(p)
    sigma = model.stresses(e)
    element_e = e[model.element_dofs].T
    r, band = model.residual_and_tangent(p, loads, sigma)
    if model.back_ends.assembly is not None:
        # The compiled element loop: gather, evaluate, scatter into the band, in C.
        kernel = _median_call(model.back_ends.assembly.element_tangent,
                              (np.asfortranarray(sigma), r.copy(), band.copy(order="F")),
                              repeats)
    else:
        kernel = _median_call(model.evaluation.tangent, (element_e, model.element_reference,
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
