"""A stop signal that arrives while a node's program is still importing (torch and transformers take
seconds) ends it at once and quietly, as it would end the running node: until `run_node` installs its
handlers, Python's own would print a KeyboardInterrupt traceback from deep inside an import, or die of
SIGTERM with nothing said. Standard library only, so it can come before every heavy import."""
from __future__ import annotations

import os
import signal
import sys


def stop_quietly_until_running(prog: str) -> None:
    """Only when `prog` is the program being run (its console script), never in a process that merely
    imports the node's module (a test, the trainer)."""
    if os.path.basename(sys.argv[0]) != prog:
        return
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: os._exit(0))   # nothing is open yet: nothing to clean up
