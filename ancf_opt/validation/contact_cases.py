"""Independent references for two point-contact cases (no ANCF code involved): a
cantilever pressed by a dead tip force onto a knife edge (a rigid cylinder touched at one
point) and a cantilever lying on a rigid plane whose end is lifted off by a tip couple,
each by scipy's collocation BVP solver with the contact's unknowns as parameters.

Conventions (those of :mod:`.contact`): the rod, of reference length L, is clamped at the
origin along +x and bends in the x-z plane, tangent t = (cos theta, 0, -sin theta), so a
positive theta (a positive rotation about +y) turns it down, toward -z. Every free part
is Reissner's planar rod without shear, per reference arc s,

    x' = (1 + eps) cos theta,  z' = -(1 + eps) sin theta,  theta' = m / EI,
    m' = (1 + eps)(n_x sin theta + n_z cos theta) = x' n_z - z' n_x,  eps = n . t / EA,

with n the internal force and m e_y the internal moment that the part beyond s exerts on
the part before it (m is the y component of the moment about r(s) of every load beyond
s). Without distributed load n is constant on each free part; at a point force f at s_c,
n(s_c-) = n(s_c+) + f, and m is continuous. Contact is frictionless.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_bvp

TOLERANCE = 1e-10
NODES = 201


@dataclass(frozen=True)
class KnifeEdge:
    """The cantilever pressed onto a knife edge: ``tip`` (3,) [m] (y component 0); the
    reference arc s_c of the touching centre-line point (``contact_arc``) [m]; the point
    force P e_r the edge exerts on the rod (``contact_force``, (3,)) [N]; the touching
    centre-line point C + a e_r (``contact_point``, (3,)) [m]."""

    tip: np.ndarray
    contact_arc: float
    contact_force: np.ndarray
    contact_point: np.ndarray


@dataclass(frozen=True)
class PlaneLiftOff:
    """The cantilever lying on a plane with its end lifted off by a tip couple: ``tip``
    (3,) [m]; the reference arc s_0 where it leaves the plane (``lift_off_arc``) [m];
    ``contact_force`` (3,) [N] the resultant of every contact force on the rod (the point
    force F e_z at s_0, the only one); ``tip_angle`` theta(L) [rad] (negative: lifted)."""

    tip: np.ndarray
    lift_off_arc: float
    contact_force: np.ndarray
    tip_angle: float


def _normal(theta):
    return np.array([np.sin(theta), 0.0 * theta, np.cos(theta)])


def _free_part(theta, m, n, span, ea, ei):
    """d(x, z, theta, m)/d sigma of a free part of reference length ``span`` carrying
    the constant internal force n = (n_x, n_z), sigma in [0, 1]."""
    stretch = 1.0 + (n[0] * np.cos(theta) - n[1] * np.sin(theta)) / ea
    return span * np.vstack([stretch * np.cos(theta), -stretch * np.sin(theta), m / ei,
                             stretch * (n[0] * np.sin(theta) + n[1] * np.cos(theta))])


def _continued(problem, start: float, load: float, y, p, sigma, tol: float, what: str,
               at: str):
    """solve_bvp continued in the load from ``start`` to ``load`` in steps of at most a
    doubling, each level started from the last one's solution (y, p on ``sigma``):
    ``problem(level)`` gives (rhs, bc); the intermediate levels to 1e-6, the last to
    ``tol``. RuntimeError naming ``what`` and the level (``at``, a format) when one does
    not converge."""
    steps = max(1, int(np.ceil(np.log2(load / start))))
    levels = np.geomspace(start, load, steps + 1)[1:] if load > start else [load]
    for level in levels:
        rhs, bc = problem(float(level))
        solution = solve_bvp(rhs, bc, sigma, y, p=p,
                             tol=tol if level == levels[-1] else 1e-6, max_nodes=400000)
        if not solution.success:
            raise RuntimeError(f"{what} BVP did not converge at {at.format(float(level))}: "
                               f"{solution.message}")
        y, p = solution.sol(sigma), solution.p
    return solution


def knife_edge(force: float, length: float, bending_stiffness: float,
               axial_stiffness: float, edge_radius: float,
               centre: tuple[float, float]) -> KnifeEdge:
    """The cantilever of length L [m], EI [N m^2], EA [N] pressed by the dead tip force
    ``force`` F > 0 [N] along -z onto a rigid cylinder along y through (c_x, 0, c_z) =
    ``centre`` [m] below it, touched at a single point, to a relative tolerance of 1e-10.

    The centre line must stay outside the circle of radius a = ``edge_radius`` [m] (the
    obstacle's radius plus the rod's) about C; its point of tangent angle theta is
    C + a e_r(theta), e_r = (sin theta, 0, cos theta) the outward normal. The rod's
    curvature being far below 1 / a, it touches at one point s_c of tangent angle
    theta_c, where the edge exerts P e_r(theta_c), P >= 0:

    - on [0, s_c] the rod is free with n_1 = (0, 0, -F) + P e_r(theta_c), clamped:
      x = z = theta = 0 at s = 0;
    - at s_c the centre line is on the circle and tangent to it, r(s_c) = C + a
      e_r(theta_c) with theta(s_c) = theta_c, and x, z, theta, m are continuous;
    - on [s_c, L] it is free with n_2 = (0, 0, -F) and m(L) = 0.

    Both parts are solved on one interval (8 equations) with s_c, P and theta_c (3
    unknowns) from 11 conditions (3 at the clamp, 3 on the circle, 4 of continuity,
    m(L) = 0), continued in the load from the linear propped cantilever (support at
    x = c_x, settled by the gap -(c_z + a)) at a small force in steps of at most a
    doubling. RuntimeError when the collocation does not converge; ValueError when the
    undeformed rod cuts the circle, the force is too small to reach the edge (P < 0) or
    the solution's centre line enters the circle elsewhere (sampled)."""
    record, _ = _knife_edge(force, length, bending_stiffness, axial_stiffness, edge_radius,
                            centre)
    return record


def _knife_edge(force, length, bending_stiffness, axial_stiffness, edge_radius, centre,
                tol=TOLERANCE, nodes=NODES):
    f, ln, ei, ea, a = (float(v) for v in (force, length, bending_stiffness,
                                           axial_stiffness, edge_radius))
    cx, cz = (float(c) for c in centre)
    gap = -(cz + a)
    if f <= 0.0 or not 0.0 < cx < ln:
        raise ValueError("knife edge: needs F > 0 and the edge under the rod, 0 < c_x < L")
    if gap < 0.0:
        raise ValueError(f"knife edge: the circle cuts the undeformed rod (gap {gap:g} m)")
    sigma = np.linspace(0.0, 1.0, int(nodes))

    def problem(f):
        def rhs(_, y, p):
            sc, pc, theta_c = p
            n1 = (pc * np.sin(theta_c), -f + pc * np.cos(theta_c))
            return np.vstack([_free_part(y[2], y[3], n1, sc, ea, ei),
                              _free_part(y[6], y[7], (0.0, -f), ln - sc, ea, ei)])

        def bc(ya, yb, p):
            sc, pc, theta_c = p
            return np.array([
                ya[0], ya[1], ya[2],                                   # the clamp
                yb[0] - (cx + a * np.sin(theta_c)),                    # on the circle,
                yb[1] - (cz + a * np.cos(theta_c)), yb[2] - theta_c,   # tangent to it
                ya[4] - yb[0], ya[5] - yb[1], ya[6] - yb[2], ya[7] - yb[3],   # continuity
                yb[7]])                                                # m(L) = 0
        return rhs, bc

    # the linear propped cantilever's threshold: the free tip-loaded rod reaches the gap
    touch = 6.0 * ei * gap / (cx**2 * (3.0 * ln - cx))
    start = min(f, max(2.0 * touch, 0.1 * ei / ln**2))
    y, p = _knife_edge_linear(start, ln, ei, cx, gap, sigma)
    solution = _continued(problem, start, f, y, p, sigma, tol, "knife edge", "F = {:g} N")
    sc, pc, theta_c = (float(v) for v in solution.p)
    if pc < 0.0:
        raise ValueError(f"knife edge: F = {f:g} N does not reach the edge (P = {pc:g} N)")
    fine = np.linspace(0.0, 1.0, 4001)
    shape = solution.sol(fine)
    distance = np.concatenate([np.hypot(shape[0] - cx, shape[1] - cz),
                               np.hypot(shape[4] - cx, shape[5] - cz)])
    if distance.min() < a * (1.0 - 1e-9):
        raise ValueError(f"knife edge: the centre line enters the circle "
                         f"(distance {distance.min():.6g} m < a = {a:g} m)")
    end = solution.sol(1.0)
    record = KnifeEdge(np.array([end[4], 0.0, end[5]]), sc, pc * _normal(theta_c),
                       np.array([cx, 0.0, cz]) + a * _normal(theta_c))
    return record, solution


def _knife_edge_linear(f, ln, ei, b, gap, sigma):
    """The linear propped cantilever (support at x = b settled by ``gap``, tip force f):
    support force R = 3 EI (w_F(b) - gap) / b^3, w_F(b) = f b^2 (3 L - b) / (6 EI), as a
    start [y on sigma, (s_c, P, theta_c)]."""
    r = 3.0 * ei / b**3 * (f * b**2 * (3.0 * ln - b) / (6.0 * ei) - gap)
    s1 = b * sigma
    m1 = f * (ln - s1) - r * (b - s1)
    th1 = ((f * ln - r * b) * s1 + (r - f) * s1**2 / 2) / ei
    z1 = -((f * ln - r * b) * s1**2 / 2 + (r - f) * s1**3 / 6) / ei
    tb, zb = th1[-1], z1[-1]
    s2 = b + (ln - b) * sigma
    m2 = f * (ln - s2)
    th2 = tb + f * ((ln - b)**2 - (ln - s2)**2) / (2 * ei)
    z2 = zb - tb * (s2 - b) - f / (2 * ei) * ((ln - b)**2 * (s2 - b)
                                              - ((ln - b)**3 - (ln - s2)**3) / 3)
    return np.vstack([s1, z1, th1, m1, s2, z2, th2, m2]), np.array([b, r, tb])


def plane_lift_off(force: float, moment: float, length: float, bending_stiffness: float,
                   axial_stiffness: float) -> PlaneLiftOff:
    """The cantilever of length L [m], EI [N m^2], EA [N] clamped lying on a rigid plane
    (the centre line must stay at z >= 0), pressed by the dead tip force ``force`` F > 0
    [N] along -z and lifted by the tip couple -M e_y, ``moment`` M > 0 [N m] (it curls
    the end up, toward +z, theta < 0), to a relative tolerance of 1e-10.

    - On [0, s_0] the rod lies flat (x = s, z = 0, theta = 0, m = 0): m' = x' n_z - z'
      n_x = n_z = 0 there, so no pressure and, frictionless, no axial force either; the
      flat part carries n = 0 (and the clamp no reaction).
    - At s_0 the rod leaves the plane with a point force P e_z; n jumps from (0, 0, -F)
      beyond to 0, so P = F; m is continuous: m(s_0) = 0, theta(s_0) = 0, z(s_0) = 0,
      x(s_0) = s_0 (the flat part is unstrained).
    - On [s_0, L] the rod is free with n = (0, 0, -F) and m(L) = -M.

    The free part is solved on [0, 1] (4 equations) with s_0 (1 unknown) from 5
    conditions, continued in M from a small-deflection start (tip angle M^2 / (2 EI F)
    <= 0.2, the linear solution z = F (s - s_0)^3 / (6 EI), L - s_0 = M / F) in steps of
    at most a doubling. Exactly, the free part's projection x(L) - s_0 = M / F (moments
    about the lift-off point), and with m = -F (x - s_0) and x' = (1 + eps) cos theta,
    eps = F sin theta / EA, the first integral sin theta + F sin^2 theta / (2 EA) =
    -F (x - s_0)^2 / (2 EI) holds along it: the tip angle follows from M alone, and the
    projection x - s_0 cannot exceed its value where the rod turns vertical, so no such
    equilibrium exists beyond the fold M_max = sqrt(2 EI F (1 - F / (2 EA))) (at F = 4 N
    on the 2 mm rod of E = 100 GPa, M_max = 0.79266 N m; the branch reached from small M
    ends there with the tip vertical, theta(L) = -pi/2). RuntimeError when the
    collocation does not converge; ValueError when M >= M_max, s_0 <= 0 (the rod would
    lift off at the clamp) or the free part dips below the plane (sampled)."""
    record, _ = _plane_lift_off(force, moment, length, bending_stiffness, axial_stiffness)
    return record


def _plane_lift_off(force, moment, length, bending_stiffness, axial_stiffness,
                    tol=TOLERANCE, nodes=NODES):
    f, mt, ln, ei, ea = (float(v) for v in (force, moment, length, bending_stiffness,
                                            axial_stiffness))
    if f <= 0.0 or mt <= 0.0:
        raise ValueError("plane lift-off: needs F > 0 and a lifting M > 0")
    if mt / f >= ln:
        raise ValueError(f"plane lift-off: M / F = {mt / f:g} m >= L, the rod would lift "
                         f"off at the clamp")
    fold = lift_off_fold(f, ei, ea)
    if mt >= fold:
        raise ValueError(f"plane lift-off: M = {mt:g} N m is beyond the fold M_max = "
                         f"sqrt(2 EI F (1 - F / (2 EA))) = {fold:.6g} N m, no equilibrium "
                         f"lifting off a flat part")
    sigma = np.linspace(0.0, 1.0, int(nodes))

    def problem(mt):
        def rhs(_, y, p):
            return _free_part(y[2], y[3], (0.0, -f), ln - p[0], ea, ei)

        def bc(ya, yb, p):
            return np.array([ya[0] - p[0], ya[1], ya[2], ya[3],   # leaving the plane flat
                             yb[3] + mt])                          # m(L) = -M
        return rhs, bc

    start = min(mt, np.sqrt(0.4 * ei * f))
    free = start / f
    u = free * sigma
    y = np.vstack([ln - free + u, f * u**3 / (6 * ei), -f * u**2 / (2 * ei), -f * u])
    p = np.array([ln - free])
    solution = _continued(problem, start, mt, y, p, sigma, tol, "plane lift-off",
                          "M = {:g} N m")
    s0 = float(solution.p[0])
    if s0 <= 0.0:
        raise ValueError(f"plane lift-off: s_0 = {s0:g} m <= 0, the rod lifts off at the "
                         f"clamp")
    height = solution.sol(np.linspace(0.0, 1.0, 4001))[1]
    if height.min() < -1e-12 * ln:
        raise ValueError(f"plane lift-off: the free part dips below the plane "
                         f"(z = {height.min():.6g} m)")
    end = solution.sol(1.0)
    record = PlaneLiftOff(np.array([end[0], 0.0, end[1]]), s0, np.array([0.0, 0.0, f]),
                          float(end[2]))
    return record, solution


def lift_off_fold(force: float, bending_stiffness: float, axial_stiffness: float) -> float:
    """The largest lifting tip couple M_max = sqrt(2 EI F (1 - F / (2 EA))) [N m] for
    which :func:`plane_lift_off` has an equilibrium (the free part's tip turns vertical
    there)."""
    f = float(force)
    return float(np.sqrt(2.0 * bending_stiffness * f * (1.0 - f / (2.0 * axial_stiffness))))


def lift_off_tip_angle(force: float, moment: float, bending_stiffness: float,
                       axial_stiffness: float) -> float:
    """The closed-form tip angle theta(L) [rad] of :func:`plane_lift_off` (branch from
    small M): the root in [-pi/2, 0] of sin theta + F sin^2 theta / (2 EA) =
    -M^2 / (2 EI F)."""
    f, mt = float(force), float(moment)
    q, c = f / (2.0 * axial_stiffness), mt**2 / (2.0 * bending_stiffness * f)
    return float(np.arcsin(-2.0 * c / (1.0 + np.sqrt(1.0 - 4.0 * q * c))))
