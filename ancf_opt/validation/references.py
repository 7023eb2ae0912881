"""Exact and independent reference solutions for validation (no ANCF code involved).

All are planar cantilevers along the body x axis, bending in the body x-z plane by a
positive rotation about the body y axis (tangent t(s) = (cos phi, 0, -sin phi)).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_bvp


def chain_of_arcs_tip(curvatures: np.ndarray, segment_lengths: np.ndarray) -> np.ndarray:
    """Tip (3,) [m] of a chain of circular arcs, curvature [1/m] per segment [m].

    The exact shape of an inextensible Kirchhoff rod under a pure tip moment M is such a
    chain with curvature M / (E I) in every segment (zero axial force, no stretch).
    """
    tip = np.zeros(3)
    phi = 0.0
    for kappa, length in zip(curvatures, segment_lengths):
        if abs(kappa) < 1e-14:
            dx, dz = length * np.cos(phi), -length * np.sin(phi)
        else:
            dx = (np.sin(phi + kappa * length) - np.sin(phi)) / kappa
            dz = (np.cos(phi + kappa * length) - np.cos(phi)) / kappa
        tip += (dx, 0.0, dz)
        phi += kappa * length
    return tip


def circular_arc_tip(curvature: float, length: float) -> np.ndarray:
    """Tip (3,) [m] of the rolling-up solution: one arc of curvature M / (E I)."""
    return chain_of_arcs_tip(np.array([curvature]), np.array([length]))


def elastica_tip_force(force: float, length: float, bending_stiffness: float,
                       axial_stiffness: float | None = None) -> np.ndarray:
    """Tip (3,) [m] of a cantilever under a dead tip force ``force`` [N] along -z.

    Solves the (extensible when axial_stiffness [N] is given) elastica
    EI phi'' = -F (1 + eps) cos phi, eps = F sin phi / EA, x' = (1 + eps) cos phi,
    z' = -(1 + eps) sin phi, with phi(0) = 0, x(0) = z(0) = 0, phi'(L) = 0, by
    scipy's collocation BVP solver to a relative tolerance of 1e-10, continued in the
    load from F = EI / L^2 in doublings.
    """
    s = np.linspace(0.0, length, 201)
    guess = None
    # Continuation in the load from the small-deflection regime: beyond alpha ~ 10 the
    # collocation solver needs a start near the large-deflection shape.
    start = min(abs(force), bending_stiffness / length**2)
    steps = max(1, int(np.ceil(np.log2(abs(force) / start)))) if start > 0 else 1
    for level in np.geomspace(start, abs(force), steps + 1)[1:] if steps > 1 else [force]:
        solution = _elastica(np.sign(force) * level if force else 0.0, length,
                             bending_stiffness, axial_stiffness, s, guess)
        guess = solution.sol(s)
    end = solution.sol(length)
    return np.array([end[2], 0.0, end[3]])


def _elastica(force, length, bending_stiffness, axial_stiffness, s, guess):
    f_ei = force / bending_stiffness

    def stretch(phi):
        return 1.0 if axial_stiffness is None else 1.0 + force * np.sin(phi) / axial_stiffness

    def rhs(s, y):
        phi, kappa = y[0], y[1]
        lam = stretch(phi)
        return np.vstack([kappa, -f_ei * lam * np.cos(phi), lam * np.cos(phi),
                          -lam * np.sin(phi)])

    def bc(ya, yb):
        return np.array([ya[0], ya[2], ya[3], yb[1]])

    if guess is None:
        # Small-deflection shape as the first guess: phi = F/(EI) (L s - s^2 / 2).
        phi = f_ei * (length * s - s**2 / 2)
        guess = np.vstack([phi, f_ei * (length - s), s,
                           -f_ei * (length * s**2 / 2 - s**3 / 6)])
    solution = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=200000)
    if not solution.success:
        raise RuntimeError(f"elastica BVP did not converge: {solution.message}")
    return solution
