"""The contact step's linear complementarity problem: the forces lambda >= 0 with
w = S lambda + q >= 0 and lambda . w = 0, S symmetric positive semidefinite, i.e. the
bound-constrained quadratic program min 1/2 lambda^T S lambda + q^T lambda, lambda >= 0.

Solved by the Lawson-Hanson active-set method (the NNLS algorithm with S and q in place
of A^T A and -A^T b): a force enters where w < 0 most, the free forces solve their
equalities S_FF lambda_F = -q_F, and a step that would turn one negative stops there
and frees it. S is singular where more candidates touch than the robot's coordinates can
hold apart (a rod lying along a surface, several candidates per element): then the
forces are not unique, and the method solves S + delta diag(S) with delta =
REGULARIZATION instead, which picks one split and moves each gap k by delta S_kk
lambda_k (1e-12 of the displacement its own force makes there).
"""
from __future__ import annotations

import numpy as np

REGULARIZATION = 1e-12
"""delta of the regularized problem S + delta diag(S)."""


def nonnegative_quadratic(schur: np.ndarray, q: np.ndarray,
                          tolerance: float) -> np.ndarray | None:
    """lambda (c,) >= 0 with S lambda + q >= -tolerance and lambda (S lambda + q) = 0
    for S ``schur`` (c, c) [m/N] and q (c,) [m]; None when S is not positive
    semidefinite (the tangent was not positive definite)."""
    size = q.size
    if size == 0:
        return np.zeros(0)
    diagonal = np.diag(schur)
    if not np.all(diagonal > 0):
        return None
    regularized = schur + REGULARIZATION * np.diag(diagonal)
    forces = np.zeros(size)
    free = np.zeros(size, dtype=bool)
    for _ in range(3 * size + 10):
        slack = regularized @ forces + q
        entering = ~free & (slack < -tolerance)
        if not entering.any():
            return forces
        free[np.flatnonzero(entering)[np.argmin(slack[entering])]] = True
        while True:
            trial = np.zeros(size)
            index = np.flatnonzero(free)
            try:
                trial[index] = np.linalg.solve(regularized[np.ix_(index, index)], -q[index])
            except np.linalg.LinAlgError:
                return None
            if np.all(trial[index] > 0):
                forces = trial
                break
            falling = np.flatnonzero(free & (trial <= 0))
            ratios = forces[falling] / (forces[falling] - trial[falling])
            forces = forces + np.min(ratios) * (trial - forces)
            # The force that reached zero leaves by index: rounding can leave it at +1e-17.
            free[falling[np.argmin(ratios)]] = False
            free &= forces > 0
            forces[~free] = 0.0
            if not free.any():
                break
    return None
