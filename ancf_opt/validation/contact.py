"""An independent reference for contact (no ANCF code involved): a cantilever pressed by a
dead tip force over a rigid cylinder beneath it, wrapping onto it over an unknown
stretch, by shooting (scipy's collocation BVP solver) with both ends of the contact as
unknowns.

The rod is clamped at the origin along +x and bends in the x-z plane, tangent
t = (cos theta, 0, -sin theta), so a positive theta turns it down. The cylinder's axis
runs along y through C = (c_x, 0, c_z) below the rod; the centre line must stay outside
the circle of radius a (the cylinder's radius plus the rod's), whose point of tangent
angle theta is C + a e_r(theta), e_r = (sin theta, 0, cos theta) the outward normal. A
tip force F along -z presses the rod onto it:

- on [0, s_0] the rod is free, carrying a constant internal force n_1;
- at s_0 it meets the cylinder (a point force P_0 e_r), on [s_0, s_c] it lies on it: the
  internal force is a tension N t (frictionless: N constant, pressure N / a), the axial
  strain eps_c = N / EA, theta grows by (1 + eps_c) / a per reference length and the
  moment is EI (1 + eps_c) / a;
- at s_c it lifts off (a point force P_c e_r) and on [s_c, L] carries the tip force:
  N = F t(theta_c) . (-e_z), P_c = F e_r(theta_c) . e_z, and n_1 = N t_0 + P_0 e_r0.

Each free part is Reissner's planar rod without shear, x' = (1 + eps) cos theta,
z' = -(1 + eps) sin theta, theta' = m / EI, m' = (1 + eps)(n_x sin theta + n_z cos
theta), eps = n . t / EA, per reference arc (the convention of
:func:`.references.elastica_tip_force`), with m continuous at s_0 and s_c and m(L) = 0.
Both free parts are solved on one interval (8 equations) with s_0, s_c, N, P_0 and n_1
(6 unknowns) from 14 conditions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_bvp


@dataclass(frozen=True)
class CylinderWrap:
    """The pressed cantilever: ``tip`` (3,) [m]; the contact's reference arcs s_0, s_c
    (``contact_start``, ``contact_end``) [m]; the tension N over the wrap
    (``tension``) [N]; the point forces where it meets and leaves the cylinder
    (``meeting_force`` P_0, ``lift_off_force`` P_c) [N]; ``contact_force`` (3,) [N]
    the resultant of every contact force on the rod."""

    tip: np.ndarray
    contact_start: float
    contact_end: float
    tension: float
    meeting_force: float
    lift_off_force: float
    contact_force: np.ndarray


def _normal(theta):
    return np.array([np.sin(theta), 0.0 * theta, np.cos(theta)])


def _tangent(theta):
    return np.array([np.cos(theta), 0.0 * theta, -np.sin(theta)])


def cylinder_wrap(force: float, length: float, bending_stiffness: float,
                  axial_stiffness: float, wrap_radius: float,
                  centre: tuple[float, float]) -> CylinderWrap:
    """The cantilever of length L [m], EI [N m^2], EA [N] pressed by the dead tip force
    ``force`` F [N] along -z onto the cylinder of centre-line radius a = ``wrap_radius``
    [m] about (c_x, 0, c_z) = ``centre`` [m], to a relative tolerance of 1e-10, from
    a start bent to the cylinder (:func:`_first_guess`); RuntimeError when the
    collocation does not converge."""
    f, ei, ea, a = float(force), float(bending_stiffness), float(axial_stiffness), \
        float(wrap_radius)
    cx, cz = (float(c) for c in centre)
    sigma = np.linspace(0.0, 1.0, 201)

    def split(p):
        s0, sc, tension, p0, n1x, n1z = p
        return s0, sc, tension, p0, np.array([n1x, 0.0, n1z])

    def free_part(theta, m, n, span):
        stretch = 1.0 + (n[0] * np.cos(theta) - n[2] * np.sin(theta)) / ea
        return span * np.vstack([stretch * np.cos(theta), -stretch * np.sin(theta), m / ei,
                                 stretch * (n[0] * np.sin(theta) + n[2] * np.cos(theta))])

    def rhs(_, y, p):
        s0, sc, _, _, n1 = split(p)
        tip_force = np.array([0.0, 0.0, -f])
        return np.vstack([free_part(y[2], y[3], n1, s0),
                          free_part(y[6], y[7], tip_force, length - sc)])

    def bc(ya, yb, p):
        s0, sc, tension, p0, n1 = split(p)
        theta0 = yb[2]
        stretch = 1.0 + tension / ea
        theta_c = theta0 + stretch * (sc - s0) / a
        at0 = np.array([cx, 0.0, cz]) + a * _normal(theta0)
        atc = np.array([cx, 0.0, cz]) + a * _normal(theta_c)
        moment = ei * stretch / a
        meeting = tension * _tangent(theta0) + p0 * _normal(theta0) - n1
        return np.array([
            ya[0], ya[1], ya[2],                                   # the clamp
            yb[0] - at0[0], yb[1] - at0[2], yb[3] - moment,          # meeting the cylinder
            ya[4] - atc[0], ya[5] - atc[2], ya[6] - theta_c, ya[7] - moment,   # lift-off
            tension - f * np.sin(theta_c),                          # N = F t_c . (-e_z)
            meeting[0], meeting[2],                                 # n_1 = N t_0 + P_0 e_r0
            yb[7]])                                                 # m(L) = 0

    y, p = _first_guess(f, length, ei, a, cx, cz, sigma)
    solution = solve_bvp(rhs, bc, sigma, y, p=p, tol=1e-10, max_nodes=400000)
    if not solution.success:
        raise RuntimeError(f"cylinder wrap BVP did not converge: {solution.message}")
    s0, sc, tension, p0, n1 = split(solution.p)
    theta_c = float(solution.sol(0.0)[6])
    end = solution.sol(1.0)
    return CylinderWrap(np.array([end[4], 0.0, end[5]]), float(s0), float(sc),
                        float(tension), float(p0), float(f * np.cos(theta_c)),
                        n1 - np.array([0.0, 0.0, -f]))


def _first_guess(f, length, ei, a, cx, cz, sigma):
    """A start for the collocation: the rod straight to the top of the cylinder's circle
    region, on it over a short stretch, then straight; forces from statics of a lever."""
    theta0 = 0.1
    s0 = np.hypot(cx + a * np.sin(theta0), cz + a * np.cos(theta0))
    sc = s0 + 0.05 * length
    theta_c = theta0 + (sc - s0) / a
    start = np.array([cx, cz]) + a * np.array([np.sin(theta_c), np.cos(theta_c)])
    seg1 = np.vstack([sigma * (cx + a * np.sin(theta0)), sigma * (cz + a * np.cos(theta0)),
                      theta0 * sigma, ei / a * sigma])
    rest = length - sc
    seg3 = np.vstack([start[0] + sigma * rest * np.cos(theta_c),
                      start[1] - sigma * rest * np.sin(theta_c),
                      theta_c + 0 * sigma, ei / a * (1 - sigma)])
    tension = f * np.sin(theta_c)
    n1 = tension * _tangent(theta0) + f * _normal(theta0)
    return np.vstack([seg1, seg3]), [s0, sc, tension, f, n1[0], n1[2]]
