"""The fully parameterized two-node 3D ANCF beam element (paper Section 3, Eqs. 1-10).

Per node the 12 nodal coordinates are ``[r, r_x, r_y, r_z]`` (Eq. 1), so an element
has 24. The shape functions are cubic Hermite in the axial coordinate x and linear in
the cross-section coordinates y, z, which splits the position field (Eq. 4) into

    r(x, y, z) = r_c(xi) + y d_2(xi) + z d_3(xi),    xi = x / l,

with r_c the cubic centre line and d_2, d_3 the linearly interpolated cross-section
gradients (directors). All nodal coordinates in this package are stored in the
structure frame (SCS); a rotated body frame A_o (Eqs. 2-6) enters through the
reference coordinates e0 that a mesh builds (see :mod:`ancf_opt.model`).

Functions here take CasADi SX (or numpy) arguments so the same code serves the
symbolic element functions and numeric post-processing.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

AXES = "XYZ"
"""The names of the structure frame's axes, in order."""

COORDINATES_PER_NODE = 12
COORDINATES_PER_ELEMENT = 24

# Offsets of the four 3-vectors inside one node's 12 coordinates (Eq. 1).
POSITION, GRADIENT_X, GRADIENT_Y, GRADIENT_Z = 0, 3, 6, 9


def node_vector(e: ca.SX, node: int, offset: int) -> ca.SX:
    """3-vector ``offset`` (POSITION, GRADIENT_X, ...) of element node 0 or 1 from e (24,)."""
    start = COORDINATES_PER_NODE * node + offset
    return e[start:start + 3]


def hermite(xi):
    """Cubic Hermite functions (h1, h2, h3, h4) at xi in [0, 1]; h2, h4 multiply l r_x."""
    return (1 - 3 * xi**2 + 2 * xi**3,
            xi - 2 * xi**2 + xi**3,
            3 * xi**2 - 2 * xi**3,
            -xi**2 + xi**3)


def shape_function_weights(xi, y, z, length: float):
    """The eight scalar shape functions of S (Eq. 4), one per nodal 3-vector.

    S(x, y, z) = [s_1 I, ..., s_8 I] (3 x 24) with x = xi * length [m], y, z [m].
    """
    h1, h2, h3, h4 = hermite(xi)
    return (h1, length * h2, y * (1 - xi), z * (1 - xi),
            h3, length * h4, y * xi, z * xi)


def shape_function_matrix(xi: float, y: float, z: float, length: float) -> np.ndarray:
    """Numeric S (3, 24) of Eq. 4 at the material point (xi * length, y, z) [m]."""
    weights = shape_function_weights(xi, y, z, length)
    return np.hstack([w * np.eye(3) for w in weights])


def hermite_first_derivatives(xi):
    """d/dxi of the Hermite functions (h1, h2, h3, h4)."""
    return (-6 * xi + 6 * xi**2, 1 - 4 * xi + 3 * xi**2, 6 * xi - 6 * xi**2, -2 * xi + 3 * xi**2)


def hermite_second_derivatives(xi):
    """d^2/dxi^2 of the Hermite functions (h1, h2, h3, h4)."""
    return (-6 + 12 * xi, -4 + 6 * xi, 6 - 12 * xi, -2 + 6 * xi)


def hermite_interpolation(r_1, r_x_1, r_2, r_x_2, weights, length):
    """h1 r_1 + l h2 r_x,1 + h3 r_2 + l h4 r_x,2: the cubic Hermite combination of the
    two nodes' positions and slopes, with weights (h1..h4) from :func:`hermite` or its
    derivatives (any vector size: the 3D element's and the planar element's)."""
    h1, h2, h3, h4 = weights
    return h1 * r_1 + length * h2 * r_x_1 + h3 * r_2 + length * h4 * r_x_2


def _hermite_combination(e, weights, length):
    return hermite_interpolation(node_vector(e, 0, POSITION), node_vector(e, 0, GRADIENT_X),
                                 node_vector(e, 1, POSITION), node_vector(e, 1, GRADIENT_X),
                                 weights, length)


def centre_line(e, xi, length):
    """Centre-line position r_c(xi) (3,) [m] of element coordinates e (24,)."""
    return _hermite_combination(e, hermite(xi), length)


def centre_line_gradient(e, xi, length):
    """r_x = dr_c/dx (3,) [-] on the centre line."""
    return _hermite_combination(e, hermite_first_derivatives(xi), length) / length


def centre_line_second_gradient(e, xi, length):
    """r_xx = d^2 r_c/dx^2 (3,) [1/m] on the centre line."""
    return _hermite_combination(e, hermite_second_derivatives(xi), length) / length**2


def directors(e, xi):
    """Cross-section gradients (d_2, d_3) = (r_y, r_z) at xi, linear between the nodes."""
    d2 = (1 - xi) * node_vector(e, 0, GRADIENT_Y) + xi * node_vector(e, 1, GRADIENT_Y)
    d3 = (1 - xi) * node_vector(e, 0, GRADIENT_Z) + xi * node_vector(e, 1, GRADIENT_Z)
    return d2, d3


def director_gradients(e, length):
    """(d d_2/dx, d d_3/dx) (3,) each [1/m], constant along the element."""
    return ((node_vector(e, 1, GRADIENT_Y) - node_vector(e, 0, GRADIENT_Y)) / length,
            (node_vector(e, 1, GRADIENT_Z) - node_vector(e, 0, GRADIENT_Z)) / length)


def section_frame_axes(r_x, d2, d3):
    """(t, u, v): the unit tangent t = r_x / |r_x| and the section axes u, v (3,) each,
    normal to t and to each other, of equal length |u| = |v|; n2 = u / |u|, n3 = v / |u|.

    u = P d2 + P d3 x t = d2 - (d2 . t) t + d3 x t, v = t x u, with P = I - t t^T: in the
    plane normal to t, (n2, n3) is the rotation closest to the projected directors
    (P d2, P d3) (the 2D polar decomposition), so both directors define it alike. A frame
    from d2 alone turns about t between the nodes of an element bent about an axis that
    is neither director, by about sin(2 phi) theta^2 / 8 at mid-element (theta the rotation
    per element, phi the bending axis from d2), because linear interpolation shortens the
    directors' components normal to the bending axis only; the projected directors are
    then a symmetric stretch of a rotated frame, whose polar rotation is that frame.
    """
    t = r_x / ca.norm_2(r_x)
    u = d2 - ca.dot(d2, t) * t + ca.cross(d3, t)
    return t, u, ca.cross(t, u)


def section_frame(r_x, d2, d3):
    """(t, n2, n3): the orthonormal section frame of :func:`section_frame_axes` (3,) each."""
    t, u, v = section_frame_axes(r_x, d2, d3)
    size = ca.norm_2(u)
    return t, u / size, v / size


def position(e, xi, y, z, length):
    """Position r(x, y, z) (3,) [m] of a material point (Eq. 4)."""
    d2, d3 = directors(e, xi)
    return centre_line(e, xi, length) + y * d2 + z * d3


def gradient_matrix(e, xi, y, z, length):
    """J_e = dr/dx (3 x 3, columns r_x, r_y, r_z) at the material point (xi * l, y, z)."""
    d2, d3 = directors(e, xi)
    d2_x, d3_x = director_gradients(e, length)
    r_x = centre_line_gradient(e, xi, length) + y * d2_x + z * d3_x
    return ca.horzcat(r_x, d2, d3)


def straight_elements(e0: np.ndarray, lengths: np.ndarray, tolerance: float = 1e-12) -> bool:
    """Whether every element of the nodal coordinates e0 (12 (n + 1),) [m, -] with lengths
    (n,) [m] is straight with orthonormal gradients: J_0 the same rotation at both of its
    nodes and r_2 - r_1 = l r_x (then J_0 is that rotation throughout the element)."""
    nodes = np.asarray(e0, dtype=float).reshape(-1, COORDINATES_PER_NODE)
    frames = nodes[:, GRADIENT_X:].reshape(-1, 3, 3)   # rows r_x, r_y, r_z
    orthonormal = np.abs(np.einsum("nij,nkj->nik", frames, frames) - np.eye(3)) <= tolerance
    scale = max(float(np.max(np.abs(nodes[:, :3]), initial=0.0)), float(np.max(lengths)))
    chords = np.diff(nodes[:, :3], axis=0) - np.asarray(lengths)[:, None] * frames[:-1, 0]
    return bool(orthonormal.all() and np.all(np.abs(np.diff(frames, axis=0)) <= tolerance)
                and np.all(np.abs(chords) <= tolerance * scale))


def straight_nodal_coordinates(base: np.ndarray, rotation: np.ndarray,
                               arc_positions: np.ndarray) -> np.ndarray:
    """Nodal coordinates e0 (12 * n_nodes,) of a straight body along its body x axis.

    base (3,) [m] is the clamp position in the structure frame, rotation = A_o (3, 3)
    maps body to structure axes (Eq. 2), arc_positions (n_nodes,) [m] are the nodes'
    body x coordinates. Gradients are the body axes, so J_0 = A_o (Eq. 9).
    """
    nodes = []
    for s in arc_positions:
        nodes.append(np.concatenate([base + s * rotation[:, 0], rotation[:, 0],
                                     rotation[:, 1], rotation[:, 2]]))
    return np.concatenate(nodes)
