"""Render ahead, release smoothly: a live run's messages on a simulated clock that never jumps.

A live run slower than real time that delivers in bursts (camera frames render in worker
processes, and what follows a frame waits for it) would push ``/clock`` forward in bursts, and a
node's timer under ``/use_sim_time`` then ticks once per burst instead of once per period.
:class:`SmoothPacer` sits between the run and its publisher: the run puts its messages (in stamp
order) as they are made; a consumer takes each one when a simulated clock reaches its stamp.

That clock (:class:`PaceClock`) advances continuously, at a rate set from what the run delivers:
the run's throughput (simulated seconds made per wall second over the last :data:`WINDOW_S` wall
seconds) times the buffered lead (newest stamp put minus the clock) over the target lead
:data:`LEAD_S`, at most ``max_rate``. The lead settles at :data:`LEAD_S` whatever the throughput;
a run that slows down shrinks it and the clock slows with it (to a stop if the buffer empties:
never past the newest message); a run faster than ``max_rate`` is held back
(:meth:`SmoothPacer.hold`) at :data:`MAX_LEAD_S` ahead of the clock. The clock starts once
:data:`LEAD_S` is buffered; when the run ends, what is left goes out at the run's own pace.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")

LEAD_S = 1.0
"""Target lead of the buffer over the clock, simulated seconds: several camera frames (15 fps)
and the frames in flight behind them, so that a frame's wait does not empty it."""
MAX_LEAD_S = 3.0
"""The run is held back when it gets this far ahead of the clock (simulated seconds)."""
WINDOW_S = 5.0
"""Wall seconds over which the run's throughput is measured."""
TICK_S = 0.02
"""Longest wall wait of the consumer between two looks at the clock, seconds."""


class PaceClock:
    """The simulated clock of a paced run (no threads: every call says what time it is).

    Args:
        max_rate: the clock's fastest rate (simulated seconds per wall second; 1: real time).
        lead_s, window_s: see :data:`LEAD_S`, :data:`WINDOW_S`.
    """

    def __init__(
        self, max_rate: float = 1.0, lead_s: float = LEAD_S, window_s: float = WINDOW_S
    ) -> None:
        if not (max_rate > 0.0 and lead_s > 0.0 and window_s > 0.0):
            raise ValueError("need max_rate, lead_s and window_s > 0")
        self.max_rate, self.lead_s, self.window_s = max_rate, lead_s, window_s
        self.sim_s: float | None = None
        """The clock, simulated seconds (``None`` until it starts)."""
        self.rate = 0.0
        """Its current rate, simulated seconds per wall second."""
        self.slowest, self.fastest = float("inf"), 0.0
        """The extreme rates while the run went on."""
        self.done = False
        self._progress: deque[tuple[float, float]] = deque()  # (wall, newest stamp made)
        self._first_s: float | None = None
        self._newest_s = float("-inf")
        self._wall_s = 0.0  # wall time of the last update

    def made(self, now: float, stamp_s: float) -> None:
        """The run made a message stamped ``stamp_s`` (s, not decreasing) at wall time ``now``."""
        if stamp_s < self._newest_s:
            raise ValueError(f"stamp {stamp_s} s made after {self._newest_s} s")
        if self._first_s is None:
            self._first_s = stamp_s
            self._progress.append((now, stamp_s))
        self._newest_s = stamp_s
        if now - self._progress[-1][0] >= TICK_S:
            self._progress.append((now, stamp_s))

    def ready(self) -> bool:
        """Enough is buffered for the clock to start (or the run is over)."""
        return self._first_s is not None and (
            self.done or self._newest_s - self._first_s >= self.lead_s
        )

    def update(self, now: float) -> float | None:
        """The clock at wall time ``now`` (started at the first message once :meth:`ready`)."""
        if self.sim_s is None:
            if not self.ready():
                return None
            assert self._first_s is not None
            self.sim_s, self._wall_s = self._first_s, now
            if self.done:
                self.rate = self._final_rate(now)
        self.sim_s = min(self.sim_s + self.rate * (now - self._wall_s), self._newest_s)
        self._wall_s = now
        if not self.done:
            lead = self._newest_s - self.sim_s
            self.rate = min(self.max_rate, self.throughput(now) * lead / self.lead_s)
            self.slowest, self.fastest = min(self.slowest, self.rate), max(self.fastest, self.rate)
        return self.sim_s

    def finish(self, now: float) -> None:
        """The run ended at wall time ``now``: the rate is frozen at its own pace."""
        if self.sim_s is not None:
            self.update(now)
            self.rate = self._final_rate(now)
        self.done = True

    def throughput(self, now: float) -> float:
        """Simulated seconds made per wall second over the last ``window_s`` (from one
        progress point at least that old, if there is one)."""
        while len(self._progress) > 1 and now - self._progress[1][0] >= self.window_s:
            self._progress.popleft()
        if not self._progress:
            return 0.0
        wall0, stamp0 = self._progress[0]
        return (self._newest_s - stamp0) / (now - wall0) if now > wall0 else 0.0

    def _final_rate(self, now: float) -> float:
        """The run's own pace over the last window (``max_rate`` if it made nothing then)."""
        pace = self.throughput(now)
        return min(self.max_rate, pace) if pace > 0.0 else self.max_rate


@dataclass(frozen=True)
class PaceStats:
    """How the messages went out.

    Attributes:
        released: messages taken.
        sim_s: simulated seconds from the first message taken to the last.
        wall_s: wall seconds from the first message taken to the last.
        min_rate, max_rate: the clock's slowest and fastest rate while the run went on
            (simulated seconds per wall second).
        max_wall_gap_s: longest wall time between two messages taken, seconds.
    """

    released: int
    sim_s: float
    wall_s: float
    min_rate: float
    max_rate: float
    max_wall_gap_s: float

    @property
    def mean_rate(self) -> float:
        """Simulated seconds per wall second, first message to last."""
        return self.sim_s / self.wall_s if self.wall_s > 0.0 else 0.0


class SmoothPacer(Generic[T]):
    """Messages put by a producer thread, taken by a consumer thread on a :class:`PaceClock`.

    Args:
        max_rate: the clock's fastest rate (simulated seconds per wall second; 1: real time).
        lead_s, max_lead_s, window_s: see :data:`LEAD_S`, :data:`MAX_LEAD_S`, :data:`WINDOW_S`.
        clock: wall clock, seconds (monotonic).
    """

    def __init__(
        self,
        max_rate: float = 1.0,
        *,
        lead_s: float = LEAD_S,
        max_lead_s: float = MAX_LEAD_S,
        window_s: float = WINDOW_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not max_lead_s > lead_s:
            raise ValueError("need max_lead_s > lead_s")
        self.pace = PaceClock(max_rate, lead_s, window_s)
        self.max_lead_s = max_lead_s
        self._clock = clock
        self._cond = threading.Condition()
        self._items: deque[tuple[float, T]] = deque()
        self._cancelled = False
        self._released = 0
        self._first_release: tuple[float, float] | None = None  # (wall, stamp)
        self._last_release: tuple[float, float] | None = None
        self._max_gap_s = 0.0

    # --- producer ------------------------------------------------------------------------------
    def hold(self, stamp_s: float) -> None:
        """Wait while ``stamp_s`` (s) is more than ``max_lead_s`` ahead of the clock."""
        with self._cond:
            while not self._cancelled:
                sim_s = self.pace.update(self._clock())
                if sim_s is None or stamp_s - sim_s <= self.max_lead_s:
                    return
                self._cond.wait(TICK_S)

    def put(self, stamp_s: float, item: T) -> None:
        """One message stamped ``stamp_s`` (s; not before the previous one's)."""
        with self._cond:
            self.pace.made(self._clock(), stamp_s)
            self._items.append((stamp_s, item))
            self._cond.notify_all()

    def finish(self) -> None:
        """No more messages: the rest goes out at the run's own pace."""
        with self._cond:
            self.pace.finish(self._clock())
            self._cond.notify_all()

    def cancel(self) -> None:
        """Drop what is left; :meth:`take` returns ``None`` and :meth:`hold` returns at once."""
        with self._cond:
            self._cancelled = True
            self._items.clear()
            self._cond.notify_all()

    # --- consumer ------------------------------------------------------------------------------
    def take(self) -> tuple[float, T] | None:
        """The next message (stamp s, item) once the clock reaches it; ``None`` at the end."""
        with self._cond:
            while not self._cancelled:
                now = self._clock()
                sim_s = self.pace.update(now)
                if sim_s is None:
                    if self.pace.done:
                        return None
                    self._cond.wait()
                    continue
                if self._items and self._items[0][0] <= sim_s:
                    return self._release(now)
                if not self._items and self.pace.done:
                    return None
                wait = TICK_S
                if self._items and self.pace.rate > 0.0:
                    wait = min(wait, (self._items[0][0] - sim_s) / self.pace.rate)
                self._cond.wait(wait)
            return None

    def stats(self) -> PaceStats:
        """What went out so far."""
        with self._cond:
            first, last = self._first_release, self._last_release
            sim_s = last[1] - first[1] if first and last else 0.0
            wall_s = last[0] - first[0] if first and last else 0.0
            low = self.pace.slowest if self.pace.slowest <= self.pace.fastest else 0.0
            return PaceStats(self._released, sim_s, wall_s, low, self.pace.fastest, self._max_gap_s)

    def _release(self, now: float) -> tuple[float, T]:
        """Pop the head (lock held) and count it."""
        stamp_s, item = self._items.popleft()
        if self._last_release is not None:
            self._max_gap_s = max(self._max_gap_s, now - self._last_release[0])
        else:
            self._first_release = (now, stamp_s)
        self._last_release = (now, stamp_s)
        self._released += 1
        self._cond.notify_all()
        return stamp_s, item
