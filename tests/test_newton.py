"""Inverse statics by Newton (method = "newton"): its second derivatives, the optimum of
the stated problem (the tip as a constraint) against IPOPT, the same outcomes as the
reduced method, the bounds, unreachable targets and turned robots."""
import copy
import dataclasses
import tomllib
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from conftest import first_and_rest
from ancf_opt.element.elastic import ContinuumModel, StructuralModel
from ancf_opt.element.element_functions import ElementFunctions, adjoint_hessian
from ancf_opt.inverse import ActuatorBounds, InverseSolver, Weights
from ancf_opt.inverse.nlp import FullSpaceNlp
from ancf_opt.scene import inverse_problem, parse_scene
from ancf_opt.targets.shape import TipTarget, target_shape

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
PAPER = tomllib.loads((PROBLEMS / "inverse_trajectory.toml").read_text())
TENDON = tomllib.loads((PROBLEMS / "tendon_robot.toml").read_text())


def scene_of(data: dict, **inverse):
    data = copy.deepcopy(data)
    data["inverse"].update(inverse)
    return parse_scene(data)


def solver_of(data: dict, **inverse) -> InverseSolver:
    return InverseSolver(inverse_problem(scene_of(data, **inverse)))


@pytest.fixture(scope="module", params=["paper", "tendon"])
def robot(request):
    """(scene data, Newton solver, reduced solver) of the paper's stepped robot (planar
    element, 8 moments) and of the tendon robot (3D, 6 pull-only cables)."""
    data = PAPER if request.param == "paper" else TENDON
    return data, solver_of(data, method="newton"), solver_of(data, method="reduced")


def shape_for(scene, tip):
    return target_shape(TipTarget(tuple(tip)), np.array(scene.base_position),
                        np.array(scene.base_rotation), scene.length, scene.node_arc_positions)


def random_actuation(problem, rng, fraction=0.8):
    lower, upper = problem.actuation.bounds.arrays
    return rng.uniform(fraction * lower, fraction * upper)


def targets_of(solver, data, actuations):
    scene = scene_of(data)
    out = []
    for m in actuations:
        forward = solver.forward.solve(solver.problem.loads(m))
        assert forward.converged
        out.append(shape_for(scene, solver.problem.tip(forward.nodal_coordinates)))
    return out


def random_targets(solver, data, seed, count):
    rng = np.random.default_rng(seed)
    return targets_of(solver, data, [random_actuation(solver.problem, rng)
                                     for _ in range(count)])


@pytest.mark.parametrize("elastic", [StructuralModel(), ContinuumModel()],
                         ids=["structural", "continuum"])
def test_the_element_adjoint_hessian_is_the_hessian_of_lambda_dot_qk(elastic):
    """The chained third derivative of the strain energy against CasADi's Hessian of
    lam . Q_k taken directly in the element coordinates."""
    e, e0 = ca.SX.sym("e", 24), ca.SX.sym("e0", 24)
    props, lam = ca.SX.sym("props", 5), ca.SX.sym("lam", 24)
    forces = ElementFunctions.build(elastic).elastic_forces(e, e0, props)
    direct = ca.Function("direct", [e, e0, props, lam],
                         [ca.hessian(ca.dot(lam, forces), e)[0]])
    rng = np.random.default_rng(3)
    reference = np.array([0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1,
                          0.05, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1], dtype=float)
    for _ in range(3):
        point = reference + 0.05 * rng.standard_normal(24)
        args = (point, reference, [0.05, 40e6, 0.4, 0.01, 0.004], rng.standard_normal(24))
        expected = np.array(direct(*args))
        assert np.max(np.abs(np.array(adjoint_hessian(elastic)(*args)) - expected)) <= \
            1e-12 * np.max(np.abs(expected))


def test_the_second_derivatives_of_the_equilibrium_are_those_of_the_first(robot):
    """d^2 (g . p)/dx^2 against central differences of the exact first derivative
    S^T g: the difference falls as h^2 (second order) to the forward solves' floor."""
    data, newton, _ = robot
    problem, forward = newton.problem, newton.forward
    rng = np.random.default_rng(11)
    moments = random_actuation(problem, rng, 0.5)
    directions = problem.moment_directions
    at = forward.solve(problem.loads(moments))
    g = np.zeros(problem.model.n_free)
    g[problem.position_rows] = rng.standard_normal(problem.position_rows.size)
    exact = forward.derivatives(at, directions).second_derivative(g)
    assert np.allclose(exact, exact.T, rtol=0, atol=1e-12 * np.max(np.abs(exact)))
    errors = []
    for h in (0.01 * problem.moment_scale, 0.003 * problem.moment_scale):
        fd = np.zeros_like(exact)
        for j in range(moments.size):
            step = np.zeros(moments.size)
            step[j] = h
            plus, minus = (forward.derivatives(forward.solve(problem.loads(moments + s),
                                                             initial=at), directions)
                           .sensitivity.T @ g for s in (step, -step))
            fd[:, j] = (plus - minus) / (2 * h)
        errors.append(np.max(np.abs(fd - exact)) / np.max(np.abs(exact)))
    assert errors[1] <= 1e-5
    assert errors[1] <= errors[0] / 4 or errors[1] <= 1e-7   # second order, or the floor


def first_order_residual(solver, result):
    """The KKT residual of the stated problem at a result, computed here from the
    forward solver's exact sensitivity: |grad f + J^T nu| over the actuators off their
    bounds (least-squares nu) relative to its largest term, the wrong-signed gradient on
    the bounds, and |c| = tip error / L."""
    problem = solver.problem
    settings = problem.settings
    scale, length = problem.moment_scale, problem.length
    s = solver.forward.load_sensitivity(result.forward, problem.moment_directions) * scale
    p = result.forward.free_coordinates
    x = result.actuation / scale
    rows = problem.position_rows
    target = problem.model.free_coordinates(result_target(solver, result))[rows]
    w_shape = settings.shape_weight / rows.size / length**2
    w_effort = settings.effort_weight / x.size
    gradient = s[rows].T @ (2 * w_shape * (p[rows] - target)) + 2 * w_effort * x
    tip_rows = problem.tip_index[problem.tip_index >= 0]
    jacobian = s[tip_rows] / length
    lower, upper = (b / scale for b in problem.actuation.bounds.arrays)
    free = (x > lower) & (x < upper)
    nu = np.linalg.lstsq(jacobian[:, free].T, -gradient[free], rcond=None)[0]
    lagrangian = gradient + jacobian.T @ nu
    size = max(np.max(np.abs(gradient)), np.max(np.abs(jacobian.T @ nu)))
    wrong = np.where(x <= lower, -lagrangian, np.where(x >= upper, lagrangian, 0.0))
    return max(np.max(np.abs(lagrangian[free])) / size, max(np.max(wrong), 0.0) / size,
               result.tip_error_L)


_TARGETS: dict[str, np.ndarray] = {}


def result_target(solver, result):
    return _TARGETS[result.name]


def solved(solver, target):
    _TARGETS[target.name] = target.nodal_coordinates
    return solver.solve(target)


@first_and_rest(1)
def test_newton_reaches_what_the_reduced_method_reaches_at_a_true_optimum(robot, part):
    """On random reachable targets, cold: the same outcomes; Newton's tip on the target to
    1e-9 L and its actuation a KKT point of the stated problem to 1e-8, agreeing with
    IPOPT on the full-space NLP with the tip constrained (tol 1e-12, started from the
    reduced method's solution) to 1e-6 relative. With the tip a constraint, scaling the
    objective does not move the optimum; IPOPT gets it times 1e4, O(1), because its
    tolerance is absolute."""
    data, newton, reduced = robot
    problem = newton.problem
    ipopt = FullSpaceNlp(dataclasses.replace(problem, settings=dataclasses.replace(
        problem.settings, tolerance=1e-12)), tip_constraint=True)
    lower, upper = problem.actuation.bounds.arrays
    for k, target in list(enumerate(random_targets(newton, data, 17, 4)))[part]:
        target = dataclasses.replace(target, name=f"random {k}")
        mine, theirs = solved(newton, target), reduced.solve(target)
        assert mine.outcome == theirs.outcome == "reached", mine.status
        assert mine.tip_error_L <= 1e-9 and mine.bounds_respected
        assert first_order_residual(newton, mine) <= 1e-8
        start = ipopt.primal(theirs.forward.free_coordinates, theirs.actuation)
        weights = problem.settings.weights
        check = ipopt.solve(target.nodal_coordinates,
                            Weights(weights.tip, 1e4 * weights.shape, 1e4 * weights.effort),
                            lower, upper, start, None)
        assert check.success, check.status
        assert np.max(np.abs(check.moments - mine.actuation)) <= \
            1e-6 * np.max(np.abs(mine.actuation))


def test_a_cold_solve_that_wandered_is_started_again_and_keeps_the_lower_optimum():
    """Target 46 of `ancf-opt bench inverse`'s random set (paper robot, seed 2026): cold
    Newton's residual rose 227-fold on the way and it ended at an optimum with 3.6 times
    the objective of another (issue 34). The second start from the reduced method's
    answer is taken, recorded, and agrees with IPOPT's tip-constrained optimum (tol
    1e-12, started from the reduced method's solution) to 1e-6; with second_start off,
    the first optimum stands and nothing is recorded."""
    from ancf_opt.bench.inverse import random_reachable_targets
    from ancf_opt.inverse.second_start import wandered
    scene = scene_of(PAPER)
    solver = InverseSolver(inverse_problem(scene))
    target = random_reachable_targets(solver, scene, 47, 2026)[46]
    result = solved(solver, target)
    record = result.second_start
    assert result.reached and record is not None and record.kept == "second"
    assert record.disagree and record.objective_second < 0.5 * record.objective_first
    assert "a second start from the reduced method's answer" in result.status
    problem = solver.problem
    assert first_order_residual(solver, result) <= 1e-8
    ipopt = FullSpaceNlp(dataclasses.replace(problem, settings=dataclasses.replace(
        problem.settings, tolerance=1e-12)), tip_constraint=True)
    reduced = solver_of(PAPER, method="reduced").solve(target)
    weights = problem.settings.weights
    lower, upper = problem.actuation.bounds.arrays
    check = ipopt.solve(target.nodal_coordinates,
                        Weights(weights.tip, 1e4 * weights.shape, 1e4 * weights.effort),
                        lower, upper, ipopt.primal(reduced.forward.free_coordinates,
                                                   reduced.actuation), None)
    assert check.success
    assert np.max(np.abs(check.moments - result.actuation)) <= \
        1e-6 * np.max(np.abs(result.actuation))
    first = solver_of(PAPER, second_start=False).solve(target)
    assert first.reached and first.second_start is None
    assert wandered(first.optimality_history)
    assert np.max(np.abs(first.actuation - result.actuation)) > 0.5 * np.max(
        np.abs(result.actuation))
    assert not wandered((1.0, 0.5, 20.0, 1e-3)) and wandered((1.0, 1e-3, 0.2))


def test_a_warm_target_one_millimetre_on_converges_in_a_few_newton_steps(robot):
    data, newton, _ = robot
    scene = scene_of(data)
    first = newton.solve(random_targets(newton, data, 5, 1)[0])
    assert first.reached
    tip = first.tip + np.array([1e-3, 0.0, 0.0])
    warm = newton.solve(shape_for(scene, tip), previous=first)
    assert warm.reached and warm.tip_error_L <= 1e-9
    history = warm.optimality_history
    assert len(history) <= 5 and history[-1] <= newton.problem.settings.kkt_tolerance
    assert history[-1] <= 1e-3 * history[-2]   # the last step gains orders, as Newton's do


def test_actuators_on_their_bounds_stay_there_and_never_cross():
    """Tendon targets made with one cable of each segment slack (0 N): reached, every
    tension within [0, max] exactly, the slack cables exactly 0 N and reported as the
    active bounds."""
    newton = solver_of(TENDON, method="newton")
    problem = newton.problem
    upper = np.array(problem.actuation.upper)
    rng = np.random.default_rng(23)
    actuations = []
    for _ in range(4):
        m = rng.uniform(0.1, 0.5, 6) * upper
        # One cable of each segment (A1 B1 C1 to node 9, A2 B2 C2 to the tip) slack.
        m[[rng.integers(3), 3 + rng.integers(3)]] = 0.0
        actuations.append(m)
    for m, target in zip(actuations, targets_of(newton, TENDON, actuations)):
        result = newton.solve(target)
        assert result.reached and result.tip_error_L <= 1e-9, result.status
        assert np.all(result.actuation >= 0.0) and np.all(result.actuation <= upper)
        near = result.actuation <= 1e-9 * upper
        assert np.all(result.actuation[near] == 0.0)
        assert [k + 1 for k in np.flatnonzero(result.actuation == 0.0)] == \
            result.active_bounds


def test_a_target_beyond_the_bounds_is_unreachable_with_the_reduced_methods_closest_tip():
    bounds = ActuatorBounds.symmetric(0.01, 8)
    scene = scene_of(PAPER)
    target = shape_for(scene, PAPER["targets"][-1]["tip"])
    results = [solver_of(PAPER, method=m).solve(target, bounds=bounds)
               for m in ("newton", "reduced")]
    assert [r.outcome for r in results] == ["unreachable", "unreachable"]
    assert np.linalg.norm(results[0].tip - results[1].tip) / scene.length <= 1e-6
    assert results[0].active_bounds == results[1].active_bounds


def test_the_tip_rows_are_the_directions_the_actuation_moves_the_tip_in_any_frame():
    """A tip Jacobian of rank 2 (moments that bend one plane), in the plane's axes and
    turned in space: the basis spans the same turned plane, and the step's tip rows
    (the Jacobian in the basis) have the same singular values; the turned Jacobian's
    third singular value (round-off, not zero) is left out."""
    from scipy.spatial.transform import Rotation
    from ancf_opt.inverse.iterate import tip_basis
    rng = np.random.default_rng(3)
    planar = np.vstack([rng.normal(size=(2, 8)), np.zeros((1, 8))])
    turn = Rotation.from_euler("zx", [30, 20], degrees=True).as_matrix()
    turned = turn @ planar + 1e-14 * rng.normal(size=(3, 8))
    assert np.linalg.svd(turned, compute_uv=False)[2] > 0
    bases = [tip_basis(planar), tip_basis(turned)]
    assert [b.shape for b in bases] == [(3, 2), (3, 2)]
    projector = bases[0] @ bases[0].T
    assert np.allclose(bases[1] @ bases[1].T, turn @ projector @ turn.T, atol=1e-12)
    values = [np.linalg.svd(b.T @ j, compute_uv=False) for b, j in zip(bases, (planar, turned))]
    assert np.allclose(values[0], values[1], rtol=1e-12)
    assert tip_basis(rng.normal(size=(3, 8))).shape == (3, 3)   # full rank: every row


def test_a_base_turned_in_space_gives_the_turned_answer():
    """The tendon robot, its gravity and its targets turned by 35 deg about an oblique
    axis: the same tensions, the tip turned, to round-off."""
    turn = _rotation([1.0, 2.0, 0.5], 35.0)
    data = copy.deepcopy(TENDON)
    data["base"]["rotation"] = (turn @ np.array(data["base"]["rotation"])).tolist()
    for load in data["loads"]:
        assert load["kind"] == "gravity" and load["frame"] == "structure"
        load["direction"] = (turn @ np.array(load["direction"])).tolist()
    for target in data["targets"]:
        target["tip"] = (turn @ np.array(target["tip"])).tolist()
    plain = solver_of(TENDON, method="newton").trajectory(
        _target_list(scene_of(TENDON))[:3])
    turned = solver_of(data, method="newton").trajectory(_target_list(scene_of(data))[:3])
    for a, b in zip(plain, turned):
        assert a.reached and b.reached
        assert np.max(np.abs(a.actuation - b.actuation)) <= 1e-7 * np.max(a.actuation)
        assert np.linalg.norm(turn @ a.tip - b.tip) <= 1e-9 * scene_of(TENDON).length


def _target_list(scene):
    from ancf_opt.scene import target_shapes
    return target_shapes(scene)


def _rotation(axis, degrees: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    angle = np.radians(degrees)
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
