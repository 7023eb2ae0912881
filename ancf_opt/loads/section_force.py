"""A force that follows the section: given in the deformed section frame (t, n2, n3),
as a tendon termination or a thruster fixed to the body pushes.

F(e) = f_1 t + f_2 n2 + f_3 n3 at the point P(e) = r_c + y n2 + z n3 of the section at
xi (the frame of :func:`ancf_opt.element.kinematics.section_frame`, the one the rod strains and the
cables use; on the continuum model the material point r_c + y r_y + z r_z), with
Q_ext = (dP/de)^T F(e): the virtual work of F on the point it is applied to. F turns
with the section, so Q_ext depends on the configuration and its tangent (by AD) is not
symmetric: the load is not conservative.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import casadi as ca
import numpy as np

from ..element.kinematics import (COORDINATES_PER_ELEMENT, centre_line_gradient, directors,
                                  section_frame)
from .base import Block, ConstantBlock, ElementPoint, Mesh, NotPlanar, TermFunctions
from .routing import cable_point


@lru_cache(maxsize=None)
def section_force_functions(rigid_section: bool) -> TermFunctions:
    """Block functions of (e (24,), geometry [xi, y, z, length], f (3,) [N] in the section
    frame): R = -(dP/de)^T F(e)."""
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 4)
    f = ca.SX.sym("f", 3)
    xi, y, z, length = g[0], g[1], g[2], g[3]
    point = cable_point(e, xi, y, z, length, rigid_section)
    d2, d3 = directors(e, xi)
    t, n2, n3 = section_frame(centre_line_gradient(e, xi, length), d2, d3)
    force = f[0] * t + f[1] * n2 + f[2] * n3
    return TermFunctions.build("section_force", e, g, f, -ca.jacobian(point, e).T @ force)


@dataclass(frozen=True)
class SectionForce(ElementPoint):
    """A force [N] (3 parameters: its components along t, n2, n3 of the deformed
    section) at section coordinates (y, z) [m] of the section at ``xi`` of element
    ``element`` (0-based)."""

    n_parameters: ClassVar[int] = 3

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        return []

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        geometry = np.array([self.xi, self.y, self.z, mesh.element_lengths[self.element]])
        return [Block(section_force_functions(mesh.rigid_section),
                      mesh.element_dofs[self.element], geometry, slots)]

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        raise NotPlanar("a force in the section frame runs on the 3D element")
