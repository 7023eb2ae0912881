"""The rotation a moment works on: the velocity transformation G of Eq. 56, omega = G
e_dot, of the element's material frame at a point of its centre line (Eqs. 25-29), for
the paper's gradient frame or the cross-section's directors (:data:`MomentFrame`)."""
from __future__ import annotations

from functools import lru_cache
from typing import Literal, get_args

import casadi as ca

from .kinematics import COORDINATES_PER_ELEMENT, gradient_matrix

MomentFrame = Literal["gradients", "section"]
MOMENT_FRAMES = get_args(MomentFrame)


def _frame(e, xi, length, moment_frame: MomentFrame) -> ca.SX:
    """The frame whose rotation a moment works on, at the centre line at xi:
    ``gradients``, J_e = [r_x, r_y, r_z] (Eq. 28); ``section``, [d2 x d3, d2, d3], the
    cross-section's directors alone."""
    je = gradient_matrix(e, xi, 0, 0, length)
    if moment_frame == "gradients":
        return je
    return ca.horzcat(ca.cross(je[:, 1], je[:, 2]), je[:, 1], je[:, 2])


def angular_velocity(e: ca.SX, e_dot: ca.SX, xi: ca.SX, length,
                     moment_frame: MomentFrame = "gradients") -> ca.SX:
    """omega (3,) [rad/s] of the material frame on the centre line (Eq. 29).

    From the velocity gradient L = dF/dt F^-1 (Eq. 28 with F = J_e), omega is the axial
    vector of its skew part (Eq. 25); dF/dt = (dF/de) e_dot. ``moment_frame``: see
    :func:`velocity_transformation_function`.
    """
    frame = _frame(e, xi, length, moment_frame)
    frame_dot = ca.reshape(ca.jtimes(ca.vec(frame), e, e_dot), 3, 3)
    vel_grad = frame_dot @ ca.inv(frame)
    return 0.5 * ca.vertcat(vel_grad[2, 1] - vel_grad[1, 2], vel_grad[0, 2] - vel_grad[2, 0],
                            vel_grad[1, 0] - vel_grad[0, 1])


@lru_cache(maxsize=None)
def velocity_transformation_function(moment_frame: MomentFrame = "gradients") -> ca.Function:
    """G(e, xi, length) (3 x 24) with omega = G e_dot (Eqs. 29, 56), derived by AD.

    Inputs: element coordinates e (24,), axial position xi in [0, 1], element length [m].
    ``gradients`` (the paper): omega of J_e = [r_x, r_y, r_z], so a moment works on the
    centre line's slope and the directors together. ``section``: omega of the frame
    [d2 x d3, d2, d3] of the directors, so a moment turns the cross-section as a couple
    on the end face does. The two agree where the directors stay unit and normal to
    r_x (the structural model, to its penalty); on the continuum element, whose
    directors may shear against r_x, the paper's G loads the shear of the element that
    carries the moment, a boundary layer whose strain grows as 1/l under refinement.
    """
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    e_dot = ca.SX.sym("e_dot", COORDINATES_PER_ELEMENT)
    xi = ca.SX.sym("xi")
    length = ca.SX.sym("length")
    g = ca.jacobian(angular_velocity(e, e_dot, xi, length, moment_frame), e_dot)
    # omega is linear in e_dot, so G does not depend on it; substitute 0 to drop it.
    g = ca.substitute(g, e_dot, ca.DM.zeros(COORDINATES_PER_ELEMENT))
    return ca.Function("G" if moment_frame == "gradients" else "G_section", [e, xi, length],
                       [g], ["e", "xi", "length"], ["G"])
