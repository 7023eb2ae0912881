"""What a calibration writes: the fitted parameters with their standard errors, the
residuals per row and per motion pattern before and after, the calibrated scene as a
TOML file, and figures of predicted against measured marker paths."""
from __future__ import annotations

import copy
import csv
import json
import math
from pathlib import Path

import numpy as np

from .. import __version__
from .fit import Fit
from .measurements import Measurements
from .parameters import ModelValues
from .prediction import Prediction, tracker_rotation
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


REPEAT_FRACTION = 0.01
"""Two rows repeat a command when every command agrees within this fraction of the
split's largest (0.1 mm of the FTDCR's 10 mm: about six encoder steps)."""


def repeats_record(rows: Measurements, fitted: Prediction) -> dict:
    """Rows of different motion patterns that repeat a command (:data:`REPEAT_FRACTION`),
    each paired with its nearest such row: a model without memory predicts (nearly) one
    pose for both, and for any one pose x, |x - a|^2 + |x - b|^2 >= |a - b|^2 / 2, so no
    such model gets below ``floor_rms_mm`` = RMS(|a - b|) / 2 [mm] on them; beside it the
    fit's RMSE on the same rows. A floor near the fit's error says what is left is the
    robot's history (friction, hysteresis) or the tracker's noise, not a parameter."""
    size = np.nanmax(np.abs(rows.commands))
    base = [p.removesuffix(HOLD_SUFFIX) for p in rows.patterns]
    commands = np.nan_to_num(rows.commands)
    gaps, members = [], set()
    for i in range(rows.n_rows):
        apart = np.max(np.abs(commands - commands[i]), axis=1)
        apart[[b == base[i] for b in base]] = np.inf
        j = int(np.argmin(apart))
        if apart[j] <= REPEAT_FRACTION * size:
            gaps.append(np.linalg.norm(rows.positions[i, 0] - rows.positions[j, 0]))
            members |= {i, j}
    if not gaps:
        return {"pairs": 0, "floor_rms_mm": None, "fitted_rmse_mm": None}
    keep = np.zeros(rows.n_rows, dtype=bool)
    keep[list(members)] = True
    return {"pairs": len(gaps),
            "floor_rms_mm": float(1e3 * np.sqrt(np.mean(np.square(gaps))) / 2),
            "fitted_rmse_mm": summary(errors_mm(fitted, rows)[keep])["rmse_mm"]}


STAGES = ("start", "frame", "fitted")
"""What a split is predicted with: the start's values, those with only the tracker's frame
fitted (when a calibration fits the frame and more), and every parameter fitted."""


def split_record(rows: Measurements, stages: dict[str, Prediction]) -> dict:
    """Errors of one split with each stage's values (:data:`STAGES`, those given): in
    all, on repeated commands, per motion (out, back, hold) and per motion pattern."""
    errors = {name: errors_mm(found, rows) for name, found in stages.items()}
    motion = np.array(motions(rows))

    def summaries(keep: np.ndarray) -> dict:
        return {name: summary(e[keep]) for name, e in errors.items()}

    patterns = np.array(rows.patterns)
    return {"file": rows.source, "rows": rows.n_rows,
            "unsolved_rows": [k + 1 for k, _ in stages["fitted"].failures],
            **summaries(np.ones(rows.n_rows, dtype=bool)),
            "repeats": repeats_record(rows, stages["fitted"]),
            "motions": {m: summaries(motion == m) for m in ("out", "back", "hold")},
            "patterns": {name: summaries(patterns == name)
                         for name in dict.fromkeys(rows.patterns)}}


def calibration_document(calibration: Calibration, fit: Fit, splits: dict,
                         frame_fit: Fit | None, start: np.ndarray) -> dict:
    """calibration.json (docs/calibration.md); ``start`` (n_parameters,) the values the
    calibration started from (the full fit starts where the frame's ended)."""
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
                       for p, s, v, se in zip(fit.parameters, start, fit.values,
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
        "frame_fit": None if frame_fit is None else {
            "parameters": [p.name for p in frame_fit.parameters],
            "values": frame_fit.values.tolist(), "status": frame_fit.status,
            "evaluations": frame_fit.evaluations, "forward_solves": frame_fit.forward_solves,
            "wall_time_s": frame_fit.wall_time_s},
        "splits": splits,
    }


def write_rows(path: Path, named: dict[str, tuple[Measurements, dict[str, Prediction]]]
               ) -> None:
    """rows.csv: per split, row and marker, the measured and each stage's predicted
    marker [mm] and error [mm] (empty for a stage the calibration has not)."""
    with open(path, "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["split", "row", "pattern", "motion", "marker"]
                     + [f"{w}_{a}_mm" for w in ("measured",) + STAGES for a in "xyz"]
                     + [f"{w}_error_mm" for w in STAGES])
        for split, (rows, stages) in named.items():
            errors = {name: errors_mm(found, rows) for name, found in stages.items()}
            motion = motions(rows)
            for k in range(rows.n_rows):
                for m in range(rows.positions.shape[1]):
                    points = [rows.positions[k, m]] + [
                        stages[w].positions[k, m] if w in stages else None for w in STAGES]
                    out.writerow([split, k + 1, rows.patterns[k], motion[k], m + 1]
                                 + [f"{1e3 * v:.4f}" if point is not None else ""
                                    for point in points
                                    for v in (point if point is not None else (0, 0, 0))]
                                 + [f"{errors[w][k, m]:.4f}" if w in errors else ""
                                    for w in STAGES])


def write_patterns(path: Path, splits: dict) -> None:
    """patterns.csv: per split and motion pattern, rows and each stage's RMSE and
    median [mm] (empty for a stage the calibration has not)."""
    with open(path, "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["split", "pattern", "rows"] + [f"{w}_{q}" for w in STAGES
                                                     for q in ("rmse_mm", "median_mm")])
        for split, record in splits.items():
            for name, stages in record["patterns"].items():
                out.writerow([split, name, stages["fitted"]["rows"]]
                             + [f"{stages[w][q]:.4f}" if w in stages
                                and stages[w][q] is not None else ""
                                for w in STAGES for q in ("rmse_mm", "median_mm")])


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
    for cable, zero, stiffness, angle, offset, pretension, friction in zip(
            data.get("cables", []), values.motor_zero, values.tendon_stiffness,
            values.tendon_angle, values.tendon_offset, values.pretension,
            values.tendon_friction):
        if friction > 0:
            cable["friction"] = float(friction)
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
            return json.dumps(v)   # JSON's escapes are TOML's (basic strings)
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


STYLES = {"start": "C1:", "frame": "C2--", "fitted": "C0-"}
"""How each stage is drawn."""


def plot_paths(path: Path, rows: Measurements, stages: dict[str, Prediction],
               title: str) -> None:
    """Measured and predicted marker paths (x-y, the tracker's frame, mm) per motion
    pattern (a pattern and its hold together), every stage's."""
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
        for data, style, label in [(rows.positions, "k.-", "measured")] + [
                (found.positions, STYLES[name], name) for name, found in stages.items()]:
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
    """Per-pattern RMSE [mm] of every stage, every split."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    entries = [(split, name, stages) for split, record in splits.items()
               for name, stages in record["patterns"].items()]
    figure, ax = plt.subplots(figsize=(max(6.0, 0.16 * len(entries)), 3.6))
    x = np.arange(len(entries))
    present = [w for w in STAGES if w in entries[0][2]]
    width = 0.8 / len(present)
    for k, which in enumerate(present):
        ax.bar(x + (k - (len(present) - 1) / 2) * width,
               [b[which]["rmse_mm"] or 0.0 for _, _, b in entries], width,
               color=STYLES[which][:2], label=which)
    ax.set_xticks(x, [f"{s[0]}:{n.removeprefix('rep1_')}" for s, n, _ in entries],
                  rotation=90, fontsize=5)
    ax.set_ylabel("marker RMSE [mm]")
    ax.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)

