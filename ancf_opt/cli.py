"""Command line: ``ancf-opt solve SCENE``, ``ancf-opt check SCENE``, ``ancf-opt bench``."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .plots import plot_axial_strain, plot_inverse_moments, plot_inverse_shapes, \
    plot_inverse_tip_error, plot_shapes, plot_targets
from .results import write_json_atomically
from .run import run_inverse_scene, run_scene
from .scene import SceneError, load_scene, parse_scene, read_scene_file

RESULT_FILES = ("result.json", "shape.png", "strain.png", "target.png", "inverse_shapes.png",
                "inverse_moments.png", "inverse_tip_error.png")


def _solve(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene)
    out = Path(args.out) if args.out else Path("results") / scene.name
    # Remove the previous run's files first, so a failure never leaves them looking current.
    for name in RESULT_FILES:
        (out / name).unlink(missing_ok=True)

    def progress(name, result):
        state = "converged" if result.converged else f"NOT CONVERGED: {result.status}"
        print(f"  {name}: {state}; {result.newton_iterations} Newton iterations, "
              f"{result.load_steps} load steps, {result.solve_time_s * 1e3:.1f} ms",
              flush=True)

    print(f"{scene.name}: {scene.n_elements} elements, {scene.elastic.name} model")
    if scene.inverse is not None:
        return _solve_inverse(scene, out, args.no_plot)
    run = run_scene(scene, progress)
    for record in run.document["cases"]:
        if record["outer_surface_axial_strain"]:
            strain = record["outer_surface_axial_strain"]
            print(f"  {record['name']}: outer-surface axial strain {strain['min']:+.4f} .. "
                  f"{strain['max']:+.4f}")
    written = [out / "result.json"]
    write_json_atomically(written[0], run.document)
    if not args.no_plot:
        lengths = run.model.properties[:, 0]
        what = f"{scene.elastic.name} model, {scene.n_elements} elements"
        if run.shapes:
            written += [out / "shape.png", out / "strain.png"]
            plot_shapes(run.shapes, lengths, written[-2], f"{scene.name}: deformed shapes "
                        f"({what})")
            plot_axial_strain(run.model, run.shapes, written[-1],
                              f"{scene.name}: axial Green-Lagrange strain ({what})")
        if run.targets:
            written.append(out / "target.png")
            plot_targets(run.targets, lengths, written[-1],
                         f"{scene.name}: B-spline target shapes ({scene.n_elements} elements)")
    print("wrote " + ", ".join(str(p) for p in written))
    if not run.all_converged:
        print("error: some load cases did not converge (see 'status' in result.json)",
              file=sys.stderr)
        return 1
    return 0


def _progress_bar(method: str, k: int, n: int, result) -> None:
    done = int(20 * (k + 1) / n)
    state = "reached" if result.reached else result.outcome.upper()
    print(f"  {method:7s} [{'#' * done}{'.' * (20 - done)}] {k + 1}/{n} {result.name}: "
          f"{state}, tip error {result.tip_error_L:.2e} L, {result.iterations} it, "
          f"{result.evaluations} forward solves, {1e3 * result.total_time_s:.1f} ms",
          flush=True)


def _solve_inverse(scene, out: Path, no_plot: bool) -> int:
    run = run_inverse_scene(scene, _progress_bar)
    written = [out / "result.json"]
    write_json_atomically(written[0], run.document)
    if not no_plot:
        what = f"{scene.name}, {scene.n_elements} elements"
        written += [out / "inverse_shapes.png", out / "inverse_moments.png",
                    out / "inverse_tip_error.png", out / "target.png"]
        plot_inverse_shapes(run.model, run.targets, run.results, written[1],
                            f"{what}: forward-verified shapes")
        plot_inverse_moments(run.document["actuated_nodes"], run.document["moment_bounds"],
                             run.results, written[2], f"{what}: moments per actuated node")
        plot_inverse_tip_error(run.results, run.document["tip_tolerance_L"], written[3],
                               f"{what}: tip error after the forward check")
        plot_targets(run.targets, run.model.properties[:, 0], written[4],
                     f"{scene.name}: B-spline target shapes ({scene.n_elements} elements)")
    print("wrote " + ", ".join(str(p) for p in written))
    if not run.all_reached:
        print(f"error: some targets were not reached by {run.document['method']} (see "
              f"'status' in result.json)", file=sys.stderr)
        return 1
    return 0


def _study(args: argparse.Namespace) -> int:
    from .plots import plot_study_summary, plot_workspaces
    from .study import parse_study, run_study
    path = Path(args.scene)
    data = read_scene_file(path)
    study = parse_study(data, name=path.stem)
    out = Path(args.out) if args.out else Path("results") / study.name
    start = time.perf_counter()

    def progress(done: int, total: int, name: str) -> None:
        bar = int(20 * done / max(total, 1))
        print(f"  [{'#' * bar}{'.' * (20 - bar)}] {done}/{total} tasks ({name}), "
              f"{time.perf_counter() - start:.0f} s", flush=True)

    where = f"Dask scheduler {args.scheduler}" if args.scheduler else \
        f"{args.workers} local worker{'s' if args.workers > 1 else ''}"
    print(f"{study.name}: {len(study.designs)} designs on {where}")
    document = run_study(study, out, workers=args.workers, scheduler=args.scheduler,
                         progress=progress)
    scene = parse_scene({k: v for k, v in data.items() if k != "study"})
    if study.workspace is not None:
        plot_workspaces(document["rows"], document["designs"], out / "workspace.png",
                        f"{study.name}: reachable workspace per design",
                        scene.inverse.settings.tip_tolerance,
                        (scene.base_position[0], scene.base_position[2]))
    plot_study_summary(document["designs"], out / "summary.png",
                       f"{study.name}: workspace and required actuation")
    print(f"wrote {out / 'study.csv'}, {out / 'designs.csv'}, {out / 'study.json'}, plots; "
          f"wall time {time.perf_counter() - start:.1f} s")
    return 0


def _check(args: argparse.Namespace) -> int:
    data = read_scene_file(Path(args.scene))
    if "study" in data:
        from .study import parse_study
        study = parse_study(data, name=Path(args.scene).stem)
        print(f"{args.scene}: ok (design study, {len(study.designs)} designs)")
        return 0
    scene = load_scene(args.scene)
    print(f"{args.scene}: ok ({scene.n_elements} elements, {len(scene.loads)} loads, "
          f"{len(scene.cases.values)} cases)")
    return 0


def _bench(args: argparse.Namespace) -> int:
    if args.suite == "accuracy":
        from .bench_accuracy import run_accuracy_benchmark
        run_accuracy_benchmark(Path(args.out), repeats=args.repeats, elements=args.elements)
        return 0
    if args.suite == "scaling":
        from .bench_scaling import run_scaling_benchmark
        run_scaling_benchmark(Path(args.scene), Path(args.out), repeats=args.repeats)
        return 0
    if args.suite == "stress":
        from .bench_stress import run_stress_benchmark
        report = run_stress_benchmark(read_scene_file(args.scene), Path(args.out))
        return 1 if report["wrong"] else 0
    if args.suite == "inverse":
        from .bench_inverse import run_inverse_benchmark
        run_inverse_benchmark(load_scene(args.scene), Path(args.out), repeats=args.repeats)
        return 0
    from .bench import run_forward_benchmark
    run_forward_benchmark(Path(args.out), repeats=args.repeats, elements=args.elements,
                          compile_functions=not args.no_compile)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ancf-opt", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    solve = sub.add_parser("solve", help="forward statics of every load case of a scene")
    solve.add_argument("scene")
    solve.add_argument("--out", help="output folder (default results/<scene name>)")
    solve.add_argument("--no-plot", action="store_true", help="skip shape.png")
    solve.set_defaults(run=_solve)
    check = sub.add_parser("check", help="read and check a scene file only")
    check.add_argument("scene")
    check.set_defaults(run=_check)
    study = sub.add_parser("study", help="design study: workspace and required actuation")
    study.add_argument("scene")
    study.add_argument("--out", help="output folder (default results/<study name>)")
    study.add_argument("--workers", type=int, default=1, help="local worker processes")
    study.add_argument("--scheduler", help="Dask scheduler address, or 'local' for a "
                       "distributed.LocalCluster of --workers processes")
    study.set_defaults(run=_study)
    bench = sub.add_parser("bench", help="accuracy and run-time benchmarks")
    bench.add_argument("suite", choices=["forward", "accuracy", "stress", "scaling", "inverse"])
    bench.add_argument("--scene", default="problems/inverse_trajectory.toml",
                       help="inverse, stress, scaling: the inverse scene to start from")
    bench.add_argument("--out", default="results/bench")
    bench.add_argument("--repeats", type=int, default=5)
    bench.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32, 64])
    bench.add_argument("--no-compile", action="store_true",
                       help="evaluate element functions in CasADi's virtual machine only")
    bench.set_defaults(run=_bench)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except SceneError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
