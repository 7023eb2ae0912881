"""The discretized robot: mesh, connectivity (B1), boundary conditions (B2), loads (Eq. 36).

A :class:`BeamModel` owns numbers only (reference coordinates, element properties, which
coordinates are free, the loads) and the CasADi element functions built once from its
elastic model. Solvers ask it for

* the residual Q(p, u) = Q_k(p) - Q_ext(p, u) of Eq. 38 and its exact tangent, assembled
  numerically from element functions mapped over all elements (banded storage);
* a symbolic residual Function R(p, u) (MX, built from the same mapped element function)
  for CasADi's rootfinder and for optimization.

Coordinates are numbered node by node (12 per node, Eq. 1); element j joins nodes j and
j + 1, so the connectivity B1 is a slice and the tangent is banded (half-bandwidth 23,
wider only where a cable span joins elements further apart).
p is the vector of free coordinates (B2 selects them); u is the vector of all load
parameters, 3 per Cartesian load (force [N], moment [N m] or gravitational acceleration
[m/s^2]) and 1 per cable (its tension [N]).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import casadi as ca
import numpy as np

from ..core.arguments import real_array
from ..element.elastic import PROPERTY_NAMES, ElasticModel, resolved_section_integral
from ..element.element_functions import ElementFunctions
from ..element.kinematics import (COORDINATES_PER_NODE, GRADIENT_X, hermite, hermite_interpolation,
                                  straight_elements)
from ..element.rotation import velocity_transformation_function
from ..loads import Load, Mesh
from ..loads.routing import Cable
from .back_ends import BackEnds
from .dofs import BandPattern, Discretization, FreeMap
from .evaluation import Evaluation
from .load_terms import LoadTerms


@dataclass
class BeamModel:
    """A cantilevered ANCF beam: numbers plus element functions built once.

    reference_coordinates (12 * n_nodes,) [m, -]: e0 in the structure frame.
    properties (n_elements, 5): PROPERTY_NAMES per element [m, Pa, -, m, m].
    fixed (12 * n_nodes,) bool: coordinates held at their reference value (B2).
    stretched_nodes: nodes (0-based) whose slope r_x is held in its reference direction
    but free in length (a clamp that holds the section, not the axial strain under it;
    their r_x must be fixed): :class:`.dofs.FreeMap`.
    loads: the loads (:class:`.loads.Load`), their parameters in u in this order;
    densities (n_elements,) [kg/m^3] matter only with gravity.
    compile: evaluate the numeric element functions as compiled C (:mod:`.codegen`);
    where compiling fails the model evaluates in CasADi's VM and says why in
    ``compile_fallback`` (with a warning).
    """

    coordinates_per_node: ClassVar[int] = COORDINATES_PER_NODE
    dimension: ClassVar[int] = 3
    """Components of a position (the first ``dimension`` coordinates of a node)."""

    reference_coordinates: np.ndarray
    properties: np.ndarray
    elastic: ElasticModel
    fixed: np.ndarray
    loads: list[Load] = field(default_factory=list)
    densities: np.ndarray | None = None
    compile: bool = False
    stretched_nodes: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self.reference_coordinates = np.asarray(self.reference_coordinates, dtype=float)
        self.properties = np.atleast_2d(np.asarray(self.properties, dtype=float))
        self.fixed = np.asarray(self.fixed, dtype=bool)
        _check_sizes(self)
        self.elastic = resolved_section_integral(
            self.elastic, lambda: straight_elements(self.reference_coordinates,
                                                    self.properties[:, 0]))
        for load in self.loads:
            if not isinstance(load, Load):
                raise TypeError(f"loads: expected loads (ancf_opt.loads), got "
                                f"{type(load).__name__}")
            load.check(self.mesh)

    # -- sizes and index maps -------------------------------------------------------
    @property
    def n_elements(self) -> int:
        return self.properties.shape[0]

    @property
    def coordinates_per_element(self) -> int:
        return 2 * self.coordinates_per_node

    @cached_property
    def free_map(self) -> FreeMap:
        """e = held + W p: the free coordinates p of the boundary conditions (B2)."""
        slopes = [self.coordinates_per_node * node + GRADIENT_X + np.arange(3)
                  for node in self.stretched_nodes]
        return FreeMap.build(self.reference_coordinates, self.fixed,
                             np.array(slopes, dtype=int).reshape(-1, 3))

    @property
    def n_free(self) -> int:
        return self.free_map.n_free

    @cached_property
    def element_dofs(self) -> np.ndarray:
        """(n_elements, 24) global coordinate numbers of each element (connectivity B1)."""
        return (self.coordinates_per_node * np.arange(self.n_elements)[:, None]
                + np.arange(self.coordinates_per_element)[None, :])

    @cached_property
    def mesh(self) -> Mesh:
        """What the loads see of this model."""
        r_out, r_in = self.properties[:, 3], self.properties[:, 4]
        return Mesh(self.element_dofs, self.properties[:, 0], np.pi * (r_out**2 - r_in**2),
                    self.densities, self.reference_coordinates.size,
                    self.velocity_transformation, self.elastic.rigid_section)

    def nodal_coordinates(self, p: np.ndarray) -> np.ndarray:
        """Full coordinate vector e (12 * n_nodes,) from the free coordinates p (B2)."""
        return self.free_map.coordinates(p)

    def free_coordinates(self, e: np.ndarray) -> np.ndarray:
        """p = W^T e, the free part of a full coordinate vector e."""
        return self.free_map.reduce(e)

    def node_positions(self, e: np.ndarray) -> np.ndarray:
        """(n_nodes, dimension) nodal positions [m] of a full coordinate vector."""
        return np.asarray(e).reshape(-1, self.coordinates_per_node)[:, :self.dimension]

    def centre_line(self, e: np.ndarray, arc: np.ndarray) -> np.ndarray:
        """(m, dimension) centre-line points [m] at reference arc positions ``arc`` (m,)
        [m] in [0, L] of a full coordinate vector e (:func:`centre_line_at`)."""
        return centre_line_at(self, e, arc)

    def tip_position(self, e: np.ndarray) -> np.ndarray:
        """(dimension,) position [m] of the last node of a full coordinate vector."""
        return np.asarray(e)[-self.coordinates_per_node:][:self.dimension]

    @cached_property
    def tip_index(self) -> np.ndarray:
        """(dimension,) index into p of the tip position's components, -1 where fixed."""
        return self.free_map.index[-self.coordinates_per_node:][:self.dimension]

    @cached_property
    def position_mask(self) -> np.ndarray:
        """(n_coords,) bool: which coordinates are position components (the rest are
        dimensionless gradients)."""
        node = np.arange(self.coordinates_per_node) < self.dimension
        return np.tile(node, self.n_elements + 1)

    @cached_property
    def free_position_mask(self) -> np.ndarray:
        """(n_free,) bool: which free coordinates are positions [m] (the rest gradients)."""
        return self.position_mask[self.free_map.representative]

    @property
    def length(self) -> float:
        """Robot length L [m]: the sum of the element lengths."""
        return float(np.sum(self.properties[:, 0]))

    @property
    def bending_stiffness(self) -> np.ndarray:
        """(n_elements,) E I [N m^2] per element, I = pi (R_o^4 - R_i^4) / 4."""
        young, r_out, r_in = (self.properties[:, PROPERTY_NAMES.index(name)]
                              for name in ("youngs_modulus", "outer_radius", "inner_radius"))
        return young * np.pi * (r_out**4 - r_in**4) / 4

    def prepare(self) -> None:
        """Build (and, with ``compile``, compile) the numeric functions now, not on first use."""
        self.evaluation.prepare()
        self.load_terms.prepare()
        _ = self.back_ends.assembly

    # -- element functions -------------------------------------------------------------
    @cached_property
    def element_functions(self) -> ElementFunctions:
        return ElementFunctions.build(self.elastic)

    @cached_property
    def evaluation(self) -> Evaluation:
        """How the element functions are evaluated (compiled or in the VM) and
        assembled (:class:`.evaluation.Evaluation`)."""
        return Evaluation(self.elastic, self.element_functions, self.n_elements, self.compile)

    @cached_property
    def back_ends(self) -> BackEnds:
        """What evaluates this model (:class:`.back_ends.BackEnds`), built from its data."""
        return BackEnds(Discretization(self.reference_coordinates, self.element_dofs,
                                       self.element_reference, self.properties,
                                       self.free_map, self.band_pattern),
                        self.evaluation, self.load_terms)

    @property
    def compiled(self) -> bool:
        """Whether numeric functions are compiled: asked for and not fallen back."""
        return self.evaluation.compiled

    @property
    def compile_fallback(self) -> str | None:
        """Why compiling failed, when it did (the functions then run in CasADi's VM)."""
        return self.evaluation.fallback

    @cached_property
    def element_reference(self) -> np.ndarray:
        """(24, n_elements) reference coordinates of every element."""
        return self.reference_coordinates[self.element_dofs].T

    @property
    def velocity_transformation(self) -> ca.Function:
        """G(e, xi, length) (3 x coordinates_per_element): omega = G e_dot (Eq. 56)."""
        return velocity_transformation_function(self.elastic.moment_frame)

    # -- loads -------------------------------------------------------------------------
    @cached_property
    def load_terms(self) -> LoadTerms:
        """The loads as the back ends see them: parameter slices, constant matrix,
        batches (:class:`.load_terms.LoadTerms`)."""
        return LoadTerms(self.loads, self.mesh, self.evaluation.evaluated)

    @property
    def n_load_parameters(self) -> int:
        return self.load_terms.n_parameters

    def load_matrix(self, e: np.ndarray) -> np.ndarray:
        """dQ_ext/du (n_free, n_load_parameters) [N/N, N/(m/s^2), N m/N m, N/N] at e.

        Every load is linear in its parameters, so this matrix maps load vectors to
        external generalized forces exactly: Q_ext(e, u) = load_matrix(e) @ u. Forces
        and gravity give constant columns; a moment's columns are G(e)^T (Eq. 34), a
        cable's column is -dl/dq.
        """
        return self.free_map.reduce(self.load_terms.matrix(e))

    @property
    def cables(self) -> list[Cable]:
        """The cables of the cable loads, in order."""
        return self.load_terms.cables

    def cable_lengths(self, e: np.ndarray) -> np.ndarray:
        """(n_cables,) length l(q) [m] of every cable, in the order of the cable loads."""
        e = real_array(e, "e (the full nodal coordinates)", self.reference_coordinates.shape)
        return self.load_terms.cable_lengths(e)

    # -- numeric residual and tangent --------------------------------------------------
    def stresses(self, e: np.ndarray, de: np.ndarray | None = None) -> np.ndarray:
        """C (s - s_0 + B de) per element (n_s, n_elements); de = 0 gives the true stresses."""
        return self.back_ends.active.stresses(e, de)

    def residual(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q(p, u) = Q_k - Q_ext restricted to the free coordinates (n_free,)."""
        return self.back_ends.active.residual(p, u)

    def generalized_forces(self, e: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q_k - Q_ext (n_coords,) [N, N m] at full coordinates e on every coordinate: at
        an equilibrium the held rows are what the supports take (their reactions with the
        sign reversed). Evaluated in numpy (checks and reports, not the Newton loop)."""
        return self.back_ends.numpy.full_residual(e, u)

    def residual_and_tangent(self, p: np.ndarray, u: np.ndarray, sigma: np.ndarray):
        """(Q (n_free,), banded tangent dQ/dp in the layout of LAPACK's gbtrf: (3 b + 1,
        n_free), Fortran order, K[i, j] at [2 b + i - j, j], the first b rows left for the
        factorization's fill-in), b the :attr:`half_bandwidth`.

        The geometric part of the tangent uses the given stresses sigma (n_s, n_elements):
        C (s - s_0) gives the exact Jacobian, a linearized prediction the mixed
        (MIP) Newton iteration.
        """
        return self.back_ends.active.residual_and_tangent(p, u, sigma)

    @cached_property
    def band_pattern(self) -> BandPattern:
        """Where the tangent's entries land in the band: the element stiffness, then each
        load batch, in the order residual_and_tangent concatenates them; the pattern is
        fixed, so it is computed once."""
        return BandPattern.build([self.element_dofs] + [b.dofs for b in self.load_terms.batches],
                                 self.free_map)

    @property
    def half_bandwidth(self) -> int:
        """b: the tangent couples free coordinates at most b apart in p."""
        return self.band_pattern.half_bandwidth

    # -- symbolic residual --------------------------------------------------------------
    @cached_property
    def residual_function(self) -> ca.Function:
        """R(p, u) (MX Function) = Q_k(p) - Q_ext(p, u) on the free coordinates
        (:func:`.symbolic.residual_function`)."""
        return self.back_ends.residual_function


def _check_sizes(model: BeamModel) -> None:
    """ValueError unless the arrays fit the mesh, something is held and the stretched
    nodes exist."""
    n_coords = model.coordinates_per_node * (model.n_elements + 1)
    if model.reference_coordinates.shape != (n_coords,) or model.fixed.shape != (n_coords,):
        raise ValueError(f"expected {n_coords} reference coordinates and fixed flags for "
                         f"{model.n_elements} elements")
    if not model.fixed.any():
        raise ValueError("boundary conditions: no coordinate is fixed, the robot is free")
    if any(not 0 <= node <= model.n_elements for node in model.stretched_nodes):
        raise ValueError(f"stretched_nodes {model.stretched_nodes}: the mesh has "
                         f"{model.n_elements + 1} nodes")


def centre_line_at(model: BeamModel, e: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """(m, dimension) centre-line points [m] at reference arc positions ``arc`` (m,) [m]
    in [0, L], between the nodes by each element's cubic Hermite interpolation (Eq. 4 at
    y = z = 0), of a full coordinate vector e."""
    arc = np.atleast_1d(real_array(arc, "arc"))
    lengths = model.properties[:, 0]
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    if arc.ndim != 1 or np.any(arc < 0) or np.any(arc > ends[-1] * (1 + 1e-12)):
        raise ValueError(f"arc: reference arc positions in [0, L = {ends[-1]:g}] m")
    element = np.clip(np.searchsorted(ends, arc, side="right") - 1, 0, lengths.size - 1)
    nodes = np.asarray(e, dtype=float).reshape(-1, model.coordinates_per_node)
    d = model.dimension
    weights = [w[:, None] for w in hermite((arc - ends[element]) / lengths[element])]
    return hermite_interpolation(nodes[element, :d], nodes[element, d:2 * d],
                                 nodes[element + 1, :d], nodes[element + 1, d:2 * d],
                                 weights, lengths[element][:, None])
