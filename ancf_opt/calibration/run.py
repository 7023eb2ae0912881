"""A calibration run: on the training rows the tracker's frame fitted alone, then every
parameter from there; both splits predicted with the start's, the frame's and the fitted
values (the validation rows never reach the fit)."""
from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..output import files
from .fit import Fit, check_enough, fit_parameters
from .measurements import Measurements, read_measurements
from .parallel import ParallelPredictor
from .parameters import start_vector, values_of
from .predict import Predictor
from .prediction import Prediction
from .read import Calibration
from .report import (calibrated_document, calibration_document, plot_paths, plot_patterns,
                     split_record, toml_text, write_patterns, write_rows)


FRAME = ("tracker_translation", "tracker_rotation")
"""The parameter kinds of the tracker's frame: fitted first, alone (the "frame" stage)."""


@dataclass(frozen=True)
class CalibrationRun:
    """A finished calibration: the fit, and per split (``train``, ``validation``) its
    rows and each stage's prediction (:data:`.report.STAGES`); ``document``
    calibration.json; ``calibrated`` the calibrated scene's TOML document."""

    fit: Fit
    splits: dict[str, tuple[Measurements, dict[str, Prediction]]]
    document: dict
    calibrated: dict


def run_calibration(calibration: Calibration, progress: Callable[[str], None] = print,
                    workers: int = 1) -> CalibrationRun:
    """Read the rows; fit the tracker's frame alone, then every parameter from there,
    on the training split (every ``train_stride``-th row); predict both splits with the
    start's, the frame's and the fitted values; the predictions on ``workers`` processes
    (:mod:`.parallel`; the same answer)."""
    scene = calibration.scene
    n_cables, n_markers = len(scene.cables), len(scene.markers)
    read = {"train": read_measurements(calibration.train, calibration.columns, n_cables,
                                       n_markers, "calibration.train")}
    if calibration.validation is not None:
        read["validation"] = read_measurements(calibration.validation, calibration.columns,
                                               n_cables, n_markers, "calibration.validation")
    fitted_rows = read["train"].rows(np.arange(0, read["train"].n_rows,
                                               calibration.train_stride))
    parameters = calibration.parameters
    check_enough(fitted_rows, len(parameters))
    frame = tuple(p for p in parameters if p.field in FRAME)
    with ExitStack() as stack:
        predictor = Predictor(scene, parameters, calibration.by_length) if workers == 1 \
            else stack.enter_context(ParallelPredictor(scene, parameters,
                                                       calibration.by_length, workers))
        base = predictor.scene_values()
        first = start = start_vector(parameters, base)
        values = {"start": values_of(parameters, base, start)}
        frame_fit = None
        if frame and len(frame) < len(parameters):
            progress(f"fitting the tracker's frame ({len(frame)} parameters) to "
                     f"{fitted_rows.n_rows} training rows of {read['train'].n_rows}")
            frame_fit, _ = fit_parameters(predictor, frame, values["start"], fitted_rows,
                                          start_vector(frame, values["start"]),
                                          calibration.sigma, calibration.settings, progress)
            values["frame"] = values_of(frame, values["start"], frame_fit.values)
            start = start_vector(parameters, values["frame"])
        progress(f"fitting {len(parameters)} parameters to {fitted_rows.n_rows} "
                 f"training rows of {read['train'].n_rows}")
        fit, _ = fit_parameters(predictor, parameters, base, fitted_rows, start,
                                calibration.sigma, calibration.settings, progress)
        progress(f"fit: {fit.status} ({fit.evaluations} evaluations, {fit.forward_solves} "
                 f"forward solves, {fit.wall_time_s:.1f} s)")
        values["fitted"] = values_of(parameters, base, fit.values)
        splits = {name: (rows, {stage: predictor.predict(v, rows, False)
                                for stage, v in values.items()})
                  for name, rows in read.items()}
    records = {name: split_record(rows, stages) for name, (rows, stages) in splits.items()}
    document = calibration_document(calibration, fit, records, frame_fit, first)
    document["fit"]["workers"] = workers
    return CalibrationRun(fit, splits, document,
                          calibrated_document(calibration, values["fitted"]))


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
        rows, stages = run.splits.get("validation", run.splits["train"])
        plot_paths(place("paths.png"), rows, stages,
                   "marker paths (x-y, mm): measured and predicted, "
                   + ("validation" if "validation" in run.splits else "training") + " rows")
        plot_patterns(place("patterns.png"), run.document["splits"])

