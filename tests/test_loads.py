"""Loads as terms (issue 22): a load kind added through the load protocol, a force
that follows the section, checked against an independent reference, under turns, and on
every back end."""
import numpy as np
import pytest

from ancf_opt.statics.banded import dense_tangent
from ancf_opt.scene import build_model, load_cases, parse_scene
from ancf_opt.validation.references import elastica_follower_tip_force, elastica_tip_force

from conftest import scene_dict
from conftest import solve_tip

LENGTH, DIAMETER, YOUNG = 0.4, 0.02, 40e6
EI = YOUNG * np.pi * (DIAMETER / 2) ** 4 / 4
EA = YOUNG * np.pi * (DIAMETER / 2) ** 2
ALPHA = 2.0   # P L^2 / EI: the tip turns by about 1 rad


def follower_scene(elements: int, direction=(0.0, 0.0, -1.0), **solver) -> dict:
    return scene_dict(mesh={"elements": elements},
                      loads=[{"kind": "force", "node": "tip", "direction": list(direction),
                              "magnitude": ALPHA, "unit": "EI/L^2", "frame": "section"}],
                      cases={"parameter": "scale", "values": [1.0]}, solver=solver)


@pytest.mark.parametrize("elements, tolerance", [(16, 1.5e-6), (32, 6e-8)])
def test_a_follower_tip_force_matches_the_follower_elastica(elements, tolerance):
    """Measured 6.3e-7 L at 16 and 2.8e-8 L at 32 elements (extensible elastica with the
    tip angle as an unknown, validation/references.py); the dead force's answer is
    0.108 L away, so a force that did not follow the section would fail."""
    reference = elastica_follower_tip_force(ALPHA * EI / LENGTH**2, LENGTH, EI, EA)
    dead = elastica_tip_force(ALPHA * EI / LENGTH**2, LENGTH, EI, EA)
    assert np.linalg.norm(dead - reference) > 0.1 * LENGTH
    tip = solve_tip(follower_scene(elements))
    assert np.linalg.norm(tip - reference) <= tolerance * LENGTH


@pytest.mark.parametrize("degrees", [30.0, 120.0])
def test_a_follower_force_turned_about_the_axis_gives_the_turned_answer(degrees):
    """The direction turned in the section (n2, n3) turns the answer about the axis."""
    phi = np.radians(degrees)
    plain = solve_tip(follower_scene(8, element="spatial"))
    turned = solve_tip(follower_scene(8, (0.0, np.sin(phi), -np.cos(phi))))
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(phi), -np.sin(phi)],
                         [0.0, np.sin(phi), np.cos(phi)]])
    assert np.linalg.norm(turned - rotation @ plain) <= 1e-9 * LENGTH


def test_the_follower_force_is_the_same_on_every_back_end():
    """Compiled loops, numpy over mapped functions, and the symbolic residual give the
    same residual; the tangent (not symmetric: the load is not conservative) is the
    residual's derivative."""
    compiled = build_model(parse_scene(follower_scene(4, (0.3, 0.4, -1.0),
                                                      compile=True)))
    vm = build_model(parse_scene(follower_scene(4, (0.3, 0.4, -1.0), compile=False)))
    u = load_cases(parse_scene(follower_scene(4, (0.3, 0.4, -1.0))))[0].loads
    rng = np.random.default_rng(7)
    p = vm.free_coordinates(vm.reference_coordinates) + 1e-2 * rng.standard_normal(vm.n_free)
    residual = vm.residual(p, u)
    scale = np.max(np.abs(residual))
    assert np.max(np.abs(compiled.residual(p, u) - residual)) <= 1e-12 * scale
    symbolic = np.array(vm.residual_function(p, u)).ravel()
    assert np.max(np.abs(symbolic - residual)) <= 1e-12 * scale
    sigma = vm.stresses(vm.nodal_coordinates(p))
    _, band = vm.residual_and_tangent(p, u, sigma)
    tangent = dense_tangent(band, vm.half_bandwidth)
    h = 1e-6
    columns = [(vm.residual(p + h * e_k, u) - vm.residual(p - h * e_k, u)) / (2 * h)
               for e_k in np.eye(vm.n_free)[:: 7]]
    assert np.allclose(np.array(columns).T, tangent[:, :: 7], rtol=0, atol=1e-6 * scale)
    assert not np.allclose(tangent, tangent.T, rtol=0, atol=1e-8 * scale)
    # Linear in u: Q(p, u) = Q_k(p) - Q_ext(p, u) with Q_ext = load_matrix(e) u.
    load_matrix = vm.load_matrix(vm.nodal_coordinates(p))
    unloaded = vm.residual(p, np.zeros_like(u))
    assert np.max(np.abs(unloaded - load_matrix @ u - residual)) <= 1e-12 * scale


def _tip_section_frame(e: np.ndarray) -> np.ndarray:
    """(3, 3) columns t, n2, n3 of the tip node's section frame (element.section_frame)."""
    from ancf_opt.element.kinematics import section_frame
    tip = np.asarray(e)[-12:]
    return np.column_stack([np.array(v, dtype=float).ravel()
                            for v in section_frame(tip[3:6], tip[6:9], tip[9:12])])


def test_a_moment_that_follows_the_section_is_the_structure_moment_of_its_turned_axes():
    """loads[].frame = "section" for a moment (issue 34: forces only). A tip moment with
    a torsion and two bending components along the deformed tip section's (t, n2, n3):
    its equilibrium is one of the structure-frame moment R_tip m, R_tip the tip section's
    frame there, solved as an ordinary fixed moment from the straight robot (the same
    configuration to 1e-10 L); and a bending moment about n2 alone in the plane of the
    robot is the fixed moment about body y to round-off (the axis does not turn)."""
    import tomllib
    from conftest import GOOD_TOML
    from ancf_opt.statics.forward import ForwardSolver
    from ancf_opt.scene import build_model, load_cases, parse_scene

    def solved(direction, frame, magnitude=1.0):
        data = tomllib.loads(GOOD_TOML)
        data["mesh"] = {"elements": 8, "planar": False}
        data["cases"]["values"] = [1.0]
        data["loads"][0].update(direction=list(direction), frame=frame, magnitude=magnitude,
                                unit="EI/L")
        scene = parse_scene(data)
        model = build_model(scene)
        result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
        assert result.converged, result.status
        return result.nodal_coordinates, scene.length

    m = np.array([0.3, 0.8, 0.5])
    follower, length = solved(m, "section", float(np.linalg.norm(m)))
    fixed_axes = _tip_section_frame(follower) @ m
    fixed, _ = solved(fixed_axes, "structure", float(np.linalg.norm(fixed_axes)))
    assert np.max(np.abs(follower[-12:-9] - fixed[-12:-9])) <= 1e-10 * length
    turned, _ = solved(m, "body", float(np.linalg.norm(m)))
    assert np.max(np.abs(follower[-12:-9] - turned[-12:-9])) > 1e-3 * length   # it follows
    in_plane, _ = solved((0.0, 1.0, 0.0), "section")
    about_y, _ = solved((0.0, 1.0, 0.0), "body")
    assert np.max(np.abs(in_plane - about_y)) <= 1e-12
