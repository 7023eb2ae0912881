"""The fit: weighted least squares of the marker positions over the parameters, by
scipy's bounded trust-region reflective method on the exact Jacobian (:mod:`.predict`),
with Gaussian priors as extra residuals; then the Gauss-Newton covariance and the
directions the data cannot identify."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from ..core.errors import BadInput
from .measurements import Measurements
from .parameters import ModelValues, Parameter, values_of
from .predict import Predictor
from .prediction import Prediction

UNIDENTIFIABLE = 1e-6
"""A singular value of the scaled Jacobian below this fraction of the largest marks a
direction of the parameters the data cannot identify."""


@dataclass(frozen=True)
class FitSettings:
    """How the fit runs (the [calibration] keys of the same names: their defaults, ranges
    and meanings are in :mod:`..scene.calibration_keys`, which the reader checks): ``loss``
    "linear" (least squares) or a robust loss of scipy's; ``max_evaluations`` of the
    residual (each solves every training row); ``tolerance`` scipy's ftol, xtol and
    gtol."""

    loss: str
    max_evaluations: int
    tolerance: float


@dataclass(frozen=True)
class Fit:
    """A finished fit: ``values`` (n_parameters,) fitted [their units], ``start``
    (n_parameters,), ``standard_errors`` (n_parameters,) [their units] from the
    Gauss-Newton covariance s^2 (J^T J)^-1 (s^2 = the residuals' sum of squares over
    the degrees of freedom: the standard errors hold whatever the stated sigma;
    inf for a parameter in an unidentifiable direction), ``covariance`` (n, n);
    ``unidentifiable`` the parameter names that lead each direction the data cannot
    identify; ``singular_values`` of J scaled by the parameters' scales; ``cost``
    half the weighted sum of squares; ``evaluations`` of residuals and Jacobians;
    ``forward_solves`` in all; ``wall_time_s``; ``status`` scipy's message;
    ``success``; ``at_bounds`` the parameters that ended on a bound."""

    parameters: tuple[Parameter, ...]
    values: np.ndarray
    start: np.ndarray
    standard_errors: np.ndarray
    covariance: np.ndarray
    unidentifiable: tuple[str, ...]
    singular_values: np.ndarray
    cost: float
    degrees_of_freedom: int
    residual_scale: float
    evaluations: int
    jacobian_evaluations: int
    forward_solves: int
    wall_time_s: float
    status: str
    success: bool
    at_bounds: tuple[str, ...]


def check_enough(rows: Measurements, count: int) -> None:
    """BadInput unless the rows measure more coordinates than ``count`` parameters."""
    measured = int(np.isfinite(rows.positions).sum())
    if measured <= count:
        raise BadInput(f"calibration: {measured} measured coordinates for {count} "
                       f"parameters; the fit needs more rows than parameters")


def fit_parameters(predictor: Predictor, parameters: tuple[Parameter, ...],
                   base: ModelValues, rows: Measurements, start: np.ndarray,
                   sigma: tuple[float, ...], settings: FitSettings,
                   progress: Callable[[str], None] | None = None) -> tuple[Fit, Prediction]:
    """Fit ``parameters`` (some or all of the predictor's; the others keep their values
    in ``base``) to ``rows`` from ``start`` (n_parameters,), each measured coordinate of
    marker i weighted by 1 / ``sigma[i]`` [m]; the fit and the prediction of the rows at
    the fitted values (with its Jacobian); ``progress(line)`` after each evaluation."""
    measured = rows.positions.reshape(rows.n_rows, -1)
    finite = np.isfinite(measured)
    weight = np.broadcast_to(np.repeat(1.0 / np.asarray(sigma, dtype=float), 3),
                             measured.shape)[finite]
    check_enough(rows, len(parameters))
    scale = np.array([p.scale for p in parameters])
    lower = np.array([p.lower for p in parameters])
    upper = np.array([p.upper for p in parameters])
    priors = [(j, p.prior) for j, p in enumerate(parameters) if p.prior is not None]
    cache: dict[bytes, Prediction] = {}
    counts = {"solves": 0, "evaluations": 0, "jacobians": 0}

    def prediction(z: np.ndarray) -> Prediction:
        key = z.tobytes()
        if key not in cache:
            cache.clear()
            found = predictor.predict(values_of(parameters, base, z * scale), rows,
                                      parameters=parameters)
            counts["solves"] += found.forward_solves
            cache[key] = found
        return cache[key]

    def residual(z: np.ndarray) -> np.ndarray:
        counts["evaluations"] += 1
        found = prediction(z)
        if found.failures:
            row, reason = found.failures[0]
            raise BadInput(f"calibration: row {row + 1} of {rows.source} did not solve at "
                           f"the parameters tried ({reason}); tighten their bounds")
        difference = (found.positions.reshape(rows.n_rows, -1) - measured)[finite]
        data = difference * weight
        if progress is not None:
            rms = 1e3 * np.sqrt(3 * np.mean(difference ** 2))
            progress(f"evaluation {counts['evaluations']}: marker RMSE {rms:.3f} mm, "
                     f"{counts['solves']} forward solves so far")
        prior = [(z[j] * scale[j] - mean) / spread for j, (mean, spread) in priors]
        return np.concatenate([data, prior])

    def jacobian(z: np.ndarray) -> np.ndarray:
        counts["jacobians"] += 1
        found = prediction(z)
        data = found.jacobian.reshape(-1, len(parameters))[finite.reshape(-1)] \
            * scale * weight[:, None]
        prior = np.zeros((len(priors), len(parameters)))
        for row, (j, (_, spread)) in enumerate(priors):
            prior[row, j] = scale[j] / spread
        return np.vstack([data, prior])

    start = np.clip(np.asarray(start, dtype=float), lower, upper)
    began = time.perf_counter()
    solution = least_squares(residual, start / scale, jac=jacobian,
                             bounds=(lower / scale, upper / scale), method="trf",
                             loss=settings.loss, x_scale=1.0, ftol=settings.tolerance,
                             xtol=settings.tolerance, gtol=settings.tolerance,
                             max_nfev=settings.max_evaluations)
    wall = time.perf_counter() - began
    values = solution.x * scale
    found = prediction(solution.x)
    fitted = _statistics(parameters, solution, scale)
    at_bounds = tuple(p.name for p, a in zip(parameters, solution.active_mask) if a != 0)
    return Fit(parameters, values, start, *fitted, counts["evaluations"],
               counts["jacobians"], counts["solves"], wall, str(solution.message),
               bool(solution.success), at_bounds), found


def _statistics(parameters, solution, scale: np.ndarray):
    """(standard errors, covariance, unidentifiable names, singular values, cost, dof,
    residual scale) at the solution."""
    jac = np.asarray(solution.jac)
    m, n = jac.shape
    _, singular, vt = np.linalg.svd(jac, full_matrices=False)
    small = singular < UNIDENTIFIABLE * singular[0]
    unidentifiable = tuple(sorted({parameters[int(np.argmax(np.abs(v)))].name
                                   for v in vt[small]}))
    dof = max(m - n, 1)
    chi2 = float(np.sum(np.asarray(solution.fun) ** 2))
    s2 = chi2 / dof
    # The pseudo-inverse of J^T J on the identifiable directions; a parameter with a
    # share in an unidentifiable one has no finite standard error.
    keep = ~small
    covariance = s2 * ((vt[keep].T / singular[keep] ** 2) @ vt[keep]) * np.outer(scale, scale)
    errors = np.sqrt(np.diag(covariance))
    for v in vt[small]:
        errors[np.abs(v) > 0.1] = np.inf
    return errors, covariance, unidentifiable, singular, float(solution.cost), dof, \
        float(np.sqrt(s2))
