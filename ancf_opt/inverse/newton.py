"""Inverse statics by Newton's method on the optimality conditions (``method = "newton"``).

In scaled actuator values x = m / m_scale (n_act,) the problem is

    min  f(x) = w_shape mean_i |r_i(x) - r*_i|^2 / L^2 + w_effort mean(x^2)
    s.t. c(x) = (r_tip(x) - r*_tip) / L = 0,     lower <= m_scale x <= upper,

with p(x) the equilibrium of Eq. 38 (a converged forward solve at every iterate, so every
iterate is checked): the tip target is a constraint, and the shape and effort terms, as the
scene's weights define them, choose among the actuations that reach it. Each iteration
solves the quadratic model

    min 1/2 d^T H d + grad f . d    s.t.   c + J d = 0,   lower <= m_scale (x + d) <= upper,

with J = dc/dx = C S / L (S = dp/dx, C the tip rows) and H the exact Hessian of the
Lagrangian f + nu . c:

    H = 2 w_shape/n_pos S_P^T S_P / L^2 + 2 w_effort/n_act I + d^2 (g . p)/dx^2,
    g = grad_p f + C^T nu / L,

the last term by one adjoint solve and the element and load Hessians
(:mod:`..curvature`). The bounds are an active set on the few actuators; an l1 merit
function with backtracking and one second-order correction guards each step; a reduced
Hessian that is not positive definite on the constraints' null space is shifted (only far
from a solution: at one the exact Hessian is used and convergence is quadratic).

A target the linearized constraint cannot meet within the bounds ends the iteration as
``infeasible``; that, a stall or a failed line search is a miss, which the solver hands
to the reduced method and then to the closest-point problem (:mod:`.solver`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from ..curvature import EquilibriumDerivatives
from .problem import InverseProblem, Weights
from .equilibria import Equilibrium, EquilibriumMap

ARMIJO = 1e-4
"""Fraction of the merit function's predicted decrease a step must achieve."""

BACKTRACKS = 12
"""Halvings of a step before the line search gives up."""

STALL_ITERATIONS = 8
"""Iterations within which the best optimality residual must halve; else Newton stops
(a target at the edge of the workspace, where the tip constraint's Jacobian loses rank,
can make the merit function's steps tiny) and the solver goes on as for a miss."""

STALLED = 1e-3
"""A step whose linearized tip violation |c + J d| is within this fraction of |c| cannot
approach the target: the iterate is a stationary point of the violation within the
bounds, which the closest-point problem then decides."""

EXACT_BELOW = 1e3
"""Factor on the tolerance below which the iterates' derivatives come from the exact
tangent at the equilibrium, not from the LU of the forward solve's last Newton iterate
(within its step tolerance: a 1e-8 relative difference in the gradient)."""

CURVATURE_FLOOR = 1e-10
"""Smallest eigenvalue of the reduced Hessian on the constraints' null space, relative
to its largest, below which the Hessian is shifted to keep the step a descent."""


@dataclass(frozen=True)
class NewtonOutcome:
    """One Newton solve.

    equilibrium: the last iterate (moments [N m or N], its forward solve and dp/dm);
    converged: the scaled first-order residual and |c| are at or below the tolerance;
    infeasible: the linearized tip constraint cannot be met within the bounds;
    history: the optimality residual of :func:`_first_order` at each iterate [-]."""

    equilibrium: Equilibrium
    converged: bool
    infeasible: bool
    status: str
    iterations: int
    evaluations: int
    history: tuple[float, ...]


@dataclass(frozen=True)
class _Point:
    """An iterate: x, its equilibrium (with dp/dm), derivatives, c (n_c,), J (n_c, n_act),
    f, grad f (n_act,), grad_p f (n_free,) and whether the derivatives are from the
    tangent at the equilibrium itself."""

    x: np.ndarray
    equilibrium: Equilibrium
    derivatives: EquilibriumDerivatives
    c: np.ndarray
    jacobian: np.ndarray
    f: float
    gradient: np.ndarray
    coordinate_gradient: np.ndarray
    exact: bool


@dataclass(frozen=True)
class _Step:
    """The quadratic model's solution: step d (n_act,), tip multipliers nu (n_c,) and the
    actuators held on a bound (-1 lower, +1 upper, 0 free)."""

    d: np.ndarray
    nu: np.ndarray
    held: np.ndarray


class NewtonTimes:
    """Cumulative wall time [s] of a Newton solver's parts: forward solves are the
    equilibrium map's; ``derivatives`` (tangent, LU, dp/dx), ``curvature`` (adjoint and
    element and load Hessians), ``step`` (quadratic model and active set)."""

    def __init__(self) -> None:
        self.derivatives = self.curvature = self.step = 0.0


class NewtonSolver:
    """The SQP iteration on one equilibrium map; ``solve`` one target from a start."""

    def __init__(self, problem: InverseProblem, equilibria: EquilibriumMap):
        self.problem = problem
        self.equilibria = equilibria
        self.times = NewtonTimes()
        self._directions = problem.moment_directions * problem.moment_scale

    def solve(self, target_coordinates: np.ndarray, weights: Weights, start: Equilibrium,
              lower: np.ndarray, upper: np.ndarray) -> NewtonOutcome:
        """Newton from the equilibrium ``start`` (moved into the bounds first) for one
        target (full coordinates; its tip is the constraint), within [lower, upper]."""
        problem, settings = self.problem, self.problem.settings
        scale = problem.moment_scale
        lb, ub = lower / scale, upper / scale
        objective = _Objective(problem, target_coordinates, weights)
        before = self.equilibria.evaluations
        x = np.clip(start.moments / scale, lb, ub)
        if not np.array_equal(x * scale, start.moments):
            start = self.equilibria.at(x * scale, start)
        if not start.forward.converged:
            return self._outcome(start, False, False, "the start's forward solve failed",
                                 0, before, [])
        point = self._point(objective, x, start, exact=False)
        penalty, history, status, step = 0.0, [], "", None
        for iteration in range(settings.max_iterations + 1):
            # The first-order test needs gradients only: a converged iterate costs no
            # Hessian.
            residual, nu = _first_order(point, lb, ub)
            if residual <= EXACT_BELOW * settings.kkt_tolerance and not point.exact:
                # Near the solution the derivatives at the equilibrium itself decide.
                point = self._point(objective, point.x, point.equilibrium, exact=True)
                residual, nu = _first_order(point, lb, ub)
            history.append(residual)
            if len(history) > STALL_ITERATIONS and min(history[-STALL_ITERATIONS:]) > \
                    0.5 * min(history[:-STALL_ITERATIONS]):
                status = (f"stalled: the residual fell less than half in "
                          f"{STALL_ITERATIONS} iterations (at iteration {iteration})")
                break
            if residual <= settings.kkt_tolerance:
                return self._outcome(point.equilibrium, True, False,
                                     f"converged in {iteration} iterations", iteration,
                                     before, history)
            if iteration == settings.max_iterations:
                status = f"iteration limit ({settings.max_iterations}) reached"
                break
            if step is not None:
                nu = step.nu   # the quadratic model's multipliers: Newton's in (x, nu)
            hessian = self._hessian(objective, point, nu)
            if not (np.all(np.isfinite(hessian)) and np.all(np.isfinite(nu))):
                # Multipliers that blow up where the tip constraint's Jacobian loses rank.
                status = f"non-finite Hessian or multipliers at iteration {iteration}"
                break
            started = time.perf_counter()
            quadratic = _quadratic_step(hessian, point.gradient, point.jacobian, point.c,
                                        lb - point.x, ub - point.x)
            self.times.step += time.perf_counter() - started
            if quadratic is None:
                status = f"the actuators' active set did not settle at iteration {iteration}"
                break
            step, violation = quadratic
            if np.linalg.norm(violation) >= (1.0 - STALLED) * np.linalg.norm(point.c) > 0:
                return self._outcome(point.equilibrium, False, True,
                                     "the linearized tip constraint cannot come closer "
                                     "within the bounds", iteration, before, history)
            penalty = max(penalty, 1.5 * float(np.max(np.abs(step.nu), initial=0.0)))
            accepted = self._line_search(objective, point, step, penalty, lb, ub)
            if accepted is None:
                status = f"line search failed at iteration {iteration}"
                break
            point = accepted
        return self._outcome(point.equilibrium, False, False, status, len(history) - 1,
                             before, history)

    def optimality(self, target_coordinates: np.ndarray, weights: Weights, actuation,
                   forward, lower: np.ndarray, upper: np.ndarray) -> float:
        """The first-order residual (:func:`_first_order`) of actuator values (n_act,)
        with their converged forward solve, from the exact tangent there."""
        scale = self.problem.moment_scale
        point = self._point(_Objective(self.problem, target_coordinates, weights),
                            np.asarray(actuation) / scale, Equilibrium(actuation, forward),
                            exact=True)
        return _first_order(point, lower / scale, upper / scale)[0]

    def _point(self, objective: "_Objective", x: np.ndarray, equilibrium: Equilibrium,
               exact: bool) -> _Point:
        """An iterate; ``exact``: its derivatives from the tangent at the equilibrium,
        else from the forward solve's last LU where it kept one."""
        started = time.perf_counter()
        derivatives = self.equilibria.forward.derivatives(
            equilibrium.forward, self._directions, reuse_factorization=not exact)
        self.times.derivatives += time.perf_counter() - started
        s = derivatives.sensitivity
        equilibrium = Equilibrium(equilibrium.moments, equilibrium.forward,
                                  s / self.problem.moment_scale)
        p = equilibrium.forward.free_coordinates
        f, coordinate_gradient = objective.value(p, x)
        return _Point(x, equilibrium, derivatives, objective.constraint(p),
                      s[objective.tip_rows] / objective.length, f,
                      s.T @ coordinate_gradient + objective.effort_gradient(x),
                      coordinate_gradient, exact)

    def _hessian(self, objective: "_Objective", point: _Point, nu: np.ndarray) -> np.ndarray:
        """The exact Hessian of f + nu . c at the point (n_act, n_act)."""
        started = time.perf_counter()
        g = point.coordinate_gradient.copy()
        g[objective.tip_rows] += nu / objective.length
        curvature = point.derivatives.second_derivative(g)
        self.times.curvature += time.perf_counter() - started
        s_shape = point.derivatives.sensitivity[objective.shape_rows]
        return (2.0 * objective.shape_weight * s_shape.T @ s_shape + curvature
                + 2.0 * objective.effort_weight * np.eye(point.x.size))

    def _line_search(self, objective, point: _Point, step: _Step, penalty: float, lb,
                     ub) -> _Point | None:
        """Backtracking on the l1 merit f + penalty |c|_1 from ``point`` along the step,
        with one second-order correction of the full step (the tip constraint's
        curvature can reject a full step that Newton's convergence needs)."""
        violation = float(np.sum(np.abs(point.c)))
        merit = point.f + penalty * violation
        # The directional derivative of the merit function along a step that takes the
        # linearized violation from |c|_1 to |c + J d|_1.
        slope = float(point.gradient @ step.d) - penalty * (
            violation - float(np.sum(np.abs(point.c + point.jacobian @ step.d))))
        alpha = 1.0
        for trial_number in range(BACKTRACKS):
            trial = self._trial(objective, point, np.clip(point.x + alpha * step.d, lb, ub))
            if trial is not None:
                trial_merit = trial.f + penalty * float(np.sum(np.abs(trial.c)))
                if trial_merit <= merit + ARMIJO * alpha * min(slope, 0.0):
                    return trial
                if trial_number == 0:
                    corrected = self._corrected(objective, point, trial, step, lb, ub)
                    if corrected is not None and corrected.f + penalty * float(
                            np.sum(np.abs(corrected.c))) <= merit + ARMIJO * min(slope, 0.0):
                        return corrected
            alpha *= 0.5
        return None

    def _corrected(self, objective, point: _Point, trial: _Point, step: _Step, lb,
                   ub) -> _Point | None:
        """The full step plus the least-norm correction of the free actuators that
        removes the trial's constraint violation to first order."""
        free = step.held == 0
        if not free.any():
            return None
        correction = np.zeros(point.x.size)
        correction[free] = -np.linalg.lstsq(point.jacobian[:, free], trial.c, rcond=None)[0]
        return self._trial(objective, point, np.clip(point.x + step.d + correction, lb, ub))

    def _trial(self, objective, point: _Point, x: np.ndarray) -> _Point | None:
        equilibrium = self.equilibria.near(x * self.problem.moment_scale, point.equilibrium)
        if not equilibrium.forward.converged:
            return None
        return self._point(objective, x, equilibrium, point.exact)

    def _outcome(self, equilibrium, converged, infeasible, status, iterations, before,
                 history) -> NewtonOutcome:
        return NewtonOutcome(equilibrium, converged, infeasible, "Newton: " + status,
                             iterations, self.equilibria.evaluations - before,
                             tuple(history))


class _Objective:
    """f, grad f and c of one target: the tip rows' constraint and the scene's shape and
    effort weights (the tip weight is not used: the tip is a constraint)."""

    def __init__(self, problem: InverseProblem, target_coordinates: np.ndarray,
                 weights: Weights):
        self.length = problem.length
        tip_free = problem.tip_index >= 0
        self.tip_rows = problem.tip_index[tip_free]
        self.tip_target = problem.tip(target_coordinates)[tip_free]
        self.shape_rows = problem.position_rows
        self.shape_target = problem.model.free_coordinates(target_coordinates)[self.shape_rows]
        self.shape_weight = weights.shape / self.shape_rows.size / self.length**2
        self.effort_weight = weights.effort / problem.actuation.count
        self.n_free = problem.model.n_free

    def value(self, p: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray]:
        """f and grad_p f (n_free,) at coordinates p and scaled actuation x."""
        distance = p[self.shape_rows] - self.shape_target
        gradient = np.zeros(self.n_free)
        gradient[self.shape_rows] = 2.0 * self.shape_weight * distance
        return (float(self.shape_weight * distance @ distance
                      + self.effort_weight * x @ x), gradient)

    def effort_gradient(self, x: np.ndarray) -> np.ndarray:
        return 2.0 * self.effort_weight * x

    def constraint(self, p: np.ndarray) -> np.ndarray:
        return (p[self.tip_rows] - self.tip_target) / self.length


def _first_order(point: _Point, lb, ub) -> tuple[float, np.ndarray]:
    """(residual, nu): the first-order optimality residual at the point with least-squares
    multipliers nu of grad f + J^T nu + beta = 0 (beta on the actuators that sit on a
    bound), max(|grad f + J^T nu|_inf over the free actuators / its largest term, the
    wrong-signed part of beta / the same, |c|_inf): zero exactly at a KKT point."""
    held = np.where(point.x <= lb, -1, np.where(point.x >= ub, 1, 0))
    free = held == 0
    nu = np.zeros(point.c.size)
    if free.any() and point.c.size:
        nu = np.linalg.lstsq(point.jacobian[:, free].T, -point.gradient[free], rcond=None)[0]
    lagrangian = point.gradient + point.jacobian.T @ nu
    size = max(float(np.max(np.abs(point.gradient))),
               float(np.max(np.abs(point.jacobian.T @ nu), initial=0.0)), 1e-300)
    # On a lower bound the Lagrangian's gradient must be >= 0, on an upper one <= 0.
    wrong = np.where(held < 0, -lagrangian, np.where(held > 0, lagrangian, 0.0))
    wrong[lb == ub] = 0.0
    stationarity = max(float(np.max(np.abs(np.where(free, lagrangian, 0.0)))),
                       float(np.max(wrong, initial=0.0))) / size
    return max(stationarity, float(np.max(np.abs(point.c), initial=0.0))), nu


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


def _quadratic_step(hessian, gradient, jacobian, c, low,
                    high) -> tuple[_Step, np.ndarray] | None:
    """min 1/2 d^T H d + g . d s.t. J d = J v, low <= d <= high, v from
    :func:`_reachable_step` (so J d = -c whenever the bounds allow): the primal active-set
    method from the feasible point v (Nocedal and Wright, Algorithm 16.3), on a handful of
    actuators, with each face's reduced Hessian floored (:func:`_floored`). Returns the
    step and c + J v (zero when the constraint can be met); None if the active set does
    not settle."""
    k = gradient.size
    null = _null_space(jacobian)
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
            return _Step(d, solution[k:], np.zeros(k, dtype=int)), \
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
            null = _null_space(jacobian[:, free])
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
            return _Step(d, nu, held), c + jacobian @ d
        held[int(np.argmax(wrong))] = 0
        minimized = False
    return None


def _null_space(matrix: np.ndarray) -> np.ndarray:
    """An orthonormal basis (n, n - rank) of the null space of matrix (m, n)."""
    n = matrix.shape[1]
    if matrix.shape[0] == 0 or n == 0:
        return np.eye(n)
    _, singular, vt = np.linalg.svd(matrix)
    rank = int(np.sum(singular > 1e-12 * max(float(singular[0]), 1e-300)))
    return vt[rank:].T
