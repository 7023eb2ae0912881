"""Gravity: the weight of every element, Q_e = int rho S^T g dV (3 parameters: the
gravitational acceleration g [m/s^2] in the structure frame)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from ..element.kinematics import shape_function_matrix
from .base import Block, ConstantBlock, Mesh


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


@dataclass(frozen=True)
class Gravity:
    """Gravitational acceleration [m/s^2] (3 parameters, structure frame) on every element
    and on ``point_masses``: (element (0-based), xi, mass [kg]) of rigid bodies carried on
    the centre line (spacer discs), each weighing m g at its point, Q = m S(xi)^T g."""

    n_parameters: ClassVar[int] = 3
    point_masses: tuple[tuple[int, float, float], ...] = ()

    def check(self, mesh: Mesh) -> None:
        if mesh.densities is None:
            raise ValueError("gravity needs material.density")

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        w = np.zeros((mesh.n_coordinates, 3))
        for j in range(mesh.n_elements):
            w[mesh.element_dofs[j]] += np.array(gravity_generalized_forces(
                mesh.element_lengths[j], mesh.areas[j], mesh.densities[j], ca.DM.eye(3)))
        for element, xi, mass in self.point_masses:
            w[mesh.element_dofs[element]] += mass * shape_function_matrix(
                xi, 0.0, 0.0, mesh.element_lengths[element]).T
        return [ConstantBlock(np.arange(mesh.n_coordinates), slots, w)]

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        return []

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        """All: the planar model keeps the 3D generalized forces on r and r_x (and
        refuses a scene whose forces act on the coordinates it drops)."""
        return np.ones(3, dtype=bool)
