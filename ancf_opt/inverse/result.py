"""What an inverse solve returns: named records, one per target."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..statics.forward import ForwardResult

Outcome = Literal["reached", "unreachable", "failed"]
"""``reached``: the forward-verified tip is within the tip tolerance.
``unreachable``: the bounded closest-point problem min |tip(m) - target| converged to a
stationary point whose tip error exceeds the tolerance; the result holds that closest
tip and the bounds active there. ``failed``: neither could be established (a solver or
forward solve did not converge, an iteration limit, or the ISM's moments missing)."""


@dataclass(frozen=True)
class NlpState:
    """An IPOPT solution to warm-start the next: scaled primal x (coordinates, moments)
    and the multipliers of the bounds and of the constraints."""

    primal: np.ndarray
    bound_multipliers: np.ndarray
    constraint_multipliers: np.ndarray


@dataclass(frozen=True)
class SecondStart:
    """A cold Newton solve started again from the reduced method's answer, because its
    optimality residual rose on the way (it may have crossed into another local optimum
    of the shape and effort terms; :data:`.solver.WANDERED`): each start's objective f
    [-] (None: that start did not reach the target), the one kept (the lower f), and
    the largest actuator difference between the two optima relative to the largest
    actuator [-] (None unless both reached)."""

    objective_first: float
    objective_second: float | None
    kept: Literal["first", "second"]
    difference: float | None

    @property
    def disagree(self) -> bool:
        """Whether the two starts ended at different optima."""
        return self.difference is not None and self.difference > 1e-6


@dataclass
class InverseResult:
    """One target: the actuator values ``actuation`` (n_act,), moments [N m] about their
    axes or, for cable actuation, tensions [N], and their forward check.

    outcome: see :data:`Outcome`; status: how the method ended, and why when not
    reached; solver_success: the method's own solver reported convergence; iterations:
    IPOPT or trust-region iterations; evaluations: forward solves of the reduced
    problem; tip_error_L: forward-verified |tip - target| / L; tip (3,) [m]: that
    forward solve's tip; active_bounds: the actuators (node numbers, or cable numbers
    1..n) at a bound that the objective presses against; bounds_respected: every
    actuator value within its bounds;
    solve_time_s, check_time_s [s]: the method, and the forward check after it (for the
    reduced method the final equilibrium is the check, so check time is 0).
    """

    name: str
    method: str
    target_tip: np.ndarray
    actuation: np.ndarray
    outcome: Outcome
    status: str
    solver_success: bool
    iterations: int
    evaluations: int
    solve_time_s: float
    check_time_s: float
    tip_error_L: float
    tip: np.ndarray
    active_bounds: list[int]
    bounds_respected: bool
    forward: ForwardResult = field(repr=False)
    nlp_state: NlpState | None = field(default=None, repr=False)
    optimality_history: tuple[float, ...] = field(default=(), repr=False)
    """Newton: the scaled first-order residual at each iterate of the solve that gave
    the result (empty for the other methods)."""
    second_start: SecondStart | None = field(default=None, repr=False)
    """Newton: the second start of a cold solve, where one ran."""

    @property
    def reached(self) -> bool:
        return self.outcome == "reached"

    @property
    def total_time_s(self) -> float:
        return self.solve_time_s + self.check_time_s
