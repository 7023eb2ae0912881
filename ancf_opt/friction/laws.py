"""The friction law at one hole, as the step's Newton iteration sees it: a residual row of
the hole's tensions, slip and wrap angle, and its derivatives. :class:`CoulombLaw` is the
law the toolkit solves; :class:`SmoothLaw` the regularized one it is measured against
(docs/friction.md)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class Hole:
    """Hole k of a chain: ``proximal`` T_{k-1} and ``distal`` T_k [N], ``moved`` Dm_k [m]
    (the change of the unstretched cable distal of it over the step), ``friction`` mu
    [-], ``wrap`` theta_k [rad], ``scale`` c [N/m] (tension per slip in the residual) and
    ``pulled`` whether the command pulls harder than the last step's."""

    proximal: float
    distal: float
    moved: float
    friction: float
    wrap: float
    scale: float
    pulled: bool


@dataclass(frozen=True)
class HoleRow:
    """The law's residual at a hole [N] and its derivatives by T_{k-1}, T_k [-], theta_k
    [N/rad], Dm_k [N/m] and mu [N]; ``state`` the branch taken ("stick", "in", "out")."""

    state: str
    residual: float
    by_proximal: float
    by_distal: float
    by_wrap: float
    by_moved: float
    by_friction: float = 0.0


class FrictionLaw(Protocol):
    def row(self, hole: Hole) -> HoleRow:
        """The residual row of ``hole``."""


class CoulombLaw:
    """The cone: F = T_{k-1} - mid(T_k e^{-mu theta}, T_{k-1} - c Dm, T_k e^{mu theta}),
    whose branches are stick (F = c Dm), in (T_{k-1} = T_k e^{mu theta}) and out
    (T_{k-1} = T_k e^{-mu theta}). Where the cone is a point (no wrap) the hole slides the
    way the cable is pulled; a hole on the edge of its cone that has not moved (a step's
    start from the last solution) slides on along that edge if pulled that way, else
    sticks."""

    def row(self, hole: Hole) -> HoleRow:
        ratio = math.exp(hole.friction * hole.wrap)
        low, high = hole.distal / ratio, hole.distal * ratio
        trial = hole.proximal - hole.scale * hole.moved
        edge = 1e-12 * max(hole.distal, 1.0)
        if high - low <= edge and low - edge <= trial <= high + edge:
            trial = high if hole.pulled else low
        elif abs(trial - high) <= edge:     # at the edge it slid along, not yet moved:
            trial = high if hole.pulled else 0.5 * (low + high)   # on, or back inside
        elif abs(trial - low) <= edge:
            trial = 0.5 * (low + high) if hole.pulled else low
        if trial >= high:
            return HoleRow("in", hole.proximal - high, 1.0, -ratio,
                           -high * hole.friction, 0.0, -high * hole.wrap)
        if trial <= low:
            return HoleRow("out", hole.proximal - low, 1.0, -1.0 / ratio,
                           low * hole.friction, 0.0, low * hole.wrap)
        return HoleRow("stick", hole.scale * hole.moved, 0.0, 0.0, 0.0, hole.scale)


@dataclass(frozen=True)
class SmoothLaw:
    """T_{k-1} = T_k exp(mu theta tanh(-Dm / delta)): friction as a steep smooth function
    of the slip over ``delta`` [m] (what a velocity regularization does in dynamics);
    "stick" while |tanh| < 0.99."""

    delta: float

    def row(self, hole: Hole) -> HoleRow:
        a = math.tanh(-hole.moved / self.delta)
        ratio = math.exp(hole.friction * hole.wrap * a)
        state = "stick" if abs(a) < 0.99 else ("in" if a > 0 else "out")
        return HoleRow(state, hole.proximal - hole.distal * ratio, 1.0, -ratio,
                       -hole.distal * ratio * hole.friction * a,
                       hole.distal * ratio * hole.friction * hole.wrap * (1 - a * a)
                       / self.delta, -hole.distal * ratio * hole.wrap * a)
