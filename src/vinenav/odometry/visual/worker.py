"""The frame-to-map tracker in a worker process: frames go in without waiting, results come back.

:class:`TrackerWorker` spawns one process (the ``spawn`` context: nothing of the caller's threads
or ROS connections is forked) holding a :class:`~vinenav.odometry.visual.tracker.FrameToMapTracker`,
the same tracker as ``vinenav vo``. The worker is given one frame at a time: the frame it tracks
is the only one in the pipe, so the queue between the processes is bounded (by one frame) and
:meth:`TrackerWorker.submit` never blocks. Frames that arrive while it tracks wait in a buffer of
``max_pending``; when the buffer is full the oldest waiting frame is dropped (counted in
:attr:`TrackerWorker.dropped`): a worker that falls behind tracks the newest frames, never an
ever older backlog. Every frame submitted is tracked or dropped, in order.

The worker ignores SIGINT, SIGTERM and SIGHUP (the caller stops it with :meth:`close`) and ends
by itself when its parent process is gone.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import threading
import time
import traceback
from collections import deque
from typing import Any

from vinenav.errors import VinenavError
from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.options import VoOptions
from vinenav.odometry.visual.tracker import FrameToMapTracker, TrackResult

PARENT_CHECK_S = 1.0
"""How often an idle worker checks that its parent still runs, seconds."""
JOIN_TIMEOUT_S = 5.0


class WorkerError(VinenavError, RuntimeError):
    """The worker process did not start, or died."""


def _serve(frames: Any, results: Any, options: VoOptions, parent_pid: int) -> None:
    """The worker's loop: ``("camera", PinholeCamera)`` starts the tracker, ``("frame",
    RgbdFrame)`` is tracked, ``None`` ends it. Replies ``("ready",)``, ``("result", TrackResult)``
    or ``("error", text)`` (the frame counts as tracked; the worker goes on)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    tracker: FrameToMapTracker | None = None
    results.put(("ready",))
    while True:
        try:
            message = frames.get(timeout=PARENT_CHECK_S)
        except queue.Empty:
            if os.getppid() != parent_pid:
                return
            continue
        if message is None:
            return
        kind, payload = message
        if kind == "camera":
            tracker = FrameToMapTracker(payload, options)
            continue
        try:
            if tracker is None:
                raise WorkerError("a frame arrived before the camera")
            results.put(("result", tracker.track(payload)))
        except Exception:  # (reported to the caller, which counts and logs it)
            results.put(("error", traceback.format_exc(limit=4)))


class TrackerWorker:
    """One worker process tracking the frames given to :meth:`submit` (see the module docstring).

    Args:
        options: the tracker's settings.
        max_pending: frames that may wait while the worker tracks one (at least 1).
        start_timeout_s: how long to wait for the process to import and report ready.

    Raises:
        WorkerError: the worker did not report ready in time.
    """

    def __init__(
        self, options: VoOptions, max_pending: int = 4, start_timeout_s: float = 60.0
    ) -> None:
        context = multiprocessing.get_context("spawn")
        self.max_pending = max(1, int(max_pending))
        self._frames = context.Queue()
        self._results = context.Queue()
        self._process = context.Process(
            target=_serve,
            args=(self._frames, self._results, options, os.getpid()),
            name="vinenav-vo-worker",
            daemon=True,
        )
        self._lock = threading.Lock()
        self._pending: deque[RgbdFrame] = deque()
        self._busy = False
        self.submitted = 0
        self.dropped = 0
        self.tracked = 0
        self.errors: list[str] = []
        self._process.start()
        deadline = time.monotonic() + start_timeout_s
        reply: Any = None
        while reply is None:
            try:
                reply = self._results.get(timeout=min(0.5, start_timeout_s))
            except queue.Empty:
                if not self._process.is_alive() or time.monotonic() > deadline:
                    exitcode = self._process.exitcode
                    self.close()
                    raise WorkerError(
                        f"the visual odometry worker did not start within {start_timeout_s:g} s"
                        if exitcode is None
                        else f"the visual odometry worker ended at start (exit code {exitcode})"
                    ) from None
        if reply != ("ready",):
            self.close()
            raise WorkerError(f"the visual odometry worker answered {reply!r} instead of ready")

    @property
    def pending(self) -> int:
        """Frames waiting for the worker (not counting the one it tracks)."""
        with self._lock:
            return len(self._pending)

    def set_camera(self, camera: PinholeCamera) -> None:
        """Start the tracker with ``camera`` (before the first frame)."""
        self._frames.put(("camera", camera))

    def submit(self, frame: RgbdFrame) -> bool:
        """Give a frame to the worker, or queue it (never blocks). Returns whether a waiting
        frame was dropped to make room."""
        with self._lock:
            self.submitted += 1
            if not self._busy:
                self._send(frame)
                return False
            dropped = len(self._pending) >= self.max_pending
            if dropped:
                self._pending.popleft()
                self.dropped += 1
            self._pending.append(frame)
            return dropped

    def results(self, timeout_s: float) -> list[TrackResult]:
        """The results returned since the last call, waiting up to ``timeout_s`` for the first
        (an empty list when none came). Call it from one thread only.

        Raises:
            WorkerError: the worker process has died.
        """
        out: list[TrackResult] = []
        try:
            replies = [self._results.get(timeout=timeout_s)]
        except queue.Empty:
            if not self._process.is_alive():
                raise WorkerError(
                    f"the visual odometry worker ended (exit code {self._process.exitcode})"
                ) from None
            return out
        while True:
            try:
                replies.append(self._results.get_nowait())
            except queue.Empty:
                break
        for kind, *payload in replies:
            with self._lock:
                self.tracked += 1
                self._busy = False
                if self._pending:
                    self._send(self._pending.popleft())
            if kind == "result":
                out.append(payload[0])
            else:
                self.errors.append(str(payload[0]))
        return out

    def close(self) -> None:
        """Stop the worker (it finishes the frame it tracks; waiting frames are discarded)."""
        with self._lock:
            self._pending.clear()
        if self._process.is_alive():
            self._frames.put(None)
            self._process.join(JOIN_TIMEOUT_S)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(JOIN_TIMEOUT_S)
        for q in (self._frames, self._results):
            q.cancel_join_thread()
            q.close()

    def _send(self, frame: RgbdFrame) -> None:
        self._busy = True
        self._frames.put(("frame", frame))
