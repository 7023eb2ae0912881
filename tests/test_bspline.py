"""B-splines (Eqs. 46-51) against scipy.interpolate.BSpline, and bad knot vectors."""
import numpy as np
import pytest
from scipy.interpolate import BSpline

from ancf_opt.targets.bspline import BSplineBasis, BSplineCurve, BSplineSurface, KnotVectorError

KNOT_VECTORS = [
    ((0, 0, 0, 0, 1, 1, 1, 1), 3),                        # the paper's U
    ((0, 0, 0.5, 1, 1), 1),                               # the paper's V
    ((0, 0, 0, 0.2, 0.5, 0.5, 0.9, 1, 1, 1), 2),          # a double interior knot
    ((-1, -0.5, 0, 0.3, 1.2, 2, 2.5, 3), 3),              # unclamped, non-uniform
    ((0, 0, 0, 0, 0.4, 0.4, 0.4, 0.4, 1, 1, 1, 1), 3),     # full multiplicity inside
]


def scipy_basis(knots, degree, u):
    t = np.asarray(knots, float)
    n = len(t) - degree - 1
    return np.array([BSpline(t, np.eye(n)[i], degree)(u) for i in range(n)])


@pytest.mark.parametrize("knots, degree", KNOT_VECTORS)
def test_basis_is_a_partition_of_unity_and_matches_scipy(knots, degree):
    basis = BSplineBasis(tuple(map(float, knots)), degree, len(knots) - degree - 1)
    low, high = basis.domain
    for u in np.linspace(low, high, 37):
        values = basis(u)
        assert values.sum() == pytest.approx(1.0, abs=1e-14)
        assert np.all(values >= -1e-15)
        assert np.allclose(values, scipy_basis(knots, degree, u), atol=1e-13)


@pytest.mark.parametrize("knots, degree", KNOT_VECTORS[:4])
def test_curve_derivative_by_control_point_differences_matches_scipy(knots, degree):
    rng = np.random.default_rng(degree)
    points = rng.normal(size=(len(knots) - degree - 1, 3))
    curve = BSplineCurve.from_knots(points, knots, degree)
    reference = BSpline(np.asarray(knots, float), points, degree)
    low, high = curve.basis.domain
    for u in np.linspace(low, high, 23)[1:-1]:
        assert np.allclose(curve(u), reference(u), atol=1e-13)
        assert np.allclose(curve.derivative()(u), reference.derivative()(u), atol=1e-11)


def test_surface_is_the_matrix_form_of_eq_49_and_its_derivatives_match_scipy():
    rng = np.random.default_rng(7)
    knots_u, knots_v = (0, 0, 0, 0, 0.5, 1, 1, 1, 1), (0, 0, 0.5, 1, 1)
    net = rng.normal(size=(5, 3, 3))
    surface = BSplineSurface.from_knots(net, knots_u, 3, knots_v, 1)
    for u, v in [(0.0, 0.0), (0.3, 0.7), (0.77, 0.25), (1.0, 1.0)]:
        nu, nv = scipy_basis(knots_u, 3, u), scipy_basis(knots_v, 1, v)
        assert np.allclose(surface(u, v), np.einsum("i,ijk,j->k", nu, net, nv), atol=1e-13)
    # Omega_u, Omega_v (Eqs. 50, 51) against central differences of Omega
    h = 1e-6
    for u, v in [(0.3, 0.2), (0.61, 0.8)]:
        du = (surface(u + h, v) - surface(u - h, v)) / (2 * h)
        dv = (surface(u, v + h) - surface(u, v - h)) / (2 * h)
        assert np.allclose(surface.derivative_u()(u, v), du, atol=1e-7)
        assert np.allclose(surface.derivative_v()(u, v), dv, atol=1e-7)


@pytest.mark.parametrize("knots, degree, count, message", [
    ((0, 0, 0, 1, 1, 1), 3, 4, "knot vector has 6 knots, but 4 control points of degree 3 "
                                "need 8"),
    ((0, 0, 0, 0, 1, 0.5, 1, 1, 1), 3, 5, "non-decreasing"),
    ((0, 0, 0, 0, 0, 1, 1, 1, 1), 3, 5, "repeats 5 times"),
    ((0, 0, 1, 1), 3, 0, "at least 4 control points"),
    ((0, 0, 0, 0, 1, 1, 1, 1), -1, 9, "degree must be an integer >= 0"),
    ((0, 0, 0, 0, float("nan"), 1, 1, 1, 1), 3, 5, "finite"),
])
def test_a_knot_vector_that_does_not_fit_is_rejected(knots, degree, count, message):
    with pytest.raises(KnotVectorError, match=message):
        BSplineBasis(tuple(map(float, knots)), degree, count)


def test_a_discontinuous_curve_has_no_derivative():
    knots, degree = KNOT_VECTORS[4]
    curve = BSplineCurve.from_knots(np.zeros((8, 3)), knots, degree)
    with pytest.raises(ValueError, match="discontinuous"):
        curve.derivative()


def test_evaluation_outside_the_domain_is_an_error():
    basis = BSplineBasis((0.0, 0.0, 1.0, 1.0), 1, 2)
    with pytest.raises(ValueError, match="outside the B-spline domain"):
        basis(1.5)
