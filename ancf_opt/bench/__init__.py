"""Benchmarks (``ancf-opt bench SUITE``): each module writes its tables and figures
into the benchmark folder (``results/bench/`` by default); exact references come from
:mod:`ancf_opt.validation`. Importing this package loads nothing heavy. May import
every layer up to :mod:`ancf_opt.study`, :mod:`ancf_opt.validation` and
:mod:`ancf_opt.calibration`; only the command
line imports it."""

SUITES = ("forward", "accuracy", "stress", "scaling", "inverse", "tendon", "contact",
          "calibration")
"""The benchmark suites, each an ``ancf-opt bench`` command."""

FIGURES = ("forward_error_vs_time.png", "accuracy_pareto.png", "scaling.png",
           "inverse_times.png")
BENCH_FILES = tuple(f"{suite}.{ext}" for suite in SUITES for ext in ("json", "md")) + FIGURES
"""The files of the benchmark folder; a run of one suite writes its own and keeps the
others'."""
