"""A :class:`~vinenav.stream.core.StreamCore` that can be switched as robot_localization's
services switch its filter node (transport-free; the ROS node maps the services onto it).

* ``toggle`` (:meth:`SwitchableCore.toggle`): while processing is off, arriving messages are not
  fused (counted as ``ignored_while_off``; a sensor that goes on sending is not "stopped"), and
  each cycle moves the filter time to the cycle's time without predicting: the published state
  holds still while its stamps advance, and when processing resumes the next prediction starts
  from the last cycle, not from before the pause. This is what robot_localization 2.7.5's
  periodic update does while toggled off.
* ``enable`` (:meth:`SwitchableCore.enable`), with ``disabled_at_startup``: until enabled nothing
  is published (no odometry, no transform). robot_localization queues the measurements that
  arrive meanwhile and fuses them all at its first cycle once enabled; here they are fused as
  they arrive, which ends in the same state, and the first output after ``enable`` holds them.
* ``set_pose`` works in every state (:meth:`StreamCore.set_pose`), counted in ``set_pose_calls``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from typing import Any

from vinenav.filter_params import FilterParams
from vinenav.fusion.prepare import Sample
from vinenav.stream.core import CoreOutput, StreamCore
from vinenav.types import PoseSample, StaticTransform


class SwitchableCore(StreamCore):
    """A :class:`StreamCore` with robot_localization's ``toggle`` and ``enable`` switches.

    Same arguments as :class:`StreamCore` (the keyword options are handed on as they are); it
    starts disabled when ``config.disabled_at_startup``.
    """

    def __init__(
        self,
        config: FilterParams,
        transforms: Iterable[StaticTransform] = (),
        *,
        on_output: Callable[[CoreOutput], None] | None = None,
        **options: Any,
    ) -> None:
        self.enabled = not config.disabled_at_startup
        """False until :meth:`enable` when the filter is disabled at startup: no output."""
        self.processing = True
        """False while toggled off: messages are ignored, the state holds."""
        self.ignored_while_off = 0
        """Messages not fused because processing was toggled off."""
        self.set_pose_calls = 0
        self._forward = on_output
        super().__init__(config, transforms, on_output=self._emit, **options)

    # --- switches ------------------------------------------------------------------------------
    def toggle(self, on: bool) -> bool:
        """Turn measurement processing on or off; whether that changed anything
        (robot_localization's ``status``: false when it already was as asked)."""
        if on == self.processing:
            return False
        self.processing = on
        return True

    def enable(self) -> bool:
        """Start publishing (``disabled_at_startup``); false when it already was enabled."""
        if self.enabled:
            return False
        self.enabled = True
        return True

    def counts(self) -> dict[str, int]:
        """The switches' state and counts, by name (for ``/diagnostics``)."""
        return {
            "enabled": int(self.enabled),
            "processing": int(self.processing),
            "ignored_while_off": self.ignored_while_off,
            "set_pose_calls": self.set_pose_calls,
        }

    # --- StreamCore, switched ------------------------------------------------------------------
    def feed(self, topic: str, sample: Sample, receive_s: float) -> None:
        """Fuse one message as :meth:`StreamCore.feed` does, unless processing is off: then only
        note that its sensors are alive."""
        if self.processing:
            super().feed(topic, sample, receive_s)
            return
        sensors = self.localizer.by_topic.get(topic, ())
        self.ignored_while_off += int(bool(sensors))
        for s in sensors:
            health = self.health[s.name]
            health.last_arrival_s = max(health.last_arrival_s, receive_s)
            health.silent = False

    def set_pose(self, pose: PoseSample, now_s: float) -> None:
        """:meth:`StreamCore.set_pose`, counted."""
        self.set_pose_calls += 1
        super().set_pose(pose, now_s)

    def tick(self, now_s: float) -> None:
        """:meth:`StreamCore.tick`; while processing is off the state holds (module docstring)."""
        self._hold(now_s)
        super().tick(now_s)

    def on_timer(self, now_s: float, *args: Any, **kwargs: Any) -> None:
        """:meth:`StreamCore.on_timer` (its other arguments handed on); while processing is off
        the state holds (module docstring)."""
        self._hold(now_s)
        super().on_timer(now_s, *args, **kwargs)

    def _hold(self, now_s: float) -> None:
        """While processing is off, move the filter time to ``now_s`` without predicting."""
        flt = self.localizer.filter
        if not self.processing and flt.initialized and now_s > flt.last_time_s:
            flt.restore(dataclasses.replace(flt.snapshot(), last_time_s=now_s))

    def _emit(self, output: CoreOutput) -> None:
        if self.enabled and self._forward is not None:
            self._forward(output)
