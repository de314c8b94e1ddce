"""What every sub-command shares: the console, the error-to-exit-code rule, ``--overwrite``."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console

from vinenav import interrupts
from vinenav.errors import VinenavError

# Piped output (logs, CI) gets a fixed width wide enough for the statistics tables.
console = Console(width=None if sys.stdout.isatty() else 120)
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
