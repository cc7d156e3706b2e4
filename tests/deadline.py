"""A wall-clock bound on one call in a test: `with deadline(s): ...` raises NoAnswer when the
block is still running after s seconds (an interval timer, main thread only). NoAnswer is a
BaseException, so no `except Exception` in flexarm can swallow it."""
from __future__ import annotations

import contextlib
import signal


class NoAnswer(BaseException):
    pass


@contextlib.contextmanager
def deadline(seconds):
    def alarm(signum, frame):
        raise NoAnswer(f"still running after {seconds:g} s")
    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
