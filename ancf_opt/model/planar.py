"""The planar fast path: a Kirchhoff rod element with 4 coordinates per node.

In a planar scene (loads in the body x-z plane, :func:`.scene.is_planar`) the 3D
structural element's solution stays on a manifold: r_y is the plane normal n, r_z the unit
in-plane normal t x n of t = r_x / |r_x|, and torsion, the second curvature and the
director strains vanish. There the structural energy is the planar Kirchhoff rod's,

    U = int 1/2 [EA eps^2 + EI (K - K_0)^2] ds_0,   eps = |r_x| / |r0_x| - 1,
    K = (r_x x r_xx) . n / |r_x|^2  (per unit parameter length, as K2 of the 3D rod),

so the planar element keeps only the in-plane position and slope of each node
(``[r_a, r_b, r_x,a, r_x,b]``, a and b the in-plane structure axes; cubic Hermite, 8 per
element), with the 3D element's Gauss points and weights. A moment about n does the work
M dtheta, theta the angle of r_x in the plane, which is G e_dot of Eq. 56 on the manifold.
Forces on the centre line and gravity keep their 3D generalized forces (the rows of r and
r_x). The 3D element stays the reference: :class:`.ForwardSolver` solves on the
:class:`PlanarBeamModel` of a 3D :class:`.BeamModel` when ``solver.element`` allows it,
and maps every result back to the 3D nodal coordinates (:meth:`PlanarBeamModel.spatial`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import ClassVar

import casadi as ca
import numpy as np

from ..element.elastic import PROPERTY_NAMES, StrainGroup, StructuralModel, gauss_legendre_unit, \
    linear_map, unpack_properties
from ..element.kinematics import (COORDINATES_PER_NODE, GRADIENT_X, GRADIENT_Y, GRADIENT_Z,
                                  POSITION, hermite_first_derivatives, hermite_interpolation,
                                  hermite_second_derivatives)
from ..loads import NotPlanar
from .beam import BeamModel
from .load_terms import LoadTerms

__all__ = ["NotPlanar", "PlanarBeamModel", "PlanarRodModel", "planar_model"]

PLANAR_COORDINATES_PER_NODE = 4
"""[r_a, r_b, r_x,a, r_x,b]: position and slope in the plane of motion."""
PLANAR_COORDINATES_PER_ELEMENT = 2 * PLANAR_COORDINATES_PER_NODE


def _hermite_combination(e: ca.SX, weights, length) -> ca.SX:
    return hermite_interpolation(e[0:2], e[2:4], e[4:6], e[6:8], weights, length)


def planar_gradient(e: ca.SX, xi, length) -> ca.SX:
    """r_x (2,) [-] on the centre line at xi of planar element coordinates e (8,)."""
    return _hermite_combination(e, hermite_first_derivatives(xi), length) / length


def planar_second_gradient(e: ca.SX, xi, length) -> ca.SX:
    """r_xx (2,) [1/m] on the centre line at xi."""
    return _hermite_combination(e, hermite_second_derivatives(xi), length) / length**2


def _cross(u: ca.SX, v: ca.SX) -> ca.SX:
    return u[0] * v[1] - u[1] * v[0]


def planar_rod_strains(q: ca.SX) -> ca.SX:
    """[|r_x|, K] of q = [r_x (2), r_xx (2)]: stretch and curvature [1/m] per unit
    parameter length (K's sign is the plane's orientation; only K - K_0 enters U)."""
    r_x, r_xx = q[0:2], q[2:4]
    return ca.vertcat(ca.norm_2(r_x), _cross(r_x, r_xx) / ca.dot(r_x, r_x))


@dataclass(frozen=True)
class PlanarRodModel:
    """The structural model's energy in the plane (module docstring): EA and EI terms at
    ``axial_points`` Gauss points per element; no director penalty (no directors)."""

    axial_points: int = 3

    name = "planar structural"
    coordinates_per_element = PLANAR_COORDINATES_PER_ELEMENT
    rigid_section = True

    def strain_groups(self, e0: ca.SX, props: ca.SX) -> list[StrainGroup]:
        """A [|r_x|, K] group per Gauss point, weighted as StructuralModel's."""
        length, young, _, r_out, r_in = unpack_properties(props)
        stiffness = ca.vertcat(young * np.pi * (r_out**2 - r_in**2),
                               young * np.pi * (r_out**4 - r_in**4) / 4)
        q = ca.SX.sym("q", 4)
        q0 = ca.SX.sym("q0", 4)
        p = ca.SX.sym("props", len(PROPERTY_NAMES))
        strains = ca.Function("planar_rod_strains", [q, q0, p], [planar_rod_strains(q)])
        groups = []
        for xk, wx in zip(*gauss_legendre_unit(self.axial_points)):
            a = linear_map(lambda e: ca.vertcat(planar_gradient(e, xk, length),
                                                planar_second_gradient(e, xk, length)),
                           PLANAR_COORDINATES_PER_ELEMENT)
            stretch0 = ca.norm_2((a @ e0)[:2])
            groups.append(StrainGroup(a, strains, ca.diag(stiffness * length * wx / stretch0)))
        return groups


@lru_cache(maxsize=None)
def _planar_velocity_transformation(normal_axis: int, orientation: float) -> ca.Function:
    """G(e, xi, length) (3 x 8): the angular velocity n dtheta/dt of r_x's direction,
    theta about the normal axis; ``orientation`` = n . (e_a x e_b) = +-1."""
    e = ca.SX.sym("e", PLANAR_COORDINATES_PER_ELEMENT)
    xi = ca.SX.sym("xi")
    length = ca.SX.sym("length")
    r_x = planar_gradient(e, xi, length)
    # dtheta = (r_x x dr_x) . n / |r_x|^2, linear in de.
    row = ca.jacobian(r_x, e)
    rate = orientation * (r_x[0] * row[1, :] - r_x[1] * row[0, :]) / ca.dot(r_x, r_x)
    g = ca.SX.zeros(3, PLANAR_COORDINATES_PER_ELEMENT)
    g[normal_axis, :] = rate
    return ca.Function("planar_G", [e, xi, length], [g], ["e", "xi", "length"], ["G"])


@dataclass
class PlanarBeamModel(BeamModel):
    """The planar twin of a 3D BeamModel (:func:`planar_model` builds it): the same
    mesh, properties, clamps and loads on 4 coordinates per node [m, -]; positions are
    (n_nodes, 2) in the plane axes (``plane_axes``). Load vectors u are the 3D model's."""

    coordinates_per_node: ClassVar[int] = PLANAR_COORDINATES_PER_NODE
    dimension: ClassVar[int] = 2

    spatial_model: BeamModel | None = None
    normal_axis: int = 1

    @property
    def plane_axes(self) -> tuple[int, int]:
        """The two structure axes of the plane, in increasing order."""
        return _plane_axes(self.normal_axis)

    @cached_property
    def selection(self) -> np.ndarray:
        """(4 n_nodes,) index into the 3D coordinates of each planar coordinate."""
        return _selection(self.n_elements + 1, self.normal_axis)

    @property
    def velocity_transformation(self) -> ca.Function:
        a, b = self.plane_axes
        orientation = float(np.cross(np.eye(3)[a], np.eye(3)[b])[self.normal_axis])
        return _planar_velocity_transformation(self.normal_axis, orientation)

    @cached_property
    def load_terms(self) -> LoadTerms:
        """The loads on the planar mesh, with the 3D model's force and gravity columns on
        r and r_x (planar_model checked that they have nothing on the free director
        coordinates)."""
        return LoadTerms(self.loads, self.mesh, self.evaluation.evaluated,
                         constant=self.spatial_model.load_terms.constant[self.selection])

    def from_spatial(self, e_spatial: np.ndarray) -> np.ndarray:
        """Planar coordinates (4 n_nodes,) of 3D nodal coordinates (12 n_nodes,)."""
        return np.asarray(e_spatial, dtype=float)[self.selection]

    def spatial(self, e: np.ndarray) -> np.ndarray:
        """The 3D nodal coordinates (12 n_nodes,) [m, -] on the planar manifold: r and r_x
        from e, r_y as in the reference (the plane normal), r_z = r_x / |r_x| x r_y."""
        out = self.spatial_model.reference_coordinates.copy()
        out[self.selection] = e
        nodes = out.reshape(-1, COORDINATES_PER_NODE)
        r_x = nodes[:, GRADIENT_X:GRADIENT_X + 3]
        t = r_x / np.linalg.norm(r_x, axis=1, keepdims=True)
        nodes[:, GRADIENT_Z:GRADIENT_Z + 3] = (self._normal_cross @ t[:, :, None])[:, :, 0]
        return out

    def spatial_step(self, e: np.ndarray, dp: np.ndarray) -> np.ndarray:
        """d p_3D = (d spatial / d p) dp: free 3D coordinates (n_free_3D, k) of planar
        free-coordinate directions dp (n_free, k) at planar coordinates e."""
        dp = np.asarray(dp, dtype=float)
        columns = dp.reshape(dp.shape[0], -1)
        nodes = self.spatial(e).reshape(-1, COORDINATES_PER_NODE)
        out = np.zeros((nodes.size, columns.shape[1]))
        out[self.selection] = self.free_map.step(columns)
        per_node = out.reshape(-1, COORDINATES_PER_NODE, columns.shape[1])
        # r_z = t x r_y with t = r_x / |r_x| and r_y the fixed plane normal:
        # d r_z = dt x r_y = -[r_y]x (I - t t^T) / |r_x| d r_x, one 3 x 3 map per node.
        r_x = nodes[:, GRADIENT_X:GRADIENT_X + 3]
        size = np.linalg.norm(r_x, axis=1)
        t = r_x / size[:, None]
        projection = (np.eye(3) - t[:, :, None] * t[:, None, :]) / size[:, None, None]
        per_node[:, GRADIENT_Z:GRADIENT_Z + 3, :] = \
            self._normal_cross @ projection @ per_node[:, GRADIENT_X:GRADIENT_X + 3, :]
        result = self.spatial_model.free_map.reduce(out)
        return result.reshape((-1,) + dp.shape[1:])

    @cached_property
    def _normal_cross(self) -> np.ndarray:
        """-[r_y]x (n_nodes, 3, 3), so that a x r_y = -[r_y]x a, with the held r_y of each
        node: row j of -[r_y]x = [r_y]x^T is r_y x e_j."""
        r_y = self.spatial_model.reference_coordinates.reshape(
            -1, COORDINATES_PER_NODE)[:, GRADIENT_Y:GRADIENT_Y + 3]
        return np.cross(r_y[:, None, :], np.eye(3))

    @cached_property
    def _off_plane_parameters(self) -> np.ndarray:
        """Indices into u of the load parameters the planar element cannot carry (a
        moment's components off the plane normal)."""
        carried = np.concatenate([np.asarray(load.planar_parameters(self.normal_axis), bool)
                                  for load in self.loads] or [np.zeros(0, bool)])
        return np.flatnonzero(~carried)

    def check_loads(self, u: np.ndarray) -> None:
        """ValueError if u has a load parameter the planar element cannot carry (a moment
        off the plane normal: no torsion or out-of-plane bending to take it)."""
        off = np.asarray(u)[self._off_plane_parameters]
        if np.any(off != 0):
            index = int(self._off_plane_parameters[np.flatnonzero(off)[0]])
            k = next(k for k, part in enumerate(self.load_terms.load_slices) if part.start <= index < part.stop)
            raise ValueError(f"load {k + 1}: a moment off the plane normal on the planar "
                             f"element; set solver.element = \"spatial\"")


def _plane_axes(normal_axis: int) -> tuple[int, int]:
    a, b = (k for k in range(3) if k != normal_axis)
    return a, b


def _selection(n_nodes: int, normal_axis: int) -> np.ndarray:
    a, b = _plane_axes(normal_axis)
    node = np.array([POSITION + a, POSITION + b, GRADIENT_X + a, GRADIENT_X + b])
    return (COORDINATES_PER_NODE * np.arange(n_nodes)[:, None] + node[None, :]).ravel()


def planar_model(model: BeamModel) -> PlanarBeamModel:
    """The planar twin of ``model``; NotPlanar saying why when there is none: the
    continuum model (its section deforms), cables, free out-of-plane coordinates, a
    curved or rotated-in-plane reference, a node whose directors are held while its
    slope is free, or a force off the centre line."""
    if not isinstance(model.elastic, StructuralModel):
        raise NotPlanar(f"the {model.elastic.name} model deforms the cross-section")
    for load in model.loads:
        load.planar_parameters(1)   # NotPlanar for a load that only the 3D element carries
    held_mask = ~model.free_map.is_free
    per_node = held_mask.reshape(-1, COORDINATES_PER_NODE)
    normal = next((n for n in range(3) if per_node[:, [POSITION + n, GRADIENT_X + n,
                                                       GRADIENT_Z + n]].all()
                   and per_node[:, [GRADIENT_Y + k for k in range(3) if k != n]].all()), None)
    if normal is None:
        raise NotPlanar("out-of-plane coordinates are free (the scene is not planar)")
    a, b = _plane_axes(normal)
    directors = per_node[:, [GRADIENT_Y + normal, GRADIENT_Z + a, GRADIENT_Z + b]]
    reference = model.reference_coordinates.reshape(-1, COORDINATES_PER_NODE)
    for node, (held, row) in enumerate(zip(directors, per_node)):
        if held.any() and not held.all():
            raise NotPlanar(f"node {node + 1}: directors partly held")
        slope_free = [k for k in (a, b) if not row[GRADIENT_X + k]]
        if held.all() and slope_free and (
                len(slope_free) > 1 or abs(abs(reference[node, GRADIENT_X + slope_free[0]])
                                           - 1) > 1e-12):
            raise NotPlanar(f"node {node + 1}: directors held, but its slope is free")
    selection = _selection(model.n_elements + 1, normal)
    planar = PlanarBeamModel(
        reference_coordinates=model.reference_coordinates[selection],
        properties=model.properties, elastic=PlanarRodModel(model.elastic.axial_points),
        fixed=held_mask[selection], loads=list(model.loads), densities=model.densities,
        compile=model.compile, spatial_model=model, normal_axis=normal)
    if not np.allclose(planar.spatial(planar.reference_coordinates), model.reference_coordinates,
                       rtol=0, atol=1e-12 * max(1.0, model.length)):
        raise NotPlanar("the reference is not a straight right-handed frame in the plane")
    dropped = np.ones(model.reference_coordinates.size, dtype=bool)
    dropped[planar.selection] = False
    if np.any(model.load_terms.constant[dropped & model.free_map.is_free] != 0):
        raise NotPlanar("a force acts off the centre line")
    return planar
