"""ROS bags (ROS 1 ``.bag``, rosbag2 sqlite3/MCAP) <-> vinenav types, one job per module.

- :mod:`~vinenav.io.rosbag.open`: the one opener (``rosbags.highlevel.AnyReader``), the cached
  typestore and the one error (:class:`~vinenav.errors.InputError` naming the bag).
- :mod:`~vinenav.io.rosbag.time`: seconds <-> ``(sec, nanosec)`` <-> integer nanoseconds.
- :mod:`~vinenav.io.rosbag.convert`: rosbags messages <-> samples, one converter per type each
  way (pixels of images in :mod:`~vinenav.io.rosbag.images`).
- :mod:`~vinenav.io.rosbag.read`: topics and their types, samples in record order (and the
  fusion stage's filter of them), static transforms, time range, metadata.
- :mod:`~vinenav.io.rosbag.poses`: a pose topic as a :class:`~vinenav.types.Trajectory`.
- :mod:`~vinenav.io.rosbag.write`: :class:`~vinenav.io.rosbag.write.BagWriter` (rosbag2 MCAP).
"""
