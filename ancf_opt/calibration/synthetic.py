"""Synthetic calibration rows: commands played through ancf-opt with known parameters,
plus Gaussian noise of a stated size, written as a calibration CSV; and the fit from a
start 20 % off (what `ancf-opt bench calibration` tabulates and the tests check). A
two-segment robot of six tendons commanded by length serves as the example; a user can
do the same with a scene of their own to learn, before recording, what their rows will
identify."""
from __future__ import annotations

import copy
import csv
from pathlib import Path

import numpy as np

from .measurements import Measurements
from .parameters import values_of
from .predict import Predictor
from .read import Calibration, load_calibration
from .report import toml_text
from .run import CalibrationRun, run_calibration

NOISE = 1e-4
"""[m] the synthetic measurements' noise per component (0.1 mm, Gaussian)."""

SEGMENT = 0.1
"""[m] each of the two segments."""

ROBOT = {
    "name": "synthetic",
    "material": {"youngs_modulus": 50e9, "poissons_ratio": 0.3},
    "geometry": {"length": 2 * SEGMENT, "outer_diameter": 0.001},
    "mesh": {"elements": 10, "nodes_at": [SEGMENT]},
    "base": {"rotation": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]},
    "discs": {"at": "nodes", "radius": 0.006},
    "solver": {"compile": True},
    "cables": [{"name": f"c{k}", "offset": 0.0045, "angle": a, "termination": end,
                "guides": "discs", "stiffness": 800.0, "displacement": 0.0}
               for k, (a, end) in enumerate([(0.0, SEGMENT), (120.0, SEGMENT),
                                             (240.0, SEGMENT), (60.0, 2 * SEGMENT),
                                             (180.0, 2 * SEGMENT), (300.0, 2 * SEGMENT)])],
    "markers": [{"name": "tip", "offset": [0.008, 0.0, 0.0]}],
}

TRUE = {"youngs_modulus[0:0.1 m]": 42e9, "youngs_modulus[0.1:0.2 m]": 58e9,
        "motor_zero[c0]": 2e-4, "motor_zero[c1]": -1e-4, "motor_zero[c3]": 1.5e-4,
        "tracker_translation.x": 0.002, "tracker_translation.y": -0.001,
        "tracker_translation.z": 0.003, "tracker_rotation.x": 0.02,
        "tracker_rotation.y": -0.01, "tracker_rotation.z": 0.05,
        "marker_offset[tip].x": 0.008}
"""The parameters the synthetic rows are generated with."""

PARAMETERS = [
    {"kind": "youngs_modulus", "between": [0.0, SEGMENT], "bounds": [1e10, 1e11]},
    {"kind": "youngs_modulus", "between": [SEGMENT, 2 * SEGMENT], "bounds": [1e10, 1e11]},
    {"kind": "motor_zero", "cables": ["c0", "c1", "c3"], "bounds": [-0.002, 0.002]},
    {"kind": "tracker_translation", "bounds": [-0.02, 0.02]},
    {"kind": "tracker_rotation", "bounds": [-0.3, 0.3]},
    {"kind": "marker_offset", "marker": "tip", "axes": ["x"], "bounds": [0.0, 0.02]},
]


def commands(count: int, seed: int) -> np.ndarray:
    """(count, 6) [mm] motor displacements: one tendon per segment reeled in by up to
    1.2 mm, the others paid out by 0.5 mm (slack), pulled and released in turn."""
    rng = np.random.default_rng(seed)
    out = np.full((count, 6), -0.5)
    for k in range(count):
        for segment in (0, 1):
            out[k, 3 * segment + rng.integers(3)] = rng.uniform(0.0, 1.2)
    return out


def write_rows(path: Path, scene_path: Path, count: int, seed: int,
               noise: float = NOISE, true: dict | None = None) -> None:
    """``count`` rows of :func:`commands` (``seed``) played through the calibration scene
    at ``scene_path`` with its parameters at ``true`` (by name; default TRUE), the marker
    measured with Gaussian noise of ``noise`` [m] per component, written as a CSV at
    ``path`` (ten rows per pattern)."""
    true = TRUE if true is None else true
    calibration = load_calibration(scene_path)
    predictor = Predictor(calibration.scene, calibration.parameters, True)
    true = values_of(calibration.parameters, predictor.scene_values(),
                     np.array([true[p.name] for p in calibration.parameters]))
    mm = commands(count, seed)
    rows = Measurements(mm * 1e-3, np.zeros((count, 1, 3)), ("p",) * count, "synthetic")
    found = predictor.predict(true, rows, jacobian=False)
    if not found.converged.all():
        raise RuntimeError(f"synthetic rows: {found.failures[0]}")
    rng = np.random.default_rng(seed + 1)
    measured = found.positions[:, 0] + noise * rng.standard_normal((count, 3))
    with open(path, "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["time", "pattern"] + [f"c{k}_mm" for k in range(6)] + ["x", "y", "z"])
        for k in range(count):
            out.writerow([k, f"pattern{k // 10}", *mm[k], *(1e3 * measured[k])])


def calibration_scene(parameters: list[dict] = PARAMETERS, **settings) -> dict:
    """The synthetic robot with a [calibration] table fitting ``parameters`` to
    train.csv and validation.csv beside it."""
    data = copy.deepcopy(ROBOT)
    data["calibration"] = {"train": "train.csv", "validation": "validation.csv",
                           "command_columns": "{cable}_mm", "command_unit": "mm",
                           "position_unit": "mm", "pattern_column": "pattern",
                           "ignore_columns": ["time"], "sigma": NOISE,
                           "markers": [{"marker": "tip", "columns": ["x", "y", "z"]}],
                           "parameters": copy.deepcopy(parameters), **settings}
    return data


def write_scene(folder: Path, data: dict, name: str = "scene.toml") -> Path:
    """The scene ``data`` as a TOML file ``name`` in ``folder``."""
    path = folder / name
    path.write_text(toml_text(data, "a synthetic calibration scene"))
    return path


def synthetic_recovery(folder: Path, train: int = 60,
                       validation: int = 20) -> tuple[Calibration, CalibrationRun]:
    """In ``folder``: the synthetic scene, its training and validation rows, and the fit
    of every parameter of TRUE from a start 20 % off (alternately above and below)."""
    path = write_scene(folder, calibration_scene())
    write_rows(folder / "train.csv", path, train, 1)
    write_rows(folder / "validation.csv", path, validation, 2)
    start = {name: value * (0.8 if k % 2 else 1.2) for k, (name, value) in
             enumerate(TRUE.items())}
    # One [[calibration.parameters]] entry per fitted scalar, each with its start.
    entries = []
    for p in load_calibration(path).parameters:
        entry = next(copy.deepcopy(e) for e in PARAMETERS if e["kind"] == p.field
                     and (p.field != "youngs_modulus"
                          or p.name.startswith(f"youngs_modulus[{e['between'][0]:g}:")))
        if p.field == "motor_zero":
            entry["cables"] = [p.name[len("motor_zero["):-1]]
        elif p.field != "youngs_modulus":
            entry["axes"] = [p.name[-1]]
        entry["start"] = start[p.name]
        entries.append(entry)
    data = calibration_scene()
    data["calibration"]["parameters"] = entries
    path = write_scene(folder, data, "started.toml")
    calibration = load_calibration(path)
    return calibration, run_calibration(calibration, progress=lambda line: None)
