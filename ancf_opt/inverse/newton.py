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
on (:mod:`.solver`) to the closest-point problem (:mod:`.closest`), itself solved by this
iteration with the tip's distance in f and no constraint (``closest``).

Among obstacles p(x) holds the touching contacts (:mod:`..contact.derivatives`), and a
step that would take a held force below zero, or close an open contact on its verge, is
decided at that kink of the map (:meth:`NewtonSolver._verge`); a trial whose forward
solve stops part of the way (the equilibria end: a fold, a robot slipping off an
obstacle) is retried short of where it stopped.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..statics.forward import ForwardResult
from .problem import InverseProblem, Weights
from .equilibria import Equilibrium, EquilibriumMap
from .iterate import (ARMIJO, BACKTRACKS, SADDLE_ESCAPES, Iterate, Iterates, NewtonTimes,
                      first_order)
from .objective import NewtonObjective
from .quadratic import Step

STALL_ITERATIONS = 8
"""Iterations within which the best optimality residual must halve; else Newton stops
(a target at the edge of the workspace, where the tip constraint's Jacobian loses rank,
can make the merit function's steps tiny) and the solver goes on as for a miss."""

STALLED = 1e-3
"""A step whose linearized tip violation |c + J d| is within this fraction of |c| cannot
approach the target: the iterate is a stationary point of the violation within the
bounds, which the closest-point problem then decides."""

FOLD_BACKTRACK = 0.9
"""Where a trial's forward solve stops at a fraction s of the way, the next trial goes
this fraction of s of the step."""

EXACT_BELOW = 1e3
"""Factor on the tolerance below which the iterates' derivatives come from the exact
tangent at the equilibrium, not from the LU of the forward solve's last Newton iterate
(within its step tolerance: a 1e-8 relative difference in the gradient)."""


@dataclass(frozen=True)
class NewtonOutcome:
    """One Newton solve.

    equilibrium: the last iterate (moments [N m or N], its forward solve and dp/dm);
    converged: the scaled first-order residual and |c| are at or below the tolerance;
    infeasible: the linearized tip constraint cannot be met within the bounds;
    history: the optimality residual of :func:`.iterate.first_order` at each iterate [-]."""

    equilibrium: Equilibrium
    converged: bool
    infeasible: bool
    status: str
    iterations: int
    evaluations: int
    history: tuple[float, ...]


class NewtonSolver:
    """The SQP iteration on one equilibrium map; ``solve`` one target from a start."""

    def __init__(self, problem: InverseProblem, equilibria: EquilibriumMap):
        self.problem = problem
        self.equilibria = equilibria
        self.times = NewtonTimes()
        self.iterates = Iterates(problem, equilibria, self.times)

    def solve(self, target_coordinates: np.ndarray, weights: Weights, start: Equilibrium,
              lower: np.ndarray, upper: np.ndarray, closest: bool = False) -> NewtonOutcome:
        """Newton from the equilibrium ``start`` (moved into the bounds first) for one
        target (full coordinates; its tip is the constraint), within [lower, upper];
        ``closest``: the closest-point problem instead, min f with the tip's squared
        distance in f (``weights.tip``) and no constraint."""
        problem, settings = self.problem, self.problem.settings
        scale = problem.moment_scale
        lb, ub = lower / scale, upper / scale
        objective = NewtonObjective(problem, target_coordinates, weights, closest)
        before = self.equilibria.evaluations
        x = np.clip(start.moments / scale, lb, ub)
        if not np.array_equal(x * scale, start.moments):
            start = self.equilibria.at(x * scale, start)
        if not start.forward.converged:
            return self._outcome(start, False, False, "the start's forward solve failed",
                                 0, before, [])
        point = self.iterates.at(objective, x, start, exact=False)
        penalty, history, status, step, folded_before = 0.0, [], "", None, ""
        escapes, stall_from = 0, 0
        for iteration in range(settings.max_iterations + 1):
            # The first-order test needs gradients only: a converged iterate costs no
            # Hessian.
            residual, nu = first_order(point, lb, ub)
            if residual <= EXACT_BELOW * settings.kkt_tolerance and not point.exact:
                # Near the solution the derivatives at the equilibrium itself decide.
                point = self.iterates.at(objective, point.x, point.equilibrium, exact=True)
                residual, nu = first_order(point, lb, ub)
            history.append(residual)
            recent = history[stall_from:]
            if len(recent) > STALL_ITERATIONS and min(recent[-STALL_ITERATIONS:]) > \
                    0.5 * min(recent[:-STALL_ITERATIONS]):
                status = (f"stalled: the residual fell less than half in "
                          f"{STALL_ITERATIONS} iterations (at iteration {iteration})")
                break
            if residual <= settings.kkt_tolerance:
                escaped = self.iterates.descent(objective, point, lb, ub) if closest and \
                    escapes < SADDLE_ESCAPES else None
                if escaped is None:
                    return self._outcome(point.equilibrium, True, False,
                                         f"converged in {iteration} iterations"
                                         + (f" (after {escapes} saddle point"
                                            f"{'s' if escapes > 1 else ''})"
                                            if escapes else ""),
                                         iteration, before, history)
                # A stationary point with a direction of negative curvature (a straight
                # robot for a target on its axis) is a saddle, no closest point.
                point, escapes, stall_from = escaped, escapes + 1, len(history)
                step = None
                continue
            if iteration == settings.max_iterations:
                status = f"iteration limit ({settings.max_iterations}) reached"
                break
            if step is not None:
                # The quadratic model's multipliers: Newton's in (x, nu).
                nu = step.nu[:point.c.size]
            solved = self.iterates.model_step(objective, point, nu, lb, ub)
            if isinstance(solved, str):
                status = f"{solved} at iteration {iteration}"
                break
            step, violation = solved
            if problem.obstacles:
                point, step, violation = self._verge(objective, point, nu, step, violation,
                                                     lb, ub)
                if point.verge is not None:
                    # On a kink of the equilibrium map its rows are the point's
                    # constraints too: first-order optimal where the step stays there.
                    history[-1] = first_order(point, lb, ub)[0]
                    if history[-1] <= settings.kkt_tolerance:
                        return self._outcome(point.equilibrium, True, False,
                                             f"converged in {iteration} iterations, with a "
                                             f"contact on its verge", iteration, before,
                                             history)
            # The whole tip's violation, its directions outside the basis too.
            tip_violation = point.c + point.jacobian @ step.d
            if np.linalg.norm(tip_violation) >= (1.0 - STALLED) * np.linalg.norm(point.c) > 0:
                return self._outcome(point.equilibrium, False, True,
                                     "the linearized tip constraint cannot come closer "
                                     "within the bounds", iteration, before, history)
            penalty = max(penalty, 1.5 * float(np.max(np.abs(step.nu[:point.c.size]),
                                                      initial=0.0)))
            accepted, folded = self._line_search(objective, point, step, penalty, lb, ub)
            if accepted is None:
                status = f"line search failed at iteration {iteration}"
                break
            if folded and folded_before:
                # Twice the branch of equilibria ended on the way: the target lies beyond
                # it, and tiny steps along its end would follow.
                status = (f"the forward solves stopped part of the way in iterations "
                          f"{iteration - 1} and {iteration} (the equilibria end there: a "
                          f"fold, or an unstable contact; {folded})")
                point = accepted
                break
            point, folded_before = accepted, folded
        return self._outcome(point.equilibrium, False, False, status, len(history) - 1,
                             before, history)

    def descent(self, target_coordinates: np.ndarray, weights: Weights,
                equilibrium: Equilibrium, lower: np.ndarray,
                upper: np.ndarray) -> Equilibrium | None:
        """The closest-point problem's second-order test at a converged equilibrium
        (actuation [N m or N] with its forward solve): a lower equilibrium down a
        direction of negative curvature (:meth:`_descent`), or None where there is none
        (the point is a closest point, not a saddle)."""
        scale = self.problem.moment_scale
        objective = NewtonObjective(self.problem, target_coordinates, weights, closest=True)
        point = self.iterates.at(objective, equilibrium.moments / scale, equilibrium,
                                 exact=True)
        lower_point = self.iterates.descent(objective, point, lower / scale, upper / scale)
        return None if lower_point is None else lower_point.equilibrium

    def objective(self, target_coordinates: np.ndarray, weights: Weights,
                  equilibrium: Equilibrium) -> float:
        """The shape and effort terms f [-] at an equilibrium (the tip a constraint)."""
        objective = NewtonObjective(self.problem, target_coordinates, weights)
        return objective.value(equilibrium.forward.free_coordinates,
                               equilibrium.moments / self.problem.moment_scale)[0]

    def optimality(self, target_coordinates: np.ndarray, weights: Weights, actuation,
                   forward, lower: np.ndarray, upper: np.ndarray) -> float:
        """The first-order residual (:func:`.iterate.first_order`) of actuator values (n_act,)
        with their converged forward solve, from the exact tangent there."""
        scale = self.problem.moment_scale
        point = self.iterates.at(NewtonObjective(self.problem, target_coordinates, weights),
                            np.asarray(actuation) / scale, Equilibrium(actuation, forward),
                            exact=True)
        return first_order(point, lower / scale, upper / scale)[0]

    def _verge(self, objective: "NewtonObjective", point: Iterate, nu: np.ndarray, step: Step,
               violation: np.ndarray, lb, ub) -> tuple[Iterate, Step, np.ndarray]:
        """Among obstacles, the step where it crosses a contact's side
        (:meth:`..contact.derivatives.ContactDerivatives.crossing`): the contacts on
        their verge are taken on their other side (released, or held); one that the step
        crosses on both sides, or from a force not on its verge, is held on its verge
        to first order, a row of the quadratic model (the kink of the equilibrium map is
        a constraint of the step). Returns the point with the derivatives of the side
        the step is on, the step and c + J d."""
        crossing, on_verge = point.derivatives.crossing(step.d)
        if not crossing.size:
            return point, step, violation
        kinks = crossing
        if on_verge.any():
            hold = point.derivatives.hold
            hold[crossing[on_verge]] ^= True
            flipped = self.iterates.at(objective, point.x, point.equilibrium, point.exact,
                                       hold)
            solved = self.iterates.model_step(objective, flipped, nu, lb, ub)
            if isinstance(solved, str):
                return point, step, violation
            again, _ = flipped.derivatives.crossing(solved[0].d)
            kinks = np.concatenate([np.intersect1d(again, crossing[on_verge]),
                                    crossing[~on_verge]])
            if not kinks.size:
                return (flipped,) + solved
            point = flipped
        point = dataclasses.replace(point, verge=(kinks,) + point.derivatives.rows(kinks))
        solved = self.iterates.model_step(objective, point, nu, lb, ub)
        if not isinstance(solved, str):
            # Again with the rows' own curvature, by their multipliers: Newton's rate
            # along the kink.
            solved = self.iterates.model_step(objective, point, solved[0].nu, lb, ub)
        if isinstance(solved, str):
            return dataclasses.replace(point, verge=None), step, violation
        return (point,) + solved

    def _line_search(self, objective, point: Iterate, step: Step, penalty: float, lb,
                     ub) -> tuple[Iterate | None, str]:
        """Backtracking on the l1 merit f + penalty |c|_1 from ``point`` along the step,
        with one second-order correction of the full step (the tip constraint's
        curvature can reject a full step that Newton's convergence needs). A trial whose
        forward solve stopped at a fraction s of the way (an equilibrium branch that
        ends: a fold, a robot slipping off an obstacle) is followed by one at 0.9 s of
        it. Returns the accepted point (None if none) and, where a forward solve stopped,
        the last such solve's status."""
        violation = float(np.sum(np.abs(point.c)))
        merit = point.f + penalty * violation
        # The directional derivative of the merit function along a step that takes the
        # linearized violation from |c|_1 to |c + J d|_1.
        slope = float(point.gradient @ step.d) - penalty * (
            violation - float(np.sum(np.abs(point.c + point.jacobian @ step.d))))
        alpha, folded = 1.0, ""
        for trial_number in range(BACKTRACKS):
            trial = self.iterates.trial(objective, point,
                                        np.clip(point.x + alpha * step.d, lb, ub))
            if not isinstance(trial, Iterate):
                folded = trial.status
                alpha *= min(0.5, FOLD_BACKTRACK * trial.load_factor)
                continue
            trial_merit = trial.f + penalty * float(np.sum(np.abs(trial.c)))
            if trial_merit <= merit + ARMIJO * alpha * min(slope, 0.0):
                return trial, folded
            if trial_number == 0:
                corrected = self._corrected(objective, point, trial, step, lb, ub)
                if isinstance(corrected, Iterate) and corrected.f + penalty * float(
                        np.sum(np.abs(corrected.c))) <= merit + ARMIJO * min(slope, 0.0):
                    return corrected, folded
            alpha *= 0.5
        return None, folded

    def _corrected(self, objective, point: Iterate, trial: Iterate, step: Step, lb,
                   ub) -> Iterate | ForwardResult | None:
        """The full step plus the least-norm correction of the free actuators that
        removes the trial's constraint violation to first order (as :meth:`_trial`)."""
        free = step.held == 0
        if not free.any():
            return None
        correction = np.zeros(point.x.size)
        correction[free] = -np.linalg.lstsq(point.basis.T @ point.jacobian[:, free],
                                            point.basis.T @ trial.c, rcond=None)[0]
        return self.iterates.trial(objective, point,
                                   np.clip(point.x + step.d + correction, lb, ub))

    def _outcome(self, equilibrium, converged, infeasible, status, iterations, before,
                 history) -> NewtonOutcome:
        return NewtonOutcome(equilibrium, converged, infeasible, "Newton: " + status,
                             iterations, self.equilibria.evaluations - before,
                             tuple(history))


