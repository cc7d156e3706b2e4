"""Domain exceptions of flexarm: the CLI turns these into messages and exit codes."""
from __future__ import annotations



class FlexarmError(Exception):
    """Base class of every error flexarm reports to a user without a traceback."""


class SpecError(FlexarmError):
    """A spec (or scenario) file is wrong. Holds every problem found, each a
    `file:line: key.path: message` string, so a user fixes them all at once."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def capped(problems, limit: int, total: int | None = None) -> list:
    """The first `limit` of `problems` and a line counting the rest (`total` of them in all,
    when only the first were kept), so a file of a million bad cells is not a million lines."""
    total = len(problems) if total is None else total
    return list(problems[:limit]) + ([f"... and {total - limit} more"] if total > limit else [])


class OutputPathError(FlexarmError):
    """An output path cannot be written as asked (a file where a folder goes, a folder of the
    user's own files, no permission): bad input, reported before any work."""
