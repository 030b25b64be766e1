"""The two kinds of error `era` reports in one line, without a traceback: input the user can fix (a file, a
flag), exit code 2; and a run stopped because a part it depends on died or lost data, exit code 1."""
from __future__ import annotations


class InputError(ValueError):
    """Bad input, named with the file or flag it came from; `era` prints it as one line and exits 2."""


class RunStopped(RuntimeError):
    """A part the run needs (a node, the recorder) died or dropped data. The first line of the message says
    which part, what happened and what was kept; further lines are details (a log's end) for a log file.
    `era` prints the first line and exits 1."""
