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

import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache
from typing import ClassVar, Literal

import casadi as ca
import numpy as np

from .element import COORDINATES_PER_ELEMENT, COORDINATES_PER_NODE, GRADIENT_X, \
    shape_function_matrix, straight_elements
from .arguments import real_array
from .codegen import CompileError, NativeFunction
from .dofs import FreeMap
from .cables import CHANNEL_POINTS, Cable, CablePieces, cable_pieces, cable_point, \
    channel_functions, element_span_functions, locate, span_functions
from .elastic import PROPERTY_NAMES, ElasticModel
from .loads import gravity_generalized_forces, velocity_transformation_function

@dataclass(frozen=True)
class Load:
    """Where and how a load acts; its parameters are an input of every residual
    evaluation (the load vector u holds them, load by load).

    kind ``force`` [N] acts at the material point (xi * l, y, z) of element ``element``
    (0-based, Eq. 20); ``moment`` [N m] acts on the centre line at xi through G (Eq. 34);
    ``gravity`` [m/s^2] acts on every element (location ignored): each a 3-vector in the
    structure frame. ``cable``: the tension T [N] (1 parameter) of ``cable``, with the
    generalized forces -T dl/dq of its length l(q) (:mod:`.cables`; location ignored).
    """

    kind: Literal["force", "moment", "gravity", "cable"]
    element: int = 0
    xi: float = 0.0
    y: float = 0.0
    z: float = 0.0
    cable: Cable | None = None

    @property
    def n_parameters(self) -> int:
        """Entries of u this load takes: 1 (a tension) or 3 (a vector)."""
        return 1 if self.kind == "cable" else 3


def _symmetric_hessian(f: ca.SX, x: ca.SX) -> ca.SX:
    """d^2 f / dx^2 from the lower triangle of the gradient's Jacobian, mirrored: the upper
    triangle costs nothing (ca.hessian builds both, about 12 % more instructions)."""
    lower = ca.tril(ca.jacobian(ca.gradient(f, x), x))
    return lower + ca.tril(lower, False).T


@dataclass(frozen=True)
class ElementFunctions:
    """CasADi element functions of one elastic model (apply ``.map(n)`` over elements).

    tangent(e, e0, props, sigma) -> (Q_k (24), K (24 x 24)), K = sum_g A^T [J^T C_g J +
    d^2(sigma_g . f_g)/dq^2] A with J = df_g/dq: the exact tangent stiffness when
    sigma = C (s - s_0);
    stress(e, e0, props, de) -> C (s - s_0 + B de), the linearized stresses (n_s,);
    elastic_forces(e, e0, props) -> Q_k = dU/de (24,) (Eq. 18);
    energy(e, e0, props) -> U [J] (Eq. 17).
    """

    tangent: ca.Function
    stress: ca.Function
    elastic_forces: ca.Function
    energy: ca.Function

    @staticmethod
    @lru_cache(maxsize=None)
    def build(elastic: ElasticModel) -> "ElementFunctions":
        """Built once per elastic model (models are frozen, hence hashable)."""
        size = elastic.coordinates_per_element
        e = ca.SX.sym("e", size)
        e0 = ca.SX.sym("e0", size)
        props = ca.SX.sym("props", len(PROPERTY_NAMES))
        de = ca.SX.sym("de", size)
        groups = elastic.strain_groups(e0, props)
        point_functions: dict[str, ca.Function] = {}
        sigmas, forces, stiffness, stresses, energy = [], 0, 0, [], 0
        for group in groups:
            a, f = group.kinematics, group.strains
            if f.name() not in point_functions:
                q = ca.SX.sym("q", f.size1_in(0))
                q0 = ca.SX.sym("q0", f.size1_in(0))
                sg = ca.SX.sym("sigma", f.size1_out(0))
                s = f(q, q0, props)
                point_functions[f.name()] = ca.Function(
                    f.name() + "_derivatives", [q, q0, props, sg],
                    [s, ca.jacobian(s, q), _symmetric_hessian(ca.dot(sg, s), q)])
            sigma = ca.SX.sym("sigma", f.size1_out(0))
            q0 = a @ e0
            s, jac, hess = point_functions[f.name()](a @ e, q0, props, sigma)
            ds = s - f(q0, q0, props)
            c_ds = group.weight @ ds
            # Chain through A last: the pointwise tangent in q is n_q x n_q, A is sparse.
            forces += a.T @ (jac.T @ c_ds)
            # K is symmetric: only its lower triangle is computed, the rest mirrored below.
            stiffness += ca.tril(a.T @ (jac.T @ group.weight @ jac + hess) @ a)
            stresses.append(c_ds + group.weight @ (jac @ (a @ de)))
            energy += 0.5 * ca.dot(ds, c_ds)
            sigmas.append(sigma)
        sigma = ca.vertcat(*sigmas)
        stiffness = ca.densify(stiffness + ca.tril(stiffness, False).T)
        # Subexpressions that the chained derivatives repeat are computed once: 22.0k ->
        # 20.9k instructions in the structural tangent.
        forces, stiffness = ca.cse([forces, stiffness])
        return ElementFunctions(
            tangent=ca.Function("element_tangent", [e, e0, props, sigma], [forces, stiffness]),
            stress=ca.Function("element_stress", [e, e0, props, de],
                               [ca.cse(ca.vertcat(*stresses))]),
            elastic_forces=ca.Function("elastic_forces", [e, e0, props], [forces]),
            energy=ca.Function("strain_energy", [e, e0, props], [energy]))


@lru_cache(maxsize=None)
def moment_functions(velocity_transformation: ca.Function) -> tuple[ca.Function, ca.Function]:
    """(Q, dQ/de) of Q = G(e, xi, l)^T M (Eq. 34), per moment load, from G(e, xi, l)."""
    e = ca.SX.sym("e", velocity_transformation.size1_in(0))
    xi = ca.SX.sym("xi")
    length = ca.SX.sym("length")
    moment = ca.SX.sym("M", 3)
    q = velocity_transformation(e, xi, length).T @ moment
    return (ca.Function("moment_forces", [e, xi, length, moment], [q]),
            ca.Function("moment_forces_jac", [e, xi, length, moment],
                        [q, ca.jacobian(q, e)]))


@dataclass
class BeamModel:
    """A cantilevered ANCF beam: numbers plus element functions built once.

    reference_coordinates (12 * n_nodes,) [m, -]: e0 in the structure frame.
    properties (n_elements, 5): PROPERTY_NAMES per element [m, Pa, -, m, m].
    fixed (12 * n_nodes,) bool: coordinates held at their reference value (B2).
    stretched_nodes: nodes (0-based) whose slope r_x is held in its reference direction
    but free in length (a clamp that holds the section, not the axial strain under it;
    their r_x must be fixed): :class:`.dofs.FreeMap`.
    loads: the Load list; densities (n_elements,) [kg/m^3] matter only with gravity.
    compile: evaluate the numeric element functions as compiled C (:mod:`.codegen`).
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
        n_coords = self.coordinates_per_node * (self.n_elements + 1)
        if self.reference_coordinates.shape != (n_coords,) or self.fixed.shape != (n_coords,):
            raise ValueError(f"expected {n_coords} reference coordinates and fixed flags for "
                             f"{self.n_elements} elements")
        if not self.fixed.any():
            raise ValueError("boundary conditions: no coordinate is fixed, the robot is free")
        if any(not 0 <= node <= self.n_elements for node in self.stretched_nodes):
            raise ValueError(f"stretched_nodes {self.stretched_nodes}: the mesh has "
                             f"{self.n_elements + 1} nodes")
        if getattr(self.elastic, "section_integral", None) == "closed_form" and \
                not straight_elements(self.reference_coordinates, self.properties[:, 0]):
            # The closed-form section integral is that of a straight element only.
            self.elastic = replace(self.elastic, section_integral="quadrature")
        for load in self.loads:
            if load.kind == "cable":
                if load.cable is None:
                    raise ValueError("a cable load needs its cable")
                if load.cable.termination > self.length * (1 + 1e-12):
                    raise ValueError(f"cable {load.cable.name}: terminates at "
                                     f"{load.cable.termination:g} m, beyond the robot's "
                                     f"length {self.length:g} m")
            elif load.kind != "gravity" and not 0 <= load.element < self.n_elements:
                raise ValueError(f"load on element {load.element}: the mesh has "
                                 f"{self.n_elements} elements")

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
    def n_stresses(self) -> int:
        """Generalized stresses per element (all its strain groups)."""
        return self.element_functions.stress.size1_out(0)

    @property
    def n_load_parameters(self) -> int:
        return sum(load.n_parameters for load in self.loads)

    @cached_property
    def load_slices(self) -> list[slice]:
        """Where each load's parameters sit in u."""
        ends = np.cumsum([load.n_parameters for load in self.loads], dtype=int)
        return [slice(int(end) - load.n_parameters, int(end))
                for end, load in zip(ends, self.loads)]

    @cached_property
    def element_dofs(self) -> np.ndarray:
        """(n_elements, 24) global coordinate numbers of each element (connectivity B1)."""
        return (self.coordinates_per_node * np.arange(self.n_elements)[:, None]
                + np.arange(self.coordinates_per_element)[None, :])

    def nodal_coordinates(self, p: np.ndarray) -> np.ndarray:
        """Full coordinate vector e (12 * n_nodes,) from the free coordinates p (B2)."""
        return self.free_map.coordinates(p)

    def free_coordinates(self, e: np.ndarray) -> np.ndarray:
        """p = W^T e, the free part of a full coordinate vector e."""
        return self.free_map.reduce(e)

    def node_positions(self, e: np.ndarray) -> np.ndarray:
        """(n_nodes, dimension) nodal positions [m] of a full coordinate vector."""
        return np.asarray(e).reshape(-1, self.coordinates_per_node)[:, :self.dimension]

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
        for name in ("_mapped_tangent", "_mapped_forces", "_mapped_stress", "_moment_jacobian",
                     "_moment_forces", "_moment_matrices", "_moment_columns", "_constant_loads",
                     "_cable_first", "_assembly"):
            getattr(self, name)
        if self._assembly is None:
            # Without the compiled assembly the tangent takes the cable Hessians from here.
            self._cable_second

    # -- element functions -------------------------------------------------------------
    @cached_property
    def element_functions(self) -> ElementFunctions:
        return ElementFunctions.build(self.elastic)

    def _numeric(self, function: ca.Function, count: int):
        """``function`` mapped over ``count`` elements: compiled and called through ctypes
        (:class:`.codegen.NativeFunction`) with ``compile``, else in CasADi's VM."""
        if self.compile:
            try:
                return NativeFunction(function)
            except CompileError as err:
                warnings.warn(f"solver.compile: {err}; evaluating element functions in "
                              f"CasADi's virtual machine instead", RuntimeWarning, stacklevel=3)
                self.compile = False
        return function.map(count)

    @cached_property
    def _mapped_tangent(self) -> ca.Function:
        return self._numeric(self.element_functions.tangent, self.n_elements)

    @cached_property
    def _mapped_forces(self) -> ca.Function:
        return self._numeric(self.element_functions.elastic_forces, self.n_elements)

    @cached_property
    def _mapped_stress(self) -> ca.Function:
        return self._numeric(self.element_functions.stress, self.n_elements)

    @cached_property
    def _element_reference(self) -> np.ndarray:
        return self.reference_coordinates[self.element_dofs].T

    @cached_property
    def _moment_loads(self) -> list[int]:
        return [k for k, l in enumerate(self.loads) if l.kind == "moment"]

    @cached_property
    def _moment_jacobian(self) -> ca.Function | None:
        if not self._moment_loads:
            return None
        return self._numeric(self._moment_pair[1], len(self._moment_loads))

    @cached_property
    def _moment_forces(self) -> ca.Function | None:
        if not self._moment_loads:
            return None
        return self._numeric(self._moment_pair[0], len(self._moment_loads))

    @cached_property
    def _moment_matrices(self) -> ca.Function | None:
        """G (3 x 24) of every moment load, mapped: G^T is dQ_ext/dM (Eq. 34)."""
        if not self._moment_loads:
            return None
        return self._numeric(self.velocity_transformation, len(self._moment_loads))

    @property
    def velocity_transformation(self) -> ca.Function:
        """G(e, xi, length) (3 x coordinates_per_element): omega = G e_dot (Eq. 56)."""
        return velocity_transformation_function(self.elastic.moment_frame)

    @cached_property
    def _moment_pair(self) -> tuple[ca.Function, ca.Function]:
        return moment_functions(self.velocity_transformation)

    @cached_property
    def _constant_load_matrices(self) -> list[tuple[slice, np.ndarray, np.ndarray]]:
        """(slice of u, global dofs, (n_dofs, 3) matrix) of loads independent of e."""
        out = []
        for k, load in enumerate(self.loads):
            if load.kind == "force":
                length = self.properties[load.element, 0]
                s = shape_function_matrix(load.xi, load.y, load.z, length)
                out.append((self.load_slices[k], self.element_dofs[load.element], s.T))
            elif load.kind == "gravity":
                if self.densities is None:
                    raise ValueError("gravity needs material.density")
                n_coords = self.reference_coordinates.size
                w = np.zeros((n_coords, 3))
                for j in range(self.n_elements):
                    length, _, _, r_out, r_in = self.properties[j]
                    area = np.pi * (r_out**2 - r_in**2)
                    w[self.element_dofs[j]] += np.array(gravity_generalized_forces(
                        length, area, self.densities[j], ca.DM.eye(3)))
                out.append((self.load_slices[k], np.arange(n_coords), w))
        return out

    @cached_property
    def _constant_loads(self) -> np.ndarray:
        """(n_coords, n_load_parameters): the constant columns of dQ_ext/du (forces,
        gravity), zero for the configuration-dependent loads."""
        out = np.zeros((self.reference_coordinates.size, self.n_load_parameters))
        for part, dofs, w in self._constant_load_matrices:
            out[dofs, part] += w
        return out

    @cached_property
    def _moment_sites(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(element, xi, element length [m]) of every moment load, arrays (n_moments,)."""
        elems = np.array([self.loads[k].element for k in self._moment_loads], dtype=int)
        return (elems, np.array([self.loads[k].xi for k in self._moment_loads], dtype=float),
                np.ascontiguousarray(self.properties[elems, 0]))

    @cached_property
    def _moment_slots(self) -> np.ndarray:
        """(n_moments, 3): where each moment load's components sit in u."""
        return np.array([np.arange(self.load_slices[k].start, self.load_slices[k].stop)
                         for k in self._moment_loads], dtype=int).reshape(-1, 3)

    @cached_property
    def _moment_columns(self) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays (n_moments, 24, 1) and (n_moments, 1, 3) of every moment load's
        block G^T in the load matrix: its element's coordinates, its three columns."""
        elems, _, _ = self._moment_sites
        return self.element_dofs[elems][:, :, None], self._moment_slots[:, None, :]

    @cached_property
    def _cable_loads(self) -> list[int]:
        return [k for k, l in enumerate(self.loads) if l.kind == "cable"]

    @cached_property
    def _cable_set(self) -> "_CablePieceSet":
        return _CablePieceSet.build([self.loads[k].cable for k in self._cable_loads],
                                    [self.load_slices[k].start for k in self._cable_loads],
                                    self.properties[:, 0], self.element_dofs)

    @cached_property
    def _cable_first(self) -> tuple:
        """Per piece kind (PIECE_FUNCTIONS): (l, dl/dq) mapped over its pieces, or None
        without pieces of that kind."""
        return self._mapped_pieces("first")

    @cached_property
    def _cable_second(self) -> tuple:
        """As _cable_first with the Hessian: (l, dl/dq, d^2 l/dq^2); built only for a
        tangent assembled in numpy (the compiled assembly has its own loops)."""
        return self._mapped_pieces("second")

    @cached_property
    def _piece_functions(self) -> tuple:
        """The length functions of each cable piece kind (PIECE_FUNCTIONS) for this
        model's section (rigid or deforming)."""
        return tuple(f(self.elastic.rigid_section) for f in PIECE_FUNCTIONS)

    def _mapped_pieces(self, which: str) -> tuple:
        return tuple(None if dofs.shape[0] == 0 else
                     self._numeric(getattr(f, which), dofs.shape[0])
                     for f, (dofs, _, _, _) in zip(self._piece_functions,
                                                   self._cable_set.kinds))

    def _cable_derivatives(self, e: np.ndarray, second: bool = False):
        """Per piece kind: (dofs (n, k), u index (n,), cable (n,), l (n,), dl/dq (n, k),
        d^2 l/dq^2 (n, k k) if ``second`` else None, each row a piece's Hessian in
        column-major order) at full coordinates e; kinds without pieces are skipped."""
        out = []
        mapped = self._cable_second if second else self._cable_first
        for function, (dofs, slot, cable, geometry) in zip(mapped, self._cable_set.kinds):
            if function is None:
                continue
            n, k = dofs.shape
            values = function(e[dofs].T, geometry.T)
            hessian = (np.asarray(values[2]).ravel(order="F").reshape(n, k * k) if second
                       else None)
            out.append((dofs, slot, cable, np.asarray(values[0]).ravel(),
                        np.asarray(values[1]).T, hessian))
        return out

    def cable_lengths(self, e: np.ndarray) -> np.ndarray:
        """(n_cables,) length l(q) [m] of every cable, in the order of the cable loads."""
        e = real_array(e, "e (the full nodal coordinates)", self.reference_coordinates.shape)
        lengths = np.zeros(len(self._cable_loads))
        for _, _, cable, value, _, _ in self._cable_derivatives(e):
            np.add.at(lengths, cable, value)
        return lengths

    @property
    def cables(self) -> list[Cable]:
        """The cables of the cable loads, in order."""
        return [self.loads[k].cable for k in self._cable_loads]

    def cable_paths(self, e: np.ndarray, per_element: int = 8) -> list[np.ndarray]:
        """(n_points, 3) [m] polyline of every cable at full coordinates e: its guide
        points, or for a channel ``per_element`` points per element."""
        lengths = self.properties[:, 0]
        ends = np.concatenate([[0.0], np.cumsum(lengths)])
        paths = []
        for cable in self.cables:
            if cable.guides == "channel":
                s = np.linspace(0.0, cable.termination,
                                1 + per_element * int(np.searchsorted(ends, cable.termination
                                                                      - 1e-12 * ends[-1])))
            else:
                s = np.concatenate([[0.0], cable.guides])
            y, z = cable.section_point(s)
            points = []
            for s_k, y_k, z_k in zip(s, y, z):
                j, xi = locate(s_k, lengths)
                points.append(np.array(cable_point(
                    ca.DM(e[self.element_dofs[j]]), xi, y_k, z_k, lengths[j],
                    self.elastic.rigid_section)).ravel())
            paths.append(np.array(points))
        return paths

    # -- numeric residual and tangent --------------------------------------------------
    def stresses(self, e: np.ndarray, de: np.ndarray | None = None) -> np.ndarray:
        """C (s - s_0 + B de) per element (n_s, n_elements); de = 0 gives the true stresses."""
        if self._assembly is not None:
            return self._assembly.stresses(e, de)
        ee = e[self.element_dofs].T
        dd = np.zeros_like(ee) if de is None else de[self.element_dofs].T
        return np.array(self._mapped_stress(ee, self._element_reference, self.properties.T, dd))

    def external_forces(self, e: np.ndarray, u: np.ndarray, with_jacobian: bool):
        """Q_ext (n_coords,) [N, N m] and, if asked, the values of dQ_ext/de of the
        configuration-dependent loads (moments, cables) in the order of the tangent
        pattern (flat; else None)."""
        q = self._constant_loads @ u
        jacobians = []
        if self._moment_jacobian is not None:
            elems, xi, length = self._moment_sites
            ee = e[self.element_dofs[elems]].T
            moments = u[self._moment_slots.T]
            if with_jacobian:
                qm, jm = self._moment_jacobian(ee, xi, length, moments)
                jacobians.append(np.asarray(jm).ravel(order="F"))
            else:
                qm = self._moment_forces(ee, xi, length, moments)
            np.add.at(q, self.element_dofs[elems].T, np.array(qm))
        for dofs, slot, _, _, gradient, hessian in self._cable_derivatives(e, with_jacobian):
            tension = u[slot]
            np.add.at(q, dofs, -tension[:, None] * gradient)
            if with_jacobian:
                jacobians.append((-tension[:, None] * hessian).ravel())
        return q, (np.concatenate(jacobians) if with_jacobian and jacobians else
                   np.zeros(0) if with_jacobian else None)

    def load_matrix(self, e: np.ndarray) -> np.ndarray:
        """dQ_ext/du (n_free, n_load_parameters) [N/N, N/(m/s^2), N m/N m, N/N] at e.

        Every load is linear in its parameters, so this matrix maps load vectors to
        external generalized forces exactly: Q_ext(e, u) = load_matrix(e) @ u. Forces
        and gravity give constant columns; a moment's columns are G(e)^T (Eq. 34), a
        cable's column is -dl/dq.
        """
        out = self._constant_loads.copy()
        if self._moment_matrices is not None:
            elems, xi, length = self._moment_sites
            g = np.array(self._moment_matrices(e[self.element_dofs[elems]].T, xi, length))
            rows, columns = self._moment_columns
            # (3, 24 n) -> (n, 24, 3): G_j^T of moment j; each moment has its own columns.
            out[rows, columns] += g.reshape(3, len(elems), -1).transpose(1, 2, 0)
        for dofs, slot, _, _, gradient, _ in self._cable_derivatives(e):
            np.add.at(out, (dofs, np.broadcast_to(slot[:, None], dofs.shape)), -gradient)
        return self.free_map.reduce(out)

    def residual(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q(p, u) = Q_k - Q_ext restricted to the free coordinates (n_free,)."""
        if self._assembly is not None:
            return self._assembly.residual(p, u)
        e = self.nodal_coordinates(p)
        ee = e[self.element_dofs].T
        qk = self._mapped_forces(ee, self._element_reference, self.properties.T)
        r = self._assemble(qk) - self.external_forces(e, u, with_jacobian=False)[0]
        return self.free_map.reduce(r)

    def residual_and_tangent(self, p: np.ndarray, u: np.ndarray, sigma: np.ndarray):
        """(Q (n_free,), banded tangent dQ/dp in the layout of LAPACK's gbtrf: (3 b + 1,
        n_free), Fortran order, K[i, j] at [2 b + i - j, j], the first b rows left for the
        factorization's fill-in), b the :attr:`half_bandwidth`.

        The geometric part of the tangent uses the given stresses sigma (n_s, n_elements):
        C (s - s_0) gives the exact Jacobian, a linearized prediction the mixed
        (MIP) Newton iteration.
        """
        if self._assembly is not None:
            return self._assembly.residual_and_tangent(p, u, sigma)
        e = self.nodal_coordinates(p)
        ee = e[self.element_dofs].T
        qk, kk = self._mapped_tangent(ee, self._element_reference, self.properties.T, sigma)
        r = self._assemble(qk)
        q_ext, jacobians = self.external_forces(e, u, with_jacobian=True)
        r -= q_ext
        values = np.concatenate([np.asarray(kk).ravel(order="F"), -jacobians])
        flat, keep, weight = self._band_index
        rows = 3 * self.half_bandwidth + 1
        band = np.bincount(flat, weights=values[keep] if weight is None else
                           values[keep] * weight, minlength=rows * self.n_free)
        return self.free_map.reduce(r), band.reshape(self.n_free, rows).T

    @cached_property
    def _assembly(self) -> "_CompiledAssembly | None":
        """The compiled gather-evaluate-scatter of the tangent, or None in the VM."""
        if not isinstance(self._mapped_tangent, NativeFunction):
            return None
        try:
            return _CompiledAssembly(self)
        except CompileError as err:
            warnings.warn(f"solver.compile: {err}; assembling in numpy from the mapped "
                          f"functions instead", RuntimeWarning, stacklevel=2)
            return None

    @cached_property
    def _tangent_pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rows, columns) in p of every tangent entry (element stiffness, moment
        Jacobians, cable pieces, in the order residual_and_tangent concatenates them, each
        block column-major as the compiled functions write it), -1 where a coordinate is
        held, which entries couple two free coordinates, and their weights W[row] W[col]
        in K_p = W^T K W; the pattern is fixed, so it is computed once."""
        blocks = [self.element_dofs] + \
            [self.element_dofs[[self.loads[k].element]] for k in self._moment_loads] + \
            [dofs for dofs, _, _, _ in self._cable_set.kinds]
        rows = np.concatenate([np.tile(b, (1, b.shape[1])).ravel() for b in blocks])
        cols = np.concatenate([np.repeat(b, b.shape[1], axis=1).ravel() for b in blocks])
        index, weight = self.free_map.index, self.free_map.weight
        fr, fc = index[rows], index[cols]
        return fr, fc, (fr >= 0) & (fc >= 0), weight[rows] * weight[cols]

    @cached_property
    def half_bandwidth(self) -> int:
        """b: the tangent couples free coordinates at most b apart in p."""
        fr, fc, keep, _ = self._tangent_pattern
        return int(np.max(np.abs(fr[keep] - fc[keep]), initial=0))

    @cached_property
    def _band_index(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Where each tangent entry lands in the gbtrf band storage (Fortran order, see
        residual_and_tangent), which are kept, and the kept ones' weights (None: all 1,
        a plain free map)."""
        fr, fc, keep, weight = self._tangent_pattern
        b = self.half_bandwidth
        flat = fc[keep] * (3 * b + 1) + 2 * b + fr[keep] - fc[keep]
        return flat, keep, None if self.free_map.plain else weight[keep]

    def _assemble(self, element_vectors) -> np.ndarray:
        """Sum element vectors (24, n_elements) into the full coordinate vector (B1^T)."""
        return np.bincount(self._element_dofs_flat,
                           weights=np.asarray(element_vectors).ravel(order="F"),
                           minlength=self.reference_coordinates.size)

    @cached_property
    def _element_dofs_flat(self) -> np.ndarray:
        return self.element_dofs.ravel()

    # -- symbolic residual --------------------------------------------------------------
    @cached_property
    def residual_function(self) -> ca.Function:
        """R(p, u) (MX Function) = Q_k(p) - Q_ext(p, u) on the free coordinates."""
        p = ca.MX.sym("p", self.n_free)
        u = ca.MX.sym("u", self.n_load_parameters)
        n_coords = self.reference_coordinates.size
        w = self.free_map.matrix()
        e = ca.DM(self.free_map.held) + w @ p
        gather = _selection(self.element_dofs.ravel(), n_coords).T
        ee = ca.reshape(gather @ e, self.coordinates_per_element, self.n_elements)
        qk = self.element_functions.elastic_forces.map(self.n_elements)(
            ee, ca.DM(self._element_reference), ca.DM(self.properties.T))
        r = gather.T @ ca.vec(qk)
        for part, dofs, w in self._constant_load_matrices:
            r -= _selection(dofs, n_coords) @ (ca.DM(w) @ u[part.start:part.stop])
        if self._moment_loads:
            moment_forces = self._moment_pair[0].map(len(self._moment_loads))
            elems, xi, length = self._moment_sites
            dofs = self.element_dofs[elems].ravel()
            pick = _selection(dofs, n_coords).T
            # Column j: moment j (CasADi reshapes column-major).
            moments = ca.reshape(u[self._moment_slots.ravel().tolist()], 3, len(elems))
            qm = moment_forces(ca.reshape(pick @ e, self.coordinates_per_element, len(elems)),
                               ca.DM(xi).T, ca.DM(length).T, moments)
            r -= pick.T @ ca.vec(qm)
        for functions, (dofs, slot, _, geometry) in zip(self._piece_functions,
                                                       self._cable_set.kinds):
            if not dofs.size:
                continue
            n, k = dofs.shape
            pick = _selection(dofs.ravel(), n_coords).T
            gradient = functions.first.map(n)(ca.reshape(pick @ e, k, n), ca.DM(geometry.T))[1]
            tension = ca.vertcat(*[u[int(j)] for j in slot]).T
            # Q_ext = -T dl/dq, so the residual Q_k - Q_ext gains +T dl/dq.
            r += pick.T @ ca.vec(gradient * ca.repmat(tension, k, 1))
        return ca.Function("residual", [p, u], [w.T @ r], ["p", "u"],
                           ["Q"])


class _CompiledAssembly:
    """BeamModel's residual, tangent and stresses as compiled loops that gather the
    element coordinates from the full vector and add forces and stiffness straight into
    the residual and the band (:meth:`.NativeFunction.assembly`): one call for the
    elements, one for the moment loads, one per kind of cable piece (the tensions are
    an input); the constant loads are one matrix product."""

    def __init__(self, model: BeamModel):
        self.model = model
        dofs, free, free_map = model.element_dofs, model.free_map.index, model.free_map
        _, _, keep, entry_weights = model._tangent_pattern
        band_positions = np.full(keep.size, -1, dtype=np.int64)
        band_positions[keep] = model._band_index[0]

        def weights(rows, entries=None):
            """The scatter weights of a block: the free map's W of its rows, and of the
            tangent entries (slice of the pattern) W[row] W[col]; None for a plain map."""
            if free_map.plain:
                return [None] if entries is None else [None, None]
            row_weights = free_map.weight[rows]
            return [row_weights] if entries is None else [row_weights, entry_weights[entries]]

        size = model.coordinates_per_element
        n_element_entries = model.n_elements * size * size
        self.e = model.reference_coordinates.copy()
        self.de = np.zeros_like(self.e)
        elements = [self.e, np.asfortranarray(model._element_reference),
                    np.asfortranarray(model.properties.T)]
        self.tangent = model._mapped_tangent.assembly(
            model.n_elements, [dofs, None, None, None],
            [free[dofs], band_positions[:n_element_entries]], elements + [None], [None, None],
            weights=weights(dofs, slice(0, n_element_entries)))
        self.forces = model._mapped_forces.assembly(
            model.n_elements, [dofs, None, None], [free[dofs]], elements, [None],
            weights=weights(dofs))
        self.stress = model._mapped_stress.assembly(
            model.n_elements, [dofs, None, None, dofs], [None], elements + [self.de], [None])
        self.moment_index = model._moment_slots.T
        self.moments = np.zeros((3, len(model._moment_loads)), order="F")
        n_moment_entries = len(model._moment_loads) * size * size
        if model._moment_loads:
            elems, xi, length = model._moment_sites
            moment_dofs = dofs[elems]
            where = [self.e, xi, length, self.moments]
            moment_entries = slice(n_element_entries, n_element_entries + n_moment_entries)
            self.moment_tangent = model._moment_jacobian.assembly(
                len(elems), [moment_dofs, None, None, None],
                [free[moment_dofs], band_positions[moment_entries]],
                where, [None, None], [-1.0, -1.0], weights(moment_dofs, moment_entries))
            self.moment_forces = model._moment_forces.assembly(
                len(elems), [moment_dofs, None, None, None], [free[moment_dofs]], where,
                [None], [-1.0], weights(moment_dofs))
        self.cables = []   # per piece kind: (forces loop, tangent loop, tensions, u slots)
        offset = n_element_entries + n_moment_entries
        for functions, (piece_dofs, slots, _, geometry) in zip(model._piece_functions,
                                                              model._cable_set.kinds):
            count, size = piece_dofs.shape
            if count == 0:
                continue
            tensions = np.zeros(count)
            where = [self.e, np.asfortranarray(geometry.T), tensions]
            entries = slice(offset, offset + count * size * size)
            offset += count * size * size
            self.cables.append((
                NativeFunction(functions.loaded_first).assembly(
                    count, [piece_dofs, None, None], [free[piece_dofs]], where, [None],
                    weights=weights(piece_dofs)),
                NativeFunction(functions.loaded_second).assembly(
                    count, [piece_dofs, None, None], [free[piece_dofs], band_positions[entries]],
                    where, [None, None], weights=weights(piece_dofs, entries)),
                tensions, slots))
        self.constant = free_map.reduce(model._constant_loads)
        self.band_rows = 3 * model.half_bandwidth + 1

    def stresses(self, e: np.ndarray, de: np.ndarray | None) -> np.ndarray:
        self.e[:] = e
        self.de[:] = 0.0 if de is None else de
        out = np.empty((self.model.n_stresses, self.model.n_elements), order="F")
        self.stress(out)
        return out

    def _start(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Set e, the moments and the tensions from (p, u); the residual's constant-load
        part."""
        self.model.free_map.place(self.e, p)
        if self.moments.size:
            self.moments[:] = u[self.moment_index]
        for _, _, tensions, slots in self.cables:
            tensions[:] = u[slots]
        return -(self.constant @ u)

    def residual(self, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        r = self._start(p, u)
        self.forces(r)
        if self.moments.size:
            self.moment_forces(r)
        for forces, _, _, _ in self.cables:
            forces(r)
        return r

    def residual_and_tangent(self, p: np.ndarray, u: np.ndarray, sigma: np.ndarray):
        r = self._start(p, u)
        band = np.zeros((self.band_rows, self.model.n_free), order="F")
        self.tangent(np.asfortranarray(sigma, dtype=float), r, band)
        if self.moments.size:
            self.moment_tangent(r, band)
        for _, tangent, _, _ in self.cables:
            tangent(r, band)
        return r, band


PIECE_FUNCTIONS = (span_functions, element_span_functions, channel_functions)
"""The length functions of the cable piece kinds, in the order of _CablePieceSet.kinds."""


@dataclass(frozen=True)
class _CablePieceSet:
    """All cables' pieces by kind (spans between two elements, spans within one element,
    channel elements; see PIECE_FUNCTIONS): per piece its global dofs, the index of its
    cable's tension in u, the cable's number and its geometry."""

    kinds: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]

    @staticmethod
    def build(cables: list[Cable], slots: list[int], element_lengths: np.ndarray,
              element_dofs: np.ndarray) -> "_CablePieceSet":
        sizes = (2 * COORDINATES_PER_ELEMENT, COORDINATES_PER_ELEMENT, COORDINATES_PER_ELEMENT)
        widths = (8, 8, 1 + 6 * CHANNEL_POINTS)
        rows: list[list] = [[], [], []]   # per kind: (dofs, slot, cable, geometry) per piece
        for number, (cable, slot) in enumerate(zip(cables, slots)):
            pieces: CablePieces = cable_pieces(cable, element_lengths)
            for (a, b), geometry in zip(pieces.spans, pieces.span_geometry):
                if a == b:
                    rows[1].append((element_dofs[a], slot, number, geometry))
                else:
                    rows[0].append((np.hstack([element_dofs[a], element_dofs[b]]), slot,
                                    number, geometry))
            for j, geometry in zip(pieces.channel_elements, pieces.channel_geometry):
                rows[2].append((element_dofs[j], slot, number, geometry))
        kinds = []
        for kind, size, width in zip(rows, sizes, widths):
            dofs, slot, number, geometry = zip(*kind) if kind else ((), (), (), ())
            kinds.append((np.array(dofs, dtype=int).reshape(-1, size),
                          np.array(slot, dtype=int), np.array(number, dtype=int),
                          np.array(geometry, dtype=float).reshape(-1, width)))
        return _CablePieceSet(tuple(kinds))


def dense_tangent(band: np.ndarray, half_bandwidth: int) -> np.ndarray:
    """The (n, n) matrix of a band in the layout of BeamModel.residual_and_tangent (for
    checks and small problems: the solvers never form it)."""
    n = band.shape[1]
    rows, cols = np.indices((n, n))
    inside = np.abs(rows - cols) <= half_bandwidth
    dense = np.zeros((n, n))
    dense[inside] = band[2 * half_bandwidth + rows[inside] - cols[inside], cols[inside]]
    return dense


def _selection(rows: np.ndarray, n_rows: int) -> ca.DM:
    """Sparse 0/1 matrix (n_rows, len(rows)) putting entry k of a vector at row rows[k]."""
    rows = np.asarray(rows, dtype=int)
    return ca.DM.triplet(rows.tolist(), list(range(rows.size)), ca.DM.ones(rows.size),
                         n_rows, rows.size)
