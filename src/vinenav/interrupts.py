"""SIGTERM and SIGHUP behave like Ctrl-C, and output writing that a signal cannot cut in half.

:func:`install` (called once by the command line) makes SIGINT, SIGTERM and SIGHUP all raise
``KeyboardInterrupt`` in the main thread, so a ``kill``, a closed terminal or a stopping service
unwinds through the same ``finally`` blocks as Ctrl-C: streamed bags are closed as valid shorter
bags, staged outputs are removed. :func:`exit_code` gives the shell's ``128 + signal`` for the
signal that arrived. Inside :func:`deferred`, a signal is held until the block ends, so a file
being written is finished first.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType, TracebackType

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_received: list[int] = []
_held: list[int] | None = None
"""Signals held by the running :func:`deferred` block (``None``: none is running)."""


def _raise_interrupt(signum: int, _frame: FrameType | None) -> None:
    _received.append(signum)
    raise KeyboardInterrupt


def install() -> None:
    """Make every signal of :data:`HANDLED` raise ``KeyboardInterrupt`` (main thread only).

    A signal that was ignored when the program started stays ignored: ``nohup`` ignores SIGHUP
    so that a run outlives its terminal, and a background job may ignore SIGINT."""
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in HANDLED:
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, _raise_interrupt)


def interrupted() -> bool:
    """Whether one of :data:`HANDLED` has arrived since :func:`install`."""
    return bool(_received)


def last_signal() -> signal.Signals:
    """The signal that interrupted the run (SIGINT when none was recorded: a plain Ctrl-C)."""
    return signal.Signals(_received[-1]) if _received else signal.SIGINT


def exit_code() -> int:
    """``128 + signal number`` of :func:`last_signal`, as a shell reports a signalled process."""
    return 128 + int(last_signal())


@contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM/SIGHUP while the block runs; raise ``KeyboardInterrupt`` after it if
    one arrived. Nested blocks hold until the outermost ends. Outside the main thread signals
    cannot arrive, and the block runs as is."""
    if _held is not None or threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    previous = {sig: signal.getsignal(sig) for sig in HANDLED}
    _set_held(held)
    for sig in HANDLED:
        signal.signal(sig, lambda signum, _frame: held.append(signum))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        _set_held(None)
    if held:
        _received.append(held[-1])
        raise KeyboardInterrupt


def _set_held(held: list[int] | None) -> None:
    global _held
    _held = held


class StopEarly:
    """Ends a ``with`` block quietly at Ctrl-C/SIGTERM/SIGHUP when there is something to keep.

    ``with stop: for ...`` — an interrupt inside leaves the block, ``stop.interrupted`` becomes
    true, and the caller writes what was computed; when ``keep()`` says there is nothing yet, the
    interrupt goes on up as usual.
    """

    def __init__(self, keep: Callable[[], bool]) -> None:
        self._keep = keep
        self.interrupted = False

    def __enter__(self) -> StopEarly:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> bool:
        if exc_type is not None and issubclass(exc_type, KeyboardInterrupt) and self._keep():
            self.interrupted = True
            return True
        return False
