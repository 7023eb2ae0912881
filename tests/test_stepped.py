"""The paper's stepped robot (Section 6.2) against the exact chain of circular arcs, I_ave
rules, and Green-Lagrange strain output against exact strains."""
import math
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.element.cross_section import CircularSection, average_second_moment
from ancf_opt.element.kinematics import straight_nodal_coordinates
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.validation.paper_problems import stepped_robot_exact_strain_range, \
    stepped_robot_exact_tip, stepped_robot_scene
from ancf_opt.scene import build_model, load_cases, load_scene, parse_scene
from ancf_opt.model.strain import green_lagrange_strains, outer_surface_axial_strain

from conftest import LENGTH, YOUNG

STEPPED = Path(__file__).resolve().parents[1] / "problems" / "stepped_robot.toml"
I_WIDE, I_THIN = math.pi * 0.01**4 / 4, math.pi * 0.005**4 / 4


def test_average_second_moment_rules():
    sections = [CircularSection(0.02), CircularSection(0.01)] * 8
    assert average_second_moment(sections, "mean_diameter") == pytest.approx(
        math.pi * 0.0075**4 / 4, rel=1e-14)
    assert average_second_moment(sections, "arithmetic") == pytest.approx(
        (I_WIDE + I_THIN) / 2, rel=1e-14)
    assert average_second_moment(sections, "harmonic") == pytest.approx(
        2 / (1 / I_WIDE + 1 / I_THIN), rel=1e-14)


def stepped_tip_errors(elements_per_segment: int, rule: str) -> np.ndarray:
    """Tip error / L of the stepped robot refined to ``elements_per_segment``."""
    scene = parse_scene(stepped_robot_scene(elements_per_segment, rule))
    model = build_model(scene)
    solver = ForwardSolver(model, scene.solver)
    errors = []
    for case in load_cases(scene):
        result = solver.solve(case.loads)
        assert result.converged, result.status
        exact = stepped_robot_exact_tip(case.loads[1])
        errors.append(np.linalg.norm(result.nodal_coordinates[-12:-9] - exact) / LENGTH)
    return np.array(errors)


def test_the_shipped_scene_is_the_paper_problem():
    shipped = load_scene(STEPPED)
    built = parse_scene(stepped_robot_scene())
    assert shipped.sections == built.sections and shipped.material == built.material
    assert [c.loads.tolist() for c in load_cases(shipped)] == \
        [c.loads.tolist() for c in load_cases(built)]


def test_shipped_stepped_robot_loads_are_lambda_pi_E_I_ave_over_L():
    scene = load_scene(STEPPED)
    moments = [case.loads[1] for case in load_cases(scene)]
    i_ave = math.pi * 0.0075**4 / 4
    assert np.allclose(moments, [lam * math.pi * YOUNG * i_ave / LENGTH for lam in (0.5, 1.0)])


def test_stepped_robot_mean_diameter_load_within_a_thousandth_of_L_at_two_elements_per_segment():
    assert np.all(stepped_tip_errors(2, "mean_diameter") <= 1e-3)


def test_stepped_robot_arithmetic_load_within_a_thousandth_of_L_at_four_elements_per_segment():
    assert np.all(stepped_tip_errors(4, "arithmetic") <= 1e-3)


def test_homogeneous_deformation_gives_the_exact_green_lagrange_strain():
    """r = F X maps every gradient by F, so E = 1/2 (A^T F^T F A - I) everywhere
    (A = A_o, the reference fibre frame of a rotated straight robot)."""
    rotation = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    scene = parse_scene({"material": {"youngs_modulus": YOUNG, "poissons_ratio": 0.4},
                         "geometry": {"length": LENGTH, "outer_diameter": 0.02},
                         "mesh": {"elements": 3}, "base": {"rotation": rotation.tolist()},
                         "loads": [{"kind": "moment", "node": "tip",
                                    "direction": [0.0, 1.0, 0.0], "magnitude": 0.0}]})
    model = build_model(scene)
    f = np.eye(3) + np.random.default_rng(3).normal(scale=0.05, size=(3, 3))
    e0 = straight_nodal_coordinates(np.zeros(3), rotation, np.linspace(0, LENGTH, 4))
    e = (e0.reshape(-1, 4, 3) @ f.T).ravel()
    exact = 0.5 * (rotation.T @ f.T @ f @ rotation - np.eye(3))
    voigt = [exact[0, 0], exact[1, 1], exact[2, 2], 2 * exact[0, 1], 2 * exact[0, 2],
             2 * exact[1, 2]]
    strains = green_lagrange_strains(model, e, [0, 1, 2, 2], [0.0, 0.3, 0.5, 1.0],
                                     [0.0, 0.01, 0.004, 0.01], [0.0, 1.0, 2.5, 4.0])
    assert np.allclose(strains, voigt, atol=1e-14)


def test_rolling_up_outer_fibre_strain_is_that_of_the_exact_arc(make_scene):
    """A circle of curvature k stretches the fibre at distance R to 1 +- k R:
    E_xx = +-k R + (k R)^2 / 2."""
    scene = make_scene(cases={"values": [0.5]})
    model = build_model(scene)
    (case,) = load_cases(scene)
    result = ForwardSolver(model, scene.solver).solve(case.loads)
    low, high = outer_surface_axial_strain(model, result.nodal_coordinates).range
    kr = 0.5 * math.pi / LENGTH * 0.01
    assert high == pytest.approx(kr + kr**2 / 2, rel=1e-3)
    assert low == pytest.approx(-kr + kr**2 / 2, rel=1e-3)


def test_stepped_robot_strain_range_approaches_the_exact_chain_of_arcs():
    scene = parse_scene(stepped_robot_scene(2, lambdas=(0.5,)))
    model = build_model(scene)
    (case,) = load_cases(scene)
    result = ForwardSolver(model, scene.solver).solve(case.loads)
    computed = outer_surface_axial_strain(model, result.nodal_coordinates).range
    assert np.allclose(computed, stepped_robot_exact_strain_range(case.loads[1]), rtol=5e-3)
