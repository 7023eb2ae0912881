"""Issue 36 item 3: a mesh with nodes at given arc positions (segments of any length,
cables ending anywhere) and markers at any arc position, checked against the subsegment
Cosserat rod (validation/subsegment.py) on the recorded robot's geometry."""
import itertools
import math

import numpy as np
import pytest

from ancf_opt.model.markers import Marker, marker_point, marker_positions
from ancf_opt.model.mesh import element_lengths, node_arc_positions
from ancf_opt.scene import SceneError, load_scene, parse_scene
from ancf_opt.scene.build import build_model, load_cases
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.validation.subsegment import subsegment_tendon_tip
from conftest import solve_tip

SEGMENTS = (0.06, 0.0625, 0.064)
ENDS = tuple(np.cumsum(SEGMENTS))
DISCS = [round(start + length * k / 10, 12) for start, length in zip((0.0,) + ENDS[:2],
                                                                      SEGMENTS)
         for k in range(1, 11)]
RADIUS, YOUNG, NU, OFFSET = 0.0005, 50e9, 0.3, 0.0045
ANGLES = (0.0, 90.0, 200.0)
"""[deg] the tendon of each segment in the section (a bend out of any one plane)."""


def test_nodes_sit_at_the_given_arc_positions_and_the_longest_element_is_shortest():
    """Every given position is a node; inside a stretch the elements are equal; no other
    distribution of the elements over the stretches has a shorter longest element."""
    length, at = 1.0, (0.1, 0.45)
    for elements in (3, 4, 7, 12):
        nodes = node_arc_positions(length, elements, at)
        assert nodes.size == elements + 1 and nodes[0] == 0.0 and nodes[-1] == length
        assert all(np.min(np.abs(nodes - s)) < 1e-15 for s in at)
        lengths = element_lengths(length, elements, at)
        np.testing.assert_allclose(np.diff(nodes), lengths, rtol=1e-13)
        stretches = np.diff([0.0, *at, length])
        best = min(max(stretches / np.array(c)) for c in itertools.product(
            range(1, elements + 1), repeat=3) if sum(c) == elements)
        assert max(lengths) == pytest.approx(best, rel=1e-14)
    assert element_lengths(0.4, 40)[0] == 0.4 / 40    # equal elements exactly L / n
    with pytest.raises(ValueError, match="at least 3"):
        node_arc_positions(length, 2, at)


def ftdcr_scene(elements: int, nodes_at, tensions, terminations=ENDS, markers=()) -> dict:
    """The recorded robot's geometry (three segments, 30 discs, one tendon per segment
    at ANGLES) under tensions [N], without gravity."""
    cables = [{"name": f"T{s + 1}", "offset": OFFSET, "angle": ANGLES[s],
               "termination": float(end), "guides": "discs", "tension": float(t)}
              for s, (t, end) in enumerate(zip(tensions, terminations))]
    return {"material": {"youngs_modulus": YOUNG, "poissons_ratio": NU},
            "geometry": {"length": float(ENDS[-1]), "outer_diameter": 2 * RADIUS},
            "mesh": {"elements": elements, "nodes_at": list(nodes_at)},
            "discs": {"at": DISCS, "radius": 0.0055}, "cables": cables,
            "markers": list(markers), "solver": {"compile": True}}


def subsegment_reference(tensions) -> np.ndarray:
    holes = [(t, end, (OFFSET * math.cos(math.radians(ANGLES[s])),
                       OFFSET * math.sin(math.radians(ANGLES[s]))))
             for s, (t, end) in enumerate(zip(tensions, ENDS))]
    area, inertia = math.pi * RADIUS**2, math.pi * RADIUS**4 / 4
    return subsegment_tendon_tip(holes, DISCS, YOUNG * area, YOUNG * inertia,
                                 YOUNG / (2 * (1 + NU)) * 2 * inertia)


@pytest.mark.parametrize("turn", [0.0, 35.0])
def test_segments_of_any_length_match_the_subsegment_rod(turn):
    """Segments of 60 / 62.5 / 64 mm with nodes at every disc (30 and 60 elements,
    graded) against the subsegment Cosserat rod: the tip (moved 19 mm) within 1e-6 L
    and converging at fourth order (measured 3.4e-7 L and 2.1e-8 L); the same robot
    turned about its axis (the tendons turned by ``turn`` deg) gives the turned tip. A
    uniform mesh cannot end the tendons at 60 and 122.5 mm at all; ending them at the
    nearest nodes of 30 equal elements puts the tip 0.78 mm off."""
    tensions = (1.5, 1.0, 0.8)
    length = ENDS[-1]
    reference = subsegment_reference(tensions)
    errors = []
    for per_span in (1, 2):
        data = ftdcr_scene(30 * per_span, DISCS[:-1], tensions)
        for cable in data["cables"]:
            cable["angle"] += turn
        tip = solve_tip(data)
        c, s = math.cos(math.radians(-turn)), math.sin(math.radians(-turn))
        # the base's body y, z are structure y, z here: turn the tip back about x
        tip = np.array([tip[0], c * tip[1] - s * tip[2], s * tip[1] + c * tip[2]])
        errors.append(float(np.linalg.norm(tip - reference)) / length)
    assert np.linalg.norm(reference[1:]) > 0.015
    assert errors[0] <= 1e-6 and errors[0] / errors[1] >= 2**3.5, errors
    uniform = np.linspace(0.0, length, 31)
    nearest = [float(uniform[np.argmin(np.abs(uniform - end))]) for end in ENDS]
    data = ftdcr_scene(30, (), tensions, nearest)
    data["discs"] = {"at": "nodes", "radius": 0.0055}
    off = float(np.linalg.norm(solve_tip(data) - reference))
    assert off > 5e-4, off


def test_a_termination_in_metres_must_be_a_node():
    """An arc-position termination off the mesh's nodes is refused, naming the key, the
    nearest node and the remedy; a node number still works."""
    data = ftdcr_scene(30, (), (0.5, 0.0, 0.0))
    data["discs"] = {"at": "nodes", "radius": 0.0055}
    with pytest.raises(SceneError, match=r"cables\[0\]\.termination: no node at 0\.06 m "
                                         r"\(the nearest is at 0\.0621\d* m\); list it in "
                                         r"mesh\.nodes_at"):
        parse_scene(data)
    data["cables"] = [{**c, "termination": 11} for c in data["cables"]]
    scene = parse_scene(data)
    assert scene.cables[0].cable.termination == pytest.approx(ENDS[-1] / 3)


@pytest.mark.parametrize("nodes_at, match", [
    ([0.06, 0.06], r"mesh\.nodes_at\[1\]: arc positions must increase strictly"),
    ([0.0], r"mesh\.nodes_at\[0\]: arc positions must increase strictly"),
    ([0.2], r"mesh\.nodes_at\[0\]: arc positions must increase strictly inside \(0, 0\.1865"),
    (["a"], r"mesh\.nodes_at\[0\]: expected a number"),
    ("0.06", r"mesh\.nodes_at: expected a list of arc positions"),
])
def test_bad_node_positions_are_named(nodes_at, match):
    data = ftdcr_scene(30, (), (0.5, 0.0, 0.0), (0.0621666, 0.1243333, ENDS[-1]))
    data["mesh"]["nodes_at"] = nodes_at
    data["cables"] = data["cables"][2:]
    data["discs"] = {"at": "nodes", "radius": 0.0055}
    with pytest.raises(SceneError, match=match):
        parse_scene(data)


def test_too_few_elements_for_the_node_positions_are_named():
    data = ftdcr_scene(2, (0.06, 0.1225), (0.0, 0.0, 0.5))
    data["cables"] = data["cables"][2:]
    data["discs"] = {"at": "nodes", "radius": 0.0055}
    with pytest.raises(SceneError, match=r"mesh\.elements: 2 elements cannot put a node at "
                                         r"each of the 2 mesh\.nodes_at \(at least 3"):
        parse_scene(data)


def test_markers_follow_the_centre_line_and_the_section_frame():
    """A marker at a node with no offset is the node; 8 mm beyond the tip it is the tip
    plus 8 mm along the tip's unit tangent; an offset along n2 at mid-element is the
    centre line plus the section frame's n2 there; the derivatives equal central
    differences; results list every marker by name."""
    markers = [{"name": "tip marker", "offset": [0.008, 0.0, 0.0]},
               {"name": "mid", "at": 0.03, "offset": [0.0, 0.002, -0.001]},
               {"name": "disc 5", "at": DISCS[4]}]
    data = ftdcr_scene(30, DISCS[:-1], (0.6, 0.4, 0.3), markers=markers)
    scene = parse_scene(data)
    model = build_model(scene)
    result = ForwardSolver(model, scene.solver).solve(load_cases(scene)[0].loads)
    e = result.nodal_coordinates
    positions = marker_positions(model, e, scene.markers)
    tip = e[-12:]
    np.testing.assert_allclose(positions[0], tip[:3] + 0.008 * tip[3:6]
                               / np.linalg.norm(tip[3:6]), atol=1e-15)
    np.testing.assert_allclose(positions[2], e[12 * 5:12 * 5 + 3], atol=1e-15)
    point = marker_point(model, e, scene.markers[1])
    centre = model.centre_line(e, np.array([0.03]))[0]
    assert np.linalg.norm(positions[1] - centre) == pytest.approx(math.hypot(0.002, 0.001),
                                                                 rel=1e-12)
    step = 1e-6
    for k in range(0, 24, 5):
        de = np.zeros(e.size)
        de[12 * point.element + k] = step
        central = (marker_point(model, e + de, scene.markers[1]).position
                   - marker_point(model, e - de, scene.markers[1]).position) / (2 * step)
        np.testing.assert_allclose(point.d_coordinates(e.size) @ de / step, central,
                                   atol=1e-8)
    for k in range(3):
        offset = np.array(scene.markers[1].offset)
        offset[k] += step
        plus = marker_point(model, e, Marker("m", 0.03, tuple(offset))).position
        offset[k] -= 2 * step
        minus = marker_point(model, e, Marker("m", 0.03, tuple(offset))).position
        np.testing.assert_allclose(point.d_offset[:, k], (plus - minus) / (2 * step),
                                   atol=1e-9)


def test_bad_markers_are_named():
    data = ftdcr_scene(30, DISCS[:-1], (0.6, 0.4, 0.3), markers=[{"at": 0.3}])
    with pytest.raises(SceneError, match=r"markers\[0\]\.at: 0\.3 m is not on the robot"):
        parse_scene(data)
    data["markers"] = [{"name": "a"}, {"name": "a", "at": 0.1}]
    with pytest.raises(SceneError, match=r"markers\[1\]\.name: 'a' is also"):
        parse_scene(data)
    data["markers"] = [{"offset": [0.0, 1.0]}]
    with pytest.raises(SceneError, match=r"markers\[0\]\.offset: expected three"):
        parse_scene(data)


def test_the_shipped_robot_has_nodes_at_its_segment_ends():
    """problems/ftdcr_v4.toml: nodes at 60 and 122.5 mm, and its tip marker."""
    scene = load_scene("problems/ftdcr_v4.toml")
    assert [m.name for m in scene.markers] == ["tip marker"]
    assert scene.node_arc_positions[10] == pytest.approx(0.06, abs=1e-15)
    assert scene.node_arc_positions[20] == pytest.approx(0.1225, abs=1e-15)
