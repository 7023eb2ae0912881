"""ancf-opt: statics of ANCF continuum robots.

  solve SCENE   forward scenes: equilibrium of every load case; target scenes: the
                B-spline target shapes; inverse scenes ([inverse]): the actuation that
                reaches every target, checked by forward solves
  study SCENE   design study ([study]): workspace maps and required actuation
  calibrate SCENE  fit a scene's [calibration] parameters to recorded rows
  check SCENE   read and check a scene or study file, solve nothing
  bench SUITE   benchmarks (forward, accuracy, stress, scaling, inverse, tendon, contact,
                calibration) into results/bench

Exit codes: 0 done; 1 solved but not converged or a target not reached; 2 bad input
(scene, options, output folder) or a full disk, named; 3 internal error (a bug: the traceback with --debug);
130 interrupted (Ctrl-C or SIGTERM), the previous result set kept (one once the new set
is swapped in is ignored: the run is done).
"""
from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
import traceback
import warnings
from pathlib import Path

from typing import TYPE_CHECKING

from .. import __version__
from ..bench import SUITES
from ..core.errors import BadInput
from ..core.interrupts import STOP_SIGNALS
from .bench import CALIBRATION_SCENE, INVERSE_SCENE, positive_int, run_bench
from .calibrate import run_calibrate
from .paths import out_folder

if TYPE_CHECKING:
    from ..output.files import ResultFolder

EXIT_NOT_CONVERGED, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 1, 2, 3, 130


def _solve(args: argparse.Namespace) -> int:
    from ..output.files import ResultFolder
    from ..output.registry import RESULT_FILES
    from ..scene import load_scene
    scene = load_scene(args.scene)
    out = out_folder(args.out, Path("results") / scene.name)
    # Staged beside the output folder (checked writable now, before any solving) and
    # swapped into place only when the whole set is written.
    with ResultFolder(out, RESULT_FILES) as folder:
        print(f"{scene.name}: {scene.n_elements} elements, {scene.elastic.name} model")
        if scene.inverse is not None:
            status = _solve_inverse(scene, folder, args.no_plot)
        else:
            status = _solve_forward(scene, folder, args.no_plot)
        folder.commit()
    _print_written(out)
    if status:
        what = "some targets were not reached" if scene.inverse is not None else \
            "some load cases did not converge"
        print(f"error: {what} (see 'status' in {out / 'result.json'})", file=sys.stderr)
    return status


def _print_written(out: Path) -> None:
    print("wrote " + ", ".join(str(out / p.name) for p in sorted(out.iterdir())))


def _solve_forward(scene, folder: ResultFolder, no_plot: bool) -> int:
    from ..output.registry import FORWARD_OUTPUTS, write_outputs
    from .solve import run_scene

    def progress(name, result):
        state = "converged" if result.converged else f"NOT CONVERGED: {result.status}"
        print(f"  {name}: {state}; {result.newton_iterations} Newton iterations, "
              f"{result.load_steps} load steps, {result.solve_time_s * 1e3:.1f} ms",
              flush=True)

    run = run_scene(scene, progress)
    names = [c.cable.name for c in scene.cables]
    for record in run.document["cases"]:
        if record["slack_cables"]:
            slack = [names[k - 1] for k in record["slack_cables"]]
            print(f"  {record['name']}: slack (commanded longer than their path, at zero "
                  f"tension): {', '.join(slack)}")
        if record["outer_surface_axial_strain"]:
            strain = record["outer_surface_axial_strain"]
            print(f"  {record['name']}: outer-surface axial strain {strain['min']:+.4f} .. "
                  f"{strain['max']:+.4f}")
        _print_stability(record)
    write_outputs(FORWARD_OUTPUTS, scene, run, folder.path, figures=not no_plot)
    return 0 if run.all_converged else EXIT_NOT_CONVERGED


def _print_stability(record: dict) -> None:
    """A warning line for an equilibrium that is not stable, and for a load path that
    passed an unstable state (docs/stability.md)."""
    stability, name = record["stability"], record["name"]
    if stability is not None and stability["kind"] != "stable":
        print(f"  warning: {name}: the equilibrium is {stability['kind'].upper()} (smallest "
              f"scaled eigenvalue {stability['smallest_eigenvalue']:.3g}): a small "
              f"disturbance moves the robot away from it")
    unstable_at = record.get("unstable_along_path_at")
    if unstable_at is not None and (stability is None or stability["kind"] == "stable"):
        print(f"  warning: {name}: the load path passed an unstable state at load factor "
              f"{unstable_at:.3g} (a bifurcation or a fold): the equilibrium reached need "
              f"not be the one the robot takes as the load grows")


def _print_second_start(record: dict) -> None:
    """A line for a target whose two starts ended at different optima
    (docs/results.md, ``second_start``)."""
    second = record.get("second_start")
    if second is not None and second["disagree"]:
        print(f"  note: {record['name']}: two starts ended at different optima (objective "
              f"{second['objective_first']:.4g} and {second['objective_second']:.4g}); the "
              f"answer is the {second['kept']} start's, the lower")


BASELINE = "ism"
"""The paper's inverse method (Eq. 67), run beside the scene's method as the baseline it
is compared with (``inverse.compare_ism``)."""


def _progress_bar(method: str, k: int, n: int, result) -> None:
    done = int(20 * (k + 1) / n)
    state = "reached" if result.reached else result.outcome.upper()
    if method == BASELINE and not result.reached:
        state = f"missed by the baseline ({result.outcome})"
    print(f"  {method:7s} [{'#' * done}{'.' * (20 - done)}] {k + 1}/{n} {result.name}: "
          f"{state}, tip error {result.tip_error_L:.2e} L, {result.iterations} it, "
          f"{result.evaluations} forward solves, {1e3 * result.total_time_s:.1f} ms",
          flush=True)


def _solve_inverse(scene, folder: ResultFolder, no_plot: bool) -> int:
    from ..output.registry import INVERSE_OUTPUTS, write_outputs
    from .solve import run_inverse_scene
    if scene.inverse.compare_ism and scene.inverse.settings.method != BASELINE:
        print(f"  ({BASELINE}: the paper's inverse method (Eq. 67), solved as the baseline to "
              f"compare with; its misses are not this toolkit's answers, which are "
              f"{scene.inverse.settings.method}'s)")
    run = run_inverse_scene(scene, _progress_bar)
    for record in run.document["methods"][run.document["method"]]:
        _print_stability(record)
        _print_second_start(record)
    write_outputs(INVERSE_OUTPUTS, scene, run, folder.path, figures=not no_plot)
    return 0 if run.all_reached else EXIT_NOT_CONVERGED


def _study(args: argparse.Namespace) -> int:
    from ..scene import read_scene_file
    from ..study import parse_study, run_study
    if args.workers < 1:
        raise BadInput(f"--workers: must be >= 1, got {args.workers}")
    path = Path(args.scene)
    data = read_scene_file(path)
    study = parse_study(data, name=path.stem)
    out = out_folder(args.out, Path("results") / study.name)
    start = time.perf_counter()

    resumed = []

    def progress(done: int, total: int, name: str) -> None:
        bar = int(20 * done / max(total, 1))
        elapsed = time.perf_counter() - start
        if not resumed:
            resumed.append(done)   # tasks found finished take no time: not in the rate
        solved = done - resumed[0]
        eta = f", about {elapsed / solved * (total - done):.0f} s left" \
            if solved and done < total else ""
        print(f"  [{'#' * bar}{'.' * (20 - bar)}] {done}/{total} tasks ({name}), "
              f"{elapsed:.0f} s{eta}", flush=True)

    where = f"Dask scheduler {args.scheduler}" if args.scheduler else \
        f"{args.workers} local worker{'s' if args.workers > 1 else ''}"
    print(f"{study.name}: {len(study.designs)} designs on {where}")
    cores = os.cpu_count() or 1
    if args.scheduler is None and args.workers > cores:
        print(f"  note: {args.workers} workers on {cores} cores share them: no faster than "
              f"--workers {cores}")
    elif args.scheduler is None and args.workers == 1 and cores > 1 and len(study.designs) > 1:
        print(f"  tip: designs are independent; --workers {cores} runs {cores} at once")
    run_study(study, out, workers=args.workers, scheduler=args.scheduler, progress=progress,
              figures=True)
    _print_written(out)
    print(f"wall time {time.perf_counter() - start:.1f} s")
    return 0


def _check(args: argparse.Namespace) -> int:
    from ..scene import load_scene, read_scene_file
    data = read_scene_file(Path(args.scene))
    if "study" in data:
        from ..study import parse_study
        study = parse_study(data, name=Path(args.scene).stem)
        print(f"{args.scene}: ok (design study, {len(study.designs)} designs)")
        return 0
    if "calibration" in data:
        from ..calibration.read import load_calibration
        calibration = load_calibration(args.scene)
        print(f"{args.scene}: ok (calibration, {len(calibration.parameters)} parameters; "
              f"the CSV files are read by `ancf-opt calibrate`)")
        return 0
    # Every target that can fail was checked by the tip-target rule as the scene was
    # read; their shapes are built by the solve (65 ms each: 11 minutes for 10,000).
    scene = load_scene(args.scene)
    counts = [(scene.n_elements, "element"), (len(scene.loads), "load"),
              (len(scene.cables), "cable"), (len(scene.obstacles), "obstacle")]
    if scene.inverse is None:   # an inverse scene has no cases: its loads act as they are
        counts.append((len(scene.cases.values), "case"))
    counts.append((len(scene.targets), "target"))
    print(f"{args.scene}: ok (" + ", ".join(f"{n} {what}{'' if n == 1 else 's'}"
                                            for n, what in counts)
          + (f", inverse by {scene.inverse.actuation}" if scene.inverse is not None else "")
          + ")")
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="ancf-opt", description=__doc__,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--version", action="version", version=f"ancf-opt {__version__}")
    top.add_argument("--debug", action="store_true",
                     help="show the traceback of an internal error")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    solve = sub.add_parser("solve", help="solve a scene: forward load cases, target shapes, "
                           "or inverse statics over its targets")
    solve.add_argument("scene")
    solve.add_argument("--out", help="output folder (default results/<scene name>); it must "
                       "be new, empty or an earlier result set")
    solve.add_argument("--no-plot", action="store_true",
                       help="write result.json only, no figures")
    solve.set_defaults(run=_solve)
    check = sub.add_parser("check", help="read and check a scene, study or calibration file "
                           "only")
    check.add_argument("scene")
    check.set_defaults(run=_check)
    study = sub.add_parser("study", help="design study: workspace and required actuation")
    study.add_argument("scene")
    study.add_argument("--out", help="output folder (default results/<study name>)")
    study.add_argument("--workers", type=int, default=1,
                       help="local worker processes (default 1; at most the core count "
                       "helps)")
    study.add_argument("--scheduler", help="Dask scheduler address, or 'local' for a "
                       "distributed.LocalCluster of --workers processes")
    study.set_defaults(run=_study)
    calibrate = sub.add_parser("calibrate", help="fit a scene's [calibration] parameters to "
                               "recorded marker positions")
    calibrate.add_argument("scene")
    calibrate.add_argument("--out", help="output folder (default results/<scene name>)")
    calibrate.add_argument("--no-plot", action="store_true", help="no figures")
    calibrate.add_argument("--workers", type=int, default=1,
                           help="processes for the rows' equilibria (default 1; the same "
                           "answer on any number, at most the core count helps)")
    calibrate.set_defaults(run=run_calibrate)
    bench = sub.add_parser("bench", help="accuracy and run-time benchmarks")
    bench.add_argument("suite", choices=SUITES)
    bench.add_argument("--scene", default=INVERSE_SCENE,
                       help="inverse, stress, scaling: the inverse scene to start from "
                            "(tendon: problems/tendon_robot.toml; calibration: "
                            f"{CALIBRATION_SCENE})")
    bench.add_argument("--out", help="output folder (default results/bench); a run replaces "
                       "its suite's files there and keeps the other suites'")
    bench.add_argument("--repeats", type=positive_int, default=None,
                       help="timed repetitions, medians reported (default: forward 7, "
                            "others 5)")
    bench.add_argument("--elements", type=positive_int, nargs="+", default=[4, 8, 16, 32, 64],
                       help="forward, accuracy: the element counts of the refinement tables "
                            "(default 4 8 16 32 64)")
    bench.add_argument("--no-compile", action="store_true",
                       help="evaluate element functions in CasADi's virtual machine only")
    bench.set_defaults(run=run_bench)
    return top


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code (see the module docstring). Everything that
    loads the solvers happens inside the handlers, so Ctrl-C during start-up is also a
    clean exit 130. A solve ignores Ctrl-C once its result set is written; the caller's
    SIGINT handler is restored on return."""
    handlers = {number: signal.getsignal(number) for number in STOP_SIGNALS}
    try:
        return _run(argv)
    finally:
        if threading.current_thread() is threading.main_thread():
            for number, handler in handlers.items():
                signal.signal(number, handler)


def _noted_interrupts() -> list[int]:
    """A list that gets an entry at every Ctrl-C or SIGTERM from now on; either raises
    KeyboardInterrupt. Only the main thread receives signals."""
    seen: list[int] = []
    if threading.current_thread() is threading.main_thread():
        def note(signum, frame):
            seen.append(signum)
            raise KeyboardInterrupt

        for number in STOP_SIGNALS:
            signal.signal(number, note)
    return seen


def _show_compiling() -> None:
    """The compiled-code cache's first build of a run on the console (a cold cache can
    keep a first run busy for a minute or more with nothing else on screen)."""
    class Console(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            print(f"  {record.getMessage()}", flush=True)   # the stdout of the moment

    log = logging.getLogger("ancf_opt.compile")
    log.handlers = [Console()]
    log.setLevel(logging.INFO)
    log.propagate = False


def _ignore_stop_signals() -> None:
    for number in STOP_SIGNALS:
        signal.signal(number, signal.SIG_IGN)


def _interrupted() -> int:
    # A SIGINT that CasADi consumed in C code can still be pending for Python; ignore it,
    # or it would kill the process on its way out instead of exiting 130.
    _ignore_stop_signals()
    print("interrupted: nothing written; an earlier result set is kept as it was",
          file=sys.stderr)
    return EXIT_INTERRUPTED


def _run(argv: list[str] | None = None) -> int:
    args = None
    interrupts = _noted_interrupts()
    try:
        args = parser().parse_args(argv)
        import matplotlib
        matplotlib.use("Agg")   # files only; chosen here, not at import of library modules
        warnings.formatwarning = lambda message, *_, **__: f"warning: {message}\n"
        _show_compiling()
        return args.run(args)
    except BadInput as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return _interrupted()
    except Exception as err:
        if interrupts:
            # What a Ctrl-C broke on its way: an extension module whose import it stopped
            # half-way fails with "ImportError: initialization failed" (CI found it).
            return _interrupted()
        # A bug: one line, the traceback on request.
        if args is not None and args.debug:
            traceback.print_exc()
        print(f"internal error: {type(err).__name__}: {err} (ancf-opt {__version__}; "
              f"rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def console() -> None:
    """The ``ancf-opt`` command: :func:`main`, then exit with its code.

    Once the work is done, Ctrl-C is ignored: Python restores the default SIGINT action
    while it shuts down, and a Ctrl-C then would kill a finished run (exit -2). An
    interrupted run leaves without the interpreter's shutdown: a Ctrl-C that stopped the
    import of a C extension half-way (CasADi, SciPy) made the shutdown crash (exit -6 or
    -2 instead of 130); its output is already settled (the result folder is swapped or
    left as it was before main returns)."""
    try:
        code = _run()   # not main(): the handler stays ignored after a committed solve
        _ignore_stop_signals()
    except KeyboardInterrupt:
        # A Ctrl-C that escaped _run: a second one (CasADi can leave one pending) landing
        # in _run's own handling before it ignores SIGINT (found under load), or one in
        # the instant between the two lines above. A solve ignores Ctrl-C once its set is
        # committed, so nothing was written: the same exit and message as any interrupt.
        code = _interrupted()
    sys.stdout.flush()
    sys.stderr.flush()
    if code == EXIT_INTERRUPTED:
        os._exit(code)
    sys.exit(code)

