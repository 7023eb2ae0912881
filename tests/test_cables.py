"""Cables as loads (issue 12): exact and independent references, exact derivatives, the
inverse with pull-only tensions, and bad cable input."""
import copy
import math

import numpy as np
import pytest

from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.statics.banded import dense_tangent
from ancf_opt.inverse import ActuatorBounds, InverseSolver
from ancf_opt.scene import SceneError, build_model, inverse_problem, load_cases, parse_scene
from ancf_opt.targets.shape import TipTarget, target_shape
from ancf_opt.validation.references import chain_of_arcs_tip, cosserat_tendon_tip
from conftest import solve_tip

L, D, E, NU = 0.4, 0.02, 40.0e6, 0.4
R = D / 2
EI = E * math.pi * R**4 / 4
EA = E * math.pi * R**2
GJ = E / (2 * (1 + NU)) * math.pi * R**4 / 2
OFFSET = 0.007
QUARTER_CIRCLE = math.pi / 2 * EI / (L * OFFSET)   # T [N] with T d / EI = pi / (2 L)
TIGHT = {"residual_tolerance": 1e-10, "step_tolerance": 1e-10}


def cable_scene(cables, elements=16, **changes) -> dict:
    data = {"material": {"youngs_modulus": E, "poissons_ratio": NU},
            "geometry": {"length": L, "outer_diameter": D}, "mesh": {"elements": elements},
            "solver": dict(TIGHT), "cables": cables}
    data.update(changes)
    return data


def exact_arc_tip(tension: float, bend_axis: int) -> np.ndarray:
    """The rod's exact answer for a straight cable terminated at the tip: every section
    carries the moment T d and the compression T, so the curvature per reference length
    is T d / EI and the stretch 1 - T / EA; the tip bends towards the cable's side
    (``bend_axis`` 1: body y, 2: body z)."""
    planar = chain_of_arcs_tip(np.array([tension * OFFSET / EI]), np.array([L]))
    tip = np.array([planar[0], 0.0, 0.0])
    tip[bend_axis] = -planar[2]
    return (1 - tension / EA) * tip


@pytest.mark.parametrize("angle, bend_axis", [(90.0, 2), (0.0, 1)], ids=["planar", "3d"])
def test_a_straight_channel_cable_bends_the_robot_into_the_exact_arc(angle, bend_axis):
    """A quarter circle (T d / EI = pi / 2L, 1.4 % compression): the exact rod answer,
    converging at fourth order (measured 5.2e-6 L at 8 elements, 3.3e-7 L at 16)."""
    cable = {"offset": OFFSET, "angle": angle, "guides": "channel", "tension": QUARTER_CIRCLE}
    exact = exact_arc_tip(QUARTER_CIRCLE, bend_axis)
    errors = [np.linalg.norm(solve_tip(cable_scene([cable], n)) - exact) / L for n in (8, 16)]
    assert errors[1] < 1e-6
    assert errors[0] / errors[1] > 8          # observed order >= 3


def test_the_cable_shortens_by_the_arc_and_the_compression():
    """Delta l = -(T/EA) L - d kappa L for the channel cable of the exact arc."""
    cable = {"offset": OFFSET, "angle": 90.0, "guides": "channel", "tension": QUARTER_CIRCLE}
    scene = parse_scene(cable_scene([cable]))
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    change = model.cable_lengths(result.nodal_coordinates) - model.cable_lengths(
        model.reference_coordinates)
    exact = -QUARTER_CIRCLE / EA * L - OFFSET * (QUARTER_CIRCLE * OFFSET / EI) * L
    assert change[0] == pytest.approx(exact, rel=1e-5)


def test_discrete_guides_converge_to_the_channel():
    """Spacer discs at 8, 16, 32, 64 equally spaced positions on 16 elements: the tip
    approaches the channel's at second order, the polygon's chord error (measured 2.3e-2,
    5.5e-3, 1.4e-3, 3.4e-4 L)."""
    channel = solve_tip(cable_scene([{"offset": OFFSET, "angle": 0.0, "guides": "channel",
                                      "tension": QUARTER_CIRCLE / 2}]))
    gaps = []
    for count in (8, 16, 32, 64):
        guides = (L * np.arange(1, count + 1) / count).tolist()
        tip = solve_tip(cable_scene([{"offset": OFFSET, "angle": 0.0, "guides": guides,
                                      "tension": QUARTER_CIRCLE / 2}]))
        gaps.append(np.linalg.norm(tip - channel) / L)
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (gaps, ratios)


def test_a_helical_cable_matches_the_cosserat_tendon_model():
    """Half a turn of helix (twist pi / L) at half the quarter-circle tension: the ANCF tip
    against Rucker and Webster's Cosserat tendon model, within 1e-6 L at 16 elements and
    converging at third order or more (measured: 1.8e-7 L at 16, 1.1e-8 L at 32; with the
    section frame from r_y alone, before issue 20: 2.8e-5 and 7.1e-6 L)."""
    twist = math.pi / L
    tension = QUARTER_CIRCLE / 2

    def routing(s):
        theta = twist * s
        return (OFFSET * math.cos(theta), OFFSET * math.sin(theta),
                -OFFSET * twist * math.sin(theta), OFFSET * twist * math.cos(theta))

    reference = cosserat_tendon_tip([(tension, L, routing)], L, EA, EI, GJ)
    cable = {"offset": OFFSET, "angle": 0.0, "twist": math.degrees(twist), "guides": "channel",
             "tension": tension}
    errors = [np.linalg.norm(solve_tip(cable_scene([cable], n)) - reference) / L
              for n in (16, 32)]
    assert errors[0] < 1e-6
    assert errors[1] < errors[0] / 8
    assert abs(reference[1]) > 0.05 * L and abs(reference[2]) > 0.05 * L   # truly 3D


def test_the_cosserat_reference_gives_the_exact_arc():
    """The reference itself, on the straight cable: the exact arc to integration accuracy."""
    tip = cosserat_tendon_tip([(QUARTER_CIRCLE, L, lambda s: (0.0, OFFSET, 0.0, 0.0))], L, EA,
                              EI, GJ)
    assert np.linalg.norm(tip - exact_arc_tip(QUARTER_CIRCLE, 2)) < 1e-10 * L


CABLE_KINDS = [
    {"offset": OFFSET, "angle": 30.0, "twist": 200.0, "guides": "channel"},
    {"offset": OFFSET, "offset_end": 0.004, "angle": 100.0, "guides": "nodes",
     "termination": 3},
    {"offset": 0.006, "angle": -45.0, "twist": -90.0, "guides": [0.05, 0.13, 0.3]},
]


def _perturbed(model, rng, size=0.05):
    p = model.free_coordinates(model.reference_coordinates)
    return model.nodal_coordinates(p + size * rng.standard_normal(model.n_free))


def test_cable_forces_and_their_jacobian_are_exact_derivatives_of_T_l():
    """Q_ext = -T dl/dq against central differences of l(q), and the tangent (elastic plus
    cable) against differences of the residual, at a random deformed configuration."""
    cables = [dict(c, tension=1.0 + k) for k, c in enumerate(CABLE_KINDS)]
    scene = parse_scene(cable_scene(cables, elements=4))
    model = build_model(scene)
    rng = np.random.default_rng(3)
    e = _perturbed(model, rng)
    p = model.free_coordinates(e)
    h = 1e-6
    jac = model.load_matrix(e)
    for k in range(len(cables)):
        fd = np.empty(p.size)
        for i in range(p.size):
            step = np.zeros(p.size)
            step[i] = h
            fd[i] = (model.cable_lengths(model.nodal_coordinates(p + step))[k]
                     - model.cable_lengths(model.nodal_coordinates(p - step))[k]) / (2 * h)
        assert np.allclose(jac[:, k], -fd, atol=1e-8)
    u = load_cases(scene)[0].loads
    _, band = model.residual_and_tangent(p, u, model.stresses(e))
    dense = dense_tangent(band, model.half_bandwidth)
    fd = np.empty_like(dense)
    for col in range(p.size):
        step = np.zeros(p.size)
        step[col] = h
        fd[:, col] = (model.residual(p + step, u) - model.residual(p - step, u)) / (2 * h)
    assert np.allclose(dense, fd, atol=1e-6 * np.abs(fd).max())
    # The symbolic residual (NLP, rootfinder) is the same function.
    assert np.allclose(np.array(model.residual_function(p, u)).ravel(), model.residual(p, u),
                       atol=1e-10)


def test_guides_far_apart_widen_the_band_only_as_needed():
    scene = parse_scene(cable_scene([dict(CABLE_KINDS[2], tension=1.0)], elements=8))
    assert build_model(scene).half_bandwidth == 23 + 12 * 3   # a span over elements 3..6
    scene = parse_scene(cable_scene([dict(CABLE_KINDS[1], tension=1.0)], elements=8))
    assert build_model(scene).half_bandwidth == 23


TENDON = cable_scene(
    [{"name": name, "offset": OFFSET, "angle": angle, "max_tension": limit,
      **({"termination": 9} if segment == 1 else {})}
     for segment, limit, angles in ((1, 80.0, (0, 120, 240)), (2, 40.0, (60, 180, 300)))
     for name, angle in zip((f"A{segment}", f"B{segment}", f"C{segment}"), angles)],
    inverse={"actuation": "cables", "tip_tolerance": 1e-6}, solver={"compile": True},
    targets=[{"tip": [0.35, 0.1, 0.1]}])


def test_the_inverse_reaches_random_reachable_3d_targets_with_pull_only_tensions():
    """Targets made by forward solves of random tensions inside the bounds (each cable
    slack with probability 0.4): reached cold and warm to <= 1e-5 L, never a negative
    tension or one above its limit; the slack cables are reported."""
    problem = inverse_problem(parse_scene(TENDON))
    forward = ForwardSolver(problem.model, problem.forward)
    solver = InverseSolver(problem)
    upper = np.array(problem.actuation.upper)
    rng = np.random.default_rng(12)
    arc = np.linspace(0.0, L, 17)
    previous = None
    for k in range(5):
        tensions = rng.uniform(0, 1, 6) * upper * (rng.uniform(size=6) > 0.4)
        made = forward.solve(problem.loads(tensions))
        assert made.converged
        tip = problem.tip(made.nodal_coordinates)
        shape = target_shape(TipTarget(tuple(tip)), np.zeros(3), np.eye(3), L, arc)
        for start in (None, previous):
            result = solver.solve(shape, start)
            assert result.reached and result.tip_error_L <= 1e-5, (k, result.status)
            assert np.all(result.actuation >= 0) and np.all(result.actuation <= upper)
            assert result.bounds_respected
        assert abs(tip[1]) + abs(tip[2]) > 0.01       # off the axis, in 3D
        previous = result


def test_cables_can_only_pull_at_solve_time_too():
    solver = InverseSolver(inverse_problem(parse_scene(TENDON)))
    shape = target_shape(TipTarget((0.39, 0.02, 0.0)), np.zeros(3), np.eye(3), L,
                         np.linspace(0.0, L, 17))
    with pytest.raises(ValueError, match="a cable can only pull"):
        solver.solve(shape, bounds=ActuatorBounds((-1.0,) + (0.0,) * 5, (10.0,) * 6))


def test_an_unreachable_3d_target_is_reported_with_active_tension_limits():
    """Tension limits of 2 N cannot bend the robot to a tip 0.1 L off the axis: decided
    unreachable with cables at their limit."""
    solver = InverseSolver(inverse_problem(parse_scene(TENDON)))
    shape = target_shape(TipTarget((0.38, 0.04, 0.0)), np.zeros(3), np.eye(3), L,
                         np.linspace(0.0, L, 17))
    result = solver.solve(shape, bounds=ActuatorBounds((0.0,) * 6, (2.0,) * 6))
    assert result.outcome == "unreachable", result.status
    assert result.active_bounds and np.all(result.actuation >= 0)


def bad(change_cable=None, **changes):
    data = copy.deepcopy(cable_scene([{"offset": OFFSET, "tension": 1.0}], elements=4))
    if change_cable:
        data["cables"][0].update(change_cable)
    data.update(changes)
    return data


@pytest.mark.parametrize("data, message", [
    (bad({"guides": []}), r"cables\[0\]\.guides: a cable needs at least one guide"),
    (bad({"offset": 0.01}), r"cables\[0\]\.offset: .* outside the section of element 1 "
                            r"\(outer radius 0\.01 m\)"),
    (bad({"offset": 0.003}, geometry={"length": L, "outer_diameter": D,
                                      "inner_diameter": 0.008}),
     r"cables\[0\]\.offset: .* inside the bore of element 1"),
    (bad({"offset_end": 0.012}), r"cables\[0\]\.offset_end: .* outside the section"),
    (bad({"max_tension": -3.0}), r"cables\[0\]\.max_tension: must be a finite number in \(0"),
    (bad({"tension": -1.0}), r"cables\[0\]\.tension: a cable can only pull"),
    (bad({"termination": 9}), r"cables\[0\]\.termination: node 9 does not exist"),
    (bad({"termination": 1}), r"cables\[0\]\.termination: node 1 does not exist"),
    (bad({"guides": [0.2, 0.1]}), r"cables\[0\]\.guides: arc positions must increase"),
    (bad({"guides": "rings"}), r"cables\[0\]\.guides: expected \"nodes\", \"channel\", "
                              r"\"discs\""),
    (bad({"colour": "red"}), r"cables\[0\]\.colour"),
    (bad({"tension": 2.0, "max_tension": 1.0}), r"cables\[0\]\.tension: 2 N exceeds"),
    (bad(inverse={"actuation": "cables"}, targets=[{"tip": [0.39, 0.0, 0.01]}]),
     r"cables\[0\]\.tension: the tensions are the unknowns"),
    (bad(inverse={"actuation": "cables"}, targets=[{"tip": [0.39, 0.0, 0.01]}],
         cables=[{"offset": OFFSET}]), r"cables\[0\]\.max_tension: missing required key"),
    (bad(inverse={"actuation": "tendons"}, targets=[{"tip": [0.39, 0.0, 0.01]}]),
     r"inverse\.actuation: unknown .tendons.; choose one of moments, cables"),
    (bad(inverse={"actuation": "cables", "method": "ism"}, targets=[{"tip": [0.39, 0.0, 0.01]}],
         cables=[{"offset": OFFSET, "max_tension": 5.0}]),
     r"inverse\.method: \"ism\" \(the paper's Eq\. 67\) solves for moments"),
    (bad(inverse={"actuation": "cables", "compare_ism": True},
         targets=[{"tip": [0.39, 0.0, 0.01]}], cables=[{"offset": OFFSET, "max_tension": 5.0}]),
     r"inverse\.compare_ism: the paper's ISM"),
])
def test_bad_cable_input_is_named(data, message):
    with pytest.raises(SceneError, match=message) as caught:
        parse_scene(data)
    assert "\n" not in str(caught.value)


def test_an_inextensible_tendon_may_say_so():
    """cables[].stiffness = inf is the documented default: given, it is accepted (it was
    refused as "must be finite") and gives the answer of the default."""
    given = parse_scene(bad({"stiffness": math.inf}))
    default = parse_scene(bad())
    assert given.cables[0].stiffness == default.cables[0].stiffness == math.inf


def test_a_target_farther_than_the_robot_names_the_target():
    """A bare tip beyond L is the tip alone, which the inverse decides (issue 34); given
    with a direction, the curve rule cannot make it, and the target is named."""
    from ancf_opt.scene import target_shapes
    data = bad(inverse={"actuation": "cables"}, targets=[{"tip": [0.5, 0.0, 0.0]}],
               cables=[{"offset": OFFSET, "max_tension": 5.0}])
    shape = target_shapes(parse_scene(data))[0]
    assert not shape.shaped and "farther than the robot length" in shape.no_shape
    data["targets"][0]["tip_direction"] = [1.0, 0.0, 0.0]
    with pytest.raises(SceneError, match=r"targets\[0\]: .*farther than the robot length"):
        parse_scene(data)


def test_a_cable_at_y_0_keeps_the_scene_planar_and_any_other_does_not():
    planar = parse_scene(cable_scene([{"offset": OFFSET, "angle": 90.0, "tension": 1.0}], 4))
    spatial = parse_scene(cable_scene([{"offset": OFFSET, "angle": 60.0, "tension": 1.0}], 4))
    assert build_model(planar).n_free < build_model(spatial).n_free
    assert np.allclose(solve_tip(cable_scene([{"offset": OFFSET, "angle": 90.0,
                                                 "tension": 20.0}], 4, mesh={"elements": 4,
                                                                             "planar": False})),
                       solve_tip(cable_scene([{"offset": OFFSET, "angle": 90.0,
                                               "tension": 20.0}], 4)), atol=1e-10)


def test_the_full_space_nlp_takes_cables_too():
    """IPOPT over coordinates and tensions (the symbolic residual with cable terms)
    reaches a target made by a forward solve, with tensions inside [0, max]."""
    data = copy.deepcopy(TENDON)
    data["inverse"]["method"] = "nlp"
    problem = inverse_problem(parse_scene(data))
    made = ForwardSolver(problem.model, problem.forward).solve(
        problem.loads(np.array([30.0, 0.0, 10.0, 0.0, 20.0, 0.0])))
    shape = target_shape(TipTarget(tuple(problem.tip(made.nodal_coordinates))), np.zeros(3),
                         np.eye(3), L, np.linspace(0.0, L, 17))
    result = InverseSolver(problem).solve(shape)
    assert result.reached and result.tip_error_L <= 1e-5 and result.method == "nlp"
    assert np.all(result.actuation >= 0) and np.all(result.actuation <= problem.actuation.upper)
