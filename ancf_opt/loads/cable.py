"""Cables as loads: the potential T l(q) of a cable under tension T [N] (1 parameter),
Q_ext = -T dl/dq, its tangent -T d^2 l/dq^2 by AD (:mod:`.routing` has the routing and
the cable points). A cable is cut into pieces that each touch at most two elements
(spans between discs, spans within one element, channel elements), one block per piece.

A cable with friction at its guides carries its own tension in every piece, T_0 + d_j in
piece j (d_0 = 0): the :class:`CableLoad` takes T_0, a :class:`PieceTensions` load the
d_j. The virtual work of the tensions is still sum_j T_j dl_j (the guides take the
differences, friction included). With every d_j = 0 the cable is the frictionless one;
:mod:`ancf_opt.friction` finds the d_j of the capstan law and the stick/slip history."""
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


def span_length(x: ca.SX, g: ca.SX, rigid_section: bool) -> ca.SX:
    """|P_b - P_a| [m] of the span geometry g (8,) with the ends' element coordinates x:
    (e_a e_b) (48,), or e (24,) when both ends lie in one element."""
    k = COORDINATES_PER_ELEMENT
    ea, eb = (x[:k], x[k:]) if x.numel() == 2 * k else (x, x)
    pa = cable_point(ea, g[0], g[1], g[2], g[3], rigid_section)
    pb = cable_point(eb, g[4], g[5], g[6], g[7], rigid_section)
    return ca.norm_2(pb - pa)


@lru_cache(maxsize=None)
def span_functions(rigid_section: bool) -> TermFunctions:
    """Length |P_b - P_a| of a straight span between the cable points P_a of element a
    and P_b of element b: inputs (e_a e_b (48,), geometry (8,))."""
    x = ca.SX.sym("e_ab", 2 * COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 8)
    return _piece_functions("cable_span", x, g, span_length(x, g, rigid_section))


@lru_cache(maxsize=None)
def element_span_functions(rigid_section: bool) -> TermFunctions:
    """A straight span whose two ends lie in the same element (discs at its two nodes):
    inputs (e (24,), geometry (8,)) as for :func:`span_functions`, half the coordinates
    and a quarter of the Hessian."""
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 8)
    return _piece_functions("cable_element_span", e, g, span_length(e, g, rigid_section))


def channel_tangent(e: ca.SX, element_length, xi, y, z, y_s, z_s, rigid_section: bool):
    """dC/ds (3,) [-] of a channel cable at xi of an element of coordinates e (24,), its
    section point (y, z) [m] and slopes (dy/ds, dz/ds) [-] there: by AD along s."""
    ds = ca.SX.sym("ds")
    point = cable_point(e, xi + ds / element_length, y + y_s * ds, z + z_s * ds,
                        element_length, rigid_section)
    return ca.substitute(ca.jacobian(point, ds), ds, 0.0)


def channel_length(e: ca.SX, g: ca.SX, rigid_section: bool) -> ca.SX:
    """int |dC/ds| ds [m] over one element by Gauss-Legendre: geometry g (1 + 6 n_g,)."""
    total = 0
    for k in range(CHANNEL_POINTS):
        xi, w, y, z, y_s, z_s = (g[1 + 6 * k + i] for i in range(6))
        total += w * ca.norm_2(channel_tangent(e, g[0], xi, y, z, y_s, z_s, rigid_section))
    return total


@lru_cache(maxsize=None)
def channel_functions(rigid_section: bool) -> TermFunctions:
    """A channel's length int |dC/ds| ds over one element (its share of the cable):
    inputs (e (24,), geometry (1 + 6 n_g,)); dC/ds by AD of the cable point along s."""
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    g = ca.SX.sym("geometry", 1 + 6 * CHANNEL_POINTS)
    return _piece_functions("cable_channel", e, g, channel_length(e, g, rigid_section))


def piece_count(cable: Cable, element_lengths: np.ndarray) -> int:
    """Pieces of ``cable`` on a mesh of these element lengths (n_elements,) [m]: its
    spans, or the elements its channel runs through."""
    pieces = cable_pieces(cable, element_lengths)
    return len(pieces.spans) + len(pieces.channel_elements)


def _piece_blocks(cable: Cable, mesh: Mesh) -> list[tuple[TermFunctions, np.ndarray,
                                                           np.ndarray]]:
    """(functions, dofs, geometry) of every piece of ``cable``, in order along it."""
    pieces = cable_pieces(cable, mesh.element_lengths)
    dofs = mesh.element_dofs
    rigid = mesh.rigid_section
    out = [(element_span_functions(rigid), dofs[a], geometry) if a == b else
           (span_functions(rigid), np.hstack([dofs[a], dofs[b]]), geometry)
           for (a, b), geometry in zip(pieces.spans, pieces.span_geometry)]
    return out + [(channel_functions(rigid), dofs[j], geometry)
                  for j, geometry in zip(pieces.channel_elements, pieces.channel_geometry)]


def _check_termination(cable: Cable, mesh: Mesh) -> None:
    if cable.termination > mesh.length * (1 + 1e-12):
        raise ValueError(f"cable {cable.name}: terminates at {cable.termination:g} m, beyond "
                         f"the robot's length {mesh.length:g} m")


@dataclass(frozen=True)
class CableLoad:
    """A cable; its parameter is the tension T [N] (of its first piece, with friction)."""

    cable: Cable

    n_parameters: ClassVar[int] = 1

    def check(self, mesh: Mesh) -> None:
        _check_termination(self.cable, mesh)

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        return []

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        """Spans between two elements, then spans within one, then channel elements."""
        blocks = [Block(f, dofs, geometry, slots) for f, dofs, geometry in
                  _piece_blocks(self.cable, mesh)]
        # In 0.18's order (summation order, so round-off, unchanged).
        return sorted(blocks, key=lambda b: (b.functions.name == "cable_element_span",
                                             b.functions.name == "cable_channel"))

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        raise NotPlanar("cables run on the 3D element")


@dataclass(frozen=True)
class PieceTensions:
    """The tension differences of a cable with friction: parameters d_1 .. d_{n-1} [N],
    piece j carrying T_0 + d_j (T_0 its :class:`CableLoad`'s); ``pieces`` n, its
    :func:`piece_count` on the mesh. Kept after every other load in u, so that a load
    vector without them (zeros) is the frictionless cable."""

    cable: Cable
    pieces: int

    @property
    def n_parameters(self) -> int:
        return self.pieces - 1

    def check(self, mesh: Mesh) -> None:
        _check_termination(self.cable, mesh)
        if self.pieces != piece_count(self.cable, mesh.element_lengths):
            raise ValueError(f"cable {self.cable.name}: {self.pieces} pieces, but it has "
                             f"{piece_count(self.cable, mesh.element_lengths)} on this mesh")

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        return []

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        """Piece j (1..n-1) under d_j (slots[j - 1])."""
        return [Block(f, dofs, geometry, slots[j - 1:j]) for j, (f, dofs, geometry) in
                enumerate(_piece_blocks(self.cable, mesh)) if j > 0]

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        raise NotPlanar("cables run on the 3D element")
