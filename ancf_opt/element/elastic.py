"""Elastic models: the strain energy of one element in generalized strains (Eqs. 11-18).

Every model here writes the element's strain energy as a quadratic form

    U(e) = 1/2 sum_g (s_g - s_g0)^T C_g (s_g - s_g0),      Q_k = dU/de (Eq. 18),

over strain groups g (integration points): the generalized strains s_g = f_g(q_g) are a
pointwise nonlinear function of a few kinematic quantities q_g = A_g e that are linear in
the nodal coordinates (gradients at the point), s_g0 = f_g(A_g e0) are the reference values
and C_g is a constant symmetric weight (elastic constants times quadrature weights).
Derivatives are taken of f_g in q_g only and chained through A_g, which keeps the element
functions small. The forward solver uses that form twice: Q_k and the exact
tangent stiffness follow by automatic differentiation, and the stresses sigma = C (s - s_0)
can be iterated as independent unknowns (the mixed-integration-point Newton), which keeps
spurious axial stress out of the geometric stiffness after large rotation steps.

``ContinuumModel``
    The paper's continuum-mechanics energy: Green-Lagrange strain from the deformation
    gradient J = J_e J_0^-1 (Eqs. 9, 11, 14), St. Venant-Kirchhoff material (Eq. 16),
    integrated over the element volume in (x, r, theta) (Eqs. 17, 42-45), with a
    choice of Poisson-locking remedy.
``StructuralModel``
    A geometrically exact (Kirchhoff) rod energy from the same coordinates: axial strain,
    curvatures and torsion of the centre line's cross-section frame, plus penalties at the
    two nodes that keep r_y, r_z unit, orthogonal and normal to r_x (after Gerstmayr,
    Matikainen and Mikkola's ANCF beams).

Element properties are symbolic inputs in the order of ``PROPERTY_NAMES``, so one CasADi
Function serves every element of a mesh whatever its length, section or material.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Literal, NamedTuple, get_args

import casadi as ca
import numpy as np

from ..core.options import AT_LEAST_ONE, POSITIVE, Range, check_options, option
from .cross_section import section_rule
from .kinematics import COORDINATES_PER_ELEMENT, GRADIENT_X, GRADIENT_Y, GRADIENT_Z, \
    centre_line_gradient, centre_line_second_gradient, director_gradients, directors, \
    gradient_matrix, node_vector, section_frame_axes
from .rotation import MomentFrame

PROPERTY_NAMES = ("length", "youngs_modulus", "poissons_ratio", "outer_radius", "inner_radius")
"""Per-element properties [m, Pa, -, m, m], the third input of every strain function."""

SectionIntegral = Literal["auto", "closed_form", "quadrature"]

LockingRemedy = Literal["none", "split_axial", "centreline_poisson", "poisson_free",
                        "fibre_stretch"]
LOCKING_REMEDIES = get_args(LockingRemedy)
SEPARATING_REMEDIES = ("split_axial", "fibre_stretch")
"""The remedies whose energy has no term coupling the section's in-plane strains to the
axial strain, so that those can be integrated along the element on their own rule."""

IN_PLANE = (1, 2, 5)
"""The Voigt components of the section's in-plane strains: e_yy, e_zz, 2 e_yz."""

DEFAULT_IN_PLANE_POINTS = 2
"""Gauss points along the element for the in-plane strains of a separating remedy."""


class StrainGroup(NamedTuple):
    """One integration point: q = kinematics @ e, s = strains(q, q0, props), weight C.

    kinematics: A (n_q, 24), may depend on the element properties;
    strains: Function (q (n_q,), q0 (n_q,), props) -> s (n_g,), q0 = A e0 of the reference;
    weight: C (n_g, n_g) [J per unit strain^2], may depend on props and e0.
    """

    kinematics: ca.SX
    strains: ca.Function
    weight: ca.SX


def unpack_properties(props: ca.SX):
    return tuple(props[i] for i in range(len(PROPERTY_NAMES)))


def gauss_legendre_unit(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(points)
    return 0.5 * (x + 1.0), 0.5 * w


def _upper_cholesky(c: ca.SX) -> ca.SX:
    """R (3 x 3, upper triangular) with R^T R = c for a symmetric positive definite c."""
    r11 = ca.sqrt(c[0, 0])
    r12 = c[0, 1] / r11
    r13 = c[0, 2] / r11
    r22 = ca.sqrt(c[1, 1] - r12**2)
    r23 = (c[1, 2] - r12 * r13) / r22
    r33 = ca.sqrt(c[2, 2] - r13**2 - r23**2)
    return ca.vertcat(ca.horzcat(r11, r12, r13), ca.horzcat(0, r22, r23), ca.horzcat(0, 0, r33))


def green_lagrange_strain(je: ca.SX, j0: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Green-Lagrange strain (3 x 3) in the reference material frame, and |J_0|.

    je, j0: J_e and J_0 (3 x 3) at one material point (Eq. 9). The frame is the
    Gram-Schmidt frame of J_0's columns (J_0 = Q R), so its first axis is the reference
    fibre; for a straight reference the strain is 1/2 (J_e^T J_e - I) of Eq. 14.
    |J_0| = dV_0 / dV.
    """
    r = _upper_cholesky(j0.T @ j0)
    r_inv = ca.solve(r, ca.SX.eye(3))
    strain = 0.5 * (r_inv.T @ (je.T @ je) @ r_inv - ca.SX.eye(3))
    return strain, r[0, 0] * r[1, 1] * r[2, 2]


def voigt(strain: ca.SX) -> ca.SX:
    """Strain vector of Eq. 15: [e_xx, e_yy, e_zz, 2 e_xy, 2 e_xz, 2 e_yz]."""
    return ca.vertcat(strain[0, 0], strain[1, 1], strain[2, 2],
                      2 * strain[0, 1], 2 * strain[0, 2], 2 * strain[1, 2])


def elasticity_matrix(youngs_modulus, poissons_ratio) -> ca.SX:
    """Isotropic elasticity matrix E (6 x 6) of Eq. 16 for the strain vector of Eq. 15 [Pa]."""
    lam = youngs_modulus * poissons_ratio / ((1 + poissons_ratio) * (1 - 2 * poissons_ratio))
    mu = youngs_modulus / (2 * (1 + poissons_ratio))
    d = ca.SX.zeros(6, 6)
    for i in range(3):
        for j in range(3):
            d[i, j] = lam + (2 * mu if i == j else 0)
        d[3 + i, 3 + i] = mu
    return d


def uncoupled_matrix(youngs_modulus, poissons_ratio) -> ca.SX:
    """diag(E, E, E, G, G, G): the elasticity matrix without Poisson coupling [Pa]."""
    shear = youngs_modulus / (2 * (1 + poissons_ratio))
    return ca.diag(ca.vertcat(youngs_modulus, youngs_modulus, youngs_modulus,
                              shear, shear, shear))


def linear_map(expression_of_e, size: int = COORDINATES_PER_ELEMENT) -> ca.SX:
    """A with expression_of_e(e) = A e, for an expression linear in the ``size`` element
    coordinates."""
    e = ca.SX.sym("e", size)
    return ca.jacobian(expression_of_e(e), e)


def _green_lagrange_function(fibre_stretch: bool = False) -> ca.Function:
    """Eq. 15 strains of q = vec(J_e); with ``fibre_stretch`` the first is the stretch
    of the reference fibre minus 1, sqrt(1 + 2 e_xx) - 1, instead of e_xx."""
    q = ca.SX.sym("q", 9)
    q0 = ca.SX.sym("q0", 9)
    props = ca.SX.sym("props", len(PROPERTY_NAMES))
    strain, _ = green_lagrange_strain(ca.reshape(q, 3, 3), ca.reshape(q0, 3, 3))
    s = voigt(strain)
    if fibre_stretch:
        s[0] = ca.sqrt(1 + 2 * s[0]) - 1
        return ca.Function("fibre_stretch_strains", [q, q0, props], [s])
    return ca.Function("green_lagrange", [q, q0, props], [s])


@dataclass(frozen=True)
class ContinuumModel:
    """Continuum-mechanics SVK energy over the volume (Eqs. 11-18, 42-45).

    locking_remedy (the constitutive matrix used at the volume points):
      ``none``: full SVK (Poisson-locked in bending);
      ``split_axial``: 1/2 E e_xx^2 plus SVK of the strain with e_xx removed;
      ``centreline_poisson``: diag(E, E, E, G, G, G) over the volume and the Poisson
      coupling (SVK minus that) on the centre line only;
      ``poisson_free``: SVK with nu = 0 (this changes the shear modulus too);
      ``fibre_stretch`` (default): as ``split_axial``, with the axial strain measured as
      the stretch of the reference fibre minus 1 (Biot) instead of Green-Lagrange e_xx,
      so that a fibre's strain is linear in its distance from the centre line, as in the
      rod; with Green-Lagrange the refined element tends to a rod of St. Venant-Kirchhoff
      fibres, 7.4e-3 L off the rod's rolling-up arc at lambda = 1.
    moment_frame: how a moment loads the element (:func:`.loads.velocity_transformation_
    function`): ``section`` (default) turns the directors' frame, ``gradients`` is the
    paper's G of J_e, which on this element loads a shear boundary layer in the element
    carrying the moment that grows as 1/l (the rolling-up at lambda = 2 stops converging
    at 64 elements).
    Quadrature: Gauss-Legendre with ``axial_points`` in x (5 integrate the straight
    element's degree-8 integrand exactly), ``radial_points`` in r (3 are exact) and
    ``angular_points`` equally spaced angles (5 are exact for the degree-4 section
    integrand; the fibre stretch's square root is not a polynomial, but on a plane
    section it is the root of a perfect square). A curved reference makes the integrand
    rational; the rule is then approximate.
    section_integral: ``closed_form`` integrates the Green-Lagrange terms over the section
    exactly, from its area and second, fourth and mixed moments
    (:func:`section_strain_groups`; only the fibre stretch's root keeps the section rule).
    It holds where the reference gradients are orthonormal and constant along the
    element (a straight reference), and :class:`.BeamModel` refuses it on any other;
    ``quadrature`` is a rule point per volume point as in Eq. 17; ``auto`` (default) is
    the closed form on a straight reference and quadrature on a curved one, resolved
    when the model is built (:func:`resolved_section_integral`).
    in_plane_points: Gauss points along the element for the section's in-plane strains
    (e_yy, e_zz, e_yz) of a separating remedy (split_axial, fibre_stretch), whose energy
    does not couple them to the axial strain. None (default) is 2: the linear director
    field shortens between the nodes of a bent element by O((k l)^2), a bubble that the
    2 points see at equal height, so a uniform lengthening of the nodal directors takes
    it out; with the full rule it stays as in-plane strain whose energy against the
    bending energy grows as k^2 l^4 / R^2, and slender sections lock (bench forward,
    table "Slender sections"). The other remedies couple these strains to e_xx and
    integrate them with ``axial_points``; setting it for them is an error.
    """

    locking_remedy: LockingRemedy = option("fibre_stretch", "continuum: Poisson-locking "
                                           "remedy (and axial strain measure)")
    axial_points: int = option(5, "Gauss points along an element", AT_LEAST_ONE)
    radial_points: int = option(3, "continuum: Gauss points across the radius", AT_LEAST_ONE)
    angular_points: int = option(5, "continuum: points around the section", AT_LEAST_ONE)
    moment_frame: MomentFrame = option(
        "section", "continuum: a moment turns the directors' frame, or J_e = [r_x, r_y, r_z] "
        "(Eq. 28)")
    section_integral: SectionIntegral = option(
        "auto", "continuum: the section integral in closed form (straight reference only), "
        "by quadrature, or auto (closed form where the reference is straight)")
    in_plane_points: int | None = option(
        None, "continuum: Gauss points along an element for the section's in-plane strains "
        "(None: 2; only with split_axial or fibre_stretch)", AT_LEAST_ONE)

    name = "continuum"
    coordinates_per_element = COORDINATES_PER_ELEMENT
    rigid_section = False
    """The section deforms: a cable sits at its material point (:mod:`ancf_opt.loads.routing`)."""

    def __post_init__(self) -> None:
        check_options(self, "elastic")
        if self.in_plane_points is not None and self.locking_remedy not in SEPARATING_REMEDIES:
            raise ValueError(f"elastic.in_plane_points: only for the remedies "
                             f"{', '.join(SEPARATING_REMEDIES)}; {self.locking_remedy!r} "
                             f"couples the section's strains to e_xx")

    @property
    def separates_in_plane(self) -> bool:
        """The section's in-plane strains are integrated on their own rule."""
        return self.locking_remedy in SEPARATING_REMEDIES

    @property
    def in_plane_rule(self) -> int:
        """Gauss points along the element for the in-plane strains (their own rule for a
        separating remedy, else ``axial_points``)."""
        if not self.separates_in_plane:
            return self.axial_points
        return DEFAULT_IN_PLANE_POINTS if self.in_plane_points is None \
            else self.in_plane_points

    def volume_matrix(self, young, nu) -> ca.SX:
        if self.locking_remedy == "none":
            return elasticity_matrix(young, nu)
        if self.locking_remedy in ("split_axial", "fibre_stretch"):
            d = elasticity_matrix(young, nu)
            d[0, :] = 0
            d[:, 0] = 0
            d[0, 0] = young
            return d
        if self.locking_remedy == "poisson_free":
            return elasticity_matrix(young, 0.0)
        return uncoupled_matrix(young, nu)

    def strain_groups(self, e0: ca.SX, props: ca.SX) -> list[StrainGroup]:
        """``closed_form``: one group per axial point (:func:`section_strain_groups`);
        ``quadrature``: one per volume (and centre-line) point, q = vec(J_e), s = Eq. 15
        strains; a separating remedy's in-plane strains on their own points either way."""
        if self.section_integral == "closed_form":
            from .section_integral import section_strain_groups   # it builds on this module
            return section_strain_groups(self, props)
        length, young, nu, r_out, r_in = unpack_properties(props)
        strains = _green_lagrange_function(self.locking_remedy == "fibre_stretch")
        xg, wg = gauss_legendre_unit(self.axial_points)
        t, w_r, theta, w_theta = section_rule(self.radial_points, self.angular_points)
        d_volume = self.volume_matrix(young, nu)

        def group(xk, y, z, weight, d):
            a = linear_map(lambda e: ca.vec(gradient_matrix(e, xk, y, z, length)))
            j0 = ca.reshape(a @ e0, 3, 3)
            _, volume_ratio = green_lagrange_strain(j0, j0)
            return StrainGroup(a, strains, weight * volume_ratio * d)

        def volume_groups(rule, d):
            groups = []
            for xk, wx in zip(*rule):
                for tk, wr in zip(t, w_r):
                    radius = r_in + tk * (r_out - r_in)
                    for th, wt in zip(theta, w_theta):
                        groups.append(group(xk, radius * np.cos(th), radius * np.sin(th),
                                            length * wx * (r_out - r_in) * wr * radius * wt, d))
            return groups

        if self.separates_in_plane:
            d_in_plane = ca.SX.zeros(6, 6)
            for i in IN_PLANE:
                for j in IN_PLANE:
                    d_in_plane[i, j] = d_volume[i, j]
            groups = volume_groups((xg, wg), d_volume - d_in_plane) + volume_groups(
                gauss_legendre_unit(self.in_plane_rule), d_in_plane)
        else:
            groups = volume_groups((xg, wg), d_volume)
        if self.locking_remedy == "centreline_poisson":
            d_coupling = elasticity_matrix(young, nu) - uncoupled_matrix(young, nu)
            area = np.pi * (r_out**2 - r_in**2)
            for xk, wx in zip(xg, wg):
                groups.append(group(xk, 0.0, 0.0, length * area * wx, d_coupling))
        return groups


def _unit(v: ca.SX) -> ca.SX:
    return v / ca.norm_2(v)


def rod_strains(r_x: ca.SX, r_xx: ca.SX, d2: ca.SX, d2_x: ca.SX, d3: ca.SX,
                d3_x: ca.SX) -> ca.SX:
    """[|r_x|, K1, K2, K3]: stretch and the Darboux vector (torsion K1, curvatures K2, K3)
    per unit parameter length [1/m] of the centre line's cross-section frame.

    The frame (t, n2, n3) is :func:`.kinematics.section_frame` of r_x and both directors
    (the rotation closest to them about t, so bending about any axis of the section
    measures no spurious twist); K1 = n2' . n3, K2 = -t' . n3, K3 = t' . n2 with
    ' = d/dx. With a = |r_x|, the axes u, v of :func:`.kinematics.section_frame_axes`
    (n2 = u / |u|, n3 = v / |u|) and t' = (I - t t^T) r_xx / a, these are

        K3 = r_xx . u / (a |u|),  K2 = -r_xx . v / (a |u|),
        K1 = u' . v / |u|^2 = [d2_x . v - d3_x . u
                               + ((d3 . t) r_xx . u - (d2 . t) r_xx . v) / a] / |u|^2,

    the frame's derivatives written out (u' . v needs only the terms of u' normal to t
    and to u), which keeps the Hessian small.
    """
    stretch = ca.norm_2(r_x)
    t, u, v = section_frame_axes(r_x, d2, d3)
    size_squared = ca.dot(u, u)
    scale = stretch * ca.sqrt(size_squared)
    r_xx_u, r_xx_v = ca.dot(r_xx, u), ca.dot(r_xx, v)
    torsion = (ca.dot(d2_x, v) - ca.dot(d3_x, u)
               + (ca.dot(d3, t) * r_xx_u - ca.dot(d2, t) * r_xx_v) / stretch) / size_squared
    return ca.vertcat(stretch, torsion, -r_xx_v / scale, r_xx_u / scale)


def director_strains(r_x: ca.SX, r_y: ca.SX, r_z: ca.SX) -> ca.SX:
    """Shear and cross-section strains of the directors at a node (5,):
    [t.r_y, t.r_z, E_yy, E_zz, sqrt(2) E_yz] with t = r_x / |r_x| and the section's
    Green-Lagrange strain E_yy = (|r_y|^2 - 1)/2, E_zz = (|r_z|^2 - 1)/2, E_yz = r_y.r_z / 2.
    Their sum of squares, (t.r_y)^2 + (t.r_z)^2 + |E|_F^2, does not change when (r_y, r_z)
    turn together about t, so the penalty has no preferred section axis (with r_y.r_z in
    place of sqrt(2) E_yz it weighted the shear twice and was not isotropic)."""
    t = _unit(r_x)
    return ca.vertcat(ca.dot(t, r_y), ca.dot(t, r_z), 0.5 * (ca.dot(r_y, r_y) - 1),
                      0.5 * (ca.dot(r_z, r_z) - 1), ca.dot(r_y, r_z) / np.sqrt(2.0))


def _split_function(name: str, strain, sizes: int, count: int) -> ca.Function:
    """Function (q, q0, props) -> strain(*split(q)) for ``count`` 3-vectors in q."""
    q = ca.SX.sym("q", sizes * count)
    q0 = ca.SX.sym("q0", sizes * count)
    props = ca.SX.sym("props", len(PROPERTY_NAMES))
    parts = [q[sizes * k:sizes * (k + 1)] for k in range(count)]
    return ca.Function(name, [q, q0, props], [strain(*parts)])


MIN_STRUCTURAL_POINTS = 3
"""Fewest Gauss points of the structural element: 2 leave the axial strain a zero-energy
mode (found when the clamp's axial stretch was freed: the rolling-up no longer converged
at any mesh)."""


@dataclass(frozen=True)
class StructuralModel:
    """Geometrically exact Kirchhoff rod energy from the ANCF coordinates.

    U = int_0^l 1/2 [EA eps^2 + GJ (K1 - K1_0)^2 + EI ((K2 - K2_0)^2 + (K3 - K3_0)^2)] ds_0
        + 1/2 k (l/2) sum_nodes |g - g_0|^2,

    with eps = |r_x| / |r0_x| - 1, curvatures per reference arc length (ds_0 = |r0_x| dx),
    and the director strains g of :func:`director_strains` penalized at the two nodes only
    (integrated along the element they lock), k = ``penalty_factor`` EI / l^2 per unit
    length. ``axial_points`` Gauss-Legendre points integrate the rational integrand in x;
    against 5, 3 change the rolling-up's error by less than 1 % from 8 elements on and
    the elastica's by at most a factor 2.4 (at 4 elements; 3 are then the more accurate),
    so 3 is the default and the least: with 2, the axial strain (quadratic in x) can vanish at
    both points, u' ~ (x - g1)(x - g2) in every element, a zero-energy mode of the chain
    that only a clamp holding |r_x| suppresses (MIN_STRUCTURAL_POINTS).
    """

    axial_points: int = option(3, "Gauss points along an element",
                               Range(MIN_STRUCTURAL_POINTS))
    penalty_factor: float = option(1.0e3, "structural: director penalty in EI/l^2", POSITIVE,
                                   unit="-")

    name = "structural"
    coordinates_per_element = COORDINATES_PER_ELEMENT
    rigid_section = True
    moment_frame = "gradients"
    """The directors stay normal to r_x (penalty): the paper's G (Eq. 34) is exact."""
    """The section stays rigid and normal to the centre line (:mod:`ancf_opt.loads.routing`)."""

    def __post_init__(self) -> None:
        try:
            check_options(self, "elastic")
        except ValueError as err:
            if self.axial_points < MIN_STRUCTURAL_POINTS:
                raise ValueError(f"{err} for the structural model: with fewer the axial "
                                 f"strain has a zero-energy mode in every element") from None
            raise

    def strain_groups(self, e0: ca.SX, props: ca.SX) -> list[StrainGroup]:
        """A [|r_x|, K1, K2, K3] group per Gauss point, a director group per node."""
        length, young, nu, r_out, r_in = unpack_properties(props)
        area = np.pi * (r_out**2 - r_in**2)
        inertia = np.pi * (r_out**4 - r_in**4) / 4
        shear = young / (2 * (1 + nu))
        stiffness = ca.vertcat(young * area, shear * 2 * inertia, young * inertia,
                               young * inertia)
        rod = _split_function("rod_strains", rod_strains, 3, 6)
        groups = []
        for xk, wx in zip(*gauss_legendre_unit(self.axial_points)):
            a = linear_map(lambda e: ca.vertcat(
                centre_line_gradient(e, xk, length), centre_line_second_gradient(e, xk, length),
                directors(e, xk)[0], director_gradients(e, length)[0],
                directors(e, xk)[1], director_gradients(e, length)[1]))
            stretch0 = ca.norm_2((a @ e0)[:3])
            # eps = |r_x|/|r0_x| - 1 and K/|r0_x| per reference length, ds_0 = |r0_x| dx.
            groups.append(StrainGroup(a, rod, ca.diag(stiffness * length * wx / stretch0)))
        penalty = self.penalty_factor * young * inertia / length**2 * 0.5 * length
        director = _split_function("director_strains", director_strains, 3, 3)
        for node in (0, 1):
            a = linear_map(lambda e: ca.vertcat(node_vector(e, node, GRADIENT_X),
                                                 node_vector(e, node, GRADIENT_Y),
                                                 node_vector(e, node, GRADIENT_Z)))
            groups.append(StrainGroup(a, director, penalty * ca.SX.eye(5)))
        return groups


ElasticModel = ContinuumModel | StructuralModel

ELASTIC_MODELS: dict[str, type] = {"structural": StructuralModel, "continuum": ContinuumModel}
"""The elastic models by the name a scene gives them (elastic.model)."""


def resolved_section_integral(model: ElasticModel,
                              straight: Callable[[], bool]) -> ElasticModel:
    """A continuum model with ``section_integral = "auto"`` resolved for a reference that
    is ``straight()`` or not; ValueError for a closed form asked for on a curved
    reference, where it does not hold. Other models have no section integral."""
    if not isinstance(model, ContinuumModel):
        return model
    if model.section_integral == "auto":
        return replace(model, section_integral="closed_form" if straight() else "quadrature")
    if model.section_integral == "closed_form" and not straight():
        raise ValueError("elastic.section_integral: the closed form holds for a straight "
                         "reference only; use quadrature or auto")
    return model

