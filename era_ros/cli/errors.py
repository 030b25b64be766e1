"""The one kind of error `era` reports without a traceback: input the user can fix (a file, a flag)."""
from __future__ import annotations


class InputError(ValueError):
    """Bad input, named with the file or flag it came from; `era` prints it as one line and exits 2."""
