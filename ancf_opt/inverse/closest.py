"""The closest-point problem that decides a missed target (:mod:`.solver`):
min |tip(m) - target|^2 / L^2 within the bounds. A stationary end point whose tip is out
of tolerance makes the target ``unreachable`` with that closest tip as its certificate;
none, ``failed`` (:func:`.verdict.verdict`).

Starts: the best answer the method found, the zero-actuation equilibrium, the previous
answer where those found no stationary point, and, where forward samples were given
(:meth:`ClosestPoint.add_samples`) and the one nearest the target is nearer than the
closest point found from those, that sample (a stationary point is one of its branch of
equilibria: among obstacles one actuation has equilibria on either side of an
obstacle). A stationary point with a direction of negative curvature on the free
actuators is a saddle, no certificate: the search goes on down that direction. With
``newton`` each start is minimized by Newton first (:mod:`.newton` with the tip's
distance as its objective: a contact on its verge is held there as a constraint of the
step, so a closest point at a kink of the equilibrium map is decided, where the trust
region's one Jacobian stalls), else, or where Newton does not converge, by the reduced
method's trust region.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .equilibria import Equilibrium, EquilibriumMap
from .iterate import SADDLE_ESCAPES
from .newton import NewtonSolver
from .problem import InverseProblem, Method, Weights
from .reduced import ReducedOutcome
from .verdict import Attempt, Target


def tip_error(problem: InverseProblem, equilibrium: Equilibrium, target: Target) -> float:
    """|tip - target| / L [-] of an equilibrium."""
    tip = problem.tip(equilibrium.forward.nodal_coordinates)
    return float(np.linalg.norm(tip - target.tip) / problem.length)


def reaches(problem: InverseProblem, equilibrium: Equilibrium, target: Target) -> bool:
    """The equilibrium converged with its tip within the tip tolerance of the target."""
    return equilibrium.forward.converged and \
        tip_error(problem, equilibrium, target) <= problem.settings.tip_tolerance


CERTIFICATE_SLACK = 1e-3
"""A stationary closest point certifies a target unreachable where its tip is within
this fraction of the tip tolerance (1e-7 L by default) of the nearest tip any start
found."""


class ClosestPoint:
    """The closest-point decisions of one inverse solver: ``newton`` gives its Newton
    solver, ``reduced`` minimizes (target, start, weights, lower, upper) by the reduced
    method, ``zero_start`` (lower, upper) the zero-actuation equilibrium."""

    def __init__(self, problem: InverseProblem, equilibria: EquilibriumMap,
                 newton: Callable[[], NewtonSolver], reduced: Callable[..., ReducedOutcome],
                 zero_start: Callable[[np.ndarray, np.ndarray], Equilibrium]):
        self.problem = problem
        self.equilibria = equilibria
        self._newton, self._reduced, self._zero_start = newton, reduced, zero_start
        self._samples: list[Equilibrium] = []

    def decide(self, target: Target, attempt: Attempt, lower: np.ndarray,
               upper: np.ndarray, method: Method,
               anchor: Equilibrium | None = None) -> Attempt:
        """The attempt with the closest point found from every start: the attempt's,
        the zero-actuation equilibrium, the previous answer ``anchor`` (a warm start the
        method left; only where those two found no stationary point) and the nearest
        forward sample. The nearest end point counts (both minimizers only descend, so
        it is never farther than the attempt's), unless it is no stationary point and a
        stationary one lies within :data:`CERTIFICATE_SLACK` of it: that one is the
        certificate (a closest point on a contact's kink is certified from some starts
        and only approached from others)."""
        weights = self.problem.settings.weights.tip_only
        starts = [(False, lambda: self._zero_start(lower, upper))]
        if attempt.equilibrium.forward.converged:
            starts.insert(0, (False, lambda: self.equilibria.inside(attempt.equilibrium,
                                                                   lower, upper)))
        if anchor is not None and anchor.forward is not attempt.equilibrium.forward:
            starts.append((True, lambda: self.equilibria.inside(anchor, lower, upper)))
        outcomes: list[ReducedOutcome] = []
        for only_uncertified, make_start in starts:
            nearest = min(outcomes, key=lambda o: o.tip_error_L, default=None)
            if only_uncertified and nearest is not None and nearest.stationary:
                break   # the previous answer only where the others found no certificate
            start = make_start()
            if not start.forward.converged:
                continue
            outcomes.append(self._from(target, start, weights, lower, upper, method))
            if reaches(self.problem, outcomes[-1].equilibrium, target):
                break
        nearest = min(outcomes, key=lambda o: o.tip_error_L, default=None)
        sample = self._nearest_sample(target, lower, upper)
        if sample is not None and (nearest is None or tip_error(self.problem, sample, target)
                                   < nearest.tip_error_L):
            outcome = self._from(target, sample, weights, lower, upper, method)
            outcomes.append(dataclasses.replace(outcome, status=f"{outcome.status} (from "
                                                f"the nearest forward sample)"))
        if not outcomes:
            return attempt
        best = min(outcomes, key=lambda o: o.tip_error_L)
        slack = CERTIFICATE_SLACK * self.problem.settings.tip_tolerance
        certified = [o for o in outcomes if o.stationary
                     and o.tip_error_L <= best.tip_error_L + slack]
        if not best.stationary and certified:
            best = min(certified, key=lambda o: o.tip_error_L)
        return Attempt(best.equilibrium, f"{attempt.status}; closest point: {best.status}",
                       attempt.success, attempt.iterations + best.iterations, None, best)

    def add_samples(self, actuations: np.ndarray) -> int:
        """Forward-solve actuator values (n, n_act) [N m or N] from the straight robot and
        keep the converged equilibria as starts (see the module); returns how many
        converged."""
        actuations = np.atleast_2d(np.asarray(actuations, dtype=float))
        if actuations.shape[1:] != (self.problem.actuation.count,):
            raise ValueError(f"actuations: need {self.problem.actuation.count} columns, got "
                             f"shape {actuations.shape}")
        solved = [self.equilibria.at(m, None) for m in actuations]
        self._samples += [e for e in solved if e.forward.converged]
        return sum(e.forward.converged for e in solved)

    def _from(self, target: Target, start: Equilibrium, weights: Weights, lower, upper,
              method: Method) -> ReducedOutcome:
        if method == "newton":
            outcome = self._by_newton(target, start, weights, lower, upper)
            if isinstance(outcome, ReducedOutcome):
                return outcome
            status, last = outcome
            if last.forward.converged and (reaches(self.problem, last, target) or tip_error(
                    self.problem, last, target) < tip_error(self.problem, start, target)):
                # Newton's last iterate is the nearer start (a target reached where the
                # closest points form a manifold: its scaled residual cannot fall).
                start = self.equilibria.with_sensitivity(last)
        reduced = self._second_order(target, self._reduced(target, start, weights, lower,
                                                           upper), weights, lower, upper)
        if method != "newton":
            return reduced
        # Why Newton did not settle it is the user's clue where the trust region stalls.
        return dataclasses.replace(reduced, status=f"{status}; then {reduced.status}")

    def _second_order(self, target: Target, outcome: ReducedOutcome, weights: Weights,
                      lower, upper) -> ReducedOutcome:
        """The trust region's stationary point tested for a direction of negative
        curvature (Gauss-Newton cannot see one: the straight robot is stationary for a
        target on its axis), minimized again down it where there is one."""
        for escape in range(SADDLE_ESCAPES):
            if not outcome.stationary or reaches(self.problem, outcome.equilibrium, target):
                return outcome
            lower_point = self._newton().descent(target.coordinates, weights,
                                                 outcome.equilibrium, lower, upper)
            if lower_point is None:
                return outcome
            again = self._reduced(target, self.equilibria.with_sensitivity(lower_point),
                                  weights, lower, upper)
            outcome = dataclasses.replace(
                again, status=f"{outcome.status}; a saddle point: then {again.status}",
                iterations=outcome.iterations + again.iterations,
                evaluations=outcome.evaluations + again.evaluations)
        return dataclasses.replace(outcome, stationary=False, status=f"{outcome.status}; "
                                   f"still a saddle point after {SADDLE_ESCAPES} descents")

    def _by_newton(self, target: Target, start: Equilibrium, weights: Weights, lower,
                   upper) -> ReducedOutcome | tuple[str, Equilibrium]:
        """Newton's closest point as a stationary outcome; its status and last iterate
        where it does not converge."""
        outcome = self._newton().solve(target.coordinates, weights, start, lower, upper,
                                       closest=True)
        if not outcome.converged:
            return outcome.status, outcome.equilibrium
        equilibrium = self.equilibria.with_sensitivity(outcome.equilibrium)
        moments = equilibrium.moments
        active = np.where(moments <= lower, -1, np.where(moments >= upper, 1, 0))
        return ReducedOutcome(equilibrium, True, True, outcome.status, outcome.iterations,
                              outcome.evaluations, active,
                              tip_error(self.problem, equilibrium, target))

    def _nearest_sample(self, target: Target, lower, upper) -> Equilibrium | None:
        inside = [e for e in self._samples
                  if np.all(e.moments >= lower) and np.all(e.moments <= upper)]
        if not inside:
            return None
        return self.equilibria.with_sensitivity(
            min(inside, key=lambda e: tip_error(self.problem, e, target)))
