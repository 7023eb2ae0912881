"""Nothing lost, nothing written outside --out, nothing hangs (issue 21): one test per
finding fixed so far, each failing on the code before the fix."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ancf_opt.cli.commands import main
from ancf_opt.core.errors import BadInput
from ancf_opt.output.files import OutputError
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
    from ancf_opt.output.files import write_atomically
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


# -- unbounded work and options checked before it ---------------------------------------------
def test_a_grid_too_large_for_memory_is_refused_at_check():
    """A 10^7-target grid passed check and then grew past 1.6 GB."""
    data = one_design_study(workspace={"radius": [0.1, 0.395, 3200],
                                       "angle": [0.0, 90.0, 3200]})
    with pytest.raises(SceneError, match=r"study.workspace: 1 design x 10240000 grid points"):
        parse_study(data)


@pytest.mark.parametrize("address, message", [("not an address", "expected 'local'"),
                                              ("tcp://127.0.0.1:1", "cannot connect")])
def test_a_bad_scheduler_is_bad_input_naming_it(tmp_path, monkeypatch, address, message):
    """A malformed or unreachable --scheduler was exit 3 after 39 s. (Nothing listens on
    port 1, so the connection fails however long it may try: 1 s instead of 10.)"""
    import ancf_opt.study.run
    monkeypatch.setattr(ancf_opt.study.run, "SCHEDULER_TIMEOUT_S", 1.0)
    with pytest.raises(BadInput, match=rf"--scheduler .*{message}"):
        run_study(parse_study(one_design_study()), tmp_path / "out", scheduler=address)


def test_a_study_out_under_a_file_is_refused_before_any_task(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    study = tmp_path / "s.toml"
    study.write_text((ROOT / "problems" / "design_study.toml").read_text())
    assert main(["study", str(study), "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err


def test_a_folder_where_a_task_file_belongs_is_named(tmp_path):
    out = tmp_path / "out"
    run_study(parse_study(one_design_study()), out)
    task = next((out / "tasks").glob("workspace_*.json"))
    task.unlink()
    task.mkdir()
    with pytest.raises(OutputError, match="not a task file"):
        run_study(parse_study(one_design_study()), out)


# -- the result swap --------------------------------------------------------------------------
def test_a_file_written_into_out_during_a_solve_is_not_deleted(tmp_path, monkeypatch, capsys):
    """The old folder was renamed and removed whole, with the file another process had
    created in it meanwhile."""
    import ancf_opt.cli.commands as cli
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD_TOML)
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 0
    solve_forward = cli._solve_forward

    def meanwhile(*args, **kwargs):
        (out / "notes.txt").write_text("mine")
        return solve_forward(*args, **kwargs)

    monkeypatch.setattr(cli, "_solve_forward", meanwhile)
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 2
    assert "notes.txt appeared there during the run" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine" and (out / "result.json").is_file()
    kept = list(tmp_path.glob("out.new-*"))
    assert len(kept) == 1 and (kept[0] / "result.json").is_file()


def test_leftovers_of_a_killed_run_are_swept_and_a_live_runs_kept(tmp_path):
    """SIGTERM / SIGKILL left .NAME.partial-* staging folders that no later run swept."""
    from ancf_opt.output.files import ResultFolder
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".out.partial-{dead}-abc"
    previous = tmp_path / f".out.previous-{dead}"
    live = tmp_path / f".out.partial-{os.getpid()}-xyz"
    for folder in (stale, previous, live):
        folder.mkdir()
    with ResultFolder(tmp_path / "out", ("result.json",)):
        pass
    assert not stale.exists() and not previous.exists() and live.exists()


# -- an actuator held at a value --------------------------------------------------------------
@pytest.mark.parametrize("settings", [{"method": "newton"},
                                      {"method": "reduced", "reduced_solver": "trust-region"},
                                      {"method": "reduced", "reduced_solver": "ipopt"},
                                      {"method": "nlp"}],
                         ids=["newton", "trust-region", "reduced-ipopt", "nlp"])
def test_an_actuator_with_equal_bounds_is_held_and_the_others_solve(settings):
    """lower == upper (a real use: a motor locked at a value) was exit 3 from scipy's
    least_squares although the reader accepts lower <= upper."""
    import tomllib
    from ancf_opt.inverse import InverseSolver
    from ancf_opt.scene import inverse_problem, target_shapes
    data = tomllib.loads((ROOT / "problems" / "inverse_trajectory.toml").read_text())
    inverse = data["inverse"]
    inverse.pop("max_moment")
    count = len(inverse["actuated_nodes"])
    inverse["lower"], inverse["upper"] = [-0.05] * count, [0.05] * count
    inverse["lower"][0] = inverse["upper"][0] = 0.002
    inverse.update(settings)
    scene = parse_scene(data)
    solver = InverseSolver(inverse_problem(scene))
    previous = None
    for target in target_shapes(scene)[:3]:
        result = solver.solve(target, previous)
        assert result.reached, result.status
        assert result.actuation[0] == 0.002
        previous = result


# -- the Python API's entry points name a bad argument ----------------------------------------
@pytest.fixture(scope="module")
def inverse_robot():
    import tomllib
    from ancf_opt.inverse import InverseSolver
    from ancf_opt.scene import inverse_problem, target_shapes
    scene = parse_scene(tomllib.loads((ROOT / "problems" / "inverse_trajectory.toml")
                                      .read_text()))
    solver = InverseSolver(inverse_problem(scene))
    targets = target_shapes(scene)
    return solver, targets, solver.solve(targets[0])


@pytest.mark.parametrize("call, error, name", [
    (lambda s, t, r: s.solve(None), TypeError, "target"),
    (lambda s, t, r: s.solve([1.0, 2.0]), TypeError, "target"),
    (lambda s, t, r: s.solve(t[1], bounds=(-1.0, 1.0)), TypeError, "bounds"),
    (lambda s, t, r: s.solve(t[1], previous=r.forward), TypeError, "previous"),
    (lambda s, t, r: s.trajectory(t[1]), TypeError, "targets"),
])
def test_inverse_entry_points_name_a_misused_argument(inverse_robot, call, error, name):
    """Each was an AttributeError or a wrong answer deep inside."""
    solver, targets, result = inverse_robot
    with pytest.raises(error, match=rf"^{name}"):
        call(solver, targets, result)


def test_actuator_bounds_name_a_nan_and_a_wrong_count(inverse_robot):
    """A NaN bound was reported as 'lower above upper'."""
    from ancf_opt.inverse import ActuatorBounds
    solver, targets, _ = inverse_robot
    with pytest.raises(ValueError, match="NaN bound"):
        ActuatorBounds((float("nan"),) * 8, (1.0,) * 8)
    with pytest.raises(ValueError, match="^bounds: need 8 entries"):
        solver.solve(targets[1], bounds=ActuatorBounds((-1.0,) * 3, (1.0,) * 3))


def test_forward_entry_points_name_a_misused_argument(inverse_robot):
    from ancf_opt.statics.forward import ForwardSolver
    solver, _, result = inverse_robot
    model = solver.problem.model
    forward = ForwardSolver(model)
    u = result.forward.loads
    with pytest.raises(TypeError, match="^loads"):
        forward.solve(u.astype(bool))
    with pytest.raises(TypeError, match="^loads"):
        forward.solve(["1"] * u.size)
    with pytest.raises(TypeError, match="^initial"):
        forward.solve(u, initial=result)
    with pytest.raises(ValueError, match="^directions"):
        forward.load_sensitivity(result.forward, np.full((u.size, 1), np.nan))
    with pytest.raises(ValueError, match="^e "):
        model.cable_lengths(np.zeros(5))


def test_strain_and_target_functions_name_a_misused_argument(inverse_robot):
    from ancf_opt.model.strain import green_lagrange_strains
    from ancf_opt.targets.shape import TipTarget, target_shape
    solver, _, result = inverse_robot
    model = solver.problem.model
    e = result.forward.nodal_coordinates
    with pytest.raises(ValueError, match="^e "):
        green_lagrange_strains(model, e[:-3], [0], [0.5], [0.0], [0.0])
    with pytest.raises(ValueError, match="^elements"):
        green_lagrange_strains(model, e, [model.n_elements], [0.5], [0.0], [0.0])
    with pytest.raises(ValueError, match="^tip"):
        TipTarget((float("nan"), 0.0, 0.3))   # was scipy brentq's "function value is NaN"
    target = TipTarget((0.1, 0.0, 0.35))
    for arc in ([0.0, 0.3, 0.2], [0.0, 0.2, 0.5]):   # decreasing; beyond L = 0.4 m
        with pytest.raises(ValueError, match="^arc_positions"):
            target_shape(target, np.zeros(3), np.eye(3), 0.4, np.array(arc))


# -- OS-level surprises of --out and the cache --------------------------------------------------
def test_an_out_that_is_a_link_writes_where_it_points_and_leaves_no_previous_set(tmp_path):
    """The link was replaced by a real folder and .NAME.previous-PID left beside it."""
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD_TOML)
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    for _ in range(2):   # the second run swaps an earlier set
        assert main(["solve", str(scene), "--out", str(link), "--no-plot"]) == 0
    assert link.is_symlink() and (real / "result.json").is_file()
    assert not [p.name for p in tmp_path.iterdir() if "previous" in p.name]


def test_an_out_that_is_a_dangling_link_is_refused_before_solving(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD_TOML)
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "nowhere")
    assert main(["solve", str(scene), "--out", str(link)]) == 2
    assert "a symbolic link to nothing" in capsys.readouterr().err


def test_an_empty_cache_variable_does_not_mean_the_working_folder(monkeypatch):
    from ancf_opt.model.codegen import cache_directory
    monkeypatch.setenv("ANCF_OPT_CACHE", "")
    assert cache_directory() == Path.home() / ".cache" / "ancf_opt"


def test_a_shipped_study_folder_without_its_task_files_is_an_earlier_study(tmp_path):
    """A repository ships a study's tables and figures, not its task files: that folder is
    an earlier study's, and a run into it computes the tasks again."""
    out = tmp_path / "out"
    run_study(parse_study(one_design_study()), out)
    rows = table(out)
    for task in (out / "tasks").iterdir():
        task.unlink()
    (out / "tasks").rmdir()
    run_study(parse_study(one_design_study()), out)
    assert table(out) == rows


def test_a_run_killed_between_the_two_renames_loses_no_set(tmp_path):
    """Killed after the old set was moved aside and before the new one was moved in, the
    only complete set is the previous one: the next run puts it back, never sweeps it."""
    from ancf_opt.output.files import ResultFolder
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    previous = tmp_path / f".out.previous-{dead}"
    previous.mkdir()
    (previous / "result.json").write_text("{}")
    with ResultFolder(tmp_path / "out", ("result.json",)):
        pass   # an interrupted run: nothing committed
    assert (tmp_path / "out" / "result.json").read_text() == "{}"
    assert not previous.exists()


def test_a_set_swapped_in_by_another_run_between_the_renames_gives_one_whole_set(
        tmp_path, monkeypatch):
    """Two solves on one --out: another run's set arriving between this run's two renames
    made the second fail (exit 3). Simulated, not raced: the other run's rename is done
    inside this run's."""
    import ancf_opt.output.files as output
    out = tmp_path / "out"
    rename, arrived = os.rename, []

    def another_run_swaps_first(src, dst):
        if Path(dst) == out and Path(src).name.startswith(".out.partial-") and not arrived:
            out.mkdir()
            (out / "result.json").write_text('{"run": "other"}')
            arrived.append(True)
        return rename(src, dst)

    monkeypatch.setattr(output.os, "rename", another_run_swaps_first)
    with output.ResultFolder(out, ("result.json",)) as folder:
        folder.path("result.json").write_text('{"run": "this"}')
        folder.commit()
    assert arrived and json.loads((out / "result.json").read_text()) == {"run": "this"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_an_out_the_os_refuses_to_replace_is_bad_input_and_keeps_the_old_set(
        tmp_path, monkeypatch, capsys):
    """A read-only --out made the staged set's rename fail with PermissionError: exit 3
    (issue 34). Simulated (the tests run as root, who may write anywhere): exit 2 naming
    --out, the previous set in place and whole, no staging folder left."""
    import ancf_opt.output.files as output
    out = tmp_path / "out"
    scene = tmp_path / "small.toml"
    scene.write_text(GOOD_TOML)
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 0
    before = (out / "result.json").read_bytes()
    rename = os.rename

    def read_only(src, dst):
        if Path(src).name.startswith(".out.partial-"):
            raise PermissionError(13, "Permission denied")
        return rename(src, dst)

    monkeypatch.setattr(output.os, "rename", read_only)
    capsys.readouterr()
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert f"--out {out}: cannot replace the result set there: Permission denied" in err
    assert (out / "result.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "small.toml"]


@pytest.mark.parametrize("command", ["solve", "study"])
def test_an_out_path_over_the_os_limit_is_bad_input_before_solving(tmp_path, capsys,
                                                                   command):
    """A --out name longer than the file system allows was an internal error (exit 3)."""
    scene = tmp_path / "scene.toml"
    scene.write_text(GOOD_TOML if command == "solve"
                     else (ROOT / "problems" / "design_study.toml").read_text())
    out = tmp_path / ("x" * 300)
    assert main([command, str(scene), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "--out " in captured.err and "File name too long" in captured.err
    assert "case" not in captured.out and "task" not in captured.out   # nothing solved


# -- one writer for solve, study and bench ------------------------------------------------------
def test_a_file_written_into_a_studys_out_during_the_run_is_not_deleted(tmp_path):
    """The study shares the solve's writer: the old set stays with the stranger's file
    in it, and the new set is kept beside it."""
    out = tmp_path / "out"
    run_study(parse_study(one_design_study()), out)
    before = (out / "study.csv").read_bytes()

    def meanwhile(done, total, name):
        (out / "notes.txt").write_text("mine")

    with pytest.raises(OutputError, match="notes.txt appeared there during the run"):
        run_study(parse_study(small_study(max_moment=[0.02])), out, progress=meanwhile)
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "study.csv").read_bytes() == before
    kept = list(tmp_path.glob("out.new-*"))
    assert len(kept) == 1 and (kept[0] / "study.csv").is_file()


def test_a_failed_study_keeps_the_previous_tables_and_its_finished_tasks(tmp_path,
                                                                         monkeypatch):
    """The tables are swapped in whole or not at all; the task files finished before the
    failure stay for the resumed run."""
    import ancf_opt.study.tasks as study_module
    out = tmp_path / "out"
    run_study(parse_study(one_design_study()), out)
    before = {name: (out / name).read_bytes() for name in ("study.csv", "designs.csv",
                                                           "study.json")}
    finished = len(list((out / "tasks").iterdir()))
    data = small_study(max_moment=[0.02, 0.03])   # two new workspace tasks
    run_task, calls = study_module.run_task, []

    def second_task_fails(task):
        calls.append(task)
        if len(calls) == 2:
            raise RuntimeError("a worker died")
        return run_task(task)

    monkeypatch.setattr(study_module, "run_task", second_task_fails)
    with pytest.raises(RuntimeError, match="a worker died"):
        run_study(parse_study(data), out)
    assert {name: (out / name).read_bytes() for name in before} == before
    assert len(list((out / "tasks").iterdir())) == finished + 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]   # no staging left


@pytest.mark.parametrize("command", ["solve", "study"])
def test_a_link_planted_in_out_is_refused_by_every_command(tmp_path, command, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    scene = tmp_path / "s.toml"
    if command == "solve":
        scene.write_text(GOOD_TOML)
        name = "result.json"
    else:
        scene.write_text((ROOT / "problems" / "design_study.toml").read_text())
        name = "study.csv"
    out = tmp_path / "out"
    out.mkdir()
    (out / name).symlink_to(victim)
    assert main([command, str(scene), "--out", str(out)]) == 2
    assert "symbolic links" in capsys.readouterr().err
    assert victim.read_text() == "keep me"


def test_a_bench_run_replaces_its_suites_files_and_keeps_the_others(tmp_path, monkeypatch,
                                                                    capsys):
    """bench wrote into its folder directly: a failed run left half a report, and a
    folder of a user's files was written into."""
    import ancf_opt.bench.stress as stress
    from ancf_opt.bench.common import write_report
    out = tmp_path / "bench"
    out.mkdir()
    (out / "forward.md").write_text("the forward report")
    (out / "stress.md").write_text("an old stress report")

    def quick(scene, folder):
        write_report(folder, "stress", {"wrong": 0}, "a new stress report")
        return {"wrong": 0}

    monkeypatch.setattr(stress, "run_stress_benchmark", quick)
    assert main(["bench", "stress", "--out", str(out)]) == 0
    assert (out / "forward.md").read_text() == "the forward report"
    assert (out / "stress.md").read_text().startswith("a new stress report")
    assert json.loads((out / "stress.json").read_text())["wrong"] == 0

    def failing(scene, folder):
        write_report(folder, "stress", {"wrong": 0}, "half a report")
        raise RuntimeError("a bug")

    monkeypatch.setattr(stress, "run_stress_benchmark", failing)
    assert main(["bench", "stress", "--out", str(out)]) == 3
    assert (out / "stress.md").read_text().startswith("a new stress report")
    (out / "notes.txt").write_text("mine")
    assert main(["bench", "stress", "--out", str(out)]) == 2
    assert "not an ancf-opt benchmark folder" in capsys.readouterr().err


# -- a full disk ----------------------------------------------------------------------------------
def _disk_fills_at(monkeypatch, name: str) -> None:
    """Writes of a file called ``name`` (through the atomic writer) fail as on a full
    disk: the failure is simulated, a test cannot fill the machine's disk."""
    import errno
    import ancf_opt.output.files as output
    write = output.write_atomically

    def full(path, writer):
        if Path(path).name == name:
            def no_space(tmp):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp))
            return write(path, no_space)
        return write(path, writer)

    monkeypatch.setattr(output, "write_atomically", full)


def test_a_full_disk_during_a_solve_is_named_and_the_previous_set_kept(tmp_path, monkeypatch,
                                                                      capsys):
    """An OSError of a full disk was an internal error (exit 3)."""
    scene = tmp_path / "s.toml"
    scene.write_text(GOOD_TOML)
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 0
    before = (out / "result.json").read_bytes()
    _disk_fills_at(monkeypatch, "result.json")
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "Traceback" not in err
    assert (out / "result.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "s.toml"]


def test_a_full_disk_during_a_study_is_named(tmp_path, monkeypatch):
    """A task file written in place (the study's resume state) meets the full disk."""
    from ancf_opt.study import study_tasks
    task = study_tasks(parse_study(one_design_study()))[0][0]
    _disk_fills_at(monkeypatch, f"{task}.json")
    with pytest.raises(OutputError, match="No space left on device"):
        run_study(parse_study(one_design_study()), tmp_path / "out")


# -- a vanishing bound ------------------------------------------------------------------------------
def test_cables_with_a_vanishing_bound_are_unreachable_not_failed():
    """max_tension = 1e-9 N ended 'failed' ("no stationary closest point"): scipy's
    gradient test is absolute, and actuators that barely move the tip met it anywhere
    in the box."""
    import tomllib
    from ancf_opt.inverse import ActuatorBounds, InverseSolver
    from ancf_opt.scene import inverse_problem, target_shapes
    data = tomllib.loads((ROOT / "problems" / "tendon_robot.toml").read_text())
    data["mesh"]["elements"] = 8
    for cable in data["cables"]:
        cable["max_tension"] = 1e-9
    scene = parse_scene(data)
    solver = InverseSolver(inverse_problem(scene))
    target = target_shapes(scene)[0]
    result = solver.solve(target)
    assert result.outcome == "unreachable", result.status
    assert np.all(result.actuation >= 0) and np.all(result.actuation <= 1e-9)
    # The closest tip is the robot's own sag: tensions of at most 1e-9 N cannot move it.
    count = len(result.actuation)
    slack = solver.solve(target, bounds=ActuatorBounds((0.0,) * count, (0.0,) * count))
    assert result.tip_error_L == pytest.approx(slack.tip_error_L, abs=1e-7)


# -- slow where it should be instant (issue 34) ----------------------------------------------
def test_check_of_many_targets_builds_no_target_shape(tmp_path, monkeypatch, capsys):
    """`check` of a scene with 10,000 targets did not finish in 200 s: it built every
    target shape (65 ms each). Bare tips always make a target (the tip alone where the
    rule has no curve); check no longer maps them, which this test holds it to."""
    import tomllib
    import ancf_opt.targets.shape as target
    from test_fuzz import to_toml
    data = tomllib.loads((ROOT / "problems" / "inverse_trajectory.toml").read_text())
    data["targets"] = [{"name": f"t{k}", "tip": [0.001 * k, 0.0, 0.3]} for k in range(2000)]
    scene = tmp_path / "many.toml"
    scene.write_text(to_toml(data))

    def no_mapping(*_, **__):
        raise AssertionError("check mapped a target shape")
    monkeypatch.setattr(target, "surface_nodal_coordinates", no_mapping)
    assert main(["check", str(scene)]) == 0
    assert "2000 targets" in capsys.readouterr().out


def test_a_study_of_too_many_designs_is_refused_before_checking_them(monkeypatch):
    """A cable_count sweep of 100,000 values: check ran past 200 s parsing 400,000 design
    scenes; it is refused by its count first."""
    import tomllib
    import ancf_opt.study.plan as plan
    data = tomllib.loads((ROOT / "problems" / "tendon_study.toml").read_text())
    data["study"]["cable_count"] = list(range(1, 100_001))

    def no_parse(*_, **__):
        raise AssertionError("a design scene was parsed")
    monkeypatch.setattr(plan, "parse_scene", no_parse)
    with pytest.raises(SceneError, match=r"^study: 100000 cable_count x 2 cable_offset x 2 "
                                         r"max_tension = 400000 designs, more than 10000"):
        parse_study(data)


def test_a_scene_path_given_to_parse_scene_names_load_scene():
    """parse_scene(Path) said ": expected a table" (found scripting a benchmark)."""
    from ancf_opt.scene import parse_scene
    for path in (ROOT / "problems" / "inverse_trajectory.toml", "problems/x.toml"):
        with pytest.raises(TypeError, match=r"^parse_scene: expected the scene as a dict.*"
                                            r"load_scene\(path\)"):
            parse_scene(path)
