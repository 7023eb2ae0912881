"""Derivatives of an equilibrium with contact (issue 33, :mod:`ancf_opt.contact.derivatives`):
the held sensitivities and the second derivatives that Newton's inverse uses among
obstacles, against central differences of forward solves; and the closest point that
Newton certifies on a contact's verge, against forward solves around it."""
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.contact import contact_of
from ancf_opt.inverse import InverseSolver
from ancf_opt.scene import inverse_problem, parse_scene
from ancf_opt.study.plan import design_scene, parse_study
from ancf_opt.study.tasks import study_tasks
from ancf_opt.targets.shape import TipTarget, target_shape

ROOT = Path(__file__).resolve().parents[1]
PRESSING = np.array([67.8, 0.0, 0.0, 6.1, 0.0, 13.4])
"""Tensions [N] that press problems/contact_lean.toml's robot on its post (0.75 N)."""
STEP = 1e-3
"""Central-difference step in the tensions [N]: the forward solves' tolerance sets the
floor (at 1e-4 N the differences are 10x noisier)."""


@pytest.fixture(scope="module")
def pressed():
    """(solver, problem, equilibrium) of problems/contact_lean.toml pressed on the post."""
    raw = tomllib.loads((ROOT / "problems" / "contact_lean.toml").read_text())
    solver = InverseSolver(inverse_problem(parse_scene(raw, "contact_lean")))
    problem = solver.problem
    result = solver.forward.solve(problem.loads(PRESSING))
    assert result.converged and contact_of(result).forces.max() > 0.5
    return solver, problem, result


def _differences(solver, problem, result, quantity):
    """Central differences of quantity(result, derivatives) along every tension, each
    side continued from the pressed equilibrium (the same contact held)."""
    columns = []
    for i in range(PRESSING.size):
        step = np.zeros(PRESSING.size)
        step[i] = STEP
        sides = [solver.forward.solve(problem.loads(PRESSING + sign * step), initial=result)
                 for sign in (1, -1)]
        assert all((contact_of(s).forces > 0).sum() == 1 for s in sides)
        values = [quantity(s, solver.forward.derivatives(s, problem.moment_directions))
                  for s in sides]
        columns.append((values[0] - values[1]) / (2 * STEP))
    return np.array(columns).T


def test_held_sensitivities_match_differences_of_forward_solves(pressed):
    """dp/dT and dlambda/dT with the contact held: within 1e-6 relative of central
    differences (measured 2e-8 and 3e-9)."""
    solver, problem, result = pressed
    derivatives = solver.forward.derivatives(result, problem.moment_directions)
    p = _differences(solver, problem, result, lambda r, d: r.free_coordinates)
    force = _differences(solver, problem, result,
                         lambda r, d: contact_of(r).forces[contact_of(r).forces > 0])
    assert np.max(np.abs(p - derivatives.sensitivity)) <= 1e-6 * np.max(np.abs(p))
    assert np.max(np.abs(force - derivatives.force_sensitivity)) <= \
        1e-6 * np.max(np.abs(force))


def test_second_derivatives_with_a_held_contact_match_differences(pressed):
    """d2(g . p)/dT2 for a random g, and d2(lambda)/dT2 of the held force: within 2e-5
    relative of central differences of the exact first derivatives (measured 2.5e-6 and
    1.5e-6; the plain model's adjoint term alone, without the contact's, is off by
    107 %)."""
    solver, problem, result = pressed
    derivatives = solver.forward.derivatives(result, problem.moment_directions)
    g = np.random.default_rng(1).normal(size=problem.model.n_free)
    exact = derivatives.second_derivative(g)
    differences = _differences(solver, problem, result, lambda r, d: g @ d.sensitivity)
    assert np.max(np.abs(exact - differences)) <= 2e-5 * np.max(np.abs(differences))
    force = derivatives.second_derivative(np.zeros_like(g), np.ones(1))
    differences = _differences(solver, problem, result,
                               lambda r, d: d.force_sensitivity[0])
    assert np.max(np.abs(force - differences)) <= 2e-5 * np.max(np.abs(differences))


def test_a_closest_point_on_a_contacts_verge_is_certified_and_no_step_comes_closer():
    """problems/contact_study.toml's first design (moments at the even nodes beside a
    ball), grid target 10, solved cold: unreachable, its closest point found by Newton
    with a contact on its verge (the kink where the robot leaves the ball: the trust
    region had stalled there, "failed"). Forward solves at 16 random actuations
    1e-3 of the bounds away (within the bounds) come no closer to the target."""
    study = parse_study(tomllib.loads((ROOT / "problems" / "contact_study.toml").read_text()),
                        "contact_study")
    _, (_, base, design, workspace, _) = study_tasks(study)[0]
    scene = parse_scene(design_scene(base, design))
    solver = InverseSolver(inverse_problem(scene))
    base_point, rotation = np.array(scene.base_position), np.array(scene.base_rotation)
    point = list(workspace.points(base_point, rotation))[10]
    result = solver.solve(target_shape(TipTarget(tuple(point)), base_point, rotation,
                                       scene.length, scene.node_arc_positions))
    assert result.outcome == "unreachable", result.status
    assert "closest point: Newton: converged" in result.status
    assert "with a contact on its verge" in result.status
    problem = solver.problem
    lower, upper = problem.actuation.bounds.arrays
    distance = np.linalg.norm(result.tip - point)
    rng = np.random.default_rng(0)
    for _ in range(16):
        moved = np.clip(result.actuation + 1e-3 * (upper - lower)
                        * rng.uniform(-1, 1, lower.size), lower, upper)
        near = solver.forward.solve(problem.loads(moved), initial=result.forward)
        assert near.converged
        assert np.linalg.norm(problem.tip(near.nodal_coordinates) - point) >= \
            distance - 1e-12 * scene.length
