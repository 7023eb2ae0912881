"""The continuum element's section integral in closed form: on a straight element the
Green-Lagrange strain is quadratic in the section coordinates (y, z), so the SVK energy
over the circular section is a quadratic form in the strain's monomial coefficients,
weighted by the section's area, second, fourth and mixed moments (tested equal to the
exact 3 x 5 section rule to 1e-12). Only the fibre stretch's root keeps the rule."""
from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .cross_section import section_rule
from .elastic import IN_PLANE, PROPERTY_NAMES, StrainGroup, elasticity_matrix, \
    gauss_legendre_unit, linear_map, uncoupled_matrix, unpack_properties
from .kinematics import centre_line_gradient, director_gradients, directors

if TYPE_CHECKING:
    from .elastic import ContinuumModel


_MONOMIAL_STRAINS = ((0, (0, 1, 2, 3, 4, 5)), (1, (0, 3, 4)), (2, (0, 3, 4)), (3, (0,)),
                     (4, (0,)), (5, (0,)))
"""(monomial m, the Voigt components of E_m that can be nonzero) for the monomials
phi_m = 1, y, z, y^2, yz, z^2 (m = 0..5) of the strain on a straight element's section,
E(y, z) = sum_m phi_m(y, z) E_m."""


def _monomial_strains(r_x, d2, d3, d2_x, d3_x) -> dict[tuple[int, int], ca.SX]:
    """The coefficients E_m[i] of the Voigt strain (Eq. 15) at the section point (y, z)
    of a straight element, from the centre line's r_x and the directors and their
    x-derivatives: J_e = [g, d2, d3], g = r_x + y d2_x + z d3_x (Eq. 9, J_0 = I), so
    E = 1/2 (J_e^T J_e - I) is quadratic in (y, z)."""
    dot = ca.dot
    return {(0, 0): 0.5 * (dot(r_x, r_x) - 1), (0, 1): 0.5 * (dot(d2, d2) - 1),
            (0, 2): 0.5 * (dot(d3, d3) - 1), (0, 3): dot(r_x, d2), (0, 4): dot(r_x, d3),
            (0, 5): dot(d2, d3),
            (1, 0): dot(r_x, d2_x), (1, 3): dot(d2_x, d2), (1, 4): dot(d2_x, d3),
            (2, 0): dot(r_x, d3_x), (2, 3): dot(d3_x, d2), (2, 4): dot(d3_x, d3),
            (3, 0): 0.5 * dot(d2_x, d2_x), (4, 0): dot(d2_x, d3_x), (5, 0): 0.5 * dot(d3_x, d3_x)}


def section_moments(r_out, r_in) -> ca.SX:
    """M_mn = int phi_m phi_n dA (6 x 6) [m^2 .. m^6] over the annulus (R_i, R_o), for
    phi = 1, y, z, y^2, yz, z^2: the area, I = pi (R_o^4 - R_i^4) / 4, int y^4 = pi (R_o^6 - R_i^6)
    / 8 and int y^2 z^2 = pi (R_o^6 - R_i^6) / 24; the odd moments vanish."""
    area = np.pi * (r_out**2 - r_in**2)
    inertia = np.pi * (r_out**4 - r_in**4) / 4
    quartic = np.pi * (r_out**6 - r_in**6) / 8
    mixed = np.pi * (r_out**6 - r_in**6) / 24
    m = ca.SX.zeros(6, 6)
    m[0, 0] = area
    m[0, 3] = m[3, 0] = m[0, 5] = m[5, 0] = m[1, 1] = m[2, 2] = inertia
    m[3, 3] = m[5, 5] = quartic
    m[3, 5] = m[5, 3] = m[4, 4] = mixed
    return m


def section_strain_groups(model: "ContinuumModel", props: ca.SX) -> list[StrainGroup]:
    """The continuum energy of a straight element with the section integral in closed
    form: one group per axial point x_k, q = (r_x, d2, d3, d2_x, d3_x) (15,) there.

    int_A 1/2 E^T D E dA = 1/2 sum_mn M_mn E_m^T D E_n, so the generalized strains are
    the nonzero coefficients E_m[i] (quadratic in q) and the weight is l w_k M_mn D_ij
    (D: the remedy's volume matrix; centreline_poisson adds the area times the coupling
    on the constant terms, its centre-line points). With ``fibre_stretch`` the axial
    term 1/2 E (|g| - 1)^2 is not a polynomial in (y, z) and stays on the section rule:
    one strain |g(y_p, z_p)| per section point, the rest of D in closed form. A
    separating remedy's in-plane strains (e_yy, e_zz, e_yz, constant over the section)
    form their own groups at ``in_plane_rule`` axial points.
    """
    length, young, nu, r_out, r_in = unpack_properties(props)
    d_volume = model.volume_matrix(young, nu)
    moments = section_moments(r_out, r_in)
    fibre = model.locking_remedy == "fibre_stretch"
    pairs = [(m, i) for m, components in _MONOMIAL_STRAINS for i in components
             if not (fibre and i == 0)]
    # The in-plane strains are constant over the section (m = 0); a separating remedy
    # integrates them on their own rule along the element.
    in_plane = [(0, i) for i in IN_PLANE] if model.separates_in_plane else []
    pairs = [pair for pair in pairs if pair not in in_plane]

    def weight_of(pairs):
        weight = ca.SX.zeros(len(pairs), len(pairs))
        for a, (m, i) in enumerate(pairs):
            for b, (n, j) in enumerate(pairs):
                weight[a, b] = moments[m, n] * d_volume[i, j]
        return weight

    weight = weight_of(pairs)
    if model.locking_remedy == "centreline_poisson":
        d_coupling = elasticity_matrix(young, nu) - uncoupled_matrix(young, nu)
        constant = [a for a, (m, _) in enumerate(pairs) if m == 0]
        for a in constant:
            for b in constant:
                weight[a, b] += moments[0, 0] * d_coupling[pairs[a][1], pairs[b][1]]
    t, w_r, theta, w_theta = section_rule(model.radial_points, model.angular_points)
    points = [(tk, wr, th, wt) for tk, wr in zip(t, w_r) for th, wt in zip(theta, w_theta)]
    if fibre:
        fibre_weights = [young * (r_out - r_in) * wr * (r_in + tk * (r_out - r_in)) * wt
                         for tk, wr, _, wt in points]
        weight = ca.diagcat(weight, ca.diag(ca.vertcat(*fibre_weights)))
    strains = _section_strain_function(pairs, [(tk, th) for tk, _, th, _ in points]
                                       if fibre else [])

    def kinematics(xk):
        return linear_map(lambda e: ca.vertcat(centre_line_gradient(e, xk, length),
                                                *directors(e, xk), *director_gradients(e, length)))

    groups = [StrainGroup(kinematics(xk), strains, length * wx * weight)
              for xk, wx in zip(*gauss_legendre_unit(model.axial_points))]
    if in_plane:
        in_plane_strains = _section_strain_function(in_plane, [], "section_in_plane_strains")
        in_plane_weight = weight_of(in_plane)
        groups += [StrainGroup(kinematics(xk), in_plane_strains, length * wx * in_plane_weight)
                   for xk, wx in zip(*gauss_legendre_unit(model.in_plane_rule))]
    return groups


def _section_strain_function(pairs, fibre_points, name: str = "section_strains"
                              ) -> ca.Function:
    """(q (15,), q0, props) -> [E_m[i] for (m, i) in pairs, then |g| at each fibre point
    (t, theta) of the section rule]; ``name`` tells apart the functions of one model
    (their derivatives are cached by it)."""
    q = ca.SX.sym("q", 15)
    q0 = ca.SX.sym("q0", 15)
    props = ca.SX.sym("props", len(PROPERTY_NAMES))
    r_x, d2, d3, d2_x, d3_x = (q[3 * k:3 * (k + 1)] for k in range(5))
    coefficients = _monomial_strains(r_x, d2, d3, d2_x, d3_x)
    out = [coefficients[pair] for pair in pairs]
    _, _, _, r_out, r_in = unpack_properties(props)
    for tk, th in fibre_points:
        radius = r_in + tk * (r_out - r_in)
        out.append(ca.norm_2(r_x + radius * np.cos(th) * d2_x + radius * np.sin(th) * d3_x))
    name += f"_fibre_{len(fibre_points)}" if fibre_points else ""
    return ca.Function(name, [q, q0, props], [ca.vertcat(*out)])
