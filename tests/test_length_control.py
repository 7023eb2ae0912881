"""Cables commanded by length (issue 23): the tensions that realize given cable lengths,
slack cables at exactly zero tension, and elastic tendons, against closed forms and
against the tension-controlled solve they must reproduce."""
import math

import jsonschema
import numpy as np
import pytest

from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.statics.length_control import LengthCommand, solve_by_length
from ancf_opt.cli.solve import run_inverse_scene, run_scene
from ancf_opt.scene import SceneError, build_model, load_cases, parse_scene

from conftest import DIAMETER, LENGTH, SCHEMA, YOUNG, scene_dict

EA = YOUNG * math.pi * DIAMETER**2 / 4
TIGHT = {"step_tolerance": 1e-12, "residual_tolerance": 1e-12, "length_tolerance": 1e-13,
         "compile": True}
TENSIONS = (2.0, 1.0, 0.5)
"""[N] of three cables at 0, 120 and 240 deg (offset 6 mm, discs at the nodes)."""


def robot(cables, elements=8, planar=False, turn=0.0):
    """A straight 3D robot with only these cables (turned by ``turn`` deg about its
    axis): (model, solver, load vector u of its case)."""
    data = scene_dict(mesh={"elements": elements, "planar": planar}, solver=TIGHT,
                      cables=[{**c, "angle": c.get("angle", 0.0) + turn} for c in cables])
    del data["loads"], data["cases"]
    scene = parse_scene(data)
    model = build_model(scene)
    return model, ForwardSolver(model, scene.solver), load_cases(scene)[0].loads


def three_cables(turn=0.0):
    return robot([{"offset": 0.006, "angle": a, "tension": t}
                  for a, t in zip((0.0, 120.0, 240.0), TENSIONS)], turn=turn)


def commands_of(model, e, margins=(0.0, 0.0, 0.0)):
    """Length commands that reel in what the cables shortened to at e, minus margins [m]
    (a positive margin commands the cable longer)."""
    rest = model.cable_lengths(model.reference_coordinates)
    lengths = model.cable_lengths(e)
    return tuple(LengthCommand(k, rest[k], rest[k] - lengths[k] - margins[k])
                 for k in range(len(lengths)))


def zero_tensions(model, u):
    u = u.copy()
    u[model.load_terms.cable_slots] = 0.0
    return u


@pytest.mark.parametrize("turn", [0.0, 30.0])
def test_tensions_to_lengths_and_back_is_the_same_equilibrium(turn):
    """Tensions -> equilibrium -> lengths -> forward by length: the same coordinates to
    1e-9 relative and the same tensions to 1e-9 N, with the robot turned about its axis
    or not."""
    model, solver, u = three_cables(turn)
    by_tension = solver.solve(u)
    assert by_tension.converged
    solved = solve_by_length(solver, zero_tensions(model, u),
                             commands_of(model, by_tension.nodal_coordinates))
    assert solved.converged, solved.status
    assert np.max(np.abs(solved.tensions - TENSIONS)) <= 1e-9
    e, reference = solved.forward.nodal_coordinates, by_tension.nodal_coordinates
    assert np.max(np.abs(e - reference)) <= 1e-9 * np.max(np.abs(reference))
    assert not solved.slack.any() and solved.complementarity <= 1e-10


def test_a_cable_commanded_longer_than_its_path_is_slack_at_exactly_zero_tension():
    model, solver, u = three_cables()
    taut = solver.solve(u)
    commands = commands_of(model, taut.nodal_coordinates, margins=(0.0, 0.0, 1e-3))
    solved = solve_by_length(solver, zero_tensions(model, u), commands)
    assert solved.converged, solved.status
    assert solved.tensions[2] == 0.0 and list(solved.slack) == [False, False, True]
    assert solved.gaps[2] > 0 and solved.complementarity <= 1e-10
    # The same as the two taut cables commanded alone, the third left at zero tension.
    alone = solve_by_length(solver, zero_tensions(model, u), commands[:2])
    assert np.max(np.abs(alone.tensions - solved.tensions[:2])) <= 1e-9
    assert np.max(np.abs(alone.forward.nodal_coordinates
                         - solved.forward.nodal_coordinates)) <= 1e-12


def test_an_antagonistic_pair_shortened_alike_is_the_pretensioned_straight_robot():
    """Two cables at 0 and 180 deg, each reeled in by Delta: no bending, the rod shortened
    by Delta, so T = Delta EA / (2 L) on each (the rod's axial strain is exact in the
    structural element); the tension solve under that T gives the same robot."""
    model, solver, u = robot([{"offset": 0.006, "angle": 0.0, "tension": 0.0},
                              {"offset": 0.006, "angle": 180.0, "tension": 0.0}])
    rest = model.cable_lengths(model.reference_coordinates)
    delta = 1e-4
    solved = solve_by_length(solver, u, tuple(LengthCommand(k, rest[k], delta)
                                              for k in range(2)))
    assert solved.converged, solved.status
    np.testing.assert_allclose(solved.tensions, delta * EA / (2 * LENGTH), rtol=1e-10)
    u_tension = u.copy()
    u_tension[model.load_terms.cable_slots] = solved.tensions
    by_tension = solver.solve(u_tension)
    assert np.max(np.abs(by_tension.nodal_coordinates
                         - solved.forward.nodal_coordinates)) <= 1e-12


@pytest.mark.parametrize("stiffness", [math.inf, 5000.0])
def test_an_elastic_cable_on_the_centre_line_is_two_springs_in_series(stiffness):
    """The robot shortens to L (1 - T / EA) and the tendon, commanded to the free length
    L - Delta, stretches to (L - Delta)(1 + T / EA_c): T = Delta / ((L - Delta) / EA_c
    + L / EA)."""
    model, solver, u = robot([{"offset": 0.0, "tension": 0.0}])
    rest = model.cable_lengths(model.reference_coordinates)[0]
    delta = 1e-4
    solved = solve_by_length(solver, u, (LengthCommand(0, rest, delta, stiffness),))
    assert solved.converged, solved.status
    exact = delta / ((LENGTH - delta) / stiffness + LENGTH / EA)
    assert abs(solved.tensions[0] - exact) <= 1e-10 * exact


def test_length_control_runs_on_a_planar_scene():
    """Cables at +-90 deg keep the robot in its plane: the out-of-plane coordinates are
    held (mesh.planar = "auto"), and the tensions' Newton iteration works on that free
    map."""
    model, solver, u = robot([{"offset": 0.006, "angle": 90.0, "tension": 1.5},
                              {"offset": 0.006, "angle": -90.0, "tension": 0.2}],
                             planar="auto")
    assert model.n_free < 12 * 8
    by_tension = solver.solve(u)
    solved = solve_by_length(solver, zero_tensions(model, u),
                             commands_of(model, by_tension.nodal_coordinates))
    assert solved.converged and np.max(np.abs(solved.tensions - (1.5, 0.2))) <= 1e-9


def test_a_length_command_is_checked_when_made():
    with pytest.raises(ValueError, match="stiffness: must be > 0"):
        LengthCommand(0, 0.4, 1e-3, -1.0)
    with pytest.raises(ValueError, match="displacement: must be finite and below"):
        LengthCommand(0, 0.4, 0.5)


def length_scene(**cable):
    data = scene_dict(mesh={"elements": 4}, cables=[{"offset": 0.006, **cable}])
    del data["loads"]
    return data


@pytest.mark.parametrize("cable, message", [
    ({"tension": 1.0, "displacement": 1e-3},
     r"cables\[0\]\.displacement: a cable is commanded by tension or by length, not both"),
    ({"displacement": 1e-3, "stiffness": -5.0}, r"cables\[0\]\.stiffness: must be > 0 N"),
    ({"displacement": 0.5}, r"cables\[0\]\.displacement: 0.5 m is not below the cable's "
                            r"length"),
    ({}, r"cables\[0\]\.tension: missing required key \(the cable's tension \[N\], or "
         r"displacement"),
])
def test_bad_length_commands_are_named(cable, message):
    with pytest.raises(SceneError, match=message):
        parse_scene(length_scene(**cable))


def test_a_length_command_in_an_inverse_scene_is_refused():
    data = length_scene(displacement=1e-3)
    data["inverse"] = {"actuated_nodes": [5]}
    data["targets"] = [{"tip": [0.39, 0.0, -0.05]}]
    del data["cases"]
    with pytest.raises(SceneError, match=r"cables\[0\]\.displacement: length commands are "
                                         r"for forward scenes"):
        parse_scene(data)


def test_a_scene_commanded_by_length_records_tensions_and_slack_cables():
    """The solve's document (what `ancf-opt solve` writes) for a scene with a cable
    pulled in, one opposite it paid out by 1 mm (slack: the bend lengthens its path by
    less) and one by tension."""
    data = scene_dict(mesh={"elements": 8, "planar": False},
                      cables=[{"name": "pull", "offset": 0.006, "displacement": 2e-3},
                              {"name": "loose", "offset": 0.006, "angle": 180.0,
                               "displacement": -1e-3},
                              {"name": "held", "offset": 0.006, "angle": 90.0,
                               "tension": 0.5}])
    del data["loads"]
    data["cases"] = {"parameter": "scale", "values": [0.5, 1.0]}
    document = run_scene(parse_scene(data)).document
    jsonschema.validate(document, SCHEMA)
    for case in document["cases"]:
        assert case["converged"]
        pull, loose, held = case["tensions"]
        assert pull > 0 and loose == 0.0 and held == 0.5 * case["parameter"]["scale"]
        assert case["slack_cables"] == [2]
        assert case["displacements_mm"][:2] == pytest.approx(
            [2.0 * case["parameter"]["scale"], -1.0 * case["parameter"]["scale"]])
        assert case["displacements_mm"][2] is None
        assert case["length_control"]["complementarity"] <= 1e-10
        # The cable pulled in is as short as commanded.
        assert case["cable_length_changes_mm"][0] == pytest.approx(
            -case["displacements_mm"][0], abs=1e-6)


def test_an_inverse_targets_tensions_played_by_their_motors_give_its_shape():
    """Issue 23, item 4: the length commands that realize a cable inverse's tensions
    (Delta = l_0 - l / (1 + T / EA_c), an elastic tendon among them), played forward by
    length from zero tension, give the same robot and the same tensions, slack cables
    included."""
    model, solver, u = three_cables()
    tip = model.tip_position(solver.solve(u).nodal_coordinates)
    data = scene_dict(mesh={"elements": 8, "planar": False}, solver=TIGHT,
                      cables=[{"offset": 0.006, "angle": a, "max_tension": 5.0,
                               **({"stiffness": 2000.0} if a == 120.0 else {})}
                              for a in (0.0, 120.0, 240.0, 300.0)],
                      inverse={"actuation": "cables"},
                      targets=[{"tip": tip.tolist()}])
    del data["loads"], data["cases"]
    document = run_inverse_scene(parse_scene(data)).document
    jsonschema.validate(document, SCHEMA)
    record = document["methods"][document["method"]][0]
    assert record["reached"]
    check = record["length_check"]
    assert check["converged"]
    assert check["max_position_difference_m"] <= 1e-9 * LENGTH
    assert check["max_tension_difference_N"] <= 1e-9
    # The elastic tendon's motor takes up its stretch as well as its path's shortening.
    stretch = record["tensions"][1] / 2000.0 * (LENGTH + 1e-3 * record[
        "cable_length_changes_mm"][1])
    assert check["displacements_mm"][1] == pytest.approx(
        -record["cable_length_changes_mm"][1] + 1e3 * stretch / (1 + record["tensions"][1]
                                                                 / 2000.0), rel=1e-9)


def test_an_elastic_channel_cable_commanded_by_length_gives_the_exact_arc():
    """A straight channel cable at offset d, EA_c = 3 kN, reeled in by 4 mm: the rod bends
    into an arc of curvature T d / EI, shortened by T / EA, so the cable's path is
    L (1 - T / EA) - d^2 T L / EI, and the tendon stretched to it gives
    T = Delta / ((L - Delta) / EA_c + L / EA + L d^2 / EI) exactly; the tip is the arc's."""
    from ancf_opt.validation.references import chain_of_arcs_tip
    d, delta, stiffness = 0.007, 4e-3, 3000.0
    ei = YOUNG * math.pi * DIAMETER**4 / 64
    tension = delta / ((LENGTH - delta) / stiffness + LENGTH / EA + LENGTH * d**2 / ei)
    model, solver, u = robot([{"offset": d, "guides": "channel", "tension": 0.0}], elements=16)
    rest = model.cable_lengths(model.reference_coordinates)[0]
    solved = solve_by_length(solver, u, (LengthCommand(0, rest, delta, stiffness),))
    assert solved.converged, solved.status
    assert abs(solved.tensions[0] - tension) <= 1e-9 * tension
    planar = chain_of_arcs_tip(np.array([tension * d / ei]), np.array([LENGTH]))
    arc_tip = (1 - tension / EA) * np.array([planar[0], -planar[2], 0.0])   # towards body y
    assert np.linalg.norm(model.tip_position(solved.forward.nodal_coordinates) - arc_tip) \
        <= 1e-9 * LENGTH


def test_misused_length_commands_are_named_not_deep_errors():
    """Issue 34's API attacks on length control: cable -1 commanded the last cable, 99
    was an IndexError, "A1" an int() error, a wrong rest length was accepted, commands
    as dicts or one cable twice ended deep in the solve (LinAlgError)."""
    model, solver, u = three_cables()
    rest = model.cable_lengths(model.reference_coordinates)
    for cable in (-1, "A1", 1.0, True):
        with pytest.raises(TypeError, match="cable: the cable's index"):
            LengthCommand(cable, rest[0], 1e-3)
    with pytest.raises(TypeError, match="displacement: must be a number"):
        LengthCommand(0, rest[0], "1e-3")
    bad = [((LengthCommand(99, rest[0], 1e-3),), ValueError, r"commands\[0\]\.cable: 99 is "
            r"not a cable of this model \(0\.\.2\)"),
           ((LengthCommand(0, 1.01 * rest[0], 1e-3),), ValueError,
            r"commands\[0\]\.rest_length: .* long on the reference robot"),
           ((LengthCommand(0, rest[0], 1e-3), LengthCommand(0, rest[0], 2e-3)), ValueError,
            r"commands\[1\]: cable 0 is commanded twice"),
           (({"cable": 0, "rest_length": rest[0], "displacement": 1e-3},), TypeError,
            "commands: expected a sequence of LengthCommand")]
    for commands, kind, message in bad:
        with pytest.raises(kind, match=message):
            solve_by_length(solver, zero_tensions(model, u), commands)


def test_two_cables_through_the_same_holes_by_length_are_refused_by_name():
    """Their lengths are one function: by length only the sum of their tensions is
    determined (it was a singular matrix, exit 3)."""
    data = length_scene(displacement=1e-3)
    data["cables"].append({"offset": 0.006, "angle": 360.0, "displacement": 2e-3,
                           "name": "twin"})
    with pytest.raises(SceneError, match=r"cables\[1\]\.displacement: cables\[0\] runs "
                                         r"through the same holes"):
        parse_scene(data)
    model, solver, u = robot([{"offset": 0.006, "tension": 1.0},
                              {"offset": 0.006, "tension": 1.0, "name": "twin"}])
    rest = model.cable_lengths(model.reference_coordinates)
    with pytest.raises(ValueError, match="runs through the same holes as cable 0"):
        solve_by_length(solver, u, (LengthCommand(0, rest[0], 1e-3),
                                    LengthCommand(1, rest[1], 1e-3)))


def test_the_console_names_the_slack_cables(tmp_path, capsys):
    """Slack cables were in result.json only (issue 34): the console names them."""
    from test_fuzz import to_toml
    from ancf_opt.cli.commands import main
    data = length_scene(displacement=-1e-3, name="loose")
    data["cables"].append({"offset": 0.006, "angle": 180.0, "displacement": 1e-3,
                           "name": "taut"})
    scene = tmp_path / "slack.toml"
    scene.write_text(to_toml(data))
    assert main(["solve", str(scene), "--out", str(tmp_path / "out"), "--no-plot"]) == 0
    out = capsys.readouterr().out
    assert "slack (commanded longer than their path, at zero tension): loose\n" in out
