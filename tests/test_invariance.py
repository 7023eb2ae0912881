"""Isotropy and frame invariance of the structural element, its cables and its clamp
(issue 20): a load, a cable or a base turned about the robot's axis or in space gives
the turned answer; bending about any section axis converges at the order of bending
about body y; forward tolerances below round-off end with the floor named."""
import math

import casadi as ca
import numpy as np
import pytest

from ancf_opt.model.dofs import FreeMap
from ancf_opt.element.elastic import director_strains, rod_strains
from ancf_opt.element.kinematics import centre_line_gradient, centre_line_second_gradient, \
    director_gradients, directors, section_frame
from ancf_opt.statics.forward import ForwardSolver, round_off_floor
from ancf_opt.statics.banded import dense_tangent
from ancf_opt.scene import build_model, load_cases, parse_scene
from ancf_opt.validation.references import circular_arc_tip, cosserat_tendon_tip

from conftest import scene_dict
from test_cables import EA, EI, GJ, L, OFFSET, QUARTER_CIRCLE, cable_scene
from test_forward import solve_cases

TURNS = (15.0, 30.0, 45.0, 120.0)
TIGHT = {"residual_tolerance": 1e-10, "step_tolerance": 1e-10}


def about_x(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def about_z(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def solve_nodes(data: dict) -> np.ndarray:
    """(n_cases, n_nodes, 12) nodal coordinates of every case's equilibrium."""
    return np.array([result.nodal_coordinates.reshape(-1, 12)
                     for _, result in solve_cases(parse_scene(data))])


def rolling_up(elements: int, turn: float, values=(1.0,)) -> dict:
    """The rolling-up with its tip moment about (0, cos turn, sin turn) in the section, on
    the 3D element (the planar one exists only about body y)."""
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))
    return scene_dict(mesh={"elements": elements, "planar": False},
                      loads=[{"kind": "moment", "node": "tip", "direction": [0.0, c, s],
                              "magnitude": 1.0, "unit": "pi*EI/L"}],
                      cases={"parameter": "lambda", "values": list(values)},
                      solver=dict(TIGHT, compile=True))


def turned_back(nodes: np.ndarray, turn: float) -> np.ndarray:
    """Positions (n_nodes, 3) of a solution turned back by ``turn`` about body x."""
    return nodes[..., :3] @ about_x(turn)


def assert_turned_answer(unturned: np.ndarray, turned: np.ndarray, turn: float,
                         discretization_error: float) -> None:
    """Every node of the turned solution turned back lies on the unturned one, within
    1e-9 L or 2 % of the unturned discretization error, whichever is larger."""
    gap = np.max(np.linalg.norm(turned_back(turned, turn) - unturned[..., :3], axis=-1)) / L
    assert gap <= max(1e-9, 0.02 * discretization_error), (turn, gap, discretization_error)


@pytest.mark.parametrize("elements", [8, 16, 32])
def test_a_moment_turned_about_the_axis_gives_the_turned_answer(elements):
    unturned = solve_nodes(rolling_up(elements, 0.0, (0.5, 1.0)))
    exact = circular_arc_tip(np.pi / L, L)
    error = np.linalg.norm(unturned[1, -1, :3] - exact) / L
    for turn in TURNS:
        assert_turned_answer(unturned, solve_nodes(rolling_up(elements, turn, (0.5, 1.0))),
                             turn, error)


def test_oblique_bending_converges_at_fourth_order():
    """lambda = 1 about 30 deg in the section against the turned exact arc: 1.25e-4,
    7.96e-6, 5.16e-7 L at 8, 16, 32 elements (before issue 20: 5.2e-3, 1.29e-3, 3.2e-4,
    second order), the errors of bending about body y on the 3D element."""
    exact = about_x(30.0) @ circular_arc_tip(np.pi / L, L)
    errors = [np.linalg.norm(solve_nodes(rolling_up(n, 30.0))[0, -1, :3] - exact) / L
              for n in (8, 16, 32)]
    assert errors[1] < 2e-5, errors
    assert np.log2(errors[0] / errors[2]) / 2 >= 3.5, errors


def cable(angle: float, tension: float, guides="channel", twist: float = 0.0) -> dict:
    return {"offset": OFFSET, "angle": angle, "twist": twist, "guides": guides,
            "tension": tension}


@pytest.mark.parametrize("guides", ["channel", "nodes"])
@pytest.mark.parametrize("elements", [8, 16, 32])
def test_a_cable_turned_about_the_axis_gives_the_turned_answer(elements, guides):
    """A quarter circle and a second cable at 100 deg (helical for the channel): turned by
    15 .. 120 deg, the turned answer; the discretization error is the tip's distance from
    the Cosserat tendon solution (channel) or from the 64-element discs' (nodes: the
    polygon changes with the mesh, so its own convergence)."""
    twist = 0.0 if guides == "nodes" else 90.0
    cables = [cable(10.0, QUARTER_CIRCLE, guides), cable(100.0, QUARTER_CIRCLE / 3, guides,
                                                         twist)]

    def solve(turn, n=elements):
        turned = [dict(c, angle=c["angle"] + turn) for c in cables]
        return solve_nodes(cable_scene(turned, n, solver=dict(TIGHT, compile=True)))

    unturned = solve(0.0)
    if guides == "channel":
        def routing(angle, twist_deg):
            def route(s):
                theta, k = math.radians(angle) + math.radians(twist_deg) * s, \
                    math.radians(twist_deg)
                return (OFFSET * math.cos(theta), OFFSET * math.sin(theta),
                        -OFFSET * k * math.sin(theta), OFFSET * k * math.cos(theta))
            return route
        reference = cosserat_tendon_tip([(c["tension"], L, routing(c["angle"], c["twist"]))
                                         for c in cables], L, EA, EI, GJ)
    else:
        reference = solve(0.0, 64)[0, -1, :3]
    error = np.linalg.norm(unturned[0, -1, :3] - reference) / L
    for turn in TURNS:
        assert_turned_answer(unturned, solve(turn), turn, error)


def _routing(angle_deg: float, twist: float = 0.0):
    def route(s):
        theta = math.radians(angle_deg) + twist * s
        return (OFFSET * math.cos(theta), OFFSET * math.sin(theta),
                -OFFSET * twist * math.sin(theta), OFFSET * twist * math.cos(theta))
    return route


@pytest.mark.parametrize("name", ["helix", "three cables"])
def test_3d_cables_match_the_cosserat_tendon_model_to_1e_6(name):
    """A helical cable (half a turn) and three cables at 0 / 120 / 240 deg with unequal
    tensions against Rucker and Webster's model: within 1e-6 L at 32 elements (measured
    1.1e-8 and 2.9e-9 L; the helix was 7.1e-6 L before issue 20)."""
    if name == "helix":
        twist = math.pi / L
        specs = [(QUARTER_CIRCLE / 2, 0.0, twist)]
    else:
        specs = [(QUARTER_CIRCLE, 0.0, 0.0), (QUARTER_CIRCLE / 2, 120.0, 0.0),
                 (QUARTER_CIRCLE / 4, 240.0, 0.0)]
    reference = cosserat_tendon_tip([(t, L, _routing(a, k)) for t, a, k in specs],
                                    L, EA, EI, GJ)
    cables = [cable(a, t, twist=math.degrees(k)) for t, a, k in specs]
    tip = solve_nodes(cable_scene(cables, 32, solver=dict(TIGHT, compile=True)))[0, -1, :3]
    assert np.linalg.norm(tip - reference) / L < 1e-6
    assert abs(reference[1]) > 0.01 * L and abs(reference[2]) > 0.01 * L   # truly 3D


BASE_ROTATION = about_x(20.0) @ about_z(30.0)
BASE_POSITION = [0.1, -0.2, 0.05]


@pytest.mark.parametrize("scene", ["moment", "cables"])
def test_a_base_rotated_about_two_axes_gives_the_rotated_answer(scene):
    """Every node of the robot clamped at a base turned 30 deg about Z, then 20 deg about X,
    with its loads in the body frame, is the rotated and shifted answer of the unrotated
    robot to 1e-12 m: the clamp frees the slope's length along the base axis for every
    base (before issue 20 only along a structure axis: 6.8e-7 m off at lambda = 2)."""
    if scene == "moment":
        data = rolling_up(16, 0.0, (0.5, 1.0, 2.0))
    else:
        data = cable_scene([cable(30.0, QUARTER_CIRCLE), cable(200.0, QUARTER_CIRCLE / 2,
                                                                 [0.1, 0.2, 0.3, 0.4])],
                           16, solver=dict(TIGHT, compile=True))
    unrotated = solve_nodes(data)
    data["base"] = {"position": BASE_POSITION, "rotation": BASE_ROTATION.tolist()}
    rotated = solve_nodes(data)
    positions = np.array(BASE_POSITION) + unrotated[..., :3] @ BASE_ROTATION.T
    assert np.max(np.abs(rotated[..., :3] - positions)) < 1e-12
    gradients = unrotated[..., 3:].reshape(*unrotated.shape[:2], 3, 3) @ BASE_ROTATION.T
    assert np.max(np.abs(rotated[..., 3:].reshape(gradients.shape) - gradients)) < 1e-10


def test_the_tangent_with_an_oblique_clamp_is_the_derivative_of_the_residual():
    """With the clamp's slope free in length along an oblique base axis (W not a 0/1
    selection), the compiled and the numpy tangent both equal central differences of the
    residual, and the symbolic residual equals the numeric one."""
    data = cable_scene([cable(30.0, 1.0), cable(200.0, 2.0, [0.1, 0.2, 0.3, 0.4])], 4,
                       base={"rotation": BASE_ROTATION.tolist()})
    scene = parse_scene(data)
    u = load_cases(scene)[0].loads
    rng = np.random.default_rng(5)
    for compiled in (True, False):
        model = build_model(parse_scene(dict(data, solver={"compile": compiled})))
        assert not model.free_map.plain
        p = model.free_coordinates(model.reference_coordinates)
        p = p + 0.05 * rng.standard_normal(p.size)
        e = model.nodal_coordinates(p)
        _, band = model.residual_and_tangent(p, u, model.stresses(e))
        dense = dense_tangent(band, model.half_bandwidth)
        h = 1e-6
        fd = np.column_stack([(model.residual(p + h * step, u) - model.residual(p - h * step, u))
                              / (2 * h) for step in np.eye(p.size)])
        assert np.allclose(dense, fd, atol=1e-6 * np.abs(fd).max())
        assert np.allclose(np.array(model.residual_function(p, u)).ravel(),
                           model.residual(p, u), atol=1e-10)


def test_the_free_map_of_an_oblique_clamp_is_orthonormal():
    """W^T W = I, so p = W^T e inverts e = held + W p; the clamp's slope keeps its
    direction for any p."""
    reference = np.zeros(24)
    reference[3:6] = BASE_ROTATION[:, 0]
    fixed = np.zeros(24, dtype=bool)
    fixed[:12] = True
    free_map = FreeMap.build(reference, fixed, np.array([[3, 4, 5]]))
    w = np.column_stack([free_map.step(column) for column in np.eye(free_map.n_free)])
    assert np.allclose(w.T @ w, np.eye(free_map.n_free), atol=1e-15)
    p = np.random.default_rng(2).standard_normal(free_map.n_free)
    e = free_map.coordinates(p)
    assert np.allclose(free_map.reduce(e), p, atol=1e-15)
    assert np.allclose(np.cross(e[3:6], BASE_ROTATION[:, 0]), 0.0, atol=1e-15)
    with pytest.raises(ValueError, match="held"):
        FreeMap.build(reference, np.zeros(24, dtype=bool), np.array([[3, 4, 5]]))


def _random_element(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    e = np.zeros(24)
    for node in (0, 1):
        e[12 * node:12 * node + 12] = np.concatenate([[0.1 * node, 0, 0], *np.eye(3)])
    return e + 0.3 * rng.standard_normal(24)


def test_rod_strains_are_the_darboux_vector_of_the_section_frame():
    """K1 = n2' . n3, K2 = -t' . n3, K3 = t' . n2 of the frame of section_frame, against
    central differences of the frame along a randomly deformed element."""
    e, length, xi, h = ca.DM(_random_element(1)), 0.1, 0.37, 1e-6

    def frame(x):
        d2, d3 = directors(e, x)
        return [np.array(v).ravel() for v in section_frame(centre_line_gradient(e, x, length),
                                                           d2, d3)]

    (tp, n2p, _), (tm, n2m, _) = frame(xi + h), frame(xi - h)
    t, n2, n3 = frame(xi)
    dt, dn2 = (tp - tm) / (2 * h * length), (n2p - n2m) / (2 * h * length)
    d2, d3 = directors(e, xi)
    d2_x, d3_x = director_gradients(e, length)
    strains = np.array(rod_strains(centre_line_gradient(e, xi, length),
                                   centre_line_second_gradient(e, xi, length), d2, d2_x, d3,
                                   d3_x)).ravel()
    assert np.allclose(strains[1:], [dn2 @ n3, -dt @ n3, dt @ n2], rtol=1e-7)


def test_turning_the_directors_about_the_axis_turns_the_frame_and_keeps_the_strains():
    """The same directors mixed by a constant turn about the axis (the clamp's section
    axes chosen otherwise): the frame turns by that angle, torsion, stretch and
    |curvature| stay, and the director penalty's sum of squares stays."""
    e = ca.DM(_random_element(4))
    length, xi, turn = 0.1, 0.6, math.radians(37.0)
    c, s = math.cos(turn), math.sin(turn)
    d2, d3 = directors(e, xi)
    d2_x, d3_x = director_gradients(e, length)
    r_x, r_xx = centre_line_gradient(e, xi, length), centre_line_second_gradient(e, xi, length)
    mixed = [c * d2 + s * d3, -s * d2 + c * d3, c * d2_x + s * d3_x, -s * d2_x + c * d3_x]
    a = np.array(rod_strains(r_x, r_xx, d2, d2_x, d3, d3_x)).ravel()
    b = np.array(rod_strains(r_x, r_xx, mixed[0], mixed[2], mixed[1], mixed[3])).ravel()
    assert np.allclose(a[:2], b[:2], rtol=1e-12)
    assert np.allclose(np.hypot(a[2], a[3]), np.hypot(b[2], b[3]), rtol=1e-12)
    _, n2, n3 = (np.array(v).ravel() for v in section_frame(r_x, d2, d3))
    _, m2, _ = (np.array(v).ravel() for v in section_frame(r_x, mixed[0], mixed[1]))
    assert np.allclose(m2, c * n2 + s * n3, atol=1e-12)
    penalty = [float(ca.sumsqr(director_strains(r_x, y, z))) for y, z in
               ((d2, d3), (mixed[0], mixed[1]))]
    assert penalty[0] == pytest.approx(penalty[1], rel=1e-12)


def test_the_round_off_floor_is_eps_times_the_tangent_on_the_coordinates():
    """round_off_floor reads the band as the dense |K| |p| product does."""
    rng = np.random.default_rng(7)
    model = build_model(parse_scene(scene_dict(mesh={"elements": 3, "planar": False})))
    p = model.free_coordinates(model.reference_coordinates) + 0.01 * rng.standard_normal(
        model.n_free)
    u = load_cases(parse_scene(scene_dict()))[1].loads
    _, band = model.residual_and_tangent(p, u, model.stresses(model.nodal_coordinates(p)))
    weights = rng.uniform(0.5, 2.0, model.n_free)
    dense = dense_tangent(band, model.half_bandwidth)
    expected = np.finfo(float).eps * np.max(weights * (np.abs(dense) @ np.abs(p)))
    assert round_off_floor(band, model.half_bandwidth, p, weights) == pytest.approx(expected,
                                                                                     rel=1e-12)


def test_a_tolerance_below_round_off_converges_at_the_floor_and_names_it():
    """step = residual tolerance 1e-12 at 16 elements: before issue 20, 225 iterations and
    "load step fell below 0.0001" at load factor 0.9999; now converged, and where the
    residual stopped above 1e-12 the status names the round-off floor."""
    data = rolling_up(16, 0.0, (0.5, 1.0, 2.0))
    data["solver"] = {"compile": True, "residual_tolerance": 1e-12, "step_tolerance": 1e-12}
    scene = parse_scene(data)
    solver = ForwardSolver(build_model(scene), scene.solver)
    for case in load_cases(scene):
        result = solver.solve(case.loads)
        assert result.converged, result.status
        assert result.newton_iterations < 40
        if result.residual_norm > 1e-12:
            assert "round-off floor" in result.status
        else:
            assert result.status == "converged"


@pytest.mark.parametrize("elements", [250, 1000])
def test_the_rolling_up_converges_up_to_the_largest_mesh_accepted(elements):
    """With the default tolerances, 250 and 1000 elements (the reader's limit) converge
    (before: "load step fell below 0.0001 at load factor 0.9999"), the tip within 1e-8 L
    of the exact arc."""
    data = scene_dict(mesh={"elements": elements}, cases={"values": [1.0]},
                      solver={"compile": True})
    (nodes,) = solve_nodes(data)
    assert np.linalg.norm(nodes[-1, :3] - circular_arc_tip(np.pi / L, L)) / L < 1e-8


@pytest.mark.parametrize("turn", [30.0, 135.0])
def test_a_moment_that_follows_the_section_turned_about_the_axis_gives_the_turned_answer(
        turn):
    """frame = "section" for a moment (0.15.0): the rolling-up's tip moment given in the
    deformed section, its axis turned about the robot's axis, is the turned answer
    (on the straight reference the section frame is the body frame)."""
    unturned = rolling_up(16, 0.0, (0.5,))
    turned = rolling_up(16, turn, (0.5,))
    for data in (unturned, turned):
        data["loads"][0]["frame"] = "section"
    assert_turned_answer(solve_nodes(unturned), solve_nodes(turned), turn, 0.0)


def test_a_tip_alone_turned_in_space_is_reached_by_the_turned_answer():
    """A target on the robot's axis short of L (the tip alone, issue 34) with the paper
    robot's base turned 30 deg about Z and 20 deg about X and the target turned with it:
    reached, by the same moments or their mirror (the two S-bends have one objective),
    to 1e-6 of the largest."""
    import tomllib
    from pathlib import Path
    from ancf_opt.inverse import InverseSolver
    from ancf_opt.scene import inverse_problem
    from ancf_opt.targets.shape import TipTarget, target_shape
    raw = tomllib.loads((Path(__file__).resolve().parents[1] / "problems" /
                         "inverse_trajectory.toml").read_text())
    answers = []
    for rotation, position in ((np.eye(3), np.zeros(3)),
                               (BASE_ROTATION, np.array(BASE_POSITION))):
        data = {**raw, "base": {"position": position.tolist(), "rotation": (
            rotation @ np.array(raw["base"]["rotation"])).tolist()}}
        scene = parse_scene(data)
        tip = position + rotation @ np.array([0.0, 0.0, 0.38889])
        shape = target_shape(TipTarget(tuple(tip)), np.array(scene.base_position),
                             np.array(scene.base_rotation), scene.length,
                             scene.node_arc_positions)
        assert not shape.shaped
        result = InverseSolver(inverse_problem(scene)).solve(shape)
        assert result.reached, result.status
        answers.append(result.actuation)
    unturned, turned = answers
    scale = np.max(np.abs(unturned))
    assert min(np.max(np.abs(turned - unturned)), np.max(np.abs(turned + unturned))) \
        <= 1e-6 * scale
