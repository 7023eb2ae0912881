"""The planar element (4 coordinates per node) against the 3D element it stands in for, and
the compiled gather-evaluate-scatter assembly against CasADi's virtual machine."""
import numpy as np
import pytest

from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.element.rotation import velocity_transformation_function
from ancf_opt.model.planar import NotPlanar, planar_model
from ancf_opt.scene import build_model, load_cases
from ancf_opt.statics.settings import ForwardSettings
from ancf_opt.validation.references import circular_arc_tip, elastica_tip_force

from conftest import DIAMETER, LENGTH, YOUNG

EI = YOUNG * np.pi * (DIAMETER / 2) ** 4 / 4
EA = YOUNG * np.pi * (DIAMETER / 2) ** 2
TIP_FORCE = {"loads": [{"kind": "force", "node": "tip", "direction": [0.0, 0.0, -1.0],
                        "magnitude": 5.0, "unit": "EI/L^2"}],
             "cases": {"parameter": "alpha", "values": [1.0]}}
GRAVITY = {"loads": [{"kind": "gravity", "direction": [0.0, 0.0, -1.0], "magnitude": 9.81},
                     {"kind": "force", "node": 3, "direction": [1.0, 0.0, 1.0],
                      "magnitude": 0.05}],
           "material": {"density": 40000.0}, "cases": {"parameter": "s", "values": [1.0]}}


def _solvers(scene):
    model = build_model(scene)
    return model, {element: ForwardSolver(model, ForwardSettings(element=element))
                   for element in ("planar", "spatial")}


def _tip(result):
    return result.nodal_coordinates[-12:-9]


@pytest.mark.parametrize("elements", [4, 16])
def test_planar_and_3d_elements_agree_on_the_rolling_up(make_scene, elements):
    """The same Kirchhoff energy on the manifold: the two differ only by the 3D element's
    director penalty, far below the discretization error (both checked against the arc)."""
    _, solvers = _solvers(make_scene(mesh={"elements": elements}))
    assert solvers["planar"].planar and not solvers["spatial"].planar
    for case in load_cases(make_scene(mesh={"elements": elements})):
        tips = {}
        for element, solver in solvers.items():
            result = solver.solve(case.loads)
            assert result.converged and result.failed_steps == 0, result.status
            tips[element] = _tip(result)
        exact = circular_arc_tip(case.value * np.pi / LENGTH, LENGTH)
        error = np.linalg.norm(tips["spatial"] - exact) / LENGTH
        assert np.linalg.norm(tips["planar"] - tips["spatial"]) / LENGTH < 1e-5
        assert error < (5e-2 if elements == 4 else 2e-4)
        assert np.linalg.norm(tips["planar"] - exact) / LENGTH < 1.1 * error + 1e-5


def test_planar_and_3d_elements_agree_under_forces_and_gravity(make_scene):
    scene = make_scene(mesh={"elements": 16}, **TIP_FORCE)
    _, solvers = _solvers(scene)
    u = load_cases(scene)[0].loads
    tips = {k: _tip(s.solve(u)) for k, s in solvers.items()}
    exact = elastica_tip_force(5.0 * EI / LENGTH**2, LENGTH, EI, EA)
    assert np.linalg.norm(tips["planar"] - exact) / LENGTH < 1e-4
    assert np.linalg.norm(tips["planar"] - tips["spatial"]) / LENGTH < 1e-6
    scene = make_scene(mesh={"elements": 8}, **GRAVITY)
    model, solvers = _solvers(scene)
    u = load_cases(scene)[0].loads
    results = {k: s.solve(u) for k, s in solvers.items()}
    assert all(r.converged for r in results.values())
    drop = LENGTH - abs(_tip(results["spatial"])[0])
    assert drop > 1e-3 * LENGTH   # gravity really bends it
    assert np.linalg.norm(results["planar"].nodal_coordinates
                          - results["spatial"].nodal_coordinates, np.inf) < 1e-6


def test_planar_results_are_3d_coordinates_on_the_manifold(make_scene):
    """r_y stays the plane normal, r_z the unit normal of r_x, and the 3D element started
    from the embedded planar equilibrium needs only a few Newton iterations (its
    directors yield to the moment by O(M / penalty))."""
    scene = make_scene(mesh={"elements": 8}, cases={"values": [1.0]})
    model, solvers = _solvers(scene)
    u = load_cases(scene)[0].loads
    result = solvers["planar"].solve(u)
    nodes = result.nodal_coordinates.reshape(-1, 12)
    t = nodes[:, 3:6] / np.linalg.norm(nodes[:, 3:6], axis=1, keepdims=True)
    assert np.allclose(nodes[:, 6:9], [0.0, 1.0, 0.0])
    assert np.allclose(nodes[:, 9:12], np.cross(t, nodes[:, 6:9]), atol=1e-14)
    assert np.allclose(result.free_coordinates, model.free_coordinates(result.nodal_coordinates))
    refined = solvers["spatial"].solve(u, guess=result.free_coordinates)
    assert refined.converged and refined.load_steps == 1 and refined.newton_iterations <= 5
    assert np.linalg.norm(_tip(refined) - _tip(result)) / LENGTH < 1e-5


def test_planar_load_sensitivity_is_the_3d_one(make_scene):
    """dp/du through the planar tangent and the derivative of the embedding equals the
    3D element's dp/du (same equilibrium to the penalty)."""
    scene = make_scene(mesh={"elements": 8}, cases={"values": [1.0]})
    _, solvers = _solvers(scene)
    u = load_cases(scene)[0].loads
    directions = np.eye(u.size)
    sensitivities = {k: s.load_sensitivity(s.solve(u), directions) for k, s in solvers.items()}
    scale = np.max(np.abs(sensitivities["spatial"]))
    assert np.max(np.abs(sensitivities["planar"] - sensitivities["spatial"])) < 1e-3 * scale


def test_planar_moment_is_the_3d_moment_on_the_manifold():
    """G of the planar element applied to de equals the 3D G applied to the embedded de."""
    from ancf_opt.scene import parse_scene
    from conftest import scene_dict
    model = build_model(parse_scene(scene_dict(mesh={"elements": 2})))
    planar = planar_model(model)
    rng = np.random.default_rng(3)
    e = planar.reference_coordinates + 0.05 * rng.standard_normal(planar.reference_coordinates.size)
    de_free = rng.standard_normal(planar.n_free)
    de_spatial = model.free_map.step(planar.spatial_step(e, de_free))
    de = planar.free_map.step(de_free)
    spatial = planar.spatial(e)
    for xi in (0.0, 1.0):
        length = model.properties[1, 0]
        omega_3d = np.array(velocity_transformation_function()(
            spatial[model.element_dofs[1]], xi, length)) @ de_spatial[model.element_dofs[1]]
        omega_planar = np.array(planar.velocity_transformation(
            e[planar.element_dofs[1]], xi, length)) @ de[planar.element_dofs[1]]
        assert np.allclose(omega_planar, omega_3d, atol=1e-12)


@pytest.mark.parametrize("changes, reason", [
    ({"elastic": {"model": "continuum"}}, "cross-section"),
    ({"loads": [{"kind": "force", "node": "tip", "direction": [0.0, 1.0, 0.0],
                 "magnitude": 1.0}]}, "not planar"),
    ({"loads": [{"kind": "force", "node": "tip", "direction": [0.0, 0.0, 1.0],
                 "magnitude": 1.0, "z": 0.005}]}, "off the centre line"),
    ({"mesh": {"planar": False}}, "not planar"),
])
def test_the_planar_element_is_chosen_only_where_it_is_exact(make_scene, changes, reason):
    scene = make_scene(**changes)
    model = build_model(scene)
    with pytest.raises(NotPlanar, match=reason):
        planar_model(model)
    assert not ForwardSolver(model).planar            # auto falls back to the 3D element
    with pytest.raises(ValueError, match="solver.element = \"planar\".*" + reason):
        ForwardSolver(model, ForwardSettings(element="planar"))


def test_cable_scenes_run_on_the_3d_element(make_scene):
    scene = make_scene(loads=[], cables=[{"name": "c", "offset": 0.005, "angle": 90.0,
                                          "guides": "channel", "tension": 1.0}],
                       cases={"parameter": "s", "values": [1.0]})
    with pytest.raises(NotPlanar, match="cables"):
        planar_model(build_model(scene))


def test_a_moment_off_the_plane_normal_is_refused_on_the_planar_element(make_scene):
    scene = make_scene(mesh={"elements": 4})
    solver = ForwardSolver(build_model(scene))
    u = load_cases(scene)[0].loads.copy()
    u[0] = 0.1
    with pytest.raises(ValueError, match="off the plane normal"):
        solver.solve(u)


def test_results_warm_start_across_elements(make_scene):
    scene = make_scene(mesh={"elements": 8})
    _, solvers = _solvers(scene)
    cases = load_cases(scene)
    first = solvers["planar"].solve(cases[0].loads)
    for solver in solvers.values():
        result = solver.solve(cases[1].loads, initial=first)
        assert result.converged
        exact = circular_arc_tip(cases[1].value * np.pi / LENGTH, LENGTH)
        assert np.linalg.norm(_tip(result) - exact) / LENGTH < 1e-3


@pytest.mark.parametrize("changes", [
    {}, GRAVITY, {"mesh": {"planar": False}},
    {"loads": [], "cases": {"parameter": "s", "values": [1.0]},
     "cables": [{"name": "c", "offset": 0.005, "angle": 30.0, "guides": "nodes",
                 "tension": 1.0}]}])
def test_compiled_assembly_matches_the_virtual_machine(make_scene, changes):
    """Residual, band and stresses from the compiled gather-evaluate-scatter loops equal
    those of the VM-mapped functions assembled in numpy, on both elements."""
    compiled = build_model(make_scene(solver={"compile": True}, **changes))
    vm = build_model(make_scene(**changes))
    u = load_cases(make_scene(**changes))[-1].loads
    pairs = [(compiled, vm)]
    try:
        pairs.append((planar_model(compiled), planar_model(vm)))
    except NotPlanar:
        pass
    rng = np.random.default_rng(5)
    for a, b in pairs:
        assert a.back_ends.assembly is not None and b.back_ends.assembly is None
        p = a.free_coordinates(a.reference_coordinates) + 1e-2 * rng.standard_normal(a.n_free)
        e = a.nodal_coordinates(p)
        de = 0.1 * rng.standard_normal(e.size)
        sigma = b.stresses(e, de)
        assert np.allclose(a.stresses(e, de), sigma, rtol=1e-12, atol=1e-9 * np.abs(sigma).max())
        r_a, band_a = a.residual_and_tangent(p, u, sigma)
        r_b, band_b = b.residual_and_tangent(p, u, sigma)
        assert np.allclose(r_a, r_b, rtol=0, atol=1e-12 * np.abs(r_b).max())
        assert np.allclose(band_a, band_b, rtol=0, atol=1e-12 * np.abs(band_b).max())
        assert np.allclose(a.residual(p, u), b.residual(p, u), rtol=0,
                           atol=1e-12 * np.abs(r_b).max())
