"""Tendon friction at the guides (issue 37): the capstan law in closed form, mu = 0 as the
frictionless cable, no loss on a straight robot, the turned robot, the hysteresis of a
pull-release path, the step's exact Jacobian, and the scene keys."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ancf_opt.friction import FrictionSteps
from ancf_opt.loads import PieceTensions
from ancf_opt.loads.cable import piece_count
from ancf_opt.scene import SceneError, build_model, load_cases
from ancf_opt.scene.read import parse_scene
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.statics.length_control import LengthCommand, solve_by_length
from ancf_opt.validation.subsegment import rao_scene

MU, EA = 0.2, 2000.0
PULL = (0.25, 0.5, 0.75, 1.0, 0.75, 0.5, 0.25)
"""The shipped scene's path (problems/tendon_friction.toml): x (4 N, 2 N)."""


def robot(turn: float = 0.0, friction: float = MU, elements: int = 40) -> dict:
    """The benchmark robot with its two tendons (4 N and 2 N at pull 1) and friction."""
    data = rao_scene(elements, 20, turn)
    data["cables"] = [dict(c, friction=friction, stiffness=EA) for c in data["cables"]]
    return data


def solver_of(data: dict, extra=()):
    scene = parse_scene(data)
    model = build_model(scene, extra)
    return scene, model, ForwardSolver(model, scene.solver)


def walk(steps: FrictionSteps, model, fractions=PULL, peaks=(4.0, 2.0)):
    """Each fraction's step from the last one's state: the steps, in order."""
    out, states, forward = [], None, None
    for f in fractions:
        u = np.zeros(model.n_load_parameters)
        for chain, peak in zip(steps.chains, peaks):
            u[chain.slots[0]] = f * peak
        step = steps.solve(u, states, forward)
        assert step.converged, step.status
        out.append(step)
        states, forward = step.states, step.forward
    return out


@pytest.fixture(scope="module")
def shipped_path():
    _, model, solver = solver_of(robot())
    steps = FrictionSteps(solver, stiffness=np.full(2, EA))
    return model, walk(steps, model)


def test_the_capstan_law_holds_at_every_sliding_hole(shipped_path):
    """T_{k-1} / T_k = exp(+-mu theta_k) to 1e-10 where a hole slides, the ratio inside
    the cone where it sticks."""
    _, path = shipped_path
    sliding = 0
    for step in path:
        for chain in step.chains:
            ratio = chain.tensions[:-1] / chain.tensions[1:]
            for k, state in enumerate(chain.states):
                bound = math.exp(MU * chain.wraps[k])
                if state == "in":
                    assert ratio[k] == pytest.approx(bound, rel=1e-10)
                elif state == "out":
                    assert ratio[k] == pytest.approx(1 / bound, rel=1e-10)
                else:
                    assert 1 / bound * (1 - 1e-12) <= ratio[k] <= bound * (1 + 1e-12)
                sliding += state != "stick"
    assert sliding > 100


HELIX = {"twist": math.radians(720.0), "offset": 0.01, "elements": 16, "length": 0.4}


def _helix_wrap(guides: str) -> float:
    """The wrap angle at every hole of the helix: between consecutive chords through the
    nodes, cos theta = (h^2 + c^2 cos(w h)) / (h^2 + c^2) with the chord's turn
    c = 2 rho sin(w h / 2); between a channel's tangents at consecutive element middles,
    cos theta = (1 + (rho w)^2 cos(w h)) / (1 + (rho w)^2) (twist w, element h)."""
    h = HELIX["length"] / HELIX["elements"]
    rho, w = HELIX["offset"], HELIX["twist"]
    if guides == "nodes":
        chord = 2 * rho * math.sin(w * h / 2)
        return math.acos((h**2 + chord**2 * math.cos(w * h)) / (h**2 + chord**2))
    b = (rho * w) ** 2
    return math.acos((1 + b * math.cos(w * h)) / (1 + b))


@pytest.mark.parametrize("guides", ["nodes", "channel"])
def test_a_helical_tendon_on_a_stiff_straight_robot_loses_the_closed_form_capstan(guides):
    """A fixed curved guide: a helix through holes at every node, or in a channel, of a
    (nearly rigid) straight robot wraps each hole by an angle known in closed form
    (:func:`_helix_wrap`); pulled in from rest (the tendon stretches: EA = 10 N, so it
    slides in through every hole), the last piece's tension is exp(-mu sum theta) of the
    first's (1e-10)."""
    data = {"material": {"youngs_modulus": 1e13, "poissons_ratio": 0.3},
            "geometry": {"length": HELIX["length"], "outer_diameter": 0.03},
            "mesh": {"elements": HELIX["elements"]}, "solver": {"compile": False},
            "cables": [{"offset": HELIX["offset"], "twist": math.degrees(HELIX["twist"]),
                        "guides": guides, "tension": 1e-3, "friction": MU}]}
    _, model, solver = solver_of(data)
    steps = FrictionSteps(solver, stiffness=np.array([10.0]))
    (step,) = walk(steps, model, (1.0,), (1e-3,))
    (chain,) = step.chains
    closed = _helix_wrap(guides)
    assert chain.tensions.size == HELIX["elements"] and set(chain.states) == {"in"}
    np.testing.assert_allclose(chain.wraps, closed, rtol=1e-9)
    assert chain.tensions[-1] / chain.tensions[0] == pytest.approx(
        math.exp(-MU * closed * (HELIX["elements"] - 1)), rel=1e-10)


def test_no_friction_loss_on_a_straight_robot():
    """Three tendons at 120 deg with equal tensions keep the robot straight: no hole
    wraps, so every piece carries the command."""
    data = robot()
    data["cables"] = [dict(data["cables"][0], angle=a, termination=21, tension=3.0)
                      for a in (0.0, 120.0, 240.0)]
    _, model, solver = solver_of(data)
    steps = FrictionSteps(solver, stiffness=np.full(3, EA))
    (step,) = walk(steps, model, (1.0,), (3.0, 3.0, 3.0))
    for chain in step.chains:
        np.testing.assert_allclose(chain.tensions, 3.0, rtol=1e-12)
        assert np.max(chain.wraps) < 1e-9


def test_zero_friction_is_the_frictionless_cable():
    """A cable with piece tensions and mu = 0 reproduces today's solve (by tension and by
    length) to round-off, and its way back is its way out."""
    data = robot(friction=0.0)
    scene, plain, plain_solver = solver_of(data)
    lengths = np.array(scene.element_lengths)
    pieces = tuple(PieceTensions(s.cable, piece_count(s.cable, lengths)) for s in scene.cables)
    _, model, solver = solver_of(data, pieces)
    steps = FrictionSteps(solver, stiffness=np.full(2, EA))
    path = walk(steps, model)
    for step, f in zip(path, PULL):
        expected = plain_solver.solve(np.array([4.0 * f, 2.0 * f]))
        np.testing.assert_allclose(step.forward.nodal_coordinates[:3 * 0 + 12 * 41],
                                   expected.nodal_coordinates, atol=1e-10 * 0.4)
        for chain in step.chains:
            np.testing.assert_allclose(chain.tensions, chain.tensions[0], rtol=1e-11)
    tips = [model.tip_position(s.forward.nodal_coordinates) for s in path]
    np.testing.assert_allclose(tips[1], tips[5], atol=1e-10 * 0.4)
    rest = plain.cable_lengths(plain.reference_coordinates)
    commands = tuple(LengthCommand(k, float(rest[k]), d, EA) for k, d in ((0, 0.004), (1, 0.002)))
    by_length = solve_by_length(plain_solver, np.zeros(2), commands)
    length_steps = FrictionSteps(solver, commands).solve(np.zeros(model.n_load_parameters))
    assert length_steps.converged, length_steps.status
    np.testing.assert_allclose(length_steps.forward.nodal_coordinates,
                               by_length.forward.nodal_coordinates, atol=1e-10 * 0.4)


def test_the_way_back_is_not_the_way_out(shipped_path):
    """Hysteresis: at the same command the tip differs by millimetres out and back, and
    the holes slide in on the way out, out on the way back."""
    model, path = shipped_path
    tips = [model.tip_position(s.forward.nodal_coordinates) for s in path]
    assert np.linalg.norm(tips[1] - tips[5]) > 3e-3
    assert all(set(c.states) == {"in"} for c in path[1].chains)
    assert all(set(c.states) == {"out"} for c in path[5].chains)


def _turned_base() -> np.ndarray:
    """A base turned in space: its columns are body x, y, z in the structure frame."""
    from scipy.spatial.transform import Rotation
    return Rotation.from_rotvec([0.4, -0.9, 0.7]).as_matrix()


@pytest.mark.parametrize("how", ["tendons about the axis", "base in space"])
def test_the_turned_robot_gives_the_turned_path(shipped_path, how):
    """Tendons turned 35 deg about the robot's axis (body x = structure X), or the whole
    robot's base turned in space: the tips turned likewise (1e-9 L), the same tensions
    and hole states."""
    model, path = shipped_path
    if how == "base in space":
        data, rotation = robot(), _turned_base()
        data["base"] = {"rotation": rotation.tolist()}
    else:
        data = robot(35.0)
        c, s = math.cos(math.radians(35.0)), math.sin(math.radians(35.0))
        rotation = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    _, turned_model, solver = solver_of(data)
    turned = walk(FrictionSteps(solver, stiffness=np.full(2, EA)), turned_model)
    for a, b in zip(path, turned):
        np.testing.assert_allclose(rotation @ model.tip_position(a.forward.nodal_coordinates),
                                   turned_model.tip_position(b.forward.nodal_coordinates),
                                   atol=1e-9 * 0.4)
        for ca, cb in zip(a.chains, b.chains):
            assert ca.states == cb.states
            np.testing.assert_allclose(ca.tensions, cb.tensions, rtol=1e-8)


def test_the_step_jacobian_is_exact(shipped_path):
    """dF/dz of the semismooth system at a reversal step (holes sticking and sliding)
    against central differences through the forward solve (1e-6 of the largest entry)."""
    model, path = shipped_path
    _, _, solver = solver_of(robot())
    steps = FrictionSteps(solver, stiffness=np.full(2, EA))
    u = np.zeros(model.n_load_parameters)
    for chain, peak in zip(steps.chains, (4.0, 2.0)):
        u[chain.slots[0]] = 0.75 * peak
    previous, step = path[3].states, path[4]
    z = np.concatenate([np.concatenate([c.tensions for c in step.chains]),
                        np.concatenate([c.unstretched for c in step.chains])])
    z = z * (1 + 1e-4 * np.sin(np.arange(z.size)))
    ties = ["out", "out"]
    steps.scale, steps.weights = steps.scales(u, previous)
    forward = solver.solve(steps.loads_with(u, z[:steps.n_tensions]), step.forward)
    _, branches, jacobian = steps.residual(z, u, previous, forward, True, ties)
    assert {"stick", "out"} <= {b for chain in branches for b in chain}
    numeric = np.zeros_like(jacobian)
    h = 1e-7
    for i in range(z.size):
        rows = []
        for sign in (1, -1):
            trial = z.copy()
            trial[i] += sign * h * max(abs(z[i]), 1e-3)
            result = solver.solve(steps.loads_with(u, trial[:steps.n_tensions]), forward)
            r, b, _ = steps.residual(trial, u, previous, result, False, ties)
            assert b == branches
            rows.append(r)
        numeric[:, i] = (rows[0] - rows[1]) / (2 * h * max(abs(z[i]), 1e-3))
    scale = np.max(np.abs(jacobian), axis=1, keepdims=True)
    assert np.max(np.abs(numeric - jacobian) / scale) < 1e-6


@pytest.mark.parametrize("value, message", [
    (-0.1, "cables[0].friction"), ("much", "cables[0].friction"), (3.0, "cables[0].friction")])
def test_a_bad_friction_coefficient_names_the_key(value, message):
    data = robot()
    data["cables"][0]["friction"] = value
    with pytest.raises(SceneError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_scene(data)


def test_friction_with_obstacles_or_an_inverse_is_refused(tmp_path):
    """Not supported yet, and said so: the key named, exit 2 at the command line."""
    from ancf_opt.cli import main
    data = robot()
    data["obstacles"] = [{"kind": "half-space", "point": [0, 0, -0.1], "normal": [0, 0, 1]}]
    with pytest.raises(SceneError, match=r"cables\[0\].friction: friction with obstacles"):
        parse_scene(data)
    from ancf_opt.scene.read import read_scene_file
    inverse = read_scene_file("problems/tdcr_benchmark_inverse.toml")
    inverse["cables"][0]["friction"] = 0.2
    with pytest.raises(SceneError, match=r"cables\[0\].friction: the inverse with friction"):
        parse_scene(inverse)


def test_a_scene_with_friction_walks_its_cases(tmp_path):
    """The shipped scene: every case converged, each with its cables' piece tensions and
    hole states in result.json (schema 14), and the friction figure."""
    from ancf_opt.cli.solve import run_scene
    from ancf_opt.scene import load_scene
    scene = load_scene("problems/tendon_friction.toml")
    run = run_scene(scene)
    assert run.all_converged
    cases = run.document["cases"]
    assert [len(c["friction"]["cables"][1]["tensions_N"]) for c in cases] == [20] * 7
    assert cases[3]["friction"]["cables"][0]["holes"] == ["in"] * 9
    assert cases[5]["friction"]["cables"][0]["holes"] == ["out"] * 9
    assert load_cases(scene)[0].loads.size == run.model.n_load_parameters


@pytest.fixture(scope="module")
def reference():
    """The independent model's two paths (validation/friction_subsegment.py)."""
    from ancf_opt.validation.friction_subsegment import FRICTION_EXAMPLE, \
        friction_subsegment_path
    x = FRICTION_EXAMPLE
    return {command: friction_subsegment_path(x["tendons"], x["discs"], *x["stiffness"],
                                              x[f"{command}_path"], command=command)
            for command in ("tension", "length")}


REFERENCE_TOLERANCE_L = 1e-5
"""Tip agreement asserted with the independent model at 40 elements (two per disc span);
the issue asks for 1e-4 L; measured 2.3e-6 L by tension, 2.6e-6 L by length (``ancf-opt
bench tendon``, docs/friction.md), as the frictionless robot's 2.8e-6 L here."""


def _agree(model, steps, reference_steps, tension_rtol):
    for step, ref in zip(steps, reference_steps, strict=True):
        error = np.linalg.norm(model.tip_position(step.forward.nodal_coordinates) - ref["tip"])
        assert error <= REFERENCE_TOLERANCE_L * model.length
        for chain, states, tensions in zip(step.chains, ref["states"], ref["tensions"]):
            assert list(chain.states) == list(states)
            np.testing.assert_allclose(chain.tensions, tensions, rtol=tension_rtol)


def test_the_tension_path_matches_the_subsegment_rod_with_capstan_friction(shipped_path,
                                                                           reference):
    """The pull-release path by tension: tips within REFERENCE_TOLERANCE_L, every hole's
    stick/slip state identical (the reversal's slip front included), tensions to 1e-6."""
    model, path = shipped_path
    _agree(model, path, reference["tension"], 1e-6)


def test_the_length_path_matches_the_subsegment_rod_with_capstan_friction(reference):
    """The same robot with both motors commanded by displacement, out and back; the
    tensions to 2e-5 (by length a tension carries the shape's error: EA dl / l)."""
    from ancf_opt.validation.friction_subsegment import FRICTION_EXAMPLE
    _, model, solver = solver_of(robot())
    rest = model.cable_lengths(model.reference_coordinates)
    steps, out, states, forward = None, [], None, None
    for displacements in FRICTION_EXAMPLE["length_path"]:
        commands = tuple(LengthCommand(k, float(rest[k]), d, EA)
                         for k, d in enumerate(displacements))
        steps = steps or FrictionSteps(solver, commands)
        step = steps.solve(np.zeros(model.n_load_parameters), states, forward, commands)
        assert step.converged, step.status
        out.append(step)
        states, forward = step.states, step.forward
    _agree(model, out, reference["length"], 2e-5)


def _reach(model, solver, target, previous, start, forward=None):
    from ancf_opt.friction.inverse import reach_tip
    steps = FrictionSteps(solver, stiffness=np.full(2, EA))
    return reach_tip(steps, np.zeros(model.n_load_parameters), target, (0, 1),
                     np.full(2, 0.01), np.full(2, 8.0), previous, np.asarray(start, float),
                     forward)


def test_the_inverse_from_the_previous_state_returns_the_command(shipped_path):
    """The tip the path reached on its way back (3 N, 1.5 N after 4 N, 2 N) asked of the
    inverse from the state before it: those commands, the same hole states; asked from
    the loading state at (2 N, 1 N) instead, no command reaches it (certified closest
    point): the way out does not pass there."""
    model, path = shipped_path
    _, _, solver = solver_of(robot())
    target = model.tip_position(path[4].forward.nodal_coordinates)
    back = _reach(model, solver, target, path[3].states, (4.0, 2.0), path[3].forward)
    assert back.verdict == "reached", back.reason
    np.testing.assert_allclose(back.commands, [3.0, 1.5], rtol=1e-8)
    assert [c.states for c in back.step.chains] == [c.states for c in path[4].chains]
    out = _reach(model, solver, target, path[1].states, (2.0, 1.0), path[1].forward)
    assert out.verdict == "unreachable", out.reason
    assert out.tip_error_L > 1e-3


def test_an_inverse_target_off_the_reachable_tips_is_unreachable_with_a_certificate(
        shipped_path):
    model, path = shipped_path
    _, _, solver = solver_of(robot())
    target = model.tip_position(path[4].forward.nodal_coordinates) + [0.0, 0.01, -0.01]
    reach = _reach(model, solver, target, path[3].states, (4.0, 2.0), path[3].forward)
    assert reach.verdict == "unreachable"
    assert reach.projected_gradient <= 1e-8 and reach.tip_error_L > 1e-5


def test_the_inverse_without_friction_is_the_frictionless_one():
    """mu = 0 (piece tensions, no friction): the tip of the plain solve at (3 N, 1.5 N) is
    reached with those tensions from any previous state."""
    data = robot(friction=0.0)
    scene, _, plain_solver = solver_of(data)
    lengths = np.array(scene.element_lengths)
    pieces = tuple(PieceTensions(s.cable, piece_count(s.cable, lengths)) for s in scene.cables)
    _, model, solver = solver_of(data, pieces)
    target = model.tip_position(plain_solver.solve(np.array([3.0, 1.5])).nodal_coordinates)
    loading = walk(FrictionSteps(solver, stiffness=np.full(2, EA)), model, (0.5, 1.0))
    for state, start in ((None, (1.0, 1.0)), (loading[-1].states, (4.0, 2.0))):
        reach = _reach(model, solver, target, state, start)
        assert reach.verdict == "reached", reach.reason
        np.testing.assert_allclose(reach.commands, [3.0, 1.5], rtol=1e-8)


def _benchmark_by_length(friction: float) -> dict:
    from ancf_opt.scene.read import read_scene_file
    data = read_scene_file("problems/tdcr_benchmark_length.toml")
    data["cases"]["values"] = [0.5, 1.0, 0.5]
    data["cables"] = [dict(c, friction=friction, stiffness=EA) for c in data["cables"]]
    return data


def test_slack_antagonists_with_friction():
    """The six-tendon robot by length (problems/tdcr_benchmark_length.toml, out and back):
    with mu = 0.2 its paid-out antagonists hang slack at zero tension all along, taut ones
    stay taut; with mu = 0 (piece tensions) it is the frictionless length control, slack
    cables included, to round-off."""
    from ancf_opt.cli.solve import run_scene
    run = run_scene(parse_scene(_benchmark_by_length(0.2)))
    assert run.all_converged
    for case in run.document["cases"]:
        for cable in case["friction"]["cables"]:
            slack = cable["cable"] in case["slack_cables"]
            assert (max(cable["tensions_N"]) == 0) == slack
    data = _benchmark_by_length(0.0)
    scene, _, plain_solver = solver_of(data)
    lengths = np.array(scene.element_lengths)
    pieces = tuple(PieceTensions(s.cable, piece_count(s.cable, lengths)) for s in scene.cables)
    _, model, solver = solver_of(data, pieces)
    rest = model.cable_lengths(model.reference_coordinates)
    states = forward = None
    steps = None
    for case in load_cases(scene):
        commands = tuple(LengthCommand(k, float(rest[k]), float(d), EA)
                         for k, d in enumerate(case.displacements))
        steps = steps or FrictionSteps(solver, commands)
        step = steps.solve(np.zeros(model.n_load_parameters), states, forward, commands)
        assert step.converged, step.status
        plain = solve_by_length(plain_solver, np.zeros(6), commands)
        np.testing.assert_allclose(step.forward.nodal_coordinates,
                                   plain.forward.nodal_coordinates, atol=1e-10 * 0.4)
        assert [c.slack for c in step.chains] == list(plain.slack)
        states, forward = step.states, step.forward


def test_the_inverse_names_a_cable_it_cannot_actuate():
    from ancf_opt.friction.inverse import reach_tip
    _, model, solver = solver_of(robot())
    steps = FrictionSteps(solver, stiffness=np.full(2, EA))
    with pytest.raises(ValueError, match=r"actuated: cables \[5\]"):
        reach_tip(steps, np.zeros(model.n_load_parameters), np.zeros(3), (0, 5),
                  np.zeros(2), np.ones(2), None, np.ones(2))
    with pytest.raises(ValueError, match="one entry per actuated cable"):
        reach_tip(steps, np.zeros(model.n_load_parameters), np.zeros(3), (0, 1),
                  np.zeros(1), np.ones(2), None, np.ones(2))


def test_a_step_that_does_not_settle_says_what_to_do(shipped_path):
    """With one Newton iteration allowed, the reversal cannot settle, halved or not: the
    step is not converged and its status says to add cases in between."""
    import dataclasses
    model, path = shipped_path
    scene = parse_scene(robot())
    solver = ForwardSolver(model, dataclasses.replace(scene.solver, max_length_iterations=1))
    steps = FrictionSteps(solver, stiffness=np.full(2, EA))
    u = np.zeros(model.n_load_parameters)
    for chain, peak in zip(steps.chains, (4.0, 2.0)):
        u[chain.slots[0]] = 0.75 * peak
    step = steps.solve(u, path[3].states, path[3].forward)
    assert not step.converged
    assert "add cases between the last command and this one" in step.status
