"""What every sub-command shares: the console, the error-to-exit-code rule."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer
from rich.console import Console

from vinenav.errors import VinenavError

# Piped output (logs, CI) gets a fixed width wide enough for the statistics tables.
console = Console(width=None if sys.stdout.isatty() else 120)
EXIT_BAD_INPUT = 2
F = TypeVar("F", bound=Callable[..., Any])


def reports_errors(func: F) -> F:
    """Turn a :class:`VinenavError` into one line on stderr and exit code 2."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except VinenavError as exc:
            typer.echo(f"vinenav: error: {exc}", err=True)
            raise typer.Exit(EXIT_BAD_INPUT) from None

    return wrapper  # type: ignore[return-value]
