"""Generalized external forces: point forces (Eq. 20), gravity, Cartesian moments (Eqs. 23-36).

Every load is linear in its Cartesian vector, so the model (:mod:`.model`) assembles
Q_ext(p, u) = sum_k B_k(p)^T u_k with u_k the load's vector (force [N] through S^T of
Eq. 20, moment [N m] through G^T of Eq. 34, or gravitational acceleration [m/s^2]), and
solvers may scale or optimize the u_k.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .element import COORDINATES_PER_ELEMENT, gradient_matrix, shape_function_matrix


def unit_direction(vector) -> np.ndarray:
    """The unit vector (3,) along a load direction or moment axis of any finite size:
    divided by its largest component first, so that |v| cannot overflow (a plain norm
    does above ~1e154). ValueError for a zero or non-finite vector."""
    v = np.asarray(vector, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"expected three finite numbers, got {vector!r}")
    largest = np.max(np.abs(v))
    if largest == 0:
        raise ValueError("must not be zero")
    v = v / largest
    return v / np.linalg.norm(v)


def angular_velocity(e: ca.SX, e_dot: ca.SX, xi: ca.SX, length) -> ca.SX:
    """omega (3,) [rad/s] of the material frame on the centre line (Eq. 29).

    From the velocity gradient L = dJ_e/dt J_e^-1 (Eq. 28), omega is the axial vector of
    its skew part (Eq. 25). J_e is linear in e, so dJ_e/dt = J_e(e_dot).
    """
    je = gradient_matrix(e, xi, 0, 0, length)
    je_dot = gradient_matrix(e_dot, xi, 0, 0, length)
    vel_grad = je_dot @ ca.inv(je)
    return 0.5 * ca.vertcat(vel_grad[2, 1] - vel_grad[1, 2], vel_grad[0, 2] - vel_grad[2, 0],
                            vel_grad[1, 0] - vel_grad[0, 1])


def velocity_transformation_function() -> ca.Function:
    """G(e, xi, length) (3 x 24) with omega = G e_dot (Eqs. 29, 56), derived by AD.

    Inputs: element coordinates e (24,), axial position xi in [0, 1], element length [m].
    """
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    e_dot = ca.SX.sym("e_dot", COORDINATES_PER_ELEMENT)
    xi = ca.SX.sym("xi")
    length = ca.SX.sym("length")
    g = ca.jacobian(angular_velocity(e, e_dot, xi, length), e_dot)
    # omega is linear in e_dot, so G does not depend on it; substitute 0 to drop it.
    g = ca.substitute(g, e_dot, ca.DM.zeros(COORDINATES_PER_ELEMENT))
    return ca.Function("G", [e, xi, length], [g], ["e", "xi", "length"], ["G"])


def gravity_generalized_forces(length: float, area: float, density: float,
                               acceleration: ca.SX) -> ca.SX:
    """Q_e = int rho S^T g dV (24,) of gravity g (3,) [m/s^2] on one element [N].

    S is linear in (y, z) and the circular section is symmetric, so only the centre line
    carries weight; three Gauss points integrate the cubic S(x, 0, 0) exactly.
    """
    xg, wg = np.polynomial.legendre.leggauss(3)
    s_mean = sum(0.5 * w * shape_function_matrix(0.5 * (x + 1), 0, 0, length)
                 for x, w in zip(xg, wg))
    return ca.DM(density * area * length * s_mean).T @ acceleration
