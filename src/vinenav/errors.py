"""The one exception family of vinenav.

Every error the package raises on purpose derives from :class:`VinenavError`; the CLI turns it
into a single line on stderr and exit code 2. Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from pydantic import BaseModel, ValidationError

    Model = TypeVar("Model", bound=BaseModel)

_PYDANTIC_MESSAGES = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "extra_forbidden": "unknown key",
    "missing": "is required",
}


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

    @classmethod
    def from_validation(cls, exc: ValidationError, path: str | Path | None) -> InputError:
        """One line for the first error of a pydantic validation (scenario, experiment, robot
        YAML): the dotted field, what is wrong, what was given."""
        err = exc.errors(include_url=False)[0]
        loc = ".".join(str(part) for part in err["loc"])
        template = _PYDANTIC_MESSAGES.get(err["type"])
        if template is not None:
            ctx = {
                k: f"{v:g}" if isinstance(v, float) else v
                for k, v in (err.get("ctx") or {}).items()
            }
            message = template.format(**ctx)
        else:
            message = str(err["msg"]).removeprefix("Value error, ")
            message = message[0].lower() + message[1:] if message else message
        if err["type"] not in ("missing", "extra_forbidden"):
            message = f"{message}, got {err['input']!r}"
        return cls(message, path=path, field=loc or "(top level)")


def validated(model: type[Model], data: Any, source: str | Path | None) -> Model:
    """``data`` (as read from a YAML file, or built from ``--set`` words) validated into ``model``.

    Raises:
        InputError: the first validation error as one line naming ``source`` and the dotted
            field (:meth:`InputError.from_validation`).
    """
    from pydantic import ValidationError  # pydantic stays out of the commands that never use it

    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError.from_validation(exc, source) from None


class TrajectoryError(VinenavError, ValueError):
    """A trajectory whose arrays are malformed (shape, finiteness, stamp order)."""


class TrajectoryFileWarning(UserWarning):
    """Something a trajectory file holds that is read anyway, said once per file."""


class RepeatedStampsWarning(TrajectoryFileWarning):
    """A trajectory file repeats a stamp: read as is (evo does too), said once per file."""


class NonUnitQuaternionWarning(TrajectoryFileWarning):
    """A trajectory file holds quaternions far from unit norm: normalised, said once per file."""


class EvaluationError(VinenavError, ValueError):
    """An evaluation that cannot be computed (no overlap, too few poses, degenerate alignment)."""
