"""Self-checks of the point-contact references (knife edge, lift-off from a plane):
small-load limits against linear beam theory, equilibrium of the whole rod, closed-form
first integrals, and insensitivity to the collocation mesh."""
import numpy as np
import pytest

from ancf_opt.validation.contact_cases import (_knife_edge, _plane_lift_off, knife_edge,
                                               lift_off_fold, lift_off_tip_angle,
                                               plane_lift_off)

LENGTH = 0.4
RADIUS = 1e-3
YOUNG = 100e9
EI = YOUNG * np.pi * RADIUS**4 / 4
EA = YOUNG * np.pi * RADIUS**2
EDGE_RADIUS = 3e-3            # a capsule of radius 2 mm plus the rod's 1 mm
CENTRE = (0.2, -0.004)        # its surface 1 mm below the rod's at x = 0.2 m


def cross_y(r, f):
    """The y component of r x f for r, f in the x-z plane."""
    return r[2] * f[0] - r[0] * f[2]


def linear_propped(force, support, gap):
    """A cantilever of length L clamped at 0, propped at x = b (settled by ``gap``) and
    loaded by a tip force F: the support force R = 3 EI (w_F(b) - gap) / b^3 with the
    free cantilever's w_F(b) = F b^2 (3 L - b) / (6 EI) (so R = F (3 L - b) / (2 b)
    without gap), and the tip's deflection F L^3 / (3 EI) - R (b^3 / (3 EI) + b^2 (L - b)
    / (2 EI)), downward."""
    b, ln = support, LENGTH
    r = 3 * EI / b**3 * (force * b**2 * (3 * ln - b) / (6 * EI) - gap)
    return r, force * ln**3 / (3 * EI) - r * (b**3 / (3 * EI) + b**2 * (ln - b) / (2 * EI))


@pytest.mark.parametrize("radius, force, rel", [(1e-4, 1e-3, 1e-6), (1e-6, 1e-4, 1e-8)])
def test_knife_edge_small_load_is_the_propped_cantilever(radius, force, rel):
    b = 0.2
    record = knife_edge(force, LENGTH, EI, EA, radius, (b, -radius))   # touching, no gap
    support, deflection = linear_propped(force, b, 0.0)
    assert support == pytest.approx(force * (3 * LENGTH - b) / (2 * b), rel=1e-14)
    assert np.linalg.norm(record.contact_force) == pytest.approx(support, rel=rel)
    assert record.tip[2] == pytest.approx(-deflection, rel=rel)
    assert record.contact_arc == pytest.approx(b, rel=rel)


def test_knife_edge_small_load_with_the_gap():
    force = 0.02    # about twice the linear threshold 6 EI gap / (b^2 (3 L - b))
    record = knife_edge(force, LENGTH, EI, EA, EDGE_RADIUS, CENTRE)
    support, deflection = linear_propped(force, CENTRE[0], -(CENTRE[1] + EDGE_RADIUS))
    assert np.linalg.norm(record.contact_force) == pytest.approx(support, rel=5e-4)
    assert record.tip[2] == pytest.approx(-deflection, rel=5e-4)


@pytest.mark.parametrize("force", [0.5, 1.6, 4.0, 8.0])
def test_knife_edge_equilibrium_and_admissibility(force):
    record, solution = _knife_edge(force, LENGTH, EI, EA, EDGE_RADIUS, CENTRE)
    applied = np.array([0.0, 0.0, -force])
    sc, pressure, theta_c = solution.p
    assert pressure >= 0.0
    normal = np.array([np.sin(theta_c), 0.0, np.cos(theta_c)])
    np.testing.assert_allclose(record.contact_force, pressure * normal, rtol=1e-15)
    # the clamp's reaction: force -n(0) = -(applied + contact), couple -m(0) e_y
    clamp_force = -(applied + record.contact_force)
    clamp_couple = -solution.sol(0.0)[3]
    assert np.allclose(clamp_force + record.contact_force + applied, 0.0, atol=0.0)
    moments = (clamp_couple + cross_y(record.contact_point, record.contact_force)
               + cross_y(record.tip, applied))
    assert abs(moments) <= 1e-9 * abs(clamp_couple)
    # the part beyond the edge: m(s_c) = F (x_L - x_c)
    m_c = solution.sol(1.0)[3]
    assert m_c == pytest.approx(force * (record.tip[0] - record.contact_point[0]), rel=1e-9)
    # touching and tangent; the curvature far below 1 / a; outside the circle elsewhere
    np.testing.assert_allclose(solution.sol(1.0)[[0, 1]],
                               record.contact_point[[0, 2]], rtol=1e-12)
    assert abs(m_c / EI) * EDGE_RADIUS < 0.1
    shape = solution.sol(np.linspace(0.0, 1.0, 2001))
    centre = np.array(CENTRE)
    for part in (shape[0:2], shape[4:6]):
        distance = np.hypot(part[0] - centre[0], part[1] - centre[1])
        assert distance.min() >= EDGE_RADIUS * (1 - 1e-9)
    assert record.tip[1] == 0.0 and record.contact_point[1] == 0.0


def test_knife_edge_is_mesh_converged():
    coarse, _ = _knife_edge(4.0, LENGTH, EI, EA, EDGE_RADIUS, CENTRE)
    fine, _ = _knife_edge(4.0, LENGTH, EI, EA, EDGE_RADIUS, CENTRE, tol=1e-11, nodes=1601)
    np.testing.assert_allclose(coarse.tip, fine.tip, rtol=1e-9, atol=1e-9 * LENGTH)
    np.testing.assert_allclose(coarse.contact_force, fine.contact_force, rtol=1e-9)
    np.testing.assert_allclose(coarse.contact_point, fine.contact_point, rtol=1e-9)
    assert coarse.contact_arc == pytest.approx(fine.contact_arc, rel=1e-9)


def test_knife_edge_rejects_what_does_not_touch():
    with pytest.raises(ValueError):
        knife_edge(0.005, LENGTH, EI, EA, EDGE_RADIUS, CENTRE)     # below the threshold
    with pytest.raises(ValueError):
        knife_edge(1.0, LENGTH, EI, EA, EDGE_RADIUS, (0.2, -0.002))   # cuts the rod


def test_lift_off_small_moment_is_the_linear_free_part():
    force, moment = 4.0, 0.01
    record = plane_lift_off(force, moment, LENGTH, EI, EA)
    free = moment / force
    assert LENGTH - record.lift_off_arc == pytest.approx(free, rel=1e-6)
    # z = F (s - s_0)^3 / (6 EI), theta = -F (s - s_0)^2 / (2 EI) on the free part
    assert record.tip[2] == pytest.approx(force * free**3 / (6 * EI), rel=1e-6)
    assert record.tip_angle == pytest.approx(-force * free**2 / (2 * EI), rel=1e-6)
    _, solution = _plane_lift_off(force, moment, LENGTH, EI, EA)
    u = np.linspace(0.0, 1.0, 11)
    shape = solution.sol(u)
    arc = u * (LENGTH - record.lift_off_arc)
    np.testing.assert_allclose(shape[1], force * arc**3 / (6 * EI), rtol=1e-6, atol=1e-18)


@pytest.mark.parametrize("moment", [0.3, 0.65, 0.79])
def test_lift_off_equilibrium_and_first_integral(moment):
    force = 4.0
    record, solution = _plane_lift_off(force, moment, LENGTH, EI, EA)
    s0 = record.lift_off_arc
    np.testing.assert_array_equal(record.contact_force, [0.0, 0.0, force])
    # the flat part carries n = (0, 0, -F) + P e_z = 0 and m = 0: no clamp reaction, so
    # contact + applied force vanish and the moments about the origin balance the couple
    applied = np.array([0.0, 0.0, -force])
    assert np.all(record.contact_force + applied == 0.0)
    lift_off_point = np.array([s0, 0.0, 0.0])
    moments = (cross_y(lift_off_point, record.contact_force) + cross_y(record.tip, applied)
               - moment)
    assert abs(moments) <= 1e-10 * moment
    assert record.tip_angle == pytest.approx(lift_off_tip_angle(force, moment, EI, EA),
                                             rel=1e-9)
    start = solution.sol(0.0)
    np.testing.assert_allclose(start, [s0, 0.0, 0.0, 0.0], atol=1e-14)
    assert solution.sol(1.0)[3] == pytest.approx(-moment, rel=1e-12)
    assert solution.sol(np.linspace(0.0, 1.0, 2001))[1].min() >= -1e-15


def test_lift_off_is_mesh_converged():
    coarse = plane_lift_off(4.0, 0.65, LENGTH, EI, EA)
    fine, _ = _plane_lift_off(4.0, 0.65, LENGTH, EI, EA, tol=1e-11, nodes=1601)
    np.testing.assert_allclose(coarse.tip, fine.tip, rtol=1e-9)
    assert coarse.lift_off_arc == pytest.approx(fine.lift_off_arc, rel=1e-9)
    assert coarse.tip_angle == pytest.approx(fine.tip_angle, rel=1e-9)


def test_lift_off_beyond_the_fold_has_no_equilibrium():
    assert lift_off_fold(4.0, EI, EA) == pytest.approx(np.sqrt(2 * EI * 4.0), rel=1e-5)
    with pytest.raises(ValueError, match="fold"):
        plane_lift_off(4.0, 0.8, LENGTH, EI, EA)
    with pytest.raises(ValueError):
        plane_lift_off(0.5, 0.3, LENGTH, EI, EA)    # M / F > L
