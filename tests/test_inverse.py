"""Inverse statics: recovered moments, bounds, unreachable targets, the ISM baseline, and
the inverse scene (Sections 5 and 6.3)."""
import copy
import math
import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.cli.commands import main
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.inverse import ActuatorBounds, InverseSolver
from ancf_opt.inverse.equilibria import Equilibrium
from ancf_opt.inverse.reduced import ReducedObjective
from ancf_opt.scene import (SceneError, build_model, inverse_problem, load_cases, parse_scene,
                            target_shapes)
from ancf_opt.targets.shape import TargetShape, TipTarget, target_shape

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "inverse_trajectory.toml"
DATA = tomllib.loads(PROBLEM.read_text())
HANGING = np.array(DATA["base"]["rotation"])
L = DATA["geometry"]["length"]


def inverse_scene(**inverse):
    data = copy.deepcopy(DATA)
    data["inverse"].update(inverse)
    return parse_scene(data)


@pytest.fixture(scope="module")
def solver():
    return InverseSolver(inverse_problem(inverse_scene()))


def shape_for(tip):
    return target_shape(TipTarget(tuple(tip)), np.zeros(3), HANGING, L, np.linspace(0, L, 17))


def reachable_targets(solver, seed, count, fraction=0.8):
    """Targets made by forward-solving random moments inside ``fraction`` x the bounds."""
    problem = solver.problem
    rng = np.random.default_rng(seed)
    upper = np.array(problem.actuation.upper)
    out = []
    for k in range(count):
        moments = rng.uniform(-fraction * upper, fraction * upper)
        forward = solver.forward.solve(problem.loads(moments))
        assert forward.converged
        out.append(shape_for(forward.nodal_coordinates[-12:-9]))
    return out


def assert_reached_within_bounds(result, problem):
    assert result.reached and result.outcome == "reached", result.status
    assert result.tip_error_L <= 1e-5
    assert np.all(result.actuation >= np.array(problem.actuation.lower))
    assert np.all(result.actuation <= np.array(problem.actuation.upper))
    # the reported error is the forward solve's, not an optimizer's own variables
    assert result.forward.converged
    assert np.allclose(result.tip, result.forward.nodal_coordinates[-12:-9])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_reachable_targets_are_reached_cold_and_warm(solver, seed):
    targets = reachable_targets(solver, seed, 5)
    previous = None
    for target in targets:
        cold = solver.solve(target)
        assert_reached_within_bounds(cold, solver.problem)
        warm = solver.solve(target, previous)
        assert_reached_within_bounds(warm, solver.problem)
        previous = warm


def test_a_warm_target_reuses_the_previous_results_sensitivity(monkeypatch):
    """dp/dm at the previous result was computed at the end of its solve; the next target
    starts there and must not compute it again."""
    solver = InverseSolver(inverse_problem(inverse_scene(method="reduced")))
    first, second = reachable_targets(solver, 5, 2)
    previous = solver.solve(first)
    assert previous.reached
    at = []
    original = solver.forward.load_sensitivity
    monkeypatch.setattr(solver.forward, "load_sensitivity",
                        lambda result, directions: at.append(result) or original(result,
                                                                                 directions))
    warm = solver.solve(second, previous)
    assert warm.reached and at
    assert all(result is not previous.forward for result in at)


def test_the_outcome_does_not_flip_with_round_off(solver):
    target = reachable_targets(solver, 4, 1)[0]
    reference = solver.solve(target)
    assert reference.reached
    for shift in (1e-12, -1e-12, 1e-9, -1e-9):
        e = target.nodal_coordinates.copy()
        e[-12] += shift                       # the tip's x [m]
        result = solver.solve(TargetShape(target.name, target.control_points, None, e, L))
        assert result.outcome == reference.outcome
        assert np.allclose(result.actuation, reference.actuation, atol=1e-6)


def objective_value(problem, target, result, weights):
    objective = ReducedObjective(problem, target.nodal_coordinates, weights)
    r = objective.residuals(Equilibrium(result.actuation, result.forward))
    return float(r @ r)


def test_reduced_and_full_space_methods_agree(solver):
    """The reduced solution is a KKT point of the full-space NLP: IPOPT started there
    stays, to the regularization's effect (after refinement the objective changes by
    only ~1e-9 (dm / m_scale)^2 along the moments that do not move the tip, so the
    moments are fixed to ~1e-3 of the bound, the objective to 1e-6 relative); from
    their own cold starts the reduced method never ends at a worse objective."""
    problem = solver.problem
    weights = problem.settings.weights.regularization_scaled(problem.settings.refine_factor)
    for target in reachable_targets(solver, 5, 3):
        reduced = solver.solve(target)
        assert_reached_within_bounds(reduced, problem)
        confirmed = solver.solve(target, previous=reduced, method="nlp")
        assert_reached_within_bounds(confirmed, problem)
        assert np.allclose(confirmed.actuation, reduced.actuation, atol=1e-3 * 0.1)
        assert objective_value(problem, target, confirmed, weights) == pytest.approx(
            objective_value(problem, target, reduced, weights), rel=1e-6)
        cold_nlp = solver.solve(target, method="nlp")
        assert_reached_within_bounds(cold_nlp, problem)
        assert objective_value(problem, target, reduced, weights) <= \
            objective_value(problem, target, cold_nlp, weights) * (1 + 1e-6)


def test_an_unreachable_target_is_reported_with_the_true_closest_tip():
    solver = InverseSolver(inverse_problem(inverse_scene(max_moment=0.01)))
    target = shape_for(DATA["targets"][-1]["tip"])
    result = solver.solve(target)
    assert result.outcome == "unreachable" and not result.reached
    assert "unreachable within the bounds: closest tip" in result.status
    assert result.active_bounds and result.bounds_respected
    assert result.forward.converged and result.tip_error_L > 1e-2
    assert np.all(np.abs(result.actuation) <= 0.01)
    # no forward solve of moments inside the bounds comes closer than the reported tip
    problem = solver.problem
    rng = np.random.default_rng(7)
    samples = [rng.uniform(-0.01, 0.01, 8) for _ in range(60)]
    samples += [np.full(8, 0.01), np.full(8, -0.01), np.zeros(8)]
    samples += [np.sign(rng.standard_normal(8)) * 0.01 for _ in range(20)]
    for moments in samples:
        forward = solver.forward.solve(problem.loads(moments))
        distance = np.linalg.norm(forward.nodal_coordinates[-12:-9] - target.nodal_coordinates[-12:-9])
        assert distance / L >= result.tip_error_L - 1e-9


def test_a_target_on_the_axis_short_of_L_is_reached_by_an_s_bend(solver):
    """The tip-target rule has no curve for a tip on the robot's axis short of L, and
    the straight robot is a stationary point of the closest-point problem there (a
    saddle: bending either way shortens the robot's reach along its axis), which was
    called unreachable (issue 34). The tip alone is the target: an S-bend reaches it,
    within the bounds, checked by a fresh forward solve from the straight robot."""
    target = shape_for([0.0, 0.0, 0.38889])
    assert not target.shaped and "axis" in target.no_shape
    result = solver.solve(target)
    problem = solver.problem
    assert_reached_within_bounds(result, problem)
    assert result.status.startswith("the tip alone (no target shape")
    assert result.actuation.min() < -0.01 and result.actuation.max() > 0.01   # an S-bend
    fresh = solver.forward.solve(problem.loads(result.actuation))
    assert fresh.converged
    assert np.linalg.norm(problem.tip(fresh.nodal_coordinates) - [0.0, 0.0, 0.38889]) \
        <= 1e-5 * L


def test_a_saddle_is_no_closest_point_certificate(solver):
    """A tip on the axis farther in than any S-bend within the bounds reaches: the
    straight robot is stationary but a saddle; the closest point past it is the
    certificate, at least as near as forward solves at random and corner moments."""
    target = shape_for([0.0, 0.0, 0.35])
    result = solver.solve(target)
    assert result.outcome == "unreachable" and "saddle point" in result.status
    assert result.tip_error_L < 0.125 - 1e-3   # nearer than the straight robot's tip
    problem = solver.problem
    rng = np.random.default_rng(11)
    samples = [rng.uniform(-0.1, 0.1, 8) for _ in range(30)]
    samples += [np.sign(rng.standard_normal(8)) * 0.1 for _ in range(30)]
    for moments in samples:
        forward = solver.forward.solve(problem.loads(moments))
        distance = np.linalg.norm(problem.tip(forward.nodal_coordinates) - [0, 0, 0.35])
        assert distance / L >= result.tip_error_L - 1e-9


def test_the_ism_says_a_tip_alone_gives_it_nothing_to_solve(solver):
    result = solver.solve(shape_for([0.0, 0.0, 0.38889]), method="ism")
    assert result.outcome == "failed" and "no target shape for the least squares" \
        in result.status


def test_a_solver_that_stops_early_says_failed_not_unreachable():
    solver = InverseSolver(inverse_problem(inverse_scene(max_iterations=1, retry_cold=False)))
    result = solver.solve(shape_for(DATA["targets"][-1]["tip"]))
    assert result.outcome == "failed" and "unreachable" not in result.status
    # The reason first, in words: never a scipy termination string.
    assert result.status.startswith("failed: ") and "termination" not in result.status


def test_bounds_are_solve_time_data(solver):
    """Tighter bounds at solve time give the same answer as a solver built with them."""
    target = shape_for(DATA["targets"][-1]["tip"])
    tight = solver.solve(target, bounds=ActuatorBounds.symmetric(0.01, 8))
    built = InverseSolver(inverse_problem(inverse_scene(max_moment=0.01))).solve(target)
    assert tight.outcome == built.outcome == "unreachable"
    assert abs(tight.tip_error_L - built.tip_error_L) < 1e-6
    assert np.all(np.abs(tight.actuation) <= 0.01)


@pytest.mark.parametrize("call, message", [
    (lambda s, t: s.solve(t, method="bogus"), r"method: choose newton, reduced, nlp, ism"),
    (lambda s, t: s.solve(TargetShape("coarse", t.control_points, None,
                                      t.nodal_coordinates[:-12], L)),
     r"nodal_coordinates must be 204 real numbers \(this mesh\)"),
    (lambda s, t: s.solve(TargetShape("complex", t.control_points, None,
                                      t.nodal_coordinates * (1 + 1j), L)),
     r"must be 204 real numbers"),
    (lambda s, t: s.solve(t, bounds=ActuatorBounds.symmetric(0.1, 3)), r"bounds: need 8"),
])
def test_bad_solve_arguments_are_named(solver, call, message):
    target = shape_for(DATA["targets"][0]["tip"])
    with pytest.raises(ValueError, match=message):
        call(solver, target)


def test_the_python_apis_misuses_name_the_argument(solver):
    """Issue 34's API attacks: an AttributeError, a float() error or an IndexError deep
    in the code, now a TypeError or ValueError naming the argument."""
    problem = solver.problem
    with pytest.raises(TypeError, match="problem: expected an InverseProblem, got NoneType"):
        InverseSolver(None)
    with pytest.raises(TypeError, match="settings: expected a ForwardSettings, got dict"):
        ForwardSolver(problem.model, settings={"max_iterations": 5})
    with pytest.raises(TypeError, match="bounds: lower must be numbers"):
        ActuatorBounds(("-0.1",) * 8, (0.1,) * 8)
    with pytest.raises(ValueError, match="base: must be 3 numbers"):
        target_shape(TipTarget((0.1, 0.0, 0.3)), np.zeros(2), HANGING, L,
                     np.linspace(0, L, 17))
    with pytest.raises(ValueError, match="loads"):
        solver.forward.solve(np.zeros(3))


def test_the_nlp_warm_start_is_an_equilibrium():
    """#2 warm-started from #1: the feasible start keeps IPOPT from the large first-step
    constraint violation that cost 117 iterations."""
    scene = inverse_scene(method="nlp")
    solver = InverseSolver(inverse_problem(scene))
    first, second = target_shapes(scene)[:2]
    one = solver.solve(first)
    two = solver.solve(second, one)
    assert one.reached and two.reached
    assert two.iterations < 60


def test_the_paper_ism_reproduces_a_target_the_actuators_can_produce(solver):
    """A target shape that is an equilibrium of the 3D element under actuated moments:
    the least-squares ISM (Eq. 67, on the 3D element's forces) recovers those moments and
    the forward check lands on the tip. (An equilibrium of the planar element, embedded,
    misses the 3D element's director deflection O(M / penalty), so its moments come back
    to 1.1e-6 of the largest, and the tip to 3e-7 L.)"""
    problem = solver.problem
    moments = np.linspace(0.01, 0.04, problem.actuation.count)
    spatial = ForwardSolver(problem.model, dataclasses.replace(problem.forward, element="spatial"))
    forward = spatial.solve(problem.loads(moments))
    e = forward.nodal_coordinates
    target = TargetShape("producible", np.zeros((4, 3)), None, e, L)
    result = solver.solve(target, method="ism")
    assert np.allclose(result.actuation, moments, rtol=1e-6, atol=1e-9)
    assert result.reached and result.tip_error_L <= 1e-8


def test_trajectory_targets_3_to_9_lie_equally_spaced_on_the_circle_through_1_2_10():
    tips = np.array([t["tip"] for t in DATA["targets"]])[:, [0, 2]]
    a, b, c = tips[0], tips[1], tips[-1]
    m = 2 * np.array([b - a, c - a])
    centre = np.linalg.solve(m, [b @ b - a @ a, c @ c - a @ a])
    radius = np.linalg.norm(a - centre)
    assert np.allclose(np.linalg.norm(tips[2:9] - centre, axis=1), radius, atol=2e-6)
    angles = np.unwrap(np.arctan2(tips[:, 1] - centre[1], tips[:, 0] - centre[0]))
    expected = np.linspace(angles[0], angles[-1], 10)
    assert np.allclose(angles[2:9], expected[2:9], atol=1e-5)
    assert abs(angles[1] - expected[1]) * radius < 3.1e-4   # the paper's #2, kept exactly


def test_planar_restriction_gives_the_3d_answer():
    data = copy.deepcopy(DATA)
    del data["inverse"], data["targets"]
    data["loads"] = [{"kind": "moment", "node": 8, "direction": [0, 1, 0], "magnitude": 0.03},
                     {"kind": "moment", "node": "tip", "direction": [0, 1, 0],
                      "magnitude": 0.02}]
    tips = []
    for planar in ("auto", False):
        data["mesh"]["planar"] = planar
        scene = parse_scene(data)
        model = build_model(scene)
        tips.append(ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
                    .nodal_coordinates[-12:-9])
        # 7 of 12 per free node when planar, and the clamp's axial stretch
        assert model.n_free == (113 if planar == "auto" else 193)
    assert np.allclose(tips[0], tips[1], atol=1e-10)


@pytest.mark.parametrize("change, message", [
    ({"actuated_nodes": [1, 2]}, r"inverse.actuated_nodes: node 1 is not a free node"),
    ({"actuated_nodes": [2, 40]}, r"node 40 is not a free node"),
    ({"lower": -0.1}, r"inverse.max_moment: give either max_moment or lower/upper"),
    ({"max_moment": -1.0}, r"inverse.max_moment: must be > 0"),
    ({"formulation": "magic"}, r"inverse.formulation: unknown .magic.; choose one of equality, penalty"),
    ({"method": "bogus"}, r"inverse.method: unknown .bogus.; choose one of newton, reduced, nlp, ism"),
    ({"colour": 1}, r"inverse.colour: unknown key"),
])
def test_bad_inverse_tables_are_rejected(change, message):
    with pytest.raises(SceneError, match=message):
        inverse_scene(**change)


def test_a_bound_on_one_side_leaves_the_other_without_one():
    """inverse.lower alone: the upper side has its documented default, no bound (it was
    refused as "inverse.upper: must be finite, got inf"), and the inverse reaches a
    target with every moment above the lower bound."""
    data = copy.deepcopy(DATA)
    del data["inverse"]["max_moment"]
    data["inverse"]["lower"] = -0.01
    scene = parse_scene(data)
    assert scene.inverse.lower == (-0.01,) * 8 and scene.inverse.upper == (math.inf,) * 8
    result = InverseSolver(inverse_problem(scene)).solve(target_shapes(scene)[0])
    assert result.reached and np.all(result.actuation >= -0.01)


def test_an_inverse_scene_needs_targets():
    data = copy.deepcopy(DATA)
    del data["targets"]
    data["loads"] = [{"kind": "gravity", "direction": [0, 0, 1], "magnitude": 9.81}]
    with pytest.raises(SceneError, match="inverse: needs \\[\\[targets\\]\\]"):
        parse_scene(data)


def test_cli_inverse_writes_moments_errors_and_plots(tmp_path, capsys):
    text = PROBLEM.read_text()
    text = text[:text.index('[[targets]]\nname = "#4"')]   # targets #1..#3
    scene = tmp_path / "three.toml"
    scene.write_text(text.replace("compare_ism = true", "compare_ism = false"))
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out)]) == 0
    document = json.loads((out / "result.json").read_text())
    assert document["kind"] == "inverse" and document["all_reached"]
    records = document["methods"]["newton"]
    assert [r["name"] for r in records] == ["#1", "#2", "#3"]
    for record in records:
        assert record["reached"] and record["tip_error_L"] <= 1e-4
        assert len(record["moments"]) == 8
    for name in ("inverse_shapes.png", "inverse_moments.png", "inverse_tip_error.png"):
        assert (out / name).stat().st_size > 0
    assert "3/3" in capsys.readouterr().out
    from PIL import Image
    with Image.open(out / "trajectory.gif") as animation:   # one frame per target
        assert animation.n_frames == 3


def test_the_papers_baseline_is_named_as_the_baseline_on_the_console(tmp_path, capsys):
    """The main job compares the paper's ISM, which misses the trajectory's targets by
    about L: the console says it is the baseline before its lines, and its misses are
    "missed by the baseline", not FAILED lines of the toolkit's answer."""
    text = PROBLEM.read_text()
    scene = tmp_path / "two.toml"
    scene.write_text(text[:text.index('[[targets]]\nname = "#3"')])   # targets #1, #2
    assert main(["solve", str(scene), "--out", str(tmp_path / "out"), "--no-plot"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = [k for k, line in enumerate(lines) if "the paper's inverse method" in line]
    ism = [k for k, line in enumerate(lines) if line.lstrip().startswith("ism ")]
    assert header and ism and header[0] < ism[0]
    assert all("FAILED" not in lines[k] for k in ism)
    assert any("missed by the baseline" in lines[k] for k in ism)


def test_each_actuated_node_may_have_its_own_axis():
    """inverse.axis as a list: one axis per node (issue 12); an axis out of the plane of
    motion turns the planar restriction off and bends the robot out of that plane."""
    data = copy.deepcopy(DATA)
    data["inverse"].update(actuated_nodes=[8, 16], axis=[[0, 1, 0], [0, 0, 1]],
                           compare_ism=False)
    scene = parse_scene(data)
    problem = inverse_problem(scene)
    rotation = np.array(scene.base_rotation)
    assert np.allclose(problem.actuation.axes, [rotation[:, 1], rotation[:, 2]])
    assert problem.model.n_free == 193     # all 12 per free node and the clamp stretch: not planar
    forward = ForwardSolver(problem.model, scene.solver)
    in_plane = forward.solve(problem.loads(np.array([0.02, 0.0])))
    out_of_plane = forward.solve(problem.loads(np.array([0.0, 0.02])))
    assert abs(in_plane.nodal_coordinates[-11]) < 1e-9          # tip y stays 0
    assert abs(out_of_plane.nodal_coordinates[-11]) > 1e-3      # body z moment: tip y moves
    with pytest.raises(SceneError, match=r"inverse.axis: give one axis for all nodes or one "
                                         r"per actuated node \(2\), got 3"):
        bad = copy.deepcopy(data)
        bad["inverse"]["axis"] = [[0, 1, 0]] * 3
        parse_scene(bad)
