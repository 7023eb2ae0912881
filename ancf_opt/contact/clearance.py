"""How far the robot is from every obstacle, at the cost the answer needs (issue 33): which
elements can penetrate or hold the smallest gap, from the contact candidates' gaps alone,
so that only those are projected onto the obstacles (:func:`.candidates.element_minima`).

An obstacle's signed distance is 1-Lipschitz (:mod:`.obstacles`), so a point of the centre
line at distance a from a candidate clears the obstacle by at least the candidate's gap
minus a. Every point of an element lies within a reference arc of ``reach`` (the longest
stretch of [0, 1] that is farther from the element's own backbone candidates than from
its ends, times the element's length) of one of them, and within MAX_STRETCH x reach in
space while |r_x| <= MAX_STRETCH. Each element's gap is therefore at least its
candidates' smallest gap minus MAX_STRETCH x reach: where that bound is positive the
element cannot penetrate, and where it exceeds the smallest candidate gap it cannot hold
the smallest gap. A robot clear of every obstacle by more than its candidate spacing costs
one evaluation of the candidates' positions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.beam import BeamModel
from .candidates import (NEAR_SAMPLES, ContactPoints, ElementMinima, centre_line_points,
                         element_minima, penetrations)
from .obstacles import Obstacle

MAX_STRETCH = 2.0
"""The bound on the centre line's stretch |r_x| that the gap bounds assume (a rod
stretched to twice its length is far outside the structural model)."""


@dataclass(frozen=True)
class CandidateBounds:
    """From the default candidates (the first ``candidates.size`` of every candidate list
    a solver carries: insertions are appended): ``backbone`` (k,) int, the candidates on
    the backbone surface of their own element; ``margin`` (n_elements,) [m], MAX_STRETCH
    x each element's reach (inf for an element without a backbone candidate)."""

    candidates: ContactPoints
    backbone: np.ndarray
    margin: np.ndarray

    @staticmethod
    def build(model: BeamModel, candidates: ContactPoints) -> "CandidateBounds":
        lengths, radii = model.properties[:, 0], model.properties[:, 3]
        backbone = np.flatnonzero(candidates.radius == radii[candidates.element])
        margin = np.full(model.n_elements, np.inf)
        for element in range(model.n_elements):
            xi = np.sort(candidates.xi[backbone[candidates.element[backbone] == element]])
            if xi.size:
                if _starts_next(candidates, backbone, element):
                    xi = np.append(xi, 1.0)
                reach = max(xi[0], 1.0 - xi[-1], 0.5 * np.max(np.diff(xi), initial=0.0))
                margin[element] = MAX_STRETCH * reach * lengths[element]
        return CandidateBounds(candidates, backbone, margin)

    def gaps(self, model: BeamModel, e: np.ndarray,
             obstacles: tuple[Obstacle, ...]) -> np.ndarray:
        """(m, n_obstacles) [m]: every default candidate's gap at nodal coordinates e."""
        x = centre_line_points(model, e, self.candidates.element, self.candidates.xi)
        return np.stack([o.distance(x, False).value for o in obstacles], axis=1) \
            - self.candidates.radius[:, None]

    def lower(self, model: BeamModel, gaps: np.ndarray) -> np.ndarray:
        """(n_elements, n_obstacles) [m]: a lower bound of each element's backbone gap
        from the candidates' ``gaps`` (:meth:`gaps`); -inf where there is none."""
        smallest = np.full((model.n_elements, gaps.shape[1]), np.inf)
        owner = self.candidates.element[self.backbone]
        np.minimum.at(smallest, owner, gaps[self.backbone])
        # An element's end node is the next element's first candidate.
        first = self.candidates.xi[self.backbone] == 0.0
        np.minimum.at(smallest, owner[first & (owner > 0)] - 1,
                      gaps[self.backbone[first & (owner > 0)]])
        return np.where(np.isfinite(self.margin)[:, None], smallest - self.margin[:, None],
                        -np.inf)


def _starts_next(candidates: ContactPoints, backbone: np.ndarray, element: int) -> bool:
    """Whether the next element has a backbone candidate at its start (this one's end)."""
    mine = backbone[candidates.element[backbone] == element + 1]
    return bool(np.any(candidates.xi[mine] == 0.0))


@dataclass(frozen=True)
class Clearance:
    """The robot against the obstacles at one configuration: ``minima`` the projected
    elements' smallest gaps (+inf where the bounds show they cannot matter),
    ``insertions`` the candidates to add where the surface penetrates between candidates
    (:func:`.candidates.penetrations`)."""

    minima: ElementMinima
    insertions: list


def clearance(model: BeamModel, bounds: CandidateBounds, obstacles: tuple[Obstacle, ...],
              p: np.ndarray, tolerance: float, smallest: bool) -> Clearance:
    """The clearance at free coordinates p (n_free,): elements projected where their
    bound is below 0 (they may penetrate by more than ``tolerance`` [m]) and, with
    ``smallest``, where it is below the smallest candidate gap (they may hold the
    smallest gap, which a contact state records)."""
    e = model.nodal_coordinates(p)
    gaps = bounds.gaps(model, e, obstacles)
    lower = bounds.lower(model, gaps)
    pairs = lower <= 0.0
    if smallest:
        pairs |= lower <= np.min(gaps[bounds.backbone], initial=np.inf)
    minima = element_minima(model, e, obstacles,
                            refine_below=NEAR_SAMPLES * model.properties[:, 0],
                            smallest=smallest, pairs=pairs)
    return Clearance(minima, penetrations(model, minima, tolerance))
