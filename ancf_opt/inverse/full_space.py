"""The full-space NLP as an inverse method (``method = "nlp"``): IPOPT (:mod:`.nlp`) started
from an equilibrium near the solution, warm (one bounded Gauss-Newton step of the reduced
problem from the previous moments, forward-solved) or cold (a continuation in the tip from
the zero-actuation equilibrium), each solve refined with the regularization scaled down
when the tip is off by more than ``refine_tip_above``."""
from __future__ import annotations

import math
from functools import cached_property
from typing import Callable

import numpy as np
from scipy.optimize import lsq_linear

from ..targets.shape import TipTarget, target_shape
from .nlp import FullSpaceNlp, NlpOutcome
from .problem import InverseProblem
from .equilibria import Equilibrium, EquilibriumMap
from .reduced import ReducedObjective
from .verdict import Attempt, Target, checked_target


class FullSpaceMethod:
    """The NLP's attempts on one equilibrium map; ``zero_start(lower, upper)`` gives the
    zero-actuation equilibrium within the bounds (the solver's, computed once)."""

    def __init__(self, problem: InverseProblem, equilibria: EquilibriumMap,
                 zero_start: Callable[[np.ndarray, np.ndarray], Equilibrium]):
        self.problem = problem
        self.equilibria = equilibria
        self.zero_start = zero_start

    @cached_property
    def nlp(self) -> FullSpaceNlp:
        return FullSpaceNlp(self.problem)

    def attempt(self, target: Target, anchor, previous, lower, upper) -> Attempt:
        """Warm from ``anchor`` (a feasible start and the previous result's multipliers),
        else, or when that fails and ``retry_cold``, by continuation."""
        settings = self.problem.settings
        if anchor is None:
            return self._continued(target, lower, upper)
        start = feasible_start(self.problem, self.equilibria, target, anchor,
                                lower, upper)
        multipliers = None
        if previous is not None and previous.nlp_state is not None:
            multipliers = (previous.nlp_state.bound_multipliers,
                           previous.nlp_state.constraint_multipliers)
        outcome = self._refined(target, start, multipliers, lower, upper)
        if not outcome.success and settings.retry_cold:
            # A warm start that fails (a target far from the last one, or a different local
            # solution) is retried as a cold solve: continuation from the straight robot.
            cold = self._continued(target, lower, upper)
            return Attempt(cold.equilibrium, f"{cold.status} (warm start failed: "
                            f"{outcome.status}; cold retry)", cold.success,
                            outcome.iterations + cold.iterations, cold.nlp_state)
        return Attempt(Equilibrium(outcome.moments, None), outcome.status, outcome.success,
                        outcome.iterations, outcome.state)

    def _refined(self, target: Target, start: Equilibrium, multipliers, lower,
                     upper) -> NlpOutcome:
        settings, nlp = self.problem.settings, self.nlp
        outcome = self._plain(target, start, multipliers, lower, upper)
        if outcome.success and nlp.tip_error_L(outcome, target.tip) > settings.refine_tip_above:
            # The shape and effort terms make the problem well posed (8 moments for a
            # 2-coordinate tip) but pull the tip off the target in proportion to their
            # weights; re-solve from here with them scaled down.
            refined = nlp.solve(target.coordinates,
                                target.weights.regularization_scaled(settings.refine_factor),
                                lower, upper, outcome.state.primal,
                                (outcome.state.bound_multipliers,
                                 outcome.state.constraint_multipliers))
            iterations = outcome.iterations + refined.iterations
            if refined.success:
                return NlpOutcome(refined.moments, refined.state, outcome.status + ", refined",
                                  True, iterations)
            return NlpOutcome(outcome.moments, outcome.state, outcome.status, True, iterations)
        return outcome

    def _continued(self, target: Target, lower, upper) -> Attempt:
        """Cold NLP solve: continuation in the tip from the zero-moment equilibrium,
        ``continuation_step`` L per step, each step started from an equilibrium."""
        problem = self.problem
        reference = problem.model.reference_coordinates
        state = self.zero_start(lower, upper)
        start_tip = problem.tip(state.forward.nodal_coordinates)
        steps = max(1, math.ceil(np.linalg.norm(target.tip - start_tip)
                                 / (problem.settings.continuation_step * problem.length)))
        arc_positions = np.concatenate([[0.0], np.cumsum(problem.model.properties[:, 0])])
        multipliers, iterations = None, 0
        for k in range(1, steps + 1):
            tip = start_tip + k / steps * (target.tip - start_tip)
            step_target = target if k == steps else checked_target(problem, target_shape(
                TipTarget(tuple(tip), name=f"{target.name} (continuation {k})"),
                reference[:3], reference[3:12].reshape(3, 3).T, problem.length,
                arc_positions))
            start = feasible_start(self.problem, self.equilibria, step_target, state,
                                    lower, upper)
            outcome = (self._refined if k == steps else self._plain)(
                step_target, start, multipliers, lower, upper)
            iterations += outcome.iterations
            if not outcome.success:
                return Attempt(Equilibrium(outcome.moments, None),
                                f"{outcome.status} (continuation step {k} of {steps})",
                                False, iterations, outcome.state)
            multipliers = (outcome.state.bound_multipliers, outcome.state.constraint_multipliers)
            if k < steps:
                state = self.equilibria.at(outcome.moments, start)
                if not state.forward.converged:
                    return Attempt(state, f"forward solve failed in continuation step {k}",
                                    False, iterations, outcome.state)
        return Attempt(Equilibrium(outcome.moments, None), outcome.status, True, iterations,
                        outcome.state)

    def _plain(self, target: Target, start: Equilibrium, multipliers, lower,
                   upper) -> NlpOutcome:
        x0 = self.nlp.primal(start.forward.free_coordinates, start.moments)
        return self.nlp.solve(target.coordinates, target.weights, lower, upper,
                              x0, multipliers)


def feasible_start(problem: InverseProblem, equilibria: EquilibriumMap, target: Target,
                    anchor: Equilibrium, lower, upper) -> Equilibrium:
    """An equilibrium near the solution for the new target: one bounded Gauss-Newton
    step of the reduced problem from ``anchor``, then a forward solve there."""
    anchor = equilibria.with_sensitivity(equilibria.inside(anchor, lower, upper))
    objective = ReducedObjective(problem, target.coordinates, target.weights)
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
