"""What every load is: the protocol a load kind implements and the blocks it gives.

A load turns its parameters (a slice of the load vector u: a force [N], a moment [N m],
an acceleration [m/s^2], a tension [N]) into generalized external forces Q_ext (Eq. 36).
Every load is linear in its parameters. It gives either

* constant blocks: Q_ext = M u_slots on fixed coordinates, M independent of the
  configuration (point forces, gravity), or
* blocks whose contribution depends on the configuration: element coordinates q (its
  ``dofs``), fixed ``geometry`` and the parameters, through one CasADi function set
  (:class:`TermFunctions`) shared by all blocks of that form (moments through G, cable
  pieces, forces that follow the section).

The model (:mod:`ancf_opt.model`) batches the blocks by their functions and every back
end (numpy, symbolic, compiled) loops over the batches: a new load kind is one module
that implements :class:`Load`, and its scene keys.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np


class NotPlanar(ValueError):
    """The planar element cannot represent this model; the message says why."""


@dataclass(frozen=True)
class Mesh:
    """What a load needs of the model it acts on.

    element_dofs (n_elements, k_e): global coordinate numbers of each element (B1);
    element_lengths (n_elements,) [m]; areas (n_elements,) [m^2]; densities
    (n_elements,) [kg/m^3] or None; n_coordinates: size of the full coordinate vector;
    velocity_transformation: G(e, xi, length) of the element (Eq. 56); rigid_section:
    whether the section stays rigid (the rod models) or deforms (the continuum model)."""

    element_dofs: np.ndarray
    element_lengths: np.ndarray
    areas: np.ndarray
    densities: np.ndarray | None
    n_coordinates: int
    velocity_transformation: ca.Function
    rigid_section: bool

    @property
    def n_elements(self) -> int:
        return self.element_lengths.size

    @property
    def length(self) -> float:
        """Robot length L [m]."""
        return float(np.sum(self.element_lengths))


@dataclass(frozen=True, eq=False)
class TermFunctions:
    """The functions of one form of configuration-dependent block, of (q (k,), geometry
    (w,), parameters (m,)): ``residual`` R = -Q_ext (k,) [N, N m], the block's share of
    the residual Q_k - Q_ext; ``tangent`` (R, dR/dq (k, k)); ``parameter_jacobian``
    dR/dparameters (k, m) (R is linear in them); ``measure``, if the form has one, a
    scalar of (q, geometry) that outputs sum per load (a cable piece's length [m]);
    ``hessian`` (q, geometry, parameters, lam (k,)) -> d^2 (lam . R) / dz^2 (k + m, k + m),
    z = [q; parameters], for an inverse solve's exact second derivatives."""

    name: str
    residual: ca.Function
    tangent: ca.Function
    parameter_jacobian: ca.Function
    measure: ca.Function | None = None
    expressions: tuple = field(default=(), repr=False)
    """(q, geometry, parameters, R): the symbols and the residual expression, kept for
    the Hessian, which only an inverse solve builds."""

    @cached_property
    def hessian(self) -> ca.Function:
        q, geometry, parameters, residual = self.expressions
        lam = ca.SX.sym("lam", q.numel())
        return ca.Function(self.name + "_hessian", [q, geometry, parameters, lam],
                           [ca.densify(ca.hessian(ca.dot(lam, residual),
                                                  ca.vertcat(q, parameters))[0])])

    @staticmethod
    def build(name: str, q: ca.SX, geometry: ca.SX, parameters: ca.SX, residual: ca.SX,
              tangent: ca.SX | None = None, measure: ca.SX | None = None) -> "TermFunctions":
        """From the block's residual expression R(q, geometry, parameters); ``tangent``
        dR/dq where the caller has a cheaper form than the Jacobian of R."""
        inputs = [q, geometry, parameters]
        tangent = ca.jacobian(residual, q) if tangent is None else tangent
        return TermFunctions(
            name,
            ca.Function(name, inputs, [residual]),
            ca.Function(name + "_tangent", inputs, [residual, tangent]),
            ca.Function(name + "_parameters", inputs, [ca.jacobian(residual, parameters)]),
            None if measure is None else ca.Function(name + "_measure", [q, geometry],
                                                     [measure]),
            (q, geometry, parameters, residual))


@dataclass(frozen=True)
class Block:
    """One configuration-dependent share of a load: its functions, global dofs (k,),
    geometry (w,) and the indices (m,) of its parameters in u."""

    functions: TermFunctions
    dofs: np.ndarray
    geometry: np.ndarray
    slots: np.ndarray


@dataclass(frozen=True)
class ConstantBlock:
    """A constant share: Q_ext[dofs] += matrix @ u[slots], matrix (k, m)."""

    dofs: np.ndarray
    slots: np.ndarray
    matrix: np.ndarray


@dataclass(frozen=True)
class ElementPoint:
    """Where a load acts on the mesh: element ``element`` (0-based) at ``xi`` in [0, 1],
    section coordinates (y, z) [m]; ``check`` that the element exists."""

    element: int
    xi: float = 0.0
    y: float = 0.0
    z: float = 0.0

    def check(self, mesh: Mesh) -> None:
        if not 0 <= self.element < mesh.n_elements:
            raise ValueError(f"{type(self).__name__} on element {self.element}: the mesh "
                             f"has {mesh.n_elements} elements")


@runtime_checkable
class Load(Protocol):
    """A load kind. ``n_parameters``: entries of u it takes (3 for a vector, 1 for a
    tension)."""

    n_parameters: int

    def check(self, mesh: Mesh) -> None:
        """ValueError naming the load if it does not fit the mesh."""

    def constant_blocks(self, mesh: Mesh, slots: np.ndarray) -> list[ConstantBlock]:
        """Its configuration-independent shares, parameters at ``slots`` (n_parameters,)."""

    def blocks(self, mesh: Mesh, slots: np.ndarray) -> list[Block]:
        """Its configuration-dependent shares."""

    def planar_parameters(self, normal_axis: int) -> np.ndarray:
        """(n_parameters,) bool: which parameters the planar element (plane normal along
        structure axis ``normal_axis``) carries; NotPlanar if it cannot carry the load."""


@dataclass(frozen=True)
class Batch:
    """All blocks of one form: dofs (n, k), geometry (n, w), slots (n, m) into u, and the
    index (n,) of the load each block belongs to."""

    functions: TermFunctions
    dofs: np.ndarray
    geometry: np.ndarray
    slots: np.ndarray
    loads: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def count(self) -> int:
        return self.dofs.shape[0]


def batch_blocks(blocks: list[tuple[int, Block]]) -> tuple[Batch, ...]:
    """Blocks (load index, block) grouped by their functions, in order of first
    appearance: one mapped or compiled call per batch."""
    groups: dict[int, list[tuple[int, Block]]] = {}
    for load, block in blocks:
        groups.setdefault(id(block.functions), []).append((load, block))
    out = []
    for members in groups.values():
        functions = members[0][1].functions
        out.append(Batch(functions,
                         np.array([b.dofs for _, b in members], dtype=int),
                         np.array([b.geometry for _, b in members], dtype=float),
                         np.array([b.slots for _, b in members], dtype=int),
                         np.array([k for k, _ in members], dtype=int)))
    return tuple(out)
