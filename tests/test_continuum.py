"""The continuum element under refinement: what it converges to, and why split_axial with
the paper's moment did not (issue 14)."""
import numpy as np
import pytest

from ancf_opt.element.elastic import ContinuumModel
from ancf_opt.element.kinematics import straight_nodal_coordinates
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.model.beam import BeamModel, ElementFunctions
from ancf_opt.scene import build_model, load_cases, parse_scene
from ancf_opt.validation.paper_problems import stepped_robot_director_rod_tip, \
    stepped_robot_scene
from ancf_opt.validation.references import circular_arc_tip, director_rod_arc_tip, \
    director_rod_chain_tip, elastica_tip_force

from conftest import DIAMETER, LENGTH, NU, YOUNG, scene_dict
from test_forward import arc_nodal_coordinates

EI = YOUNG * np.pi * (DIAMETER / 2) ** 4 / 4


def _tip(result):
    return result.nodal_coordinates[-12:-9]


def test_the_director_rod_reference_contains_the_exact_arc_and_the_svk_rod():
    """Rigid sections with the fibre stretch give the linear rod (k = M / EI, no
    stretch: the exact arc); with Green-Lagrange fibres the curvature rises by O((kR)^2)
    and the centre line shortens, and section stretch moves both further."""
    for lam in (0.5, 1.0, 2.0):
        moment = lam * np.pi * EI / LENGTH
        arc = circular_arc_tip(moment / EI, LENGTH)
        tip, state = director_rod_arc_tip(moment, YOUNG, NU, DIAMETER / 2, 0.0, LENGTH,
                                          "stretch", section_stretch=False)
        assert np.allclose(state, [1.0, moment / EI, 1.0, 1.0], rtol=1e-13)
        assert np.linalg.norm(tip - arc) < 1e-12 * LENGTH
        _, svk = director_rod_arc_tip(moment, YOUNG, NU, DIAMETER / 2, 0.0, LENGTH,
                                      "green_lagrange", section_stretch=False)
        k_r = moment / EI * DIAMETER / 2
        assert 0.5 * k_r**2 < svk[1] / (moment / EI) - 1 < 1.5 * k_r**2
        assert svk[0] < 1.0
        _, stretched = director_rod_arc_tip(moment, YOUNG, NU, DIAMETER / 2, 0.0, LENGTH)
        assert stretched[3] < 1.0 < stretched[2]     # the section narrows in z, widens in y


def _rolling_up(make_scene, elements, **elastic):
    scene = make_scene(mesh={"elements": elements}, cases={"values": [1.0]},
                       elastic={"model": "continuum", **elastic})
    model = build_model(scene)
    return model, ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)


@pytest.mark.parametrize("remedy, axial", [("fibre_stretch", "stretch"),
                                           ("split_axial", "green_lagrange")])
def test_the_continuum_element_converges_to_its_director_rod_limit(make_scene, remedy, axial):
    """Against the limit of its own kinematics and material the element converges at
    second order or better (measured: 1.0e-2, 1.1e-3, 2.3e-4 L at 16, 32, 64 elements,
    lambda = 1, fibre_stretch); against the linear rod's arc it cannot, by the section's
    stretch and, with Green-Lagrange fibres, the material's difference."""
    moment = np.pi * EI / LENGTH
    limit, _ = director_rod_arc_tip(moment, YOUNG, NU, DIAMETER / 2, 0.0, LENGTH, axial)
    errors = []
    for elements in (16, 32):
        _, result = _rolling_up(make_scene, elements, locking_remedy=remedy)
        assert result.converged, result.status
        errors.append(np.linalg.norm(_tip(result) - limit) / LENGTH)
    assert errors[1] < 2e-3
    assert errors[0] / errors[1] > 4.0, errors


@pytest.mark.parametrize("diameter, nu", [(DIAMETER / 4, NU), (DIAMETER, 0.49)],
                         ids=["slender", "nearly incompressible"])
def test_slender_and_nearly_incompressible_sections_do_not_lock(make_scene, diameter, nu):
    """The linear director field shortens between the nodes of a bent element; with the
    section's in-plane strains on the full 5-point rule that costs energy against
    bending as k^2 l^4 / R^2 (and as lambda + 2 mu), and the element locks (measured at
    32 elements, lambda = 1: 7.8e-3 L from the director rod at D / 4, 4.2e-3 L at nu =
    0.49). On the 2-point rule the shortening is taken out by the nodal directors."""
    radius = diameter / 2
    moment = np.pi * YOUNG * np.pi * radius**4 / 4 / LENGTH
    limit, _ = director_rod_arc_tip(moment, YOUNG, nu, radius, 0.0, LENGTH, "stretch")
    errors = {}
    for points in (2, 5):
        scene = make_scene(mesh={"elements": 32}, cases={"values": [1.0]},
                           geometry={"length": LENGTH, "outer_diameter": diameter},
                           material={"poissons_ratio": nu},
                           elastic={"model": "continuum", "in_plane_points": points})
        result = ForwardSolver(build_model(scene), scene.solver).solve(
            load_cases(scene)[0].loads)
        assert result.converged, result.status
        errors[points] = np.linalg.norm(_tip(result) - limit) / LENGTH
    assert errors[2] < 1.5e-3, errors
    assert errors[5] > 2 * errors[2], errors


@pytest.mark.parametrize("points", [1, 2, 5])
def test_the_in_plane_rule_leaves_only_the_rigid_body_modes(points):
    """A free element's tangent at the reference has six zero eigenvalues, the rigid
    motions, whatever rule integrates the in-plane strains: the reduced rule adds no
    zero-energy mode."""
    e0 = straight_nodal_coordinates(np.zeros(3), np.eye(3), np.array([0.0, 0.025]))
    props = np.array([0.025, YOUNG, NU, DIAMETER / 2, 0.0])
    f = ElementFunctions.build(ContinuumModel(in_plane_points=points))
    _, tangent = f.tangent(e0, e0, props, f.stress(e0, e0, props, np.zeros(24)))
    eigenvalues = np.abs(np.linalg.eigvalsh(np.array(tangent)))
    assert np.sum(eigenvalues < 1e-9 * eigenvalues.max()) == 6
    assert np.sort(eigenvalues)[6] > 1e-7 * eigenvalues.max()


def test_the_in_plane_rule_is_refused_where_it_does_not_apply(make_scene):
    from ancf_opt.scene import SceneError
    with pytest.raises(SceneError, match="elastic.in_plane_points: only for"):
        make_scene(elastic={"model": "continuum", "locking_remedy": "none",
                            "in_plane_points": 2})
    with pytest.raises(SceneError, match="elastic.in_plane_points: must be >= 1"):
        make_scene(elastic={"model": "continuum", "in_plane_points": 0})
    with pytest.raises(SceneError, match="elastic.axial_points: must be >= 1"):
        make_scene(elastic={"model": "continuum", "axial_points": 0})


def test_the_papers_moment_shears_the_loaded_element_and_the_section_moment_does_not(
        make_scene):
    """G of J_e = [r_x, r_y, r_z] turns the tip's directors against its centre line (a
    boundary layer that doubles with each refinement); the section frame's G keeps them
    normal."""
    shear = {}
    for frame in ("gradients", "section"):
        _, result = _rolling_up(make_scene, 32, moment_frame=frame)
        tip_node = result.nodal_coordinates[-12:]
        t = tip_node[3:6] / np.linalg.norm(tip_node[3:6])
        shear[frame] = abs(t @ tip_node[9:12])
    assert shear["gradients"] > 0.1, shear
    assert shear["section"] < 1e-3, shear


def test_a_bad_moment_frame_is_refused(make_scene):
    from ancf_opt.scene import SceneError
    with pytest.raises(SceneError, match="elastic.moment_frame"):
        make_scene(elastic={"model": "continuum", "moment_frame": "body"})


def test_the_cross_section_deformation_converges_to_the_director_rod():
    """The section's area change a b - 1 and ovalization a - b per element, against the
    director rod's transverse stretches (a, b): second-order convergence at mid-robot and
    close at 16 elements already, because they are sampled where the energy sees the
    section; the nodal directors, which lengthen to offset their interpolation's
    O((k l)^2) shortening, are 3e-3 off at 16 elements."""
    from ancf_opt.model.strain import cross_section_deformation
    _, (_, _, a, b) = director_rod_arc_tip(np.pi * EI / LENGTH, YOUNG, NU, DIAMETER / 2, 0.0,
                                           LENGTH)
    errors = []
    for elements in (16, 32):
        scene = parse_scene(scene_dict(mesh={"elements": elements}, cases={"values": [1.0]},
                                       elastic={"model": "continuum"}))
        model = build_model(scene)
        result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
        section = cross_section_deformation(model, result.nodal_coordinates)
        middle = elements // 2
        assert section.arc[middle] == pytest.approx((middle + 0.5) * LENGTH / elements)
        assert abs(section.shear[middle]) < 1e-8
        errors.append((abs(section.area_change[middle] - (a * b - 1)),
                       abs(section.ovalization[middle] - (a - b))))
    for coarse, fine in zip(*errors):
        assert coarse / fine > 3.5, errors
    assert max(errors[0]) < 1e-5, errors


def test_only_the_continuum_model_reports_its_cross_section(tmp_path):
    import json
    from ancf_opt.cli.commands import main
    from conftest import GOOD_TOML
    for model, expect in (("structural", False), ("continuum", True)):
        scene = tmp_path / f"{model}.toml"
        scene.write_text(GOOD_TOML + f'[elastic]\nmodel = "{model}"\n')
        out = tmp_path / model
        assert main(["solve", str(scene), "--out", str(out)]) == 0
        cases = json.loads((out / "result.json").read_text())["cases"]
        assert all((c["cross_section"] is not None) == expect for c in cases)
        assert (out / "cross_section.png").exists() == expect
        if expect:
            assert len(cases[1]["cross_section"]["area_change"]) == 4   # per element


@pytest.mark.parametrize("remedy", ["none", "poisson_free"] + [
    pytest.param(remedy, marks=pytest.mark.slow)   # the same closed form, other strains
    for remedy in ("split_axial", "fibre_stretch", "centreline_poisson")])
@pytest.mark.parametrize("radii", [(0.01, 0.0), (0.008, 0.005)], ids=["solid", "tube"])
def test_the_closed_form_section_integral_is_the_exact_quadrature(remedy, radii):
    """On a straight element the Green-Lagrange integrand is a polynomial of degree 4 in
    (y, z), which the 3 x 5 section rule integrates exactly: the closed form (area,
    second, fourth and mixed moments) must give the same energy, forces and tangent, in
    any rigid placement and any deformation."""
    rng = np.random.default_rng(7)
    rotation = np.linalg.qr(rng.standard_normal((3, 3)))[0]
    rotation *= np.sign(np.linalg.det(rotation))
    e0 = straight_nodal_coordinates(rng.standard_normal(3), rotation, np.array([0.0, 0.05]))
    e = e0 + 0.03 * rng.standard_normal(24)
    props = np.array([0.05, 2e6, 0.45, *radii])
    values = []
    for integral in ("quadrature", "closed_form"):
        f = ElementFunctions.build(ContinuumModel(locking_remedy=remedy,
                                                  section_integral=integral))
        sigma = f.stress(e, e0, props, np.zeros(24))
        forces, tangent = f.tangent(e, e0, props, sigma)
        values.append([float(f.energy(e, e0, props)), np.array(forces), np.array(tangent)])
    for quadrature, closed in zip(*values):
        assert np.max(np.abs(closed - quadrature)) <= 1e-12 * np.max(np.abs(quadrature))
    assert values[0][0] > 0


def test_a_curved_reference_integrates_the_section_by_quadrature_unless_told_otherwise():
    n = 4
    properties = np.tile([LENGTH / n, YOUNG, NU, DIAMETER / 2, 0.0], (n, 1))
    straight = build_model(parse_scene(scene_dict(mesh={"elements": n},
                                                  elastic={"model": "continuum"})))
    assert straight.elastic.section_integral == "closed_form"
    e0 = arc_nodal_coordinates(0.5 * np.pi / LENGTH, LENGTH, n + 1)
    fixed = np.zeros(e0.size, bool)
    fixed[:12] = True
    curved = BeamModel(e0, properties, ContinuumModel(), fixed)
    assert curved.elastic.section_integral == "quadrature"
    # Asked for explicitly where it does not hold, the closed form is refused, not swapped.
    with pytest.raises(ValueError, match="elastic.section_integral: the closed form holds "
                                         "for a straight reference only"):
        BeamModel(e0, properties, ContinuumModel(section_integral="closed_form"), fixed)
    with pytest.raises(ValueError, match="elastic.section_integral"):
        ContinuumModel(section_integral="analytic")



def test_the_director_rod_chain_of_equal_segments_is_one_director_rod_arc():
    moment = np.pi * EI / LENGTH
    whole, _ = director_rod_arc_tip(moment, YOUNG, NU, DIAMETER / 2, 0.0, LENGTH)
    chain = director_rod_chain_tip(moment, YOUNG, NU, np.full(4, DIAMETER / 2), np.zeros(4),
                                   np.full(4, LENGTH / 4))
    assert np.linalg.norm(chain - whole) < 1e-12 * LENGTH


def test_the_stepped_continuum_robot_converges_to_the_director_rod_chain():
    """The continuum stepped robot (issue 14): 0.33 L off at one element per segment,
    converging to the chain of director-rod arcs as the segments are refined."""
    errors = []
    for per_segment in (2, 4):
        scene = parse_scene(stepped_robot_scene(per_segment, lambdas=(0.5,),
                                                elastic={"model": "continuum"}))
        result = ForwardSolver(build_model(scene), scene.solver).solve(
            load_cases(scene)[0].loads)
        assert result.converged, result.status
        exact = stepped_robot_director_rod_tip(float(load_cases(scene)[0].loads[1]))
        errors.append(np.linalg.norm(_tip(result) - exact) / LENGTH)
    assert errors[1] < 0.25 * errors[0] and errors[1] < 3e-3


def test_the_shearable_elastica_is_timoshenkos_cantilever_for_a_small_force():
    """Reissner's planar rod: for a small tip force the deflection is F L^3 / (3 EI) +
    F L / GA (Timoshenko's cantilever, shear coefficient 1); a stiff shear gives the
    extensible elastica back."""
    ea = YOUNG * np.pi * (DIAMETER / 2) ** 2
    ga = ea / (2 * (1 + NU))
    force = 1e-4 * EI / LENGTH**2
    tip = elastica_tip_force(force, LENGTH, EI, ea, ga)
    timoshenko = force * LENGTH**3 / (3 * EI) + force * LENGTH / ga
    assert abs(-tip[2] - timoshenko) <= 1e-5 * timoshenko
    large = 100 * EI / LENGTH**2
    stiff = elastica_tip_force(large, LENGTH, EI, ea, 1e12 * ga)
    assert np.linalg.norm(stiff - elastica_tip_force(large, LENGTH, EI, ea)) < 1e-8 * LENGTH
