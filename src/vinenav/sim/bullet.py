"""PyBullet, imported once for the whole simulator with its native console output silenced.

PyBullet's C core prints a build banner on import (stderr) and a warning per massless URDF link
(stdout); a command-line tool must not. Import ``pybullet`` from here.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def native_output_silenced() -> Iterator[None]:
    """Send C-level stdout and stderr to /dev/null inside the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        os.close(devnull)


with native_output_silenced():
    import pybullet
    import pybullet_data

__all__ = ["native_output_silenced", "pybullet", "pybullet_data"]
