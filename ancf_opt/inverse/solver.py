"""The inverse solver: made once from an :class:`.InverseProblem`, it solves any number of
targets under any actuator bounds, by the reduced method, the full-space NLP or the ISM.

``reduced`` (default)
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

A target not reached by ``reduced`` or ``nlp`` is decided by the bounded closest-point
problem min |tip(m) - target|^2 (reduced, tip term only) from the best moments found
and from the zero-moment start: if it converges to a stationary point whose tip is out
of tolerance, the target is ``unreachable`` and the result holds that closest point;
otherwise ``failed``. Outcomes and statuses: :mod:`.result`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np
from scipy.optimize import lsq_linear

from ..forward import ForwardSolver
from ..target import TargetShape, TipTarget, target_shape
from .newton import NewtonSolver
from .nlp import FullSpaceNlp, InverseStaticsModel, NlpOutcome
from .problem import METHODS, ActuatorBounds, InverseProblem, Method, Weights
from .reduced import (Equilibrium, EquilibriumMap, ReducedObjective, ReducedOutcome,
                      minimize_ipopt, minimize_trust_region)
from .result import InverseResult, NlpState, Outcome


@dataclass(frozen=True)
class _Target:
    """A target checked against the model: name, full coordinates (12 n_nodes,) [m, -],
    tip (3,) [m]."""

    name: str
    coordinates: np.ndarray
    tip: np.ndarray


@dataclass(frozen=True)
class _Attempt:
    """What a method found for one target before the verdict."""

    equilibrium: Equilibrium
    status: str
    success: bool
    iterations: int
    nlp_state: NlpState | None = None
    closest: ReducedOutcome | None = None
    history: tuple[float, ...] = ()


class InverseSolver:
    """Made once from an :class:`InverseProblem`; ``solve`` a target, ``trajectory`` many.
    Only what the chosen methods need is built: the IPOPT instance of the full-space
    NLP and the ISM's function on first use."""

    def __init__(self, problem: InverseProblem):
        self.problem = problem
        self.forward = ForwardSolver(problem.model, problem.forward)
        self.equilibria = EquilibriumMap(problem, self.forward)
        self._zero_moment: dict[bytes, Equilibrium] = {}
        self._minimize = minimize_trust_region \
            if problem.settings.reduced_solver == "trust-region" else minimize_ipopt

    @cached_property
    def nlp(self) -> FullSpaceNlp:
        return FullSpaceNlp(self.problem)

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
        checked = _checked_target(self.problem, target)
        bounds = _checked_bounds(self.problem, bounds)
        lower, upper = bounds.arrays
        anchor = _previous_equilibrium(self.problem, previous)
        evaluations = self.equilibria.evaluations
        start = time.perf_counter()
        if method == "ism":
            moments = self.ism.moments(checked.coordinates)
            attempt = _Attempt(Equilibrium(moments, None), "least squares (Eq. 67)", True, 1)
        elif method == "nlp":
            attempt = self._nlp_attempt(checked, anchor, previous, lower, upper)
        elif method == "newton":
            attempt = self._newton_attempt(checked, anchor, lower, upper)
        else:
            attempt = self._reduced_attempt(checked, anchor, lower, upper)
        solve_time = time.perf_counter() - start
        check_time = 0.0
        if attempt.equilibrium.forward is None:
            # ISM and NLP moments are checked by a forward solve from the nearest equilibrium.
            start = time.perf_counter()
            near = anchor if anchor is not None else self._zero_moment_start(lower, upper)
            attempt = _Attempt(self.equilibria.at(attempt.equilibrium.moments, near),
                               attempt.status, attempt.success, attempt.iterations,
                               attempt.nlp_state)
            check_time = time.perf_counter() - start
        if method != "ism" and not self._reaches(attempt.equilibrium, checked):
            start = time.perf_counter()
            attempt = self._closest_point(checked, attempt, lower, upper)
            if method == "newton" and self._reaches(attempt.equilibrium, checked):
                attempt = self._newton_from_closest(checked, attempt, lower, upper)
            solve_time += time.perf_counter() - start
        return _result(self.problem, checked, method, attempt, lower, upper, solve_time,
                       check_time, self.equilibria.evaluations - evaluations)

    def _reaches(self, equilibrium: Equilibrium, target: _Target) -> bool:
        return equilibrium.forward.converged and \
            self._tip_error(equilibrium, target) <= self.problem.settings.tip_tolerance

    def _tip_error(self, equilibrium: Equilibrium, target: _Target) -> float:
        tip = self.problem.tip(equilibrium.forward.nodal_coordinates)
        return float(np.linalg.norm(tip - target.tip) / self.problem.length)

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
    def _reduced_attempt(self, target: _Target, anchor, lower, upper) -> _Attempt:
        settings = self.problem.settings
        starts = []
        if anchor is not None:
            starts.append(lambda: _inside(self.equilibria, anchor, lower, upper))
        if anchor is None or settings.retry_cold:
            starts.append(lambda: self._zero_moment_start(lower, upper))
        best: _Attempt | None = None
        for make_start in starts:
            outcome = self._refined(target, make_start(), lower, upper)
            attempt = _Attempt(outcome.equilibrium, outcome.status, outcome.success,
                               outcome.iterations)
            if best is None or outcome.tip_error_L < self._tip_error(best.equilibrium, target):
                best = attempt
            if self._reaches(outcome.equilibrium, target):
                break
        return best

    def _refined(self, target: _Target, start: Equilibrium, lower, upper) -> ReducedOutcome:
        """Minimize with the scene's weights, then (when the tip is off by more than
        ``refine_tip_above``) with the regularization scaled down."""
        settings = self.problem.settings
        outcome = self._reduced(target, start, settings.weights, lower, upper)
        if outcome.equilibrium.forward.converged and \
                outcome.tip_error_L > settings.refine_tip_above:
            refined = self._reduced(target, outcome.equilibrium,
                                    settings.weights.regularization_scaled(
                                        settings.refine_factor), lower, upper)
            if refined.tip_error_L < outcome.tip_error_L:
                return ReducedOutcome(refined.equilibrium, refined.success, refined.stationary,
                                      refined.status + ", refined",
                                      outcome.iterations + refined.iterations,
                                      outcome.evaluations + refined.evaluations,
                                      refined.active, refined.tip_error_L)
        return outcome

    def _reduced(self, target: _Target, start: Equilibrium, weights: Weights, lower,
                 upper) -> ReducedOutcome:
        settings = self.problem.settings
        objective = ReducedObjective(self.problem, target.coordinates, weights)
        return self._minimize(self.equilibria, objective, start, lower, upper, target.tip,
                              settings.max_iterations, settings.tolerance)

    def _closest_point(self, target: _Target, attempt: _Attempt, lower, upper) -> _Attempt:
        """The verdict on a missed target: min |tip(m) - target|^2 over the bounds from the
        best moments found and from the zero-moment start; the closer end point counts
        (the trust region only descends, so it is never farther than the attempt)."""
        weights = self.problem.settings.weights.tip_only
        starts = [self._zero_moment_start(lower, upper)]
        if attempt.equilibrium.forward.converged:
            starts.insert(0, _inside(self.equilibria, attempt.equilibrium, lower, upper))
        best = None
        for start in starts:
            if not start.forward.converged:
                continue
            outcome = self._reduced(target, start, weights, lower, upper)
            if best is None or outcome.tip_error_L < best.tip_error_L:
                best = outcome
            if self._reaches(outcome.equilibrium, target):
                break
        if best is None:
            return attempt
        return _Attempt(best.equilibrium, f"{attempt.status}; closest point: {best.status}",
                        attempt.success, attempt.iterations + best.iterations, None, best)

    # -- Newton -------------------------------------------------------------------------
    def _newton_attempt(self, target: _Target, anchor, lower, upper) -> _Attempt:
        """Newton from the previous equilibrium (warm), then, if that does not reach the
        target (``retry_cold``) or there is none, from the zero-actuation equilibrium."""
        settings = self.problem.settings
        starts = []
        if anchor is not None:
            starts.append(lambda: anchor)
        if anchor is None or settings.retry_cold:
            starts.append(lambda: self._zero_moment_start(lower, upper))
        best, iterations, statuses = None, 0, []
        for make_start in starts:
            outcome = self.newton.solve(target.coordinates, settings.weights, make_start(),
                                        lower, upper)
            iterations += outcome.iterations
            statuses.append(outcome.status)
            attempt = _Attempt(outcome.equilibrium, "; then cold: ".join(statuses),
                               outcome.converged, iterations, history=outcome.history)
            if outcome.converged and self._reaches(outcome.equilibrium, target):
                return attempt
            if best is None or self._tip_error(outcome.equilibrium, target) < \
                    self._tip_error(best.equilibrium, target):
                best = attempt
        return _Attempt(best.equilibrium, "; then cold: ".join(statuses), best.success,
                        iterations, history=best.history)

    def _newton_from_closest(self, target: _Target, attempt: _Attempt, lower,
                             upper) -> _Attempt:
        """A target that the closest-point problem reaches (Newton's linearization
        missed it) solved once more by Newton from there, for the optimum of the
        secondary objective; the closest point stands if that does not converge."""
        outcome = self.newton.solve(target.coordinates, self.problem.settings.weights,
                                    attempt.equilibrium, lower, upper)
        if not (outcome.converged and self._reaches(outcome.equilibrium, target)):
            return attempt
        return _Attempt(outcome.equilibrium, f"{attempt.status}; {outcome.status} from it",
                        True, attempt.iterations + outcome.iterations,
                        history=outcome.history)

    # -- full-space NLP -----------------------------------------------------------------
    def _nlp_attempt(self, target: _Target, anchor, previous, lower, upper) -> _Attempt:
        settings = self.problem.settings
        if anchor is None:
            return self._continued(target, lower, upper)
        start = _feasible_start(self.problem, self.equilibria, target.coordinates, anchor,
                                lower, upper)
        multipliers = None
        if previous is not None and previous.nlp_state is not None:
            multipliers = (previous.nlp_state.bound_multipliers,
                           previous.nlp_state.constraint_multipliers)
        outcome = self._nlp_refined(target, start, multipliers, lower, upper)
        if not outcome.success and settings.retry_cold:
            # A warm start that fails (a target far from the last one, or a different local
            # solution) is retried as a cold solve: continuation from the straight robot.
            cold = self._continued(target, lower, upper)
            return _Attempt(cold.equilibrium, f"{cold.status} (warm start failed: "
                            f"{outcome.status}; cold retry)", cold.success,
                            outcome.iterations + cold.iterations, cold.nlp_state)
        return _Attempt(Equilibrium(outcome.moments, None), outcome.status, outcome.success,
                        outcome.iterations, outcome.state)

    def _nlp_refined(self, target: _Target, start: Equilibrium, multipliers, lower,
                     upper) -> NlpOutcome:
        settings, nlp = self.problem.settings, self.nlp
        outcome = self._nlp_plain(target, start, multipliers, lower, upper)
        if outcome.success and nlp.tip_error_L(outcome, target.tip) > settings.refine_tip_above:
            # The shape and effort terms make the problem well posed (8 moments for a
            # 2-coordinate tip) but pull the tip off the target in proportion to their
            # weights; re-solve from here with them scaled down.
            refined = nlp.solve(target.coordinates,
                                settings.weights.regularization_scaled(settings.refine_factor),
                                lower, upper, outcome.state.primal,
                                (outcome.state.bound_multipliers,
                                 outcome.state.constraint_multipliers))
            iterations = outcome.iterations + refined.iterations
            if refined.success:
                return NlpOutcome(refined.moments, refined.state, outcome.status + ", refined",
                                  True, iterations)
            return NlpOutcome(outcome.moments, outcome.state, outcome.status, True, iterations)
        return outcome

    def _continued(self, target: _Target, lower, upper) -> _Attempt:
        """Cold NLP solve: continuation in the tip from the zero-moment equilibrium,
        ``continuation_step`` L per step, each step started from an equilibrium."""
        problem = self.problem
        reference = problem.model.reference_coordinates
        state = self._zero_moment_start(lower, upper)
        start_tip = problem.tip(state.forward.nodal_coordinates)
        steps = max(1, math.ceil(np.linalg.norm(target.tip - start_tip)
                                 / (problem.settings.continuation_step * problem.length)))
        arc_positions = np.concatenate([[0.0], np.cumsum(problem.model.properties[:, 0])])
        multipliers, iterations = None, 0
        for k in range(1, steps + 1):
            tip = start_tip + k / steps * (target.tip - start_tip)
            coordinates = target.coordinates if k == steps else target_shape(
                TipTarget(tuple(tip), name=f"{target.name} (continuation {k})"),
                reference[:3], reference[3:12].reshape(3, 3).T, problem.length,
                arc_positions).nodal_coordinates
            step_target = _Target(target.name, coordinates, tip)
            start = _feasible_start(self.problem, self.equilibria, coordinates, state,
                                    lower, upper)
            outcome = (self._nlp_refined if k == steps else self._nlp_plain)(
                step_target, start, multipliers, lower, upper)
            iterations += outcome.iterations
            if not outcome.success:
                return _Attempt(Equilibrium(outcome.moments, None),
                                f"{outcome.status} (continuation step {k} of {steps})",
                                False, iterations, outcome.state)
            multipliers = (outcome.state.bound_multipliers, outcome.state.constraint_multipliers)
            if k < steps:
                state = self.equilibria.at(outcome.moments, start)
                if not state.forward.converged:
                    return _Attempt(state, f"forward solve failed in continuation step {k}",
                                    False, iterations, outcome.state)
        return _Attempt(Equilibrium(outcome.moments, None), outcome.status, True, iterations,
                        outcome.state)

    def _nlp_plain(self, target: _Target, start: Equilibrium, multipliers, lower,
                   upper) -> NlpOutcome:
        x0 = self.nlp.primal(start.forward.free_coordinates, start.moments)
        return self.nlp.solve(target.coordinates, self.problem.settings.weights, lower, upper,
                              x0, multipliers)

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


def _checked_target(problem: InverseProblem, target: TargetShape) -> _Target:
    """The target as this solver uses it; TypeError or ValueError naming it."""
    if not isinstance(target, TargetShape):
        raise TypeError(f"target: expected a TargetShape (ancf_opt.target.target_shape), "
                        f"got {type(target).__name__}")
    expected = problem.model.reference_coordinates.shape
    coordinates = np.asarray(target.nodal_coordinates)
    if coordinates.shape != expected or not np.isrealobj(coordinates):
        raise ValueError(f"target {target.name!r}: nodal_coordinates must be {expected[0]} "
                         f"real numbers (this mesh), got shape {coordinates.shape}")
    coordinates = coordinates.astype(float)
    if not np.all(np.isfinite(coordinates)):
        raise ValueError(f"target {target.name!r}: nodal_coordinates are not all finite")
    return _Target(target.name, coordinates, problem.tip(coordinates))

def _checked_bounds(problem: InverseProblem,
                    bounds: ActuatorBounds | None) -> ActuatorBounds:
    """The bounds of a solve (the actuation's when None), checked against the actuation."""
    if bounds is None:
        return problem.actuation.bounds
    if not isinstance(bounds, ActuatorBounds):
        raise TypeError(f"bounds: expected an ActuatorBounds(lower, upper), got "
                        f"{type(bounds).__name__}")
    actuation = problem.actuation
    if len(bounds.lower) != actuation.count:
        raise ValueError(f"bounds: need {actuation.count} entries (one per actuator), "
                         f"got {len(bounds.lower)}")
    if actuation.pull_only and min(bounds.lower) < 0:
        raise ValueError(f"bounds: a cable can only pull, so every lower bound must be "
                         f">= 0 N, got {min(bounds.lower):g} N")
    return bounds

def _previous_equilibrium(problem: InverseProblem,
                          previous: InverseResult | None) -> Equilibrium | None:
    """The warm start a previous result gives, if any (checked to be of this problem)."""
    if previous is not None and not isinstance(previous, InverseResult):
        raise TypeError(f"previous: expected an InverseResult of this solver, got "
                        f"{type(previous).__name__}")
    if previous is not None and np.shape(previous.actuation) != \
            (problem.actuation.count,):
        raise ValueError(f"previous: a result with {problem.actuation.count} "
                         f"actuators is needed, got one with {np.size(previous.actuation)}")
    if not (problem.settings.warm_start and previous is not None
            and previous.forward is not None and previous.forward.converged):
        return None
    return Equilibrium(np.asarray(previous.actuation, dtype=float), previous.forward)


def _result(problem: InverseProblem, target: _Target, method: str, attempt: _Attempt,
            lower, upper, solve_time: float, check_time: float,
            evaluations: int) -> InverseResult:
    """The verdict on an attempt (reached, unreachable with its certificate, failed) and
    its record."""
    equilibrium, forward = attempt.equilibrium, attempt.equilibrium.forward
    moments = equilibrium.moments
    tip = problem.tip(forward.nodal_coordinates)
    error = float(np.linalg.norm(tip - target.tip) / problem.length)
    respected = bool(np.all(moments >= lower) and np.all(moments <= upper))
    span = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    if attempt.closest is not None:
        pressed = attempt.closest.active != 0
    else:
        pressed = (moments - lower <= 1e-8 * span) | (upper - moments <= 1e-8 * span)
    active = [k for k, flag in zip(problem.actuation.identifiers, pressed) if flag]
    status = attempt.status
    outcome: Outcome
    if not forward.converged:
        outcome = "failed"
        status = f"{status}; forward check did not converge: {forward.status}"
    elif error <= problem.settings.tip_tolerance:
        outcome = "reached"
    elif attempt.closest is not None and attempt.closest.stationary:
        outcome = "unreachable"
        status = (f"{status}; unreachable within the bounds: closest tip {error:.3g} L "
                  f"away at {np.round(tip, 6).tolist()} m"
                  + (f", bounds active at {problem.actuation.identified_by} {active}"
                     if active else ""))
    else:
        outcome = "failed"
        status = (f"{status}; target not reached ({error:.3g} L away) and no stationary "
                  f"closest point found" if method != "ism" else
                  f"{status}; the {problem.actuation.kind} miss the target by "
                  f"{error:.3g} L")
    if not respected:
        status += f"; {problem.actuation.kind} outside the actuator bounds"
    return InverseResult(
        name=target.name, method=method, target_tip=target.tip, actuation=moments,
        outcome=outcome, status=status, solver_success=attempt.success,
        iterations=attempt.iterations, evaluations=evaluations, solve_time_s=solve_time,
        check_time_s=check_time, tip_error_L=error, tip=tip, active_bounds=active,
        bounds_respected=respected, forward=forward, nlp_state=attempt.nlp_state,
        optimality_history=attempt.history)


def _inside(equilibria: EquilibriumMap, equilibrium: Equilibrium, lower,
            upper) -> Equilibrium:
    """``equilibrium`` moved to the nearest moments within the bounds."""
    clipped = np.clip(equilibrium.moments, lower, upper)
    if np.array_equal(clipped, equilibrium.moments):
        return equilibrium
    return equilibria.at(clipped, equilibrium)


def _feasible_start(problem: InverseProblem, equilibria: EquilibriumMap, target_coordinates,
                    anchor: Equilibrium, lower, upper) -> Equilibrium:
    """An equilibrium near the solution for the new target: one bounded Gauss-Newton
    step of the reduced problem from ``anchor``, then a forward solve there."""
    anchor = equilibria.with_sensitivity(_inside(equilibria, anchor, lower, upper))
    objective = ReducedObjective(problem, target_coordinates, problem.settings.weights)
    scale = problem.moment_scale
    x = anchor.moments / scale
    step = np.zeros(x.size)
    free = lower < upper   # an actuator whose bounds are equal is held there
    if free.any():
        step[free] = lsq_linear(objective.jacobian(anchor)[:, free],
                                -objective.residuals(anchor),
                                bounds=((lower / scale - x)[free], (upper / scale - x)[free]),
                                method="bvls").x
    moments = np.clip((x + step) * scale, lower, upper)
    start = equilibria.at(moments, anchor)
    return start if start.forward.converged else anchor
