"""Cables as loads: the potential T l(q) of a cable under tension T [N] (1 parameter),
Q_ext = -T dl/dq, its tangent -T d^2 l/dq^2 by AD (:mod:`ancf_opt.cables` has the
routing and the cable points). A cable is cut into pieces that each touch at most two
elements (spans between discs, spans within one element, channel elements), one block
per piece."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import casadi as ca
import numpy as np

from ..element.kinematics import COORDINATES_PER_ELEMENT
from .base import Block, ConstantBlock, Mesh, NotPlanar, TermFunctions
from .routing import CHANNEL_POINTS, Cable, cable_pieces, cable_point


def _piece_functions(name: str, x: ca.SX, geometry: ca.SX, length: ca.SX) -> TermFunctions:
    """A piece of length l(q) [m] under the tension T [N]: R = T dl/dq (Q_ext = -T dl/dq),
    its tangent T d^2 l/dq^2, and l as the measure (a cable's length is the sum of its
    pieces')."""
    hessian, gradient = ca.hessian(length, x)
    tension = ca.SX.sym("T", 1)
    return TermFunctions.build(name, x, geometry, tension, tension * gradient,
                               tangent=tension * hessian, measure=length)


@lru_cache(maxsize=None)
def span_functions(rigid_section: bool) -> TermFunctions:
    """Length |P_b - P_a| of a straight span between the cable points P_a of element a
    and P_b of element b: inputs (e_a e_b (48,), geometry (8,))."""
    x = ca.SX.sym("e_ab", 2 * COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 8)
    ea, eb = x[:COORDINATES_PER_ELEMENT], x[COORDINATES_PER_ELEMENT:]
    pa = cable_point(ea, g[0], g[1], g[2], g[3], rigid_section)
    pb = cable_point(eb, g[4], g[5], g[6], g[7], rigid_section)
    return _piece_functions("cable_span", x, g, ca.norm_2(pb - pa))


@lru_cache(maxsize=None)
def element_span_functions(rigid_section: bool) -> TermFunctions:
    """A straight span whose two ends lie in the same element (discs at its two nodes):
    inputs (e (24,), geometry (8,)) as for :func:`span_functions`, half the coordinates
    and a quarter of the Hessian."""
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 8)
    pa = cable_point(e, g[0], g[1], g[2], g[3], rigid_section)
    pb = cable_point(e, g[4], g[5], g[6], g[7], rigid_section)
    return _piece_functions("cable_element_span", e, g, ca.norm_2(pb - pa))


@lru_cache(maxsize=None)
def channel_functions(rigid_section: bool) -> TermFunctions:
    """A channel's length int |dC/ds| ds over one element (its share of the cable):
    inputs (e (24,), geometry (1 + 6 n_g,)); dC/ds by AD of the cable point along s."""
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 1 + 6 * CHANNEL_POINTS)
    ds = ca.SX.sym("ds")
    element_length = g[0]
    total = 0
    for k in range(CHANNEL_POINTS):
        xi, w, y, z, y_s, z_s = (g[1 + 6 * k + i] for i in range(6))
        point = cable_point(e, xi + ds / element_length, y + y_s * ds, z + z_s * ds,
                            element_length, rigid_section)
        tangent = ca.substitute(ca.jacobian(point, ds), ds, 0.0)
        total += w * ca.norm_2(tangent)
    return _piece_functions("cable_channel", e, g, total)


@dataclass(frozen=True)
class CableLoad:
    """A frictionless cable; its parameter is the tension T [N]."""

    cable: Cable

    n_parameters: ClassVar[int] = 1

    def check(self, mesh: Mesh) -> None:
        if self.cable.termination > mesh.length * (1 + 1e-12):
            raise ValueError(f"cable {self.cable.name}: terminates at "
                             f"{self.cable.termination:g} m, beyond the robot's length "
                             f"{mesh.length:g} m")

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        return []

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        """Spans between two elements, then spans within one, then channel elements."""
        pieces = cable_pieces(self.cable, mesh.element_lengths)
        dofs = mesh.element_dofs
        rigid = mesh.rigid_section
        between, within = [], []
        for (a, b), geometry in zip(pieces.spans, pieces.span_geometry):
            if a == b:
                within.append(Block(element_span_functions(rigid), dofs[a], geometry, slots))
            else:
                between.append(Block(span_functions(rigid), np.hstack([dofs[a], dofs[b]]),
                                     geometry, slots))
        channel = [Block(channel_functions(rigid), dofs[j], geometry, slots)
                   for j, geometry in zip(pieces.channel_elements, pieces.channel_geometry)]
        return between + within + channel

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        raise NotPlanar("cables run on the 3D element")
