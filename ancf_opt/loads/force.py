"""Point forces (Eq. 20): a force F [N] at a material point, Q_ext = S(x, y, z)^T F."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..element.kinematics import shape_function_matrix
from .base import Block, ConstantBlock, ElementPoint, Mesh


@dataclass(frozen=True)
class PointForce(ElementPoint):
    """A force [N] (3 parameters, structure frame) at the material point (xi l, y, z)
    of element ``element`` (0-based; y, z [m] in the reference section)."""

    n_parameters: ClassVar[int] = 3

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        s = shape_function_matrix(self.xi, self.y, self.z, mesh.element_lengths[self.element])
        return [ConstantBlock(mesh.element_dofs[self.element], slots, s.T)]

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        return []

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        """All: the planar model keeps the 3D generalized forces on r and r_x (and
        refuses a force off the centre line)."""
        return np.ones(3, dtype=bool)
