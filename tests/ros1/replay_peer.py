"""Replays a simulator recording on ROS 1 the way ``vinenav simulate --live`` publishes it (the
same :class:`~vinenav.ros1.live.LivePublisher`: the bag's topics in record order, ``/clock`` at
every stamp, ``/tf_static`` latched), paced at ``RATE`` times real time, without the renderer's
delay: a recorded camera runs at its own 15 fps. The recording is read into memory first (a short
one). Run with the project's interpreter.

    python replay_peer.py BAG RATE

Prints one JSON line: messages published, and how late the latest went out (s).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from vinenav.ros1 import ensure_ros_python

ensure_ros_python()

from vinenav.io.rosbag.read import list_topics, read_samples, read_static_transforms  # noqa: E402
from vinenav.ros1.live import SAMPLE_OF_TOPIC, LivePublisher  # noqa: E402


def main() -> None:
    bag, rate = Path(sys.argv[1]), float(sys.argv[2])
    topics = [t for t in list_topics(bag) if t in SAMPLE_OF_TOPIC]
    recorded = list(read_samples(bag, topics))  # (read beforehand: decoding takes its time)
    publisher = LivePublisher(rate)
    publisher.start(topics, read_static_transforms(bag))
    for message in recorded:
        publisher.advance(message.sample.stamp_s)
        publisher.write(message.topic, message.sample)
    publisher.close()
    print(json.dumps({"published": publisher.published, "lag_s": publisher.lag_s}), flush=True)


if __name__ == "__main__":
    main()
