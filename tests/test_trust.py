"""A tool users can trust with their files and their time (issue 11): one test per finding,
each failing on the code before the fix."""
import copy
import ctypes
import json
import os
import re
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from conftest import first_and_rest
from ancf_opt.cli.commands import main
from ancf_opt.model.codegen import CompileError, compile_library
from ancf_opt.statics.forward import ForwardSolver
from ancf_opt.scene import SceneError, build_model, load_cases, parse_scene, read_scene_file
from ancf_opt.study import parse_study, run_study

from conftest import GOOD_TOML, scene_dict
from test_study import small_study, table

ROOT = Path(__file__).resolve().parents[1]
GOOD = GOOD_TOML


def write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text))
    return path


# -- 1. a resumed study never reuses a task computed from other inputs -------------------
def test_a_resumed_study_recomputes_tasks_whose_inputs_changed(tmp_path):
    data = small_study(max_moment=[0.01])
    run_study(parse_study(data), tmp_path)
    first = table(tmp_path)
    stiffer = copy.deepcopy(data)
    stiffer["material"]["youngs_modulus"] = 4.0e5      # 100x softer: more is reached
    calls = []
    run_study(parse_study(stiffer), tmp_path, progress=lambda d, t, n: calls.append((d, n)))
    assert calls[0] == (0, "start")                    # nothing reused
    assert table(tmp_path) != first
    assert sum(r["reached"] == "True" for r in table(tmp_path)) > \
        sum(r["reached"] == "True" for r in first)


def test_a_resumed_study_recomputes_tasks_computed_by_other_code(tmp_path, monkeypatch):
    # The version alone did not change between two working copies of one release.
    import ancf_opt.study.tasks as study_module
    study = parse_study(small_study(max_moment=[0.01]))
    run_study(study, tmp_path)
    calls = []
    run_study(study, tmp_path, progress=lambda d, t, n: calls.append((d, n)))
    assert calls[0][1] == "resumed"
    monkeypatch.setattr(study_module, "source_digest", lambda: "other source")
    calls = []
    run_study(study, tmp_path, progress=lambda d, t, n: calls.append((d, n)))
    assert calls[0] == (0, "start")


@pytest.mark.parametrize("content", ["", "{\"kind\": \"workspace\", \"rows\": [", "{}",
                                     "\xff\xfe garbage"])
def test_a_broken_task_file_is_recomputed_with_a_warning(tmp_path, content):
    study = parse_study(small_study(max_moment=[0.01]))
    run_study(study, tmp_path)
    first = table(tmp_path)
    (task,) = (tmp_path / "tasks").glob("*.json")
    task.write_text(content, errors="surrogateescape")
    with pytest.warns(RuntimeWarning, match="not a complete result of this task"):
        run_study(study, tmp_path)
    assert table(tmp_path) == first


# -- 2. the scene name is not a path -------------------------------------------------------
@pytest.mark.parametrize("name", ["/some/dir/victim", "../x", "..", "", "a\x00b", "x" * 300,
                                  ".hidden", "a/b"])
def test_a_scene_name_that_is_not_a_folder_name_is_rejected(tmp_path, name, capsys):
    text = GOOD.replace('name = "small"', f"name = {json.dumps(name)}")
    scene = write(tmp_path / "s.toml", text)
    assert main(["check", str(scene)]) == 2
    assert "error: name:" in capsys.readouterr().err


def test_a_file_stem_becomes_a_safe_default_name(tmp_path):
    scene = write(tmp_path / "my robot (v2).toml", GOOD.replace('name = "small"\n', ""))
    assert parse_scene(read_scene_file(scene), name=scene.stem).name == "my_robot__v2_"


# -- 3. huge and tiny numbers -----------------------------------------------------------------
def test_a_huge_direction_is_a_direction_not_a_zero_load():
    data = scene_dict(loads=[{"kind": "moment", "node": "tip", "direction": [0, 1e300, 0],
                              "magnitude": 0.01}])
    (case,) = load_cases(parse_scene(data))[:1]
    assert np.allclose(case.loads, [0.0, 0.01 * 0.5, 0.0])     # cases scale by lambda 0.5


@pytest.mark.parametrize("change, key", [
    ({"loads": [{"kind": "moment", "node": "tip", "direction": [0, 1, 0],
                 "magnitude": 1.7e308}]}, "loads[0].magnitude"),
    ({"loads": [{"kind": "moment", "node": "tip", "direction": [0, 1, 0], "magnitude": 1e300,
                 "unit": "pi*EI/L"}]}, "loads[0].magnitude"),
    ({"geometry": {"length": 1e-300}}, "geometry.length"),
    ({"geometry": {"outer_diameter": 1e300}}, "geometry.outer_diameter"),
    ({"material": {"youngs_modulus": 1e300}}, "material.youngs_modulus"),
    ({"mesh": {"elements": 9223372036854775807}}, "mesh.elements"),
    ({"mesh": {"elements": 100000}}, "mesh.elements"),
])
def test_numbers_that_would_break_a_solve_are_rejected_at_check(change, key):
    with pytest.raises(SceneError, match="^" + re.escape(key) + ":"):
        parse_scene(scene_dict(**change))


# -- 4. Ctrl-C ---------------------------------------------------------------------------------
def _solve_process(scene: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ancf_opt.cli", "solve", str(scene),
                             "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)


READY = "ready"


def _interruptible_solve(scene: Path, out: Path) -> subprocess.Popen:
    """A solve as the ``ancf-opt`` command runs it (``console()``), started in a child that
    prints READY once the command has taken Ctrl-C over (its SIGINT handler is no longer
    Python's default). A Ctrl-C before the command's module is imported lands in the
    interpreter's own start-up (site, the import of the entry point), where no program
    can turn it into a clean exit: under load that took longer than the 0.1 s this test
    once slept, and the child died with -2. One after the import but before console()
    runs lands in the child's own lines (a traceback, exit 1: the one failure of this
    test seen, an exit code other than 130 beside three other solves whose output was
    not kept, fits it). The command's first act is to take Ctrl-C over, so every phase
    of its run (argument parsing, imports, build, solve, writing, exit) is still hit."""
    code = ("import signal, sys, threading, time\n"
            "from ancf_opt.cli.commands import console\n"
            f"sys.argv = ['ancf-opt', 'solve', {str(scene)!r}, '--out', {str(out)!r}]\n"
            "def ready():\n"
            "    while signal.getsignal(signal.SIGINT) is signal.default_int_handler:\n"
            "        time.sleep(0.001)\n"
            f"    print({READY!r}, flush=True)\n"
            "threading.Thread(target=ready, daemon=True).start()\n"
            "console()\n")
    run = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, cwd=ROOT)
    assert READY in (line.strip() for line in run.stdout)   # progress lines may come first
    return run


def _complete_set(out: Path) -> set[str]:
    return {p.name for p in out.iterdir()}


CTRL_C_DELAYS = (0.0, 0.9, 2.2, 0.1, 0.2, 0.3, 0.5, 1.5, 3.0)
"""Seconds from the child's start to the Ctrl-C: in the imports, the build, the solve, the
exit (the first three spread over them; the rest are the slow set's)."""


@pytest.mark.parametrize("method", ["reduced", "nlp"])
@first_and_rest(3)
def test_ctrl_c_stops_promptly_and_keeps_the_previous_result_set(tmp_path, method, part):
    text = (ROOT / "problems" / "inverse_trajectory.toml").read_text()
    text = text.replace("compare_ism = true", f"compare_ism = true\nmethod = \"{method}\"")
    scene = write(tmp_path / "trajectory.toml", text)
    out = tmp_path / "out"
    first = _solve_process(scene, out)
    assert first.wait(timeout=300) == 0
    previous = {name: (out / name).read_bytes() for name in _complete_set(out)}
    assert "result.json" in previous and len(previous) == 7   # json, 4 figures, gif, vtu
    for delay in CTRL_C_DELAYS[part]:
        run = _interruptible_solve(scene, out)
        time.sleep(delay)
        run.send_signal(signal.SIGINT)
        code = run.wait(timeout=120)   # a hang guard, not a speed claim
        stderr = run.stderr.read()
        if code == 0:              # it had finished: then the new set is complete
            assert _complete_set(out) == set(previous)
            # and it is the set the next interrupted run must keep (its timings differ)
            previous = {name: (out / name).read_bytes() for name in _complete_set(out)}
            continue
        assert code == 130, stderr
        assert stderr.strip().splitlines()[-1].startswith("interrupted:")
        assert "Traceback" not in stderr
        now = {name: (out / name).read_bytes() for name in _complete_set(out)}
        assert now == previous
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_ctrl_c_during_the_swap_does_not_report_a_written_set_as_interrupted(
        tmp_path, monkeypatch, capsys, number):
    # The CI race: a Ctrl-C during or after the renames was delivered after them and
    # the run said "interrupted: nothing written" (130) over the complete new set.
    import ancf_opt.output.files as output
    scene = write(tmp_path / "s.toml", GOOD)
    out = tmp_path / "out"
    rename = os.rename

    # Another thread, as BLAS, CasADi or an earlier test leave: the kernel delivers a
    # Ctrl-C to it when the main thread masks SIGINT (the first fix did, and CI failed).
    idle = threading.Event()
    other = threading.Thread(target=idle.wait, daemon=True)
    other.start()

    def rename_then_ctrl_c(src, dst):
        rename(src, dst)
        if Path(dst) == out:
            signal.pthread_kill(other.ident, number)
            signal.pthread_kill(threading.main_thread().ident, number)
            time.sleep(0.05)   # the other thread runs Python's C handler meanwhile

    monkeypatch.setattr(output.os, "rename", rename_then_ctrl_c)
    before = signal.getsignal(number)
    try:
        code = main(["solve", str(scene), "--out", str(out), "--no-plot"])
    finally:
        idle.set()
    assert code == 0
    assert "interrupted" not in capsys.readouterr().err
    assert json.loads((out / "result.json").read_text())["all_converged"]
    assert signal.getsignal(number) is before   # main gives the handler back


def test_sigterm_stops_a_run_as_ctrl_c_does(monkeypatch, capsys):
    """A polite kill (SIGTERM: a job scheduler, a closing terminal) is an interruption:
    exit 130, the interrupted message, the handler given back (it was exit -15 with a
    staging folder left behind)."""
    import ancf_opt.cli.commands as cli

    def killed(args):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)

    monkeypatch.setattr(cli, "_solve", killed)
    before = signal.getsignal(signal.SIGTERM)
    assert main(["solve", "any.toml"]) == 130
    assert capsys.readouterr().err.startswith("interrupted:")
    assert signal.getsignal(signal.SIGTERM) is before


def test_sigterm_during_a_solve_keeps_the_previous_result_set(tmp_path):
    """The ancf-opt command killed politely once it has started solving (its first
    line printed): exit 130 or, had it finished, 0 with the new complete set; the
    previous set otherwise kept, no staging folder left."""
    scene = write(tmp_path / "trajectory.toml",
                  (ROOT / "problems" / "inverse_trajectory.toml").read_text())
    out = tmp_path / "out"
    assert _solve_process(scene, out).wait(timeout=300) == 0
    previous = {name: (out / name).read_bytes() for name in _complete_set(out)}
    run = _interruptible_solve(scene, out)
    run.stdout.readline()   # the scene's first line: the command is running
    run.send_signal(signal.SIGTERM)
    code = run.wait(timeout=120)   # a hang guard, not a speed claim
    stderr = run.stderr.read()
    assert code in (0, 130), stderr
    assert "Traceback" not in stderr
    if code == 130:
        assert stderr.strip().splitlines()[-1].startswith("interrupted:")
        assert {name: (out / name).read_bytes() for name in _complete_set(out)} == previous
    else:
        assert _complete_set(out) == set(previous)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]


def test_a_ctrl_c_that_breaks_an_import_is_an_interruption_not_a_bug(monkeypatch, capsys):
    # CI: Ctrl-C during the import of a C extension made it fail with "ImportError:
    # initialization failed", reported as an internal error (exit 3).
    import ancf_opt.cli.commands as cli

    def import_stopped_by_ctrl_c(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    monkeypatch.setattr(cli, "_solve", import_stopped_by_ctrl_c)
    assert main(["solve", "any.toml"]) == 130
    assert capsys.readouterr().err.startswith("interrupted:")


def test_an_output_folder_with_other_files_is_refused(tmp_path, capsys):
    scene = write(tmp_path / "s.toml", GOOD)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    assert main(["solve", str(scene), "--out", str(out)]) == 2
    assert "holds files that are not an ancf-opt result set" in capsys.readouterr().err
    assert (out / "thesis.tex").read_text() == "precious"


def test_an_unwritable_output_is_found_before_solving(tmp_path, capsys):
    scene = write(tmp_path / "s.toml", GOOD)
    blocker = tmp_path / "file"
    blocker.write_text("")
    start = time.perf_counter()
    assert main(["solve", str(scene), "--out", str(blocker / "out")]) == 2
    assert "--out" in capsys.readouterr().err
    assert time.perf_counter() - start < 5


# -- 5. / 6. compiled code: honest flag, a verified cache, a fallback -----------------------
def _tiny_function(name="tiny"):
    x = ca.SX.sym("x", 2)
    return ca.Function(name, [x], [ca.sin(x) * 3])


def _fake_compiler(folder: Path, body: str) -> None:
    folder.mkdir()
    gcc = folder / "gcc"
    gcc.write_text("#!/bin/sh\n" + body + "\n")
    gcc.chmod(0o755)


def test_a_truncated_cached_library_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("ANCF_OPT_CACHE", str(tmp_path / "cache"))
    library = compile_library(_tiny_function())
    library.write_bytes(library.read_bytes()[:1000])      # a crash mid-copy
    with pytest.warns(RuntimeWarning, match="building it again"):
        rebuilt = compile_library(_tiny_function())
    assert rebuilt == library and len(rebuilt.read_bytes()) > 1000
    ctypes.CDLL(str(rebuilt))


def test_another_functions_library_under_this_ones_name_is_rebuilt(tmp_path, monkeypatch):
    """A poisoned cache (issue 34): another function's library copied under this one's
    name with its own checksum file was loaded (a segfault, or a singular LU from wrong
    numbers). Its bytes hold another cache key: rebuilt, with a warning."""
    monkeypatch.setenv("ANCF_OPT_CACHE", str(tmp_path / "cache"))
    x = ca.SX.sym("x", 2)
    mine = compile_library(ca.Function("same_name", [x], [ca.sin(x) * 3]))
    theirs = compile_library(ca.Function("same_name", [x], [ca.cos(x) * 5 + x]))
    assert mine != theirs
    own = mine.read_bytes()
    mine.write_bytes(theirs.read_bytes())
    sha = mine.with_name(mine.name + ".sha256")
    sha.write_bytes(theirs.with_name(theirs.name + ".sha256").read_bytes())
    with pytest.warns(RuntimeWarning, match="is not the library of this function"):
        rebuilt = compile_library(ca.Function("same_name", [x], [ca.sin(x) * 3]))
    assert rebuilt == mine and rebuilt.read_bytes() != theirs.read_bytes()
    assert mine.name.split("_")[-1][:-3].encode() in rebuilt.read_bytes()   # its own key
    assert len(rebuilt.read_bytes()) == len(own)


def test_a_first_compile_says_so_on_the_console(tmp_path, monkeypatch, capsys):
    """A cold cache kept a first tendon-robot run busy for 86 s with nothing on screen
    (issue 34): the command line shows one line when a run first compiles."""
    import ancf_opt.model.codegen as codegen
    from ancf_opt.cli.commands import _show_compiling
    monkeypatch.setenv("ANCF_OPT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(codegen, "_ANNOUNCED", [])
    for name in ("handlers", "propagate", "level"):   # restored after the test
        monkeypatch.setattr(codegen.LOG, name, getattr(codegen.LOG, name))
    _show_compiling()
    compile_library(_tiny_function("first"))
    compile_library(_tiny_function("second"))
    lines = capsys.readouterr().out.splitlines()
    assert lines == [f"  compiling the model's functions to C: once per model and machine, "
                     f"then kept in {tmp_path / 'cache'} (a first run can take a minute or "
                     f"more)"]
    compile_library(_tiny_function("first"))   # cached: nothing to say
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("body, message", [
    ("exit 1", "failed"),
    ('for a; do case "$prev" in -o) echo garbage > "$a";; esac; prev="$a"; done',
     "does not load"),
])
def test_a_broken_compiler_gives_a_compile_error_and_no_cache_entry(tmp_path, monkeypatch,
                                                                    body, message):
    monkeypatch.setenv("ANCF_OPT_CACHE", str(tmp_path / "cache"))
    _fake_compiler(tmp_path / "bin", body)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}:{os.environ['PATH']}")
    with pytest.raises(CompileError, match=message):
        compile_library(_tiny_function("broken"))
    assert not list((tmp_path / "cache").glob("broken_*"))


def test_an_unusable_cache_falls_back_to_the_vm_and_says_so(tmp_path, monkeypatch):
    cache = tmp_path / "cache-is-a-file"
    cache.write_text("")
    monkeypatch.setenv("ANCF_OPT_CACHE", str(cache))
    scene = write(tmp_path / "s.toml", GOOD + "[solver]\ncompile = true\n")
    out = tmp_path / "out"
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 0
    document = json.loads((out / "result.json").read_text())
    assert document["compiled"] is False and document["all_converged"]


# -- 8. files the reader chokes on ---------------------------------------------------------------
@pytest.mark.parametrize("make, message", [
    (lambda p: p.write_text("a = " + "[" * 1200 + "]" * 1200), "nested too deeply"),
    (lambda p: p.write_bytes(b"name = \"\xff\xfe\"\n"), "not UTF-8"),
    (lambda p: p.mkdir(), "is a folder"),
    (lambda p: p.write_text(GOOD + "[material]\nyoungs_modulus = 1.0\n"), "defined twice"),
    (lambda p: p.write_text(GOOD.replace("length = 0.4", "length = 0.4\nlength = 0.5")),
     "key 'length' is defined twice"),
])
def test_unreadable_scene_files_give_one_line_errors(tmp_path, make, message, capsys):
    path = tmp_path / "scene.toml"
    make(path)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


# -- 9. options -----------------------------------------------------------------------------------
@pytest.mark.parametrize("workers", ["0", "-3"])
def test_study_workers_must_be_positive(tmp_path, workers, capsys):
    assert main(["study", str(ROOT / "problems" / "design_study.toml"), "--workers", workers,
                 "--out", str(tmp_path)]) == 2
    assert "--workers: must be >= 1" in capsys.readouterr().err


def test_bench_repeats_must_be_positive(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "forward", "--repeats", "0"])
    assert exit_.value.code == 2 and "must be >= 1" in capsys.readouterr().err


def test_study_workers_end_with_their_parent(tmp_path):
    script = tmp_path / "parent.py"
    script.write_text(textwrap.dedent(f"""
        import os, sys, time
        from concurrent.futures import ProcessPoolExecutor
        from multiprocessing import get_context
        sys.path.insert(0, {str(ROOT)!r})
        from ancf_opt.study.run import _exit_with_parent
        if __name__ == "__main__":
            pool = ProcessPoolExecutor(1, mp_context=get_context("spawn"),
                                       initializer=_exit_with_parent, initargs=(os.getpid(),))
            print(pool.submit(os.getpid).result(), flush=True)
            pool.submit(time.sleep, 600)
            time.sleep(0.5)
            os.kill(os.getpid(), 9)
    """))
    parent = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            timeout=120)
    worker = int(parent.stdout.split()[0])
    for _ in range(50):
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(worker, 9)
    pytest.fail("the worker outlived its parent by 5 s")


# -- 10. the Python API names bad arguments ----------------------------------------------------
def test_forward_solve_rejects_complex_loads_and_another_mesh(make_scene):
    scene = make_scene()
    solver = ForwardSolver(build_model(scene), scene.solver)
    u = load_cases(scene)[0].loads
    with pytest.raises(ValueError, match="loads: must be 3 real numbers"):
        solver.solve(u * (1 + 1j))
    other = make_scene(mesh={"elements": 8})
    first = ForwardSolver(build_model(other), other.solver).solve(load_cases(other)[0].loads)
    with pytest.raises(ValueError, match="initial: a result of this model is needed"):
        solver.solve(u, initial=first)


# -- 11. exit codes and file modes ----------------------------------------------------------------
def test_an_internal_error_is_one_line_and_exit_3(tmp_path, monkeypatch, capsys):
    import ancf_opt.cli.solve as run

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(run, "run_scene", broken)
    scene = write(tmp_path / "s.toml", GOOD)
    assert main(["solve", str(scene), "--out", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: ZeroDivisionError: a bug" in err
    assert main(["--debug", "solve", str(scene), "--out", str(tmp_path / "out")]) == 3
    assert "Traceback" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_result_files_follow_the_umask(tmp_path):
    scene = write(tmp_path / "s.toml", GOOD)
    old = os.umask(0o022)
    try:
        assert main(["solve", str(scene), "--out", str(tmp_path / "out")]) == 0
    finally:
        os.umask(old)
    for name in ("result.json", "shape.png"):
        assert stat.S_IMODE((tmp_path / "out" / name).stat().st_mode) == 0o644


def test_version():
    output = subprocess.run([sys.executable, "-m", "ancf_opt.cli", "--version"],
                            capture_output=True, text=True, cwd=ROOT)
    assert output.returncode == 0 and output.stdout.startswith("ancf-opt ")


def test_the_schema_rejects_what_it_should():
    """The schema is not vacuous: a result without its cases, or with a wrong outcome,
    fails; the inverse trajectory's shipped result passes."""
    import jsonschema
    from conftest import validate_result
    shipped = json.loads((ROOT / "results" / "inverse_trajectory" / "result.json").read_text())
    validate_result(shipped)
    broken = copy.deepcopy(shipped)
    broken["methods"][shipped["method"]][0]["outcome"] = "probably"
    with pytest.raises(jsonschema.ValidationError):
        validate_result(broken)
    del broken["methods"]
    with pytest.raises(jsonschema.ValidationError):
        validate_result(broken)


@pytest.mark.parametrize("path", sorted((ROOT / "results").glob("*/result.json")),
                         ids=lambda p: p.parent.name)
def test_shipped_results_follow_the_schema(path):
    from conftest import validate_result
    validate_result(json.loads(path.read_text()))


def test_solve_exports_the_shapes_for_paraview(tmp_path):
    import meshio
    scene = write(tmp_path / "s.toml", GOOD)
    out = tmp_path / "out"
    assert main(["solve", str(scene), "--out", str(out), "--no-plot"]) == 0
    mesh = meshio.read(out / "shapes.vtu")
    document = json.loads((out / "result.json").read_text())
    tips = [case["tip_position"] for case in document["cases"]]
    shape = mesh.cell_data["shape"][0]
    assert sorted(set(shape.tolist())) == list(range(len(tips)))
    lines = mesh.cells_dict["line"]
    for k, tip in enumerate(tips):      # each polyline ends at its case's tip
        last = lines[shape == k][-1, 1]
        assert np.allclose(mesh.points[last], tip, atol=1e-12)


def test_the_readme_python_example_runs(monkeypatch, capsys):
    """The README's Python block is run as written, from the repository root."""
    text = (ROOT / "README.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(ROOT)
    exec(compile(block, "README.md", "exec"), {})
    printed = capsys.readouterr().out
    assert "reached" in printed and "unreachable" in printed
