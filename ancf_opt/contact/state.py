"""The contact at an equilibrium (:class:`ContactState`) and the forward result that
carries it (:class:`ContactResult`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..statics.forward import ForwardResult
from .candidates import ContactPoints
from .obstacles import Obstacle


@dataclass(frozen=True)
class ContactState:
    """The contact at an equilibrium, per candidate (m) and obstacle (n_o):
    ``gaps`` (m, n_o) [m] (surface to obstacle), ``forces`` (m, n_o) [N] (normal
    contact forces lambda >= 0), ``normals`` (m, n_o, 3) (the obstacle's outward
    normals, the forces' directions), ``positions`` (m, 3) [m] (the candidates'
    centre-line points); ``points`` the candidates, ``obstacles`` the obstacles;
    ``complementarity`` max |lambda g| /
    (force scale x L) [-]; ``smallest_gap`` [m] over the whole centre line (every
    element projected onto every obstacle, and every disc)."""

    points: ContactPoints
    obstacles: tuple[Obstacle, ...]
    gaps: np.ndarray
    forces: np.ndarray
    normals: np.ndarray
    positions: np.ndarray
    complementarity: float
    smallest_gap: float

    @property
    def active(self) -> np.ndarray:
        """(m, n_o) bool: the candidates in contact (force > 0)."""
        return self.forces > 0

    @property
    def resultant(self) -> np.ndarray:
        """(3,) [N]: the sum of the contact forces on the robot."""
        return np.einsum("ko,koi->i", self.forces, self.normals)


@dataclass
class ContactResult(ForwardResult):
    """A forward result with its contact state (None when it did not converge)."""

    contact: ContactState | None = None


def contact_of(result: ForwardResult) -> ContactState | None:
    """The contact state of a forward result: None without obstacles or convergence."""
    return result.contact if isinstance(result, ContactResult) else None
