"""Every key a scene file may hold: type, unit, default, accepted values and meaning,
in one table that the reader reads its keys through (:class:`.table.Table` takes each
key's kind, default, range and choices from here) and the scene reference is generated
from (:mod:`.reference`).

The ``[solver]``, ``[inverse]`` and ``[elastic]`` settings are the fields of their
dataclasses (:mod:`.options`): their defaults, meanings, ranges and choices are read
from there, not restated.
"""
from __future__ import annotations

import math
import re
from functools import cache

from ..element.cross_section import AVERAGE_SECOND_MOMENTS
from ..element.elastic import ELASTIC_MODELS, ContinuumModel, StructuralModel
from ..element.material import DENSITY_RANGE, POISSONS_RATIO_RANGE, YOUNGS_MODULUS_RANGE
from ..contact.obstacles import OBSTACLE_KINDS
from ..core.options import POSITIVE, AT_LEAST_ONE, Range, accepted_text, option_choices, \
    option_fields, option_kinds
from ..statics.settings import ForwardSettings
from ..targets.shape import PARAMETERIZATIONS
from ..inverse import InverseSettings
from .calibration_keys import CALIBRATION_KEYS
from .key import REQUIRED, Described, Key
from .spec import ACTUATIONS, COORDINATE_NAMES, LOAD_FRAMES, LOAD_KINDS, LOAD_UNITS

OBSTACLE_KIND_NAMES = tuple(OBSTACLE_KINDS)
"""The kinds of an [[obstacles]] entry."""

CONTINUUM_MAX_POISSON = 0.49
"""The largest Poisson's ratio at which the continuum element is measured (`bench
forward`, the continuum table across Poisson's ratios: with the section's in-plane
strains on their 2-point rule it converges at second order at every nu up to 0.49, 8.5e-3
L from its director-rod limit at 16 elements and 8.6e-4 L at 32, rolling-up lambda = 1).
Before that rule it locked on coarse meshes above 0.4 (5.6e-2 L at 16 elements, 0.49)."""

MAX_CABLE_ANGLE = 720.0
"""[deg] A cable's angle in the section: any place is within one turn; two allow
routings written from -360 to 360."""


REQUIRED_BOUNDS = ("uniform", "scaled")
"""The required-actuation searches (study.required_bounds)."""

SCENE_KEYS: tuple[Key, ...] = (
    Key("name", "string", "", Described("the file name's stem"), "1-100 of A-Z a-z 0-9 . _ -, not starting with . _ -",
        "the run's name; results go to results/<name>/"),
    Key("description", "string", "", "", "any", "free text"),
    Key("material.youngs_modulus", "number or list", "Pa", REQUIRED, YOUNGS_MODULUS_RANGE,
        "Young's modulus E; a list is one per element, or a pattern repeated along the mesh "
        "(its length divides mesh.elements; load units use element 1's)"),
    Key("material.poissons_ratio", "number", "-", REQUIRED,
        f"{POISSONS_RATIO_RANGE}; <= {CONTINUUM_MAX_POISSON:g} for the continuum model", "Poisson's ratio nu"),
    Key("material.density", "number", "kg/m^3", 0.0, f"{DENSITY_RANGE}; > 0 with gravity", "density rho"),
    Key("geometry.length", "number", "m", REQUIRED, Range(1e-4, 1e2), "robot length L"),
    Key("geometry.outer_diameter", "number or list", "m", REQUIRED, Range(1e-6, 10.0),
        "outer diameter per element; a list is a pattern repeated along the mesh (its "
        "length divides mesh.elements)"),
    Key("geometry.inner_diameter", "number or list", "m", 0.0, Range(0.0, 10.0),
        "bore of a tube (below the outer diameter; 0 is solid), per element like "
        "outer_diameter"),
    Key("geometry.average_second_moment", "string", "", "mean_diameter",
        AVERAGE_SECOND_MOMENTS, "how EI_ave of the load units averages the sections"),
    Key("mesh.elements", "integer", "", REQUIRED, Range(1, 1000), "number of ANCF elements"),
    Key("mesh.nodes_at", "list of numbers", "m", [], "increasing inside (0, length); "
        "fewer than elements",
        "arc positions where a node must sit (segment ends, terminations): they cut the "
        "robot into stretches of equal elements, each element added where the elements are "
        "longest (without it: equal elements)"),
    Key("mesh.planar", "string or bool", "", "auto", "\"auto\", true, false",
        "fix the out-of-plane coordinates of a planar scene (auto: when loads allow)"),
    Key("base.position", "3 numbers", "m", [0.0, 0.0, 0.0], "|x_i| <= 1e6",
        "clamp position in the structure frame", read_as="point"),
    Key("base.rotation", "3 x 3 numbers", "-", [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "a rotation (orthonormal, det +1)", "A_o: its columns are the body axes in the structure frame (Eq. 2)"),
    Key("boundary.clamp", "list of integers", "", [1], "node numbers 1..elements+1",
        "clamped nodes: r, r_y, r_z and the direction of r_x held, its length free along the base axis"),
    Key("boundary.fix[].node", "integer", "", REQUIRED, "1..elements+1", "a node with fixed coordinates"),
    Key("boundary.fix[].coordinates", "list of strings", "", REQUIRED, ", ".join(COORDINATE_NAMES),
        "which 3-vectors of that node are held"),
    Key("elastic.model", "string", "", "structural", tuple(ELASTIC_MODELS),
        "Kirchhoff rod from ANCF coordinates, or the paper's Green-Lagrange continuum"),
    Key("discs.at", "string or list of numbers", "m", "nodes",
        "\"nodes\", or arc positions [m] increasing in (0, L], each once",
        "where rigid spacer discs sit on the backbone: at every node but the clamp's, or "
        "at these arc positions"),
    Key("discs.radius", "number or list", "m", REQUIRED, Range(1e-6, 10.0),
        "radius of every disc, or one per disc (any size against the backbone's); cables "
        "with guides = \"discs\" pass through holes inside it"),
    Key("discs.mass", "number or list", "kg", 0.0, Range(0.0, 1e3),
        "mass of every disc, or one per disc; its weight enters gravity at the centre line"),
    Key("loads[].kind", "string", "", REQUIRED, LOAD_KINDS, "what the load is"),
    Key("loads[].direction", "3 numbers", "-", REQUIRED, "finite, not zero (any length: it is normalized)",
        "direction of the force, moment axis or gravity"),
    Key("loads[].magnitude", "number", "unit", REQUIRED, "finite; the load vector within 1e12",
        "size, in `unit`"),
    Key("loads[].unit", "string", "", "1", LOAD_UNITS,
        "unit of magnitude: 1 is N, N m or m/s^2; EI of element 1"),
    Key("loads[].frame", "string", "", "body", LOAD_FRAMES,
        "frame of direction: the base's body frame, the structure frame, or the deformed "
        "section's (t, n2, n3): a force or moment that follows the section (not gravity)"),
    Key("loads[].node", "integer or \"tip\"", "", Described("(element and xi instead)"), "1..elements+1",
        "node the load acts at (force, moment)"),
    Key("loads[].element", "integer", "", Described(REQUIRED + " without node"), "1..elements",
        "element the load acts on (force, moment)"),
    Key("loads[].xi", "number", "-", 0.0, Range(0.0, 1.0), "position along that element"),
    Key("loads[].y", "number", "m", 0.0, "any", "force: material point in the section, body y"),
    Key("loads[].z", "number", "m", 0.0, "any", "force: material point in the section, body z"),
    Key("loads[].scaled", "bool", "", Described("true (false for gravity)"), "true, false",
        "multiplied by the cases' parameter"),
    Key("loads[].name", "string", "", Described("\"<kind> <k>\""), "any", "label in results"),
    Key("cables[].name", "string", "", Described("\"cable <k>\""), "unique among the cables",
        "label in results"),
    Key("cables[].offset", "number", "m", REQUIRED,
        "inside every section it runs through (below the outer radius, above a bore)",
        "distance of the cable from the centre line at the base"),
    Key("cables[].offset_end", "number", "m", Described("offset"), "as offset",
        "distance at the termination (linear in between: a converging cable)"),
    Key("cables[].angle", "number", "deg", 0.0, Range(-MAX_CABLE_ANGLE, MAX_CABLE_ANGLE),
        "where the cable sits in the section at the base, from body y towards body z"),
    Key("cables[].twist", "number", "deg/m", 0.0,
        "|twist| <= 360 elements / length (one turn per element)",
        "d angle / d s: helical routing when not 0"),
    Key("cables[].termination", "integer, number or \"tip\"", "m", "tip",
        "a node 2..elements+1, or an arc position [m] (a float) at a node (mesh.nodes_at "
        "puts one there)",
        "where the cable ends (is fixed): a node number (on another mesh.elements the same "
        "number is another arc), or the arc position in metres, which stays put"),
    Key("cables[].guides", "string or list of numbers", "", "nodes",
        "\"nodes\", \"channel\", \"discs\", or arc positions [m] increasing in (0, "
        "termination]",
        "holes at every node up to the termination, a continuous channel, the [discs] below "
        "the termination (which must be a disc; the offset is then checked to lie outside "
        "the backbone and inside each disc), or holes at these arc positions (the termination is "
        "always the last guide)"),
    Key("cables[].in_bore", "bool", "", False, "true, false",
        "the cable runs in a tube's bore (lumen): its offset is checked below the inner "
        "radius instead of inside the wall"),
    Key("cables[].tension", "number", "N",
        Described(REQUIRED + " in a forward scene without displacement"),
        "[0, max_tension]", "the cable's tension in forward load cases"),
    Key("cables[].displacement", "number", "m",
        Described("none (commanded by tension)"), "finite, below the cable's length",
        "forward scenes: command the cable by length instead of tension: what its motor "
        "reels in from the straight robot's cable length (negative pays out); the cable is "
        "taut at that length or slack at zero tension"),
    Key("cables[].stiffness", "number or inf", "N", Described("inf (inextensible)"), "> 0",
        "EA of the tendon: a commanded cable stretches by T l / EA"),
    Key("cables[].friction", "number", "-", 0.0, Range(0.0, 2.0),
        "Coulomb coefficient mu between the cable and its guides: the capstan law "
        "T_proximal = T_distal exp(+-mu theta) where it slides, the friction cone where it "
        "sticks, with the history of the cases walked in order (docs/friction.md)"),
    Key("cables[].max_tension", "number", "N",
        Described(REQUIRED + " when the cables actuate, else inf"), "(0, 1e12]",
        "tension limit: the inverse keeps 0 <= T <= max_tension (pull-only)"),
    Key("cables[].scaled", "bool", "", True, "true, false",
        "multiply the tension, or the displacement of a cable commanded by length, by the "
        "case parameter"),
    Key("markers[].name", "string", "", Described("\"marker <k>\""), "unique among the markers",
        "label in results (each case's `markers`)"),
    Key("markers[].at", "number or \"tip\"", "m", "tip", "[0, length]",
        "reference arc position of the section the marker is fixed to (anywhere: between "
        "nodes the element's interpolation)"),
    Key("markers[].offset", "3 numbers", "m", [0.0, 0.0, 0.0], "finite",
        "the marker's offset from the centre line in that section's frame (t, n2, n3): "
        "along the tangent, body y and body z of the section (a tip cap's marker 8 mm "
        "beyond the tip: [0.008, 0, 0])", read_as="vector"),
    Key("obstacles[].kind", "string", "", REQUIRED, OBSTACLE_KIND_NAMES,
        "a rigid obstacle the robot's surface may touch but not enter (frictionless): the "
        "solid side of a plane, a ball, a capsule (a cylinder with round ends: a post or a "
        "pipe) or a box; placed in the structure frame"),
    Key("obstacles[].name", "string", "", Described("\"<kind> <k>\""), "any",
        "label in results and figures"),
    Key("obstacles[].point", "3 numbers", "m", Described(REQUIRED + " for a half-space"),
        "finite", "a point of the plane", read_as="point"),
    Key("obstacles[].normal", "3 numbers", "-", Described(REQUIRED + " for a half-space"),
        "not zero (any length: it is normalized)",
        "the plane's normal, pointing out of the solid (towards the robot's side)"),
    Key("obstacles[].centre", "3 numbers", "m", Described(REQUIRED + " for a sphere or a box"),
        "finite", "the centre", read_as="point"),
    Key("obstacles[].radius", "number", "m",
        Described(REQUIRED + " for a sphere or a capsule"), POSITIVE,
        "the ball's or the capsule's radius"),
    Key("obstacles[].start", "3 numbers", "m", Described(REQUIRED + " for a capsule"),
        "finite", "one end of the capsule's axis", read_as="point"),
    Key("obstacles[].end", "3 numbers", "m", Described(REQUIRED + " for a capsule"),
        "finite", "the other end of the capsule's axis", read_as="point"),
    Key("obstacles[].size", "3 numbers", "m", Described(REQUIRED + " for a box"),
        "each > 0", "the box's edge lengths along its axes", read_as="vector"),
    Key("obstacles[].rotation", "3 x 3 numbers", "-", [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "a rotation (orthonormal, det +1)", "a box: its columns are the box's axes in the "
        "structure frame"),
    Key("cases.parameter", "string", "", "scale", "any", "name of the load parameter (e.g. lambda)"),
    Key("cases.values", "list of numbers", "-", [1.0], "finite",
        "one load case per value: every scaled load, tension and length command times it"),
    Key("targets[].tip", "3 numbers", "m", REQUIRED,
        "anywhere in 3D (with a tip_direction or intermediate_points: where the curve rule "
        "makes a curve of length L)",
        "tip target; a bare tip the rule has no curve for (on the axis short of L, beyond L) "
        "is the tip alone, decided by the inverse", read_as="point"),
    Key("targets[].tip_direction", "3 numbers", "-", Described("the circular arc's"), "not zero",
        "tangent at the tip of the target curve"),
    Key("targets[].intermediate_points", "list of 3 numbers", "m", [], "|x_i| <= 1e6",
        "extra B-spline control points between the handles"),
    Key("targets[].parameterization", "string", "", "arc_length", PARAMETERIZATIONS,
        "nodes equally spaced in arc length or in the B-spline parameter"),
    Key("targets[].name", "string", "", Described("\"target <k>\""), "any", "label in results"),
    Key("inverse.actuation", "string", "", "moments", ACTUATIONS,
        "what the inverse solves for: moments at nodes, or every cable's tension"),
    Key("inverse.actuated_nodes", "list of integers", "", Described(REQUIRED + " for moments"),
        "2..elements+1, each once", "nodes that carry an actuated moment"),
    Key("inverse.axis", "3 numbers, or one per node", "-", [0.0, 1.0, 0.0], "not zero",
        "moment axis of every actuated node, or a list of axes in actuated_nodes' order"),
    Key("inverse.frame", "string", "", "body", LOAD_FRAMES[:2], "frame of axis"),
    Key("inverse.max_moment", "number or list", "N m", Described("(lower/upper instead)"), "> 0",
        "|M| <= max_moment per node"),
    Key("inverse.lower", "number or list", "N m", -math.inf, "<= upper", "lower bound per node"),
    Key("inverse.upper", "number or list", "N m", math.inf, ">= lower", "upper bound per node"),
    Key("inverse.compare_ism", "bool", "", Described("true for moments, false for cables"),
        "true, false", "also run the paper's ISM"),
    Key("solver.compile", "bool", "", False, "true, false",
        "compile the element functions to C (cached; falls back to the VM with a warning)"),
)
"""The keys the reader reads itself; the [elastic], [solver] and [inverse] settings
follow from their dataclasses (:func:`option_keys`)."""

DOCUMENTED_KINDS = {"number": "number", "int": "integer", "bool": "bool", "str": "string"}
"""How the reference names the reader's kinds."""


def option_keys(table: str, *settings: type) -> tuple[Key, ...]:
    """The keys of ``table`` that are fields of these settings dataclasses: default,
    meaning, range and choices from the fields. A field of several (elastic.axial_points)
    is one key; where their defaults or ranges differ they are given per model."""
    by_name: dict[str, list] = {}
    for cls in settings:
        for f in option_fields(cls):
            by_name.setdefault(f.name, []).append((cls, f))
    keys = []
    for name, owners in by_name.items():
        cls, f = owners[0]
        if len({g.default for _, g in owners}) == 1:
            default = Described("none") if f.default is None else f.default
        else:
            default = Described(", ".join(f"{g.default} ({c.name})" for c, g in owners))
        accepted = option_choices(cls).get(name) or accepted_text(cls, name)
        if len({accepted_text(c, name) for c, _ in owners}) > 1:
            accepted = "; ".join(f"{accepted_text(c, name)} ({c.name})" for c, _ in owners)
        keys.append(Key(f"{table}.{name}", DOCUMENTED_KINDS[option_kinds(cls)[name]],
                        f.metadata["unit"], default, accepted, f.metadata["doc"]))
    return tuple(keys)


SWEPT = "a non-empty list; designs are all combinations of the swept lists"
GRID = "[min, max, points >= 1]"


def _swept(name: str, kind: str, unit: str, meaning: str) -> Key:
    """A swept [study] key: a list of values, no default."""
    return Key(f"study.{name}", kind, unit, "", SWEPT, meaning)


def _grid(axis: str, unit: str, meaning: str, accepted: str = GRID) -> Key:
    """A [study.workspace] grid axis: [min, max, points], no default."""
    return Key(f"study.workspace.{axis}", "list", unit, "", accepted, meaning)


STUDY_KEYS: tuple[Key, ...] = (
    _swept("max_moment", "list of numbers", "N m", "sweep inverse.max_moment (moment actuation)"),
    _swept("actuated_nodes", "list of integer lists", "", "sweep inverse.actuated_nodes"),
    _swept("youngs_modulus", "list of numbers", "Pa", "sweep material.youngs_modulus"),
    _swept("outer_diameter", "list of numbers or lists", "m", "sweep geometry.outer_diameter"),
    _swept("elements", "list of integers", "", "sweep mesh.elements"),
    _swept("max_tension", "list of numbers", "N",
           "sweep every cable's max_tension (cable actuation)"),
    _swept("cable_offset", "list of numbers", "m", "sweep every cable's offset"),
    _swept("cable_count", "list of integers", "",
           "cables per segment (cables sharing a termination), equally spaced from the "
           "segment's first cable"),
    _swept("obstacle_shift", "list of 3-number lists", "m",
           "move every [[obstacles]] entry by this vector (structure frame): an obstacle's "
           "position swept"),
    Key("study.required_actuation", "bool", "", False, "true, false",
        "find the smallest uniform actuator bound that reaches all [[targets]] "
        "(bisection)"),
    Key("study.bisection_steps", "integer", "", 8, AT_LEAST_ONE,
        "bisection steps of required_actuation"),
    Key("study.required_bounds", "string", "", "uniform", REQUIRED_BOUNDS,
        "what required_actuation searches: one bound for every actuator (uniform), or one "
        "factor on the scene's own per-actuator bounds (scaled: each cable's max_tension "
        "or each node's max_moment, their ratios kept: per-segment or per-motor limits)"),
    _grid("radius", "m", "polar or cap grid: distance from the base", GRID + "; (0, L]"),
    _grid("angle", "deg", "polar grid (with radius): angle from the robot axis towards body -z"),
    _grid("polar", "deg", "cap grid in 3D (with radius, azimuth): angle from the robot axis"),
    _grid("azimuth", "deg", "cap grid: azimuth from body y towards body z"),
    _grid("X", "m", "Cartesian grid: two of X, Y, Z, the structure axes of the plane of motion"),
    _grid("Y", "m", "Cartesian grid (see X)"),
    _grid("Z", "m", "Cartesian grid (see X)"),
)
"""The [study] table of a design study scene (docs/studies.md): swept keys, the
required-actuation search, and one workspace grid (radius + angle, radius + polar +
azimuth, or two of X, Y, Z)."""


@cache
def scene_keys() -> tuple[Key, ...]:
    """Every key the scene reader reads."""
    return (SCENE_KEYS + option_keys("elastic", StructuralModel, ContinuumModel)
            + option_keys("solver", ForwardSettings) + option_keys("inverse", InverseSettings))


def all_keys() -> tuple[Key, ...]:
    """Every key of a scene, then of a study's [study] table and of a calibration's
    [calibration] table."""
    return scene_keys() + STUDY_KEYS + CALIBRATION_KEYS


@cache
def _by_name() -> dict[str, Key]:
    return {key.name: key for key in all_keys()}


def siblings(path: str) -> list[str]:
    """The documented keys of the table at ``path`` (``cables[2]`` is ``cables[]``): their
    last names, for "did you mean"."""
    prefix = re.sub(r"\[\d+\]", "[]", path) + "." if path else ""
    return [name[len(prefix):] for name in _by_name()
            if name.startswith(prefix) and "." not in name[len(prefix):]]


def key_named(path: str) -> Key:
    """The key at a reader's path (``cables[2].offset`` is ``cables[].offset``); a
    KeyError for a key the table does not hold: the reader may read only documented keys."""
    name = re.sub(r"\[\d+\]", "[]", path)
    try:
        return _by_name()[name]
    except KeyError:
        raise KeyError(f"{name}: read by the scene reader but not in scene/keys.py") from None
