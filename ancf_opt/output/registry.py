"""What a solve writes: one registry entry per output file (its name, whether the run
has it, whether it is a figure, and its writer), so a new output is one entry and the
result set's file names come from the same list."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..scene import Scene


@dataclass(frozen=True)
class Output:
    """One file of a result set: ``applies(scene, run)`` says whether this run has it,
    ``write(scene, run, path)`` writes it; a ``figure`` is skipped with --no-plot."""

    file: str
    write: Callable[[Scene, object, Path], None]
    applies: Callable[[Scene, object], bool] = lambda scene, run: True
    figure: bool = True


def _what(scene: Scene) -> str:
    return f"{scene.elastic.name} model, {scene.n_elements} elements"


def _lengths(run) -> np.ndarray:
    return run.model.properties[:, 0]


def _json(scene, run, path):
    from .files import write_json_atomically
    write_json_atomically(path, run.document)


def _vtk(shapes, contacts):
    def write(scene, run, path):
        from ..model.drawing import disc_rings
        from .export import write_shapes_vtk
        rims = None if scene.discs is None else [
            disc_rings(run.model, e, scene.discs.positions, scene.discs.radii)
            for _, e in shapes(run)]
        write_shapes_vtk(shapes(run), _lengths(run), path, rims, scene.obstacles,
                         contacts(run))
    return write


def _shapes(scene, run, path):
    from .plots import plot_shapes
    plot_shapes(run.model, run.shapes, path,
                f"{scene.name}: deformed shapes ({_what(scene)})", scene.obstacles,
                run.contacts, _discs(scene))


def _converged_cases(run) -> list[dict]:
    """The case records of the run's shapes (one per converged case, in order)."""
    return [r for r in run.document["cases"] if r["converged"]]


def _tensions(records: list[dict]) -> list:
    """Each record's cable tensions [N] (None for a record without cables)."""
    return [None if r.get("tensions") is None else np.asarray(r["tensions"], dtype=float)
            for r in records]


def _shapes_3d(scene, run, path):
    from .plots import plot_robot_3d
    plot_robot_3d(run.model, run.shapes, path,
                  f"{scene.name}: deformed shapes and cables ({_what(scene)})",
                  discs=scene.discs, obstacles=scene.obstacles, contacts=run.contacts,
                  tensions=_tensions(_converged_cases(run)))


def _forward_path(scene, run, path):
    from .animation import Frame, animate_path
    frames = [Frame(r["name"], e, contact, f"converged, {r['stability']['kind']}", tensions)
              for r, (_, e), contact, tensions in zip(
                  _converged_cases(run), run.shapes, run.contacts,
                  _tensions(_converged_cases(run)))]
    animate_path(run.model, frames, path, f"{scene.name}: the cases in order ({_what(scene)})",
                 scene.obstacles, _discs(scene))


PATH_CASES = 3
"""Converged cases from which a forward scene is a path worth an animation."""


def _friction(scene, run, path):
    from .friction_plots import plot_friction_path
    plot_friction_path(_converged_cases(run),
                       run.model.tip_position(run.model.reference_coordinates), path,
                       f"{scene.name}: tendon friction along the cases ({_what(scene)})")


def _has_friction(scene, run) -> bool:
    """A case has friction records only where a cable has friction (cli.solve)."""
    return any(r["friction"] is not None for r in _converged_cases(run))


def _strain(scene, run, path):
    from .plots import plot_axial_strain
    plot_axial_strain(run.model, run.shapes, path,
                      f"{scene.name}: axial Green-Lagrange strain ({_what(scene)})")


def _cross_section(scene, run, path):
    from .plots import plot_cross_section
    plot_cross_section(run.model, run.shapes, path, f"{scene.name}: cross-section "
                       f"deformation per element ({_what(scene)})")


def _targets(scene, run, path):
    from .plots import plot_targets
    plot_targets(run.targets, _lengths(run), path,
                 f"{scene.name}: B-spline target shapes ({scene.n_elements} elements)")


def _main_results(run) -> list:
    return run.results[run.document["method"]]


def _verified_shapes(run) -> list:
    return [(r.name, r.forward.nodal_coordinates) for r in _main_results(run)]


def _verified_contacts(run) -> list:
    from ..contact import contact_of
    return [contact_of(r.forward) for r in _main_results(run)]


def _inverse_title(scene: Scene) -> str:
    return f"{scene.name}, {scene.n_elements} elements"


def _inverse_shapes(scene, run, path):
    from .plots import plot_inverse_shapes
    plot_inverse_shapes(run.model, run.targets, run.results, path,
                        f"{_inverse_title(scene)}: forward-verified shapes", scene.obstacles,
                        _discs(scene))


def _cables(scene, run, path):
    from .plots import plot_cable_actuation
    records = _main_records(run)
    plot_cable_actuation(run.document["cables"], run.document["actuator_bounds"][1],
                         np.array([r["tensions"] for r in records]),
                         np.array([r["cable_length_changes_mm"] for r in records]),
                         [r["name"] for r in records], path,
                         f"{_inverse_title(scene)}: cable tensions and length changes")


def _main_records(run) -> list[dict]:
    return run.document["methods"][run.document["method"]]


def _inverse_3d(scene, run, path):
    from .plots import plot_robot_3d
    plot_robot_3d(run.model, _verified_shapes(run), path,
                  f"{_inverse_title(scene)}: forward-verified shapes and cables",
                  np.array([t.control_points[-1] for t in run.targets]), scene.discs,
                  scene.obstacles, _verified_contacts(run), _tensions(_main_records(run)))


def _moments(scene, run, path):
    from .plots import plot_inverse_moments
    plot_inverse_moments(run.document["actuated_nodes"], run.document["actuator_bounds"],
                         run.results, path, f"{_inverse_title(scene)}: moments per actuated node")


def _tip_error(scene, run, path):
    from .plots import plot_inverse_tip_error
    plot_inverse_tip_error(run.results, run.document["tip_tolerance_L"], path,
                           f"{_inverse_title(scene)}: tip error after the forward check")


def _cable_actuated(scene, run) -> bool:
    return scene.inverse.actuation == "cables"


def _in_3d(scene, run) -> bool:
    """Whether the run has a 3D view: its cables or obstacles are best seen in one."""
    return bool(scene.cables) or bool(scene.obstacles)


FORWARD_OUTPUTS = (
    Output("result.json", _json, figure=False),
    Output("shapes.vtu", _vtk(lambda run: run.shapes, lambda run: run.contacts),
           lambda s, run: bool(run.shapes), False),
    Output("shape.png", _shapes, lambda s, run: bool(run.shapes)),
    Output("shape_3d.png", _shapes_3d, lambda s, run: bool(run.shapes) and _in_3d(s, run)),
    Output("strain.png", _strain, lambda s, run: bool(run.shapes)),
    Output("cross_section.png", _cross_section,
           lambda s, run: bool(run.shapes) and not run.model.elastic.rigid_section),
    Output("target.png", _targets, lambda s, run: bool(run.targets)),
    Output("trajectory.gif", _forward_path, lambda s, run: len(run.shapes) >= PATH_CASES),
    Output("friction.png", _friction, _has_friction),
)
"""The outputs of a forward or target-shape scene."""

def _discs(scene):
    """(arc positions, radii) [m] of the scene's spacer discs, or None."""
    return None if scene.discs is None else (scene.discs.positions, scene.discs.radii)


def _trajectory(scene, run, path):
    from .animation import Frame, animate_path
    from ..contact import contact_of
    frames = [Frame(r.name, r.forward.nodal_coordinates, contact_of(r.forward),
                    f"{r.outcome} (tip error {r.tip_error_L:.1e} L)", tensions,
                    np.asarray(t.control_points[-1], dtype=float))
              for r, t, tensions in zip(_main_results(run), run.targets,
                                        _tensions(_main_records(run)))]
    animate_path(run.model, frames, path, f"{_inverse_title(scene)}: the trajectory",
                 scene.obstacles, _discs(scene))


INVERSE_OUTPUTS = (
    Output("result.json", _json, figure=False),
    Output("shapes.vtu", _vtk(_verified_shapes, _verified_contacts), figure=False),
    Output("inverse_shapes.png", _inverse_shapes),
    Output("inverse_cables.png", _cables, _cable_actuated),
    Output("inverse_shapes_3d.png", _inverse_3d,
           lambda s, run: _cable_actuated(s, run) or bool(s.obstacles)),
    Output("inverse_moments.png", _moments, lambda s, run: not _cable_actuated(s, run)),
    Output("inverse_tip_error.png", _tip_error),
    Output("target.png", _targets),
    Output("trajectory.gif", _trajectory, lambda s, run: len(run.targets) > 1),
)
"""The outputs of an inverse scene."""

RESULT_FILES = tuple(dict.fromkeys(o.file for o in FORWARD_OUTPUTS + INVERSE_OUTPUTS))
"""The files of a solve's result set (an output folder holds these and nothing else)."""


def write_outputs(outputs: tuple[Output, ...], scene: Scene, run, path: Callable[[str], Path],
                  figures: bool = True) -> None:
    """Every output of ``outputs`` that this run has, at ``path(file)``; figures only
    with ``figures``."""
    for output in outputs:
        if (figures or not output.figure) and output.applies(scene, run):
            output.write(scene, run, path(output.file))
