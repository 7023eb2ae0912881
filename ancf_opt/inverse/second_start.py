"""The second start of a cold Newton solve (``inverse.second_start``): Newton's steps on
the tip constraint can carry a cold iterate out of the basin of the optimum its start
lies in, into another local optimum of the shape and effort terms; where the optimality
residual rose on the way, the target is solved again from the reduced method's answer
and the lower objective is kept, both recorded (:class:`.result.SecondStart`)."""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .equilibria import Equilibrium
from .newton import NewtonSolver
from .reduced import ReducedOutcome
from .result import SecondStart
from .verdict import Attempt, Target

WANDERED = 100.0
"""A cold Newton solve whose optimality residual rose more than this factor above its
best on the way starts again (``second_start``): its iterate left the neighbourhood it
had approached and may have crossed into another local optimum of the shape and effort
terms. On the paper robot's 50 random targets (``ancf-opt bench inverse``) 7 rose so,
among them the one whose first optimum had 3.6 times the objective of the second; on
the tendon robot's 30, none."""

LOWER = 1e-8
"""The second start's optimum is kept where its objective is lower than the first's by
more than this fraction (the same optimum reached twice differs by round-off)."""


def wandered(history: tuple[float, ...]) -> bool:
    """Whether an optimality residual history rose more than :data:`WANDERED` times
    above its best so far."""
    best = np.minimum.accumulate(np.asarray(history, dtype=float))
    return bool(np.any(np.asarray(history[1:]) > WANDERED * best[:-1]))


def second_start(newton: NewtonSolver, target: Target, first: Attempt,
                 reduced: ReducedOutcome, reaches: Callable[[Equilibrium, Target], bool],
                 lower: np.ndarray, upper: np.ndarray) -> Attempt:
    """A cold Newton answer ``first`` whose iteration wandered (:func:`wandered`), solved
    again by Newton from ``reduced``, the reduced method's answer from the same start
    (its descent of the weighted least squares keeps to the basin the start lies in,
    where Newton's steps on the tip constraint can leave it); the lower objective is kept
    and both are recorded (:class:`.result.SecondStart`). ``reaches``: whether an
    equilibrium reaches the target."""
    outcome = newton.solve(target.coordinates, target.weights, reduced.equilibrium,
                           lower, upper)
    f_first = newton.objective(target.coordinates, target.weights, first.equilibrium)
    f_second, difference = None, None
    if outcome.converged and reaches(outcome.equilibrium, target):
        f_second = newton.objective(target.coordinates, target.weights, outcome.equilibrium)
        largest = max(float(np.max(np.abs(first.equilibrium.moments))), 1e-300)
        difference = float(np.max(np.abs(outcome.equilibrium.moments
                                         - first.equilibrium.moments)) / largest)
    iterations = first.iterations + reduced.iterations + outcome.iterations
    if f_second is not None and f_second < (1.0 - LOWER) * f_first:
        record = SecondStart(f_first, f_second, "second", difference)
        return Attempt(outcome.equilibrium, f"{first.status}; a second start from the "
                       f"reduced method's answer ({reduced.status}): {outcome.status}, "
                       f"a lower objective ({f_second:.4g} against {f_first:.4g})",
                       True, iterations, history=outcome.history, second_start=record)
    record = SecondStart(f_first, f_second, "first", difference)
    return dataclasses.replace(first, iterations=iterations, second_start=record)
