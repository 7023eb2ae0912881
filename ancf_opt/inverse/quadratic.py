"""The quadratic model of one Newton step on the actuation (:mod:`.newton`):

    min 1/2 d^T H d + g . d    s.t.   c + J d = 0,   low <= d <= high,

on a handful of actuators (n_act of them; the rows of J are the tip constraint's and
those that hold a contact on its verge), by the primal active-set method from a point
that meets the linearized constraints as closely as the bounds allow.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

CURVATURE_FLOOR = 1e-10
"""Smallest eigenvalue of the reduced Hessian on the constraints' null space, relative
to its largest, below which the Hessian is shifted to keep the step a descent."""


@dataclass(frozen=True)
class Step:
    """The quadratic model's solution: step d (n_act,), multipliers nu (n_c,) of the
    rows of J, and the actuators held on a bound (-1 lower, +1 upper, 0 free)."""

    d: np.ndarray
    nu: np.ndarray
    held: np.ndarray


def _floored(reduced: np.ndarray) -> np.ndarray:
    """A reduced Hessian (on a face's null space), shifted by a multiple of I where it is
    not positive definite, so that the step is a descent (at a strict local solution the
    exact one is positive definite and is used as it is)."""
    if not reduced.size:
        return reduced
    eigenvalues = np.linalg.eigvalsh(reduced)
    floor = CURVATURE_FLOOR * max(float(np.max(np.abs(eigenvalues))), 1e-300)
    if eigenvalues[0] >= floor:
        return reduced
    return reduced + (floor - eigenvalues[0]) * np.eye(reduced.shape[0])


def _reachable_step(jacobian, c, low, high) -> np.ndarray:
    """v (n_act,) minimizing |c + J v| within low <= v <= high: the linearized tip
    constraint's step when it can be met (then J v = -c), its closest approach when not."""
    v = np.where(np.isfinite(low), low, 0.0)   # held actuators: low == high
    free = low < high
    if not c.size or not free.any():
        return v
    # Mostly the least-norm step lies within the bounds; the bounded one costs 10x more.
    v[free] = -np.linalg.lstsq(jacobian[:, free], c, rcond=None)[0]
    if not np.all((v >= low) & (v <= high)):
        v[free] = lsq_linear(jacobian[:, free], -c, bounds=(low[free], high[free]),
                             method="bvls").x
    return v


def quadratic_step(hessian, gradient, jacobian, c, low,
                    high) -> tuple[Step, np.ndarray] | None:
    """min 1/2 d^T H d + g . d s.t. J d = J v, low <= d <= high, v from
    :func:`_reachable_step` (so J d = -c whenever the bounds allow): the primal active-set
    method from the feasible point v (Nocedal and Wright, Algorithm 16.3), on a handful of
    actuators, with each face's reduced Hessian floored (:func:`_floored`). Returns the
    step and c + J v (zero when the constraint can be met); None if the active set does
    not settle."""
    k = gradient.size
    null = null_space(jacobian)
    reduced = null.T @ hessian @ null
    if c.size <= k and _floored(reduced) is reduced:   # positive definite as it is
        # Mostly no bound is in the way: one KKT solve.
        kkt = np.block([[hessian, jacobian.T], [jacobian, np.zeros((c.size, c.size))]])
        try:
            solution = np.linalg.solve(kkt, -np.concatenate([gradient, c]))
        except np.linalg.LinAlgError:
            solution = np.full(k + c.size, np.nan)
        d = solution[:k]
        if np.all((d >= low) & (d <= high)):
            return Step(d, solution[k:], np.zeros(k, dtype=int)), \
                c + jacobian @ d
    d = _reachable_step(jacobian, c, low, high)
    span = np.where(np.isfinite(high - low), np.maximum(high - low, 1e-300), 1.0)
    at_low, at_high = d - low <= 1e-12 * span, high - d <= 1e-12 * span
    held = np.where(at_low, -1, np.where(at_high, 1, 0))
    d = np.where(held < 0, low, np.where(held > 0, high, d))
    minimized = False   # d minimizes the model on the working set's face
    for _ in range(5 * k + 10):
        free = held == 0
        model_gradient = hessian @ d + gradient
        if not minimized:
            step = np.zeros(k)
            null = null_space(jacobian[:, free])
            if null.shape[1]:
                reduced = _floored(null.T @ hessian[np.ix_(free, free)] @ null)
                step[free] = null @ np.linalg.solve(reduced, -null.T @ model_gradient[free])
            with np.errstate(divide="ignore", invalid="ignore"):
                room = np.where(step < 0, (low - d) / step,
                                np.where(step > 0, (high - d) / step, np.inf))
            room[~free] = np.inf
            blocking = int(np.argmin(room))
            alpha = min(1.0, float(room[blocking]))
            d = d + alpha * step
            if alpha < 1.0:
                held[blocking] = -1 if step[blocking] < 0 else 1
                d[blocking] = low[blocking] if step[blocking] < 0 else high[blocking]
            else:
                minimized = True
            continue
        nu = np.linalg.lstsq(jacobian[:, free].T, -model_gradient[free], rcond=None)[0] \
            if c.size and free.any() else np.zeros(c.size)
        beta = -(model_gradient + jacobian.T @ nu)
        beta[free] = 0.0
        # Held on a lower bound the model must rise inwards (beta <= 0), on an upper one
        # beta >= 0: release the worst wrong sign.
        wrong = np.where(held < 0, beta, np.where(held > 0, -beta, 0.0))
        wrong[low == high] = 0.0
        if np.max(wrong, initial=0.0) <= 1e-12 * max(float(np.max(np.abs(gradient))),
                                                     1e-300):
            return Step(d, nu, held), c + jacobian @ d
        held[int(np.argmax(wrong))] = 0
        minimized = False
    return None


def null_space(matrix: np.ndarray) -> np.ndarray:
    """An orthonormal basis (n, n - rank) of the null space of matrix (m, n)."""
    n = matrix.shape[1]
    if matrix.shape[0] == 0 or n == 0:
        return np.eye(n)
    _, singular, vt = np.linalg.svd(matrix)
    rank = int(np.sum(singular > 1e-12 * max(float(singular[0]), 1e-300)))
    return vt[rank:].T
