"""``python -m vinenav`` and the ``vinenav`` script: the command line.

Ctrl-C, SIGTERM and SIGHUP are held while the command line's modules are imported (a second or
so) and end the program with ``128 + signal`` at once after: an interrupt raised in the middle of
an import (numpy's, among others) would print a traceback, and can make the interpreter exit by
SIGINT whatever the signal was.
"""

from vinenav import interrupts


def main() -> None:
    """Import the command line, then run it (:func:`vinenav.cli.main`)."""
    try:
        with interrupts.deferred():
            from vinenav.cli import main as run_cli
    except KeyboardInterrupt:
        raise SystemExit(interrupts.exit_code()) from None
    run_cli()


if __name__ == "__main__":
    main()
