"""Rolling contacts: the linearization of a point contact whose place on the backbone
moves, for the derivatives of the equilibrium (issue 25).

The solver keeps the surface out of an obstacle at fixed material points, the
candidates (:mod:`.candidates`), and adds one wherever the surface penetrates between
them; where the robot crosses a convex obstacle the contact rolls along the backbone,
and the map loads -> equilibrium that the solver follows is that of the continuous
constraint g(p) = min_xi G(xi, p) >= 0, G = d(r_c(xi; p)) - rho. Its fixed-candidate
linearization is wrong there: one touching candidate lets the rod pivot about a
material point (into the surface beside it), two close together hold its rotation (a
local clamp). At an end point where the inverse's trust region stalled on the shipped
post, two touching candidates made the tip's derivative in each tension 1.4 to 24
times smaller than central differences of the solves. The rolling
constraint's derivatives, by the envelope theorem at the projection xi*:

    dg/dp = G_p(xi*),    d2g/dp2 = G_pp - G_pxi G_xip / G_xixi,

G_p = P^T n, G_pp = P^T H P, G_pxi = P^T H r_c' + P'^T n, G_xixi = r_c'^T H r_c' + n . r_c''
(P, P' the rows of r_c and r_c' = dr_c/dxi on the free coordinates, n and H the
obstacle's normal and curvature). Touching candidates on one obstacle within
ROLLING_EXTENT of an element length of each other make one rolling contact when the
minimum is strict (G_ss L_element >= ROLLING_CURVATURE, s the arc); a rod lying along a
surface (G_ss near 0, no isolated minimum) keeps its fixed candidates, and so do discs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..element import hermite, hermite_first_derivatives, hermite_second_derivatives
from ..model import BeamModel
from .candidates import ContactPoints, centre_line_rows
from .gaps import subtract_block
from .obstacles import Obstacle

ROLLING_EXTENT = 0.02
"""Largest arc between touching candidates of one rolling contact, in element lengths:
the candidates added under a rolling contact lie micrometres apart, the fixed ones an
element / (contact_points + 1) apart."""

ROLLING_CURVATURE = 1e-2
"""Smallest relative curvature G_ss [1/m] times the element length [m] of a strict
minimum: below it the surface and the backbone conform and the minimum is not isolated."""

PROJECTION_STEPS = 30
"""Newton steps of the projection onto the obstacle (quadratic from the touching
candidate, which lies micrometres from it)."""


@dataclass(frozen=True)
class _Projection:
    element: int
    gradient: np.ndarray
    """G_p (n_free,)."""
    hessian: np.ndarray
    """d2g/dp2 (k, k) on ``columns``."""
    columns: np.ndarray
    curvature: float
    """G_ss [1/m]."""


def _project(model: BeamModel, obstacle: Obstacle, e: np.ndarray, element: int,
             xi: float) -> _Projection | None:
    """The strict minimum of G along the backbone near (element, xi), crossing into the
    neighbouring elements of the same radius; None where G_xixi <= 0, the minimum is at
    an end of the robot or a step of its radius (a fixed candidate holds it there), or
    the projection does not settle."""
    for _ in range(PROJECTION_STEPS):
        rows = [centre_line_rows(model, element, xi, weights) for weights in
                (hermite, hermite_first_derivatives, hermite_second_derivatives)]
        x, x1, x2 = (r @ e for r in rows)
        distance = obstacle.distance(x[None])
        n, h = distance.gradient[0], distance.hessian[0]
        g_xixi = float(x1 @ h @ x1 + n @ x2)
        if g_xixi <= 0.0:
            return None
        step = -float(n @ x1) / g_xixi
        if abs(step) < 1e-13:
            break
        xi += step
        if not 0.0 <= xi <= 1.0:
            neighbour = element + (1 if xi > 1.0 else -1)
            if not 0 <= neighbour < model.n_elements or \
                    model.properties[neighbour, 3] != model.properties[element, 3]:
                # Beyond the robot's end, or at a step of the radius: the contact is at
                # the end or the step's edge, a fixed material point.
                return None
            element, xi = neighbour, min(max(xi - math.copysign(1.0, xi), 0.0), 1.0)
    else:
        return None
    p0, p1 = (model.free_map.reduce(r.T).T for r in rows[:2])
    columns = np.flatnonzero(np.any(p0 != 0, axis=0) | np.any(p1 != 0, axis=0))
    p0, p1 = p0[:, columns], p1[:, columns]
    g_pxi = p0.T @ h @ x1 + p1.T @ n
    gradient = np.zeros(model.n_free)
    gradient[columns] = p0.T @ n
    # G_ss = G_xixi / |r_c'|^2: at the minimum G_xi = 0, so no term in r_c''.
    return _Projection(element, gradient,
                       p0.T @ h @ p0 - np.outer(g_pxi, g_pxi) / g_xixi, columns,
                       g_xixi / float(x1 @ x1))


@dataclass(frozen=True)
class RollingContacts:
    """The rolling contacts at an equilibrium: ``replaced`` (c,) bool, the candidate
    constraints (candidate-major, c = m n_o) they stand for; ``rows`` (r, n_free) their
    gradients dg/dp [m/m, m]; ``forces`` (r,) [N] (the sum of the replaced ones'); their
    second derivatives per contact on its free columns."""

    replaced: np.ndarray
    rows: np.ndarray
    forces: np.ndarray
    hessians: tuple[tuple[np.ndarray, np.ndarray], ...]

    def subtract_curvature(self, band: np.ndarray, half_bandwidth: int) -> None:
        """band -= sum_r lambda_r d2g_r/dp2 (the tangent's contact share, as
        :func:`.gaps.add_contact_curvature` for fixed candidates)."""
        for force, (columns, hessian) in zip(self.forces, self.hessians):
            subtract_block(band, half_bandwidth, columns, force * hessian)


def rolling_contacts(model: BeamModel, points: ContactPoints,
                     obstacles: tuple[Obstacle, ...], p: np.ndarray,
                     forces: np.ndarray) -> RollingContacts:
    """The touching backbone candidates (``forces`` (c,) [N] > 0) grouped into rolling
    contacts where their minimum is strict, at free coordinates p (n_free,)."""
    e = model.nodal_coordinates(p)
    n_o = len(obstacles)
    lengths, radii = model.properties[:, 0], model.properties[:, 3]
    by_candidate = forces.reshape(points.size, n_o)
    backbone = points.radius == radii[points.element]
    replaced = np.zeros(forces.size, dtype=bool)
    rows, totals, hessians = [], [], []
    for o, obstacle in enumerate(obstacles):
        touching = np.flatnonzero((by_candidate[:, o] > 0) & backbone)
        touching = touching[np.argsort(points.arc[touching])]
        breaks = np.flatnonzero(np.diff(points.arc[touching])
                                > ROLLING_EXTENT * lengths[points.element[touching[1:]]])
        for cluster in np.split(touching, breaks + 1):
            if cluster.size == 0:
                continue
            first = cluster[np.argmax(by_candidate[cluster, o])]
            projection = _project(model, obstacle, e, int(points.element[first]),
                                  float(points.xi[first]))
            if projection is None or \
                    projection.curvature * lengths[projection.element] < ROLLING_CURVATURE:
                continue
            replaced[cluster * n_o + o] = True
            rows.append(projection.gradient)
            totals.append(float(by_candidate[cluster, o].sum()))
            hessians.append((projection.columns, projection.hessian))
    return RollingContacts(replaced, np.array(rows).reshape(-1, model.n_free),
                           np.array(totals), tuple(hessians))
