"""Inverse statics: recovered moments, bounds, unreachable targets, the ISM baseline, and
the inverse scene (Sections 5 and 6.3)."""
import copy
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.cli import main
from ancf_opt.forward import ForwardSolver
from ancf_opt.inverse import InverseSolver
from ancf_opt.scene import SceneError, build_model, inverse_problem, load_cases, parse_scene
from ancf_opt.target import TargetShape, TipTarget, target_shape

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


def test_random_reachable_targets_are_recovered_within_bounds(solver):
    """Targets made by forward-solving random moments inside the bounds."""
    problem = solver.problem
    rng = np.random.default_rng(1)
    for _ in range(3):
        moments = rng.uniform(-0.05, 0.05, problem.actuation.count)
        forward = solver.forward.solve(problem.loads(moments))
        assert forward.converged
        result = solver.solve(shape_for(forward.nodal_coordinates[-12:-9]))
        assert result.reached, result.status
        assert result.tip_error_L <= 1e-5
        assert np.all(result.moments >= np.array(problem.actuation.lower) - 1e-12)
        assert np.all(result.moments <= np.array(problem.actuation.upper) + 1e-12)
        # the reported error is the forward check's, not the NLP's
        assert np.allclose(result.tip, result.forward.nodal_coordinates[-12:-9])


def test_a_target_outside_the_reachable_set_is_reported_not_faked():
    solver = InverseSolver(inverse_problem(inverse_scene(max_moment=0.01)))
    result = solver.solve(shape_for(DATA["targets"][-1]["tip"]))
    assert not result.reached
    assert "target not reached" in result.status and "bounds active at nodes" in result.status
    assert result.active_bounds and result.bounds_respected
    assert result.forward.converged and result.tip_error_L > 1e-2
    assert np.all(np.abs(result.moments) <= 0.01 + 1e-12)


def test_the_paper_ism_reproduces_a_target_the_actuators_can_produce(solver):
    """A target shape that is an equilibrium under actuated moments: the least-squares
    ISM (Eq. 67) recovers those moments and the forward check lands on the tip."""
    problem = solver.problem
    moments = np.linspace(0.01, 0.04, problem.actuation.count)
    forward = solver.forward.solve(problem.loads(moments))
    e = forward.nodal_coordinates
    target = TargetShape("producible", np.zeros((4, 3)), None, e, L)
    result = solver.solve(target, method="ism")
    assert np.allclose(result.moments, moments, rtol=1e-6, atol=1e-9)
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
        assert model.n_free == (112 if planar == "auto" else 192)
    assert np.allclose(tips[0], tips[1], atol=1e-10)


@pytest.mark.parametrize("change, message", [
    ({"actuated_nodes": [1, 2]}, r"inverse.actuated_nodes: node 1 is not a free node"),
    ({"actuated_nodes": [2, 40]}, r"node 40 is not a free node"),
    ({"lower": -0.1}, r"inverse.max_moment: give either max_moment or lower/upper"),
    ({"max_moment": -1.0}, r"inverse.max_moment: must be > 0"),
    ({"formulation": "magic"}, r"inverse.formulation: choose equality or penalty"),
    ({"colour": 1}, r"inverse.colour: unknown key"),
])
def test_bad_inverse_tables_are_rejected(change, message):
    with pytest.raises(SceneError, match=message):
        inverse_scene(**change)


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
    records = document["methods"]["nlp"]
    assert [r["name"] for r in records] == ["#1", "#2", "#3"]
    for record in records:
        assert record["reached"] and record["tip_error_L"] <= 1e-4
        assert len(record["moments"]) == 8
    for name in ("inverse_shapes.png", "inverse_moments.png", "inverse_tip_error.png"):
        assert (out / name).stat().st_size > 0
    assert "3/3" in capsys.readouterr().out
