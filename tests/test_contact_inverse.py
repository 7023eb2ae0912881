"""Inverse statics among obstacles (issue 25): tip targets that the tendon robot reaches
only while leaning on a post, on the contact solver's equilibria."""
import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import first_and_rest
from ancf_opt.contact import contact_of
from ancf_opt.inverse import InverseSolver
from ancf_opt.scene import inverse_problem, parse_scene, target_shapes
from ancf_opt.targets.shape import TipTarget, target_shape

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reach():
    """(scene, solver) of problems/contact_reach.toml: the tendon robot and the post."""
    raw = tomllib.loads((ROOT / "problems" / "contact_reach.toml").read_text())
    scene = parse_scene(raw, "contact_reach")
    return scene, InverseSolver(inverse_problem(scene))


def shape_for(scene, tip):
    return target_shape(TipTarget(tuple(tip)), np.array(scene.base_position),
                        np.array(scene.base_rotation), scene.length, scene.node_arc_positions)


def test_the_shipped_targets_behind_the_post_are_reached(reach):
    """The trajectory of problems/contact_reach.toml, warm-started target by target:
    every target within 1e-5 L, the robot clear of the post and the tensions within
    their bounds. (It reaches them around the post without touching it: six cables for
    three tip coordinates leave room; the targets that make it lean are the next
    test's.)"""
    scene, solver = reach
    previous = None
    for shape in target_shapes(scene):
        result = solver.solve(shape, previous=previous)
        contact = contact_of(result.forward)
        assert result.reached and result.tip_error_L <= 1e-5, result.status
        assert contact.smallest_gap >= -scene.solver.gap_tolerance * scene.length
        assert result.bounds_respected
        previous = result


def test_the_shipped_targets_that_lean_on_the_post_are_reached_pressed_on_it():
    """problems/contact_lean.toml, warm target by target as `ancf-opt solve` runs it:
    every target within 1e-5 L, the answer pressed on the post (a contact force of at
    least 0.1 N; measured 0.76, 0.39, 0.18 N), every gap above -gap_tolerance L and the
    tensions within their bounds."""
    raw = tomllib.loads((ROOT / "problems" / "contact_lean.toml").read_text())
    scene = parse_scene(raw, "contact_lean")
    solver = InverseSolver(inverse_problem(scene))
    previous = None
    for shape in target_shapes(scene):
        result = solver.solve(shape, previous=previous)
        contact = contact_of(result.forward)
        assert result.reached and result.tip_error_L <= 1e-5, result.status
        assert contact.forces.max() >= 0.1
        assert contact.smallest_gap >= -scene.solver.gap_tolerance * scene.length
        assert result.bounds_respected
        previous = result


@first_and_rest(2)
def test_targets_from_random_tensions_with_contact_are_reached(reach, part):
    """Targets made by forward-solving random tensions (half the cables slack) that
    press the robot on the post, solved cold: every one reached within 1e-5 L with every
    gap above -gap_tolerance L and the tensions within their bounds. (Where the robot
    crosses the post the contact rolls along an element; with the fixed candidates'
    linearization in the derivatives 6 of 8 were reached, with the rolling contact's
    all.)"""
    scene, solver = reach
    problem = solver.problem
    rng = np.random.default_rng(0)
    upper = problem.actuation.bounds.arrays[1]
    made_all = []
    for _ in range(8):   # the draws in one order, whichever part is solved
        while True:
            tensions = rng.uniform(0, 0.6 * upper) * (rng.uniform(size=upper.size) < 0.5)
            made = solver.forward.solve(problem.loads(tensions))
            if made.converged and contact_of(made).active.any():
                break
        made_all.append(made)
    for made in made_all[part]:
        result = solver.solve(shape_for(scene, problem.tip(made.nodal_coordinates)))
        assert result.reached and result.tip_error_L <= 1e-5, result.status
        assert contact_of(result.forward).smallest_gap \
            >= -scene.solver.gap_tolerance * scene.length
        assert result.bounds_respected


WALL = {"kind": "half-space", "name": "wall", "point": [0.03, 0.0, 0.0],
        "normal": [-1.0, 0.0, 0.0]}


@pytest.mark.parametrize("obstacle, tensions, closest_x", [
    # A wall at X = 0.03 m; 40 N on cable A1 bends the tip 0.059 m beyond the axis.
    (WALL, [40.0, 0, 0, 0, 0, 0], 0.03),
    # The shipped post (axis X = 0.07 m, radius 15 mm); A1 and B2 bend the robot into an
    # S whose tip ends 15 mm before the post's axis.
    (None, [89.1, 0, 0, 0, 39.7, 0], 0.07 - 0.015),
], ids=["wall", "post"])
def test_a_target_inside_an_obstacle_is_unreachable_with_the_closest_tip_outside(
        obstacle, tensions, closest_x):
    """The tendon robot of problems/contact_reach.toml, and a tip target it reaches
    without obstacles but that lies inside the obstacle: unreachable, the closest tip
    outside the obstacle and where geometry puts it, the target moved in X onto the
    surface the centre line can reach (the obstacle's face minus the robot's radius),
    the robot leaning there."""
    raw = tomllib.loads((ROOT / "problems" / "contact_reach.toml").read_text())
    post = raw.pop("obstacles")
    problem = inverse_problem(parse_scene(raw, "no obstacle"))
    made = InverseSolver(problem).forward.solve(problem.loads(np.array(tensions)))
    target = problem.tip(made.nodal_coordinates)
    raw["obstacles"] = [obstacle] if obstacle else post
    scene = parse_scene(raw, "obstacle")
    radius = raw["geometry"]["outer_diameter"] / 2
    assert target[0] > closest_x - radius and abs(target[1]) < 1e-12
    result = InverseSolver(inverse_problem(scene)).solve(shape_for(scene, target))
    assert result.outcome == "unreachable", result.status
    assert contact_of(result.forward).smallest_gap \
        >= -scene.solver.gap_tolerance * scene.length
    closest = np.array([closest_x - radius, target[1], target[2]])
    assert np.linalg.norm(result.tip - closest) <= 1e-5 * scene.length
    assert result.bounds_respected


def test_the_leaning_answers_turn_with_the_robot_and_its_post():
    """problems/contact_lean.toml turned by 30 deg about the robot's axis (structure Z:
    the base, the post and the targets turned; gravity along the axis): the same
    tensions to 1e-6 N and the turned tips and contact forces, each target solved cold
    (a warm start would carry the unturned path's round-off)."""
    raw = tomllib.loads((ROOT / "problems" / "contact_lean.toml").read_text())
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    turned = copy.deepcopy(raw)
    turned["base"]["rotation"] = (turn @ np.array(raw["base"]["rotation"])).tolist()
    for key in ("start", "end"):
        turned["obstacles"][0][key] = (turn @ np.array(raw["obstacles"][0][key])).tolist()
    for target in turned["targets"]:
        target["tip"] = (turn @ np.array(target["tip"])).tolist()
    answers = []
    for data in (raw, turned):
        scene = parse_scene(data, "contact_lean")
        solver = InverseSolver(inverse_problem(scene))
        answers.append([solver.solve(shape) for shape in target_shapes(scene)])
    for plain, rotated in zip(*answers):
        assert plain.reached and rotated.reached, (plain.status, rotated.status)
        assert np.max(np.abs(plain.actuation - rotated.actuation)) <= 1e-6
        assert np.linalg.norm(turn @ plain.tip - rotated.tip) <= 1e-9
        assert contact_of(rotated.forward).resultant == pytest.approx(
            turn @ contact_of(plain.forward).resultant, abs=1e-6)


def test_a_target_in_a_discs_reach_of_a_ball_is_unreachable_with_its_closest_tip():
    """problems/contact_study.toml's robot with a spacer disc of radius 15 mm at its tip
    and a target 40 mm from the ball's centre, on the side facing the robot: within the
    disc's radius of the ball's surface (issue 34: such targets ended failed with a
    scipy termination string). Unreachable, the closest tip outside the ball by at least
    the backbone's radius, every gap closed to the tolerance, and no forward solve at
    random or corner moments within the bounds comes nearer."""
    raw = tomllib.loads((ROOT / "problems" / "contact_study.toml").read_text())
    raw.pop("study")
    raw["discs"] = {"at": [0.4], "radius": 0.015}
    scene = parse_scene(raw, "disc beside the ball")
    solver = InverseSolver(inverse_problem(scene))
    centre, target = np.array([0.12, 0.0, 0.30]), np.array([0.08, 0.0, 0.30])
    result = solver.solve(shape_for(scene, target))
    assert result.outcome == "unreachable", result.status
    assert np.linalg.norm(result.tip - centre) >= 0.03 + 0.005
    assert contact_of(result.forward).smallest_gap \
        >= -scene.solver.gap_tolerance * scene.length
    problem = solver.problem
    lower, upper = problem.actuation.bounds.arrays
    rng = np.random.default_rng(5)
    for k in range(24):
        moments = rng.uniform(lower, upper) if k % 2 else \
            np.where(rng.uniform(size=lower.size) < 0.5, lower, upper)
        forward = solver.forward.solve(problem.loads(moments))
        if forward.converged:
            distance = np.linalg.norm(problem.tip(forward.nodal_coordinates) - target)
            assert distance / scene.length >= result.tip_error_L - 1e-9
