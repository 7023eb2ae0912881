"""Every key a scene file may hold: type, unit, default, accepted values and meaning.

The scene reference (``docs/scene-reference.md``) is generated from this table
(``python -m ancf_opt.scene.keys > docs/scene-reference.md``), and the tests check the
table against the reader itself (every key it reads, with the default it uses, is here,
and nothing else), so the reference cannot drift from the code. Defaults of the
``[solver]`` and ``[inverse]`` settings come from their dataclasses.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields
from typing import Any

from ..settings import ForwardSettings
from .read import CONTINUUM_MAX_POISSON
from .table import setting_kinds
from ..inverse import InverseSettings

REQUIRED = "required"


class Described(str):
    """A default that depends on other keys, given in words."""


@dataclass(frozen=True)
class Key:
    """One scene key: ``name`` as written (``loads[].kind`` for arrays of tables), its
    TOML type, unit, default (REQUIRED if it must be given), accepted values, meaning."""

    name: str
    kind: str
    unit: str
    default: Any
    accepted: str
    meaning: str


SCENE_KEYS: tuple[Key, ...] = (
    Key("name", "string", "", Described("the file name's stem"), "1-100 of A-Z a-z 0-9 . _ -, not starting with . _ -",
        "the run's name; results go to results/<name>/"),
    Key("description", "string", "", "", "any", "free text"),
    Key("material.youngs_modulus", "number", "Pa", REQUIRED, "[1, 1e13]", "Young's modulus E"),
    Key("material.poissons_ratio", "number", "-", REQUIRED,
        f"(-1, 0.5); <= {CONTINUUM_MAX_POISSON:g} for the continuum model", "Poisson's ratio nu"),
    Key("material.density", "number", "kg/m^3", 0.0, "[0, 1e5]; > 0 with gravity", "density rho"),
    Key("geometry.length", "number", "m", REQUIRED, "[1e-4, 100]", "robot length L"),
    Key("geometry.outer_diameter", "number or list", "m", REQUIRED,
        "[1e-6, 10]; a list is a pattern repeated along the mesh (its length divides mesh.elements)",
        "outer diameter per element"),
    Key("geometry.inner_diameter", "number or list", "m", 0.0, "[0, outer diameter); 0 is solid",
        "bore of a tube, per element like outer_diameter"),
    Key("geometry.average_second_moment", "string", "", "mean_diameter",
        "mean_diameter, arithmetic, harmonic", "how EI_ave of the load units averages the sections"),
    Key("mesh.elements", "integer", "", REQUIRED, "[1, 1000]", "number of ANCF elements"),
    Key("mesh.planar", "string or bool", "", "auto", "\"auto\", true, false",
        "fix the out-of-plane coordinates of a planar scene (auto: when loads allow)"),
    Key("base.position", "3 numbers", "m", [0.0, 0.0, 0.0], "|x_i| <= 1e6",
        "clamp position in the structure frame"),
    Key("base.rotation", "3 x 3 numbers", "-", [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        "a rotation (orthonormal, det +1)", "A_o: its columns are the body axes in the structure frame (Eq. 2)"),
    Key("boundary.clamp", "list of integers", "", [1], "node numbers 1..elements+1",
        "clamped nodes: r, r_y, r_z and the direction of r_x held, its length free along the base axis"),
    Key("boundary.fix[].node", "integer", "", REQUIRED, "1..elements+1", "a node with fixed coordinates"),
    Key("boundary.fix[].coordinates", "list of strings", "", REQUIRED, "r, r_x, r_y, r_z",
        "which 3-vectors of that node are held"),
    Key("elastic.model", "string", "", "structural", "structural, continuum",
        "Kirchhoff rod from ANCF coordinates, or the paper's Green-Lagrange continuum"),
    Key("elastic.axial_points", "integer", "", Described("3 (structural), 5 (continuum)"), ">= 3 (structural), >= 1 (continuum)",
        "Gauss points along an element"),
    Key("elastic.penalty_factor", "number", "-", 1e3, "> 0", "structural: director penalty in EI/l^2"),
    Key("elastic.locking_remedy", "string", "", "fibre_stretch",
        "none, split_axial, centreline_poisson, poisson_free, fibre_stretch",
        "continuum: Poisson-locking remedy (and axial strain measure)"),
    Key("elastic.moment_frame", "string", "", "section", "section, gradients",
        "continuum: a moment turns the directors' frame, or J_e = [r_x, r_y, r_z] (Eq. 28)"),
    Key("elastic.radial_points", "integer", "", 3, ">= 1", "continuum: Gauss points across the radius"),
    Key("elastic.angular_points", "integer", "", 5, ">= 1", "continuum: points around the section"),
    Key("elastic.in_plane_points", "integer", "", Described("2 (split_axial, fibre_stretch)"),
        ">= 1; only with split_axial or fibre_stretch",
        "continuum: Gauss points along an element for the section's in-plane strains"),
    Key("loads[].kind", "string", "", REQUIRED, "force, moment, gravity", "what the load is"),
    Key("loads[].direction", "3 numbers", "-", REQUIRED, "finite, not zero (any length: it is normalized)",
        "direction of the force, moment axis or gravity"),
    Key("loads[].magnitude", "number", "unit", REQUIRED, "finite; the load vector within 1e12",
        "size, in `unit`"),
    Key("loads[].unit", "string", "", "1", "1, EI/L, pi*EI/L, EI/L^2, EI_ave/L, pi*EI_ave/L",
        "unit of magnitude: 1 is N, N m or m/s^2; EI of element 1"),
    Key("loads[].frame", "string", "", "body", "body, structure, section (force only)",
        "frame of direction: the base's body frame, the structure frame, or the deformed "
        "section's (t, n2, n3): a force that follows the section"),
    Key("loads[].node", "integer or \"tip\"", "", Described("(element and xi instead)"), "1..elements+1",
        "node the load acts at (force, moment)"),
    Key("loads[].element", "integer", "", Described(REQUIRED + " without node"), "1..elements",
        "element the load acts on (force, moment)"),
    Key("loads[].xi", "number", "-", 0.0, "[0, 1]", "position along that element"),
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
    Key("cables[].angle", "number", "deg", 0.0, "|angle| <= 720",
        "where the cable sits in the section at the base, from body y towards body z"),
    Key("cables[].twist", "number", "deg/m", 0.0,
        "|twist| <= 360 elements / length (one turn per element)",
        "d angle / d s: helical routing when not 0"),
    Key("cables[].termination", "integer or \"tip\"", "", "tip", "2..elements+1",
        "node where the cable ends (is fixed)"),
    Key("cables[].guides", "string or list of numbers", "", "nodes",
        "\"nodes\", \"channel\", or arc positions [m] increasing in (0, termination]",
        "spacer discs at every node up to the termination, a continuous channel, or discs "
        "at these arc positions (the termination is always the last guide)"),
    Key("cables[].tension", "number", "N", Described(REQUIRED + " unless the cables actuate"),
        "[0, max_tension]", "the cable's tension in forward load cases"),
    Key("cables[].max_tension", "number", "N",
        Described(REQUIRED + " when the cables actuate, else inf"), "(0, 1e12]",
        "tension limit: the inverse keeps 0 <= T <= max_tension (pull-only)"),
    Key("cables[].scaled", "bool", "", True, "true, false",
        "multiply the tension by the case parameter"),
    Key("cases.parameter", "string", "", "scale", "any", "name of the load parameter (e.g. lambda)"),
    Key("cases.values", "list of numbers", "-", [1.0], "finite", "one load case per value"),
    Key("targets[].tip", "3 numbers", "m", REQUIRED, "within L of the base (anywhere in 3D)",
        "tip target"),
    Key("targets[].tip_direction", "3 numbers", "-", Described("the circular arc's"), "not zero",
        "tangent at the tip of the target curve"),
    Key("targets[].intermediate_points", "list of 3 numbers", "m", [], "|x_i| <= 1e6",
        "extra B-spline control points between the handles"),
    Key("targets[].parameterization", "string", "", "arc_length", "arc_length, uniform",
        "nodes equally spaced in arc length or in the B-spline parameter"),
    Key("targets[].name", "string", "", Described("\"target <k>\""), "any", "label in results"),
    Key("inverse.actuation", "string", "", "moments", "moments, cables",
        "what the inverse solves for: moments at nodes, or every cable's tension"),
    Key("inverse.actuated_nodes", "list of integers", "", Described(REQUIRED + " for moments"),
        "2..elements+1, each once", "nodes that carry an actuated moment"),
    Key("inverse.axis", "3 numbers, or one per node", "-", [0.0, 1.0, 0.0], "not zero",
        "moment axis of every actuated node, or a list of axes in actuated_nodes' order"),
    Key("inverse.frame", "string", "", "body", "body, structure", "frame of axis"),
    Key("inverse.max_moment", "number or list", "N m", Described("(lower/upper instead)"), "> 0",
        "|M| <= max_moment per node"),
    Key("inverse.lower", "number or list", "N m", -math.inf, "<= upper", "lower bound per node"),
    Key("inverse.upper", "number or list", "N m", math.inf, ">= lower", "upper bound per node"),
    Key("inverse.compare_ism", "bool", "", Described("true for moments, false for cables"),
        "true, false", "also run the paper's ISM"),
    Key("solver.compile", "bool", "", False, "true, false",
        "compile the element functions to C (cached; falls back to the VM with a warning)"),
)

SETTING_MEANINGS = {
    "solver.element": "Newton on: planar (the 4-coordinate planar element of a planar "
                      "structural scene without cables), spatial (the 3D element), auto",
    "solver.method": "inner Newton iteration: mip, displacement, rootfinder",
    "solver.predictor": "Newton start of a load step: tangent (dp/ds by the tangent) or extrapolation",
    "solver.predictor_order": "load steps extrapolation uses (0 none, 1 secant)",
    "solver.step_tolerance": "|dp| (positions / L) that ends a Newton solve (Eq. 41)",
    "solver.residual_tolerance": "|Q| relative to the load scale that ends it",
    "solver.path_tolerance": "both tolerances for intermediate load steps",
    "solver.initial_load_step": "first load-factor increment",
    "solver.min_load_step": "smallest increment before giving up",
    "solver.max_step_iterations": "Newton iterations before a step counts as failed",
    "solver.grow_below": "a step converged in at most this many doubles the next",
    "solver.max_iterations": "Newton iterations over the whole solve",
    "solver.time_limit_s": "wall time of one solve [s]",
    "inverse.method": "reduced, nlp or ism",
    "inverse.reduced_solver": "trust-region or ipopt (reduced method)",
    "inverse.formulation": "equality or penalty (nlp)",
    "inverse.tip_weight": "weight of |r_tip - r*|^2 / L^2",
    "inverse.shape_weight": "weight of the mean squared node distance to the target shape / L^2",
    "inverse.effort_weight": "weight of mean (M / M_scale)^2",
    "inverse.residual_weight": "weight of the equilibrium residual (penalty formulation)",
    "inverse.tip_tolerance": "forward-verified tip error / L that counts as reached",
    "inverse.continuation_step": "tip step / L of the NLP's cold continuation",
    "inverse.refine_tip_above": "tip error / L above which a solution is refined",
    "inverse.refine_factor": "factor on the shape and effort weights when refining",
    "inverse.max_iterations": "IPOPT iterations or trust-region evaluations per solve",
    "inverse.tolerance": "IPOPT tol and the trust region's relative tolerances",
    "inverse.warm_start": "start each target from the previous solution",
    "inverse.retry_cold": "retry a missed warm start from the zero-moment equilibrium",
    "inverse.warm_mu_init": "IPOPT barrier parameter for warm starts",
    "inverse.hessian": "exact or limited-memory (nlp)",
}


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
    Key("study.required_actuation", "bool", "", False, "true or false",
        "find the smallest uniform actuator bound that reaches all [[targets]] "
        "(bisection)"),
    Key("study.bisection_steps", "integer", "", 8, ">= 1",
        "bisection steps of required_actuation"),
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


DOCUMENTED_KINDS = {"number": "number", "int": "integer", "bool": "bool", "str": "string"}
"""How the reference names the reader's kinds."""


def setting_keys() -> tuple[Key, ...]:
    """The [solver] and [inverse] settings, defaults from ForwardSettings and
    InverseSettings."""
    keys = []
    for table, settings in (("solver", ForwardSettings), ("inverse", InverseSettings)):
        kinds = setting_kinds(settings)
        for f in fields(settings):
            name = f"{table}.{f.name}"
            default = f.default if f.default is not MISSING else REQUIRED
            keys.append(Key(name, DOCUMENTED_KINDS[kinds[f.name]], "", default, "see meaning",
                            SETTING_MEANINGS[name]))
    return tuple(keys)


def scene_keys() -> tuple[Key, ...]:
    """Every key the scene reader reads."""
    return SCENE_KEYS + setting_keys()


def all_keys() -> tuple[Key, ...]:
    """Every key of a scene, then of a study's [study] table."""
    return scene_keys() + STUDY_KEYS


def reference_markdown() -> str:
    """The scene reference page, one table per scene table."""
    def shown(value: Any) -> str:
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, float) and math.isinf(value):
            return "none (-inf)" if value < 0 else "none (inf)"
        return "" if value == "" else f"`{value}`" if not isinstance(value, str) else value

    lines = ["# Scene reference", "",
             "Generated from `ancf_opt/scene/keys.py` by "
             "`python -m ancf_opt.scene.keys > docs/scene-reference.md`; the tests check that "
             "this page, that table and the scene reader agree. A scene is a TOML file; "
             "`ancf-opt check SCENE` checks it without solving. Unknown keys are errors. "
             "Units are SI. A design study is a scene with a `[study]` table (last below; "
             "[design studies](studies.md)).", ""]
    groups: dict[str, list[Key]] = {}
    for key in all_keys():
        table = key.name.split(".")[0] if "." in key.name else "(top level)"
        groups.setdefault(table, []).append(key)
    for table, keys in groups.items():
        heading = table if table == "(top level)" else (
            f"[[{table[:-2]}]]" if table.endswith("[]") else f"[{table}]")
        lines += [f"## {heading}", "", "| key | type | unit | default | accepted | meaning |",
                  "|---|---|---|---|---|---|"]
        for key in keys:
            name = key.name.split(".", 1)[1] if "." in key.name else key.name
            lines.append(f"| `{name}` | {key.kind} | {key.unit} | {shown(key.default)} | "
                         f"{key.accepted} | {key.meaning} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(reference_markdown(), end="")
