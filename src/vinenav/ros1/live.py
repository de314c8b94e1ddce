"""``vinenav simulate --live``: the simulator's messages published on ROS 1 as they are made.

:class:`LivePublisher` is a :class:`~vinenav.sim.runner.SampleSink`: the run hands it every
message it writes to its bag, in the same order, and the simulated time before each one. It
publishes each message on its topic (the recording contract's names, :data:`~vinenav.recording.
SIM_TOPICS`, with the ROS 1 type of the bag's message), the sensor mounts once on ``/tf_static``
(latched), and ``/clock`` (``rosgraph_msgs/Clock``) at every sample's stamp, so that nodes under
``/use_sim_time`` follow simulated time, as with ``rosbag play --clock``. The run is paced: the
sample stamped ``t`` s goes out ``t / rate`` wall seconds after the first one (a run slower than
that, e.g. rendering the camera, is published as soon as it is made; :attr:`LivePublisher.lag_s`
says how late it got). Simulated time starts at 0 s, as in the bag.

With ``smooth=True`` (``--rate auto``) the run renders ahead instead: its messages go into a
:class:`~vinenav.stream.pacing.SmoothPacer` and a thread of the publisher sends each one, ``/clock``
first, when the pacer's clock reaches its stamp. That clock runs at the pace the run delivers (at
most ``rate``), measured as it goes, so that it advances evenly even when the camera's frames
come in bursts at a fraction of real time; each camera frame goes out at its own stamp.

The node is started with rospy's signal handlers disabled: Ctrl-C, SIGTERM and SIGHUP stay
vinenav's (:mod:`vinenav.interrupts`), so the run ends as a recording does, with a valid bag.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import rosgraph
import rospy
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from vinenav.errors import InputError
from vinenav.recording import SIM_TOPICS, TF_STATIC_TOPIC
from vinenav.ros1 import messages
from vinenav.stream.pacing import PaceStats, SmoothPacer
from vinenav.types import (
    CameraInfoSample,
    ImageSample,
    ImuSample,
    JointStateSample,
    LaserScanSample,
    NavSatFixSample,
    OdometrySample,
    StaticTransform,
)

NODE_NAME = "vinenav_sim"
CLOCK_TOPIC = "/clock"
ADVERTISE_WAIT_S = 1.0
"""Wall seconds between advertising the topics and the first message, for subscribers to connect."""
FLUSH_WAIT_S = 0.5
"""Wall seconds given to the last queued messages before the node shuts down."""
QUEUE_SIZE = 100
"""Messages each publisher buffers for a slow subscriber."""

SAMPLE_OF_TOPIC: dict[str, type] = {
    SIM_TOPICS.joint_states: JointStateSample,
    SIM_TOPICS.imu: ImuSample,
    SIM_TOPICS.gnss: NavSatFixSample,
    SIM_TOPICS.scan: LaserScanSample,
    SIM_TOPICS.colour: ImageSample,
    SIM_TOPICS.depth: ImageSample,
    SIM_TOPICS.camera_info: CameraInfoSample,
    SIM_TOPICS.ground_truth: OdometrySample,
}
"""The sample (hence ROS 1 message) type of each simulator topic."""


class LivePublisher:
    """Publishes a simulation run on ROS 1, paced at ``rate`` times real time.

    Args:
        rate: simulated seconds per wall second (1: real time); with ``smooth``, the fastest.
        smooth: render ahead and publish on a smooth clock at the run's own pace
            (:class:`~vinenav.stream.pacing.SmoothPacer`).

    Raises:
        InputError: ``rate`` not positive, or no ROS master at ``$ROS_MASTER_URI``.
    """

    def __init__(self, rate: float = 1.0, smooth: bool = False) -> None:
        if not rate > 0.0:
            raise InputError(f"the rate must be positive, got {rate!r}", field="rate")
        if not rosgraph.is_master_online():
            raise InputError(
                f"no ROS master at {rosgraph.get_master_uri()}: start roscore, or set "
                "ROS_MASTER_URI"
            )
        self.rate = rate
        self.lag_s = 0.0
        """Most wall seconds a message went out after its paced time."""
        self.published = 0
        self._publishers: dict[str, Any] = {}
        self._wall_zero: float | None = None
        self._clock_s = -1.0
        self.pacer: SmoothPacer[tuple[str, object]] | None = SmoothPacer(rate) if smooth else None
        self.cut = False
        """The run ended (interrupted) before every buffered message went out."""
        self._sender: threading.Thread | None = None
        rospy.init_node(NODE_NAME, argv=[sys.argv[0]], disable_signals=True)
        self._clock = rospy.Publisher(CLOCK_TOPIC, Clock, queue_size=QUEUE_SIZE)
        self._static = rospy.Publisher(TF_STATIC_TOPIC, TFMessage, queue_size=1, latch=True)

    # --- SampleSink ----------------------------------------------------------------------------
    def start(self, topics: Sequence[str], transforms: Sequence[StaticTransform]) -> None:
        """Advertise ``topics``, latch ``transforms`` on ``/tf_static``, wait for subscribers.

        Raises:
            InputError: a topic that is not one of the simulator's.
        """
        for topic in topics:
            sample_type = SAMPLE_OF_TOPIC.get(topic)
            if sample_type is None:
                raise InputError("not a simulator topic", field=topic)
            message_class = messages.MESSAGE_CLASS_OF_SAMPLE[sample_type]
            self._publishers[topic] = rospy.Publisher(
                topic, message_class, queue_size=QUEUE_SIZE, tcp_nodelay=True
            )
        self._static.publish(messages.static_tf_message(transforms, 0.0))
        time.sleep(ADVERTISE_WAIT_S)
        if self.pacer is not None:
            self._sender = threading.Thread(target=self._send, args=(self.pacer,), daemon=True)
            self._sender.start()

    def advance(self, stamp_s: float) -> None:
        """Wait until ``stamp_s`` is due on the wall clock, then publish it on ``/clock`` (with
        ``smooth``: wait while the run is too far ahead of the clock)."""
        if self.pacer is not None:
            self.pacer.hold(stamp_s)
            return
        now = time.monotonic()
        if self._wall_zero is None:
            self._wall_zero = now - stamp_s / self.rate
        due = self._wall_zero + stamp_s / self.rate
        if due > now:
            time.sleep(due - now)
        else:
            self.lag_s = max(self.lag_s, now - due)
        if stamp_s > self._clock_s:
            self._clock_s = stamp_s
            self._clock.publish(messages.clock_message(stamp_s))

    def write(self, topic: str, sample: object) -> None:
        """Publish one message of ``topic`` (advertised by :meth:`start`; with ``smooth``,
        when the clock reaches its stamp)."""
        if self.pacer is not None:
            self.pacer.put(float(getattr(sample, "stamp_s")), (topic, sample))  # noqa: B009
            return
        self._publishers[topic].publish(messages.message_from_sample(sample))
        self.published += 1

    def _send(self, pacer: SmoothPacer[tuple[str, object]]) -> None:
        """The smooth publisher's thread: each message, ``/clock`` first, when it is due."""
        while (due := pacer.take()) is not None:
            stamp_s, (topic, sample) = due
            if stamp_s > self._clock_s:
                self._clock_s = stamp_s
                self._clock.publish(messages.clock_message(stamp_s))
            self._publishers[topic].publish(messages.message_from_sample(sample))
            self.published += 1

    @property
    def pace(self) -> PaceStats | None:
        """How the smooth publisher's messages went out (``None`` without ``smooth``)."""
        return None if self.pacer is None else self.pacer.stats()

    # --- end -----------------------------------------------------------------------------------
    def close(self, cancel: bool = False) -> None:
        """Let the last messages go out (drop them if ``cancel``), then shut the node down.

        With ``smooth`` this waits for the buffered messages' time; a Ctrl-C (SIGTERM, SIGHUP)
        then drops the rest and sets :attr:`cut`.
        """
        if self.pacer is not None and self._sender is not None:
            if cancel:
                self.pacer.cancel()
            self.pacer.finish()
            try:
                while self._sender.is_alive():
                    self._sender.join(0.2)
            except KeyboardInterrupt:
                self.pacer.cancel()
                self.cut = True
                self._sender.join(1.0)
        if not rospy.is_shutdown():
            time.sleep(FLUSH_WAIT_S)
            rospy.signal_shutdown("simulation ended")
