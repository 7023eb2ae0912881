"""What a friction step gives: each chain's tensions, unstretched lengths, wraps and hole
states (:class:`ChainResult`), the state it hands to the next step (:class:`ChainState`)
and the step's record (:class:`FrictionStep`), with the partials its derivatives use."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..statics.curvature import EquilibriumDerivatives
from ..statics.forward import ForwardResult
from .laws import HoleRow

STILL = 1e-9
"""Slip through a hole over a step [/ L] below which it counts as sticking: 0.4 nm on a
0.4 m robot, where the example's slides are micrometres (tests/test_friction.py)."""

STATES = ("stick", "in", "out")
"""A hole's state: sticks, slides in (towards the motor), slides out (towards the tip)."""


@dataclass(frozen=True)
class ChainState:
    """What a chain carries to the next step: unstretched piece lengths (n,) [m] and the
    piece tensions (n,) [N] (a start)."""

    unstretched: np.ndarray
    tensions: np.ndarray


@dataclass(frozen=True)
class ChainResult:
    """A chain at a step's solution: tensions (n,) [N] proximal to distal, unstretched
    lengths (n,) [m], wrap angles (n - 1,) [rad] and hole states (n - 1,) of
    :data:`STATES`; ``slack`` for a cable by length at zero tension (along all of it)."""

    cable: int
    name: str
    tensions: np.ndarray
    unstretched: np.ndarray
    wraps: np.ndarray
    states: tuple[str, ...]
    slack: bool

    @property
    def state(self) -> ChainState:
        return ChainState(self.unstretched, self.tensions)


@dataclass(frozen=True)
class ChainPartials:
    """A chain's share of the step's derivatives at its solution: each hole's
    :class:`.laws.HoleRow` and the geometry Jacobian d(lengths, wraps)/de
    (2 n - 1, n_coords)."""

    holes: tuple[HoleRow, ...]
    geometry: np.ndarray


@dataclass(frozen=True)
class FrictionStep:
    """A step's outcome: the equilibrium (``forward``, under the piece tensions found),
    each chain's :class:`ChainResult`, Newton iterations and hole state changes;
    ``jacobian`` dF/dz at the solution, ``tension_derivatives`` (dp/dT (n_free, n_T) as
    its ``sensitivity`` and the LU of the tangent, :class:`..statics.curvature.
    EquilibriumDerivatives`) and the chains' ``partials`` for its derivatives (kept with
    ``derivatives=True``)."""

    forward: ForwardResult
    chains: tuple[ChainResult, ...]
    iterations: int
    state_changes: int
    converged: bool
    status: str
    jacobian: np.ndarray | None = None
    tension_derivatives: EquilibriumDerivatives | None = None
    partials: tuple[ChainPartials, ...] = ()
    forward_solves: int = 0
    newton_iterations: int = 0
    """Over every forward solve of the step."""
    solve_time_s: float = 0.0
    bisections: int = 0
    """Halvings of the command step where Newton failed on it (:data:`MAX_BISECTIONS`)."""

    @property
    def states(self) -> tuple[ChainState, ...]:
        return tuple(c.state for c in self.chains)


def hole_states(branches, unstretched: np.ndarray, previous: ChainState,
                length: float) -> tuple[str, ...]:
    """The holes' states: a hole the cable moved through by less than :data:`STILL` L
    (robot ``length`` [m]) over the step sticks, also where its tensions sit on the cone's
    edge (the distal holes a stuck hole shields keep their last ratio, and whether they
    creep by picometres is below any model's accuracy); else the branch solved."""
    moved = np.cumsum((unstretched - previous.unstretched)[::-1])[::-1][1:]
    still = np.abs(moved) <= STILL * length
    return tuple("stick" if s else b for b, s in zip(branches, still))
