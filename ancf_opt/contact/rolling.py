"""Rolling contacts: candidates that follow the point of the backbone closest to an
obstacle, with the exact linearization of that continuous contact (issue 33).

Where the robot crosses a convex obstacle the point of contact rolls along the backbone
as the loads change: the constraint is the continuous one, g(p) = min_xi G(xi, p) >= 0,
G = d(r_c(xi; p)) - rho, not the gap of a material point. A fixed material point
linearizes it wrongly: it lets the rod pivot about itself (into the surface beside it),
and the contact force times the obstacle's curvature, lambda P^T H P, is a negative
stiffness of order lambda / (R + rho) that the rod does not have (a rod pressed over a
2 mm knife edge lost its positive tangent at 0.41 of a 4 N tip force). So every
candidate that an obstacle touches where the minimum is strict is a rolling candidate:
before every Newton iteration it moves to the projection xi* (Newton on G_xi = 0,
crossing into the neighbouring elements of the same radius), and its gap has the
derivatives of the envelope theorem,

    dg/dp = G_p(xi*),    d2g/dp2 = G_pp - G_pxi G_xip / G_xixi,

G_p = P^T n, G_pp = P^T H P, G_pxi = P^T H r_c' + P'^T n, G_xixi = r_c'^T H r_c' + n . r_c''
(P, P' the rows of r_c and r_c' = dr_c/dxi on the free coordinates, n and H the
obstacle's normal and curvature). The first two terms are a fixed candidate's at xi*
(:mod:`.gaps`); this module adds the last one, + lambda c c^T with c = G_pxi /
sqrt(G_xixi). Newton then converges quadratically on the continuous contact.

The minimum is strict where the relative curvature G_ss (s the arc) times the element
length is at least ROLLING_CURVATURE; a rod lying along a surface (no isolated minimum),
a contact at the robot's end or at a step of its radius (the minimum at a fixed material
point) and the discs keep fixed candidates. A fixed candidate within ROLLING_EXTENT of
an element length of a rolling one on the same obstacle is dominated by it (its gap is
larger) and nearly the same constraint: it is not imposed there, and neither is a second
rolling candidate that reached the same minimum.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..element.kinematics import COORDINATES_PER_NODE, hermite, hermite_first_derivatives
from ..model.beam import BeamModel
from .candidates import ContactPoints, centre_line_derivatives, centre_line_rows
from .gaps import LinearizedGaps, add_contact_curvature, subtract_block
from .obstacles import Obstacle

ROLLING_EXTENT = 0.02
"""Arc within which two candidates on one obstacle are the same contact, in element
lengths (a rolling candidate sits at the minimum, so a fixed one that close has a gap
larger by at most G_ss (0.02 l)^2 / 2)."""

ROLLING_CURVATURE = 1e-6
"""Smallest relative curvature G_ss [1/m] times the element length [m] of a strict
minimum: below it the surface and the backbone conform and the minimum is not isolated."""

PROJECTION_STEPS = 30
"""Newton steps of the projection onto the obstacle (quadratic near the minimum)."""

SETTLED = 1e-10
"""A projection step below this (in xi) ends it: the gap is then stationary to
G_xixi (1e-10)^2, far below round-off."""


@dataclass(frozen=True)
class Projection:
    """The strict minimum of G along the backbone: its ``element`` and ``xi``; the
    envelope theorem's correction ``correction`` c = G_pxi / sqrt(G_xixi) (k,) on the
    free coordinates ``columns`` (k,)."""

    element: int
    xi: float
    correction: np.ndarray
    columns: np.ndarray


def project(model: BeamModel, obstacle: Obstacle, e: np.ndarray, element: np.ndarray,
            xi: np.ndarray) -> list[Projection | None]:
    """The strict minima of G along the backbone near the places (``element`` (k,),
    ``xi`` (k,)), each crossing into the neighbouring elements of the same radius, at
    nodal coordinates e; None where G_xixi <= 0, the minimum is not strict
    (ROLLING_CURVATURE), it lies at an end of the robot or a step of its radius (a fixed
    candidate holds it there), or the projection does not settle."""
    lengths, radii = model.properties[:, 0], model.properties[:, 3]
    nodes = e.reshape(-1, COORDINATES_PER_NODE)
    element, xi = np.array(element, dtype=int), np.array(xi, dtype=float)
    alive = np.ones(element.size, dtype=bool)
    settled = np.zeros(element.size, dtype=bool)
    for _ in range(PROJECTION_STEPS):
        work = np.flatnonzero(alive & ~settled)
        if work.size == 0:
            break
        x, x1, x2 = centre_line_derivatives(model, nodes, element[work], xi[work])
        distance = obstacle.distance(x)
        n, h = distance.gradient, distance.hessian
        g_xixi = np.einsum("ki,kij,kj->k", x1, h, x1) + np.einsum("ki,ki->k", n, x2)
        alive[work[g_xixi <= 0.0]] = False
        step = -np.einsum("ki,ki->k", n, x1) / np.where(g_xixi > 0.0, g_xixi, 1.0)
        xi[work] += step
        settled[work] = np.abs(step) < SETTLED
        # Across a node into the neighbour of the same radius; beyond the robot's end or
        # at a step of the radius the minimum is that fixed point's.
        for k in work[(xi[work] < 0.0) | (xi[work] > 1.0)]:
            neighbour = element[k] + (1 if xi[k] > 1.0 else -1)
            if not 0 <= neighbour < model.n_elements or radii[neighbour] != radii[element[k]]:
                alive[k] = False
            else:
                element[k], xi[k] = neighbour, min(max(xi[k] - math.copysign(1.0, xi[k]), 0.0),
                                                   1.0)
    out: list[Projection | None] = [None] * element.size
    done = np.flatnonzero(alive & settled)
    if done.size == 0:
        return out
    x, x1, x2 = centre_line_derivatives(model, nodes, element[done], xi[done])
    distance = obstacle.distance(x)
    n, h = distance.gradient, distance.hessian
    g_xixi = np.einsum("ki,kij,kj->k", x1, h, x1) + np.einsum("ki,ki->k", n, x2)
    # G_ss = G_xixi / |r_c'|^2: at the minimum G_xi = 0, so no term in r_c''.
    curvature = g_xixi / np.einsum("ki,ki->k", x1, x1)
    free_map = model.free_map
    for j, k in enumerate(done):
        el = int(element[k])
        if not g_xixi[j] > 0.0 or curvature[j] * lengths[el] < ROLLING_CURVATURE:
            continue
        # G_pxi = P^T H r_c' + P'^T n, on the free coordinates.
        rows, rows_xi = (centre_line_rows(model, el, float(xi[k]), weights)
                         for weights in (hermite, hermite_first_derivatives))
        g_pxi = free_map.reduce(rows.T @ (h[j] @ x1[j]) + rows_xi.T @ n[j])
        columns = np.flatnonzero(g_pxi)
        out[k] = Projection(el, float(xi[k]), g_pxi[columns] / math.sqrt(g_xixi[j]), columns)
    return out


@dataclass(frozen=True)
class Following:
    """The candidates after they followed the obstacles at one configuration:
    ``points`` (m), ``forces`` (m n_o,) [N] (moved with their contacts), ``imposed``
    (m n_o,) bool (the constraints a Newton step imposes), and the envelope corrections
    of the rolling candidates at a strict minimum, (constraint index, Projection)."""

    points: ContactPoints
    forces: np.ndarray
    imposed: np.ndarray
    corrections: tuple[tuple[int, Projection], ...]

    def add_curvature(self, band: np.ndarray, half_bandwidth: int) -> None:
        """band += sum lambda_c c c^T in place: the rolling contacts' share of the
        tangent beyond a fixed candidate's at the same point (:mod:`.gaps`)."""
        for constraint, projection in self.corrections:
            force = self.forces[constraint]
            if force > 0:
                c = projection.correction
                subtract_block(band, half_bandwidth, projection.columns,
                               -force * np.outer(c, c))


def follow(model: BeamModel, points: ContactPoints, obstacles: tuple[Obstacle, ...],
           p: np.ndarray, forces: np.ndarray) -> Following:
    """Move every rolling candidate onto its obstacle's projection at free coordinates p
    (n_free,), make a touching fixed backbone candidate whose minimum is strict a
    rolling one, and impose one constraint per contact (``forces`` (m n_o,) [N])."""
    e = model.nodal_coordinates(p)
    n_o = len(obstacles)
    lengths, radii = model.properties[:, 0], model.properties[:, 3]
    forces = forces.reshape(points.size, n_o).copy()
    backbone = (points.radius == radii[points.element]) & (points.follows < 0)
    # A touching fixed candidate at a strict minimum becomes a rolling one.
    spawned = []
    for o, obstacle in enumerate(obstacles):
        touching = np.flatnonzero((forces[:, o] > 0) & backbone)
        for k, projection in zip(touching, project(model, obstacle, e, points.element[touching],
                                                   points.xi[touching])):
            if projection is not None:
                spawned.append((projection.element, projection.xi, float(points.radius[k]),
                                o, float(forces[k, o])))
                forces[k, o] = 0.0
    if spawned:
        points = points.with_places(model, [s[:4] for s in spawned])
        added = np.zeros((len(spawned), n_o))
        added[np.arange(len(spawned)), [s[3] for s in spawned]] = [s[4] for s in spawned]
        forces = np.vstack([forces, added])
    # Every rolling candidate to its projection.
    rolling = np.flatnonzero(points.follows >= 0)
    projections: dict[int, Projection] = {}
    for o, obstacle in enumerate(obstacles):
        mine = rolling[points.follows[rolling] == o]
        for k, projection in zip(mine, project(model, obstacle, e, points.element[mine],
                                               points.xi[mine])):
            if projection is not None:
                projections[int(k)] = projection
    if projections:
        points = points.moved(model, [(k, q.element, q.xi) for k, q in projections.items()])
    imposed = np.ones((points.size, n_o), dtype=bool)
    imposed[rolling] = False
    imposed[rolling, points.follows[rolling]] = True
    # One constraint per contact: the candidates of one obstacle within ROLLING_EXTENT of
    # a rolling one at a strict minimum (its gap is theirs at most) are not imposed.
    fixed = (points.radius == radii[points.element]) & (points.follows < 0)
    extent = ROLLING_EXTENT * lengths[points.element]
    for k, projection in projections.items():
        o = int(points.follows[k])
        if not imposed[k, o]:
            continue
        others = np.flatnonzero(imposed[:, o] & (fixed | (points.follows == o))
                                & (np.abs(points.arc - points.arc[k]) <= extent[k]))
        others = others[others != k]
        imposed[others, o] = False
        forces[k, o] += forces[others, o].sum()
    forces[~imposed] = 0.0
    corrections = tuple((int(k) * n_o + int(points.follows[k]), projection)
                        for k, projection in projections.items()
                        if imposed[k, points.follows[k]])
    return Following(points, forces.ravel(), imposed.ravel(), corrections)


def add_contact_tangent(band: np.ndarray, half_bandwidth: int, following: Following,
                        constraints: LinearizedGaps) -> None:
    """The contact forces' share of the tangent, in place (the layout of
    :meth:`..model.BeamModel.residual_and_tangent`): -lambda P^T H P at every touching
    candidate (:func:`.gaps.add_contact_curvature`), and the rolling ones' envelope
    terms."""
    add_contact_curvature(band, half_bandwidth, following.points, constraints,
                          following.forces)
    following.add_curvature(band, half_bandwidth)
