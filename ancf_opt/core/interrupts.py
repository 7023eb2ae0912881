"""Ctrl-C (and SIGTERM, which a run takes the same way) inside a CasADi solver call.

IPOPT, called through CasADi, catches the KeyboardInterrupt that Python's SIGINT handler
raises, prints a warning and returns "NonIpopt_Exception_Thrown", and the caller would
carry on as if the solve had merely failed. ``solver_call`` notes the signal while the
call runs and raises KeyboardInterrupt once it has returned.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a run cleanly: Ctrl-C, and a polite kill (a job scheduler's, a
terminal closing) taken the same way, exit 130 with the previous result set kept."""


@contextmanager
def solver_call() -> Iterator[None]:
    """Run a CasADi solver call so that Ctrl-C during it still stops the program."""
    if threading.current_thread() is not threading.main_thread():
        yield   # signals reach the main thread only
        return
    seen = []

    def note(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt   # makes CasADi abort the call promptly

    previous = {number: signal.signal(number, note) for number in STOP_SIGNALS}
    try:
        yield
    except Exception:
        # CasADi wraps the KeyboardInterrupt raised in its call into a RuntimeError.
        if seen:
            raise KeyboardInterrupt from None
        raise
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
    if seen:
        raise KeyboardInterrupt
