"""``vinenav node``: the streaming core as a live ROS 1 node (the only module importing rospy).

Like robot_localization's ``ekf_localization_node``: subscribes to the configured sensor topics
(``odomN``/``imuN``/``poseN``/``twistN``, names resolved in the node's namespace as rospy does),
``set_pose`` (``geometry_msgs/PoseWithCovarianceStamped``), ``/tf_static`` (static transforms
between sensor frames and base_link) and, when the world frame is the map, ``/tf`` (for
``odom → base_link``); runs a filter cycle at ``frequency`` Hz of ROS time (simulated under
``/use_sim_time``, which rospy honours); publishes ``odometry/filtered`` (a relative name:
``ROS_NAMESPACE``, ``__ns:=`` and ``odometry/filtered:=…`` apply), the transform on ``/tf`` with
``publish_tf``, and ``/diagnostics`` at 1 Hz (per-sensor counts, bad input included). Its
front-ends (:class:`~vinenav.stream.core.Frontend`: wheel, GNSS and visual odometry) read their
raw topics and publish their odometry (``odometry/wheel``, ``odometry/gps``, ``odometry/vo``),
which the filters read like any other topic, as from a separate navsat_transform node. A
:class:`~vinenav.stream.core.WorkerFrontend` (the visual odometry) is started before the
subscriptions; its callbacks only hand frames over, and a thread of its own publishes the
results as its worker process returns them.

Each filter also offers robot_localization's services, with its names and types (a client
written for robot_localization works unchanged): ``set_pose`` (``robot_localization/SetPose``,
as the topic), ``~toggle`` (``robot_localization/ToggleFilterProcessing``: while off, messages
are ignored and the state holds while the output goes on) and ``~enable`` (``std_srvs/Empty``,
for a filter ``disabled_at_startup``); see :mod:`vinenav.stream.switch`. Each call is logged,
and the filter's status on ``/diagnostics`` counts them.

Callbacks run on rospy's threads; one lock serialises every call into the core. SIGINT, SIGTERM
and SIGHUP, at any moment including start-up, become rospy's shutdown from a thread of the node
(:class:`_SignalShutdown`); the node then stops what it started and returns.
"""

from __future__ import annotations

import functools
import signal
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from queue import SimpleQueue
from types import FrameType
from typing import Any

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from std_srvs.srv import Empty, EmptyResponse
from tf2_msgs.msg import TFMessage

from vinenav.errors import VinenavError
from vinenav.filter_params import FilterParams
from vinenav.recording import TF_STATIC_TOPIC, TF_TOPIC
from vinenav.ros1 import messages, services
from vinenav.stream.core import (
    CoreOutput,
    Frontend,
    NodeSetup,
    StampedTransform,
    WorkerFrontend,
)
from vinenav.stream.switch import SwitchableCore
from vinenav.types import CameraInfoSample, ImageSample, JointStateSample, NavSatFixSample

OUTPUT_TOPIC = "odometry/filtered"
"""robot_localization's output topic (relative)."""
DIAGNOSTICS_PERIOD_S = 1.0
QUEUE_SIZE = 100
"""Messages each subscription buffers (a bag played faster than real time must not drop any)."""
FRONTEND_ONLY = (JointStateSample, NavSatFixSample, ImageSample, CameraInfoSample)
"""Samples only the front-ends read."""
IMAGE_QUEUE_SIZE = 10
"""Images each image subscription buffers (the callback hands them on at once)."""
IMAGE_BUFFER_BYTES = 1 << 24
"""rospy's receive buffer for image topics (its 64 KiB default delays large messages)."""
WORKER_START_S = 60.0
"""How long the node waits for a front-end's worker process to start."""
WORKER_POLL_S = 0.2
"""How long a worker front-end's thread waits for results before checking for shutdown."""
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals that end the node (through rospy's shutdown)."""


@functools.cache
def _service_types() -> tuple[Any, Any]:
    """robot_localization's ``SetPose`` and ``ToggleFilterProcessing`` (made once)."""
    return services.service_class(services.SET_POSE), services.service_class(services.TOGGLE)


class _Filter:
    """One filter's core, output topic, ``set_pose`` topic and services, named as
    robot_localization's: ``odometry/filtered``, ``set_pose`` (topic and service) relative to the
    node's namespace, ``~toggle`` and ``~enable`` private; with several filters each name is
    prefixed by the filter's name in the YAML (``ekf_local/set_pose``, ``~ekf_local/toggle``)."""

    def __init__(self, node: _Node, params: FilterParams, prefix: str) -> None:
        self.label = params.node.rsplit("/", 1)[-1] or "filter"
        self.config = params
        self.odometry_pub = rospy.Publisher(prefix + OUTPUT_TOPIC, Odometry, queue_size=QUEUE_SIZE)
        self.core = SwitchableCore(
            params,
            node.transforms,
            publish_tf=params.publish_tf,
            on_output=lambda output: node.publish(self, output),
            warn=lambda text: rospy.logwarn(f"{self.label}: {text}" if prefix else text),
            timer_period_s=node.timer_period_s,
        )
        self.set_pose_sub = rospy.Subscriber(
            prefix + "set_pose", PoseWithCovarianceStamped, node.on_set_pose, callback_args=self
        )
        set_pose_type, toggle_type = _service_types()
        self.services = [
            rospy.Service(
                prefix + "set_pose", set_pose_type, lambda req: node.on_set_pose_call(req, self)
            ),
            rospy.Service("~" + prefix + "toggle", toggle_type, lambda r: node.on_toggle(r, self)),
            rospy.Service("~" + prefix + "enable", Empty, lambda _req: node.on_enable(self)),
        ]


class _Stage:
    """A front-end and its output publisher."""

    def __init__(self, frontend: Frontend) -> None:
        self.frontend = frontend
        self.pub = rospy.Publisher(frontend.output_topic, Odometry, queue_size=QUEUE_SIZE)
        self.warned = 0
        self.thread: threading.Thread | None = None

    def feed(self, topic: str, sample: object) -> None:
        out = self.frontend.feed(topic, sample)
        self.log_warnings()
        if out is not None:
            self.pub.publish(messages.message_from_sample(out))

    def log_warnings(self) -> None:
        """Log the front-end's new warnings (called with the node's lock held)."""
        for text in self.frontend.warnings[self.warned :]:
            rospy.logwarn(f"{self.frontend.label}: {text}")
        self.warned = len(self.frontend.warnings)


class _Node:
    """The subscriptions, publishers and timers around the filters' :class:`StreamCore` s."""

    def __init__(self, setup: NodeSetup) -> None:
        self.lock = threading.Lock()
        # One timer at the highest frequency ticks every core (each runs the cycles of its own
        # period), the map filters last: they see the odom -> base_link of the same cycle.
        self.timer_period_s = 1.0 / max(f.frequency for f in setup.filters)
        self.name = rospy.get_name()
        self.transforms = tuple(setup.transforms)
        self.tf_pub = rospy.Publisher(TF_TOPIC, TFMessage, queue_size=QUEUE_SIZE)
        self.diagnostics_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        several = len(setup.filters) > 1
        self.filters = [
            _Filter(self, f, f"{f.node.rsplit('/', 1)[-1]}/" if several else "")
            for f in setup.filters
        ]
        self.stages = [_Stage(frontend) for frontend in setup.frontends]
        for stage in self.stages:
            for tf in self.transforms:
                stage.frontend.add_transform(tf)
        self.stopping = threading.Event()
        for stage in self.stages:  # workers first: ready before the first message can arrive
            if isinstance(stage.frontend, WorkerFrontend):
                stage.frontend.start(WORKER_START_S)
                stage.thread = threading.Thread(
                    target=self.drain, args=(stage, stage.frontend), daemon=True
                )
                stage.thread.start()
        kinds = {t: f.core.kind_of(t) for f in self.filters for t in f.core.topics}
        self.filter_topics = set(kinds)
        for stage in self.stages:  # (prepare_node checked that a topic has one kind)
            kinds.update(stage.frontend.inputs)
        self.subscribers = [
            rospy.Subscriber(
                topic,
                messages.MESSAGE_CLASSES[kind],
                self.on_sensor,
                callback_args=(topic, kind),
                queue_size=IMAGE_QUEUE_SIZE if kind == "image" else QUEUE_SIZE,
                buff_size=IMAGE_BUFFER_BYTES if kind == "image" else 65536,
                tcp_nodelay=True,
            )
            for topic, kind in kinds.items()
        ]
        self.subscribers.append(rospy.Subscriber(TF_STATIC_TOPIC, TFMessage, self.on_tf_static))
        self.map_filters = [
            f
            for f in self.filters
            if f.core.publish_tf and f.config.world_frame == f.config.map_frame
        ]
        if self.map_filters:
            self.subscribers.append(rospy.Subscriber(TF_TOPIC, TFMessage, self.on_tf))
        self.tick_order = sorted(self.filters, key=lambda f: f in self.map_filters)
        self.timers = [rospy.Timer(rospy.Duration(self.timer_period_s), self.on_cycle)]
        self.timers.append(rospy.Timer(rospy.Duration(DIAGNOSTICS_PERIOD_S), self.on_diagnostics))

    @property
    def output_topics(self) -> list[str]:
        """The resolved output topics."""
        return [f.odometry_pub.resolved_name for f in self.filters]

    # --- callbacks (rospy threads) -------------------------------------------------------------
    def on_sensor(self, msg: Any, topic_kind: tuple[str, str]) -> None:
        arrival_s = rospy.get_time()  # (before waiting for the lock)
        topic, kind = topic_kind
        try:
            sample = messages.sample_from_message(kind, msg)
        except VinenavError as exc:  # (an image that cannot be read: the front-end counts it)
            with self.lock:
                for stage in self.stages:
                    if topic in stage.frontend.inputs and isinstance(
                        stage.frontend, WorkerFrontend
                    ):
                        stage.frontend.reject(topic, str(exc))
                        stage.log_warnings()
            return
        with self.lock:
            for stage in self.stages:
                if topic in stage.frontend.inputs:
                    stage.feed(topic, sample)
            if topic in self.filter_topics and not isinstance(sample, FRONTEND_ONLY):
                # (a feed may run due cycles too, and with publish_on_measurement it publishes:
                # local filters first, so the map filters have their odom -> base_link)
                for f in self.tick_order:
                    f.core.feed(topic, sample, arrival_s)

    def on_set_pose(
        self, msg: PoseWithCovarianceStamped, target: _Filter, how: str = "topic"
    ) -> None:
        pose = messages.pose_from_message(msg)
        rospy.loginfo(
            f"{target.label}: set_pose ({how}), restarting at {pose.position_xyz.tolist()} in "
            f"{pose.frame_id or target.config.world_frame}, stamp {pose.stamp_s:.9f} s"
        )
        with self.lock:
            target.core.set_pose(pose, rospy.get_time())

    # --- services (rospy's service threads) ----------------------------------------------------
    def on_set_pose_call(self, request: Any, target: _Filter) -> Any:
        """robot_localization/SetPose: as a message on the ``set_pose`` topic; empty response."""
        self.on_set_pose(request.pose, target, "service")
        return _service_types()[0]._response_class()

    def on_toggle(self, request: Any, target: _Filter) -> Any:
        """robot_localization/ToggleFilterProcessing: ``status`` true when the state changed."""
        on = bool(request.on)
        with self.lock:
            changed = target.core.toggle(on)
        if changed:
            rospy.loginfo(
                f"{target.label}: toggle: measurement processing "
                + ("on again" if on else "off (the state holds, the output goes on)")
            )
        else:
            rospy.logwarn(
                f"{target.label}: toggle: processing is already {'on' if on else 'off'}; "
                "nothing changed (status false)"
            )
        return _service_types()[1]._response_class(status=changed)

    def on_enable(self, target: _Filter) -> EmptyResponse:
        """std_srvs/Empty ``enable``: start a filter that was ``disabled_at_startup``."""
        with self.lock:
            changed = target.core.enable()
        if changed:
            rospy.loginfo(f"{target.label}: enable: the filter publishes from now on")
        else:
            rospy.logwarn(
                f"{target.label}: enable: already enabled (only disabled_at_startup starts a "
                "filter disabled); nothing changed"
            )
        return EmptyResponse()

    def on_tf_static(self, msg: TFMessage) -> None:
        with self.lock:
            for tf in messages.transforms_from_message(msg):
                for f in self.filters:
                    f.core.add_transform(messages.static_from_stamped(tf))
                for stage in self.stages:
                    stage.frontend.add_transform(messages.static_from_stamped(tf))

    def on_tf(self, msg: TFMessage) -> None:
        for tf in messages.transforms_from_message(msg):
            with self.lock:
                self._odom_transform(tf)

    def drain(self, stage: _Stage, frontend: WorkerFrontend) -> None:
        """A worker's results, published as they come (the front-end's own thread)."""
        while not self.stopping.is_set():
            try:
                results = frontend.wait(WORKER_POLL_S)
            except VinenavError as exc:
                rospy.logerr(f"{frontend.label}: {exc}; no more {stage.pub.resolved_name}")
                return
            if not results:
                continue
            with self.lock:
                outputs = frontend.outputs_of(results)
                stage.log_warnings()
            for out in outputs:
                stage.pub.publish(messages.message_from_sample(out))

    def on_cycle(self, _event: Any) -> None:
        now_s = rospy.get_time()
        with self.lock:
            for f in self.tick_order:
                f.core.on_timer(now_s)

    def on_diagnostics(self, _event: Any) -> None:
        with self.lock:
            report = [
                (f.label, f.core.diagnostics(), f.core.localizer.outputs_published,
                 f.core.counts())
                for f in self.filters
            ]  # fmt: skip
            stages = [(s.frontend.label, s.pub.resolved_name, s.frontend.counts())
                      for s in self.stages]  # fmt: skip
        self.diagnostics_pub.publish(
            messages.diagnostics_message(self.name, rospy.get_time(), report, stages)
        )

    def publish(self, source: _Filter, output: CoreOutput) -> None:
        """Publish one output of a filter's core (called with the lock held)."""
        source.odometry_pub.publish(messages.odometry_message(output.state))
        if output.transform is not None:
            self.tf_pub.publish(messages.tf_message(output.transform))
            self._odom_transform(output.transform)  # a local filter feeds the global ones

    def _odom_transform(self, tf: StampedTransform) -> None:
        parent, child = tf.parent_frame.lstrip("/"), tf.child_frame.lstrip("/")
        for f in self.map_filters:
            if (parent, child) == (f.config.odom_frame, f.config.base_link_frame):
                f.core.feed_odom_transform(tf)

    def stop(self) -> None:
        for timer in self.timers:
            timer.shutdown()
        for sub in [*self.subscribers, *(f.set_pose_sub for f in self.filters)]:
            sub.unregister()
        for f in self.filters:
            for service in f.services:
                service.shutdown()
        self.stopping.set()
        for stage in self.stages:
            if stage.thread is not None:
                stage.thread.join(2.0 * WORKER_POLL_S + 1.0)
            if isinstance(stage.frontend, WorkerFrontend):
                stage.frontend.close()


class _SignalShutdown:
    """SIGINT, SIGTERM and SIGHUP as rospy's shutdown, whenever they arrive (also mid start-up).

    rospy's own handlers run its whole shutdown (master calls, closing connections, joining
    threads) inside the Python signal handler, i.e. on the main thread between two of its
    bytecodes. A signal that lands while the main thread holds one of rospy's non-reentrant
    locks (while it registers a subscriber with the master, logs to /rosout…) then waits for that
    lock forever: the node hangs. Here the handler only queues the signal's number
    (``SimpleQueue.put`` is reentrant) and a thread of its own calls ``rospy.signal_shutdown``, as
    rospy's XML-RPC thread does for ``rosnode kill``: the main thread's locks are released as
    usual and every start-up step that waits (for the master, …) sees the shutdown. A signal
    ignored when the node started (``nohup``) stays ignored.
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self._queue: SimpleQueue[int] = SimpleQueue()
        for sig in STOP_SIGNALS:
            if signal.getsignal(sig) is not signal.SIG_IGN:
                signal.signal(sig, self._on_signal)
        threading.Thread(target=self._shut_down, name="vinenav-signals", daemon=True).start()

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self._queue.put(signum)

    def _shut_down(self) -> None:
        signum = self._queue.get()
        self.received.append(signum)
        rospy.signal_shutdown(f"signal-{signum}")

    @property
    def stopping(self) -> bool:
        """A signal arrived (the shutdown may still be running)."""
        return bool(self.received) or rospy.core.is_shutdown_requested()


@dataclass(frozen=True)
class NodeEnd:
    """How the node ended.

    Attributes:
        reason: rospy's shutdown reason (``signal-N`` for a signal).
        signum: the signal that ended it (``None``: another shutdown, e.g. ``rosnode kill``).
        started: whether it had started (subscribed, advertised, said so in its log) first.
    """

    reason: str
    signum: int | None
    started: bool


def run_node(setup: NodeSetup, argv: Sequence[str]) -> NodeEnd:
    """Run the node until ROS shuts it down (Ctrl-C, SIGTERM, SIGHUP, ``rosnode kill``).

    A signal at any moment from here on, start-up included, ends the node through rospy's
    shutdown (see :class:`_SignalShutdown`): what was started is stopped, and how it ended is
    returned. (A front-end's worker process that is starting is waited for first.)

    Args:
        setup: the filter and its inputs.
        argv: the program name and ROS remapping arguments (``__name:=…``, ``__ns:=…``,
            ``odometry/filtered:=…``, ``_param:=…``), as rospy reads them from ``sys.argv``.

    Returns:
        Why and when the node stopped.

    Raises:
        rospy.ROSException: a start-up failure that no shutdown caused.
    """
    signals = _SignalShutdown()
    reasons: list[str] = []
    node: _Node | None = None
    started = False
    try:
        rospy.init_node(setup.name, argv=list(argv), disable_signals=True)
        rospy.core.add_preshutdown_hook(reasons.append)
        for warning in setup.warnings:
            rospy.logwarn(warning)
        node = _Node(setup)
        started = not signals.stopping
        _log_start(node)
        rospy.spin()
    except Exception:
        if not signals.stopping:  # (a step interrupted by the shutdown raises: that is the end)
            raise
    finally:
        if node is not None:
            node.stop()
        rospy.signal_shutdown("node stopped")
    if signals.received:
        return NodeEnd(f"signal-{signals.received[0]}", signals.received[0], started)
    return NodeEnd((reasons or ["shutdown"])[0], None, started)


def _log_start(node: _Node) -> None:
    """Say what the node reads and publishes."""
    for stage in node.stages:
        inputs = ", ".join(stage.frontend.inputs)
        rospy.loginfo(f"{node.name}: {stage.frontend.label} from {inputs}; publishing "
                      f"{stage.pub.resolved_name}")  # fmt: skip
    for f, topic in zip(node.filters, node.output_topics, strict=True):
        rospy.loginfo(
            f"{node.name}: {f.label}: {f.config.filter_type} at {f.config.frequency:g} Hz on "
            f"{', '.join(f.core.topics)}; publishing {topic}"
        )
        if not f.core.enabled:
            rospy.loginfo(
                f"{node.name}: {f.label}: disabled at startup: nothing is published until "
                f"{f.services[2].resolved_name} is called"
            )
