"""Nothing lost, nothing written outside --out, nothing hangs (issue 21): one test per
finding fixed so far, each failing on the code before the fix."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ancf_opt.cli import main
from ancf_opt.output import OutputError
from ancf_opt.scene import SceneError, parse_scene, read_scene_file
from ancf_opt.study import parse_study, run_study

from conftest import GOOD_TOML
from test_cables import cable_scene
from test_study import small_study, table

ROOT = Path(__file__).resolve().parents[1]


def one_design_study(**study) -> dict:
    return small_study(max_moment=[0.01], **study)


# -- scene inputs that hang or grow without bound -------------------------------------------
def test_a_scene_path_that_is_a_pipe_is_refused_without_blocking(tmp_path):
    """A FIFO blocked the reader forever (nothing writes to it); the child's timeout only
    turns a regression into a failure instead of a hung suite."""
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    child = subprocess.run([sys.executable, "-m", "ancf_opt.cli", "check", str(fifo)],
                           capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert child.returncode == 2
    assert "not a regular file" in child.stderr and "Traceback" not in child.stderr


def test_a_device_is_not_read_as_a_scene(capsys):
    """/dev/zero grew to 2.7 GB before a MemoryError."""
    assert main(["check", "/dev/zero"]) == 2
    assert "not a regular file" in capsys.readouterr().err


def test_a_scene_is_read_no_further_than_its_size_limit(tmp_path, monkeypatch):
    import ancf_opt.scene.read as read
    monkeypatch.setattr(read, "MAX_SCENE_BYTES", 64)
    path = tmp_path / "big.toml"
    path.write_text(GOOD_TOML)
    with pytest.raises(SceneError, match="larger than"):
        read_scene_file(path)


# -- values accepted that made no sense ------------------------------------------------------
def test_duplicate_cable_names_are_refused():
    cables = [{"offset": 0.005, "tension": 1.0, "name": "A1"},
              {"offset": 0.005, "angle": 90.0, "tension": 1.0, "name": "A1"}]
    with pytest.raises(SceneError, match=r"cables\[1\]\.name: 'A1' is also cables\[0\]"):
        parse_scene(cable_scene(cables, 4))


@pytest.mark.parametrize("field, value", [("angle", 1e308), ("angle", -721.0),
                                          ("twist", 1e308), ("twist", 4000.0)])
def test_unbounded_cable_angles_and_twists_are_refused(field, value):
    """1e308 was accepted and solved with meaningless routing; 4000 deg/m is more than a
    turn per element on 4 elements of 0.4 m (3600 deg/m)."""
    cable = {"offset": 0.005, "tension": 1.0, "guides": "channel", field: value}
    with pytest.raises(SceneError, match=rf"cables\[0\]\.{field}"):
        parse_scene(cable_scene([cable], 4))
    cable[field] = 700.0 if field == "angle" else 3000.0   # within the ranges
    parse_scene(cable_scene([cable], 4))


# -- output that escaped --out or overwrote a user's files ----------------------------------
def test_a_study_file_stem_cannot_name_a_folder_outside_results():
    """A study file named '...toml' has the stem '..': results/.. was the working folder."""
    study = parse_study(one_design_study(), name="..")
    assert study.name not in ("", ".", "..") and "/" not in study.name


@pytest.mark.parametrize("command", [["solve", str(ROOT / "problems" / "rolling_up.toml")],
                                     ["study", str(ROOT / "problems" / "design_study.toml")],
                                     ["bench", "stress"]])
def test_an_empty_out_names_no_folder(command, capsys):
    """--out '' silently meant the default folder."""
    assert main(command + ["--out", ""]) == 2
    assert "--out: empty" in capsys.readouterr().err


def test_a_study_into_a_users_folder_is_refused_and_their_files_kept(tmp_path):
    """A folder holding a user's study.csv and summary.png was overwritten: the names are
    a study's, but the folder is no study's (no task folder)."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "study.csv").write_text("my,own\n1,2\n")
    (out / "summary.png").write_bytes(b"mine")
    with pytest.raises(OutputError, match="not an ancf-opt study"):
        run_study(parse_study(one_design_study()), out)
    assert (out / "study.csv").read_text() == "my,own\n1,2\n"
    assert (out / "summary.png").read_bytes() == b"mine"


def test_a_study_does_not_follow_links_planted_in_its_folder(tmp_path):
    """study.csv.tmp was opened by a fixed name and the figures by savefig, so links in the
    output folder overwrote the files they named."""
    out = tmp_path / "out"
    run_study(parse_study(one_design_study()), out)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (out / "study.csv").unlink()
    (out / "study.csv").symlink_to(victim)
    with pytest.raises(OutputError, match="symbolic links"):
        run_study(parse_study(one_design_study()), out)
    assert victim.read_text() == "keep me"


def test_writers_replace_a_link_instead_of_following_it(tmp_path):
    """Even a link planted after the check: the tables and figures are written beside and
    renamed over it."""
    from ancf_opt.output import write_atomically
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    link = tmp_path / "study.csv"
    link.symlink_to(victim)
    write_atomically(link, lambda tmp: tmp.write_text("table"))
    assert victim.read_text() == "keep me"
    assert not link.is_symlink() and link.read_text() == "table"


def test_a_task_file_whose_rows_were_cut_short_is_computed_again(tmp_path):
    """A task file with the right task key but 2 of its 6 rows was reused: study.csv
    silently lost rows."""
    data = one_design_study()
    run_study(parse_study(data), tmp_path)
    rows = len(table(tmp_path))
    task = next((tmp_path / "tasks").glob("workspace_*.json"))
    record = json.loads(task.read_text())
    record["rows"] = record["rows"][:2]
    task.write_text(json.dumps(record))
    with pytest.warns(RuntimeWarning, match="not a complete result"):
        run_study(parse_study(data), tmp_path)
    assert len(table(tmp_path)) == rows == 6


def test_a_task_file_whose_targets_were_moved_is_computed_again(tmp_path):
    data = one_design_study()
    run_study(parse_study(data), tmp_path)
    task = next((tmp_path / "tasks").glob("workspace_*.json"))
    record = json.loads(task.read_text())
    record["rows"][3]["x"] += 0.01
    task.write_text(json.dumps(record))
    with pytest.warns(RuntimeWarning, match="not a complete result"):
        run_study(parse_study(data), tmp_path)
    computed = json.loads(task.read_text())["rows"][3]["x"]
    assert computed == pytest.approx(record["rows"][3]["x"] - 0.01, abs=1e-15)
