"""Predictions on several processes: the rows cut at motion-pattern boundaries into one
contiguous share per worker, each worker holding its own :class:`.predict.Predictor`
(built once, in a spawned process: CasADi's state is not shared). Every pattern starts
from the straight robot, so the answer does not depend on the number of workers."""
from __future__ import annotations

import multiprocessing
import signal
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..scene.spec import Scene
from .measurements import Measurements
from .parameters import ModelValues, Parameter
from .predict import Predictor
from .prediction import Prediction

_WORKER: dict[str, Predictor] = {}


def _start(scene: Scene, parameters: tuple[Parameter, ...], by_length: bool) -> None:
    # Ctrl-C is the command's to handle (it keeps the previous result set and ends the
    # pool); a worker that took it too would print its own traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER["predictor"] = Predictor(scene, parameters, by_length)


def _predict(values: ModelValues, rows: Measurements, jacobian: bool,
             parameters: tuple[Parameter, ...] | None) -> Prediction:
    return _WORKER["predictor"].predict(values, rows, jacobian, parameters)


def shares(patterns: tuple[str, ...], workers: int) -> list[np.ndarray]:
    """Row indices of each worker's share: contiguous, cut only where the pattern
    changes, as near equal in rows as those cuts allow (fewer shares than workers when
    there are fewer patterns)."""
    n = len(patterns)
    starts = [0] + [k for k in range(1, n) if patterns[k] != patterns[k - 1]]
    cuts = sorted({min(starts, key=lambda s: abs(s - n * w / workers))
                   for w in range(1, workers)} - {0})
    bounds = [0] + cuts + [n]
    return [np.arange(a, b) for a, b in zip(bounds, bounds[1:]) if b > a]


class ParallelPredictor:
    """A :class:`.predict.Predictor` whose predictions run on ``workers`` processes;
    use as a context manager (the processes end with it)."""

    def __init__(self, scene: Scene, parameters: tuple[Parameter, ...], by_length: bool,
                 workers: int):
        self.local = Predictor(scene, parameters, by_length)
        self.parameters, self.workers = parameters, workers
        self.pool = ProcessPoolExecutor(workers, multiprocessing.get_context("spawn"),
                                        initializer=_start,
                                        initargs=(scene, parameters, by_length))

    def __enter__(self) -> "ParallelPredictor":
        return self

    def __exit__(self, *exc) -> None:
        self.pool.shutdown(cancel_futures=True)

    def scene_values(self) -> ModelValues:
        return self.local.scene_values()

    def predict(self, values: ModelValues, rows: Measurements, jacobian: bool = True,
                parameters: tuple[Parameter, ...] | None = None) -> Prediction:
        """:meth:`.predict.Predictor.predict`, each worker solving its share of the rows."""
        parts = shares(rows.patterns, self.workers)
        found = list(self.pool.map(_predict, [values] * len(parts),
                                   [rows.rows(part) for part in parts],
                                   [jacobian] * len(parts), [parameters] * len(parts)))
        return Prediction(
            np.concatenate([f.positions for f in found]),
            np.concatenate([f.jacobian for f in found]) if jacobian else None,
            np.concatenate([f.converged for f in found]),
            np.concatenate([f.tensions for f in found]),
            sum(f.forward_solves for f in found),
            tuple((int(part[k]), reason) for part, f in zip(parts, found)
                  for k, reason in f.failures))
