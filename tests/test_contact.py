"""Contact with rigid obstacles (issue 25) against closed forms and an independent
shooting solution, with the obstacles' geometry, the conditions of contact and the
scene's errors."""
import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.contact import (Box, Capsule, ContactPoints, ContactSolver, HalfSpace,
                              Sphere, element_minima)
from ancf_opt.element.kinematics import shape_function_matrix
from ancf_opt.inverse import InverseSettings
from ancf_opt.scene import (SceneError, build_model, inverse_problem, load_cases, parse_scene,
                            scene_solver)
from ancf_opt.validation.contact import cylinder_wrap

from conftest import DIAMETER, LENGTH, YOUNG, scene_dict

ROOT = Path(__file__).resolve().parents[1]
RADIUS = DIAMETER / 2
EI = YOUNG * np.pi * RADIUS**4 / 4
EA = YOUNG * np.pi * RADIUS**2


def tip_force_scene(elements, force, node="tip", **changes):
    return parse_scene(scene_dict(
        mesh={"elements": elements},
        loads=[{"kind": "force", "node": node, "direction": [0, 0, -1], "magnitude": force}],
        cases={"parameter": "s", "values": [1.0]}, **changes))


def solve(scene, obstacles):
    model = build_model(scene)
    solver = ContactSolver(model, scene.solver, obstacles)
    result = solver.solve(load_cases(scene)[0].loads)
    assert result.converged, result.status
    return model, result


def tip(result):
    return result.nodal_coordinates[-12:-9]


def clamp_reaction(model, result):
    """The force (3,) [N] the clamp exerts: what the held position rows of node 1 take,
    from the elastic and applied forces and the contact forces assembled on the element
    coordinates by the centre line's shape functions (Eq. 4 at y = z = 0)."""
    e, contact = result.nodal_coordinates, result.contact
    q = model.generalized_forces(e, result.loads)
    for k, o in zip(*np.nonzero(contact.active)):
        element = contact.points.element[k]
        rows = shape_function_matrix(contact.points.xi[k], 0.0, 0.0,
                                     model.properties[element, 0])
        q[model.element_dofs[element]] -= rows.T @ (contact.forces[k, o] * contact.normals[k, o])
    return q[0:3]


@pytest.mark.parametrize("obstacle", [
    HalfSpace((0.1, 0.2, -0.3), (0.3, -0.4, 0.8660254037844386)),
    Sphere((0.1, -0.2, 0.05), 0.07),
    Capsule((0.0, 0.1, -0.1), (0.2, -0.1, 0.05), 0.03),
    Box((0.05, 0.02, -0.04), (0.1, 0.06, 0.04),
        ((0.8, -0.6, 0.0), (0.6, 0.8, 0.0), (0.0, 0.0, 1.0)))])
def test_distance_gradient_and_curvature_match_finite_differences(obstacle):
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.3, 0.3, (200, 3))
    d = obstacle.distance(points)
    h = 1e-6
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        plus, minus = obstacle.distance(points + step), obstacle.distance(points - step)
        # Away from the creases of a box's distance (where a point changes region).
        smooth = np.abs((plus.gradient - minus.gradient)[:, axis] / (2 * h)
                        - d.hessian[:, axis, axis]) < 1e-3 * (1 + np.abs(d.hessian[:, axis, axis]))
        assert smooth.mean() > 0.95
        assert np.allclose(((plus.value - minus.value) / (2 * h))[smooth],
                           d.gradient[smooth, axis], atol=1e-8)
        assert np.allclose(((plus.gradient - minus.gradient) / (2 * h))[smooth],
                           d.hessian[smooth, :, axis], atol=1e-4)
    outside = d.value > 0
    assert np.allclose(np.linalg.norm(d.gradient[outside], axis=1), 1.0)


def test_distances_of_simple_points():
    assert Sphere((0, 0, 0), 1.0).distance(np.array([[3.0, 0, 0]])).value[0] == pytest.approx(2)
    capsule = Capsule((0, 0, 0), (1, 0, 0), 0.5)
    assert capsule.distance(np.array([[0.5, 2, 0], [3, 0, 0]])).value == pytest.approx([1.5, 1.5])
    box = Box((0, 0, 0), (2, 4, 6))
    assert box.distance(np.array([[0, 0, 0], [4, 5, 0], [2, 0, 0]])).value == \
        pytest.approx([-1, np.hypot(3, 3), 1])
    assert HalfSpace((0, 0, 1), (0, 0, 1)).distance(np.array([[5, 5, 3.0]])).value[0] == \
        pytest.approx(2)


def test_propped_cantilever_takes_five_sixteenths_of_the_mid_span_force():
    """A point support (a small ball touching the rod's underside) at the tip of a
    straight cantilever, a force F down at mid-span: Euler-Bernoulli's propped cantilever
    puts 5 F / 16 on the support. F deflects the mid-span by about 1e-5 L, so the
    geometric nonlinearity is far below the bound."""
    force, ball = 1e-3, 1e-3
    scene = tip_force_scene(8, force, node=5)
    model, result = solve(scene, (Sphere((LENGTH, 0.0, -(RADIUS + ball)), ball),))
    contact = result.contact
    assert contact.resultant[2] == pytest.approx(5 * force / 16, rel=1e-6)
    assert int(contact.active.sum()) == 1
    assert contact.complementarity <= 1e-10
    # Balanced to 1e-9 of the solver's force scale (max(|Q_ext|, EI / L^2) = EI / L^2
    # here): the equilibrium itself is solved to 1e-8 of it.
    reaction = clamp_reaction(model, result)
    applied = np.array([0.0, 0.0, -force])
    assert np.linalg.norm(reaction + applied + contact.resultant) <= 1e-9 * EI / LENGTH**2


def test_a_support_between_candidates_is_found_and_carries_the_closed_form_force():
    """Candidates only at the nodes (solver.contact_points = 0) and a small ball under
    element 7 of 16 (xi = 0.8): without the projection the rod would pass through it.
    With it the ball holds the rod, every point of the centre line stays out (checked
    on 2000 points per element, apart from the solver), and the force is the closed
    form of a cantilever propped at a under a tip force F, F (3 L - a) / (2 a), to 1e-4:
    the contact point rolls on the ball by about (ball + rod radius) x slope, which the
    closed form's fixed support does not (measured 3.3e-6; at 8 elements 3.4e-4, where
    an element's cubic cannot kink under a force inside it)."""
    force, ball, elements = 1e-3, 2e-3, 16
    scene = tip_force_scene(elements, force, solver={"contact_points": 0})
    a = 0.17
    obstacle = Sphere((a, 0.0, -(RADIUS + ball)), ball)
    model, result = solve(scene, (obstacle,))
    contact = result.contact
    assert contact.points.size > elements   # a candidate was added
    assert contact.resultant[2] == pytest.approx(force * (3 * LENGTH - a) / (2 * a), rel=1e-4)
    nodes = result.nodal_coordinates.reshape(-1, 12)
    xi = np.linspace(0, 1, 2000)
    h = [(1 - 3 * xi**2 + 2 * xi**3), xi - 2 * xi**2 + xi**3, 3 * xi**2 - 2 * xi**3,
         -xi**2 + xi**3]
    l = LENGTH / elements
    for j in range(elements):
        line = (h[0][:, None] * nodes[j, 0:3] + l * h[1][:, None] * nodes[j, 3:6]
                + h[2][:, None] * nodes[j + 1, 0:3] + l * h[3][:, None] * nodes[j + 1, 3:6])
        gap = obstacle.distance(line).value - RADIUS
        assert gap.min() >= -scene.solver.gap_tolerance * LENGTH


WRAP_FORCE, CYLINDER_RADIUS, CYLINDER_X, CLEARANCE = 15.0, 0.3, 0.12, 0.005
WRAP = CYLINDER_RADIUS + RADIUS
"""A tip force of 15 N presses the rod over a cylinder of radius 0.3 m whose top is
5 mm below the rod at x = 0.12 m: it meets the cylinder at s_0 = 0.209 m, lies on it to
s_c = 0.311 m and leaves it (validation/contact.py)."""


def cylinder(turn=np.eye(3)):
    centre = np.array([CYLINDER_X, 0.0, -(WRAP + CLEARANCE)])
    return Capsule(tuple(turn @ (centre - [0, 1, 0])), tuple(turn @ (centre + [0, 1, 0])),
                   CYLINDER_RADIUS)


@pytest.mark.parametrize("elements, tip_bound", [(16, 5e-5), (32, 1.5e-5)])
def test_rod_wrapped_onto_a_cylinder_matches_the_shooting_solution(elements, tip_bound):
    """Against the solve_bvp solution with both ends of the contact as unknowns: the tip
    within 1e-4 L (measured 3.1e-5 L at 16 elements, 7.7e-6 L at 32; second order), the
    contact resultant within 5e-4 (1.9e-4, 6.5e-5), the first and last touching
    candidates within an element of s_0 and s_c, complementarity below 1e-10, every gap
    above -gap_tolerance L, and the clamp balancing the contact and applied forces to
    1e-9 of the applied force (the solver's force scale here). Measured with the bend
    about body y; turned: test_a_wrap_turned_in_space_is_the_turned_answer_to_the_contact_floor."""
    reference = cylinder_wrap(WRAP_FORCE, LENGTH, EI, EA, WRAP,
                              (CYLINDER_X, -(WRAP + CLEARANCE)))
    scene = tip_force_scene(elements, WRAP_FORCE)
    model, result = solve(scene, (cylinder(),))
    assert np.linalg.norm(tip(result) - reference.tip) <= tip_bound * LENGTH
    contact = result.contact
    assert np.linalg.norm(contact.resultant - reference.contact_force) \
        <= 5e-4 * np.linalg.norm(reference.contact_force)
    touching = contact.points.arc[contact.active.any(axis=1)]
    assert abs(touching.min() - reference.contact_start) <= LENGTH / elements
    assert abs(touching.max() - reference.contact_end) <= LENGTH / elements
    assert contact.complementarity <= 1e-10
    assert contact.smallest_gap >= -scene.solver.gap_tolerance * LENGTH
    reaction = clamp_reaction(model, result)
    assert np.linalg.norm(reaction + np.array([0, 0, -WRAP_FORCE]) + contact.resultant) \
        <= 1e-9 * WRAP_FORCE


def oblique_turn(degrees: float = 35.0) -> np.ndarray:
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    angle = np.radians(degrees)
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def turned_force_scene(turn, elements, force, node="tip"):
    return parse_scene(scene_dict(
        mesh={"elements": elements}, base={"rotation": turn.tolist()},
        loads=[{"kind": "force", "node": node, "direction": (turn @ [0, 0, -1]).tolist(),
                "magnitude": force, "frame": "structure"}],
        cases={"parameter": "s", "values": [1.0]}))


def test_a_point_contact_turned_in_space_is_the_turned_answer_to_round_off():
    """The propped cantilever with the base, the force and the ball turned 35 deg about
    an oblique axis: the turned tip and support force to round-off."""
    turn, force, ball = oblique_turn(), 1e-3, 1e-3
    centre = np.array([LENGTH, 0.0, -(RADIUS + ball)])
    _, straight = solve(tip_force_scene(8, force, node=5), (Sphere(tuple(centre), ball),))
    _, turned = solve(turned_force_scene(turn, 8, force, node=5),
                      (Sphere(tuple(turn @ centre), ball),))
    assert np.linalg.norm(tip(turned) - turn @ tip(straight)) <= 1e-14
    # Round-off of the forces is relative to the solver's force scale, EI / L^2 here.
    assert np.linalg.norm(turned.contact.resultant - turn @ straight.contact.resultant) \
        <= 1e-12 * EI / LENGTH**2


def test_a_wrap_turned_in_space_is_the_turned_answer_to_the_contact_floor():
    """The wrap with the base, the load and the cylinder turned the same way: the
    turned tip to 1e-9 L and the turned resultant to 1e-8 of the load (measured 4.8e-10 L
    and 2.2e-9). Not to round-off: some 20 candidates touch, nearly dependent, so the
    forces' split is as uncertain as their Schur complement is ill-conditioned, and the
    two solves stop at that floor apart."""
    turn = oblique_turn()
    _, straight = solve(tip_force_scene(16, WRAP_FORCE), (cylinder(),))
    _, turned = solve(turned_force_scene(turn, 16, WRAP_FORCE), (cylinder(turn),))
    assert np.linalg.norm(tip(turned) - turn @ tip(straight)) <= 1e-9 * LENGTH
    assert np.linalg.norm(turned.contact.resultant - turn @ straight.contact.resultant) \
        <= 1e-8 * WRAP_FORCE


def test_contact_opens_and_closes_along_the_cases():
    """The shipped tendon robot bent against a wall and back (problems/contact_wall.toml
    with scales 0.5, 1, 0.5): the contact closes, then opens again; the warm last case
    equals the same case solved cold."""
    raw = tomllib.loads((ROOT / "problems" / "contact_wall.toml").read_text())
    raw["cases"]["values"] = [0.5, 1.0, 0.5]
    raw["solver"] = {"compile": False}
    scene = parse_scene(raw)
    model = build_model(scene)
    solver = scene_solver(scene, model)
    previous, results = None, []
    for case in load_cases(scene):
        previous = solver.solve(case.loads, initial=previous)
        assert previous.converged, previous.status
        results.append(previous)
    touching = [int(r.contact.active.sum()) for r in results]
    assert touching[0] == 0 and touching[1] > 0 and touching[2] == 0
    cold = solver.solve(load_cases(scene)[2].loads)
    assert np.allclose(results[2].nodal_coordinates, cold.nodal_coordinates, atol=1e-9)
    for r in results:
        assert r.contact.complementarity <= 1e-10
        assert r.contact.smallest_gap >= -scene.solver.gap_tolerance * scene.length


def test_sensitivity_at_a_held_tip_contact_matches_finite_differences():
    """dp/du of a tip pressed onto a plane and pushed sideways (the contact stays at the
    tip node: a fixed candidate's linearization) against central differences of full
    solves."""
    force = 2.0
    scene = tip_force_scene(8, force)
    model = build_model(scene)
    u = load_cases(scene)[0].loads
    free = ContactSolver(model, scene.solver, (HalfSpace((0, 0, -1.0), (0, 0, 1)),)).solve(u)
    solver = ContactSolver(model, scene.solver,
                           (HalfSpace((0, 0, 0.5 * (tip(free)[2] - RADIUS)), (0, 0, 1)),))
    base = solver.solve(u)
    touching = base.contact.active[:, 0]
    assert base.converged and base.contact.points.xi[touching].tolist() == [1.0]
    direction = np.zeros_like(u)
    direction[1] = 1.0   # sideways: the tip slides on the plane
    exact = solver.load_sensitivity(base, direction[:, None])[:, 0]
    h = 1e-4
    plus = solver.solve(u + h * direction, initial=base).free_coordinates
    minus = solver.solve(u - h * direction, initial=base).free_coordinates
    difference = (plus - minus) / (2 * h)
    assert np.linalg.norm(exact - difference) <= 1e-6 * np.linalg.norm(exact)


def following_the_projection(solver, model, obstacle, u, element, xi):
    """The equilibrium under u with a single candidate moved onto the projection of the
    centre line onto ``obstacle`` until it stays (the continuous contact, written apart
    from the solver's own treatment of a rolling contact)."""
    for _ in range(60):
        solver.candidates = ContactPoints.build(model, [(element, xi, RADIUS)])
        result = solver.solve(u)
        assert result.converged, result.status
        minima = element_minima(model, result.nodal_coordinates, (obstacle,))
        closest = int(np.argmin(minima.gap[:, 0]))
        moved = abs(closest + minima.xi[closest, 0] - element - xi)
        element, xi = closest, float(minima.xi[closest, 0])
        if moved < 1e-9:
            return result
    raise AssertionError(f"the candidate still moves by {moved:.2g} of an element")


def test_sensitivity_at_a_rolling_contact_is_the_continuous_contacts():
    """A tip force presses the rod onto a ball: the contact rolls along the backbone
    as the load changes. dp/du (rolling contact, :mod:`ancf_opt.contact.rolling`) against
    central differences of equilibria whose one candidate follows the projection
    onto the ball: the derivative of the continuous contact, which the solver's added
    candidates follow to the gap tolerance. (The fixed candidate's own linearization
    pivots the rod about a material point and is 3 % off here.)"""
    force, ball = 2.0, 0.05
    scene = tip_force_scene(8, force)
    model = build_model(scene)
    obstacle = Sphere((0.3, 0.0, -(RADIUS + ball)), ball)
    solver = ContactSolver(model, scene.solver, (obstacle,))
    u = load_cases(scene)[0].loads
    base = solver.solve(u)
    touching = np.flatnonzero(base.contact.active[:, 0])
    assert base.converged and touching.size == 1
    element, xi = int(base.contact.points.element[touching[0]]), \
        float(base.contact.points.xi[touching[0]])
    assert 0 < xi < 1
    direction = np.zeros_like(u)
    direction[2] = 1.0
    exact = solver.load_sensitivity(base, direction[:, None])[:, 0]
    h = 1e-3
    plus, minus = (following_the_projection(solver, model, obstacle, u + sign * h * direction,
                                            element, xi).free_coordinates for sign in (1, -1))
    difference = (plus - minus) / (2 * h)
    assert np.linalg.norm(exact - difference) <= 1e-5 * np.linalg.norm(exact)


@pytest.mark.parametrize("obstacle, message", [
    ({"kind": "sphere", "centre": [0.2, 0.0, 0.0], "radius": 0.05},
     "obstacles[0]: 'sphere 1' intersects the robot in its reference configuration"),
    ({"kind": "sphere", "centre": [0.2, 0.0, 0.5], "radius": 0.0},
     "obstacles[0].radius: must be > 0 m"),
    ({"kind": "capsule", "start": [0, 0, 1], "end": [1, 0, 1], "radius": -0.1},
     "obstacles[0].radius: must be > 0 m"),
    ({"kind": "half-space", "point": [0, 0, -1], "normal": [0, 0, 0]},
     "obstacles[0].normal: must not be zero"),
    ({"kind": "cylinder", "radius": 0.1},
     "obstacles[0].kind: unknown 'cylinder'; choose one of half-space, sphere, capsule, box"),
    ({"kind": "box", "centre": [0, 0, 1], "size": [0.1, 0.0, 0.1]},
     "obstacles[0].size: every edge length must be > 0 m"),
    ({"kind": "half-space", "point": [0, 0, -1], "normal": [0, 0, 1], "radius": 1.0},
     "obstacles[0].radius: not a key of a half-space"),
    ({"kind": "sphere", "radius": 0.1},
     "obstacles[0].centre: missing required key"),
])
def test_bad_obstacles_are_one_line_errors_naming_the_key(obstacle, message):
    with pytest.raises(SceneError) as err:
        parse_scene(scene_dict(obstacles=[obstacle]))
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_nlp_with_obstacles_is_refused_by_name_and_newton_is_the_default():
    data = scene_dict(obstacles=[{"kind": "half-space", "point": [0, 0, -1],
                                  "normal": [0, 0, 1]}])
    data.pop("cases")
    data["targets"] = [{"tip": [0.3, 0.0, -0.2]}]
    data["inverse"] = {"actuated_nodes": [9], "max_moment": 0.1, "method": "nlp"}
    with pytest.raises(SceneError, match=r"^inverse.method: 'nlp' does not handle"):
        parse_scene(data)
    # From Python: the problem refuses nlp among obstacles when it is built, not at its
    # first solve; the default method (newton) solves among them.
    data["inverse"].pop("method")
    problem = inverse_problem(parse_scene(data))
    assert problem.settings.method == "newton"
    with pytest.raises(ValueError, match=r"^settings.method: 'nlp' does not handle"):
        dataclasses.replace(problem, settings=InverseSettings(method="nlp"))


def test_a_study_sweeps_an_obstacles_position():
    """study.obstacle_shift moves every obstacle's placing points by the swept vector;
    a value that is not three numbers is refused by name."""
    from ancf_opt.study.plan import design_scene
    base = scene_dict(obstacles=[{"kind": "capsule", "start": [0.1, -0.1, 0.2],
                                  "end": [0.1, 0.1, 0.2], "radius": 0.02},
                                 {"kind": "sphere", "centre": [0.2, 0.0, 0.3], "radius": 0.05}])
    moved = parse_scene(design_scene(base, {"obstacle_shift": [0.05, 0.0, -0.01]})).obstacles
    assert moved[0].start == pytest.approx((0.15, -0.1, 0.19))
    assert moved[0].end == pytest.approx((0.15, 0.1, 0.19))
    assert moved[1].centre == pytest.approx((0.25, 0.0, 0.29))
    with pytest.raises(SceneError, match=r"^study.obstacle_shift: expected lists of three"):
        design_scene(base, {"obstacle_shift": [0.05, 0.0]})


def test_the_planar_element_with_obstacles_is_refused_by_name():
    """solver.element = "planar" was ignored among obstacles (solved in 3D although the
    docs promise an error where the planar element cannot hold the scene)."""
    raw = tomllib.loads((ROOT / "problems" / "contact_wall.toml").read_text())
    raw.setdefault("solver", {})["element"] = "planar"
    with pytest.raises(SceneError, match=r"^solver\.element: \"planar\" cannot hold "
                                         r"\[\[obstacles\]\]"):
        parse_scene(raw)
    raw["solver"]["element"] = "auto"
    assert parse_scene(raw).obstacles


@pytest.mark.parametrize("make, kind, message", [
    (lambda: Sphere((0.1, 0.0), 0.05), ValueError, "centre: must be 3 numbers"),
    (lambda: Sphere((0.1, 0.0, 0.0), -0.05), ValueError, "radius: must be a length > 0"),
    (lambda: Sphere((np.nan, 0.0, 0.0), 0.05), ValueError, "centre: must be finite"),
    (lambda: Sphere((0.1, 0.0, 0.0), np.nan), ValueError, "radius: must be finite"),
    (lambda: Sphere((0.1, 0.0, 0.0), "5 cm"), TypeError, "radius: must be numbers"),
    (lambda: Capsule((0, 0, 0), (0, 0, 1), 0.0), ValueError, "radius: must be a length > 0"),
    (lambda: Box((0, 0, 0), (0.1, -0.1, 0.1)), ValueError, r"size\[1\]: must be a length"),
    (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), ((1, 0, 0), (1, 0, 0), (0, 0, 1))), ValueError,
     "rotation: the box's axes must be orthonormal"),
    (lambda: HalfSpace((0, 0, 0), (0, 0, 0)), ValueError, "normal: must not be zero"),
], ids=["centre of two", "negative radius", "NaN centre", "NaN radius", "radius string",
        "capsule radius 0", "negative size", "skew box", "zero normal"])
def test_an_obstacle_made_wrong_in_python_is_refused_by_name(make, kind, message):
    """Issue 34's API attacks: each was solved silently or failed deep in the solve."""
    with pytest.raises(kind, match=message):
        make()


def test_a_half_space_normal_of_any_length_names_only_its_direction():
    """A normal of length 2 doubled every gap and moved the equilibrium (issue 34)."""
    unit, long = HalfSpace((0, 0, -0.05), (0, 0, 1)), HalfSpace((0, 0, -0.05), (0, 0, 2))
    points = np.array([[0.1, 0.0, 0.0], [0.2, 0.1, -0.02]])
    assert np.array_equal(unit.distance(points).value, long.distance(points).value)


def test_a_contact_solver_given_the_wrong_arguments_names_them():
    scene = tip_force_scene(4, 0.1)
    model = build_model(scene)
    ball = Sphere((0.2, 0.0, -0.1), 0.02)
    for obstacles in ({"ball": ball}, "ball", None, (ball, "post")):
        with pytest.raises(TypeError, match="obstacles: expected a"):
            ContactSolver(model, scene.solver, obstacles)
    with pytest.raises(TypeError, match="settings: expected a ForwardSettings, got NoneType"):
        ContactSolver(model, None, (ball,))
    with pytest.raises(TypeError, match="model: expected a BeamModel, got NoneType"):
        ContactSolver(None, scene.solver, (ball,))
    # A disc beyond the robot and an obstacle through it were solved as unconverged.
    with pytest.raises(ValueError, match=r"discs\[0\]: \(arc position in \(0, L = 0\.4\] m"):
        ContactSolver(model, scene.solver, (ball,), discs=((0.5, 0.01),))
    with pytest.raises(ValueError, match="obstacles: 'through' cuts 0.03 m into the straight "
                                         "reference robot"):
        ContactSolver(model, scene.solver, (Sphere((0.2, 0.0, 0.0), 0.02, "through"),))
