"""Element-level checks: rigid motions, AD forces against finite differences, symmetry,
and the velocity transformation G against the paper's explicit Eqs. 60-64."""
import numpy as np
import pytest

from ancf_opt.element.elastic import ContinuumModel, StructuralModel
from ancf_opt.element.kinematics import position, shape_function_matrix, straight_nodal_coordinates
from ancf_opt.element.rotation import velocity_transformation_function
from ancf_opt.statics.banded import dense_tangent
from ancf_opt.element.element_functions import ElementFunctions

LENGTH = 0.025
PROPS = [LENGTH, 40e6, 0.4, 0.01, 0.0]
MODELS = [StructuralModel(), ContinuumModel(locking_remedy="split_axial"),
          ContinuumModel(locking_remedy="none"), ContinuumModel(locking_remedy="centreline_poisson")]


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rigidly_moved(e, rot, shift):
    out = np.array(e, float).reshape(-1, 3) @ rot.T
    out[0::4] += shift  # rows r of every node (r, r_x, r_y, r_z)
    return out.ravel()


E0 = straight_nodal_coordinates(np.zeros(3), np.eye(3), np.array([0.0, LENGTH]))
RNG = np.random.default_rng(7)
DEFORMED = E0 + 0.02 * RNG.standard_normal(24)


@pytest.fixture(scope="module", params=MODELS, ids=lambda m: f"{m.name}-{getattr(m, 'locking_remedy', '')}")
def functions(request):
    return ElementFunctions.build(request.param)


def test_shape_functions_reproduce_position():
    xi, y, z = 0.3, 0.004, -0.002
    s = shape_function_matrix(xi, y, z, LENGTH)
    assert np.allclose(s @ DEFORMED, np.asarray(position(DEFORMED, xi, y, z, LENGTH)).ravel())


@pytest.mark.parametrize("base_rotation", [np.eye(3), rotation([1, 2, 3], 0.9)])
def test_rigid_motion_has_no_strain_energy_or_force(functions, base_rotation):
    e0 = rigidly_moved(E0, base_rotation, np.array([0.1, -0.2, 0.3]))
    moved = rigidly_moved(e0, rotation([0.3, -1.0, 0.5], 2.1), np.array([0.5, 0.2, -0.4]))
    stiff_force = PROPS[1] * np.pi * 0.01**4 / 4 / LENGTH**2  # EI / l^2 [N]
    assert float(functions.energy(moved, e0, PROPS)) < 1e-12 * stiff_force * LENGTH
    assert np.max(np.abs(np.array(functions.elastic_forces(moved, e0, PROPS)))) < 1e-9 * stiff_force
    # ... while a real deformation does store energy.
    assert float(functions.energy(DEFORMED, E0, PROPS)) > 1e-6


def test_ad_forces_equal_finite_difference_gradient(functions):
    forces = np.array(functions.elastic_forces(DEFORMED, E0, PROPS)).ravel()
    h = 1e-6
    fd = np.array([(float(functions.energy(DEFORMED + h * d, E0, PROPS))
                    - float(functions.energy(DEFORMED - h * d, E0, PROPS))) / (2 * h)
                   for d in np.eye(24)])
    assert np.allclose(forces, fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(fd)))


def test_tangent_is_exact_and_symmetric(functions):
    sigma = np.array(functions.stress(DEFORMED, E0, PROPS, np.zeros(24))).ravel()
    _, k = functions.tangent(DEFORMED, E0, PROPS, sigma)
    k = np.array(k)
    h = 1e-6
    fd = np.column_stack([(np.array(functions.elastic_forces(DEFORMED + h * d, E0, PROPS))
                           - np.array(functions.elastic_forces(DEFORMED - h * d, E0, PROPS)))
                          .ravel() / (2 * h) for d in np.eye(24)])
    scale = np.max(np.abs(k))
    assert np.allclose(k, k.T, atol=1e-9 * scale)
    assert np.allclose(k, fd, atol=1e-5 * scale)


G = velocity_transformation_function()


@pytest.mark.parametrize("xi", [0.0, 0.4, 1.0])
def test_g_maps_rigid_rotation_rates_to_angular_velocity(xi):
    omega = np.array([0.3, -1.2, 0.7])
    skew = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]],
                     [-omega[1], omega[0], 0]])
    # Coordinate velocities of a rigid rotation about the origin: every 3-vector turns.
    e_dot = (DEFORMED.reshape(-1, 3) @ skew.T).ravel()
    assert np.allclose(np.array(G(DEFORMED, xi, LENGTH) @ e_dot).ravel(), omega, atol=1e-12)


def paper_g_node_i(e, reciprocal_delta):
    """Eqs. 60-62 at node i with e_4..e_12 = r_x, r_y, r_z; Delta = det J_e (Eq. 64 reading)
    or, with reciprocal_delta, Eq. 63 as printed (1 / det J_e)."""
    e1 = {k + 1: e[k] for k in range(12)}
    e4, e5, e6, e7, e8, e9, e10, e11, e12 = (e1[k] for k in range(4, 13))
    det = (e4 * e8 * e12 - e4 * e9 * e11 - e5 * e7 * e12 + e5 * e9 * e10
           + e6 * e7 * e11 - e6 * e8 * e10)
    delta = 1 / det if reciprocal_delta else det
    g_rx = np.array([[0, e8 * e10 - e7 * e11, e9 * e10 - e7 * e12],
                     [e7 * e11 - e8 * e10, 0, e9 * e11 - e8 * e12],
                     [e7 * e12 - e9 * e10, e8 * e12 - e9 * e11, 0]])
    g_ry = np.array([[0, e4 * e11 - e5 * e10, e4 * e12 - e6 * e10],
                     [e5 * e10 - e4 * e11, 0, e5 * e12 - e6 * e11],
                     [e6 * e10 - e4 * e12, e6 * e11 - e5 * e12, 0]])
    g_rz = np.array([[0, e5 * e7 - e4 * e8, e6 * e7 - e4 * e9],
                     [e4 * e8 - e5 * e7, 0, e6 * e8 - e5 * e9],
                     [e4 * e9 - e6 * e7, e5 * e9 - e6 * e8, 0]])
    return np.hstack([np.zeros((3, 3)), g_rx, g_ry, g_rz]) / (2 * delta)


def test_g_by_ad_matches_paper_eqs_60_to_64_with_delta_det_je():
    e = DEFORMED.copy()
    e[3:12] *= 1.3  # a non-unit det J_e so that Delta and 1/Delta differ
    g_ad = np.array(G(e, 0.0, LENGTH))
    assert np.allclose(g_ad[:, 12:], 0.0)  # node j does not enter at xi = 0 (Eq. 59)
    g_paper = paper_g_node_i(e, reciprocal_delta=False)
    g_printed = paper_g_node_i(e, reciprocal_delta=True)
    assert np.allclose(g_ad[:, :12], g_paper, atol=1e-12)
    # Eq. 63 as printed (Delta = 1 / det J_e) is a typo: it does not give omega.
    assert not np.allclose(g_ad[:, :12], g_printed, atol=1e-3)


def test_eq_64_moment_about_y():
    e = DEFORMED.copy()
    e[3:12] *= 1.3
    m_y = 0.7
    q_ad = np.array(G(e, 0.0, LENGTH)).T @ np.array([0.0, m_y, 0.0])
    x = {k + 1: e[k] for k in range(12)}
    det = np.linalg.det(np.column_stack([e[3:6], e[6:9], e[9:12]]))
    eq64 = np.array([0, 0, 0, x[7] * x[11] - x[8] * x[10], 0, x[9] * x[11] - x[8] * x[12],
                     x[5] * x[10] - x[4] * x[11], 0, x[5] * x[12] - x[6] * x[11],
                     x[4] * x[8] - x[5] * x[7], 0, x[6] * x[8] - x[5] * x[9]]) * m_y / (2 * det)
    assert np.allclose(q_ad[:12], eq64, atol=1e-12)
    assert np.allclose(q_ad[12:], 0.0)


def test_two_gauss_points_leave_a_zero_energy_axial_mode():
    """Why the structural element needs 3 points: with 2 and the clamp's axial stretch free,
    the tangent of the straight chain is singular (the axial strain u' ~ (x - g1)(x - g2)
    vanishes at both points of every element); with 3 it is not. The model refuses 2."""
    import dataclasses
    from ancf_opt.element.elastic import StructuralModel
    from ancf_opt.scene import build_model, parse_scene
    from conftest import scene_dict
    model = build_model(parse_scene(scene_dict(mesh={"elements": 4})))
    smallest = {}
    for points in (2, 3):
        elastic = object.__new__(StructuralModel)          # past the check, on purpose
        object.__setattr__(elastic, "axial_points", points)
        object.__setattr__(elastic, "penalty_factor", 1e3)
        chain = dataclasses.replace(model, elastic=elastic)
        e = chain.reference_coordinates
        _, band = chain.residual_and_tangent(chain.free_coordinates(e),
                                             np.zeros(chain.n_load_parameters), chain.stresses(e))
        dense = dense_tangent(band, chain.half_bandwidth)
        singular = np.linalg.svd(dense, compute_uv=False)
        smallest[points] = singular[-1] / singular[0]
    assert smallest[2] < 1e-12 < smallest[3]
    with pytest.raises(ValueError, match="axial_points: must be >= 3"):
        StructuralModel(axial_points=2)
