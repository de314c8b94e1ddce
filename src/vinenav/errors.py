"""The one exception family of vinenav.

Every error the package raises on purpose derives from :class:`VinenavError`; the CLI turns it
into a single line on stderr and exit code 2. Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

from pathlib import Path


class VinenavError(Exception):
    """Base class of all errors vinenav raises deliberately."""


class InputError(VinenavError, ValueError):
    """Bad input data: names the file (or topic), the line and the field when they are known."""

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = None if path is None else str(path)
        self.line = line
        self.field = field
        self.reason = message
        where = ""
        if self.path is not None:
            where = self.path if line is None else f"{self.path}:{line}"
        if field is not None:
            where = f"{where}: field '{field}'" if where else f"field '{field}'"
        super().__init__(f"{where}: {message}" if where else message)


class TrajectoryError(VinenavError, ValueError):
    """A trajectory whose arrays are malformed (shape, finiteness, stamp order)."""


class RepeatedStampsWarning(UserWarning):
    """A trajectory file repeats a stamp: read as is (evo does too), said once per file."""


class EvaluationError(VinenavError, ValueError):
    """An evaluation that cannot be computed (no overlap, too few poses, degenerate alignment)."""
