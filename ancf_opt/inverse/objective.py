"""The objective and constraint of one Newton solve (:mod:`.newton`): f, its gradients and
Gauss-Newton part in the scaled actuation x, and the tip constraint c."""
from __future__ import annotations

import numpy as np

from .problem import InverseProblem, Weights


class NewtonObjective:
    """f, grad f and c of one target: the tip rows' constraint and the scene's shape and
    effort weights (the tip weight is not used: the tip is a constraint); or, for the
    ``closest`` point, no constraint and the tip's squared distance in f."""

    def __init__(self, problem: InverseProblem, target_coordinates: np.ndarray,
                 weights: Weights, closest: bool = False):
        self.length = problem.length
        tip_free = problem.tip_index >= 0
        tip_rows = problem.tip_index[tip_free]
        tip_target = problem.tip(target_coordinates)[tip_free]
        shape_rows = problem.position_rows
        # Squared terms of f: (rows of p, their target, weight).
        self.squares = [(shape_rows,
                         problem.model.free_coordinates(target_coordinates)[shape_rows],
                         weights.shape / shape_rows.size / self.length**2)]
        self.tip_rows, self.tip_target = tip_rows[:0], tip_target[:0]
        if closest:
            self.squares.append((tip_rows, tip_target, weights.tip / self.length**2))
        else:
            self.tip_rows, self.tip_target = tip_rows, tip_target
        self.effort_weight = weights.effort / problem.actuation.count
        self.n_free = problem.model.n_free

    def value(self, p: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray]:
        """f and grad_p f (n_free,) at coordinates p and scaled actuation x."""
        f, gradient = float(self.effort_weight * x @ x), np.zeros(self.n_free)
        for rows, target, weight in self.squares:
            distance = p[rows] - target
            gradient[rows] += 2.0 * weight * distance
            f += float(weight * distance @ distance)
        return f, gradient

    def gauss_newton(self, sensitivity: np.ndarray) -> np.ndarray:
        """The squared terms' and the effort's share of the Hessian (n_act, n_act), for
        dp/dx ``sensitivity`` (n_free, n_act)."""
        out = 2.0 * self.effort_weight * np.eye(sensitivity.shape[1])
        for rows, _, weight in self.squares:
            out += 2.0 * weight * sensitivity[rows].T @ sensitivity[rows]
        return out

    def effort_gradient(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * self.effort_weight * x

    def constraint(self, p: np.ndarray) -> np.ndarray:
        return (p[self.tip_rows] - self.tip_target) / self.length
