"""Cartesian moments (Eqs. 23-36): Q_ext = G(e, xi, l)^T M through the velocity
transformation G of the frame the moment works on, omega = G e_dot (Eq. 56). A moment
fixed in the structure frame, or one that follows the section: M(e) = m_1 t + m_2 n2 +
m_3 n3 in the deformed section frame (:func:`ancf_opt.element.section_frame`), as a
motor or a tendon anchored on the body applies it; it turns with the section, so its
tangent (by AD) is not symmetric: the load is not conservative."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar, Literal, get_args

import casadi as ca
import numpy as np

from ..element import (COORDINATES_PER_ELEMENT, centre_line_gradient, directors,
                       gradient_matrix, section_frame)
from .base import Block, ConstantBlock, ElementPoint, Mesh, NotPlanar, TermFunctions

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



@lru_cache(maxsize=None)
def moment_functions(velocity_transformation: ca.Function,
                     follows_section: bool = False) -> TermFunctions:
    """The block functions of a moment M (3,) [N m] at (xi, length) of an element:
    R = -G(e, xi, length)^T M (Eq. 34), for any element's G; ``follows_section``: the
    parameters are M's components along (t, n2, n3) of the deformed section."""
    e = ca.SX.sym("e", velocity_transformation.size1_in(0))
    geometry = ca.SX.sym("geometry", 2)   # xi, element length [m]
    xi, length = geometry[0], geometry[1]
    moment = ca.SX.sym("M", 3)
    vector = moment
    if follows_section:
        d2, d3 = directors(e, xi)
        t, n2, n3 = section_frame(centre_line_gradient(e, xi, length), d2, d3)
        vector = moment[0] * t + moment[1] * n2 + moment[2] * n3
    q = velocity_transformation(e, xi, length).T @ vector
    return TermFunctions.build("section_moment_forces" if follows_section
                               else "moment_forces", e, geometry, moment, -q)


@dataclass(frozen=True)
class Moment(ElementPoint):
    """A Cartesian moment [N m] (3 parameters, structure frame) on the centre line at
    ``xi`` of element ``element`` (0-based), through G (Eq. 34); y, z unused."""

    n_parameters: ClassVar[int] = 3

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        return []

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        return [Block(moment_functions(mesh.velocity_transformation),
                      mesh.element_dofs[self.element],
                      np.array([self.xi, mesh.element_lengths[self.element]]), slots)]

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        """Only the component about the plane normal: the planar element has no torsion
        or out-of-plane bending."""
        return np.arange(3) == normal_axis


@dataclass(frozen=True)
class SectionMoment(ElementPoint):
    """A moment [N m] that follows the section (3 parameters: its components along t,
    n2, n3 of the deformed section) on the centre line at ``xi`` of element ``element``
    (0-based), through G (Eq. 34); y, z unused."""

    n_parameters: ClassVar[int] = 3

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        return []

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        return [Block(moment_functions(mesh.velocity_transformation, True),
                      mesh.element_dofs[self.element],
                      np.array([self.xi, mesh.element_lengths[self.element]]), slots)]

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        raise NotPlanar("a moment in the section frame runs on the 3D element")
