"""Cartesian moments (Eqs. 23-36): Q_ext = G(e, xi, l)^T M through the velocity
transformation G of the frame the moment works on, omega = G e_dot (Eq. 56). A moment
fixed in the structure frame, or one that follows the section: M(e) = m_1 t + m_2 n2 +
m_3 n3 in the deformed section frame (:func:`ancf_opt.element.kinematics.section_frame`), as a
motor or a tendon anchored on the body applies it; it turns with the section, so its
tangent (by AD) is not symmetric: the load is not conservative."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import casadi as ca
import numpy as np

from ..element.kinematics import centre_line_gradient, directors, section_frame
from .base import Block, ConstantBlock, ElementPoint, Mesh, NotPlanar, TermFunctions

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
