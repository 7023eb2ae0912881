"""Newton's iterates on one equilibrium map (:mod:`.newton`): an iterate with its
derivatives, the exact Hessian of the Lagrangian there, the quadratic model's step, a
trial point, the first-order optimality residual, and the closest-point problem's
second-order test (a descent down negative curvature, where a stationary point is a
saddle)."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..statics.curvature import EquilibriumDerivatives
from ..statics.forward import ForwardResult
from .equilibria import Equilibrium, EquilibriumMap
from .objective import NewtonObjective
from .problem import InverseProblem
from .quadratic import Step, quadratic_step

ARMIJO = 1e-4
"""Fraction of the merit function's predicted decrease a step must achieve."""

BACKTRACKS = 12
"""Halvings of a step before the line search gives up."""

SADDLE_ESCAPES = 3
"""Closest point: stationary points left down a direction of negative curvature before
Newton ends at the next one regardless."""

TIP_RANK = 1e-8
"""A direction of the tip constraint whose singular value of J is below this fraction of
the largest is one the actuation cannot move the tip in (out of the plane of moments
that all bend one plane, whatever that plane's orientation): its row is left out of the
step and the multipliers, where its near-zero singular value would blow them up; its
violation still counts."""

NEGATIVE_CURVATURE = 1e-6
"""Closest point: an eigenvalue of the exact Hessian on the free actuators below minus
this fraction of its largest magnitude is a direction of negative curvature (a saddle,
not a closest point)."""


@dataclass(frozen=True)
class Iterate:
    """An iterate: x, its equilibrium (with dp/dm), derivatives, c (n_c,), J (n_c, n_act),
    f, grad f (n_act,), grad_p f (n_free,), whether the derivatives are from the tangent
    at the equilibrium itself, and an orthonormal basis (n_c, k) of the tip directions
    the actuation moves (:func:`tip_basis`): the step's tip rows are c and J in it."""

    x: np.ndarray
    equilibrium: Equilibrium
    derivatives: EquilibriumDerivatives
    c: np.ndarray
    jacobian: np.ndarray
    f: float
    gradient: np.ndarray
    coordinate_gradient: np.ndarray
    exact: bool
    gradient_scale: float = 0.0
    """max over the actuators of |dp/dx|^T |grad_p f| + |grad of the effort|: the size of
    grad f's terms."""
    verge: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    """Rows that keep contacts on their verge in this step: the constraints (n,), values
    (n,) and derivatives (n, n_act), from
    :meth:`..contact.derivatives.ContactDerivatives.rows`."""
    basis: np.ndarray | None = None
    """(n_c, k) from :func:`tip_basis` (:meth:`Iterates.at` always sets it)."""

    @property
    def tip_count(self) -> int:
        """The step's tip rows k: the directions in :attr:`basis`."""
        return self.basis.shape[1]

    @property
    def constraints(self) -> tuple[np.ndarray, np.ndarray]:
        """(values, Jacobian) of the step's equality constraints: the tip's in its basis
        (k rows), then the verge rows."""
        c, jacobian = self.basis.T @ self.c, self.basis.T @ self.jacobian
        if self.verge is None:
            return c, jacobian
        return (np.concatenate([c, self.verge[1]]), np.vstack([jacobian, self.verge[2]]))

    def multipliers(self, nu: np.ndarray) -> np.ndarray:
        """The multipliers of the tip constraint's n_c rows, then the verge rows', from
        those of the step's rows (the tip's k in the basis first)."""
        return np.concatenate([self.basis @ nu[:self.tip_count], nu[self.tip_count:]])


def tip_basis(jacobian: np.ndarray) -> np.ndarray:
    """(n_c, k) orthonormal basis of J's range (n_c, n_act): its left singular vectors
    of singular value above :data:`TIP_RANK` of the largest. Rotation-invariant: a robot
    turned in space has the turned basis, where a test on the tip's axes would not."""
    if not jacobian.size:
        return np.zeros((jacobian.shape[0], 0))
    u, sigma, _ = np.linalg.svd(jacobian, full_matrices=False)
    return u[:, sigma > TIP_RANK * max(float(sigma[0]), 1e-300)]


class NewtonTimes:
    """Cumulative wall time [s] of a Newton solver's parts: forward solves are the
    equilibrium map's; ``derivatives`` (tangent, LU, dp/dx), ``curvature`` (adjoint and
    element and load Hessians), ``step`` (quadratic model and active set)."""

    def __init__(self) -> None:
        self.derivatives = self.curvature = self.step = 0.0


class Iterates:
    """The iterates of Newton's method on one equilibrium map, timed in ``times``."""

    def __init__(self, problem: InverseProblem, equilibria: EquilibriumMap,
                 times: NewtonTimes):
        self.problem = problem
        self.equilibria = equilibria
        self.times = times
        self._directions = problem.moment_directions * problem.moment_scale

    def at(self, objective: NewtonObjective, x: np.ndarray, equilibrium: Equilibrium,
           exact: bool, hold: np.ndarray | None = None) -> Iterate:
        """An iterate; ``exact``: its derivatives from the tangent at the equilibrium,
        else from the forward solve's last LU where it kept one; ``hold``: among
        obstacles, the contacts held (:meth:`..contact.ContactSolver.derivatives`), else
        the touching ones."""
        started = time.perf_counter()
        derivatives = self.equilibria.forward.derivatives(
            equilibrium.forward, self._directions, reuse_factorization=not exact, hold=hold)
        self.times.derivatives += time.perf_counter() - started
        s = derivatives.sensitivity
        equilibrium = Equilibrium(equilibrium.moments, equilibrium.forward,
                                  s / self.problem.moment_scale)
        p = equilibrium.forward.free_coordinates
        f, coordinate_gradient = objective.value(p, x)
        effort = objective.effort_gradient(x)
        jacobian = s[objective.tip_rows] / objective.length
        return Iterate(x, equilibrium, derivatives, objective.constraint(p), jacobian, f,
                       s.T @ coordinate_gradient + effort, coordinate_gradient, exact,
                       float(np.max(np.abs(s.T) @ np.abs(coordinate_gradient)
                                    + np.abs(effort))), basis=tip_basis(jacobian))

    def hessian(self, objective: NewtonObjective, point: Iterate,
                nu: np.ndarray) -> np.ndarray:
        """The exact Hessian of f + nu . c at the point (n_act, n_act): nu the tip's
        multipliers (n_c,), or the tip's and the verge rows'."""
        started = time.perf_counter()
        g = point.coordinate_gradient.copy()
        g[objective.tip_rows] += nu[:point.c.size] / objective.length
        if point.verge is None or nu.size == point.c.size:
            curvature = point.derivatives.second_derivative(g)
        else:
            curvature = point.derivatives.rows_curvature(point.verge[0],
                                                         nu[point.c.size:], g)
        self.times.curvature += time.perf_counter() - started
        return objective.gauss_newton(point.derivatives.sensitivity) + curvature

    def model_step(self, objective: NewtonObjective, point: Iterate, nu: np.ndarray, lb,
                   ub) -> tuple[Step, np.ndarray] | str:
        """The quadratic model's step at the point (:func:`.quadratic.quadratic_step`) on
        the step's rows (:attr:`Iterate.constraints`) with the exact Hessian for
        multipliers nu (:meth:`hessian`), its multipliers those of the tip's n_c rows and
        the verge rows (:meth:`Iterate.multipliers`), and c + J d on the step's rows; or
        why there is none."""
        hessian = self.hessian(objective, point, nu)
        if not (np.all(np.isfinite(hessian)) and np.all(np.isfinite(nu))):
            # Multipliers that blow up where the tip constraint's Jacobian loses rank.
            return "non-finite Hessian or multipliers"
        started = time.perf_counter()
        c, jacobian = point.constraints
        quadratic = quadratic_step(hessian, point.gradient, jacobian, c, lb - point.x,
                                   ub - point.x)
        self.times.step += time.perf_counter() - started
        if quadratic is None:
            return "the actuators' active set did not settle"
        step, violation = quadratic
        return Step(step.d, point.multipliers(step.nu), step.held), violation

    def trial(self, objective: NewtonObjective, point: Iterate,
              x: np.ndarray) -> Iterate | ForwardResult:
        """The iterate at x, continued from the point; where its forward solve fails,
        that solve (its load factor is how far it got from the point's actuation)."""
        equilibrium = self.equilibria.near(x * self.problem.moment_scale, point.equilibrium)
        if not equilibrium.forward.converged:
            return equilibrium.forward
        return self.at(objective, x, equilibrium, point.exact)

    def descent(self, objective: NewtonObjective, point: Iterate, lb,
                ub) -> Iterate | None:
        """From a first-order point of the closest-point problem, the iterate down its
        direction of most negative curvature on the free actuators (the exact Hessian's
        eigenvector, the sign that descends), halving from a step of 1 in scaled
        actuation; None where the curvature is not negative beyond round-off or no
        such step lowers f: then the point is a closest point."""
        exact = point if point.exact else self.at(objective, point.x, point.equilibrium,
                                                  exact=True)
        free = (exact.x > lb) & (exact.x < ub)
        if not free.any():
            return None
        hessian = self.hessian(objective, exact, np.zeros(0))[np.ix_(free, free)]
        values, vectors = np.linalg.eigh(0.5 * (hessian + hessian.T))
        if not values[0] < -NEGATIVE_CURVATURE * max(float(np.max(np.abs(values))), 1e-300):
            return None
        direction = np.zeros(exact.x.size)
        direction[free] = vectors[:, 0]
        sign = -1.0 if exact.gradient @ direction > 0 else 1.0
        for signed in (sign * direction, -sign * direction):
            alpha = 1.0
            for _ in range(BACKTRACKS):
                trial = self.trial(objective, exact, np.clip(exact.x + alpha * signed,
                                                             lb, ub))
                if isinstance(trial, Iterate) and trial.f < exact.f + \
                        0.5 * ARMIJO * values[0] * alpha**2:
                    return trial
                alpha *= 0.5
        return None


def first_order(point: Iterate, lb, ub) -> tuple[float, np.ndarray]:
    """(residual, nu): the first-order optimality residual at the point with least-squares
    multipliers nu of grad f + J^T nu + beta = 0 (beta on the actuators that sit on a
    bound), max(|grad f + J^T nu|_inf over the free actuators / its largest term, the
    wrong-signed part of beta / the same, |c|_inf): zero exactly at a KKT point. c and J
    are the tip's in the point's basis and any verge rows (:attr:`Iterate.constraints`);
    nu the tip's (n_c,); |c|_inf is the whole tip violation's."""
    c, jacobian = point.constraints
    held = np.where(point.x <= lb, -1, np.where(point.x >= ub, 1, 0))
    free = held == 0
    nu = np.zeros(c.size)
    if free.any() and c.size:
        nu = np.linalg.lstsq(jacobian[:, free].T, -point.gradient[free], rcond=None)[0]
    lagrangian = point.gradient + jacobian.T @ nu
    size = max(float(np.max(np.abs(point.gradient))),
               float(np.max(np.abs(jacobian.T @ nu), initial=0.0)), 1e-300)
    if not point.c.size:
        # No tip constraint (the closest point): grad f itself vanishes there, so its
        # scale is that of its terms, |dp/dx|^T |grad_p f|.
        size = max(size, point.gradient_scale)
    # On a lower bound the Lagrangian's gradient must be >= 0, on an upper one <= 0.
    wrong = np.where(held < 0, -lagrangian, np.where(held > 0, lagrangian, 0.0))
    wrong[lb == ub] = 0.0
    stationarity = max(float(np.max(np.abs(np.where(free, lagrangian, 0.0)))),
                       float(np.max(wrong, initial=0.0))) / size
    violation = np.concatenate([point.c, c[point.tip_count:]])
    return max(stationarity, float(np.max(np.abs(violation), initial=0.0))), \
        point.multipliers(nu)[:point.c.size]
