"""An independent reference for contact (no ANCF code involved): a cantilever wrapped
onto a rigid cylinder by a dead tip force, by shooting (scipy's collocation BVP solver)
with the contact extent as an unknown.

The rod is clamped at the origin along +x and bends in the x-z plane, tangent
t = (cos theta, 0, -sin theta); a cylinder about an axis along y touches the clamp from
below, so the centre line must stay outside the circle of radius a (the cylinder's
radius plus the rod's) about (0, 0, -a). A tip force F along -z with F L > EI / a wraps
the rod onto the cylinder from the clamp to the reference arc s_c, then it lifts off:

- on [0, s_c] the centre line lies on the circle; the internal force is a tension N t
  (frictionless: constant N, pressure N / a on the cylinder), so the axial strain is
  eps_c = N / EA, theta = (1 + eps_c) s / a and the moment EI (1 + eps_c) / a;
- at s_c the free part's internal force (the tip force) meets the tension through a
  point contact force P along the outward normal: N = F sin theta_c, P = F cos theta_c;
- on [s_c, L] Reissner's planar rod without shear: x' = (1 + eps) cos theta,
  z' = -(1 + eps) sin theta, theta' = m / EI, m' = -F x', eps = F sin theta / EA, with
  m(L) = 0 and x, z, theta, m continuous at s_c.

Five conditions for four equations and the unknown s_c. Derivatives are per reference
arc length (the convention of :func:`.references.elastica_tip_force`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_bvp


@dataclass(frozen=True)
class CylinderWrap:
    """The wrapped cantilever: ``tip`` (3,) [m], the contact extent ``contact_arc``
    s_c [m] (reference arc), the tension over the wrap ``tension`` N [N], the lift-off
    point force ``lift_off_force`` P [N] and the wrap angle ``wrap_angle`` theta_c
    [rad]."""

    tip: np.ndarray
    contact_arc: float
    tension: float
    lift_off_force: float
    wrap_angle: float

    def distributed_force(self) -> float:
        """|integral of the pressure N / a along the wrap| [N]: the resultant of the
        distributed contact force (its direction turns with the normal)."""
        return 2.0 * self.tension * np.sin(self.wrap_angle / 2.0)


def cylinder_wrap(force: float, length: float, bending_stiffness: float,
                  axial_stiffness: float, wrap_radius: float) -> CylinderWrap:
    """The cantilever of length L [m], EI [N m^2], EA [N] pressed onto the cylinder of
    centre-line radius a = ``wrap_radius`` [m] by the dead tip force ``force`` F [N] > EI /
    (a L) along -z, to a relative tolerance of 1e-10 (continued in the load from the
    onset of contact)."""
    f, ei, ea, a = float(force), float(bending_stiffness), float(axial_stiffness), \
        float(wrap_radius)
    onset = ei / (a * length)
    if not f > onset:
        raise ValueError(f"force: contact needs F > EI / (a L) = {onset:.4g} N, got {f!r}")
    sigma = np.linspace(0.0, 1.0, 101)
    guess, arc = None, None
    for level in np.linspace(onset * 1.02, f, 12):
        solution = _wrap(level, length, ei, ea, a, sigma, guess, arc)
        guess, arc = solution.sol(sigma), float(solution.p[0])
    x, z, theta, _ = solution.sol(1.0)
    theta_c = float(solution.sol(0.0)[2])
    return CylinderWrap(np.array([x, 0.0, z]), arc, f * np.sin(theta_c),
                        f * np.cos(theta_c), theta_c)


def _wrap(force, length, ei, ea, a, sigma, guess, arc):
    def rhs(sig, y, p):
        span = length - p[0]
        theta, m = y[2], y[3]
        stretch = 1.0 + force * np.sin(theta) / ea
        dx = stretch * np.cos(theta)
        return span * np.vstack([dx, -stretch * np.sin(theta), m / ei, -force * dx])

    def bc(ya, yb, p):
        s_c = p[0]
        theta_c = ya[2]
        stretch = 1.0 + force * np.sin(theta_c) / ea
        return np.array([theta_c - stretch * s_c / a,
                         ya[0] - a * np.sin(theta_c),
                         ya[1] - a * (np.cos(theta_c) - 1.0),
                         ya[3] - ei * stretch / a,
                         yb[3]])

    if guess is None:
        # Just past the onset: barely wrapped, the free part a small-deflection cantilever.
        arc = 1e-3 * length
        s = arc + sigma * (length - arc)
        m = force * (length - s)
        theta = force / ei * (length * s - s**2 / 2)
        guess = np.vstack([s, -force / ei * (length * s**2 / 2 - s**3 / 6), theta, m])
    solution = solve_bvp(rhs, bc, sigma, guess, p=[arc], tol=1e-10, max_nodes=200000)
    if not solution.success:
        raise RuntimeError(f"cylinder wrap BVP did not converge: {solution.message}")
    return solution
