"""From a checked scene to what the solvers take: the BeamModel, the load cases, the
target shapes and the inverse problem."""
from __future__ import annotations

import math

import numpy as np

from ..contact import ContactSolver, forward_solver
from ..element.cross_section import average_second_moment
from ..statics.forward import ForwardSolver
from ..element.kinematics import COORDINATES_PER_NODE, straight_nodal_coordinates
from ..inverse import Actuation, CableActuation, InverseProblem
from ..loads.cable import PieceTensions, piece_count
from ..loads import (CableLoad, Gravity, Load, Moment, PointForce, SectionForce, SectionMoment,
                     unit_direction)
from ..loads.routing import locate
from ..model.beam import BeamModel
from ..targets.shape import TargetShape, target_shape
from .spec import COORDINATE_NAMES, LoadCase, LoadSpec, Scene, SceneError

def reference_bending_stiffness(scene: Scene) -> float:
    """E I [N m^2] of element 1, the EI of the load units."""
    return scene.material.youngs_modulus * scene.sections[0].second_moment


def average_bending_stiffness(scene: Scene) -> float:
    """E I_ave [N m^2] by geometry.average_second_moment, the EI_ave of the load units."""
    return scene.material.youngs_modulus * average_second_moment(
        list(scene.sections), scene.average_second_moment)


def _load_location(spec: LoadSpec, n_elements: int) -> tuple[int, float]:
    """(element, xi) 0-based of a load given by node or by element (gravity: unused)."""
    if spec.kind == "gravity":
        return 0, 0.0
    if spec.node is None:
        return spec.element - 1, spec.xi
    return _node_location(spec.node, n_elements)


def _structure_direction(direction, frame: str, scene: Scene) -> np.ndarray:
    """A unit direction (3,) in the structure frame from a body- or structure-frame one;
    a section-frame direction stays in its section components (t, n2, n3)."""
    d = unit_direction(direction)
    return np.array(scene.base_rotation) @ d if frame == "body" else d


def _plane_component(spec: LoadSpec, scene: Scene) -> float:
    """The component of a load's direction along the plane normal (body y): in the
    deformed section it is n2, the second component."""
    if spec.frame == "section":
        return float(unit_direction(spec.direction)[1])
    normal = np.array(scene.base_rotation)[:, 1]
    return float(np.dot(_structure_direction(spec.direction, spec.frame, scene), normal))


def _structure_axis(direction: np.ndarray) -> int | None:
    """The structure axis a unit direction lies along, if any."""
    axis = int(np.argmax(np.abs(direction)))
    return axis if abs(abs(direction[axis]) - 1.0) < 1e-12 else None


def _plane_normal_axis(scene: Scene) -> int | None:
    """The structure axis along body y (the normal of the plane of motion), if any."""
    return _structure_axis(np.array(scene.base_rotation)[:, 1])


def is_planar(scene: Scene) -> bool:
    """True when every load, moment axis and cable keeps the robot in its body x-z plane
    (forces and gravity in the plane, at y = 0; moments about body y; cables at y = 0)
    and body y is a structure axis, so the out-of-plane coordinates can be fixed
    exactly. A scene with obstacles is solved in 3D (:mod:`..contact`)."""
    axis = _plane_normal_axis(scene)
    if axis is None or scene.obstacles:
        return False
    normal = np.array(scene.base_rotation)[:, 1]
    moment_axes = [(spec.direction, spec.frame) for spec in scene.loads if spec.kind == "moment"]
    if scene.inverse is not None:
        moment_axes += [(axis, scene.inverse.frame) for axis in scene.inverse.axes]
    for direction, frame in moment_axes:
        if np.linalg.norm(np.cross(_structure_direction(direction, frame, scene), normal)) > 1e-12:
            return False
    for spec in scene.loads:
        if spec.kind != "moment" and (abs(_plane_component(spec, scene)) > 1e-12
                                      or spec.y != 0.0):
            return False
    # A cable stays in the x-z plane when it runs at y = 0: angle +-90 deg, no twist.
    return all(c.cable.twist == 0.0 and abs(math.cos(c.cable.angle)) < 1e-12
               for c in scene.cables)


PLANAR_FIXED = {"r": "normal", "r_x": "normal", "r_y": "in_plane", "r_z": "normal"}
"""Coordinates a planar scene holds: the normal component of r, r_x, r_z and the in-plane
components of r_y (7 of 12 per node stay free)."""


def build_model(scene: Scene, extra_loads: tuple[Load, ...] = ()) -> BeamModel:
    """The BeamModel of a scene: straight reference along the body x axis, clamped; the
    scene's loads, then its cables, then ``extra_loads``, then the piece tensions of its cables
    with friction. A planar scene (``mesh.planar``, by default
    detected by :func:`is_planar`) keeps only the in-plane coordinates free."""
    n = scene.n_elements
    rotation = np.array(scene.base_rotation)
    e0 = straight_nodal_coordinates(np.array(scene.base_position), rotation,
                                    scene.node_arc_positions)
    props = np.array([[h, modulus, scene.material.poissons_ratio, s.outer_radius,
                       s.inner_radius] for h, modulus, s in
                      zip(scene.element_lengths, scene.element_moduli, scene.sections)])
    fixed = np.zeros(e0.size, dtype=bool)
    for node in scene.clamped_nodes:
        fixed[COORDINATES_PER_NODE * (node - 1):COORDINATES_PER_NODE * node] = True
    for node, name in scene.fixed_coordinates:
        start = COORDINATES_PER_NODE * (node - 1) + COORDINATE_NAMES[name]
        fixed[start:start + 3] = True
    if scene.planar is True or (scene.planar == "auto" and is_planar(scene)):
        axis = _plane_normal_axis(scene)
        per_node = fixed.reshape(-1, COORDINATES_PER_NODE)
        for name, which in PLANAR_FIXED.items():
            start = COORDINATE_NAMES[name]
            columns = [start + axis] if which == "normal" else \
                [start + k for k in range(3) if k != axis]
            per_node[:, columns] = True
    loads = [_load(spec, scene) for spec in scene.loads]
    loads += [CableLoad(spec.cable) for spec in scene.cables]
    # A clamp holds the section, not the axial strain under it: its slope keeps the base
    # axis but not its length (with |r_x| = 1 forced at the clamp an axially loaded robot
    # would be O(eps h) too long: a cable's compression, 1e-4 L at 16 elements), for
    # every base rotation (dofs.FreeMap). A slope the scene fixes itself stays fixed.
    slopes_fixed = {node for node, name in scene.fixed_coordinates if name == "r_x"}
    stretched = tuple(node - 1 for node in scene.clamped_nodes if node not in slopes_fixed)
    return BeamModel(e0, props, scene.elastic, fixed,
                     loads + list(extra_loads) + piece_tensions(scene),
                     densities=np.full(n, scene.material.density), compile=scene.compile,
                     stretched_nodes=stretched)


def piece_tensions(scene: Scene) -> list[PieceTensions]:
    """The piece tensions of the cables with friction, last in u (loads.cable)."""
    lengths = np.array(scene.element_lengths)
    return [PieceTensions(spec.cable, piece_count(spec.cable, lengths))
            for spec in scene.cables if spec.cable.friction > 0]


def _load(spec: LoadSpec, scene: Scene) -> Load:
    """The load of a [[loads]] entry (gravity with the weight of the spacer discs)."""
    n_elements = scene.n_elements
    if spec.kind == "gravity":
        return Gravity(_disc_masses(scene))
    element, xi = _load_location(spec, n_elements)
    if spec.kind == "moment":
        return SectionMoment(element, xi) if spec.frame == "section" else Moment(element, xi)
    force = SectionForce if spec.frame == "section" else PointForce
    return force(element, xi, spec.y, spec.z)


def _disc_masses(scene: Scene) -> tuple[tuple[int, float, float], ...]:
    """(element, xi, mass [kg]) of every spacer disc with a mass."""
    if scene.discs is None:
        return ()
    return tuple((*locate(s, scene.element_lengths), mass)
                 for s, mass in zip(scene.discs.positions, scene.discs.masses) if mass > 0)


def _node_location(node: int, n_elements: int) -> tuple[int, float]:
    """(element, xi) 0-based of a node number (1-based): node (i) of its element, or the
    last element's node (j) for the tip (the moment acts on node (i), Eq. 59)."""
    return (node - 1, 0.0) if node <= n_elements else (n_elements - 1, 1.0)


def inverse_problem(scene: Scene) -> InverseProblem:
    """The inverse statics problem of a scene with an [inverse] table. Actuated by
    moments: its [[loads]] and cables act as constant loads (at their magnitude and
    tension), one moment load per actuated node follows. Actuated by cables: the
    [[loads]] are constant and every cable's tension is an actuator (pull-only)."""
    spec = scene.inverse
    if spec is None:
        raise SceneError("inverse: the scene has no [inverse] table")
    cases = load_cases(scene)
    fixed_loads = cases[0].loads if cases else np.zeros(0)
    if spec.actuation == "cables":
        actuation = CableActuation(tuple(c.name for c in scene.cables), spec.upper)
        return InverseProblem(build_model(scene), actuation, spec.settings, scene.solver,
                              fixed_loads, scene.obstacles, disc_places(scene))
    moments = tuple(Moment(*_node_location(node, scene.n_elements)) for node in spec.nodes)
    model = build_model(scene, moments)
    axes = tuple(tuple(_structure_direction(axis, spec.frame, scene).tolist())
                 for axis in spec.axes)
    actuation = Actuation(spec.nodes, axes, spec.lower, spec.upper)
    return InverseProblem(model, actuation, spec.settings, scene.solver, fixed_loads,
                          scene.obstacles, disc_places(scene))


def disc_places(scene: Scene) -> tuple[tuple[float, float], ...]:
    """(arc position [m], radius [m]) of every spacer disc: contact candidates."""
    if scene.discs is None:
        return ()
    return tuple(zip(scene.discs.positions, scene.discs.radii))


def scene_solver(scene: Scene, model: BeamModel) -> ForwardSolver | ContactSolver:
    """The forward solver of a scene's model: with contact where it has obstacles."""
    return forward_solver(model, scene.solver, scene.obstacles, disc_places(scene))


def load_cases(scene: Scene) -> list[LoadCase]:
    """The load vector u of every case: direction x magnitude x unit (x parameter) per
    [[loads]] entry, then each cable's tension (x parameter), with the length commands
    (x parameter) of the cables commanded by length; no cases for a scene without loads
    (a target-shape scene)."""
    forward_cables = [c for _, c in scene.loaded_cables]
    if not scene.loads and not forward_cables:
        return []
    ei = reference_bending_stiffness(scene)
    ei_ave = average_bending_stiffness(scene)
    unit_values = {"1": 1.0, "EI/L": ei / scene.length, "pi*EI/L": math.pi * ei / scene.length,
                   "EI/L^2": ei / scene.length**2, "EI_ave/L": ei_ave / scene.length,
                   "pi*EI_ave/L": math.pi * ei_ave / scene.length}
    differences = sum(p.n_parameters for p in piece_tensions(scene))
    cases = []
    for value in scene.cases.values:
        vectors = [_structure_direction(spec.direction, spec.frame, scene)
                   * spec.magnitude * unit_values[spec.unit] * (value if spec.scaled else 1.0)
                   for spec in scene.loads]
        scale = [value if c.scaled else 1.0 for c in forward_cables]
        tensions = [0.0 if c.tension is None else c.tension * k
                    for c, k in zip(forward_cables, scale)]
        displacements = None
        if any(c.displacement is not None for c in forward_cables):
            displacements = np.array([math.nan if c.displacement is None else
                                      c.displacement * k for c, k in zip(forward_cables, scale)])
        cases.append(LoadCase(f"{scene.cases.parameter}={value:g}", scene.cases.parameter,
                              value, np.array(vectors).reshape(-1, 3), np.array(tensions),
                              displacements, differences))
    return cases


def target_shapes(scene: Scene) -> list[TargetShape]:
    """The [[targets]] as B-spline target shapes on the scene's mesh (Section 4)."""
    arc_positions = scene.node_arc_positions
    return [target_shape(t, np.array(scene.base_position), np.array(scene.base_rotation),
                         scene.length, arc_positions)
            for t in scene.targets]
