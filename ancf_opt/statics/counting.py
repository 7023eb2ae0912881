"""A forward solver that counts what the iterations around it call: its solves, their
Newton iterations and the time since it was wrapped (length control, friction steps and
calibration rows report these)."""
from __future__ import annotations

import time

from .forward import ForwardResult, ForwardSolver


class CountingSolver:
    """``solver`` as it is, with ``solves`` and ``newton_iterations`` counted and
    :attr:`elapsed_s` [s] since wrapping; every other attribute is the solver's."""

    def __init__(self, solver: ForwardSolver):
        self.solver, self.solves, self.newton_iterations = solver, 0, 0
        self.start = time.perf_counter()

    def solve(self, *args, **kwargs) -> ForwardResult:
        result = self.solver.solve(*args, **kwargs)
        self.solves += 1
        self.newton_iterations += result.newton_iterations
        return result

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.start

    def __getattr__(self, name: str):
        return getattr(self.solver, name)
