"""The load-step control shared by the forward solvers (with and without contact): how
the increment of the load factor grows after an easy step and shrinks after a failed
one (:class:`.settings.ForwardSettings` ``grow_below``, ``min_load_step``)."""
from __future__ import annotations

from .settings import ForwardSettings


def grown_increment(increment: float, iterations: int, settings: ForwardSettings) -> float:
    """The next increment after a step converged in ``iterations`` Newton iterations:
    x4 within half of ``grow_below``, x2 within it, else the same."""
    if iterations <= settings.grow_below // 2:
        return 4.0 * increment
    if iterations <= settings.grow_below:
        return 2.0 * increment
    return increment


def halved_increment(s: float, s_try: float, reason: str,
                     settings: ForwardSettings) -> tuple[float, str, bool]:
    """(increment, status, give up) after the step from load factor s to s_try failed
    for ``reason``. Halves the increment that failed, not the nominal one: that can
    exceed what is left of the path, and halving it would retry the same clipped step."""
    increment = 0.5 * (s_try - s)
    if increment < settings.min_load_step:
        return increment, (f"load step fell below {settings.min_load_step:g} at load "
                           f"factor {s:.4g}: {reason}"), True
    return increment, reason, False
