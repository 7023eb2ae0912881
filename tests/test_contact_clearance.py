"""The clearance of a robot among obstacles at the cost the answer needs (issue 33): the
elements' gap bounds from the candidates alone, the projection refined by Newton, and
the plain solver's load path where the robot stays far from every obstacle."""
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from ancf_opt.contact import Box, Capsule, HalfSpace, Sphere, element_minima
from ancf_opt.contact.candidates import centre_line_points, default_candidates, penetrations
from ancf_opt.contact.clearance import CandidateBounds, clearance
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.scene import build_model, load_cases, parse_scene, scene_solver

from conftest import LENGTH, scene_dict

ROOT = Path(__file__).resolve().parents[1]

OBSTACLES = [
    HalfSpace((0.0, 0.0, -0.12), (0.0, 0.0, 1.0)),
    Sphere((0.3, 0.0, -0.16), 0.05),
    Capsule((0.2, -0.2, -0.05), (0.2, 0.2, -0.05), 0.02),
    Box((0.33, 0.0, -0.02), (0.04, 0.1, 0.04),
        ((0.8, -0.6, 0.0), (0.6, 0.8, 0.0), (0.0, 0.0, 1.0)))]
"""Obstacles about a cantilever of L = 0.4 m along x bent down by a tip force: some
clear of it, some it passes through (the bent robot is a configuration here, not an
equilibrium with contact)."""


@pytest.fixture(scope="module")
def bent():
    """(model, free coordinates) of the shipped rolling-up rod on 12 elements bent down
    by a tip force, solved without obstacles."""
    scene = parse_scene(scene_dict(
        mesh={"elements": 12},
        loads=[{"kind": "force", "node": "tip", "direction": [0, 0.3, -1], "magnitude": 1.5}],
        cases={"parameter": "s", "values": [1.0]}))
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    assert result.converged, result.status
    return model, result.free_coordinates


def _candidates(model):
    """The contact solver's default candidates (obstacles the straight robot passes
    through make no ContactSolver: these tests need only the candidates)."""
    return default_candidates(model, parse_scene(scene_dict()).solver.contact_points, ())


@pytest.mark.parametrize("obstacle", OBSTACLES)
def test_the_distance_alone_is_the_distance_with_its_derivatives(obstacle):
    points = np.random.default_rng(5).uniform(-0.4, 0.4, (300, 3))
    alone = obstacle.distance(points, False)
    assert alone.gradient is None and alone.hessian is None
    assert np.array_equal(alone.value, obstacle.distance(points).value)


def test_every_elements_bound_is_below_its_smallest_gap(bent):
    model, p = bent
    bounds = CandidateBounds.build(model, _candidates(model))
    e = model.nodal_coordinates(p)
    full = element_minima(model, e, tuple(OBSTACLES))
    lower = bounds.lower(model, bounds.gaps(model, e, tuple(OBSTACLES)))
    assert np.all(lower <= full.gap)
    # Some bounds must be informative, or the test shows nothing.
    assert np.mean(lower > 0) > 0.3


@pytest.mark.parametrize("smallest", [False, True])
def test_clearance_projects_what_matters_and_agrees_with_the_full_projection(bent, smallest):
    """The penetrations found from the bounded projection are the full projection's, and
    the smallest gap (with ``smallest``) is the full projection's to round-off."""
    model, p = bent
    obstacles = tuple(OBSTACLES)
    bounds = CandidateBounds.build(model, _candidates(model))
    tolerance = parse_scene(scene_dict()).solver.gap_tolerance * LENGTH
    found = clearance(model, bounds, obstacles, p, tolerance, smallest)
    full = element_minima(model, model.nodal_coordinates(p), obstacles, smallest=smallest,
                          refine_below=0.05 * model.properties[:, 0])
    assert found.insertions == penetrations(model, full, tolerance)
    assert len(found.insertions) > 0   # the robot passes through some of them
    if smallest:
        assert np.min(found.minima.gap) == pytest.approx(np.min(full.gap), abs=1e-14)
    assert np.isinf(found.minima.gap).any()   # and some elements were not projected


def test_the_refined_projection_is_a_bounded_scalar_minimum(bent):
    """Each element's smallest gap to a curved obstacle it clears against scipy's
    bounded Brent minimization of the same gap along xi (tolerance 1e-12) on both
    halves of the element and its ends, started from nothing of ours."""
    model, p = bent
    e = model.nodal_coordinates(p)
    obstacle = OBSTACLES[1]
    minima = element_minima(model, e, (obstacle,))
    radius = model.properties[:, 3]
    for element in range(model.n_elements):
        def gap(xi):
            point = centre_line_points(model, e, np.array([element]), np.array([xi]))
            return obstacle.distance(point, False).value[0] - radius[element]
        # Brent never evaluates a bound itself: the ends are candidates of their own.
        reference = min([gap(0.0), gap(1.0)] + [
            minimize_scalar(gap, bounds=(a, b), method="bounded",
                            options={"xatol": 1e-12}).fun for a, b in ((0.0, 0.5), (0.5, 1.0))])
        assert minima.gap[element, 0] <= reference + 1e-12
        assert minima.gap[element, 0] >= reference - 1e-12 * LENGTH


def test_a_robot_far_from_its_obstacles_is_the_plain_solvers_answer():
    """problems/contact_wall.toml with its wall moved out of reach: the contact solve is
    the plain solve on the 3D element (same Newton iterations, coordinates to round-off),
    no force, and its smallest gap the full projection's."""
    raw = tomllib.loads((ROOT / "problems" / "contact_wall.toml").read_text())
    raw["cases"]["values"] = [1.0]
    raw["obstacles"][0]["point"] = [0.2, 0.0, 0.0]
    raw["solver"] = {"compile": False}
    scene = parse_scene(raw)
    model = build_model(scene)
    solver = scene_solver(scene, model)
    loads = load_cases(scene)[0].loads
    result = solver.solve(loads)
    plain = solver.forward.solve(loads)
    assert result.converged and plain.converged
    assert result.newton_iterations == plain.newton_iterations
    assert np.array_equal(result.free_coordinates, plain.free_coordinates)
    assert not result.contact.forces.any()
    full = element_minima(model, result.nodal_coordinates, solver.obstacles)
    assert result.contact.smallest_gap == pytest.approx(
        min(np.min(full.gap), np.min(result.contact.gaps)), abs=1e-14)


def test_the_plain_load_path_ends_at_the_last_admissible_step(bent):
    """ForwardSolver.solve(admissible=...): a False ends the solve unconverged at the step
    before (what the contact solver hands over from)."""
    model, _ = bent
    scene = parse_scene(scene_dict(
        mesh={"elements": 12},
        loads=[{"kind": "force", "node": "tip", "direction": [0, 0, -1], "magnitude": 1.5}],
        cases={"parameter": "s", "values": [1.0]}))
    solver = ForwardSolver(model, scene.solver)
    loads = load_cases(scene)[0].loads
    # A floor between the tip's height under half the load (the first step) and the full.
    floor = 0.5 * sum(solver.solve(s * loads).nodal_coordinates[-10] for s in (0.5, 1.0))
    tips = []

    def above(p):
        tips.append(model.nodal_coordinates(p)[-10])
        return tips[-1] > floor

    result = solver.solve(loads, admissible=above)
    assert not result.converged and "not admissible" in result.status
    assert 0.0 < result.load_factor < 1.0
    assert result.nodal_coordinates[-10] > floor >= tips[-1]
    assert solver.solve(loads, admissible=lambda p: True).converged
