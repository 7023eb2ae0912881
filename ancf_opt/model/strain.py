"""Green-Lagrange strain at material points of a solved robot (Eq. 15), for output.

A material point is addressed as in the paper's volume integral (Eqs. 42-45): element j,
axial position xi = x / l, and polar cross-section coordinates (r, theta) with
y = r cos(theta), z = r sin(theta) along the cross-section axes. The strain is that of
the ANCF position field (Eq. 4) whatever elastic model was solved:
E = 1/2 (J^T J - I) with J = J_e J_0^-1 in the reference fibre frame (Eqs. 9, 14), in the
Voigt order of Eq. 15: [E_xx, E_yy, E_zz, 2 E_xy, 2 E_xz, 2 E_yz].
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..element.elastic import DEFAULT_IN_PLANE_POINTS, ContinuumModel, gauss_legendre_unit, \
    green_lagrange_strain, voigt
from ..element.kinematics import (COORDINATES_PER_ELEMENT, COORDINATES_PER_NODE, GRADIENT_Y,
                                  GRADIENT_Z, gradient_matrix)
from ..core.arguments import real_array
from .beam import BeamModel

SURFACE_AXIAL_SAMPLES = 9
"""Points per element along x (ends included) where the outer-surface strain is sampled."""
SURFACE_ANGULAR_SAMPLES = 36
"""Angles around the outer surface where it is sampled."""


@lru_cache(maxsize=None)
def _strain_function() -> ca.Function:
    e = ca.SX.sym("e", COORDINATES_PER_ELEMENT)
    e0 = ca.SX.sym("e0", COORDINATES_PER_ELEMENT)
    point = ca.SX.sym("point", 4)  # xi, y, z, element length
    xi, y, z, length = (point[i] for i in range(4))
    strain, _ = green_lagrange_strain(gradient_matrix(e, xi, y, z, length),
                                      gradient_matrix(e0, xi, y, z, length))
    return ca.Function("green_lagrange_strain", [e, e0, point], [voigt(strain)])


def green_lagrange_strains(model: BeamModel, e: np.ndarray, elements: np.ndarray,
                           xi: np.ndarray, r: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Strains (n_points, 6) [-] at material points given as equal-length arrays:
    ``elements`` (0-based), ``xi`` in [0, 1], radius ``r`` [m], angle ``theta`` [rad]."""
    e = real_array(e, "e (the full nodal coordinates)", model.reference_coordinates.shape)
    elements = np.asarray(elements)
    if elements.dtype.kind not in "iu" or np.any((elements < 0) | (elements >= model.n_elements)):
        raise ValueError(f"elements: must be element numbers 0..{model.n_elements - 1}")
    xi, r, theta = (np.broadcast_to(real_array(a, name), elements.shape)
                    for a, name in ((xi, "xi"), (r, "r"), (theta, "theta")))
    if np.any((xi < 0) | (xi > 1)):
        raise ValueError("xi: must lie in [0, 1]")
    dofs = model.element_dofs[elements]
    points = np.vstack([xi, r * np.cos(theta), r * np.sin(theta),
                        model.properties[elements, 0]])
    mapped = _strain_function().map(len(elements))
    out = mapped(e[dofs].T, model.reference_coordinates[dofs].T, points)
    return np.asarray(out).T


@dataclass(frozen=True)
class SurfaceStrain:
    """Axial strain E_xx [-] on the outer surface, sampled on a grid
    (n_elements, SURFACE_AXIAL_SAMPLES, SURFACE_ANGULAR_SAMPLES)."""

    axial: np.ndarray

    @property
    def range(self) -> tuple[float, float]:
        return float(self.axial.min()), float(self.axial.max())


def outer_surface_axial_strain(model: BeamModel, e: np.ndarray) -> SurfaceStrain:
    """E_xx over the outer surface r = R_o of every element, on the sampling grid."""
    n = model.n_elements
    element, xi, theta = np.meshgrid(
        np.arange(n), np.linspace(0.0, 1.0, SURFACE_AXIAL_SAMPLES),
        2 * np.pi * np.arange(SURFACE_ANGULAR_SAMPLES) / SURFACE_ANGULAR_SAMPLES,
        indexing="ij")
    radius = model.properties[element, 3]
    strains = green_lagrange_strains(model, e, element.ravel(), xi.ravel(), radius.ravel(),
                                     theta.ravel())
    return SurfaceStrain(strains[:, 0].reshape(element.shape))


@dataclass(frozen=True)
class CrossSectionDeformation:
    """The section's own deformation per element, from its directors d2 = r_y, d3 = r_z
    (the section coordinates of Eq. 4), arrays (n_elements,) [-]: ``arc`` the elements'
    mid-points on the reference arc [m]; ``area_change`` |d2 x d3| / |d2_0 x d3_0| - 1
    (the section's area, the product of its transverse stretches); ``ovalization`` |d2| /
    |d2_0| - |d3| / |d3_0| (the difference of the two transverse stretches: a circle
    turned into an ellipse); ``shear`` the angle [rad] by which d2 and d3 leave a right
    angle. Each is the mean over the points of the element's in-plane rule (where the
    energy sees the section: :attr:`.ContinuumModel.in_plane_rule`, 2 by default and for
    a model without one): the linear interpolation of a turning director shortens it
    between the nodes by O((k l)^2), the nodal directors lengthen to offset that, and
    these points see the offset's neutral level, so the values are the section's, not
    the interpolation's (tested against the director rod). Meaningful only for the continuum model: the
    structural model's section is rigid (its directors are held unit and normal by a
    penalty)."""

    arc: np.ndarray
    area_change: np.ndarray
    ovalization: np.ndarray
    shear: np.ndarray


def cross_section_deformation(model: BeamModel, e: np.ndarray) -> CrossSectionDeformation:
    """The cross-section deformation of full coordinates e (12 n_nodes,) [m, -]."""
    e = real_array(e, "e (the full nodal coordinates)", model.reference_coordinates.shape)
    nodes, reference = (np.asarray(v).reshape(-1, COORDINATES_PER_NODE)
                        for v in (e, model.reference_coordinates))
    # A model without an in-plane rule (the structural one) is sampled on the default's.
    xi, weights = gauss_legendre_unit(model.elastic.in_plane_rule if isinstance(
        model.elastic, ContinuumModel) else DEFAULT_IN_PLANE_POINTS)

    def at_points(v, columns):
        # (n_elements, points, 3): the linear director field between each element's nodes
        d = v[:, columns]
        return d[:-1, None, :] * (1 - xi)[None, :, None] + d[1:, None, :] * xi[None, :, None]

    y, z = slice(GRADIENT_Y, GRADIENT_Y + 3), slice(GRADIENT_Z, GRADIENT_Z + 3)
    d2, d3, d2_0, d3_0 = (at_points(v, c) for v, c in ((nodes, y), (nodes, z),
                                                        (reference, y), (reference, z)))
    size = (lambda v: np.linalg.norm(v, axis=-1))
    cosine = np.einsum("kpi,kpi->kp", d2, d3) / (size(d2) * size(d3))
    mean = (lambda v: v @ weights)
    lengths = model.properties[:, 0]
    return CrossSectionDeformation(
        arc=np.cumsum(lengths) - lengths / 2,
        area_change=mean(size(np.cross(d2, d3)) / size(np.cross(d2_0, d3_0)) - 1),
        ovalization=mean(size(d2) / size(d2_0) - size(d3) / size(d3_0)),
        shear=mean(np.pi / 2 - np.arccos(np.clip(cosine, -1.0, 1.0))))
