"""What every sub-command shares: the console, the error-to-exit-code rule, ``--overwrite``."""

from __future__ import annotations

import functools
import io
import os
import sys
from collections.abc import Callable
from typing import IO, TYPE_CHECKING, Annotated, Any, TypeVar, cast

import typer
from rich.console import Console

from vinenav import interrupts
from vinenav.errors import VinenavError

if TYPE_CHECKING:
    from rich.progress import Progress


class _Stdout(io.TextIOBase):
    """Standard output that outlives its reader: once the pipe closes (``vinenav ... | head``)
    the rest of the text goes nowhere and the command finishes its work and its files."""

    def __init__(self) -> None:
        self._closed_pipe = False

    def write(self, text: str) -> int:
        if not self._closed_pipe:
            try:
                sys.stdout.write(text)
                return len(text)
            except BrokenPipeError:
                self._to_devnull()
        return len(text)

    def flush(self) -> None:
        if not self._closed_pipe:
            try:
                sys.stdout.flush()
            except BrokenPipeError:
                self._to_devnull()

    def _to_devnull(self) -> None:
        self._closed_pipe = True
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # the interpreter's own last flush is harmless
        os.close(devnull)

    def isatty(self) -> bool:
        return sys.stdout.isatty()

    def fileno(self) -> int:
        return sys.stdout.fileno()


# Piped output (logs, CI) gets a fixed width wide enough for the statistics tables.
console = Console(file=cast(IO[str], _Stdout()), width=None if sys.stdout.isatty() else 120)


def progress_bar(*columns: Any) -> Progress:
    """The live progress line of a long command: on a terminal only (a log or a pipe gets the
    command's own lines, not a bar's leftovers), gone when the work ends."""
    from rich.progress import Progress  # (rich.progress is slow to import: only when needed)

    return Progress(*columns, console=console, transient=True, disable=not console.is_terminal)


EXIT_BAD_INPUT = 2
F = TypeVar("F", bound=Callable[..., Any])

Overwrite = Annotated[
    bool,
    typer.Option(
        "--overwrite",
        help="Replace outputs that already exist (never an input of the command; a folder only "
        "if an earlier run of this kind wrote it). The new output replaces the old one only "
        "once it is complete.",
    ),
]
"""The one ``--overwrite`` flag of every command that writes files."""

RlDifferentialCovariance = Annotated[
    bool,
    typer.Option(
        "--rl-differential-covariance",
        help="Differential velocity covariance as robot_localization computes it (x dt).",
    ),
]
"""robot_localization's differential covariance (``vinenav fuse`` and ``vinenav node``)."""

RlUkfCorrection = Annotated[
    bool,
    typer.Option(
        "--rl-ukf-correction",
        help="UKF correction as robot_localization 2.7.5 computes it: the predicted sigma points "
        "before the process noise, P -= K Pzz K^T (its UKF ends ~6 cm from its EKF on test2.bag; "
        "the default textbook UKF stays with the EKF).",
    ),
]
"""robot_localization's UKF correction (``vinenav fuse`` and ``vinenav node``)."""

StrictParams = Annotated[
    bool, typer.Option(help="Unknown keys in the parameter YAML are errors, not warnings.")
]
"""Refuse unknown robot_localization keys (``vinenav fuse`` and ``vinenav node``)."""


def reports_errors(func: F) -> F:
    """Turn a :class:`VinenavError` into one line on stderr and exit code 2, and an interrupt
    (Ctrl-C, SIGTERM, SIGHUP) that the command did not handle into one line and ``128 + signal``.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except VinenavError as exc:
            typer.echo(f"vinenav: error: {exc}", err=True)
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except KeyboardInterrupt:
            typer.echo(
                f"vinenav: interrupted by {interrupts.last_signal().name} before the command "
                "finished; only complete outputs were kept",
                err=True,
            )
            raise typer.Exit(interrupts.exit_code()) from None

    return wrapper  # type: ignore[return-value]


def exit_interrupted(what: str) -> None:
    """Say that the run was cut short and what its outputs hold, then exit ``128 + signal``."""
    console.print(
        f"[yellow]interrupted[/yellow] by {interrupts.last_signal().name}: {what}", highlight=False
    )
    raise typer.Exit(interrupts.exit_code())
