"""How a cable's routing enters the equilibrium: the derivatives of its length l(q) and
of its residual share T dl/dq with respect to its angle in the section and its offset
from the centre line, by AD of the cable pieces' length functions through their
geometry input (the holes' section coordinates y, z, and along a channel dy/ds, dz/ds).

Turning a cable by d phi moves every hole by (dy, dz) = (-z, y) d phi; its offset
parameter rho_0 (the base's; a converging cable's end offset keeps its ratio to it)
scales every hole's (y, z) by rho / rho_0."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..loads import CableLoad
from ..model.beam import BeamModel

SPAN_GEOMETRY = 8
"""Entries of a straight span's geometry: (xi, y, z, l) at each end."""


@lru_cache(maxsize=None)
def _length_derivatives(measure: ca.Function) -> ca.Function:
    """(q (k,), geometry (w,)) -> (d^2 l / dq dgeometry (k, w), dl/dgeometry (1, w)) of
    a piece's length function."""
    q = ca.SX.sym("q", measure.size1_in(0))
    g = ca.SX.sym("g", measure.size1_in(1))
    length = measure(q, g)
    return ca.Function("cable_geometry", [q, g],
                       [ca.jacobian(ca.gradient(length, q), g), ca.jacobian(length, g)])


def _directions(geometry: np.ndarray, offset: float) -> np.ndarray:
    """(w, 2): d geometry / d angle [m/rad] and d geometry / d offset [-] of a piece."""
    out = np.zeros((geometry.size, 2))
    if geometry.size == SPAN_GEOMETRY:
        pairs = [(1, 2), (5, 6)]
    else:   # a channel element: [l, (xi, w, y, z, y_s, z_s) per Gauss point]
        points = (geometry.size - 1) // 6
        pairs = [(3 + 6 * k + d, 4 + 6 * k + d) for k in range(points) for d in (0, 2)]
    for y, z in pairs:
        out[y, 0], out[z, 0] = -geometry[z], geometry[y]
        out[y, 1], out[z, 1] = geometry[y] / offset, geometry[z] / offset
    return out


@dataclass(frozen=True)
class CableRouting:
    """A cable's pieces on a model, ready for :meth:`derivatives`: each piece's dofs,
    geometry, length-derivative function and geometry directions (built once per model
    and cable)."""

    pieces: tuple[tuple[np.ndarray, np.ndarray, ca.Function, np.ndarray], ...]

    @staticmethod
    def of(model: BeamModel, cable: int) -> "CableRouting":
        """The routing of the model's cable ``cable`` (its index among the cables)."""
        load = [load for load in model.loads if isinstance(load, CableLoad)][cable]
        return CableRouting(tuple(
            (block.dofs, np.asarray(block.geometry, dtype=float),
             _length_derivatives(block.functions.measure),
             _directions(np.asarray(block.geometry, dtype=float), load.cable.offset))
            for block in load.blocks(model.mesh, np.zeros(1, dtype=int))))

    def derivatives(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """At full coordinates e (n_coords,): (d(dl/dq)/d(angle, offset) (n_coords, 2)
        [1/rad, 1/m], dl/d(angle, offset) (2,) [m/rad, -]). The residual's share of the
        cable under tension T changes by T times the first."""
        d_gradient = np.zeros((e.size, 2))
        d_length = np.zeros(2)
        for dofs, geometry, function, directions in self.pieces:
            second, first = function(e[dofs], geometry)
            np.add.at(d_gradient, dofs, np.array(second) @ directions)
            d_length += (np.array(first) @ directions).ravel()
        return d_gradient, d_length
