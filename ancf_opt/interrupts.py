"""Ctrl-C inside a CasADi solver call.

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

    previous = signal.signal(signal.SIGINT, note)
    try:
        yield
    except Exception:
        # CasADi wraps the KeyboardInterrupt raised in its call into a RuntimeError.
        if seen:
            raise KeyboardInterrupt from None
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
    if seen:
        raise KeyboardInterrupt
