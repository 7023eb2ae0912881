"""The equilibrium map of the inverse: actuator values m -> the equilibrium p(m) of
Eq. 38 by the forward solver, continued from the nearest known equilibrium with the
first-order prediction p_a + dp/dm (m - m_a), and its exact sensitivity dp/dm (the implicit
function theorem, :meth:`.ForwardSolver.load_sensitivity`). Every inverse method evaluates
its actuations here, and the final one is the forward check."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..statics.forward import ForwardResult, ForwardSolver
from .problem import InverseProblem


@dataclass(frozen=True)
class Equilibrium:
    """p(m): moments (n_act,) [N m], the forward solve there (None until solved), and
    dp/dm (n_free, n_act) [m/(N m), 1/(N m)] once computed."""

    moments: np.ndarray
    forward: ForwardResult | None
    sensitivity: np.ndarray | None = None


class EquilibriumMap:
    """m -> p(m) and its sensitivity, on one forward solver."""

    def __init__(self, problem: InverseProblem, forward: ForwardSolver):
        self.problem = problem
        self.forward = forward
        self.evaluations = 0
        # Cumulative wall time [s] of the forward solves and of the sensitivities: what a
        # benchmark subtracts from the solve time to find the minimizer's own share.
        self.forward_time_s = 0.0
        self.sensitivity_time_s = 0.0
        # The last equilibrium given a sensitivity: a trajectory's next target starts
        # from it (the previous result holds the same forward solve), so it is not redone.
        self._last: Equilibrium | None = None

    def at(self, moments: np.ndarray, anchor: Equilibrium | None) -> Equilibrium:
        """The equilibrium under ``moments``, continued from ``anchor`` (with its
        first-order prediction when the anchor has a sensitivity), else from the straight
        robot along the load path."""
        self.evaluations += 1
        start = time.perf_counter()
        loads = self.problem.loads(moments)
        if anchor is None:
            forward = self.forward.solve(loads)
        else:
            guess = None
            if anchor.sensitivity is not None:
                guess = anchor.forward.free_coordinates + anchor.sensitivity @ (
                    moments - anchor.moments)
            forward = self.forward.solve(loads, initial=anchor.forward, guess=guess)
        self.forward_time_s += time.perf_counter() - start
        return Equilibrium(moments, forward)

    def near(self, moments: np.ndarray, anchor: Equilibrium) -> Equilibrium:
        """The equilibrium under ``moments`` corrected from the anchor's first-order
        prediction by Newton without load steps (the solver's ``corrected``; the anchor
        needs its sensitivity), else as :meth:`at`."""
        start = time.perf_counter()
        guess = anchor.forward.free_coordinates + anchor.sensitivity @ (
            moments - anchor.moments)
        forward = self.forward.corrected(self.problem.loads(moments), guess, anchor.forward)
        if forward is None:
            self.forward_time_s += time.perf_counter() - start
            return self.at(moments, anchor)
        self.evaluations += 1
        self.forward_time_s += time.perf_counter() - start
        return Equilibrium(moments, forward)

    def inside(self, equilibrium: Equilibrium, lower: np.ndarray,
               upper: np.ndarray) -> Equilibrium:
        """``equilibrium`` moved to the nearest moments within the bounds."""
        clipped = np.clip(equilibrium.moments, lower, upper)
        if np.array_equal(clipped, equilibrium.moments):
            return equilibrium
        return self.at(clipped, equilibrium)

    def with_sensitivity(self, equilibrium: Equilibrium) -> Equilibrium:
        if equilibrium.sensitivity is not None:
            return equilibrium
        last = self._last
        if last is not None and last.forward is equilibrium.forward \
                and np.array_equal(last.moments, equilibrium.moments):
            return last
        start = time.perf_counter()
        sensitivity = self.forward.load_sensitivity(equilibrium.forward,
                                                    self.problem.moment_directions)
        self.sensitivity_time_s += time.perf_counter() - start
        self._last = Equilibrium(equilibrium.moments, equilibrium.forward, sensitivity)
        return self._last
