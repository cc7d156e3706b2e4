"""Progress for long stages on stderr: a live line on a terminal, stage lines with -v."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, verbose: bool = False, stream=None):
        self.verbose = verbose
        self.stream = stream or sys.stderr
        self.live = getattr(self.stream, "isatty", lambda: False)()
        self._t0 = time.perf_counter()

    def stage(self, message: str):
        """A finished stage, with the time since the previous one (shown with -v)."""
        now = time.perf_counter()
        if self.verbose:
            self._clear()
            print(f"flexarm: {message} ({now - self._t0:.2f} s)", file=self.stream)
        self._t0 = now

    def step(self, done: int, total: int, what: str):
        """A live 'stage [done/total] what' line, on a terminal only."""
        if self.live and total:
            self.stream.write(f"\r\033[K  [{done}/{total}] {what}")
            self.stream.flush()
            if done == total:
                self._clear()

    def _clear(self):
        if self.live:
            self.stream.write("\r\033[K")
            self.stream.flush()
