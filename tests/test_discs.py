"""Spacer discs (issue 23, item 1): rigid discs wider than the backbone carry the cable
holes and their weight; a disc-guided cable is checked against its discs, not against the
backbone's section."""
import dataclasses
import math

import meshio
import numpy as np
import pytest

from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.cli.solve import run_scene
from ancf_opt.output.registry import FORWARD_OUTPUTS, write_outputs
from ancf_opt.scene import SceneError, build_model, load_cases, parse_scene
from ancf_opt.validation.subsegment import RAO_ROBOT, rao_channel_tip, rao_holes, rao_scene, \
    rao_stiffness, subsegment_tendon_tip

from conftest import DIAMETER, LENGTH, YOUNG, scene_dict

BACKBONE = {"length": LENGTH, "outer_diameter": 0.0014}
"""A thin rod (1.4 mm, like a NiTi backbone) under the shipped robot's length."""


def thin_robot(cables, discs=None, **changes):
    data = scene_dict(geometry=BACKBONE, mesh={"elements": 8, "planar": False},
                      cables=cables, **changes)
    del data["loads"]
    if discs is not None:
        data["discs"] = discs
    return data


def test_a_tendon_far_outside_a_thin_backbone_runs_through_its_discs():
    """A 10 mm tendon on a 1.4 mm backbone: refused against the section, accepted through
    discs of radius 12 mm, and it bends the robot."""
    cable = {"offset": 0.01, "tension": 0.05}
    with pytest.raises(SceneError, match=r"cables\[0\]\.offset: .* outside the section"):
        parse_scene(thin_robot([cable]))
    scene = parse_scene(thin_robot([{**cable, "guides": "discs"}],
                                   {"at": "nodes", "radius": 0.012}))
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    assert result.converged
    # The cable passes a hole in every disc: its path is the polygon through them.
    assert model.cables[0].guides == scene.discs.positions


def test_discs_at_the_nodes_guide_a_cable_as_the_node_guides_do():
    """guides = "discs" with discs at the nodes holds the cable at the nodes' arc
    positions, and the discs (no gravity here) change nothing else: the same equilibrium
    to round-off as the scene without them. (The holes sit outside the 5 mm backbone, so
    the parser would refuse guides = "nodes" for the same offset.)"""
    data = scene_dict(mesh={"elements": 8, "planar": False},
                      geometry={"length": LENGTH, "outer_diameter": 0.01},
                      cables=[{"offset": 0.006, "angle": 30.0, "tension": 2.0,
                               "guides": "discs"}])
    del data["loads"]
    data["discs"] = {"at": "nodes", "radius": 0.009}
    with_discs = parse_scene(data)
    assert with_discs.cables[0].cable.guides == pytest.approx(
        [LENGTH * k / 8 for k in range(1, 9)], abs=1e-15)

    def solve(scene):
        model = build_model(scene)
        return ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    by_discs = solve(with_discs)
    by_nodes = solve(dataclasses.replace(with_discs, discs=None))
    assert by_discs.converged
    assert np.max(np.abs(by_nodes.nodal_coordinates - by_discs.nodal_coordinates)) <= 1e-15


@pytest.mark.parametrize("elements", [4, 8, 16])
def test_the_discs_weight_bends_the_cantilever_as_point_loads(elements):
    """Discs of mass m at every node of a horizontal cantilever under gravity, small
    deflection: the tip deflection is sum m g a^2 (3 L - a) / (6 EI) plus the rod's own
    w L^4 / (8 EI) (Euler-Bernoulli, exact for nodal loads on the cubic element)."""
    mass, density, g = 1e-7, 1e-6, 9.81
    data = scene_dict(mesh={"elements": elements}, material={"density": density},
                      discs={"at": "nodes", "radius": 0.02, "mass": mass},
                      loads=[{"kind": "gravity", "direction": [0, 0, -1], "magnitude": g,
                              "frame": "structure", "scaled": False}],
                      solver={"step_tolerance": 1e-13, "residual_tolerance": 1e-13})
    data["cases"] = {"values": [1.0]}
    scene = parse_scene(data)
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    ei = YOUNG * math.pi * DIAMETER**4 / 64
    a = np.array(scene.discs.positions)
    exact = (np.sum(mass * g * a**2 * (3 * LENGTH - a)) / (6 * ei)
             + density * math.pi * DIAMETER**2 / 4 * g * LENGTH**4 / (8 * ei))
    assert abs(-model.tip_position(result.nodal_coordinates)[2] - exact) <= 1e-9 * exact


@pytest.mark.parametrize("discs, cable, message", [
    ({"at": "nodes", "radius": 0.008}, {"offset": 0.01},
     r"cables\[0\]\.offset: the cable's hole in disc 1 .* beyond the disc's radius 0.008 m"),
    ({"at": [0.1, 0.1, 0.4], "radius": 0.012}, {"offset": 0.01},
     r"discs\.at\[1\]: 0.1 m is not beyond discs\.at\[0\] = 0.1 m"),
    ({"at": "nodes", "radius": -0.012}, {"offset": 0.01}, r"discs\.radius: must lie in"),
    ({"at": "nodes", "radius": 0.012, "mass": -1e-3}, {"offset": 0.01},
     r"discs\.mass: must lie in"),
    ({"at": "nodes", "radius": [0.012, 0.012]}, {"offset": 0.01},
     r"discs\.radius: give one number for all discs or one per disc \(8\), got 2"),
    ({"at": [0.1, 0.2], "radius": 0.012}, {"offset": 0.01},
     r"cables\[0\]\.termination: a cable guided by discs ends at one"),
    ({"at": [0.0, 0.4], "radius": 0.012}, {"offset": 0.01},
     r"discs\.at: arc positions must lie in \(0, 0.4\] m"),
    (None, {"offset": 0.01}, r"cables\[0\]\.guides: \"discs\" needs a \[discs\] table"),
    ({"at": "nodes", "radius": 0.012}, {"offset": 0.0005},
     r"cables\[0\]\.offset: the cable's hole in disc 1 .* inside the backbone \(outer radius "
     r"0.0007 m\)"),
])
def test_bad_discs_are_named(discs, cable, message):
    with pytest.raises(SceneError, match=message):
        parse_scene(thin_robot([{**cable, "guides": "discs", "tension": 0.1}], discs))


def test_the_discs_are_drawn_and_exported(tmp_path, monkeypatch):
    """shape_3d.png draws each cable in its own colour, dotted where slack; shapes.vtu
    holds a rim per disc and shape (part 1); three cases make a forward path, animated
    frame by frame (trajectory.gif)."""
    import ancf_opt.output.plots as plots
    from PIL import Image
    scene = parse_scene(thin_robot([{"offset": 0.01, "guides": "discs", "tension": 0.05},
                                    {"offset": 0.01, "angle": 180.0, "guides": "discs",
                                     "tension": 0.0}],
                                   {"at": "nodes", "radius": 0.012, "mass": 1e-4},
                                   cases={"parameter": "scale", "values": [0.5, 0.75, 1.0]}))
    run = run_scene(scene)
    figures = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path, dpi: figures.append(fig))
    outputs = tuple(o for o in FORWARD_OUTPUTS if o.file in ("shapes.vtu", "shape_3d.png"))
    write_outputs(outputs, scene, run, lambda name: tmp_path / name)
    (figure,) = figures
    dotted = [line for line in figure.axes[0].lines if line.get_linestyle() == ":"]
    assert len(dotted) == 3 + 1   # the slack cable in each case, and its legend entry
    cable_lines = [line for line in figure.axes[0].lines if line.get_linewidth() == 1.0
                   and len(line.get_xdata()) > 2]
    assert len({tuple(line.get_color()) for line in cable_lines}) == 2   # a colour a cable
    mesh = meshio.read(tmp_path / "shapes.vtu")
    part, shape = mesh.cell_data["part"][0], mesh.cell_data["shape"][0]
    rim_segments = 24   # disc_rings' points per rim
    assert np.sum(part == 1) == 3 * len(scene.discs.positions) * rim_segments
    assert set(shape[part == 1]) == {0, 1, 2}
    monkeypatch.undo()
    path = tuple(o for o in FORWARD_OUTPUTS if o.file == "trajectory.gif")
    write_outputs(path, scene, run, lambda name: tmp_path / name)
    with Image.open(tmp_path / "trajectory.gif") as animation:   # a frame per case
        assert animation.n_frames == 3


def benchmark_tip_error(elements: int, disc_count: int, reference: np.ndarray) -> float:
    """Tip error / L of the benchmark robot (validation/subsegment.py, ``rao_scene``)."""
    scene = parse_scene(rao_scene(elements, disc_count))
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    assert result.converged, result.status
    return float(np.linalg.norm(model.tip_position(result.nodal_coordinates) - reference)
                 / RAO_ROBOT["length"])


def test_the_benchmark_robot_matches_the_subsegment_cosserat_rod():
    """Against the subsegment Cosserat rod (validation/subsegment.py: tendons straight
    between the 20 discs' holes, solved by scipy): within 1e-4 L with one element per
    disc span, and converging at fourth order under refinement (the tip moves 0.21 m)."""
    discs = [round(0.02 * k, 12) for k in range(1, 21)]
    reference = subsegment_tendon_tip(rao_holes(), discs, *rao_stiffness())
    errors = [benchmark_tip_error(n, 20, reference) for n in (20, 40, 80)]
    assert errors[0] <= 1e-4
    assert all(coarse / fine >= 2**3.5 for coarse, fine in zip(errors, errors[1:]))


def test_many_discs_tend_to_the_channel_cable():
    """More and more discs (one per element) tend to the tendon in a continuous channel
    (the Rucker-Webster Cosserat model, validation/references.py) at second order."""
    reference = rao_channel_tip()
    errors = [benchmark_tip_error(n, n, reference) for n in (20, 40, 80)]
    assert errors[-1] <= 1e-3
    assert all(3.5 <= coarse / fine <= 4.5 for coarse, fine in zip(errors, errors[1:]))


def test_a_cable_in_a_tubes_bore_is_checked_against_the_bore():
    """A channel cable in the lumen of a tube (in_bore = true) lies below the inner
    radius; without the flag the same offset is refused as inside the bore."""
    tube = {"length": LENGTH, "outer_diameter": 0.02, "inner_diameter": 0.012}
    cable = {"offset": 0.004, "guides": "channel", "tension": 0.5}
    data = scene_dict(geometry=tube, cables=[cable])
    del data["loads"]
    with pytest.raises(SceneError, match=r"cables\[0\]\.offset: .* inside the bore of "
                                         r"element 1 .*in_bore = true puts it there"):
        parse_scene(data)
    data["cables"] = [{**cable, "in_bore": True}]
    scene = parse_scene(data)
    result = ForwardSolver(build_model(scene), scene.solver).solve(load_cases(scene)[0].loads)
    assert result.converged
    data["cables"] = [{**cable, "offset": 0.007, "in_bore": True}]
    with pytest.raises(SceneError, match=r"cables\[0\]\.offset: a cable in the bore runs "
                                         r".* outside the bore"):
        parse_scene(data)
    data["cables"] = [{**cable, "guides": "discs", "in_bore": True}]
    data["discs"] = {"at": "nodes", "radius": 0.02}
    with pytest.raises(SceneError, match=r"cables\[0\]\.in_bore: a cable guided by discs"):
        parse_scene(data)


@pytest.fixture(scope="module")
def rao_length_errors():
    from ancf_opt.validation.termination import rao_errors
    return [rao_errors(n)["length_errors_m"] for n in (20, 40, 80)]


def test_a_tendon_ending_at_the_tip_has_its_length_at_fourth_order(rao_length_errors):
    """Against the subsegment Cosserat rod's hole positions (validation/termination.py):
    the distal tendon's length error falls 16x per halving (measured 4.0e-7, 2.5e-8,
    1.6e-9 m at 20, 40, 80 elements)."""
    distal = [abs(e[1]) for e in rao_length_errors]
    assert distal[2] <= 5e-9
    assert np.log2(distal[0] / distal[1]) >= 3.5 and np.log2(distal[1] / distal[2]) >= 3.5


@pytest.mark.xfail(strict=True, reason="issue 34 item 4, open: the backbone's axial strain "
                   "jumps by T / EA at a mid-robot termination and the C1 node takes one "
                   "stretch (docs/model.md); the node's position, so the length, is first "
                   "order there")
def test_a_tendon_ending_mid_robot_has_its_length_at_fourth_order(rao_length_errors):
    proximal = [abs(e[0]) for e in rao_length_errors]
    assert np.log2(proximal[1] / proximal[2]) >= 3.5
