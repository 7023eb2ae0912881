"""A commanded cable as the friction step sees it: a chain of pieces (spans between
guides, or the elements of a channel), each with its own tension, and the holes between
consecutive pieces where friction acts.

At hole k, between piece k-1 (proximal) and piece k (distal), the wrap angle is the angle
between the two pieces' directions,

    theta_k = atan2(|d_{k-1} x d_k|, d_{k-1} . d_k),

d the unit chord of a straight span, or for a channel element the unit tangent of the
cable at the element's middle (so a channel's holes sum the curve's turning between the
middles of its first and last elements: its tension is the middle's, and its command
acts at the middle of the first element; the half element at either end turns the
cable by O(h kappa), which the mesh resolves). The modulus |a x b| has no derivative at
0 (a straight cable); it is regularized as sqrt(|a x b|^2 + eps^2) - eps, eps = 1e-12,
which moves theta by at most 1e-12 rad and has derivative 0 there, a subgradient of the
exact one.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..loads import CableLoad, PieceTensions
from ..loads.cable import channel_length, channel_tangent, span_length
from ..loads.routing import cable_pieces, cable_point

WRAP_EPSILON = 1e-12
"""Regularization of |d_a x d_b| in the wrap angle [-] (module docstring)."""


@dataclass(frozen=True, eq=False)
class Chain:
    """One commanded cable: ``cable`` its index among the model's cables, ``friction``
    mu [-], ``slots`` (n,) its parameters in u ([T_0, d_1, ...] with friction, [T]
    without: then one piece, the whole cable), ``rest`` (n,) the pieces' lengths on the
    reference robot [m]; ``geometry`` maps full coordinates e to (piece lengths (n,) [m],
    wrap angles (n - 1,) [rad]) and their Jacobian (2 n - 1, n_coords)."""

    cable: int
    name: str
    friction: float
    slots: np.ndarray
    rest: np.ndarray
    geometry: ca.Function

    @property
    def n_pieces(self) -> int:
        return self.slots.size

    def evaluate(self, e: np.ndarray, jacobian: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(lengths (n,) [m], wraps (n - 1,) [rad], Jacobian (2 n - 1, n_coords) or None
        without ``jacobian``) at e."""
        if jacobian:
            values, derivative = self.geometry(e)
            derivative = derivative.full()
        else:
            values, derivative = self.values(e), None
        values = values.full().ravel()
        n = self.n_pieces
        return values[:n], values[n:], derivative

    @cached_property
    def values(self) -> ca.Function:
        """e -> (lengths, wraps) alone (the geometry's first output)."""
        e = ca.SX.sym("e", self.geometry.size1_in(0))
        return ca.Function(f"{self.geometry.name()}_values", [e], [self.geometry(e)[0]])

    @cached_property
    def tension_directions(self) -> np.ndarray:
        """(n, n) in the chain's own slots: du of a unit change of each piece's tension
        with the others held (T_0 moves every d_j the other way)."""
        out = np.eye(self.n_pieces)
        out[1:, 0] = -1.0
        return out


def _direction(piece_expression: ca.SX) -> ca.SX:
    return piece_expression / ca.norm_2(piece_expression)


def _wrap(a: ca.SX, b: ca.SX) -> ca.SX:
    cross = ca.cross(a, b)
    return ca.atan2(ca.sqrt(ca.dot(cross, cross) + WRAP_EPSILON**2) - WRAP_EPSILON,
                    ca.dot(a, b))


def chain_of(model, cable: int) -> Chain:
    """The chain of cable ``cable`` of ``model`` (a :class:`.beam.BeamModel`): its pieces
    when the cable has piece tensions (friction), else the whole cable as one piece."""
    terms = model.load_terms
    loads = [k for k, load in enumerate(terms.loads) if isinstance(load, CableLoad)]
    load = terms.loads[loads[cable]]
    slots = [terms.load_slices[loads[cable]].start]
    differences = [k for k, other in enumerate(terms.loads)
                   if isinstance(other, PieceTensions) and other.cable == load.cable]
    if differences:
        part = terms.load_slices[differences[0]]
        slots += list(range(part.start, part.stop))
    mesh = model.mesh
    rigid = mesh.rigid_section
    e = ca.SX.sym("e", mesh.n_coordinates)
    dofs = mesh.element_dofs
    pieces = cable_pieces(load.cable, mesh.element_lengths)
    lengths, directions = [], []
    for (a, b), g in zip(pieces.spans, pieces.span_geometry):
        x = e[dofs[a]] if a == b else ca.vertcat(e[dofs[a]], e[dofs[b]])
        lengths.append(span_length(x, ca.DM(g), rigid))
        ea, eb = e[dofs[a]], e[dofs[b]]
        directions.append(_direction(cable_point(eb, *g[4:8], rigid)
                                     - cable_point(ea, *g[0:4], rigid)))
    starts = np.concatenate([[0.0], np.cumsum(mesh.element_lengths)[:-1]])
    for j, g in zip(pieces.channel_elements, pieces.channel_geometry):
        lengths.append(channel_length(e[dofs[j]], ca.DM(g), rigid))
        h = mesh.element_lengths[j]
        s_mid = starts[j] + 0.5 * h
        y, z = load.cable.section_point(s_mid)
        y_s, z_s = load.cable.section_slope(s_mid)
        directions.append(_direction(channel_tangent(e[dofs[j]], h, 0.5, float(y), float(z),
                                                     float(y_s), float(z_s), rigid)))
    if not differences:
        lengths, directions = [sum(lengths)], directions[:1]
    wraps = [_wrap(a, b) for a, b in zip(directions, directions[1:])]
    values = ca.vertcat(*lengths, *wraps)
    geometry = ca.Function(f"chain_{cable}", [e], [values, ca.densify(ca.jacobian(values, e))])
    rest = np.asarray(geometry(model.reference_coordinates)[0]).ravel()[:len(lengths)]
    return Chain(cable, load.cable.name, load.cable.friction, np.array(slots), rest, geometry)
