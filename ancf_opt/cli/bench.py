"""`ancf-opt bench SUITE`: the benchmark suites' reports into results/bench (each suite
replaces its own files and keeps the others')."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from .paths import out_folder

if TYPE_CHECKING:
    from ..output.files import ResultFolder

INVERSE_SCENE = "problems/inverse_trajectory.toml"
"""The scene the inverse, stress and scaling benchmarks start from by default."""

CALIBRATION_SCENE = "problems/ftdcr_v4_calibration.toml"
"""The calibration benchmark's scene by default."""


def positive_int(text: str) -> int:
    """An integer >= 1 of a command-line option."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def run_bench(args: argparse.Namespace) -> int:
    """`ancf-opt bench SUITE`: one suite's report into the benchmark folder."""
    from ..bench import BENCH_FILES
    from ..output.files import ResultFolder
    if args.repeats is None:
        args.repeats = 7 if args.suite == "forward" else 5
    out = out_folder(args.out, Path("results/bench"))
    # One suite's report replaces its own files; the other suites' are kept.
    with ResultFolder(out, BENCH_FILES, carried=BENCH_FILES, kind="benchmark folder") \
            as folder:
        status = _run_suite(args, folder)
        folder.commit()
    return status


def _run_suite(args: argparse.Namespace, folder: "ResultFolder") -> int:
    from ..scene import load_scene, read_scene_file
    if args.suite == "accuracy":
        from ..bench.accuracy import run_accuracy_benchmark
        run_accuracy_benchmark(folder, repeats=args.repeats, elements=args.elements)
        return 0
    if args.suite == "scaling":
        from ..bench.scaling import run_scaling_benchmark
        run_scaling_benchmark(Path(args.scene), folder, repeats=args.repeats)
        return 0
    if args.suite == "stress":
        from ..bench.stress import run_stress_benchmark
        report = run_stress_benchmark(read_scene_file(args.scene), folder)
        return 1 if report["wrong"] else 0
    if args.suite == "tendon":
        from ..bench.tendon import run_tendon_benchmark
        scene = args.scene if args.scene != INVERSE_SCENE else "problems/tendon_robot.toml"
        run_tendon_benchmark(read_scene_file(scene), folder, repeats=args.repeats)
        return 0
    if args.suite == "calibration":
        from ..bench.calibration import run_calibration_benchmark
        scene = args.scene if args.scene != INVERSE_SCENE else CALIBRATION_SCENE
        run_calibration_benchmark(scene, folder, repeats=args.repeats)
        return 0
    if args.suite == "contact":
        from ..bench.contact import run_contact_benchmark
        run_contact_benchmark(folder, repeats=args.repeats)
        return 0
    if args.suite == "inverse":
        from ..bench.inverse import run_inverse_benchmark
        run_inverse_benchmark(load_scene(args.scene), folder, repeats=args.repeats)
        return 0
    from ..bench.forward import run_forward_benchmark
    run_forward_benchmark(folder, repeats=args.repeats, elements=args.elements,
                          compile_functions=not args.no_compile)
    return 0
