"""Solve every load case of a scene and collect the result document (CLI ``solve``)."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from . import __version__
from .forward import ForwardResult, ForwardSolver
from .model import BeamModel
from .results import SCHEMA_VERSION, case_record, target_record
from .scene import Scene, build_model, load_cases, target_shapes
from .strain import outer_surface_axial_strain
from .target import TargetShape


@dataclass
class SceneRun:
    """The JSON document of a run, the converged shapes and the target shapes, for
    plotting."""

    document: dict
    shapes: list[tuple[str, np.ndarray]]
    model: BeamModel
    targets: list[TargetShape]

    @property
    def all_converged(self) -> bool:
        return self.document["all_converged"]


def run_scene(scene: Scene, progress=None) -> SceneRun:
    """Forward statics of every case in order, each warm-started from the last converged
    one; ``progress(name, result)`` is called after each case."""
    start = time.perf_counter()
    targets = target_shapes(scene)
    model = build_model(scene)
    solver = ForwardSolver(model, scene.solver)
    build_time = time.perf_counter() - start
    records, shapes = [], []
    previous: ForwardResult | None = None
    for case in load_cases(scene):
        result = solver.solve(case.loads, initial=previous)
        strain_range = None
        if result.converged:
            previous = result
            shapes.append((case.name, result.nodal_coordinates))
            strain_range = outer_surface_axial_strain(model, result.nodal_coordinates).range
        records.append(case_record(case, result, strain_range))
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
        "compiled": scene.compile,
        "build_time_s": build_time,
        "all_converged": all(r["converged"] for r in records),
        "cases": records,
        "targets": [target_record(t) for t in targets],
    }
    return SceneRun(document, shapes, model, targets)
