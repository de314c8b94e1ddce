"""ROS message types vinenav reads and writes, spelled the ROS 2 way (``sensor_msgs/msg/Imu``), and
the sample class of each (the table of :mod:`vinenav.io.rosbag.convert`)."""

from __future__ import annotations

from vinenav.types import (
    CameraInfoSample,
    ImageSample,
    ImuSample,
    JointStateSample,
    LaserScanSample,
    NavSatFixSample,
    OdometrySample,
    PoseSample,
    TwistSample,
)

Sample = (
    ImuSample
    | OdometrySample
    | PoseSample
    | TwistSample
    | NavSatFixSample
    | JointStateSample
    | LaserScanSample
    | CameraInfoSample
    | ImageSample
)
SensorSample = ImuSample | OdometrySample | PoseSample | TwistSample
"""The samples the fusion stage consumes."""

IMU = "sensor_msgs/msg/Imu"
ODOMETRY = "nav_msgs/msg/Odometry"
POSE = "geometry_msgs/msg/PoseWithCovarianceStamped"
TWIST = "geometry_msgs/msg/TwistWithCovarianceStamped"
NAVSATFIX = "sensor_msgs/msg/NavSatFix"
JOINT_STATE = "sensor_msgs/msg/JointState"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
IMAGE = "sensor_msgs/msg/Image"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
"""Where tf2 publishes and records fixed transforms (``TF_MESSAGE``, latched)."""

MSGTYPE_OF_SAMPLE: dict[type[Sample], str] = {
    ImuSample: IMU,
    OdometrySample: ODOMETRY,
    PoseSample: POSE,
    TwistSample: TWIST,
    NavSatFixSample: NAVSATFIX,
    JointStateSample: JOINT_STATE,
    LaserScanSample: LASER_SCAN,
    CameraInfoSample: CAMERA_INFO,
    ImageSample: IMAGE,
}
"""The ROS message type each sample class is written as."""

SAMPLE_MSGTYPES: tuple[str, ...] = tuple(MSGTYPE_OF_SAMPLE.values())
"""Message types :func:`sample_from_message` converts."""

SENSOR_MSGTYPES: tuple[str, ...] = (IMU, ODOMETRY, POSE, TWIST)
"""Message types of :data:`SensorSample`."""
