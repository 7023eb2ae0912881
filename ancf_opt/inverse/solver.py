"""The inverse solver: made once from an :class:`.InverseProblem`, it solves any number of
targets under any actuator bounds, by Newton, the reduced method, the full-space NLP or
the ISM.

``newton`` (default)
    The tip as a constraint, SQP in the actuator values with the exact Hessian
    (:mod:`.newton`), from the previous result (warm), then, if that misses
    (``retry_cold``) or there is none, from the zero-actuation equilibrium. Where it
    misses, the reduced method's attempt follows from the same starts and, if still
    missed, the closest-point decision, exactly as for ``reduced``; a target reached
    that way is solved once more by Newton from there.
``reduced``
    The moments are the unknowns and every objective evaluation is a forward solve
    (:mod:`.reduced`). Starts: the previous target's moments (warm), then, if that misses
    (``retry_cold``) or there is no previous target, the zero-moment equilibrium. Each
    start is minimized with the scene's weights and, when its tip error exceeds
    ``refine_tip_above`` L, again with the shape and effort weights times
    ``refine_factor``. The final equilibrium is itself a converged forward solve: it is
    the check.
``nlp``
    IPOPT over coordinates and moments (:mod:`.nlp`). A warm solve starts from an
    equilibrium: one bounded Gauss-Newton step of the reduced problem from the previous
    moments towards the new target, forward-solved. A cold solve continues from the
    zero-moment equilibrium through intermediate tips ``continuation_step`` L apart.
    Its moments are checked by a forward solve.
``ism``
    The paper's least squares (Eq. 67), checked by a forward solve; no bounds.

A target not reached by ``newton``, ``reduced`` or ``nlp`` is decided by the bounded closest-point
problem min |tip(m) - target|^2 (reduced, tip term only) from the best moments found
and from the zero-moment start: if it converges to a stationary point whose tip is out
of tolerance, the target is ``unreachable`` and the result holds that closest point;
otherwise ``failed``. Outcomes and statuses: :mod:`.result`.
"""
from __future__ import annotations

import time
from functools import cached_property
from typing import Callable

import numpy as np

from ..core.arguments import instance_of
from ..contact import forward_solver
from ..targets.shape import TargetShape
from .closest import ClosestPoint, reaches, tip_error
from .full_space import FullSpaceMethod
from .newton import NewtonSolver
from .nlp import FullSpaceNlp, InverseStaticsModel
from .problem import METHODS, WITH_CONTACT, ActuatorBounds, InverseProblem, Method, Weights
from .equilibria import Equilibrium, EquilibriumMap
from .reduced import (ReducedObjective, ReducedOutcome, minimize_ipopt,
                      minimize_trust_region)
from .result import InverseResult
from .second_start import second_start, wandered
from .verdict import (Attempt, Target, checked_bounds, checked_target, previous_equilibrium,
                      verdict)


class InverseSolver:
    """Made once from an :class:`InverseProblem`; ``solve`` a target, ``trajectory`` many.
    Only what the chosen methods need is built: the IPOPT instance of the full-space
    NLP and the ISM's function on first use."""

    def __init__(self, problem: InverseProblem):
        self.problem = instance_of(problem, InverseProblem, "problem")
        self.forward = forward_solver(problem.model, problem.forward, problem.obstacles,
                                      problem.discs)
        self.equilibria = EquilibriumMap(problem, self.forward)
        self._zero_moment: dict[bytes, Equilibrium] = {}
        self.closest = ClosestPoint(problem, self.equilibria, lambda: self.newton,
                                    self._reduced, self._zero_moment_start)
        self._minimize = minimize_trust_region \
            if problem.settings.reduced_solver == "trust-region" else minimize_ipopt

    @cached_property
    def full_space(self) -> FullSpaceMethod:
        return FullSpaceMethod(self.problem, self.equilibria, self._zero_moment_start)

    @property
    def nlp(self) -> FullSpaceNlp:
        """The IPOPT instance of the full-space NLP (built on first use)."""
        return self.full_space.nlp

    @cached_property
    def newton(self) -> NewtonSolver:
        return NewtonSolver(self.problem, self.equilibria)

    @cached_property
    def ism(self) -> InverseStaticsModel:
        return InverseStaticsModel(self.problem)

    # -- one target ---------------------------------------------------------------------
    def solve(self, target: TargetShape, previous: InverseResult | None = None,
              bounds: ActuatorBounds | None = None,
              method: Method | None = None) -> InverseResult:
        """Moments [N m] for one target shape within ``bounds`` (default: the actuation's),
        warm-started from ``previous`` (a result of this solver) when given."""
        method = method or self.problem.settings.method
        if method not in METHODS:
            raise ValueError(f"method: choose {', '.join(METHODS)}, got {method!r}")
        if self.problem.obstacles and method not in WITH_CONTACT:
            raise ValueError(f"method: {method!r} does not handle obstacles; choose "
                             f"{' or '.join(WITH_CONTACT)}")
        checked = checked_target(self.problem, target)
        bounds = checked_bounds(self.problem, bounds)
        lower, upper = bounds.arrays
        anchor = previous_equilibrium(self.problem, previous)
        evaluations = self.equilibria.evaluations
        start = time.perf_counter()
        if method == "ism" and checked.no_shape is not None:
            # The ISM makes a shape an equilibrium; a tip alone gives it nothing to solve.
            attempt = Attempt(self._zero_moment_start(lower, upper), f"no target shape for "
                              f"the least squares (Eq. 67): {checked.no_shape}", False, 0)
        elif method == "ism":
            moments = self.ism.moments(checked.coordinates)
            attempt = Attempt(Equilibrium(moments, None), "least squares (Eq. 67)", True, 1)
        elif method == "nlp":
            attempt = self.full_space.attempt(checked, anchor, previous, lower, upper)
        elif method == "newton":
            attempt = self._newton_attempt(checked, anchor, lower, upper)
            if not self._reaches(attempt.equilibrium, checked) and not self.problem.obstacles:
                # Where Newton misses, the reduced method's attempt from the same starts
                # leads into the closest-point decision: the verdicts and certificates
                # are the reduced method's (from Newton's misses alone, 2 of 1820
                # unreachable design-study targets ended failed). Among obstacles the
                # closest point by Newton decides from Newton's best (the reduced
                # attempt took 45 % of contact_study's time and reached none of its
                # targets that Newton missed).
                reduced = self._reduced_attempt(checked, anchor, lower, upper)
                attempt = Attempt(reduced.equilibrium, f"{attempt.status}; then the reduced "
                                  f"method: {reduced.status}", reduced.success,
                                  attempt.iterations + reduced.iterations)
        else:
            attempt = self._reduced_attempt(checked, anchor, lower, upper)
        solve_time = time.perf_counter() - start
        check_time = 0.0
        if attempt.equilibrium.forward is None:
            # ISM and NLP moments are checked by a forward solve from the nearest equilibrium.
            start = time.perf_counter()
            near = anchor if anchor is not None else self._zero_moment_start(lower, upper)
            attempt = Attempt(self.equilibria.at(attempt.equilibrium.moments, near),
                               attempt.status, attempt.success, attempt.iterations,
                               attempt.nlp_state)
            check_time = time.perf_counter() - start
        start = time.perf_counter()
        if method != "ism" and not self._reaches(attempt.equilibrium, checked):
            attempt = self.closest.decide(checked, attempt, lower, upper, method, anchor)
        if method == "newton" and not attempt.history and \
                self._reaches(attempt.equilibrium, checked):
            attempt = self._newton_from(checked, attempt, lower, upper)
        solve_time += time.perf_counter() - start
        return verdict(self.problem, checked, method, attempt, lower, upper, solve_time,
                       check_time, self.equilibria.evaluations - evaluations)

    def _reaches(self, equilibrium: Equilibrium, target: Target) -> bool:
        return reaches(self.problem, equilibrium, target)

    def _tip_error(self, equilibrium: Equilibrium, target: Target) -> float:
        return tip_error(self.problem, equilibrium, target)

    def _zero_moment_start(self, lower, upper) -> Equilibrium:
        """The equilibrium under the moments nearest to zero within the bounds (the
        straight robot, or the constant loads' shape); computed once per bounds."""
        moments = np.clip(np.zeros_like(lower), lower, upper)
        key = moments.tobytes()
        if key not in self._zero_moment:
            self._zero_moment[key] = self.equilibria.with_sensitivity(
                self.equilibria.at(moments, None))
        return self._zero_moment[key]

    # -- reduced ------------------------------------------------------------------------
    def _reduced_attempt(self, target: Target, anchor, lower, upper) -> Attempt:
        settings = self.problem.settings
        starts = []
        if anchor is not None:
            starts.append(lambda: self.equilibria.inside(anchor, lower, upper))
        if anchor is None or settings.retry_cold:
            starts.append(lambda: self._zero_moment_start(lower, upper))
        best: Attempt | None = None
        for make_start in starts:
            outcome = self._refined(target, make_start(), lower, upper)
            attempt = Attempt(outcome.equilibrium, outcome.status, outcome.success,
                               outcome.iterations)
            if best is None or outcome.tip_error_L < self._tip_error(best.equilibrium, target):
                best = attempt
            if self._reaches(outcome.equilibrium, target):
                break
        return best

    def _refined(self, target: Target, start: Equilibrium, lower, upper) -> ReducedOutcome:
        """Minimize with the scene's weights, then (when the tip is off by more than
        ``refine_tip_above``) with the regularization scaled down."""
        settings = self.problem.settings
        outcome = self._reduced(target, start, target.weights, lower, upper)
        if outcome.equilibrium.forward.converged and \
                outcome.tip_error_L > settings.refine_tip_above:
            refined = self._reduced(target, outcome.equilibrium,
                                    target.weights.regularization_scaled(
                                        settings.refine_factor), lower, upper)
            if refined.tip_error_L < outcome.tip_error_L:
                return ReducedOutcome(refined.equilibrium, refined.success, refined.stationary,
                                      refined.status + ", refined",
                                      outcome.iterations + refined.iterations,
                                      outcome.evaluations + refined.evaluations,
                                      refined.active, refined.tip_error_L)
        return outcome

    def _reduced(self, target: Target, start: Equilibrium, weights: Weights, lower,
                 upper) -> ReducedOutcome:
        settings = self.problem.settings
        objective = ReducedObjective(self.problem, target.coordinates, weights)
        return self._minimize(self.equilibria, objective, start, lower, upper, target.tip,
                              settings.max_iterations, settings.tolerance)

    def sample_starts(self, actuations: np.ndarray) -> int:
        """Forward samples for every later closest-point decision
        (:meth:`.closest.ClosestPoint.add_samples`); returns how many converged."""
        return self.closest.add_samples(actuations)

    # -- Newton -------------------------------------------------------------------------
    def _newton_attempt(self, target: Target, anchor, lower, upper) -> Attempt:
        """Newton from the previous equilibrium (warm) and, if that does not reach the
        target (``retry_cold``) or there is none, from the zero-actuation equilibrium,
        the one whose tip is closer to the target first (a previous target far away is
        a worse start than the straight robot: 60 against 18 ms per random target).
        No further start after one that ended where the linearized tip constraint
        cannot come closer within the bounds (likely unreachable: the reduced method and
        the closest-point problem decide it next, and a cold Newton made the tendon
        study slower)."""
        settings = self.problem.settings
        starts = []
        if anchor is not None:
            starts.append(("warm", lambda: anchor))
        if anchor is None or settings.retry_cold:
            starts.append(("cold", lambda: self._zero_moment_start(lower, upper)))
        if len(starts) == 2 and self._tip_error(self._zero_moment_start(lower, upper),
                                                target) < self._tip_error(anchor, target):
            starts.reverse()
        best, iterations, statuses = None, 0, []
        for label, make_start in starts:
            outcome = self.newton.solve(target.coordinates, target.weights, make_start(),
                                        lower, upper)
            iterations += outcome.iterations
            statuses.append(f"{label}: {outcome.status}")
            attempt = Attempt(outcome.equilibrium, "; then ".join(statuses),
                              outcome.converged, iterations, history=outcome.history)
            if outcome.converged and self._reaches(outcome.equilibrium, target):
                if label == "cold" and settings.second_start and wandered(outcome.history):
                    reduced = self._refined(target, self._zero_moment_start(lower, upper),
                                            lower, upper)
                    return second_start(self.newton, target, attempt, reduced,
                                        self._reaches, lower, upper)
                return attempt
            if best is None or self._tip_error(outcome.equilibrium, target) < \
                    self._tip_error(best.equilibrium, target):
                best = attempt
            if outcome.infeasible:
                break
        return Attempt(best.equilibrium, "; then ".join(statuses), best.success,
                        iterations, history=best.history)

    def _newton_from(self, target: Target, attempt: Attempt, lower, upper) -> Attempt:
        """A target that Newton missed but the reduced method or the closest-point problem
        reached, solved once more by Newton from there, for the optimum of the stated
        problem; where that does not converge, by the reduced method from there and
        Newton from its answer (a closest point that reaches the target is any point of
        the actuations that do, often one on the bounds far from the optimum); the
        reaching attempt stands if neither converges."""
        outcome = self.newton.solve(target.coordinates, target.weights,
                                    attempt.equilibrium, lower, upper)
        status = f"{attempt.status}; {outcome.status} from it"
        iterations = attempt.iterations + outcome.iterations
        if not (outcome.converged and self._reaches(outcome.equilibrium, target)):
            reduced = self._refined(target, self.equilibria.with_sensitivity(
                attempt.equilibrium), lower, upper)
            if not self._reaches(reduced.equilibrium, target):
                return attempt
            outcome = self.newton.solve(target.coordinates, target.weights,
                                        reduced.equilibrium, lower, upper)
            if not (outcome.converged and self._reaches(outcome.equilibrium, target)):
                return attempt
            status += (f"; then the reduced method from it: {reduced.status}; "
                       f"{outcome.status} from that")
            iterations += reduced.iterations + outcome.iterations
        return Attempt(outcome.equilibrium, status, True, iterations,
                       history=outcome.history)

    # -- many targets -------------------------------------------------------------------
    def trajectory(self, targets: list[TargetShape], method: Method | None = None,
                   progress: Callable[[int, InverseResult], None] | None = None,
                   bounds: ActuatorBounds | None = None) -> list[InverseResult]:
        """Targets in order, each warm-started from the last result whose forward solve
        converged (reached or decided unreachable)."""
        if isinstance(targets, TargetShape) or not all(isinstance(t, TargetShape)
                                                       for t in targets):
            raise TypeError("targets: expected a sequence of TargetShape (one target: "
                            "solve(target))")
        results: list[InverseResult] = []
        previous = None
        for k, target in enumerate(targets):
            result = self.solve(target, previous, bounds, method)
            results.append(result)
            if result.outcome != "failed":
                previous = result
            if progress is not None:
                progress(k, result)
        return results
