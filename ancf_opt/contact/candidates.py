"""Contact candidate points: where along the robot the no-penetration constraints
g = d(r_c(xi)) - rho >= 0 are imposed (issue 25).

A candidate is a material point of the centre line, (element, xi), with the radius rho
[m] of the surface around it there: the section's outer radius on the backbone, a
disc's radius at a disc (a disc is taken as the ball of its radius about its centre:
exact where an obstacle meets its rim, conservative by up to its radius against a
surface facing its flat side). The centre line is linear in the nodal coordinates (the
Hermite functions of Eq. 4 on r and r_x), so every candidate's position is x = x_0 + P p
with a constant P (3, n_free): its gap's derivatives are the obstacle's, mapped by P.

Which candidates: every node whose position is free, ``contact_points`` evenly spaced
interior points of every element, and every disc. Between candidates a contact is not
missed: after each converged load step the solver projects each element's centre line
onto each obstacle (:func:`element_minima`, the smallest gap over xi in [0, 1]) and adds
a candidate wherever that gap is below -``gap_tolerance`` L, then solves that step again
(:mod:`.statics`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..element.kinematics import (COORDINATES_PER_NODE, GRADIENT_X, POSITION, hermite,
                                  hermite_first_derivatives, hermite_interpolation,
                                  hermite_second_derivatives)
from ..model.beam import BeamModel
from .obstacles import Obstacle

SAMPLES_PER_ELEMENT = 32
"""Samples of xi per element that bracket the projection's minimum before refinement."""

NEWTON_STEPS = 8
"""Newton steps of the projection from the best sample (quadratic where the gap is
smooth: a start 1/64 of the element from the minimum settles in 4-5)."""

SETTLED = 1e-12
"""A Newton step below this (in xi) ends the projection."""

REFINEMENTS = 40
"""Golden-section steps where Newton does not settle (a kink of the distance inside a
box, a concave stretch): each shrinks the bracket by 0.618, 40 reach 1e-8 of a sample
interval."""


def centre_line_rows(model: BeamModel, element: int, xi: float,
                     weights=hermite) -> np.ndarray:
    """S_c (3, n_coords): the centre line r_c(xi) of ``element`` as rows on the full
    coordinates e (the Hermite functions on its nodes' r and l r_x); with ``weights``
    :func:`.kinematics.hermite_first_derivatives` (or second) its derivatives in xi."""
    length = model.properties[element, 0]
    h1, h2, h3, h4 = weights(xi)
    rows = np.zeros((3, model.reference_coordinates.size))
    first = COORDINATES_PER_NODE * element
    for node_start, (w_r, w_x) in ((first, (h1, length * h2)),
                                   (first + COORDINATES_PER_NODE, (h3, length * h4))):
        rows[:, node_start + POSITION:node_start + POSITION + 3] += w_r * np.eye(3)
        rows[:, node_start + GRADIENT_X:node_start + GRADIENT_X + 3] += w_x * np.eye(3)
    return rows


@dataclass(frozen=True, eq=False)
class ContactPoints:
    """m candidates: ``element`` (m,) int, ``xi`` (m,) [-], ``radius`` (m,) [m] of the
    surface about the centre line there, ``arc`` (m,) [m] their reference arc
    positions; positions x = ``offset`` + ``matrix`` @ p: offset (m, 3) [m], matrix
    (m, 3, n_free) [m/m, m]; ``columns`` (m, k) int: the free coordinates each
    candidate's position depends on (its element's); ``follows`` (m,) int: the obstacle
    a rolling candidate follows (:mod:`.rolling`), -1 for a fixed material point."""

    element: np.ndarray
    xi: np.ndarray
    radius: np.ndarray
    arc: np.ndarray
    offset: np.ndarray
    matrix: np.ndarray
    columns: tuple[np.ndarray, ...]
    follows: np.ndarray

    @staticmethod
    def build(model: BeamModel, places: list[tuple]) -> "ContactPoints":
        """Candidates at ``places``: (element, xi, radius [m]) each, fixed, or (element,
        xi, radius [m], obstacle index) for one that rolls on that obstacle."""
        free_map = model.free_map
        lengths = model.properties[:, 0]
        starts = np.concatenate([[0.0], np.cumsum(lengths)])
        offsets, matrices, columns = [], [], []
        for element, xi, *_ in places:
            rows = centre_line_rows(model, element, xi)
            offsets.append(rows @ free_map.held)
            matrix = free_map.reduce(rows.T).T
            matrices.append(matrix)
            columns.append(np.flatnonzero(np.any(matrix != 0, axis=0)))
        n_free = model.n_free
        return ContactPoints(
            np.array([p[0] for p in places], dtype=int),
            np.array([p[1] for p in places], dtype=float),
            np.array([p[2] for p in places], dtype=float),
            np.array([starts[p[0]] + p[1] * lengths[p[0]] for p in places], dtype=float),
            np.array(offsets).reshape(-1, 3),
            np.array(matrices).reshape(-1, 3, n_free), tuple(columns),
            np.array([p[3] if len(p) > 3 else -1 for p in places], dtype=int))

    @property
    def size(self) -> int:
        return int(self.element.size)

    def positions(self, p: np.ndarray) -> np.ndarray:
        """(m, 3) [m]: the candidates' centre-line points at free coordinates p."""
        return self.offset + self.matrix @ p

    def with_places(self, model: BeamModel, places: list[tuple]) -> "ContactPoints":
        """These candidates and new ones at ``places`` (as :meth:`build`) after them."""
        new = ContactPoints.build(model, places)
        return ContactPoints(
            np.concatenate([self.element, new.element]), np.concatenate([self.xi, new.xi]),
            np.concatenate([self.radius, new.radius]), np.concatenate([self.arc, new.arc]),
            np.concatenate([self.offset, new.offset]),
            np.concatenate([self.matrix, new.matrix]), self.columns + new.columns,
            np.concatenate([self.follows, new.follows]))

    def moved(self, model: BeamModel, moves: list[tuple[int, int, float]]) -> "ContactPoints":
        """These candidates with candidate k moved to (element, xi) for every (k,
        element, xi) of ``moves`` (a rolling candidate following its obstacle)."""
        index = np.array([m[0] for m in moves], dtype=int)
        new = ContactPoints.build(model, [(m[1], m[2], float(self.radius[m[0]]),
                                           int(self.follows[m[0]])) for m in moves])
        element, xi, arc = self.element.copy(), self.xi.copy(), self.arc.copy()
        offset, matrix, columns = self.offset.copy(), self.matrix.copy(), list(self.columns)
        element[index], xi[index], arc[index] = new.element, new.xi, new.arc
        offset[index], matrix[index] = new.offset, new.matrix
        for k, c in zip(index, new.columns):
            columns[k] = c
        return ContactPoints(element, xi, self.radius, arc, offset, matrix, tuple(columns),
                             self.follows)


def default_candidates(model: BeamModel, interior: int,
                       discs: tuple[tuple[float, float], ...] = ()) -> ContactPoints:
    """The nodes whose position is free and ``interior`` evenly spaced points inside
    every element, with the element's outer radius; and a candidate at every disc
    (arc position [m], radius [m])."""
    lengths, radii = model.properties[:, 0], model.properties[:, 3]
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    free = model.free_map.is_free
    places = []
    for element in range(model.n_elements):
        for node_end, xi in ((0, 0.0), (1, 1.0)):
            node = element + node_end
            if node_end == 1 and element + 1 < model.n_elements:
                continue   # the next element's start
            position = COORDINATES_PER_NODE * node + POSITION + np.arange(3)
            if free[position].any():
                places.append((element, xi, float(radii[element])))
        places += [(element, k / (interior + 1), float(radii[element]))
                   for k in range(1, interior + 1)]
    for arc, radius in discs:
        element = min(int(np.searchsorted(starts, arc, side="right")) - 1,
                      model.n_elements - 1)
        places.append((element, (arc - starts[element]) / lengths[element], radius))
    return ContactPoints.build(model, places)


def _centre_lines(model: BeamModel, e: np.ndarray, xi: np.ndarray,
                  elements: np.ndarray) -> np.ndarray:
    """(k, j, 3) [m]: the centre lines of the k ``elements`` at their parameters xi
    (k, j), from nodal coordinates e."""
    nodes = e.reshape(-1, COORDINATES_PER_NODE)
    r = nodes[:, None, POSITION:POSITION + 3]
    l_r_x = nodes[:, None, GRADIENT_X:GRADIENT_X + 3]
    lengths = model.properties[elements, 0][:, None, None]
    h1, h2, h3, h4 = (h[:, :, None] for h in hermite(xi))
    return (h1 * r[elements] + h2 * lengths * l_r_x[elements] + h3 * r[elements + 1]
            + h4 * lengths * l_r_x[elements + 1])


def centre_line_points(model: BeamModel, e: np.ndarray, element: np.ndarray,
                       xi: np.ndarray) -> np.ndarray:
    """(m, 3) [m]: the centre-line points of m material points (``element`` (m,) int,
    ``xi`` (m,)) at nodal coordinates e."""
    return _centre_lines(model, e, xi[:, None], element)[:, 0]


def centre_line_derivatives(model: BeamModel, nodes: np.ndarray, element: np.ndarray,
                            xi: np.ndarray) -> list[np.ndarray]:
    """r_c, dr_c/dxi, d2r_c/dxi2 (each (k, 3)) of ``element`` (k,) at ``xi`` (k,) from
    the nodal coordinates as rows (n_nodes, 12)."""
    length = model.properties[element, 0][:, None]
    ends = [nodes[element + node, start:start + 3] for node in (0, 1)
            for start in (POSITION, GRADIENT_X)]
    return [hermite_interpolation(ends[0], ends[1], ends[2], ends[3],
                                  [w[:, None] for w in weights(xi)], length)
            for weights in (hermite, hermite_first_derivatives, hermite_second_derivatives)]


@dataclass(frozen=True)
class ElementMinima:
    """Per element and obstacle, the smallest gap of the backbone surface over xi in
    [0, 1]: ``gap`` (n_elements, n_obstacles) [m] and where, ``xi`` (same shape)."""

    gap: np.ndarray
    xi: np.ndarray


NEAR_SAMPLES = 0.05
"""Refinement margin of :func:`penetrations`, in element lengths: an element whose
samples all clear an obstacle by more cannot dip below it between samples L / 32 apart
(that would need the gap to curve on a radius of L / 410)."""


def element_minima(model: BeamModel, e: np.ndarray, obstacles: tuple[Obstacle, ...],
                   refine_below: np.ndarray | float = np.inf,
                   smallest: bool = True, pairs: np.ndarray | None = None) -> ElementMinima:
    """The projection of every element's centre line onto every obstacle at nodal
    coordinates e: the smallest d(r_c(xi)) - rho_element, from the best of
    SAMPLES_PER_ELEMENT + 1 samples refined within its neighbours (:func:`_refined`);
    only where the best sample's gap is below ``refine_below`` [m] (a number or one per
    element) or, with ``smallest``, within NEAR_SAMPLES element lengths of the obstacle's
    smallest sampled gap (so that the smallest gap is refined), the best sample
    elsewhere. ``pairs`` (n_elements, n_obstacles) bool: project only these (the others
    +inf, at xi 0: the caller has shown that they cannot matter, :mod:`.clearance`)."""
    n_el = model.n_elements
    radius = model.properties[:, 3]
    grid = np.linspace(0.0, 1.0, SAMPLES_PER_ELEMENT + 1)
    if pairs is None:
        pairs = np.ones((n_el, len(obstacles)), dtype=bool)
    gaps = np.full((n_el, len(obstacles)), np.inf)
    where = np.zeros((n_el, len(obstacles)))
    sampled_elements = np.flatnonzero(np.any(pairs, axis=1))
    samples = _centre_lines(model, e, np.broadcast_to(grid, (sampled_elements.size, grid.size)),
                            sampled_elements)
    slot = np.zeros(n_el, dtype=int)
    slot[sampled_elements] = np.arange(sampled_elements.size)
    for k, obstacle in enumerate(obstacles):
        mine = np.flatnonzero(pairs[:, k])
        if mine.size == 0:
            continue
        sampled = obstacle.distance(samples[slot[mine]].reshape(-1, 3), False).value.reshape(
            mine.size, -1) - radius[mine, None]
        best_of_mine = np.argmin(sampled, axis=1)
        best = np.zeros(n_el, dtype=int)
        best[mine] = best_of_mine
        gaps[mine, k] = sampled[np.arange(mine.size), best_of_mine]
        where[mine, k] = grid[best_of_mine]
        near = np.flatnonzero((gaps[:, k] < refine_below) | (smallest & (
            gaps[:, k] <= gaps[:, k].min() + NEAR_SAMPLES * model.properties[:, 0])))
        if near.size == 0:
            continue

        a = grid[np.maximum(best[near] - 1, 0)]
        b = grid[np.minimum(best[near] + 1, SAMPLES_PER_ELEMENT)]
        refined_xi, refined = _refined(model, e, obstacle, near, grid[best[near]], a, b)
        use = refined < gaps[near, k]
        gaps[near, k] = np.where(use, refined, gaps[near, k])
        where[near, k] = np.where(use, refined_xi, where[near, k])
    return ElementMinima(gaps, where)


def _refined(model: BeamModel, e: np.ndarray, obstacle: Obstacle, elements: np.ndarray,
             xi: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(xi, gap) (k,) of the smallest backbone gap to ``obstacle`` of ``elements`` (k,)
    within the brackets [a, b] (k,) about the best samples ``xi`` (k,): Newton on
    G_xi = 0 kept inside the bracket (G_xi = n . r_c', G_xixi = r_c'^T H r_c' + n . r_c''),
    golden section where it does not settle in NEWTON_STEPS."""
    nodes = e.reshape(-1, COORDINATES_PER_NODE)
    radius = model.properties[elements, 3]
    xi = xi.copy()
    moving = np.ones(xi.size, dtype=bool)
    for _ in range(NEWTON_STEPS):
        work = np.flatnonzero(moving)
        if work.size == 0:
            break
        x, x1, x2 = centre_line_derivatives(model, nodes, elements[work], xi[work])
        distance = obstacle.distance(x)
        g_xi = np.einsum("ki,ki->k", distance.gradient, x1)
        g_xixi = np.einsum("ki,kij,kj->k", x1, distance.hessian, x1) \
            + np.einsum("ki,ki->k", distance.gradient, x2)
        # Not convex here: towards the bracket's end downhill.
        step = np.where(g_xixi > 0.0, -g_xi / np.where(g_xixi > 0.0, g_xixi, 1.0),
                        np.where(g_xi > 0.0, -1.0, 1.0))
        new = np.clip(xi[work] + step, a[work], b[work])
        moving[work] = np.abs(new - xi[work]) > SETTLED
        xi[work] = new

    def gap(at: np.ndarray, which: np.ndarray) -> np.ndarray:
        points = _centre_lines(model, e, at[:, None], elements[which]).reshape(-1, 3)
        return obstacle.distance(points, False).value - radius[which]

    unsettled = np.flatnonzero(moving)
    if unsettled.size:
        xi[unsettled] = _golden(lambda at: gap(at, unsettled), a[unsettled], b[unsettled])
    return xi, gap(xi, np.arange(xi.size))


def _golden(gap, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minima (k,) of ``gap`` (a function of xi (k,)) in the brackets [a, b] (k,) by
    REFINEMENTS steps of golden section."""
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = gap(c), gap(d)
    for _ in range(REFINEMENTS):
        left = fc < fd   # the minimum is in [a, d]
        a, b = np.where(left, a, c), np.where(left, d, b)
        c, d = np.where(left, b - ratio * (b - a), d), np.where(left, c, a + ratio * (b - a))
        value = gap(np.where(left, c, d))
        fc, fd = np.where(left, value, fd), np.where(left, fc, value)
    return np.where(fc < fd, c, d)


def penetrations(model: BeamModel, minima: ElementMinima,
                 tolerance: float) -> list[tuple[int, float, float, int]]:
    """Where the backbone surface penetrates an obstacle between candidates by more than
    ``tolerance`` [m], from the elements' ``minima`` (:func:`element_minima`, as
    :func:`.clearance.clearance` projects them): (element, xi, radius [m], obstacle
    index) of each candidate to add (one that rolls on that obstacle, :mod:`.rolling`),
    the deepest point per element and obstacle."""
    return [(int(element), float(minima.xi[element, k]), float(model.properties[element, 3]),
             int(k)) for element, k in zip(*np.nonzero(minima.gap < -tolerance))]
