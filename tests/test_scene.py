"""Scene files: shipped problems parse, bad input gives a clear error and no result file."""
import json
from pathlib import Path

import pytest

from ancf_opt.cli.commands import main
from ancf_opt.scene import SceneError, load_scene, parse_scene

from conftest import GOOD_TOML, scene_dict

PROBLEMS = sorted(Path(__file__).resolve().parents[1].joinpath("problems").glob("*.toml"))


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_shipped_problems_parse(path):
    for table, message in (("[study]", "study: this is a design study scene"),
                           ("[calibration]", "calibration: this is a calibration scene")):
        if table in path.read_text():
            assert main(["check", str(path)]) == 0
            with pytest.raises(SceneError, match=message):
                load_scene(path)
            return
    scene = load_scene(path)
    assert scene.n_elements >= 1 and (scene.loads or scene.targets or scene.cables)


BAD = {
    "unknown key": (scene_dict(material={"youngs_modulus": 4e7, "poissons_ratio": 0.4,
                                         "densty": 1200.0}), "material.densty: unknown key"),
    "negative modulus": (scene_dict(material={"youngs_modulus": -1.0}),
                         "material.youngs_modulus: must lie in [1, 1e13] Pa, got -1"),
    "nu at 0.5": (scene_dict(material={"poissons_ratio": 0.5}), "poissons_ratio: must lie in"),
    "zero elements": (scene_dict(mesh={"elements": 0}), "mesh.elements: must lie in [1, 1000], got 0"),
    "missing loads": (scene_dict(loads=[]), "loads: at least one"),
    "unknown top-level table": (dict(scene_dict(), meshh={"elements": 3}), "meshh: unknown key"),
    "pattern does not divide mesh": (scene_dict(geometry={"outer_diameter": [0.02, 0.01, 0.01]}),
                                     "must divide mesh.elements"),
    "inner larger than outer": (scene_dict(geometry={"inner_diameter": 0.03}),
                                "inner_diameter: must satisfy"),
    "node out of range": (scene_dict(loads=[{"kind": "moment", "node": 40,
                                             "direction": [0, 1, 0], "magnitude": 1.0}]),
                          "loads[0].node: node 40 does not exist"),
    "string for a number": (scene_dict(geometry={"length": "0.4"}),
                            "geometry.length: expected a number"),
    "not a rotation": (scene_dict(base={"rotation": [[1, 0, 0], [0, 2, 0], [0, 0, 1]]}),
                       "base.rotation: must be a rotation"),
    "unknown elastic model": (scene_dict(elastic={"model": "rubber"}),
                              "elastic.model: unknown 'rubber'"),
    "unknown load key": (scene_dict(loads=[{"kind": "moment", "node": "tip", "direction": [0, 1, 0],
                                            "magnitude": 1.0, "magnitud": 2.0}]),
                         "loads[0].magnitud: unknown key"),
    "bad solver option": (scene_dict(solver={"method": "magic"}), "solver.method"),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_scene_is_rejected_with_the_key_named(name):
    data, message = BAD[name]
    with pytest.raises(SceneError) as err:
        parse_scene(data)
    assert message in str(err.value)


def _write_toml(path: Path, text: str) -> Path:
    path.write_text(text)
    return path





def test_cli_solve_writes_result_schema_and_plot(tmp_path, capsys):
    scene = _write_toml(tmp_path / "small.toml", GOOD_TOML)
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out)]) == 0
    document = json.loads((out / "result.json").read_text())
    assert (out / "shape.png").stat().st_size > 0
    assert document["all_converged"] is True
    case = document["cases"][1]
    for key in ("name", "parameter", "converged", "newton_iterations", "load_steps",
                "residual_norm", "solve_time_s", "tip_position", "nodal_coordinates", "status"):
        assert key in case
    assert case["parameter"] == {"lambda": 0.5}
    assert len(case["nodal_coordinates"]) == 12 * 5
    strain = case["outer_surface_axial_strain"]
    assert strain["min"] < 0 < strain["max"]
    assert (out / "strain.png").stat().st_size > 0
    assert document["targets"] == [] and not (out / "target.png").exists()


def test_cli_writes_the_target_shapes_with_their_control_points(tmp_path):
    text = GOOD_TOML + '\n[[targets]]\nname = "reach"\ntip = [0.3, 0.0, -0.2]\n'
    out = tmp_path / "out"
    assert main(["solve", str(_write_toml(tmp_path / "t.toml", text)), "--out", str(out)]) == 0
    document = json.loads((out / "result.json").read_text())
    (target,) = document["targets"]
    assert target["name"] == "reach" and len(target["control_points"]) == 4
    assert target["arc_length"] == pytest.approx(0.4, rel=1e-9)
    assert (out / "target.png").stat().st_size > 0


@pytest.mark.parametrize("bad", ["youngs_modulus = -40.0e6", "youngs_modulus = 40.0e6\ncolour = 1"])
def test_cli_rejects_bad_scene_and_writes_nothing(tmp_path, capsys, bad):
    scene = _write_toml(tmp_path / "bad.toml", GOOD_TOML.replace("youngs_modulus = 40.0e6", bad))
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out)]) == 2
    assert "error: material." in capsys.readouterr().err
    assert not (out / "result.json").exists()


def test_cli_reports_non_convergence_with_nonzero_exit(tmp_path, capsys):
    text = GOOD_TOML.replace("values = [0.0, 0.5]", "values = [2.0]") + \
        "[solver]\nmax_iterations = 3\n"
    scene = _write_toml(tmp_path / "hard.toml", text)
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out)]) == 1
    document = json.loads((out / "result.json").read_text())
    assert document["all_converged"] is False
    assert document["cases"][0]["converged"] is False
    assert "budget" in document["cases"][0]["status"]
    assert "did not converge" in capsys.readouterr().err


def test_cli_rejects_invalid_toml(tmp_path):
    scene = _write_toml(tmp_path / "broken.toml", "name = \n")
    assert main(["check", str(scene)]) == 2


# -- the keys a user wrote come before what their values imply (issue 22) ----------------------
def _tendon_scene() -> dict:
    import tomllib
    root = Path(__file__).resolve().parents[1]
    return tomllib.loads((root / "problems" / "tendon_robot.toml").read_text())


def test_a_misspelt_actuation_is_named_not_the_cable_key_it_makes_missing():
    """actuation = "cable" reported cables[0].tension: missing required key."""
    data = _tendon_scene()
    data["inverse"]["actuation"] = "cable"
    with pytest.raises(SceneError, match=r"^inverse\.actuation: unknown 'cable'; choose one "
                                         r"of moments, cables"):
        parse_scene(data)


def test_a_misspelt_table_is_an_unknown_key_not_an_actuation_error():
    """[[cable]] in an inverse scene reported 'inverse.actuation: needs [[cables]]'."""
    data = _tendon_scene()
    data["cable"] = data.pop("cables")
    with pytest.raises(SceneError, match=r"^cable: unknown key"):
        parse_scene(data)


def test_a_study_reports_every_bad_design():
    """Only the first bad design was reported."""
    import copy
    from ancf_opt.study import parse_study
    data = copy.deepcopy(_tendon_scene())
    data["study"] = {"max_tension": [-1.0, 50.0, -2.0],
                     "workspace": {"radius": [0.3, 0.39, 2], "polar": [0.0, 30.0, 2],
                                   "azimuth": [0.0, 90.0, 2]}}
    with pytest.raises(SceneError) as raised:
        parse_study(data)
    lines = str(raised.value).splitlines()   # printed as "error: " + the message
    assert len(lines) == 2 and lines[1].startswith("error: study design")
    assert "'max_tension': -1.0" in lines[0] and "'max_tension': -2.0" in lines[1]


def test_a_study_names_a_bad_cable_as_written_and_once():
    """A bad key in the tendon study's cables[1] was reported at cables[3] and cables[4]
    (after cable_count copied the cables), once per design: eight lines (issue 34)."""
    import tomllib
    from ancf_opt.study import parse_study
    root = Path(__file__).resolve().parents[1]
    data = tomllib.loads((root / "problems" / "tendon_study.toml").read_text())
    data["cables"][1]["colour"] = "red"
    with pytest.raises(SceneError) as raised:
        parse_study(data)
    assert str(raised.value) == ("study: every one of the 12 design scenes: cables[1] "
                                 "(copied by study.cable_count).colour: unknown key")


def test_a_study_checks_its_required_actuation_scenes_before_solving():
    """A bad base bound that the swept bound hides in the workspace maps: the required-
    actuation search starts from it, and failed after minutes of solving (issue 34)."""
    import tomllib
    from ancf_opt.study import parse_study
    root = Path(__file__).resolve().parents[1]
    data = tomllib.loads((root / "problems" / "tendon_study.toml").read_text())
    data["cables"][1]["max_tension"] = -5.0
    with pytest.raises(SceneError, match=r"^study: 4 of the 12 design scenes: cables\[1\] "
                                         r"\(copied by study\.cable_count\)\.max_tension: "
                                         r".*starts from the scene's own bound\)$"):
        parse_study(data)


# -- the first hour (issue 34): misspelt keys and unit slips -------------------------------
def test_a_misspelt_key_is_named_with_the_key_it_was_meant_for():
    data = scene_dict()
    data["material"]["youngs_modulous"] = data["material"].pop("youngs_modulus")
    with pytest.raises(SceneError, match=r"^material\.youngs_modulus: missing required key "
                                         r"\(material\.youngs_modulous is not a key: misspelt\?\)$"):
        parse_scene(data)
    data = scene_dict()
    data["material"]["densty"] = 1000.0
    with pytest.raises(SceneError, match=r"^material\.densty: unknown key; did you mean "
                                         r"density\?$"):
        parse_scene(data)


@pytest.mark.parametrize("change, key, slip", [
    (lambda d: d["material"].update(youngs_modulus=54.0), "material.youngs_modulus",
     "GPa meant"),
    (lambda d: d["geometry"].update(outer_diameter=1.4), "geometry.outer_diameter", "mm meant"),
    (lambda d: d.update(discs={"at": "nodes", "radius": 0.02, "mass": 3.0}), "discs.mass",
     "g meant"),
    (lambda d: d.update(discs={"at": "nodes", "radius": 0.005}), "discs.radius",
     "not wider than the backbone"),
], ids=["E in GPa", "diameter in mm", "disc mass in g", "disc inside the backbone"])
def test_a_likely_unit_slip_is_a_warning_naming_the_key(change, key, slip):
    """Physical values, so warnings, not refusals: each names its key and the slip."""
    data = scene_dict()
    change(data)
    with pytest.warns(UserWarning) as caught:
        parse_scene(data)
    messages = [str(w.message) for w in caught]
    assert any(m.startswith(f"{key}: ") and slip in m for m in messages), messages


@pytest.mark.parametrize("path", [p for p in PROBLEMS if "[study]" not in p.read_text()],
                         ids=lambda p: p.stem)
def test_the_shipped_scenes_raise_no_unit_warning(path, recwarn):
    if "[calibration]" in path.read_text():
        from ancf_opt.calibration.read import load_calibration
        load_calibration(path)
    else:
        load_scene(path)
    assert not [w for w in recwarn if issubclass(w.category, UserWarning)]


def test_an_entry_that_is_not_a_table_is_named_by_its_index():
    data = scene_dict()
    data["loads"] = [data["loads"][0], 5.0]
    with pytest.raises(SceneError, match=r"^loads\[1\]: expected a \[\[loads\]\] table, got 5\.0$"):
        parse_scene(data)


def test_check_counts_what_a_scene_holds(capsys):
    """`check` counts obstacles, says "1 load" not "1 loads", and an inverse scene (which has
    no cases: its loads act as they are) gets no case count."""
    root = Path(__file__).resolve().parents[1] / "problems"
    assert main(["check", str(root / "contact_reach.toml")]) == 0
    line = capsys.readouterr().out
    assert "1 load," in line and "1 obstacle," in line and "case" not in line
    assert main(["check", str(root / "rolling_up.toml")]) == 0
    assert "4 cases" in capsys.readouterr().out


def test_a_tendon_stiffness_that_is_not_a_number_is_named():
    """cables[].stiffness (a number or inf) is type-checked like every number: the
    fuzzer found a string reaching a comparison (an internal error) once a shipped scene
    gave a stiffness."""
    data = scene_dict()
    data["cables"] = [{"offset": 0.004, "displacement": 0.001, "stiffness": "stiff"}]
    with pytest.raises(SceneError, match=r"^cables\[0\]\.stiffness: expected a number, "
                                         r"got 'stiff'$"):
        parse_scene(data)
