"""The load-step control shared by the forward solvers (with and without contact): how
the increment of the load factor grows after an easy step and shrinks after a failed
one (:class:`.settings.ForwardSettings` ``grow_below``, ``min_load_step``), and where
the plain solver starts the next step (``predictor``: the tangent or the extrapolation)."""
from __future__ import annotations

import time

import numpy as np

from ..model.beam import BeamModel
from .banded import BandedLU
from .settings import ForwardSettings


def budget_exhausted(settings: ForwardSettings, s: float, iterations: int,
                     start: float) -> str:
    """The status of a load path that has used its budget (``settings.max_iterations``
    Newton iterations, or ``settings.time_limit_s`` since ``start``, a perf_counter
    reading [s]) at load factor s; "" while it has not."""
    elapsed = time.perf_counter() - start
    if iterations >= settings.max_iterations or elapsed > settings.time_limit_s:
        return (f"budget exhausted at load factor {s:.4g} after {iterations} "
                f"Newton iterations and {elapsed:.3g} s")
    return ""


def grown_increment(increment: float, iterations: int, settings: ForwardSettings) -> float:
    """The next increment after a step converged in ``iterations`` Newton iterations:
    x4 within half of ``grow_below``, x2 within it, else the same."""
    if iterations <= settings.grow_below // 2:
        return 4.0 * increment
    if iterations <= settings.grow_below:
        return 2.0 * increment
    return increment


def halved_increment(s: float, s_try: float, reason: str,
                     settings: ForwardSettings) -> tuple[float, str, bool]:
    """(increment, status, give up) after the step from load factor s to s_try failed
    for ``reason``. Halves the increment that failed, not the nominal one: that can
    exceed what is left of the path, and halving it would retry the same clipped step."""
    increment = 0.5 * (s_try - s)
    if increment < settings.min_load_step:
        return increment, (f"load step fell below {settings.min_load_step:g} at load "
                           f"factor {s:.4g}: {reason}"), True
    return increment, reason, False


def capped_increment(increment: float, s: float,
                     failed: tuple[float, float] | None) -> float:
    """The increment from load factor s, at most ``failed``'s (the load factor a failed
    step aimed at, the halved increment after it) until the path has passed that load
    factor: approaching a fold, where no equilibrium lies beyond, each failure then halves
    the distance to it, instead of growing back past it after every success."""
    if failed is not None and s < failed[0]:
        return min(increment, failed[1])
    return increment


def extrapolated(history: list, s_next: float) -> tuple:
    """Lagrange extrapolation of the stored steps' (p, sigma) to load factor s_next:
    ``history`` [(s, p, sigma)] of the converged steps kept (the plain solver's
    ``predictor = "extrapolation"``)."""
    s_values = [h[0] for h in history]
    weights = []
    for i, si in enumerate(s_values):
        w = 1.0
        for j, sj in enumerate(s_values):
            if j != i:
                w *= (s_next - sj) / (si - sj)
        weights.append(w)
    return (sum(w * h[1] for w, h in zip(weights, history)),
            sum(w * h[2] for w, h in zip(weights, history)))


def load_rate(model: BeamModel, p: np.ndarray, sigma: np.ndarray, u: np.ndarray,
              du: np.ndarray, factorization: BandedLU | None) -> np.ndarray:
    """dp/ds = K^-1 dQ_ext/du du along the load path u + s du at (p, u): the tangent
    predictor's direction, with the LU of the step just converged when there is one."""
    if factorization is None:
        _, band = model.residual_and_tangent(p, u, sigma)
        factorization = BandedLU.factorize(band, model.half_bandwidth)
    return factorization.solve(model.load_matrix(model.nodal_coordinates(p)) @ du)
