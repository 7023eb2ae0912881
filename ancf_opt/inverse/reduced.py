"""The reduced-space inverse problem: the moments are the only unknowns.

For moments m (n_act,) [N m] the equilibrium p(m), Q(p(m), m) = 0 (Eq. 38), comes from
the forward solver, started from the nearest known equilibrium p_a with the first-order
prediction p_a + dp/dm (m - m_a). Its derivative is exact by the implicit function
theorem, dp/dm = K^-1 dQ_ext/du du/dm, one banded solve with n_act right-hand sides
(:meth:`.ForwardSolver.load_sensitivity`). The objective is a sum of squares of

    r(m) = [ sqrt(w_tip) (r_tip(m) - r*_tip) / L,
             sqrt(w_shape / n_pos) (r_nodes(m) - r*_nodes) / L,
             sqrt(w_effort / n_act) m / m_scale ],

the full-space NLP's objective, minimized over the box of actuator bounds by a bounded
trust-region Gauss-Newton method (scipy's ``least_squares``, ``trf``) or by IPOPT on the
reduced NLP (the equilibrium as a callback, its Gauss-Newton Hessian J^T J).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import OptimizeResult, least_squares

from ..core.interrupts import solver_call
from .equilibria import Equilibrium, EquilibriumMap
from .problem import InverseProblem, Weights


@dataclass(frozen=True)
class ReducedOutcome:
    """How one reduced minimization ended.

    equilibrium: at the final moments (sensitivity included); success: the minimizer
    reported convergence; stationary: the projected gradient vanishes relative to
    |r| |J| (a first-order point within the bounds); iterations, evaluations: minimizer
    iterations and forward solves; active: -1 / +1 per actuator pressed against its
    lower / upper bound at the end, 0 otherwise.
    """

    equilibrium: Equilibrium
    success: bool
    stationary: bool
    status: str
    iterations: int
    evaluations: int
    active: np.ndarray
    tip_error_L: float


STATIONARITY = 1e-6
"""Largest |projected gradient| / (|r| |J|_F) of a stationary point."""


class ReducedObjective:
    """r(x) and J(x) in scaled moments x = m / m_scale, for one target and weights."""

    def __init__(self, problem: InverseProblem, target_coordinates: np.ndarray,
                 weights: Weights):
        self.problem = problem
        p_target = problem.model.free_coordinates(target_coordinates)
        rows = problem.position_rows
        tip_free = problem.tip_index >= 0
        self._tip_rows = problem.tip_index[tip_free]
        self._tip_target = problem.tip(target_coordinates)[tip_free]
        self._shape_rows = rows
        self._shape_target = p_target[rows]
        n_act = problem.actuation.count
        self._w_tip = np.sqrt(weights.tip)
        self._w_shape = np.sqrt(weights.shape / rows.size)
        self._w_effort = np.sqrt(weights.effort / n_act)

    def residuals(self, equilibrium: Equilibrium) -> np.ndarray:
        problem, length = self.problem, self.problem.length
        p = equilibrium.forward.free_coordinates
        return np.concatenate([
            self._w_tip * (p[self._tip_rows] - self._tip_target) / length,
            self._w_shape * (p[self._shape_rows] - self._shape_target) / length,
            self._w_effort * equilibrium.moments / problem.moment_scale])

    def jacobian(self, equilibrium: Equilibrium) -> np.ndarray:
        """dr/dx (n_r, n_act) from the equilibrium's sensitivity."""
        problem = self.problem
        s = equilibrium.sensitivity * (problem.moment_scale / problem.length)
        return np.vstack([self._w_tip * s[self._tip_rows], self._w_shape * s[self._shape_rows],
                          self._w_effort * np.eye(problem.actuation.count)])

    def tip_error_L(self, equilibrium: Equilibrium, target_tip: np.ndarray) -> float:
        tip = self.problem.tip(equilibrium.forward.nodal_coordinates)
        return float(np.linalg.norm(tip - target_tip) / self.problem.length)


class _Evaluations:
    """The equilibria a minimizer asked for, each continued from the last point whose
    sensitivity is known (the last accepted iterate)."""

    def __init__(self, equilibria: EquilibriumMap, start: Equilibrium, scale: float):
        self.equilibria = equilibria
        self.scale = scale
        self.anchor = equilibria.with_sensitivity(start)
        self.known = {self.anchor.moments.tobytes(): self.anchor}

    def at(self, x: np.ndarray) -> Equilibrium | None:
        moments = np.asarray(x, dtype=float) * self.scale
        key = moments.tobytes()
        if key not in self.known:
            self.known = {self.anchor.moments.tobytes(): self.anchor}
            self.known[key] = self.equilibria.at(moments, self.anchor)
        equilibrium = self.known[key]
        return equilibrium if equilibrium.forward.converged else None

    def with_sensitivity(self, x: np.ndarray) -> Equilibrium:
        equilibrium = self.at(x)
        if equilibrium is None:
            # The forward solve failed at x (a minimizer can end on a rejected trial;
            # among obstacles a contact change can stop a solve): the last accepted
            # iterate is the best equilibrium known.
            return self.anchor
        self.anchor = self.equilibria.with_sensitivity(equilibrium)
        self.known[self.anchor.moments.tobytes()] = self.anchor
        return self.anchor


BOUND_PROXIMITY = 1e-4
"""Distance to a bound, relative to the bound interval, within which a moment that the
objective presses outwards counts as pressed against it (and is put on it)."""


def _pressed(x, lower, upper, gradient, reach: float = BOUND_PROXIMITY) -> np.ndarray:
    """-1 / +1 where x_i is within ``reach`` (relative to the bound interval) of its
    lower / upper bound and the gradient g = J^T r pushes it outwards, 0 elsewhere."""
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    at_lower = (x - lower <= reach * span) & (gradient > 0)
    at_upper = (upper - x <= reach * span) & (gradient < 0)
    return np.where(at_lower, -1, np.where(at_upper, 1, 0))


def _on_bounds(x, lower, upper, pressed) -> np.ndarray:
    """x with the pressed components put on their bounds."""
    return np.where(pressed < 0, lower, np.where(pressed > 0, upper, x))


POLISH_SWEEPS = 3
"""Times the trust region is restarted with the moments it pressed against a bound
held there."""

EXACT_SUBPROBLEM = 30
"""Most moments for which the trust-region subproblem is solved exactly (SVD); beyond,
by LSMR iterations."""

SNAP_REACH = 1e-2
"""Largest distance to a bound, relative to the bound interval, from which a moment
pressed outwards is tried on the bound."""


def _snapped(x, lower, upper, gradient, cost, reaches=(SNAP_REACH, BOUND_PROXIMITY)):
    """x with the moments that the gradient presses against a bound within the first of
    ``reaches`` (relative to the bound interval) put on it, if that does not raise the
    cost (else with those within the next reach, the last one unconditionally); None if
    nothing moves."""
    current = cost(x)
    for reach in reaches:
        trial = _on_bounds(x, lower, upper, _pressed(x, lower, upper, gradient, reach))
        if np.array_equal(trial, x):
            continue
        trial_cost = cost(trial)
        if trial_cost <= current * (1 + 1e-12) or reach == reaches[-1]:
            return trial if np.isfinite(trial_cost) else None
    return None


def _end_point(evaluations: "_Evaluations", objective: ReducedObjective, x, lb, ub):
    """(equilibrium with sensitivity, pressed bounds, stationary) at a minimizer's end
    point x, with the pressed moments put on their bounds when that still solves."""
    equilibrium = evaluations.with_sensitivity(x)
    gradient = objective.jacobian(equilibrium).T @ objective.residuals(equilibrium)
    active = _pressed(x, lb, ub, gradient)
    snapped = _on_bounds(x, lb, ub, active)
    if not np.array_equal(snapped, x) and evaluations.at(snapped) is not None:
        equilibrium = evaluations.with_sensitivity(snapped)
    stationary = _stationary(active, objective.residuals(equilibrium),
                             objective.jacobian(equilibrium))
    return equilibrium, active, stationary


def _stationary(active, residuals, jacobian) -> bool:
    """The projected gradient (g without the pressed components) vanishes relative to
    |r| |J|_F: a first-order point of min |r|^2 within the bounds."""
    gradient = jacobian.T @ residuals
    # Frobenius norm: a scale, and an SVD of J would cost more than the forward solve.
    size = float(np.linalg.norm(residuals) * np.linalg.norm(jacobian)) or 1.0
    projected = np.where(active != 0, 0.0, gradient)
    return bool(np.max(np.abs(projected), initial=0.0) <= STATIONARITY * size)


def minimize_trust_region(equilibria: EquilibriumMap, objective: ReducedObjective,
                          start: Equilibrium, lower: np.ndarray, upper: np.ndarray,
                          target_tip: np.ndarray, max_iterations: int,
                          tolerance: float) -> ReducedOutcome:
    """Bounded Gauss-Newton trust region (``least_squares``, ``trf``) from ``start``.

    The trust region keeps its iterates strictly inside the box and approaches a bound
    only slowly; so the moments it leaves pressed against a bound are put on it and the
    others are minimized once more with those held, which makes "at a bound" exact and
    the end point a first-order point of the bounded problem."""
    scale = equilibria.problem.moment_scale
    evaluations = _Evaluations(equilibria, start, scale)
    before = equilibria.evaluations
    n_r = objective.residuals(evaluations.anchor).size

    def fun(x):
        equilibrium = evaluations.at(x)
        # A failed forward solve is a rejected step: the trust region shrinks.
        return np.full(n_r, np.nan) if equilibrium is None else objective.residuals(equilibrium)

    def jac(x):
        return objective.jacobian(evaluations.with_sensitivity(x))

    def gradient(x):
        equilibrium = evaluations.with_sensitivity(x)
        return objective.jacobian(equilibrium).T @ objective.residuals(equilibrium)

    def cost(x):
        r = fun(x)
        return float(r @ r) if np.all(np.isfinite(r)) else np.inf

    lb, ub = lower / scale, upper / scale
    x = np.clip(start.moments / scale, lb, ub)
    free = lb < ub   # an actuator whose bounds are equal is held at that value
    iterations, messages, success = 0, [], True
    for sweep in range(POLISH_SWEEPS + 1 if free.any() else 0):
        # The first sweeps get a share of the budget: near a bound the trust region
        # creeps, and putting the pressed moments on their bounds ends that.
        remaining = max_iterations - iterations
        if remaining < 1:
            break
        budget = remaining if sweep == POLISH_SWEEPS else max(1, remaining // 4)
        solution = _least_squares(fun, jac, x, free, lb, ub, tolerance, budget)
        x = solution.x
        iterations += solution.nfev
        messages.append(solution.message)
        success = solution.status > 0
        snapped = _snapped(x, lb, ub, gradient(x), cost)
        if snapped is None:
            if solution.status > 0:
                break
            continue
        x = snapped
        free = (x > lb) & (x < ub)
        if not free.any():
            break
    final, active, stationary = _end_point(evaluations, objective, x, lb, ub)
    if not stationary and free.any() and objective.tip_error_L(final, target_tip) > \
            equilibria.problem.settings.tip_tolerance:
        # scipy's gradient test is absolute: actuators that barely move the tip (a
        # vanishing bound) meet it anywhere in the box, so a missed target can end at no
        # first-order point. The cost is then nearly linear in them: a projected-gradient
        # step onto the bounds, then the others minimized with those held. Only for a
        # missed target, whose verdict needs the stationary point: on every target it
        # cost 75 % of a warm tendon-robot target.
        snapped = _snapped(x, lb, ub, gradient(x), cost, (1.0, SNAP_REACH, BOUND_PROXIMITY))
        if snapped is not None:
            x, free = snapped, (snapped > lb) & (snapped < ub)
            if free.any() and max_iterations > iterations:
                solution = _least_squares(fun, jac, x, free, lb, ub, tolerance,
                                          max_iterations - iterations)
                x, iterations = solution.x, iterations + solution.nfev
                messages.append(solution.message)
            final, active, stationary = _end_point(evaluations, objective, x, lb, ub)
    return ReducedOutcome(final, success, stationary,
                          "trust region: " + "; then with the pressed bounds held: ".join(
                              messages), iterations,
                          equilibria.evaluations - before, active,
                          objective.tip_error_L(final, target_tip))


def _least_squares(fun, jac, x, free, lb, ub, tolerance, max_nfev):
    """``least_squares`` over x[free] with the other components held at their values;
    the returned solution's x is the whole vector."""
    def embed(y):
        full = x.copy()
        full[free] = y
        return full

    start_finite: list[bool] = []

    def residuals(y):
        r = fun(embed(y))
        if not start_finite:
            start_finite.append(bool(np.all(np.isfinite(r))))
        return r

    try:
        solution = least_squares(residuals, x[free],
                                 jac=lambda y: jac(embed(y))[:, free],
                                 bounds=(lb[free], ub[free]), method="trf",
                                 # the exact subproblem takes an SVD of J per iteration:
                                 # cheap for the few moments it is meant for, not for many
                                 tr_solver="exact" if free.sum() <= EXACT_SUBPROBLEM
                                 else "lsmr",
                                 ftol=tolerance, xtol=tolerance, gtol=tolerance,
                                 max_nfev=max_nfev)
    except ValueError:
        if start_finite != [False]:
            raise
        # trf starts strictly inside the box: from moments on a bound it moves them in by
        # a relative 1e-10, and the forward solve can fail there (among obstacles, a
        # contact changing). The start stands, the attempt ends unconverged.
        return OptimizeResult(x=x, nfev=1, status=0,
                              message="no trust-region step: the forward solve failed at "
                                      "the start moved strictly inside the bounds")
    solution.x = embed(solution.x)
    solution.message = TERMINATION.get(solution.status, solution.message)
    return solution


TERMINATION = {
    -1: "improper input to the trust region",
    0: "the evaluation budget (inverse.max_iterations) ran out",
    1: "first-order optimal (projected gradient below inverse.tolerance)",
    2: "the cost stopped falling (relative change below inverse.tolerance)",
    3: "the steps stopped moving the actuation (relative step below inverse.tolerance)",
    4: "the cost stopped falling and the steps stopped moving the actuation",
}
"""The trust region's ends in words (scipy ``least_squares`` status codes)."""


def minimize_ipopt(equilibria: EquilibriumMap, objective: ReducedObjective,
                   start: Equilibrium, lower: np.ndarray, upper: np.ndarray,
                   target_tip: np.ndarray, max_iterations: int,
                   tolerance: float) -> ReducedOutcome:
    """IPOPT on the reduced NLP min |r(x)|^2 over the bounds: the objective, its gradient
    2 J^T r and the Gauss-Newton Hessian 2 J^T J come from the equilibrium map through
    callbacks (the equilibrium is not a CasADi expression, so these are built per
    solve; they are cheap, the forward solves are the cost)."""
    scale = equilibria.problem.moment_scale
    evaluations = _Evaluations(equilibria, start, scale)
    before = equilibria.evaluations
    n_x = start.moments.size
    n_r = objective.residuals(evaluations.anchor).size

    def residuals(x):
        equilibrium = evaluations.at(x)
        return np.full(n_r, np.nan) if equilibrium is None else objective.residuals(equilibrium)

    def gauss_newton(x):
        equilibrium = evaluations.with_sensitivity(x)
        jacobian = objective.jacobian(equilibrium)
        return jacobian, objective.residuals(equilibrium)

    x_sym = ca.MX.sym("x", n_x)
    cost = _CostCallback("reduced_cost", n_x, residuals, gauss_newton)
    solver = ca.nlpsol("reduced_inverse_statics", "ipopt", {"x": x_sym, "f": cost(x_sym)}, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.max_iter": max_iterations, "ipopt.tol": tolerance,
        "ipopt.bound_relax_factor": 0.0, "ipopt.hessian_approximation": "exact"})
    lb, ub = lower / scale, upper / scale
    with solver_call():
        solution = solver(x0=np.clip(start.moments / scale, lb, ub), lbx=lb, ubx=ub)
    stats = solver.stats()
    # IPOPT's interior point leaves bound-pressed moments a barrier distance inside.
    final, active, stationary = _end_point(evaluations, objective,
                                           np.array(solution["x"]).ravel(), lb, ub)
    return ReducedOutcome(final, bool(stats["success"]), stationary,
                          f"IPOPT (reduced): {stats['return_status']}",
                          int(stats["iter_count"]), equilibria.evaluations - before, active,
                          objective.tip_error_L(final, target_tip))


class _CostCallback(ca.Callback):
    """f(x) = |r(x)|^2 (order 0), its gradient 2 J^T r (order 1) and the Gauss-Newton
    Hessian 2 J^T J (order 2). A CasADi Jacobian function takes the nominal inputs, then
    the nominal outputs, and returns d(output)/d(input) for every pair."""

    def __init__(self, name, n_x, residuals, gauss_newton, order: int = 0):
        ca.Callback.__init__(self)
        self._n_x, self._residuals, self._gauss_newton = n_x, residuals, gauss_newton
        self._order = order
        self._derivative = None
        self.construct(name, {})

    def get_n_in(self): return self._order + 1
    def get_n_out(self): return 1 if self._order < 2 else 2

    def get_sparsity_in(self, i):
        return [ca.Sparsity.dense(self._n_x), ca.Sparsity.dense(1, 1),
                ca.Sparsity.dense(1, self._n_x)][i]

    def get_sparsity_out(self, i):
        if self._order == 0:
            return ca.Sparsity.dense(1, 1)
        if self._order == 1:
            return ca.Sparsity.dense(1, self._n_x)
        return ca.Sparsity.dense(self._n_x, self._n_x) if i == 0 else \
            ca.Sparsity(self._n_x, 1)

    def eval(self, arg):
        x = np.array(arg[0]).ravel()
        if self._order == 0:
            r = self._residuals(x)
            return [ca.DM(float(r @ r))]
        jacobian, r = self._gauss_newton(x)
        if self._order == 1:
            return [ca.DM(2.0 * (jacobian.T @ r)).T]
        return [ca.DM(2.0 * jacobian.T @ jacobian), ca.DM(self._n_x, 1)]

    def has_jacobian(self): return self._order < 2

    def get_jacobian(self, name, inames, onames, opts):
        # Kept on self: CasADi holds only a reference, the Python object must live on.
        self._derivative = _CostCallback(name, self._n_x, self._residuals,
                                         self._gauss_newton, self._order + 1)
        return self._derivative
