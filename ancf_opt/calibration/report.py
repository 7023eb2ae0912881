"""What a calibration writes: the fitted parameters with their standard errors, the
residuals per row and per motion pattern before and after, the calibrated scene as a
TOML file, and figures of predicted against measured marker paths."""
from __future__ import annotations

import copy
import csv
import math
from pathlib import Path

import numpy as np

from .. import __version__
from .fit import Fit
from .measurements import Measurements
from .parameters import ModelValues
from .predict import Prediction, tracker_rotation
from .read import Calibration

CALIBRATION_VERSION = 1
"""The version of calibration.json's layout (docs/calibration.md)."""

FILES = ("calibration.json", "rows.csv", "patterns.csv", "calibrated.toml", "paths.png",
         "patterns.png")
"""The files of a calibration's result set."""


def errors_mm(prediction: Prediction, rows: Measurements) -> np.ndarray:
    """(n_rows, n_markers) [mm] distance between predicted and measured markers."""
    return 1e3 * np.linalg.norm(prediction.positions - rows.positions, axis=2)


def summary(errors: np.ndarray) -> dict:
    """RMSE, median and largest error [mm] over the finite entries, and their count."""
    e = errors[np.isfinite(errors)]
    if not e.size:
        return {"rows": 0, "rmse_mm": None, "median_mm": None, "max_mm": None}
    return {"rows": int(e.size), "rmse_mm": float(np.sqrt(np.mean(e**2))),
            "median_mm": float(np.median(e)), "max_mm": float(np.max(e))}


def per_pattern(errors: np.ndarray, rows: Measurements) -> dict[str, dict]:
    """:func:`summary` of every motion pattern, in the order they first appear."""
    out = {}
    for name in dict.fromkeys(rows.patterns):
        keep = np.array([p == name for p in rows.patterns])
        out[name] = summary(errors[keep])
    return out


HOLD_SUFFIX = "_hold"
"""A pattern name ending so marks rows at rest after a motion."""


def motions(rows: Measurements) -> tuple[str, ...]:
    """Each row's motion: ``hold`` (a pattern ending in _hold), ``out`` (the commands'
    sum of magnitudes grew since the row before in its pattern, or the pattern's first
    row) or ``back`` (it shrank): loading and unloading, where friction would part them."""
    size = np.nansum(np.abs(rows.commands), axis=1)
    out = []
    for k, pattern in enumerate(rows.patterns):
        if pattern.endswith(HOLD_SUFFIX):
            out.append("hold")
        elif k and rows.patterns[k - 1] == pattern:
            out.append("out" if size[k] >= size[k - 1] else "back")
        else:
            out.append("out")
    return tuple(out)


REST_FRACTION = 0.05
"""A row is at rest when every command is within this fraction of the split's largest."""


def rest_record(rows: Measurements, after: Prediction) -> dict:
    """The rows at rest (every command within REST_FRACTION of the largest): how far
    their measured markers spread about their mean (RMS [mm]) beside the fit's RMSE
    there. Any model without memory predicts one pose for them, so the spread bounds
    from below what it can reach on them: what is left is the robot's history
    (friction, hysteresis) or the tracker's noise."""
    size = np.nanmax(np.abs(rows.commands), axis=1)
    rest = size <= REST_FRACTION * np.nanmax(size)
    if rest.sum() < 2:
        return {"rows": int(rest.sum()), "spread_rms_mm": None, "fitted_rmse_mm": None}
    measured = rows.positions[rest, 0]
    spread = 1e3 * np.sqrt(np.mean(np.sum((measured - measured.mean(axis=0)) ** 2, axis=1)))
    return {"rows": int(rest.sum()), "spread_rms_mm": float(spread),
            "fitted_rmse_mm": summary(errors_mm(after, rows)[rest])["rmse_mm"]}


def split_record(rows: Measurements, before: Prediction, after: Prediction) -> dict:
    """Errors of one split before (the start's values) and after the fit: in all, per
    motion (out, back, hold) and per motion pattern."""
    e0, e1 = errors_mm(before, rows), errors_mm(after, rows)
    motion = np.array(motions(rows))
    return {"file": rows.source, "rows": rows.n_rows,
            "unsolved_rows": [k + 1 for k, _ in after.failures],
            "start": summary(e0), "fitted": summary(e1),
            "rest": rest_record(rows, after),
            "motions": {m: {"start": summary(e0[motion == m]),
                            "fitted": summary(e1[motion == m])} for m in ("out", "back", "hold")},
            "patterns": {name: {"start": a, "fitted": b} for (name, a), b in
                         zip(per_pattern(e0, rows).items(), per_pattern(e1, rows).values())}}


def calibration_document(calibration: Calibration, fit: Fit, splits: dict) -> dict:
    """calibration.json (docs/calibration.md)."""
    return {
        "calibration_version": CALIBRATION_VERSION,
        "ancf_opt_version": __version__,
        "scene": calibration.scene.name,
        "scene_file": calibration.scene.source,
        "parameters": [{"name": p.name, "kind": p.field, "unit": p.unit,
                        "start": float(s), "value": float(v),
                        "standard_error": (float(se) if math.isfinite(se) else None),
                        "bounds": [p.lower, p.upper],
                        "prior": list(p.prior) if p.prior else None,
                        "at_bound": p.name in fit.at_bounds}
                       for p, s, v, se in zip(fit.parameters, fit.start, fit.values,
                                              fit.standard_errors)],
        "unidentifiable": list(fit.unidentifiable),
        "singular_values": fit.singular_values.tolist(),
        "fit": {"loss": calibration.settings.loss, "sigma_m": list(calibration.sigma),
                "success": fit.success, "status": fit.status, "cost": fit.cost,
                "degrees_of_freedom": fit.degrees_of_freedom,
                "residual_scale": fit.residual_scale,
                "evaluations": fit.evaluations,
                "jacobian_evaluations": fit.jacobian_evaluations,
                "forward_solves": fit.forward_solves,
                "forward_solves_per_evaluation": fit.forward_solves / max(fit.evaluations, 1),
                "wall_time_s": fit.wall_time_s, "train_stride": calibration.train_stride},
        "splits": splits,
    }


def write_rows(path: Path, named: dict[str, tuple[Measurements, Prediction, Prediction]]
               ) -> None:
    """rows.csv: per split and row, the measured and predicted markers [mm] and the
    errors before and after [mm]."""
    with open(path, "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["split", "row", "pattern", "motion", "marker", "measured_x_mm",
                      "measured_y_mm",
                      "measured_z_mm", "start_x_mm", "start_y_mm", "start_z_mm",
                      "fitted_x_mm", "fitted_y_mm", "fitted_z_mm", "start_error_mm",
                      "fitted_error_mm"])
        for split, (rows, before, after) in named.items():
            e0, e1 = errors_mm(before, rows), errors_mm(after, rows)
            motion = motions(rows)
            for k in range(rows.n_rows):
                for m in range(rows.positions.shape[1]):
                    out.writerow([split, k + 1, rows.patterns[k], motion[k], m + 1,
                                  *(f"{1e3 * v:.4f}" for v in rows.positions[k, m]),
                                  *(f"{1e3 * v:.4f}" for v in before.positions[k, m]),
                                  *(f"{1e3 * v:.4f}" for v in after.positions[k, m]),
                                  f"{e0[k, m]:.4f}", f"{e1[k, m]:.4f}"])


def write_patterns(path: Path, splits: dict) -> None:
    """patterns.csv: per split and motion pattern, rows and RMSE / median before and
    after [mm]."""
    with open(path, "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["split", "pattern", "rows", "start_rmse_mm", "start_median_mm",
                      "fitted_rmse_mm", "fitted_median_mm"])
        for split, record in splits.items():
            for name, both in record["patterns"].items():
                out.writerow([split, name, both["fitted"]["rows"],
                              *(f"{both[w][q]:.4f}" if both[w][q] is not None else ""
                                for w in ("start", "fitted") for q in ("rmse_mm",
                                                                      "median_mm"))])


def calibrated_document(calibration: Calibration, values: ModelValues) -> dict:
    """The scene with the fitted values: Young's modulus per element (one number where
    it is the same everywhere), each motor's zero as its cable's displacement (or its
    pretension added to its tension), each tendon's EA, angle and offset, the discs'
    masses, the gravity vector, each marker's offset; the tracker's frame as the base's
    pose in it (the base position and rotation turned and moved, and every
    structure-frame load direction turned), so the scene's results are in the tracker's
    frame."""
    data = copy.deepcopy(calibration.document)
    moduli = values.youngs_modulus
    data["material"]["youngs_modulus"] = float(moduli[0]) if np.all(moduli == moduli[0]) \
        else [float(v) for v in moduli]
    for cable, zero, stiffness, angle, offset, pretension in zip(
            data.get("cables", []), values.motor_zero, values.tendon_stiffness,
            values.tendon_angle, values.tendon_offset, values.pretension):
        if calibration.by_length:
            cable["displacement"] = float(zero)
        else:
            cable["tension"] = float(cable.get("tension", 0.0) + pretension)
        if math.isfinite(stiffness):
            cable["stiffness"] = float(stiffness)
        if "offset_end" in cable:
            cable["offset_end"] = float(cable["offset_end"] * offset / cable["offset"])
        cable["angle"], cable["offset"] = math.degrees(angle), float(offset)
    if values.disc_mass.size:
        data["discs"]["mass"] = [float(m) for m in values.disc_mass]
    for marker, offset in zip(data.get("markers", []), values.marker_offset):
        marker["offset"] = [float(v) for v in offset]
    turn = tracker_rotation(values.tracker_rotation)
    base = data.setdefault("base", {})
    scene = calibration.scene
    base["position"] = (turn @ np.array(scene.base_position)
                        + values.tracker_translation).tolist()
    base["rotation"] = (turn @ np.array(scene.base_rotation)).tolist()
    for load in data.get("loads", []):
        if load.get("kind") == "gravity" and np.any(values.gravity):
            load.update(direction=values.gravity.tolist(), frame="structure",
                        magnitude=float(np.linalg.norm(values.gravity)))
        if load.get("frame", "structure") == "structure" and "direction" in load:
            load["direction"] = (turn @ np.array(load["direction"], dtype=float)).tolist()
    return data


def toml_text(data: dict, header: str) -> str:
    """A TOML document of plain tables, arrays of tables and values (what a scene
    holds); ``header`` as comment lines at the top."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()] + [""]

    def value(v) -> str:
        if isinstance(v, (bool, np.bool_)):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        if isinstance(v, (float, np.floating)):
            return "inf" if v == math.inf else "-inf" if v == -math.inf else repr(float(v))
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"toml_text: {type(v).__name__} is not a scene value")

    def table(prefix: str, d: dict) -> None:
        plain = {k: v for k, v in d.items() if not isinstance(v, dict)
                 and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))}
        lines.extend(f"{k} = {value(v)}" for k, v in plain.items())
        for k, v in d.items():
            name = f"{prefix}{k}"
            if isinstance(v, dict):
                lines.extend(["", f"[{name}]"])
                table(f"{name}.", v)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for entry in v:
                    lines.extend(["", f"[[{name}]]"])
                    table(f"{name}.", entry)

    table("", data)
    return "\n".join(lines) + "\n"


def plot_paths(path: Path, rows: Measurements, before: Prediction, after: Prediction,
               title: str) -> None:
    """Measured and predicted marker paths (x-y, the tracker's frame, mm) per motion
    pattern, the start's and the fit's."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(dict.fromkeys(p.removesuffix(HOLD_SUFFIX) for p in rows.patterns))
    columns = min(6, len(names))
    lines = math.ceil(len(names) / columns)
    figure, axes = plt.subplots(lines, columns, figsize=(2.6 * columns, 2.6 * lines),
                                squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        keep = np.array([p.removesuffix(HOLD_SUFFIX) == name for p in rows.patterns])
        for data, style, label in ((rows.positions, "k.-", "measured"),
                                   (before.positions, "C1--", "start"),
                                   (after.positions, "C0-", "fitted")):
            ax.plot(1e3 * data[keep, 0, 0], 1e3 * data[keep, 0, 1], style, ms=2, lw=1,
                    label=label)
        ax.set_title(name.removeprefix("rep1_"), fontsize=7)
        ax.tick_params(labelsize=6)
        ax.set_aspect("equal", adjustable="datalim")
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=6)
    figure.suptitle(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_patterns(path: Path, splits: dict) -> None:
    """Per-pattern RMSE [mm] before and after, every split."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    entries = [(split, name, both) for split, record in splits.items()
               for name, both in record["patterns"].items()]
    figure, ax = plt.subplots(figsize=(max(6.0, 0.16 * len(entries)), 3.6))
    x = np.arange(len(entries))
    for shift, which, colour in ((-0.2, "start", "C1"), (0.2, "fitted", "C0")):
        ax.bar(x + shift, [b[which]["rmse_mm"] or 0.0 for _, _, b in entries], 0.4,
               color=colour, label=which)
    ax.set_xticks(x, [f"{s[0]}:{n.removeprefix('rep1_')}" for s, n, _ in entries],
                  rotation=90, fontsize=5)
    ax.set_ylabel("marker RMSE [mm]")
    ax.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)

