"""First and second derivatives of an equilibrium with contact along load directions
(issue 33): what Newton's inverse needs among obstacles.

At a converged equilibrium the touching constraints A (force > 0) are held: the
equilibrium of the active set,

    F(p, lambda; x) = [Q(p, u(x)) - J_A(p)^T lambda;  -g_A(p)] = 0,

is smooth in the actuation x while every held force stays positive and every open gap
stays open (strict complementarity). Its first derivatives, with K~ = dQ/dp - sum
lambda_k H_k (the contact curvature of :mod:`.gaps` and :mod:`.rolling`), X = K~^-1 J_A^T,
S = J_A X, dp0 = K~^-1 dQ_ext/du D:

    dp/dx = dp0 - X S^-1 J_A dp0,      dlambda/dx = -S^-1 J_A dp0,

and for a functional g . p its second derivative by the adjoint of the held system,
(mu, eta) with K~^T mu - J_A^T eta = -g and J_A mu = 0:

    d^2 (g . p) / dx^2 = Z^T d^2 (mu . Q) / d(p, u)^2 Z           (:func:`..curvature.adjoint_curvature`)
                         - sum_k [eta_k S_p^T H_k S_p + lambda_k S_p^T (d H_k / dp [mu]) S_p]
                         - sum_k [(S_p^T H_k mu) dlambda_k/dx + its transpose],

S_p = dp/dx, H_k = d^2 g_k / dp^2 (a rolling contact's the envelope's). The third
derivative of a gap, d H_k / dp [mu], is the central difference of the analytic
curvature H_k along mu (a rolling contact projected again at each side): a relative
error of about (h / R)^2 with the step h = 1e-4 of the smallest radius of curvature
involved, on a term that is itself of the order lambda / R^2.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..statics.banded import ROUND_OFF, BandedLU, dense_tangent, single_threaded
from ..statics.curvature import adjoint_curvature
from ..model.beam import BeamModel
from .candidates import ContactPoints, centre_line_rows
from .gaps import LinearizedGaps, linearized_gaps
from .obstacles import Obstacle
from .rolling import Following, add_contact_tangent, follow, project

if TYPE_CHECKING:
    from .state import ContactState

DIFFERENCE_STEP = 1e-4
"""The third derivative's step along mu, as a fraction of the smallest radius of
curvature (obstacle or element length) of the held contacts."""


VERGE = 1e-6
"""A contact whose force (in units of the load's force scale) or gap (in units of L) is
at most this is on its verge: both sides' derivatives hold there, and a step may cross
to its other side (released or touching). Further from it a crossing step is held on
the verge instead, which takes the next iterate there to second order."""

CROSSING = 1e-8
"""A step crosses a contact's side when it takes its force or gap below zero by more
than this fraction of its change (round-off of a contact that stays on its verge)."""


@dataclass(frozen=True)
class HeldContacts:
    """The held constraints of an equilibrium: ``constraints`` (a,) int, indices into the
    candidate-major constraint list of ``following``; ``forces`` (a,) [N]; ``jacobian``
    J_A (a, n_free)."""

    following: Following
    obstacles: tuple[Obstacle, ...]
    constraints: np.ndarray
    forces: np.ndarray
    jacobian: np.ndarray

    def curvatures(self, model: BeamModel, p: np.ndarray, v: np.ndarray,
                   moved: bool = False, constraints: np.ndarray | None = None) -> np.ndarray:
        """(a, m, m): v^T H_k v of every held constraint's Hessian H_k (or of
        ``constraints``') at free coordinates p (n_free,), for v (n_free, m); a rolling
        contact's at its projection there (``moved``: p is not the equilibrium's, so it
        is projected again)."""
        e = model.nodal_coordinates(p) if moved else None
        points, n_o = self.following.points, len(self.obstacles)
        rolling = dict(self.following.corrections)
        constraints = self.constraints if constraints is None else constraints
        out = np.zeros((constraints.size, v.shape[1], v.shape[1]))
        positions = points.positions(p)
        for j, c in enumerate(constraints):
            k, o = divmod(int(c), n_o)
            obstacle = self.obstacles[o]
            # A candidate's point is x = x_0 + P p (its stored rows), unless a rolling
            # one is projected again at a moved p.
            matrix, x, correction = points.matrix[k], positions[k], None
            if c in rolling:
                projection = rolling[c]
                if moved:
                    projection = project(model, obstacle, e, [int(points.element[k])],
                                         [float(points.xi[k])])[0]
                    if projection is not None:
                        rows = centre_line_rows(model, projection.element, projection.xi)
                        matrix, x = model.free_map.reduce(rows.T).T, rows @ e
                if projection is not None:
                    correction = projection.correction @ v[projection.columns]
            position = matrix @ v   # (3, m)
            out[j] = position.T @ obstacle.distance(x[None]).hessian[0] @ position
            if correction is not None:
                out[j] -= np.outer(correction, correction)
        return out


@dataclass(frozen=True)
class OpenContacts:
    """The open constraints within reach of an equilibrium (not held): ``constraints``
    (o,) int (as :attr:`HeldContacts.constraints`), ``gaps`` (o,) [m] and their
    ``jacobian`` dg/dp (o, n_free)."""

    constraints: np.ndarray
    gaps: np.ndarray
    jacobian: np.ndarray


@dataclass(frozen=True)
class ContactDerivatives:
    """The derivatives of one equilibrium with contact along load directions D.

    sensitivity: dp/dx (n_free, k) with the ``held`` contacts held; force_sensitivity:
    dlambda/dx (a, k) [N per unit of x] of the held ones; ``open``: the open ones within
    reach; force_unit [N] and length_unit [m]: the scales of :meth:`rows`; the rest is
    what :meth:`second_derivative` reuses."""

    sensitivity: np.ndarray
    force_sensitivity: np.ndarray
    held: HeldContacts
    open: OpenContacts
    force_unit: float
    length_unit: float
    model: BeamModel = field(repr=False)
    coordinates: np.ndarray = field(repr=False)
    loads: np.ndarray = field(repr=False)
    factorization: BandedLU = field(repr=False)
    directions: np.ndarray = field(repr=False)

    def second_derivative(self, g: np.ndarray,
                          force_weights: np.ndarray | None = None) -> np.ndarray:
        """d^2 (g . p(x) + w . lambda_A(x)) / dx^2 (k, k) for g (n_free,) and weights w
        (a,) on the held forces (default none), the contacts held."""
        model, held = self.model, self.held
        g = np.asarray(g, dtype=float)
        mu = -self.factorization.solve(g, transposed=True)
        j = held.jacobian
        if j.shape[0]:
            w = np.zeros(j.shape[0]) if force_weights is None else force_weights
            xt = self.factorization.solve(np.ascontiguousarray(j.T), transposed=True
                                          ).reshape(model.n_free, -1)
            eta = np.linalg.lstsq(j @ xt, w - j @ mu, rcond=1e-10)[0]
            mu = mu + xt @ eta
        s = self.sensitivity
        out = adjoint_curvature(model, self.coordinates, self.loads, mu, s, self.directions)
        if not j.shape[0]:
            return out
        p = model.free_map.reduce(self.coordinates)
        at = held.curvatures(model, p, np.column_stack([s, mu]))
        k = s.shape[1]
        out -= np.einsum("a,aij->ij", eta, at[:, :k, :k])
        cross = at[:, :k, k].T @ self.force_sensitivity   # (k, k): S^T H_a mu dlambda_a
        out -= cross + cross.T
        h = self._difference_step(mu)
        if h > 0:
            plus = held.curvatures(model, p + h * mu, s, moved=True)
            minus = held.curvatures(model, p - h * mu, s, moved=True)
            out -= np.einsum("a,aij->ij", held.forces, plus - minus) / (2.0 * h)
        return 0.5 * (out + out.T)

    @property
    def hold(self) -> np.ndarray:
        """(c,) bool over the constraints after the rolling candidates followed: the ones
        held (:meth:`.ContactSolver.derivatives`' ``hold``)."""
        mask = np.zeros(self.held.following.imposed.size, dtype=bool)
        mask[self.held.constraints] = True
        return mask

    def crossing(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(constraints, on_verge): the held contacts whose force the first-order step d
        (k,) takes below zero, and the open ones on their verge whose gap it does, and
        for each whether it is on its verge (VERGE). An open gap further away is not
        predicted: over a long step the fixed candidates beside a rolling contact would
        all seem to close, and the forward solve decides it anyway."""
        ids, value, change = self._linearized()
        change = change @ d
        on_verge = value <= VERGE
        held = np.arange(ids.size) < self.held.constraints.size
        crossing = (value + change < -CROSSING * np.abs(change)) & (held | on_verge)
        return ids[crossing], on_verge[crossing]

    def rows(self, constraints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(values (n,), derivatives (n, k)) of ``constraints`` (held or open) in units
        of force_unit or length_unit: what keeps a contact on its verge to first order
        (value + derivative . d = 0)."""
        ids, value, change = self._linearized()
        position = {int(c): j for j, c in enumerate(ids)}
        take = [position[int(c)] for c in constraints]
        return value[take], change[take]

    def rows_curvature(self, constraints: np.ndarray, multipliers: np.ndarray,
                       g: np.ndarray) -> np.ndarray:
        """d^2 (g . p + sum_v nu_v row_v) / dx^2 (k, k): a functional g (n_free,) and the
        rows of :meth:`rows` for ``constraints`` with multipliers nu (n,): a held
        force's by its adjoint weight, an open gap's as J_v . p plus its own curvature
        S^T H_v S."""
        held = self.held
        force_weights = np.zeros(held.constraints.size)
        g = np.array(g, dtype=float)
        gaps, gap_weights = [], []
        for c, nu in zip(constraints, multipliers):
            where = np.flatnonzero(held.constraints == c)
            if where.size:
                force_weights[where[0]] += nu / self.force_unit
            else:
                gaps.append(int(c))
                gap_weights.append(nu / self.length_unit)
        out = self.second_derivative(g if not gaps else g + np.asarray(gap_weights)
                                     @ self._gap_jacobian(np.array(gaps)), force_weights)
        if gaps:
            p = self.model.free_map.reduce(self.coordinates)
            own = held.curvatures(self.model, p, self.sensitivity, constraints=np.array(gaps))
            out += np.einsum("v,vij->ij", np.asarray(gap_weights), own)
        return out

    def _gap_jacobian(self, constraints: np.ndarray) -> np.ndarray:
        """dg/dp (n, n_free) of open ``constraints``."""
        return self.open.jacobian[[int(np.flatnonzero(self.open.constraints == c)[0])
                                   for c in constraints]]

    def _linearized(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every held and open constraint: ids, values and derivatives, scaled."""
        held, opened = self.held, self.open
        return (np.concatenate([held.constraints, opened.constraints]),
                np.concatenate([held.forces / self.force_unit,
                                opened.gaps / self.length_unit]),
                np.concatenate([self.force_sensitivity / self.force_unit,
                                opened.jacobian @ self.sensitivity / self.length_unit]))

    def _difference_step(self, mu: np.ndarray) -> float:
        """h with |P_k mu| h = DIFFERENCE_STEP x the smallest radius of curvature of the
        held contacts (0 when mu moves none of them)."""
        held, model = self.held, self.model
        points, n_o = held.following.points, len(held.obstacles)
        x = points.positions(model.free_map.reduce(self.coordinates))
        motion, radius = 0.0, float(np.min(model.properties[:, 0]))
        for c in held.constraints:
            k, o = divmod(int(c), n_o)
            motion = max(motion, float(np.linalg.norm(points.matrix[k] @ mu)))
            curvature = np.linalg.norm(held.obstacles[o].distance(x[k][None]).hessian[0], 2)
            if curvature > 0:
                radius = min(radius, 1.0 / curvature)
        return DIFFERENCE_STEP * radius / motion if motion > 0 else 0.0


def held_tangent(model: BeamModel, following: Following, constraints: LinearizedGaps,
                 p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The tangent K~ at free coordinates p under loads u with the true stresses and the
    contact forces' share (the contact curvature and the rolling contacts' envelope
    terms) of the candidates ``following`` has moved, as a band in the layout of
    BeamModel.residual_and_tangent: what the forward iteration used."""
    _, band = model.residual_and_tangent(p, u, model.stresses(model.nodal_coordinates(p)))
    add_contact_tangent(band, model.half_bandwidth, following, constraints)
    return band


def held_smallest_eigenvalue(model: BeamModel, obstacles: tuple[Obstacle, ...],
                             points: ContactPoints, p: np.ndarray, u: np.ndarray,
                             forces: np.ndarray, d: np.ndarray,
                             unit: float) -> tuple[float, float, int]:
    """(smallest eigenvalue, largest entry, contacts held) of the symmetric part of the
    scaled tangent D K~ D / unit (``d`` (n_free,), ``unit`` [N/m]; :mod:`..stability`) on
    the motions that keep every contact carrying a force closed (the null space of their
    gaps' Jacobian; a dense eigenproblem), at free coordinates p under loads u with the
    candidates ``points`` and their ``forces`` (c,) [N]."""
    following = follow(model, points, obstacles, p, forces)
    constraints = linearized_gaps(obstacles, following.points, p)
    band = held_tangent(model, following, constraints, p, u)
    active = np.flatnonzero(following.forces > 0)
    # The motions that keep every held gap closed, in the scaled coordinates p = D q:
    # J p = (J D) q.
    jacobian = constraints.jacobian[active] * d
    null = np.eye(d.size)
    if active.size:
        _, singular, vt = np.linalg.svd(jacobian)
        rank = int(np.sum(singular > ROUND_OFF * singular[0] * max(jacobian.shape)))
        null = vt[rank:].T
    scaled = d[:, None] * dense_tangent(band, model.half_bandwidth) * d / unit
    reduced = null.T @ (0.5 * (scaled + scaled.T)) @ null
    with single_threaded():
        smallest = float(np.linalg.eigvalsh(reduced)[0])
    return smallest, float(np.max(np.abs(scaled))), int(active.size)


def held_derivatives(model: BeamModel, obstacles: tuple[Obstacle, ...],
                     contact: "ContactState", p: np.ndarray, u: np.ndarray,
                     directions: np.ndarray, hold: np.ndarray | None, force_unit: float,
                     length_unit: float, reach: float,
                     factorization: BandedLU | None = None) -> ContactDerivatives:
    """The derivatives at a converged equilibrium with contact: free coordinates p
    (n_free,), loads u, its ``contact`` state, along ``directions`` (n_load_parameters,
    k); ``hold`` (c,) bool over the constraints after the rolling candidates followed,
    default the touching ones (force > 0); the open ones with a gap below ``reach`` [m]
    are predicted (:class:`OpenContacts`). The tangent is the one the forward iteration
    used, with the contact curvature and the rolling contacts' envelope terms;
    ``factorization`` that of the plain tangent where no contact carries a force (the
    plain corrector's, within the step tolerance), else it is factorized here."""
    e = model.nodal_coordinates(p)
    following = follow(model, contact.points, obstacles, p, contact.forces.ravel())
    constraints = linearized_gaps(obstacles, following.points, p)
    if factorization is None or following.forces.any():
        band = held_tangent(model, following, constraints, p, u)
        factorization = BandedLU.factorize(band, model.half_bandwidth)
    dp = factorization.solve(model.load_matrix(e) @ directions)
    held = following.forces > 0 if hold is None else hold & following.imposed
    active = np.flatnonzero(held)
    j_active = constraints.jacobian[active]
    dforces = np.zeros((active.size, directions.shape[1]))
    if active.size:
        x = factorization.solve(np.ascontiguousarray(j_active.T)).reshape(model.n_free, -1)
        # Least squares: touching candidates can be nearly dependent (a rod lying along
        # a surface), and then S is singular while the projection onto the motions that
        # keep every active gap closed is still well defined.
        dforces = -np.linalg.lstsq(j_active @ x, j_active @ dp, rcond=1e-10)[0]
        dp = dp + x @ dforces
    opened = np.flatnonzero(following.imposed & ~held & (constraints.gaps < reach)
                            & np.any(constraints.jacobian != 0, axis=1))
    return ContactDerivatives(
        dp, dforces, HeldContacts(following, obstacles, active, following.forces[active],
                                  j_active),
        OpenContacts(opened, constraints.gaps[opened], constraints.jacobian[opened]),
        force_unit, length_unit, model, e, np.asarray(u, float), factorization, directions)
