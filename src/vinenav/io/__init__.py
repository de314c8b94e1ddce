"""File formats: trajectories, ROS bags (:mod:`vinenav.io.rosbag`), GNSS logs, parameters.
Formats only, no algorithms."""
