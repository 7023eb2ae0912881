"""What the inverse solver works with between a method and its record: a target as
checked against the model, a method's attempt, the checks of a solve's arguments, and the
verdict on an attempt (reached, unreachable with its certificate, failed) as an
:class:`.InverseResult`."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..targets.shape import TargetShape
from .problem import ActuatorBounds, InverseProblem, Weights
from .equilibria import Equilibrium
from .reduced import ReducedOutcome
from .result import InverseResult, NlpState, Outcome, SecondStart


@dataclass(frozen=True)
class Target:
    """A target checked against the model: name, full coordinates (12 n_nodes,) [m, -],
    tip (3,) [m], the objective's weights (the scene's; without the shape term for a
    target that is its tip alone) and why it has no shape (None: it has one)."""

    name: str
    coordinates: np.ndarray
    tip: np.ndarray
    weights: Weights
    no_shape: str | None = None


@dataclass(frozen=True)
class Attempt:
    """What a method found for one target before the verdict."""

    equilibrium: Equilibrium
    status: str
    success: bool
    iterations: int
    nlp_state: NlpState | None = None
    closest: ReducedOutcome | None = None
    history: tuple[float, ...] = ()
    second_start: SecondStart | None = None


def checked_target(problem: InverseProblem, target: TargetShape) -> Target:
    """The target as this solver uses it; TypeError or ValueError naming it."""
    if not isinstance(target, TargetShape):
        raise TypeError(f"target: expected a TargetShape (ancf_opt.targets.shape.target_shape), "
                        f"got {type(target).__name__}")
    expected = problem.model.reference_coordinates.shape
    coordinates = np.asarray(target.nodal_coordinates)
    if coordinates.shape != expected or not np.isrealobj(coordinates):
        raise ValueError(f"target {target.name!r}: nodal_coordinates must be {expected[0]} "
                         f"real numbers (this mesh), got shape {coordinates.shape}")
    coordinates = coordinates.astype(float)
    if not np.all(np.isfinite(coordinates)):
        raise ValueError(f"target {target.name!r}: nodal_coordinates are not all finite")
    weights = problem.settings.weights
    if not target.shaped:
        weights = Weights(weights.tip, 0.0, weights.effort)
    return Target(target.name, coordinates, problem.tip(coordinates), weights,
                  target.no_shape)

def checked_bounds(problem: InverseProblem,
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

def previous_equilibrium(problem: InverseProblem,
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


def verdict(problem: InverseProblem, target: Target, method: str, attempt: Attempt,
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
        status = (f"failed: the forward solve at the answer did not converge "
                  f"({forward.status}); more load steps (solver.load_steps) or a target "
                  f"nearer a reached one may settle it; tried: {status}")
    elif error <= problem.settings.tip_tolerance:
        outcome = "reached"
    elif attempt.closest is not None and attempt.closest.stationary:
        outcome = "unreachable"
        status = (f"{status}; unreachable within the bounds: closest tip {error:.3g} L "
                  f"away at {np.round(tip, 6).tolist()} m"
                  + (f", bounds active at {problem.actuation.identified_by} {active}"
                     if active else ""))
    elif method == "ism":
        outcome = "failed"
        status = f"{status}; the {problem.actuation.kind} miss the target by {error:.3g} L"
    else:
        outcome = "failed"
        status = (f"failed: not reached, and no closest-point search converged to a "
                  f"stationary point that would prove it out of reach (the nearest tip "
                  f"found is {error:.3g} L away at {np.round(tip, 6).tolist()} m); where "
                  f"the forward solves stop part of the way, the equilibria end there (a "
                  f"fold, or an unstable contact) and the nearest tip may lie on that "
                  f"edge; a start nearer a reached target, or more inverse.max_iterations, "
                  f"may decide it; tried: "
                  f"{status}")
    if not respected:
        status += f"; {problem.actuation.kind} outside the actuator bounds"
    if target.no_shape is not None:
        status = f"the tip alone (no target shape: {target.no_shape}); {status}"
    return InverseResult(
        name=target.name, method=method, target_tip=target.tip, actuation=moments,
        outcome=outcome, status=status, solver_success=attempt.success,
        iterations=attempt.iterations, evaluations=evaluations, solve_time_s=solve_time,
        check_time_s=check_time, tip_error_L=error, tip=tip, active_bounds=active,
        bounds_respected=respected, forward=forward, nlp_state=attempt.nlp_state,
        optimality_history=attempt.history, second_start=attempt.second_start)
