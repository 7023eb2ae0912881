"""The [calibration] table's keys (docs/calibration.md): what a calibration scene
adds to a forward scene (:mod:`ancf_opt.calibration.read` reads them)."""
from __future__ import annotations

from ..core.options import Range
from .key import REQUIRED, Described, Key

CALIBRATION_QUANTITIES = ("youngs_modulus", "motor_zero", "tendon_stiffness", "tendon_angle",
                          "tendon_offset", "pretension", "disc_mass", "gravity",
                          "tracker_translation", "tracker_rotation", "marker_offset",
                          "tendon_friction")
"""What a [[calibration.parameters]] entry fits (:mod:`ancf_opt.calibration.parameters`)."""

CALIBRATION_KEYS: tuple[Key, ...] = (
    Key("calibration.train", "string", "", REQUIRED, "a CSV file, relative to the scene file",
        "the rows the fit sees: motor commands and measured marker positions"),
    Key("calibration.validation", "string", "", "", "a CSV file, relative to the scene file",
        "rows kept apart from the fit and only predicted (the same columns)"),
    Key("calibration.commands", "string", "", "displacement", ("displacement", "tension"),
        "what the command columns give: what each motor reeled in (the cables commanded by "
        "length; each cable's displacement key is then its motor's zero, added to every "
        "command) or each cable's tension"),
    Key("calibration.command_columns", "string", "", "{cable}", "contains {cable}",
        "the name of a cable's command column, {cable} standing for the cable's name"),
    Key("calibration.command_unit", "string", "", "m", ("m", "mm", "N"),
        "the unit of the command columns"),
    Key("calibration.position_unit", "string", "", "m", ("m", "mm"),
        "the unit of the measured positions"),
    Key("calibration.pattern_column", "string", "", "", "a column of the CSV files",
        "the motion pattern of each row (residuals are reported per pattern; a pattern's "
        "rows are consecutive)"),
    Key("calibration.ignore_columns", "list of strings", "", [], "columns of the CSV files",
        "columns nothing reads (a timestamp); every other column must be named"),
    Key("calibration.sigma", "number", "m", REQUIRED, Range(1e-9, 1.0),
        "the measurement's standard deviation per position component (the weight of "
        "every residual)"),
    Key("calibration.loss", "string", "", "linear", ("linear", "soft_l1", "huber", "cauchy"),
        "least squares (linear), or a robust loss of scipy's that weighs residuals beyond "
        "sigma less (rows with outliers)"),
    Key("calibration.max_evaluations", "integer", "", 40, Range(1, 10_000),
        "residual evaluations the fit may take (each a forward solve of every training "
        "row)"),
    Key("calibration.tolerance", "number", "", 1e-8, Range(1e-15, 1e-2),
        "scipy's ftol, xtol and gtol: the relative change of the cost, of the scaled "
        "parameters and the scaled gradient that ends the fit"),
    Key("calibration.train_stride", "integer", "", 1, Range(1, 10_000),
        "fit every k-th training row only (faster; the others are still predicted and "
        "reported)"),
    Key("calibration.markers[].marker", "string", "", REQUIRED, "a [[markers]] name",
        "the scene marker these columns measure"),
    Key("calibration.markers[].columns", "list of strings", "", REQUIRED,
        "three columns of the CSV files", "the marker's measured x, y, z (tracker frame)"),
    Key("calibration.markers[].sigma", "number", "m", Described("calibration.sigma"),
        "> 0", "this marker's standard deviation per component"),
    Key("calibration.parameters[].kind", "string", "", REQUIRED, CALIBRATION_QUANTITIES,
        "what to fit: Young's modulus over a stretch, each listed motor's zero (length "
        "commands) or pretension (tension commands), tendon's EA, angle in the section or "
        "offset from the centre line, each listed disc's mass, the gravity vector (per "
        "structure axis; the scene needs a gravity load), the tracker frame's "
        "origin or rotation (angles about x, y, z: R = Rz Ry Rx, "
        "a robot point x measured at R x + t), a marker's offset in its section frame, "
        "each listed tendon's friction coefficient mu (rows walked in order per pattern, "
        "with the stick/slip history)"),
    Key("calibration.parameters[].between", "list of numbers", "m", Described("the whole robot"),
        "[start, end] within [0, length], at nodes", "youngs_modulus: the stretch of "
        "elements it sets"),
    Key("calibration.parameters[].cables", "list of strings", "", Described(REQUIRED + " for "
        "the tendon kinds"), "cable names",
        "motor_zero, pretension, tendon_stiffness, tendon_angle, tendon_offset, "
        "tendon_friction: one parameter per cable (or one for all: shared)"),
    Key("calibration.parameters[].discs", "list of integers", "", Described("every disc"),
        "disc numbers 1..n_discs, each once", "disc_mass: one parameter per listed disc (or "
        "one for all: shared)"),
    Key("calibration.parameters[].shared", "bool", "", False, "true, false",
        "one value for all the listed cables, discs or axes instead of one each"),
    Key("calibration.parameters[].axes", "list of strings", "", ["x", "y", "z"],
        "x, y, z, each once", "gravity, tracker_translation, tracker_rotation, marker_offset: "
        "one parameter per axis (marker offsets: t, n2, n3 as x, y, z)"),
    Key("calibration.parameters[].marker", "string", "", Described(REQUIRED + " for "
        "marker_offset"), "a [[markers]] name", "marker_offset: whose offset"),
    Key("calibration.parameters[].bounds", "list of numbers", "the kind's", REQUIRED,
        "[lower, upper], finite, lower < upper, the start inside",
        "the range each of its parameters is kept in"),
    Key("calibration.parameters[].prior", "list of numbers", "the kind's", Described("none"),
        "[mean, sigma], sigma > 0", "a Gaussian prior: adds the residual (value - mean) / "
        "sigma"),
    Key("calibration.parameters[].start", "number", "the kind's", Described("the scene's value"),
        "inside the bounds", "where the fit starts"),
)
"""The [calibration] table of a calibration scene (docs/calibration.md)."""
