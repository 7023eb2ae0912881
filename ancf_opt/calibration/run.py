"""A calibration run: the fit on the training rows, then both splits predicted with the
start's and the fitted values (the validation rows never reach the fit)."""
from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..output import files
from .fit import Fit, fit_parameters
from .measurements import Measurements, read_measurements
from .parallel import ParallelPredictor
from .parameters import start_vector, values_of
from .predict import Prediction, Predictor
from .read import Calibration
from .report import (calibrated_document, calibration_document, plot_paths, plot_patterns,
                     split_record, toml_text, write_patterns, write_rows)


@dataclass(frozen=True)
class CalibrationRun:
    """A finished calibration: the fit, and per split (``train``, ``validation``) its
    rows and predictions before and after; ``document`` calibration.json."""

    fit: Fit
    splits: dict[str, tuple[Measurements, Prediction, Prediction]]
    document: dict
    calibrated: dict


def run_calibration(calibration: Calibration, progress=print,
                    workers: int = 1) -> CalibrationRun:
    """Read the rows, fit on the training split (every ``train_stride``-th row), predict
    both splits with the start's and the fitted values; the predictions on ``workers``
    processes (:mod:`.parallel`; the same answer)."""
    scene = calibration.scene
    n_cables, n_markers = len(scene.cables), len(scene.markers)
    read = {"train": read_measurements(calibration.train, calibration.columns, n_cables,
                                       n_markers, "calibration.train")}
    if calibration.validation is not None:
        read["validation"] = read_measurements(calibration.validation, calibration.columns,
                                               n_cables, n_markers, "calibration.validation")
    fitted_rows = read["train"].rows(np.arange(0, read["train"].n_rows,
                                               calibration.train_stride))
    with ExitStack() as stack:
        predictor = Predictor(scene, calibration.parameters, calibration.by_length) \
            if workers == 1 else stack.enter_context(ParallelPredictor(
                scene, calibration.parameters, calibration.by_length, workers))
        base = predictor.scene_values()
        start = start_vector(calibration.parameters, base)
        progress(f"fitting {len(calibration.parameters)} parameters to {fitted_rows.n_rows} "
                 f"training rows of {read['train'].n_rows}")
        fit, _ = fit_parameters(predictor, base, fitted_rows, start, calibration.sigma,
                                calibration.settings, progress)
        progress(f"fit: {fit.status} ({fit.evaluations} evaluations, {fit.forward_solves} "
                 f"forward solves, {fit.wall_time_s:.1f} s)")
        before = values_of(calibration.parameters, base, fit.start)
        after = values_of(calibration.parameters, base, fit.values)
        splits = {name: (rows, predictor.predict(before, rows, False),
                         predictor.predict(after, rows, False))
                  for name, rows in read.items()}
    records = {name: split_record(*triple) for name, triple in splits.items()}
    document = calibration_document(calibration, fit, records)
    document["fit"]["workers"] = workers
    return CalibrationRun(fit, splits, document, calibrated_document(calibration, after))


def write_calibration(run: CalibrationRun, calibration: Calibration,
                      place: Callable[[str], Path], figures: bool = True) -> None:
    """The result set (:data:`.report.FILES`), each file where ``place(name)`` puts it
    (a result folder's staging place)."""
    files.write_json_atomically(place("calibration.json"), run.document)
    write_rows(place("rows.csv"), run.splits)
    write_patterns(place("patterns.csv"), run.document["splits"])
    header = (f"{calibration.scene.name}, calibrated by ancf-opt calibrate from "
              f"{calibration.scene.source}\n(calibration.json lists each fitted value and its "
              f"standard error). Positions are in the tracker's frame.")
    place("calibrated.toml").write_text(toml_text(run.calibrated, header))
    if figures:
        rows, before, after = run.splits.get("validation", run.splits["train"])
        plot_paths(place("paths.png"), rows, before, after,
                   "marker paths (x-y, mm): measured, start, fitted")
        plot_patterns(place("patterns.png"), run.document["splits"])

