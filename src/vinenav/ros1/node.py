"""``vinenav node``: the streaming core as a live ROS 1 node (the only module importing rospy).

Like robot_localization's ``ekf_localization_node``: subscribes to the configured sensor topics
(``odomN``/``imuN``/``poseN``/``twistN``, names resolved in the node's namespace as rospy does),
``set_pose`` (``geometry_msgs/PoseWithCovarianceStamped``), ``/tf_static`` (static transforms
between sensor frames and base_link) and, when the world frame is the map, ``/tf`` (for
``odom → base_link``); runs a filter cycle at ``frequency`` Hz of ROS time (simulated under
``/use_sim_time``, which rospy honours); publishes ``odometry/filtered`` (a relative name:
``ROS_NAMESPACE``, ``__ns:=`` and ``odometry/filtered:=…`` apply), the transform on ``/tf`` with
``publish_tf``, and ``/diagnostics`` at 1 Hz (per-sensor counts, bad input included).

Callbacks run on rospy's threads; one lock serialises every call into the core. SIGINT and
SIGTERM go to rospy's own shutdown (SIGHUP too); the node then returns and the process exits.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Sequence
from typing import Any

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage

from vinenav.ros1 import messages
from vinenav.stream.core import CoreOutput, NodeSetup, StreamCore

OUTPUT_TOPIC = "odometry/filtered"
"""robot_localization's output topic (relative)."""
DIAGNOSTICS_PERIOD_S = 1.0
QUEUE_SIZE = 100
"""Messages each subscription buffers (a bag played faster than real time must not drop any)."""


class _Node:
    """The subscriptions, publishers and timers around one :class:`StreamCore`."""

    def __init__(self, setup: NodeSetup) -> None:
        self.lock = threading.Lock()
        self.name = rospy.get_name()
        self.odometry_pub = rospy.Publisher(OUTPUT_TOPIC, Odometry, queue_size=QUEUE_SIZE)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=QUEUE_SIZE)
        self.diagnostics_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self.core = StreamCore(
            setup.config,
            setup.transforms,
            publish_tf=setup.publish_tf,
            on_output=self.publish,
            warn=rospy.logwarn,
        )
        config = setup.config
        self.odom_frame, self.base_frame = config.odom_frame, config.base_link_frame
        self.subscribers = [
            rospy.Subscriber(
                topic,
                messages.MESSAGE_CLASSES[self.core.kind_of(topic)],
                self.on_sensor,
                callback_args=(topic, self.core.kind_of(topic)),
                queue_size=QUEUE_SIZE,
                tcp_nodelay=True,
            )
            for topic in self.core.topics
        ]
        self.subscribers.append(
            rospy.Subscriber("set_pose", PoseWithCovarianceStamped, self.on_set_pose)
        )
        self.subscribers.append(rospy.Subscriber("/tf_static", TFMessage, self.on_tf_static))
        if setup.publish_tf and config.world_frame == config.map_frame:
            self.subscribers.append(rospy.Subscriber("/tf", TFMessage, self.on_tf))
        self.timers = [
            rospy.Timer(rospy.Duration(1.0 / config.frequency), self.on_cycle),
            rospy.Timer(rospy.Duration(DIAGNOSTICS_PERIOD_S), self.on_diagnostics),
        ]

    # --- callbacks (rospy threads) -------------------------------------------------------------
    def on_sensor(self, msg: Any, topic_kind: tuple[str, str]) -> None:
        arrival_s = rospy.get_time()  # (before waiting for the lock)
        topic, kind = topic_kind
        sample = messages.sample_from_message(kind, msg)
        with self.lock:
            self.core.feed(topic, sample, arrival_s)

    def on_set_pose(self, msg: PoseWithCovarianceStamped) -> None:
        pose = messages.pose_from_message(msg)
        rospy.loginfo(f"set_pose: restarting the filter at {pose.position_xyz.tolist()}")
        with self.lock:
            self.core.set_pose(pose, rospy.get_time())

    def on_tf_static(self, msg: TFMessage) -> None:
        with self.lock:
            for tf in messages.transforms_from_message(msg):
                self.core.add_transform(messages.static_from_stamped(tf))

    def on_tf(self, msg: TFMessage) -> None:
        for tf in messages.transforms_from_message(msg):
            parent, child = tf.parent_frame.lstrip("/"), tf.child_frame.lstrip("/")
            if (parent, child) == (self.odom_frame, self.base_frame):
                with self.lock:
                    self.core.feed_odom_transform(tf)

    def on_cycle(self, _event: Any) -> None:
        with self.lock:
            self.core.tick(rospy.get_time())

    def on_diagnostics(self, _event: Any) -> None:
        with self.lock:
            sensors = self.core.diagnostics()
            published = self.core.localizer.outputs_published
        self.diagnostics_pub.publish(
            messages.diagnostics_message(self.name, rospy.get_time(), sensors, published)
        )

    def publish(self, output: CoreOutput) -> None:
        """Publish one output of the core (called with the lock held)."""
        self.odometry_pub.publish(messages.odometry_message(output.state))
        if output.transform is not None:
            self.tf_pub.publish(messages.tf_message(output.transform))

    def stop(self) -> None:
        for timer in self.timers:
            timer.shutdown()
        for sub in self.subscribers:
            sub.unregister()


def run_node(setup: NodeSetup, argv: Sequence[str]) -> str:
    """Run the node until ROS shuts it down (Ctrl-C, SIGTERM, SIGHUP, ``rosnode kill``).

    Args:
        setup: the filter and its inputs.
        argv: the program name and ROS remapping arguments (``__name:=…``, ``__ns:=…``,
            ``odometry/filtered:=…``, ``_param:=…``), as rospy reads them from ``sys.argv``.

    Returns:
        Why the node stopped (rospy's shutdown reason).
    """
    # rospy chains to the handlers it replaces: leave it none, so that a signal is its shutdown.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    rospy.init_node(setup.name, argv=list(argv))
    signal.signal(signal.SIGHUP, lambda signum, _frame: rospy.signal_shutdown("signal-1"))
    reasons: list[str] = []
    rospy.core.add_preshutdown_hook(reasons.append)
    for warning in setup.warnings:
        rospy.logwarn(warning)
    node = _Node(setup)
    rospy.loginfo(
        f"{node.name}: {setup.config.filter_type} at {setup.config.frequency:g} Hz on "
        f"{', '.join(node.core.topics)}; publishing {rospy.resolve_name(OUTPUT_TOPIC)}"
    )
    rospy.spin()
    node.stop()
    return reasons[0] if reasons else "shutdown"
