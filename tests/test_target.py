"""B-spline surface -> ANCF coordinates (Eqs. 52-54) and the tip-target rule."""
import numpy as np
import pytest
from scipy.interpolate import make_interp_spline

from ancf_opt.targets.bspline import BSplineSurface
from ancf_opt.element.kinematics import (centre_line, centre_line_gradient,
                                         straight_nodal_coordinates)
from ancf_opt.output.plots import centre_line_points
from ancf_opt.scene import SceneError, parse_scene, target_shapes
from ancf_opt.targets.shape import (PAPER_KNOTS_V, TargetError, TipTarget, control_points,
                                    curve_length, surface_nodal_coordinates, target_shape)
from ancf_opt.targets.bspline import BSplineCurve

from conftest import LENGTH, scene_dict

HANGING = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # body x = +Z


def nodes(n):
    return np.linspace(0.0, LENGTH, n + 1)


def half_circle_surface():
    """A half circle of length L (radius L/pi) bending to -z, as an interpolating
    cubic B-spline with 401 points (deviation from the circle < 1e-12 L)."""
    radius = LENGTH / np.pi
    s = np.linspace(0.0, LENGTH, 401)
    points = np.c_[radius * np.sin(s / radius), 0 * s, radius * np.cos(s / radius) - radius]
    spline = make_interp_spline(s / LENGTH, points, k=3)
    net = np.stack([spline.c, spline.c + [0, 0.5, 0], spline.c + [0, 1.0, 0]], axis=1)
    return BSplineSurface.from_knots(net, spline.t, 3, PAPER_KNOTS_V, 1), radius


@pytest.mark.parametrize("rotation", [np.eye(3), HANGING])
def test_a_straight_target_maps_to_the_straight_robot_exactly(rotation):
    base = np.array([0.1, -0.2, 0.3])
    tip = base + LENGTH * rotation[:, 0]
    for n in (1, 5, 16):
        shape = target_shape(TipTarget(tuple(tip)), base, rotation, LENGTH, nodes(n))
        assert np.allclose(shape.nodal_coordinates,
                           straight_nodal_coordinates(base, rotation, nodes(n)), atol=1e-15)


def test_a_circular_arc_is_reproduced_with_an_error_that_falls_at_fourth_order():
    surface, radius = half_circle_surface()
    errors = []
    for n in (4, 8, 16, 32):
        e, arc_length = surface_nodal_coordinates(surface, nodes(n), 1.0)
        assert arc_length == pytest.approx(LENGTH, rel=1e-10)
        curve = centre_line_points(e, np.full(n, LENGTH / n), per_element=20)
        errors.append(np.abs(np.hypot(curve[:, 0], curve[:, 2] + radius) - radius).max()
                      / LENGTH)
    # stated tolerance: 2e-5 L at 8 elements, 16x smaller per halving of h
    assert errors[1] < 2e-5
    assert np.all(np.log2(np.array(errors[:-1]) / errors[1:]) > 3.5), errors


def test_arc_length_nodes_have_unit_gradients_and_joints_are_continuous():
    shape = target_shape(TipTarget((0.25, 0.0, -0.22)), np.zeros(3), np.eye(3), LENGTH,
                         nodes(12))
    e = shape.nodal_coordinates
    per_node = e.reshape(-1, 12)
    assert np.allclose(np.linalg.norm(per_node[:, 3:6], axis=1), 1.0, atol=1e-12)
    assert np.allclose(np.einsum("ij,ij->i", per_node[:, 3:6], per_node[:, 6:9]), 0, atol=1e-12)
    assert np.allclose(np.linalg.norm(per_node[:, 9:12], axis=1), 1.0, atol=1e-12)
    l = LENGTH / 12
    for j in range(11):
        left, right = e[12 * j:12 * j + 24], e[12 * (j + 1):12 * (j + 1) + 24]
        assert np.allclose(centre_line(left, 1.0, l), centre_line(right, 0.0, l), atol=1e-15)
        assert np.allclose(centre_line_gradient(left, 1.0, l),
                           centre_line_gradient(right, 0.0, l), atol=1e-13)
    # equal arc-length steps between nodes: chord of each step ~ L/12 (slightly less)
    steps = np.linalg.norm(np.diff(per_node[:, :3], axis=0), axis=1)
    assert np.all(steps <= l) and np.all(steps > 0.99 * l)


def test_uniform_parameter_nodes_are_not_equally_spaced_in_arc_length():
    target = TipTarget((0.25, 0.0, -0.22), parameterization="uniform")
    e = target_shape(target, np.zeros(3), np.eye(3), LENGTH, nodes(12)).nodal_coordinates
    stretch = np.linalg.norm(e.reshape(-1, 12)[:, 3:6], axis=1)
    assert np.ptp(stretch) > 0.05   # a shape an inextensible robot cannot take


def test_the_tip_target_rule_leaves_the_clamp_along_the_axis_with_arc_length_L():
    base = np.array([0.0, 0.0, 0.0])
    for tip in [(0.0303, 0.0, 0.3986), (0.2582, 0.0, 0.2753), (-0.1, 0.0, 0.15)]:
        points = control_points(TipTarget(tip), base, HANGING, LENGTH)
        assert np.allclose(np.cross(points[1] - points[0], HANGING[:, 0]), 0, atol=1e-15)
        assert np.dot(points[1] - points[0], HANGING[:, 0]) > 0
        assert np.allclose(points[-1], tip)
        curve = BSplineCurve.from_knots(points, (0, 0, 0, 0, 1, 1, 1, 1), 3)
        assert curve_length(curve) == pytest.approx(LENGTH, rel=1e-9)
        shape = target_shape(TipTarget(tip), base, HANGING, LENGTH, nodes(16))
        assert np.allclose(shape.nodal_coordinates[:12],
                           straight_nodal_coordinates(base, HANGING, [0.0]), atol=1e-12)


def test_a_tip_direction_and_intermediate_points_are_honoured():
    target = TipTarget((0.2, 0.0, -0.25), tip_direction=(0.0, 0.0, -1.0),
                       intermediate_points=((0.2, 0.0, -0.05),))
    shape = target_shape(target, np.zeros(3), np.eye(3), LENGTH, nodes(16))
    assert shape.control_points.shape == (5, 3)
    assert shape.arc_length == pytest.approx(LENGTH, rel=1e-9)
    r_x_tip = shape.nodal_coordinates[-9:-6]
    assert np.allclose(r_x_tip, [0, 0, -1], atol=1e-9)


@pytest.mark.parametrize("target, message", [
    (TipTarget((0.5, 0.0, 0.0)), "farther than the robot length"),
    (TipTarget((0.3, 0.0, -0.3)), "farther than the robot length"),
    (TipTarget((0.2, 0.0, 0.0)), "lies on the robot's axis"),
])
def test_an_unreachable_target_is_rejected(target, message):
    with pytest.raises(TargetError, match=message):
        control_points(target, np.zeros(3), np.eye(3), LENGTH)


@pytest.mark.parametrize("tip, reason", [
    ((0.5, 0.0, 0.0), "farther than the robot length"),
    ((0.2, 0.0, 0.0), "lies on the robot's axis"),
    ((0.0, 0.0, 0.0), "coincides with the base"),
])
def test_a_bare_tip_without_a_curve_is_its_tip_alone(tip, reason):
    """The rule has no curve for these bare tips (issue 34): target_shape gives the tip
    alone, whose tip node is the target, and says why."""
    shape = target_shape(TipTarget(tip), np.zeros(3), np.eye(3), LENGTH, nodes(8))
    assert not shape.shaped and reason in shape.no_shape and shape.surface is None
    e = shape.nodal_coordinates.reshape(-1, 12)
    assert np.array_equal(e[-1, :3], tip) and np.array_equal(e[0, :3], np.zeros(3))
    assert np.array_equal(shape.control_points, [np.zeros(3), tip])
    assert target_shape(TipTarget((0.3, 0.0, -0.2)), np.zeros(3), np.eye(3), LENGTH,
                        nodes(8)).shaped


def test_a_tip_given_with_a_direction_the_rule_cannot_honour_is_an_error():
    with pytest.raises(TargetError, match="farther than the robot length"):
        target_shape(TipTarget((0.5, 0.0, 0.0), tip_direction=(1.0, 0.0, 0.0)), np.zeros(3),
                     np.eye(3), LENGTH, nodes(8))


def test_paper_targets_keep_the_body_y_section_direction_exactly():
    """Planar targets come out as before the 3D mapping: r_y is body y at every node."""
    for tip in ((0.0303, 0.0, 0.3986), (0.0599, 0.0, 0.3945), (0.2582, 0.0, 0.2753)):
        shape = target_shape(TipTarget(tip), np.zeros(3), HANGING, LENGTH, nodes(16))
        e = shape.nodal_coordinates.reshape(-1, 12)
        assert np.allclose(e[:, 6:9], HANGING[:, 1], atol=1e-14)
        assert np.allclose(e[:, 9:12], np.cross(e[:, 3:6], e[:, 6:9]), atol=1e-15)


def test_a_3d_target_gets_a_rotation_minimizing_section_frame():
    """A tip out of the base's x-z plane: the curve reaches it with arc length L, and r_y
    follows the rotation-minimizing (Bishop) frame, checked against its transport
    equation dr/ds = -(r . dt/ds) t integrated independently by scipy."""
    from scipy.integrate import solve_ivp
    from ancf_opt.targets.bspline import BSplineCurve
    target = TipTarget((0.15, 0.12, -0.28))
    shape = target_shape(target, np.zeros(3), np.eye(3), LENGTH, nodes(16))
    assert shape.arc_length == pytest.approx(LENGTH, rel=1e-9)
    e = shape.nodal_coordinates.reshape(-1, 12)
    assert np.allclose(e[-1, :3], target.tip, atol=1e-12)
    r_x, r_y = e[:, 3:6], e[:, 6:9]
    assert np.allclose(np.linalg.norm(r_y, axis=1), 1.0, atol=1e-6)
    assert np.allclose(np.sum(r_x * r_y, axis=1), 0.0, atol=1e-6)
    assert np.max(np.abs(r_y[-1] - [0.0, 1.0, 0.0])) > 1e-2     # it did turn
    curve = BSplineCurve.from_knots(shape.control_points, (0, 0, 0, 0, 1, 1, 1, 1), 3)
    d1, d2 = curve.derivative(), curve.derivative().derivative()

    def transport(u, r):
        v, a = d1(u), d2(u)
        t = v / np.linalg.norm(v)
        dt_du = (a - np.dot(a, t) * t) / np.linalg.norm(v)
        return -np.dot(r, dt_du) * t

    reference = solve_ivp(transport, (0.0, 1.0), [0.0, 1.0, 0.0], rtol=1e-11, atol=1e-12)
    assert np.allclose(r_y[-1], reference.y[:, -1], atol=1e-6)


def test_scene_targets_are_checked_once_and_mapped_on_the_scene_mesh():
    data = scene_dict(targets=[{"name": "a", "tip": [0.3, 0.0, -0.2]}], mesh={"elements": 8})
    shapes = target_shapes(parse_scene(data))
    assert shapes[0].nodal_coordinates.shape == (12 * 9,)
    beyond = parse_scene(scene_dict(targets=[{"tip": [0.3, 0.0, -0.4]}]))
    assert not target_shapes(beyond)[0].shaped   # the tip alone: the inverse decides it
    bad = scene_dict(targets=[{"tip": [0.3, 0.0, -0.4], "tip_direction": [1.0, 0.0, 0.0]}])
    with pytest.raises(SceneError, match=r"targets\[0\]: .*farther than the robot length"):
        parse_scene(bad)
    with pytest.raises(SceneError, match=r"targets\[0\]\.tip: expected three finite numbers"):
        parse_scene(scene_dict(targets=[{"tip": [0.3, float("nan"), -0.1]}]))
    with pytest.raises(SceneError, match=r"targets\[0\]\.colour: unknown key"):
        parse_scene(scene_dict(targets=[{"tip": [0.3, 0.0, -0.1], "colour": "red"}]))
    with pytest.raises(SceneError, match=r"targets\[0\]\.parameterization: unknown"):
        parse_scene(scene_dict(targets=[{"tip": [0.3, 0.0, -0.1], "parameterization": "x"}]))
