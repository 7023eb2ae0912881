"""Run a scene (forward load cases, or inverse statics over its targets) and collect the
result document (CLI ``solve``)."""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..contact import ContactSolver, ContactState, contact_of
from ..friction import FrictionStep, FrictionSteps
from ..statics.forward import ForwardResult, ForwardSolver
from ..statics.length_control import LengthCommand, LengthSolve, played_by_length, solve_by_length
from ..model.beam import BeamModel
from ..inverse import InverseResult, InverseSolver
from ..output.records import SCHEMA_VERSION, case_record, inverse_record, target_record
from ..scene import (LoadCase, Scene, build_model, inverse_problem, load_cases, scene_solver,
                     target_shapes)
from ..model.strain import outer_surface_axial_strain
from ..targets.shape import TargetShape


@dataclass
class SceneRun:
    """The JSON document of a run, the converged shapes, their contacts (one
    :class:`.contact.ContactState` or None per shape) and the target shapes, for
    plotting."""

    document: dict
    shapes: list[tuple[str, np.ndarray]]
    model: BeamModel
    targets: list[TargetShape]
    contacts: list[ContactState | None] = field(default_factory=list)

    @property
    def all_converged(self) -> bool:
        return self.document["all_converged"]


def run_scene(scene: Scene, progress=None) -> SceneRun:
    """Forward statics of every case in order, each warm-started from the last converged
    one; ``progress(name, result)`` is called after each case."""
    start = time.perf_counter()
    targets = target_shapes(scene)
    model = build_model(scene)
    solver = scene_solver(scene, model)
    build_time = time.perf_counter() - start
    records, shapes, contacts = [], [], []
    previous: ForwardResult | None = None
    cases = load_cases(scene)
    path = _friction_path(solver, scene, cases)
    for case in cases:
        friction = None
        if path is None:
            result, control = _solve_case(solver, scene, case, previous)
        else:
            (result, friction), control = path.step(case, previous), None
        strain_range = None
        if result.converged:
            previous = result
            shapes.append((f"{case.name}: {_loads_label(scene, case)}",
                           result.nodal_coordinates))
            contacts.append(contact_of(result))
            strain_range = outer_surface_axial_strain(model, result.nodal_coordinates).range
        records.append(case_record(case, result, strain_range, model, control, scene.markers,
                                   friction))
        if progress is not None:
            progress(case.name, result)
    document = {
        "schema_version": SCHEMA_VERSION,
        "ancf_opt_version": __version__,
        "scene": scene.name,
        "scene_file": scene.source,
        "elastic_model": scene.elastic.name,
        "elements": scene.n_elements,
        "solver_method": scene.solver.method,
        "element": "planar" if solver.planar else "3D",
        "compiled": solver.kernel.compiled,   # false when compiling fell back to the VM
        "build_time_s": build_time,
        "all_converged": all(r["converged"] for r in records),
        "cases": records,
        "targets": [target_record(t) for t in targets],
    }
    return SceneRun(document, shapes, model, targets, contacts)


def _solve_case(solver: ForwardSolver | ContactSolver, scene: Scene, case: LoadCase,
                previous: ForwardResult | None) -> tuple[ForwardResult, LengthSolve | None]:
    """One forward case: by tension, or (with cables commanded by length) the tensions
    that meet the length commands (:func:`.length_control.solve_by_length`); a length
    solve that did not settle makes the case not converged, with its reason."""
    if not case.by_length.any():
        return solver.solve(case.loads, initial=previous), None
    control = solve_by_length(solver, case.loads, _length_commands(scene, solver.model, case),
                              initial=previous)
    result = control.forward
    if not control.converged:
        return dataclasses.replace(result, converged=False, status=control.status), control
    slack = int(np.sum(control.slack))
    return dataclasses.replace(result, status=(
        f"{result.status}; cable lengths met in {control.iterations} tension iterations"
        + (f", {slack} slack" if slack else ""))), control


def _length_commands(scene: Scene, model: BeamModel, case: LoadCase
                     ) -> tuple[LengthCommand, ...]:
    rest = model.cable_lengths(model.reference_coordinates)
    return tuple(LengthCommand(k, float(rest[k]), float(case.displacements[j]),
                               spec.stiffness)
                 for j, (k, spec) in enumerate(scene.loaded_cables) if case.by_length[j])


class _FrictionPath:
    """A scene's cases walked in order by :class:`.friction.FrictionSteps`, each from the
    stick/slip state the last converged one left (a failed case leaves it as it was)."""

    def __init__(self, solver: ForwardSolver, scene: Scene, cases: list[LoadCase]):
        self.scene = scene
        stiffness = np.array([spec.stiffness for spec in scene.cables])
        self.steps = FrictionSteps(solver, _length_commands(scene, solver.model, cases[0]),
                                   stiffness)
        self.states = None

    def step(self, case: LoadCase, previous: ForwardResult | None
             ) -> tuple[ForwardResult, FrictionStep]:
        step = self.steps.solve(case.loads, self.states, previous,
                                _length_commands(self.scene, self.steps.solver.model, case))
        result = step.forward
        if not step.converged:
            return dataclasses.replace(result, converged=False, status=step.status), step
        self.states = step.states
        return dataclasses.replace(
            result, newton_iterations=step.newton_iterations, solve_time_s=step.solve_time_s,
            status=(f"{result.status}; friction settled in {step.iterations} iterations "
                    f"({step.forward_solves} forward solves), {step.state_changes} hole "
                    f"state changes")), step


def _friction_path(solver, scene: Scene, cases: list[LoadCase]) -> _FrictionPath | None:
    """The path of a scene with friction at some cable's guides, else None."""
    if not cases or not any(spec.cable.friction > 0 for spec in scene.cables):
        return None
    return _FrictionPath(solver, scene, cases)


LOAD_UNITS = {"force": "N", "moment": "N m", "gravity": "m/s^2"}


def _loads_label(scene: Scene, case: LoadCase) -> str:
    """The case's loads in SI units, for a legend: 'tip moment 0.0987 N m, A1 12 N'; a
    cable commanded by length by what its motor reels in ('A2 3 mm')."""
    parts = [f"{spec.name} {np.linalg.norm(vector):.3g} {LOAD_UNITS[spec.kind]}"
             for spec, vector in zip(scene.loads, case.vectors)]
    parts += [f"{c.name} {1e3 * case.displacements[j]:.3g} mm" if by_length else
              f"{c.name} {case.tensions[j]:.3g} N"
              for j, ((_, c), by_length) in enumerate(zip(scene.loaded_cables, case.by_length))]
    return ", ".join(parts)


@dataclass
class InverseRun:
    """The JSON document of an inverse run, the results per method and the targets."""

    document: dict
    results: dict[str, list[InverseResult]]
    model: BeamModel
    targets: list[TargetShape]

    @property
    def all_reached(self) -> bool:
        return self.document["all_reached"]


def _length_check(solver: InverseSolver, scene: Scene, result: InverseResult) -> dict | None:
    """A cable-actuated target's tensions proved by its motors: the length commands that
    realize them played forward by length (:func:`.length_control.played_by_length`);
    None for moments or without a converged equilibrium."""
    if solver.problem.actuation.kind != "cables" or not result.forward.converged:
        return None
    stiffness = np.array([c.stiffness for c in scene.cables])
    solved, commands, positions, tensions = played_by_length(solver.forward, result.forward,
                                                             stiffness)
    return {"converged": solved.converged, "tension_iterations": solved.iterations,
            "max_position_difference_m": positions if solved.converged else None,
            "max_tension_difference_N": tensions if solved.converged else None,
            "displacements_mm": [1e3 * c.displacement for c in commands]}


def run_inverse_scene(scene: Scene, progress=None) -> InverseRun:
    """Inverse statics of every target in order, warm-started, by the scene's method and
    (``compare_ism``) the paper's ISM; ``progress(method, k, n, result)`` after each."""
    start = time.perf_counter()
    targets = target_shapes(scene)
    problem = inverse_problem(scene)
    solver = InverseSolver(problem)
    build_time = time.perf_counter() - start
    methods = [problem.settings.method]
    if scene.inverse.compare_ism and "ism" not in methods:
        methods.append("ism")
    results = {}
    for method in methods:
        results[method] = solver.trajectory(
            targets, method, None if progress is None else
            lambda k, r, m=method: progress(m, k, len(targets), r))
    default = results[methods[0]]
    actuation = problem.actuation
    document = {
        "schema_version": SCHEMA_VERSION,
        "ancf_opt_version": __version__,
        "kind": "inverse",
        "scene": scene.name,
        "scene_file": scene.source,
        "elastic_model": scene.elastic.name,
        "elements": scene.n_elements,
        "free_coordinates": problem.model.n_free,
        "element": "planar" if solver.forward.planar else "3D",
        "compiled": solver.forward.kernel.compiled,   # false when compiling fell back to the VM
        "actuation": actuation.kind,
        **actuation.description(),
        # JSON has no infinity: an absent bound is null.
        "actuator_bounds": [[b if math.isfinite(b) else None for b in bounds]
                            for bounds in (actuation.lower, actuation.upper)],
        "method": methods[0],
        "formulation": problem.settings.formulation,
        "tip_tolerance_L": problem.settings.tip_tolerance,
        "build_time_s": build_time,
        "all_reached": all(r.reached for r in default),
        "targets": [target_record(t) for t in targets],
        "methods": {m: [inverse_record(r, problem.model, actuation.kind,
                                       _length_check(solver, scene, r), scene.markers)
                        for r in rs] for m, rs in results.items()},
    }
    return InverseRun(document, results, problem.model, targets)
