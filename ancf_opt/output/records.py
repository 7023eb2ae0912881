"""Result records: the JSON documents of a run (written by :mod:`.output`)."""
from __future__ import annotations

import dataclasses

import numpy as np

from ..contact import contact_of
from ..element.kinematics import COORDINATES_PER_NODE
from ..statics.forward import ForwardResult
from ..inverse import InverseResult
from ..statics.length_control import LengthSolve
from ..friction import FrictionStep
from ..model.beam import BeamModel
from ..model.markers import Marker, marker_positions
from ..scene import LoadCase
from ..contact.stability import equilibrium_stability
from ..model.strain import cross_section_deformation
from ..targets.shape import TargetShape

SCHEMA_VERSION = 14


def tip_frame(e: np.ndarray) -> dict[str, list[float]]:
    """Tip position [m] and gradients r_x, r_y, r_z [-] of the last node."""
    tip = np.asarray(e)[-COORDINATES_PER_NODE:]
    return {"position": tip[0:3].tolist(), "r_x": tip[3:6].tolist(),
            "r_y": tip[6:9].tolist(), "r_z": tip[9:12].tolist()}


def cable_length_changes_mm(model: BeamModel, e: np.ndarray) -> np.ndarray:
    """Delta l = l(q) - l(q0) (n_cables,) [mm] of every cable: negative when the motor has
    reeled the cable in."""
    return 1e3 * (model.cable_lengths(e) - model.cable_lengths(model.reference_coordinates))


def markers_record(model: BeamModel, e: np.ndarray, markers: tuple[Marker, ...],
                   converged: bool) -> dict[str, list[float] | None]:
    """The position [m] of every marker by name (null where the solve did not converge)."""
    positions = marker_positions(model, e, markers)
    return {m.name: (p.tolist() if converged else None) for m, p in zip(markers, positions)}


def friction_record(step: FrictionStep | None) -> dict | None:
    """A friction step's cables: tensions along each (proximal to distal), the hole
    states and wrap angles; None without friction."""
    if step is None:
        return None
    return {"iterations": step.iterations, "state_changes": step.state_changes,
            "cables": [{"cable": c.cable + 1, "name": c.name,
                        "tensions_N": c.tensions.tolist(),
                        "holes": list(c.states),
                        "wraps_deg": np.degrees(c.wraps).tolist(),
                        "unstretched_m": c.unstretched.tolist()} for c in step.chains]}


def case_record(case: LoadCase, result: ForwardResult,
                strain_range: tuple[float, float] | None, model: BeamModel,
                control: LengthSolve | None = None, markers: tuple[Marker, ...] = (),
                friction: FrictionStep | None = None) -> dict:
    """The result schema of one load case (see docs/results.md); strain_range is the
    outer-surface axial strain (min, max) [-] of a converged case, else None; control the
    length-control solve of a case with cables commanded by length; the scene's
    markers; ``friction`` the step of a scene with friction at its guides."""
    frame = tip_frame(result.nodal_coordinates)
    by_length = case.by_length
    return {
        "name": case.name,
        "parameter": {case.parameter: case.value},
        "loads": case.vectors.tolist(),
        "tensions": result.loads[model.load_terms.cable_slots].tolist(),
        "displacements_mm": [1e3 * float(d) if commanded else None for d, commanded in
                             zip(case.displacements, by_length)] if case.displacements
                            is not None else [None] * len(by_length),
        "slack_cables": ([int(k) + 1 for k in np.flatnonzero(by_length)[control.slack]]
                         if control is not None and control.converged else
                         [c.cable + 1 for c in friction.chains if c.slack]
                         if friction is not None else []),
        "length_control": None if control is None else {
            "iterations": control.iterations,
            "active_set_changes": control.active_set_changes,
            "complementarity": (control.complementarity if control.converged else None),
            "gaps_m": [float(g) if np.isfinite(g) else None for g in control.gaps]},
        "cable_length_changes_mm": (cable_length_changes_mm(model, result.nodal_coordinates)
                                    .tolist() if result.converged
                                    else [None] * len(model.cables)),
        "converged": result.converged,
        "status": result.status,
        "newton_iterations": result.newton_iterations,
        "load_steps": result.load_steps,
        "failed_steps": result.failed_steps,
        "load_factor_reached": result.load_factor,
        "residual_norm": result.residual_norm,
        "solve_time_s": result.solve_time_s,
        "tip_position": frame["position"],
        "tip_frame": {k: v for k, v in frame.items() if k != "position"},
        "markers": markers_record(model, result.nodal_coordinates, markers, result.converged),
        "friction": friction_record(friction) if result.converged else None,
        "outer_surface_axial_strain": (None if strain_range is None else
                                       {"min": strain_range[0], "max": strain_range[1]}),
        "nodal_coordinates": result.nodal_coordinates.tolist(),
        "cross_section": (_cross_section_record(model, result.nodal_coordinates)
                          if result.converged and not model.elastic.rigid_section else None),
        "contact": contact_record(result),
        "stability": stability_record(model, result),
        "unstable_along_path_at": result.unstable_at,
    }


def stability_record(model: BeamModel, result: ForwardResult) -> dict | None:
    """The equilibrium's stability (:func:`..stability.equilibrium_stability`); None where
    it did not converge."""
    stability = equilibrium_stability(model, result)
    return None if stability is None else {
        "smallest_eigenvalue": stability.smallest_eigenvalue, "kind": stability.kind,
        "held_contacts": stability.held}


def contact_record(result: ForwardResult) -> dict | None:
    """The contact of a converged equilibrium among obstacles (None otherwise): every
    candidate's reference arc [m] and gap to each obstacle [m], the contacts (candidates
    with a force) with their obstacle, point [m], normal force [N] and direction, the
    smallest gap over the whole centre line [m], the complementarity residual and the
    resultant contact force [N]."""
    contact = contact_of(result)
    if contact is None:
        return None
    names = [obstacle.name for obstacle in contact.obstacles]
    return {
        "obstacles": names,
        "candidate_arc_m": contact.points.arc.tolist(),
        "candidate_gaps_m": contact.gaps.tolist(),
        "contacts": [{"obstacle": names[o], "arc_m": float(contact.points.arc[k]),
                      "point": contact.positions[k].tolist(),
                      "force_N": float(contact.forces[k, o]),
                      "normal": contact.normals[k, o].tolist()}
                     for k, o in zip(*np.nonzero(contact.active))],
        "smallest_gap_m": contact.smallest_gap,
        "complementarity": contact.complementarity,
        "resultant_N": contact.resultant.tolist(),
    }


def _cross_section_record(model: BeamModel, e: np.ndarray) -> dict:
    section = cross_section_deformation(model, e)
    return {"arc_m": section.arc.tolist(), "area_change": section.area_change.tolist(),
            "ovalization": section.ovalization.tolist(), "shear_rad": section.shear.tolist()}


def target_record(target: TargetShape) -> dict:
    """A B-spline target shape: control points [m], arc length [m], nodal coordinates;
    ``no_shape``, why a bare tip has none (the tip alone is the target), else None."""
    return {
        "name": target.name,
        "tip": target.control_points[-1].tolist(),
        "control_points": target.control_points.tolist(),
        "arc_length": target.arc_length,
        "nodal_coordinates": target.nodal_coordinates.tolist(),
        "no_shape": target.no_shape,
    }


def inverse_record(result: InverseResult, model: BeamModel, actuation_kind: str,
                   length_check: dict | None = None, markers: tuple[Marker, ...] = ()) -> dict:
    """One target of an inverse run (see docs/results.md): the moments [N m], or the
    tensions [N] with each cable's length change [mm], the slack cables (at zero tension;
    numbered 1..n) and ``length_check``, the motors' length commands played forward; the
    scene's markers in the equilibrium found."""
    if actuation_kind == "cables":
        actuation = {"tensions": result.actuation.tolist(),
                     "cable_length_changes_mm": cable_length_changes_mm(
                         model, result.forward.nodal_coordinates).tolist(),
                     "slack_cables": [k + 1 for k, t in enumerate(result.actuation) if t <= 0.0],
                     "length_check": length_check}
    else:
        actuation = {"moments": result.actuation.tolist()}
    return {
        "name": result.name,
        "method": result.method,
        "target_tip": result.target_tip.tolist(),
        **actuation,
        "reached": result.reached,
        "outcome": result.outcome,
        "status": result.status,
        "solver_success": result.solver_success,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "solve_time_s": result.solve_time_s,
        "check_time_s": result.check_time_s,
        "tip": result.tip.tolist(),
        "tip_error_L": result.tip_error_L,
        "markers": markers_record(model, result.forward.nodal_coordinates, markers,
                                  result.forward.converged),
        "active_bounds": result.active_bounds,
        "bounds_respected": result.bounds_respected,
        "forward_converged": result.forward.converged,
        "nodal_coordinates": result.forward.nodal_coordinates.tolist(),
        "contact": contact_record(result.forward),
        "stability": stability_record(model, result.forward),
        "second_start": None if result.second_start is None else {
            **dataclasses.asdict(result.second_start),
            "disagree": result.second_start.disagree},
    }
