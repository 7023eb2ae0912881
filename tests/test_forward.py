"""Forward statics against exact solutions: rolling-up arcs, elastica, chains of arcs."""
import numpy as np
import pytest

from ancf_opt.element.elastic import ContinuumModel, StructuralModel
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.statics.settings import ForwardSettings
from ancf_opt.loads import Moment
from ancf_opt.statics.banded import dense_tangent
from ancf_opt.model.beam import BeamModel
from ancf_opt.validation.references import circular_arc_tip, elastica_tip_force
from ancf_opt.scene import build_model, load_cases

from conftest import DIAMETER, LENGTH, YOUNG

EI = YOUNG * np.pi * (DIAMETER / 2) ** 4 / 4
EA = YOUNG * np.pi * (DIAMETER / 2) ** 2


def solve_cases(scene, settings=None):
    model = build_model(scene)
    solver = ForwardSolver(model, settings or scene.solver)
    out = []
    for case in load_cases(scene):
        result = solver.solve(case.loads)
        assert result.converged, result.status
        out.append((case, result))
    return out


def tip(result):
    return result.nodal_coordinates[-12:-9]


def rolling_up_errors(make_scene, elements, elastic=None):
    scene = make_scene(mesh={"elements": elements}, **({"elastic": elastic} if elastic else {}))
    return np.array([np.linalg.norm(tip(r) - circular_arc_tip(c.value * np.pi / LENGTH, LENGTH))
                     / LENGTH for c, r in solve_cases(scene)])


def test_rolling_up_structural_16_elements(make_scene):
    errors = rolling_up_errors(make_scene, 16)
    assert np.all(errors <= 2e-4), errors


def test_rolling_up_lambda_2_closes_the_circle(make_scene):
    scene = make_scene(cases={"values": [2.0]})
    (_, result), = solve_cases(scene)
    assert np.linalg.norm(tip(result)) / LENGTH < 2e-4
    # the tip tangent points back along +x after a full turn
    r_x = result.nodal_coordinates[-9:-6]
    assert np.allclose(r_x / np.linalg.norm(r_x), [1, 0, 0], atol=1e-3)


def test_rolling_up_structural_converges_at_order_3_or_more(make_scene):
    e8, e16, e32 = (rolling_up_errors(make_scene, n) for n in (8, 16, 32))
    order = np.log2(e8 / e32) / 2
    assert np.all(order >= 3.0), order


def test_full_integration_continuum_is_poisson_locked(make_scene):
    """The locking the remedies exist for: the plain SVK element bends far too little."""
    errors = rolling_up_errors(make_scene, 8, elastic={"model": "continuum",
                                                       "locking_remedy": "none"})
    assert np.all(errors > 0.2), errors


@pytest.mark.parametrize("alpha", [1.0, 5.0, 10.0])
def test_tip_force_matches_elastica(make_scene, alpha):
    scene = make_scene(loads=[{"kind": "force", "node": "tip", "direction": [0.0, 0.0, -1.0],
                               "magnitude": alpha, "unit": "EI/L^2"}],
                       cases={"parameter": "alpha", "values": [1.0]})
    (_, result), = solve_cases(scene)
    force = alpha * EI / LENGTH**2
    extensible = elastica_tip_force(force, LENGTH, EI, EA)
    inextensible = elastica_tip_force(force, LENGTH, EI)
    assert np.linalg.norm(tip(result) - extensible) / LENGTH <= 1e-4
    assert np.linalg.norm(tip(result) - inextensible) / LENGTH <= 3e-3


def test_hanging_robot_gives_the_rotated_answer(make_scene):
    a_o = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]  # paper Eq. 3
    base = np.array([0.1, -0.2, 0.3])
    scene = make_scene(base={"rotation": a_o, "position": base.tolist()})
    for case, result in solve_cases(scene):
        body_tip = circular_arc_tip(case.value * np.pi / LENGTH, LENGTH)
        expected = base + np.array(a_o) @ body_tip
        assert np.linalg.norm(tip(result) - expected) / LENGTH <= 2e-4


@pytest.mark.parametrize("method", ["displacement", "rootfinder"])
def test_inner_iterations_reach_the_same_equilibrium(make_scene, method):
    scene = make_scene(mesh={"elements": 4}, cases={"values": [0.5]})
    (_, reference), = solve_cases(scene)
    (_, other), = solve_cases(scene, ForwardSettings(method=method))
    assert np.allclose(other.nodal_coordinates, reference.nodal_coordinates, atol=1e-8)


def test_compiled_functions_give_the_same_answer(make_scene):
    scene = make_scene(mesh={"elements": 4}, cases={"values": [1.0]})
    (_, vm), = solve_cases(scene)
    scene = make_scene(mesh={"elements": 4}, cases={"values": [1.0]}, solver={"compile": True})
    (_, compiled), = solve_cases(scene)
    assert np.allclose(vm.nodal_coordinates, compiled.nodal_coordinates, atol=1e-12)


def test_warm_start_continues_from_a_previous_solution(make_scene):
    scene = make_scene(cases={"values": [1.0, 2.0]})
    model = build_model(scene)
    solver = ForwardSolver(model, scene.solver)
    first, second = load_cases(scene)
    half = solver.solve(first.loads)
    warm = solver.solve(second.loads, initial=half)
    cold = solver.solve(second.loads)
    assert warm.converged and cold.converged
    assert np.allclose(warm.nodal_coordinates, cold.nodal_coordinates, atol=1e-8)


def test_a_solve_out_of_budget_reports_failure(make_scene):
    scene = make_scene(cases={"values": [2.0]})
    model = build_model(scene)
    solver = ForwardSolver(model, ForwardSettings(max_iterations=5))
    result = solver.solve(load_cases(scene)[0].loads)
    assert not result.converged
    assert "budget" in result.status
    assert result.load_factor < 1.0
    assert result.residual_norm > 0


def test_non_finite_loads_are_rejected(make_scene):
    scene = make_scene()
    solver = ForwardSolver(build_model(scene))
    with pytest.raises(ValueError, match="finite"):
        solver.solve(np.array([0.0, np.nan, 0.0]))


def test_assembled_tangent_is_symmetric_and_exact_for_conservative_loads(make_scene):
    scene = make_scene(mesh={"elements": 3},
                       loads=[{"kind": "force", "node": "tip", "direction": [0.2, 0.5, -1.0],
                               "magnitude": 3.0, "unit": "EI/L^2"},
                              {"kind": "gravity", "direction": [0.0, 0.0, -1.0],
                               "magnitude": 9.81}],
                       cases={"values": [1.0]})
    model = build_model(scene)
    solver = ForwardSolver(model)
    (case,) = load_cases(scene)
    result = solver.solve(0.5 * case.loads)  # a deformed state, off equilibrium for case.loads
    p = result.free_coordinates
    _, band = model.residual_and_tangent(p, case.loads, model.stresses(result.nodal_coordinates))
    n = p.size
    dense = dense_tangent(band, model.half_bandwidth)
    h = 1e-7
    fd = np.column_stack([(model.residual(p + h * d, case.loads)
                           - model.residual(p - h * d, case.loads)) / (2 * h) for d in np.eye(n)])
    scale = np.max(np.abs(dense))
    assert np.allclose(dense, dense.T, atol=1e-9 * scale)
    assert np.allclose(dense, fd, atol=1e-5 * scale)


STIFF = {"youngs_modulus": 40.0e9, "poissons_ratio": 0.4, "density": 1200.0}


def test_gravity_on_a_horizontal_cantilever_matches_beam_theory(make_scene):
    """w = q L^4 / (8 EI) with q = rho g A; the stiff material keeps w / L ~ 1e-4 so that
    the linear solution is exact to ~1e-8 relative."""
    scene = make_scene(material=STIFF, cases={"values": [1.0]},
                       loads=[{"kind": "gravity", "direction": [0.0, 0.0, -1.0],
                               "magnitude": 9.81}])
    (_, result), = solve_cases(scene)
    area, inertia = np.pi * 0.01**2, np.pi * 0.01**4 / 4
    deflection = 1200.0 * 9.81 * area * LENGTH**4 / (8 * STIFF["youngs_modulus"] * inertia)
    assert np.isclose(-tip(result)[2], deflection, rtol=1e-3)


def test_gravity_stretches_a_hanging_robot(make_scene):
    """A rod hanging along -Z stretches by rho g L^2 / (2 E) under its own weight."""
    hanging = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # body x -> -Z
    scene = make_scene(base={"rotation": hanging}, cases={"values": [1.0]},
                       loads=[{"kind": "gravity", "direction": [0.0, 0.0, -1.0],
                               "magnitude": 9.81, "frame": "structure"}])
    (_, result), = solve_cases(scene)
    stretch = 1200.0 * 9.81 * LENGTH**2 / (2 * YOUNG)
    assert np.allclose(tip(result), [0.0, 0.0, -(LENGTH + stretch)], atol=1e-3 * stretch)


def test_tubular_section_bends_with_the_annulus_stiffness(make_scene):
    scene = make_scene(geometry={"inner_diameter": 0.012}, cases={"values": [1.0]},
                       loads=[{"kind": "moment", "node": "tip", "direction": [0.0, 1.0, 0.0],
                               "magnitude": 0.05}])
    (_, result), = solve_cases(scene)
    inertia = np.pi * (0.01**4 - 0.006**4) / 4
    exact = circular_arc_tip(0.05 / (YOUNG * inertia), LENGTH)
    assert np.linalg.norm(tip(result) - exact) / LENGTH <= 2e-4


def test_fixed_coordinates_are_held(make_scene):
    scene = make_scene(boundary={"clamp": [1], "fix": [{"node": 9, "coordinates": ["r"]}]},
                       cases={"values": [0.5]})
    (_, result), = solve_cases(scene)
    node9 = result.nodal_coordinates[12 * 8:12 * 8 + 3]
    assert np.allclose(node9, [LENGTH / 2, 0.0, 0.0])


@pytest.mark.parametrize("element, order", [("spatial", 0), ("spatial", 1), ("spatial", 2),
                                            ("planar", 0), ("planar", 1)])
def test_predictors_reach_the_same_equilibrium(make_scene, element, order):
    """The tangent predictor (default) and extrapolation of any order, from small and
    full first steps, end at the same closed circle. (On the planar element, quadratic
    extrapolation from a full first step lands on another equilibrium of this 4-element
    circle, of higher energy: 22.3 J against 15.1 J; it is not asserted.)"""
    scene = make_scene(mesh={"elements": 4}, cases={"values": [2.0]})
    (_, reference), = solve_cases(scene, ForwardSettings(element=element))
    for step in (1.0 / 64, 1.0):
        for settings in (ForwardSettings(element=element, predictor="extrapolation",
                                         predictor_order=order, initial_load_step=step),
                         ForwardSettings(element=element, initial_load_step=step)):
            (_, other), = solve_cases(scene, settings)
            assert np.allclose(other.nodal_coordinates, reference.nodal_coordinates,
                               atol=1e-8)


def test_one_compiled_library_serves_every_mesh_size(make_scene, tmp_path, monkeypatch):
    """The element count is data: a second mesh size compiles nothing new, and its answer
    is the VM's."""
    monkeypatch.setenv("ANCF_OPT_CACHE", str(tmp_path))
    tips = {}
    for elements in (3, 5):
        scene = make_scene(mesh={"elements": elements}, cases={"values": [1.0]},
                           solver={"compile": True})
        (_, compiled), = solve_cases(scene)
        if elements == 3:
            libraries = sorted(tmp_path.glob("*.so"))
            assert libraries
        tips[elements] = compiled.nodal_coordinates
    assert sorted(tmp_path.glob("*.so")) == libraries
    (_, vm), = solve_cases(make_scene(mesh={"elements": 5}, cases={"values": [1.0]}))
    assert np.allclose(tips[5], vm.nodal_coordinates, atol=1e-12)


def test_the_load_sensitivity_is_the_derivative_of_the_equilibrium(make_scene):
    """dp/du by the implicit function theorem against central differences of converged
    forward solves (warm-started, tight tolerances)."""
    scene = make_scene(mesh={"elements": 6}, cases={"values": [1.0]})
    model = build_model(scene)
    solver = ForwardSolver(model, ForwardSettings(step_tolerance=1e-12,
                                                  residual_tolerance=1e-12))
    u = load_cases(scene)[0].loads
    result = solver.solve(u)
    direction = np.zeros(model.n_load_parameters)
    direction[1] = 1e-3                                   # about the moment axis, N m
    h = 1e-2
    plus, minus = (solver.solve(u + s * h * direction, initial=result) for s in (1, -1))
    fd = (plus.free_coordinates - minus.free_coordinates) / (2 * h)
    exact = solver.load_sensitivity(result, direction[:, None])[:, 0]
    assert np.allclose(exact, fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max())


def arc_nodal_coordinates(curvature, length, nodes):
    """Nodes on a planar arc bending about +y, gradients = the rotated body axes."""
    e = []
    for s in np.linspace(0.0, length, nodes):
        phi = curvature * s
        rot = np.array([[np.cos(phi), 0, np.sin(phi)], [0, 1, 0], [-np.sin(phi), 0, np.cos(phi)]])
        e.append(np.concatenate([circular_arc_tip(curvature, s), rot[:, 0], rot[:, 1], rot[:, 2]]))
    return np.concatenate(e)


@pytest.mark.parametrize("elastic", [StructuralModel(), ContinuumModel(locking_remedy="split_axial")],
                         ids=["structural", "continuum"])
def test_curved_reference_is_stress_free(elastic):
    n, kappa0 = 8, 0.5 * np.pi / LENGTH
    e0 = arc_nodal_coordinates(kappa0, LENGTH, n + 1)
    fixed = np.zeros(e0.size, bool)
    fixed[:12] = True
    model = BeamModel(e0, np.tile([LENGTH / n, YOUNG, 0.4, DIAMETER / 2, 0.0], (n, 1)), elastic,
                      fixed, [Moment(element=n - 1, xi=1.0)])
    assert np.max(np.abs(model.residual(model.free_coordinates(e0), np.zeros(3)))) < 1e-9


def test_curved_reference_bends_by_the_moment_only():
    """A quarter-circle reference under M: the exact shape is an arc of kappa0 + M / EI."""
    n, kappa0 = 16, 0.5 * np.pi / LENGTH
    e0 = arc_nodal_coordinates(kappa0, LENGTH, n + 1)
    fixed = np.zeros(e0.size, bool)
    fixed[:12] = True
    model = BeamModel(e0, np.tile([LENGTH / n, YOUNG, 0.4, DIAMETER / 2, 0.0], (n, 1)),
                      StructuralModel(), fixed, [Moment(element=n - 1, xi=1.0)])
    moment = 0.5 * np.pi * EI / LENGTH
    result = ForwardSolver(model).solve(np.array([0.0, moment, 0.0]))
    assert result.converged, result.status
    exact = circular_arc_tip(kappa0 + moment / EI, LENGTH)
    assert np.linalg.norm(tip(result) - exact) / LENGTH <= 2e-4


def test_a_failed_step_is_retried_shorter_not_repeated(make_scene, monkeypatch):
    """The continuum closed circle at 16 elements fails its step from load factor 0.5 to
    the end; the retry must be a shorter step (the nominal increment had grown beyond
    what was left of the path, and halving it used to retry the same clipped step)."""
    scene = make_scene(mesh={"elements": 16}, cases={"values": [2.0]},
                       elastic={"model": "continuum"})
    solver = ForwardSolver(build_model(scene), scene.solver)
    attempts = []
    newton = ForwardSolver._newton

    def recorded(self, p, sigma, u, residual_limit, step_limit):
        outcome = newton(self, p, sigma, u, residual_limit, step_limit)
        attempts.append((u.copy(), outcome.converged))
        return outcome

    monkeypatch.setattr(ForwardSolver, "_newton", recorded)
    result = solver.solve(load_cases(scene)[0].loads)
    assert result.converged and result.failed_steps >= 1
    for (u, converged), (u_next, _) in zip(attempts, attempts[1:]):
        assert converged or not np.array_equal(u, u_next)


def test_the_centre_line_between_nodes_lies_on_the_exact_circle():
    """BeamModel.centre_line reads the centre line anywhere (issue 34: only at nodes):
    at the nodes it is the nodes; under a tip moment pi EI / L the exact shape is a
    half circle of radius L / pi, which 12 points per element of 16 elements follow to
    5e-5 of it (measured 1.6e-5: the solve's error and the interpolation's; 2.5e-4 on 8
    elements, fourth order)."""
    import tomllib
    from conftest import GOOD_TOML
    from ancf_opt.scene import build_model, load_cases, parse_scene
    data = tomllib.loads(GOOD_TOML)
    data["mesh"]["elements"] = 16
    data["cases"]["values"] = [1.0]
    scene = parse_scene(data)
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    assert result.converged
    e, length = result.nodal_coordinates, scene.length
    nodes = model.centre_line(e, np.linspace(0.0, length, 17))
    assert np.allclose(nodes, model.node_positions(e), rtol=0, atol=1e-15)
    points = model.centre_line(e, np.linspace(0.0, length, 193))
    radius = length / np.pi
    centre = points[0] - radius * np.array([0.0, 0.0, 1.0])   # it bends towards -z
    assert np.max(np.abs(np.linalg.norm(points - centre, axis=1) - radius)) <= 5e-5 * radius
    with pytest.raises(ValueError, match=r"arc: reference arc positions in \[0, L"):
        model.centre_line(e, [length * 1.01])
