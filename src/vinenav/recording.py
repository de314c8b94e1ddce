"""The recording contract: the names vinenav's simulator writes and its stages read by default.

A recording from ``vinenav simulate`` (the simulator's Husky) carries its sensors on the topics of
:data:`SIM_TOPICS`, in the frames of :data:`FRAMES`, with ``landmarks.csv`` and
``scenario.yaml`` beside the bag's data and the datum in the bag's metadata. The front-ends write
their odometry on the ``*_ODOM_TOPIC`` names, and an experiment's stages are named as in
:class:`StageNames`. Every module that needs one of these names takes it from here; a user's
robot with other names says so in its robot description.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SensorTopics:
    """The topic of each sensor role (ROS names, absolute).

    Attributes:
        joint_states: ``sensor_msgs/JointState`` of the wheels (rad, rad/s).
        imu: ``sensor_msgs/Imu``.
        gnss: ``sensor_msgs/NavSatFix``.
        scan: ``sensor_msgs/LaserScan`` (the LiDAR reference's input).
        colour: ``sensor_msgs/Image`` RGB of the RGB-D camera.
        depth: ``sensor_msgs/Image`` depth registered to the colour image.
        camera_info: ``sensor_msgs/CameraInfo`` of the colour image.
        ground_truth: ``nav_msgs/Odometry`` of the true pose (simulator only).
    """

    joint_states: str = "/wheel/joint_states"
    imu: str = "/imu/data"
    gnss: str = "/gps/fix"
    scan: str = "/scan"
    colour: str = "/camera/color/image_raw"
    depth: str = "/camera/aligned_depth_to_color/image_raw"
    camera_info: str = "/camera/color/camera_info"
    ground_truth: str = "/ground_truth/odom"


SIM_TOPICS = SensorTopics()
"""The simulator's topics (what ``vinenav simulate`` records)."""

ROLE_TYPES = {
    "wheel_odom": "nav_msgs/msg/Odometry",
    "joint_states": "sensor_msgs/msg/JointState",
    "imu": "sensor_msgs/msg/Imu",
    "gnss": "sensor_msgs/msg/NavSatFix",
    "rgb": "sensor_msgs/msg/Image",
    "depth": "sensor_msgs/msg/Image",
    "camera_info": "sensor_msgs/msg/CameraInfo",
    "scan": "sensor_msgs/msg/LaserScan",
    "ground_truth": "nav_msgs/msg/Odometry",
}
"""The message type of each sensor role (ROS 2 names; ROS 1 bags read as the same)."""

TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
"""``tf2_msgs/TFMessage`` topics; ``/tf_static`` is latched (transient local)."""

WHEEL_ODOM_TOPIC = "/odometry/wheel"
GNSS_ODOM_TOPIC = "/odometry/gps"
VO_ODOM_TOPIC = "/odometry/vo"
FILTERED_TOPIC = "/odometry/filtered"
"""``nav_msgs/Odometry`` outputs of the wheel, GNSS (navsat_transform), visual odometry and
filter stages (robot_localization's names for the last two)."""
GNSS_FILTERED_TOPIC = "/gps/filtered"
"""``sensor_msgs/NavSatFix`` of the filtered pose (navsat_transform's ``publish_filtered_gps``)."""
LIDAR_POSE_TOPIC = "/groundtruth/pose"
"""``geometry_msgs/PoseWithCovarianceStamped`` of the LiDAR reference."""


@dataclass(frozen=True)
class FrameNames:
    """Frame ids (REP-105; the simulator's sensor frames).

    Attributes:
        map: world-fixed frame, ENU at the datum.
        odom: continuous world frame of the local filters and odometry.
        base_link: the robot body (x forward, y left, z up).
        imu: the IMU's frame.
        gnss: the GNSS antenna's frame.
        laser: the 2-D LiDAR's frame.
        camera_link: the camera body (x forward, y left, z up).
        camera_optical: the colour camera's optical frame (z forward, x right, y down).
    """

    map: str = "map"
    odom: str = "odom"
    base_link: str = "base_link"
    imu: str = "imu_link"
    gnss: str = "gps_link"
    laser: str = "laser"
    camera_link: str = "camera_link"
    camera_optical: str = "camera_color_optical_frame"


FRAMES = FrameNames()


def normalise_frame(frame_id: str) -> str:
    """A frame id without its leading ``/``: tf2's rule, so that ``/gps`` (common in ROS 1
    bags) and ``gps`` are one frame. Every frame id read from a recording or a description
    passes through here."""
    return frame_id.lstrip("/")


LANDMARKS_FILE = "landmarks.csv"
"""Side file of a recording: the reflector map ``id,x_m,y_m,radius_m`` (``map`` frame)."""
SCENARIO_FILE = "scenario.yaml"
"""Side file of a simulated recording: the scenario it was simulated from."""

DATUM_KEYS = ("datum_lat_deg", "datum_lon_deg", "datum_alt_m")
"""Bag metadata keys of the datum (WGS-84 degrees, metres), as ``repr`` of floats."""


@dataclass(frozen=True)
class StageNames:
    """Names of an experiment's stages, shared by the pipeline and the report.

    Attributes:
        truth: the simulator's true pose (a reference).
        wheel, gnss, vo: the front-end odometries (estimates).
        lidar_prefix: LiDAR reference stages are ``lidar_<method>``.
    """

    truth: str = "truth"
    wheel: str = "wheel"
    gnss: str = "gnss"
    vo: str = "vo"
    lidar_prefix: str = "lidar_"

    def lidar(self, method: str) -> str:
        """The stage name of a LiDAR reference method (``lsq`` -> ``lidar_lsq``)."""
        return f"{self.lidar_prefix}{method}"

    def is_lidar(self, name: str) -> bool:
        """True for a LiDAR reference stage."""
        return name.startswith(self.lidar_prefix)


STAGES = StageNames()
