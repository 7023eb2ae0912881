"""Reading what acts on the robot and what is asked of it: loads, cases, cables, tip
targets, the inverse problem and the solver settings."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..loads.routing import CHANNEL_POINTS, Cable, locate
from ..model.mesh import node_at
from ..element.cross_section import CircularSection
from ..statics.settings import ForwardSettings
from ..inverse import WITH_CONTACT, ActuatorBounds, InverseSettings
from ..targets.shape import TargetError, TipTarget, control_points
from .spec import CableSpec, CaseSpec, Discs, InverseSpec, LoadSpec, SceneError
from .table import MAX_LOAD, Table, check_direction, check_type, node_number

MAX_TURN_PER_ELEMENT = 360.0
"""[deg] of twist per element length at the most."""


def read_load(t: Table, index: int, n_elements: int) -> LoadSpec:
    key = f"loads[{index}]"
    kind = t.get("kind")
    direction = check_direction(t.get("direction"), f"{key}.direction")
    magnitude = t.get("magnitude")
    unit = t.get("unit")
    frame = t.get("frame")
    if frame == "section" and kind == "gravity":
        raise SceneError(f"{key}.frame: section is for forces and moments; choose body or "
                         f"structure for gravity")
    node = element = None
    xi = y = z = 0.0
    if kind != "gravity":
        raw_node = t.get("node", None)
        if raw_node is not None:
            node = node_number(raw_node, f"{key}.node", 1, n_elements + 1)
        else:
            element = t.get("element")
            if not 1 <= element <= n_elements:
                raise SceneError(f"{key}.element: element {element} does not exist "
                                 f"(elements 1..{n_elements})")
            xi = t.get("xi")
        if kind == "force":
            y = t.get("y")
            z = t.get("z")
    scaled = t.get("scaled", kind != "gravity")
    name = t.get("name", f"{kind} {index + 1}")
    t.finish()
    return LoadSpec(kind, direction, magnitude, unit, frame, node, element, xi, y, z, scaled, name)


def read_cases(t: Table) -> CaseSpec:
    parameter = t.get("parameter")
    values = t.get("values")
    if not isinstance(values, list) or not values:
        raise SceneError("cases.values: expected a non-empty list of numbers")
    values = tuple(check_type(v, "number", f"cases.values[{i}]") for i, v in enumerate(values))
    t.finish()
    return CaseSpec(parameter, values)


def read_cable(t: Table, index: int, nodes: np.ndarray,
                sections: tuple[CircularSection, ...], cable_actuated: bool,
                inverse: bool = False, discs: Discs | None = None) -> CableSpec:
    """One [[cables]] entry, checked against the mesh (``nodes`` (n_nodes,) [m]: the
    nodes' arc positions) and the sections it runs through; ``inverse``: the scene has an
    [inverse] table (no length commands)."""
    key = f"cables[{index}]"
    name = t.get("name", f"cable {index + 1}")
    offset = t.get("offset")
    offset_end = t.get("offset_end", offset)
    angle_deg = t.get("angle")
    twist_deg = t.get("twist")
    max_twist = MAX_TURN_PER_ELEMENT / float(np.max(np.diff(nodes)))
    if not abs(twist_deg) <= max_twist:
        raise SceneError(f"{key}.twist: {twist_deg:g} deg/m is more than one turn per element "
                         f"length ({max_twist:g} deg/m on this mesh), which the channel's "
                         f"{CHANNEL_POINTS} Gauss points per element cannot follow")
    angle, twist = math.radians(angle_deg), math.radians(twist_deg)
    node = _termination_node(t.get("termination"), f"{key}.termination", nodes)
    termination = float(nodes[node - 1])
    raw_guides = t.get("guides")
    if raw_guides == "nodes":
        guides = tuple(float(s) for s in nodes[1:node])
    elif raw_guides == "channel":
        guides = "channel"
    elif raw_guides == "discs":
        guides = _disc_guides(discs, termination, key)
    elif isinstance(raw_guides, list):
        if not raw_guides:
            raise SceneError(f"{key}.guides: a cable needs at least one guide; give arc "
                             f"positions [m], \"nodes\" or \"channel\"")
        values = [check_type(v, "number", f"{key}.guides[{i}]")
                  for i, v in enumerate(raw_guides)]
        if any(not 0 < v <= termination * (1 + 1e-12) for v in values) or \
                any(b <= a for a, b in zip(values, values[1:])):
            raise SceneError(f"{key}.guides: arc positions must increase within (0, "
                             f"{termination:g}] m (the termination)")
        # The termination is the cable's last guide, whether listed or not.
        guides = tuple(values[:-1]) + (termination,) if math.isclose(
            values[-1], termination, rel_tol=1e-12) else tuple(values) + (termination,)
    else:
        raise SceneError(f"{key}.guides: expected \"nodes\", \"channel\", \"discs\" or a list "
                         f"of arc positions [m], got {raw_guides!r}")
    tension = t.get("tension", None)
    displacement, stiffness = _length_command(t, key, termination, inverse)
    if cable_actuated and tension is not None:
        raise SceneError(f"{key}.tension: the tensions are the unknowns when "
                         f"inverse.actuation = \"cables\"; remove it")
    if tension is not None and displacement is not None:
        raise SceneError(f"{key}.displacement: a cable is commanded by tension or by "
                         f"length, not both; remove tension or displacement")
    if not cable_actuated and tension is None and displacement is None:
        raise SceneError(f"{key}.tension: missing required key (the cable's tension [N], "
                         f"or displacement [m] to command it by length)")
    if tension is not None and not (0 <= tension <= MAX_LOAD):
        raise SceneError(f"{key}.tension: a cable can only pull: 0 <= tension <= "
                         f"{MAX_LOAD:g} N, got {tension:g}")
    max_tension = t.get("max_tension", math.inf if not cable_actuated else ...)
    if not max_tension > 0 or (cable_actuated and not math.isfinite(max_tension)) \
            or (math.isfinite(max_tension) and max_tension > MAX_LOAD):
        raise SceneError(f"{key}.max_tension: must be a finite number in (0, {MAX_LOAD:g}] N, "
                         f"got {max_tension:g}")
    if tension is not None and tension > max_tension:
        raise SceneError(f"{key}.tension: {tension:g} N exceeds max_tension = "
                         f"{max_tension:g} N")
    scaled = t.get("scaled")
    in_bore = t.get("in_bore")
    friction = t.get("friction")
    t.finish()
    try:
        cable = Cable(offset=offset, termination=termination, angle=angle, twist=twist,
                      offset_end=offset_end, guides=guides, name=name, friction=friction)
    except ValueError as err:
        raise SceneError(f"{key}: {err}") from None
    if raw_guides == "discs":
        if in_bore:
            raise SceneError(f"{key}.in_bore: a cable guided by discs runs through their holes, "
                             f"not in the bore")
        _check_holes_in_discs(cable, discs, sections, nodes, key)
    else:
        _check_cable_inside(cable, sections, nodes, key, in_bore)
    return CableSpec(cable, tension, scaled, max_tension, displacement, stiffness)


def _termination_node(raw: Any, key: str, nodes: np.ndarray) -> int:
    """The 1-based node a cable ends at: a node number, "tip", or an arc position [m]
    (a float) that must be a node's (mesh.nodes_at places one)."""
    if not isinstance(raw, float):
        return node_number(raw, key, 2, nodes.size)
    check_type(raw, "number", key)
    if not 0 < raw <= nodes[-1] * (1 + 1e-12):
        raise SceneError(f"{key}: {raw:g} m is not on the robot (0, {nodes[-1]:g}] m")
    node = node_at(nodes, raw)
    if node is None:
        near = nodes[int(np.argmin(np.abs(nodes - raw)))]
        raise SceneError(f"{key}: no node at {raw:g} m (the nearest is at {near:g} m); list "
                         f"it in mesh.nodes_at so the mesh puts one there")
    return node + 1


def _length_command(t: Table, key: str, termination: float,
                    inverse: bool) -> tuple[float | None, float]:
    """(displacement [m] or None, stiffness [N]) of a cable: a length command is for
    forward scenes, and reels in less than the cable is long."""
    displacement = t.get("displacement", None)
    stiffness = t.get("stiffness", math.inf)
    if displacement is not None and inverse:
        raise SceneError(f"{key}.displacement: length commands are for forward scenes; the "
                         f"inverse solves for tensions (and reports the length changes that "
                         f"realize them)")
    if displacement is not None and not abs(displacement) < termination:
        raise SceneError(f"{key}.displacement: {displacement:g} m is not below the cable's "
                         f"length ({termination:g} m along the robot)")
    if not stiffness > 0:
        raise SceneError(f"{key}.stiffness: must be > 0 N (the tendon's EA), got "
                         f"{stiffness:g}")
    return displacement, stiffness


def _disc_guides(discs: Discs | None, termination: float, key: str) -> tuple[float, ...]:
    """The arc positions of the discs a cable passes, ending at its termination, which
    must be a disc."""
    if discs is None:
        raise SceneError(f"{key}.guides: \"discs\" needs a [discs] table")
    if discs.at(termination) is None:
        raise SceneError(f"{key}.termination: a cable guided by discs ends at one; there is "
                         f"no disc at its termination (s = {termination:g} m)")
    return tuple(s for s in discs.positions if s < termination * (1 - 1e-12)) + (termination,)


def _check_holes_in_discs(cable: Cable, discs: Discs, sections: tuple[CircularSection, ...],
                          nodes: np.ndarray, key: str) -> None:
    """Every hole the cable passes inside its disc and outside the backbone there (the
    tendon runs through free space from hole to hole): the backbone's outer radius <
    offset < the disc's radius."""
    for s in cable.guides:
        k = discs.at(s)
        rho = float(cable.radius(s))
        which = "offset_end" if s > 0.5 * cable.termination else "offset"
        if not 0 <= rho < discs.radii[k]:
            raise SceneError(f"{key}.{which}: the cable's hole in disc {k + 1} (s = {s:g} m) "
                             f"is {rho:g} m off the centre line, beyond the disc's radius "
                             f"{discs.radii[k]:g} m")
        backbone = sections[locate(s, np.diff(nodes))[0]]
        if rho <= backbone.outer_radius:
            raise SceneError(f"{key}.{which}: the cable's hole in disc {k + 1} (s = {s:g} m) "
                             f"is {rho:g} m off the centre line, inside the backbone (outer "
                             f"radius {backbone.outer_radius:g} m): the tendon would run "
                             f"through it from hole to hole")


def _check_cable_inside(cable: Cable, sections: tuple[CircularSection, ...], nodes: np.ndarray,
                        key: str, in_bore: bool) -> None:
    """The cable's offset within the wall of every section it runs through, or (``in_bore``)
    within its bore (the offset is linear in s, so the ends of each element's stretch
    decide)."""
    for j, section in enumerate(sections):
        start = float(nodes[j])
        if start >= cable.termination * (1 - 1e-12):
            break
        for s in (start, min(float(nodes[j + 1]), cable.termination)):
            rho = float(cable.radius(s))
            which = "offset_end" if s > 0.5 * cable.termination else "offset"
            where = f"{rho:g} m off the centre line at s = {s:g} m"
            if in_bore and not 0 <= rho < section.inner_radius:
                raise SceneError(f"{key}.{which}: a cable in the bore runs {where}, outside the "
                                 f"bore of element {j + 1} (inner radius "
                                 f"{section.inner_radius:g} m)")
            if in_bore:
                continue
            if rho < 0 or rho >= section.outer_radius:
                raise SceneError(f"{key}.{which}: the cable runs {where}, outside the section "
                                 f"of element {j + 1} (outer radius {section.outer_radius:g} m)")
            if section.inner_radius > 0 and rho <= section.inner_radius:
                raise SceneError(f"{key}.{which}: the cable runs {where}, inside the bore of "
                                 f"element {j + 1} (inner radius {section.inner_radius:g} m); "
                                 f"in_bore = true puts it there")


def read_targets(tables: list[Table], base, rotation, length: float) -> tuple[TipTarget, ...]:
    """[[targets]] entries; each given with a direction or intermediate points is checked
    against the tip-target rule here, once."""
    targets = []
    for i, t in enumerate(tables):
        key = t.path
        tip = t.get("tip")
        direction = t.get("tip_direction", None)
        if direction is not None:
            direction = check_direction(direction, f"{key}.tip_direction")
        via = t.get("intermediate_points")
        if not isinstance(via, list):
            raise SceneError(f"{key}.intermediate_points: expected a list of points")
        via = tuple(check_type(p, "point", f"{key}.intermediate_points[{k}]")
                    for k, p in enumerate(via))
        parameterization = t.get("parameterization")
        target = TipTarget(tip, direction, via, t.get("name", f"target {i + 1}"),
                           parameterization)
        t.finish()
        # A bare tip always makes a target (the tip alone where the rule has no curve:
        # the inverse decides it); a direction or intermediate points the rule cannot
        # honour are wrong.
        if direction is not None or via:
            try:
                control_points(target, np.array(base), np.array(rotation), length)
            except TargetError as err:
                raise SceneError(f"{key}: {err}") from None
        targets.append(target)
    return tuple(targets)


def _bounds(value: Any, n: int, key: str) -> tuple[float, ...]:
    if isinstance(value, list):
        if len(value) != n:
            raise SceneError(f"{key}: expected one bound per actuated node ({n}), "
                             f"got {len(value)}")
        return tuple(check_type(v, "number", f"{key}[{i}]") for i, v in enumerate(value))
    return (check_type(value, "number", key),) * n


def read_inverse(t: Table, n_elements: int, cables: tuple[CableSpec, ...],
                 obstacles: bool = False) -> InverseSpec:
    actuation = actuation_choice(t.data)
    t.get("actuation")
    if actuation == "cables":
        if not cables:
            raise SceneError("inverse.actuation: \"cables\" needs [[cables]] entries")
        nodes, axes, frame = (), (), "body"
        lower = (0.0,) * len(cables)
        upper = tuple(c.max_tension for c in cables)
    else:
        nodes, axes, frame, lower, upper = _read_moment_actuation(t, n_elements)
    kwargs = t.given(InverseSettings)
    compare = t.get("compare_ism", actuation == "moments")
    t.finish()
    try:
        settings = InverseSettings(**kwargs)
    except ValueError as err:
        raise SceneError(str(err)) from None
    if actuation == "cables" and compare:
        raise SceneError("inverse.compare_ism: the paper's ISM (Eq. 67) solves for moments; "
                         "it cannot be compared with inverse.actuation = \"cables\"")
    if actuation == "cables" and settings.method == "ism":
        raise SceneError("inverse.method: \"ism\" (the paper's Eq. 67) solves for moments; "
                         "with inverse.actuation = \"cables\" use newton, reduced or nlp")
    if obstacles and settings.method not in WITH_CONTACT:
        raise SceneError(f"inverse.method: {settings.method!r} does not handle "
                         f"[[obstacles]]; use {' or '.join(WITH_CONTACT)}")
    return InverseSpec(actuation, tuple(nodes), axes, frame, lower, upper, settings, compare)


def actuation_choice(inverse: Any) -> str | None:
    """inverse.actuation (None without an [inverse] table), checked: the cables of a scene
    are read by what it says."""
    if not isinstance(inverse, dict):
        return None
    return Table(inverse, "inverse").get("actuation")


def _read_moment_actuation(t: Table, n_elements: int):
    """(nodes, axes, frame, lower, upper) of moment actuation."""
    nodes = t.get("actuated_nodes")
    if (not isinstance(nodes, list) or not nodes
            or not all(isinstance(k, int) and not isinstance(k, bool) for k in nodes)):
        raise SceneError("inverse.actuated_nodes: expected a list of node numbers")
    for node in nodes:
        if not 2 <= node <= n_elements + 1:
            raise SceneError(f"inverse.actuated_nodes: node {node} is not a free node "
                             f"(2..{n_elements + 1})")
    raw_axis = t.get("axis")
    if isinstance(raw_axis, list) and raw_axis and all(isinstance(a, list) for a in raw_axis):
        if len(raw_axis) != len(nodes):
            raise SceneError(f"inverse.axis: give one axis for all nodes or one per actuated "
                             f"node ({len(nodes)}), got {len(raw_axis)}")
        axes = tuple(check_direction(a, f"inverse.axis[{k}]") for k, a in enumerate(raw_axis))
    else:
        axes = (check_direction(raw_axis, "inverse.axis"),) * len(nodes)
    frame = t.get("frame")
    n = len(nodes)
    if "max_moment" in t.data:
        if "lower" in t.data or "upper" in t.data:
            raise SceneError("inverse.max_moment: give either max_moment or lower/upper")
        limit = _bounds(t.get("max_moment"), n, "inverse.max_moment")
        if any(not v > 0 for v in limit):
            raise SceneError("inverse.max_moment: must be > 0 N m")
        lower, upper = tuple(-v for v in limit), limit
    else:
        # A side not given has its documented default, no bound (-inf / inf).
        lower = _bounds(t.get("lower"), n, "inverse.lower") if "lower" in t.data \
            else (-math.inf,) * n
        upper = _bounds(t.get("upper"), n, "inverse.upper") if "upper" in t.data \
            else (math.inf,) * n
    try:
        ActuatorBounds(lower, upper)   # the bounds' own check, named by actuator
    except ValueError as err:
        raise SceneError(str(err)) from None
    return tuple(nodes), axes, frame, lower, upper


def read_solver(t: Table) -> tuple[ForwardSettings, bool]:
    kwargs = t.given(ForwardSettings)
    compile_functions = t.get("compile")
    t.finish()
    try:
        return ForwardSettings(**kwargs), compile_functions
    except ValueError as err:
        raise SceneError(str(err)) from None


