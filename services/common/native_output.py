"""Native libraries (pybullet, its V-HACD) print progress and warnings on the C-level standard
output, which would break a command's JSON on standard output or flood a log."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_stdout():
    """File descriptor 1 points at /dev/null for the block (Python's buffer flushed first)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
