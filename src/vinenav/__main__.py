"""``python -m vinenav`` and the ``vinenav`` script: the command line.

Ctrl-C, SIGTERM and SIGHUP are held while the command line's modules are imported (a second or
so) and end the program with ``128 + signal`` at once after, instead of a traceback from the
middle of an import.

Under ``python -m`` CPython 3.11 exits by SIGINT (status 130), whatever exit code the program
chose, once a ``KeyboardInterrupt`` has passed through an ``exec()`` or ``eval()`` of a string,
even when the program caught it; dataclasses, namedtuples and rosbags' serializers are made that
way, so an interrupt that lands there (SIGTERM into a ``simulate --live`` run, say) would end
with 130 instead of 143. The program handles its interrupts itself, so that mark is cleared on
the way out (:func:`_forget_caught_interrupts`).
"""

import contextlib
import ctypes

from vinenav import interrupts

CPYTHON_INTERRUPT_MARK = "_Py_UnhandledKeyboardInterrupt"
"""CPython 3.11's flag (``Modules/main.c`` exits by SIGINT when it is set)."""


def main() -> None:
    """Import the command line, then run it (:func:`vinenav.cli.main`)."""
    try:
        with interrupts.deferred():
            from vinenav.cli import main as run_cli
    except KeyboardInterrupt:
        raise SystemExit(interrupts.exit_code()) from None
    run_cli()


def _forget_caught_interrupts() -> None:
    """Clear CPython's mark of an interrupt seen inside ``exec()`` (see the module docstring);
    one that really goes unhandled out of :func:`main` is marked again by CPython itself."""
    with contextlib.suppress(ValueError):  # (another Python: no such flag)
        ctypes.c_int.in_dll(ctypes.pythonapi, CPYTHON_INTERRUPT_MARK).value = 0


if __name__ == "__main__":
    try:
        main()
    finally:
        _forget_caught_interrupts()
