"""Inverse statics among obstacles (issue 25): tip targets that the tendon robot reaches
only while leaning on a post, on the contact solver's equilibria."""
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.contact import contact_of
from ancf_opt.inverse import InverseSolver
from ancf_opt.scene import inverse_problem, parse_scene, target_shapes
from ancf_opt.target import TipTarget, target_shape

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


def test_targets_from_random_tensions_with_contact_are_reached(reach):
    """Targets made by forward-solving random tensions (half the cables slack) that
    press the robot on the post, solved cold: every reached one within 1e-5 L with every
    gap above -gap_tolerance L; one that is not is reported failed or unreachable with
    its tip clear of the post and its tensions within bounds. All 8 should be reached,
    and are not (6 of 8 measured): where the robot crosses the post the contact rolls
    along an element, the candidates added under it make the tip's dependence on the
    tensions kink, and the trust region can stall there. Marked an expected failure for
    that part, so that a fix shows."""
    scene, solver = reach
    problem = solver.problem
    rng = np.random.default_rng(0)
    upper = problem.actuation.bounds.arrays[1]
    reached = 0
    for _ in range(8):
        while True:
            tensions = rng.uniform(0, 0.6 * upper) * (rng.uniform(size=upper.size) < 0.5)
            made = solver.forward.solve(problem.loads(tensions))
            if made.converged and contact_of(made).active.any():
                break
        result = solver.solve(shape_for(scene, problem.tip(made.nodal_coordinates)))
        assert contact_of(result.forward).smallest_gap \
            >= -scene.solver.gap_tolerance * scene.length
        assert result.bounds_respected
        if result.reached:
            reached += 1
            assert result.tip_error_L <= 1e-5
        else:
            assert result.outcome in ("failed", "unreachable")
    if reached < 8:
        pytest.xfail(f"{reached} of 8 reached: the rolling contact's kinks stall the trust "
                     f"region (issue 25, open)")
