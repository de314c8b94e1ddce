"""Shared record types: what every stage of vinenav reads and writes.

A :class:`Trajectory` is a time-ordered sequence of 6-DoF poses of one body frame expressed in one
fixed frame (``T_frame_body``): positions in metres, orientations as unit quaternions (xyzw), stamps
in seconds (float64). Instances are immutable by convention: functions return new trajectories and
never modify the arrays of their arguments.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import TrajectoryError

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Poses ``T_frame_body`` over time.

    Attributes:
        stamps_s: (N,) stamps in seconds in time order (a stamp may repeat, as in real benchmark
            files; they are paired by nearest stamp as evo does), or ``None`` for formats
            without time (KITTI without a times file), which can only be associated pose by pose.
        positions_xyz: (N, 3) positions of the body origin in the fixed frame, metres.
        quats_xyzw: (N, 4) unit quaternions of the body orientation in the fixed frame.
        name: a label (by default the file's stem).
        frame_id: the fixed frame, when known.
    """

    stamps_s: Array | None
    positions_xyz: Array
    quats_xyzw: Array
    name: str = "trajectory"
    frame_id: str = ""

    def __post_init__(self) -> None:
        try:
            positions = geometry.check_points(self.positions_xyz, "positions_xyz")
            quats = geometry.check_quats_xyzw(self.quats_xyzw, "quats_xyzw")
        except ValueError as exc:
            raise TrajectoryError(f"trajectory '{self.name}': {exc}") from None
        if positions.shape[0] != quats.shape[0]:
            raise TrajectoryError(
                f"trajectory '{self.name}': {positions.shape[0]} positions but "
                f"{quats.shape[0]} orientations"
            )
        if not np.all(np.isfinite(positions)):
            raise TrajectoryError(f"trajectory '{self.name}': positions hold NaN or inf")
        object.__setattr__(self, "positions_xyz", positions)
        object.__setattr__(self, "quats_xyzw", quats)
        if self.stamps_s is not None:
            stamps = np.asarray(self.stamps_s, dtype=np.float64)
            if stamps.shape != (positions.shape[0],):
                raise TrajectoryError(
                    f"trajectory '{self.name}': stamps have shape {stamps.shape}, "
                    f"expected ({positions.shape[0]},)"
                )
            if not np.all(np.isfinite(stamps)):
                raise TrajectoryError(f"trajectory '{self.name}': stamps hold NaN or inf")
            if stamps.size > 1 and not np.all(np.diff(stamps) >= 0.0):
                raise TrajectoryError(f"trajectory '{self.name}': stamps are not in time order")
            object.__setattr__(self, "stamps_s", stamps)

    def __len__(self) -> int:
        return int(self.positions_xyz.shape[0])

    @classmethod
    def from_poses(
        cls,
        stamps_s: Array | None,
        poses: Array,
        name: str = "trajectory",
        frame_id: str = "",
    ) -> Trajectory:
        """Build from homogeneous transforms (N, 4, 4); the rotation blocks must be orthonormal."""
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise TrajectoryError(
                f"trajectory '{name}': poses must be (N, 4, 4), got {poses.shape}"
            )
        quats = geometry.quats_xyzw_from_matrices(poses[:, :3, :3])
        return cls(stamps_s, poses[:, :3, 3].copy(), quats, name=name, frame_id=frame_id)

    @cached_property
    def rotations(self) -> Array:
        """(N, 3, 3) rotation matrices of the orientations."""
        return geometry.matrices_from_quats_xyzw(self.quats_xyzw)

    @cached_property
    def poses(self) -> Array:
        """(N, 4, 4) homogeneous transforms ``T_frame_body``."""
        return geometry.poses_from_parts(self.positions_xyz, self.rotations)

    @cached_property
    def distances_m(self) -> Array:
        """(N,) path length travelled from the first pose, metres (0 at index 0)."""
        steps = np.linalg.norm(np.diff(self.positions_xyz, axis=0), axis=1)
        return np.concatenate(([0.0], np.cumsum(steps)))

    @property
    def length_m(self) -> float:
        """Total path length, metres."""
        return float(self.distances_m[-1]) if len(self) else 0.0

    def select(self, indices: NDArray[np.intp]) -> Trajectory:
        """A new trajectory holding the poses at ``indices`` (which must keep time order)."""
        stamps = None if self.stamps_s is None else self.stamps_s[indices]
        return Trajectory(
            stamps,
            self.positions_xyz[indices],
            self.quats_xyzw[indices],
            name=self.name,
            frame_id=self.frame_id,
        )


# --- Stamped sensor messages (the inputs of ``fusion``) -------------------------------------------
#
# Each mirrors one ROS message: stamps are the header stamps in float64 seconds, vectors are float64
# arrays in the frame named by ``frame_id`` (or ``child_frame_id`` for twists of odometry), and
# covariances are row-major matrices in the message's own order (x y z roll pitch yaw for 6x6).
# Values are stored as given: a NaN or a negative variance is the consumer's to judge.


@dataclass(frozen=True, eq=False)
class ImuSample:
    """A ``sensor_msgs/Imu``: orientation of ``frame_id`` in an ENU world frame, rates and forces.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the frame the IMU is mounted in (its data are expressed in it).
        quat_xyzw: (4,) orientation quaternion, xyzw.
        orientation_cov: (3, 3) covariance of roll, pitch, yaw, rad²; ``[0, 0] == -1`` means
            "no orientation" (message convention).
        angular_velocity: (3,) rad/s about x, y, z of ``frame_id``.
        angular_velocity_cov: (3, 3) (rad/s)².
        linear_acceleration: (3,) m/s², specific force (gravity included unless removed upstream).
        linear_acceleration_cov: (3, 3) (m/s²)².
    """

    stamp_s: float
    frame_id: str
    quat_xyzw: Array
    orientation_cov: Array
    angular_velocity: Array
    angular_velocity_cov: Array
    linear_acceleration: Array
    linear_acceleration_cov: Array


@dataclass(frozen=True, eq=False)
class PoseSample:
    """A ``geometry_msgs/PoseWithCovarianceStamped``: pose of a body in ``frame_id``.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the fixed frame of the pose.
        position_xyz: (3,) metres.
        quat_xyzw: (4,) orientation quaternion, xyzw.
        pose_cov: (6, 6) covariance of x y z (m) and roll pitch yaw (rad).
    """

    stamp_s: float
    frame_id: str
    position_xyz: Array
    quat_xyzw: Array
    pose_cov: Array


@dataclass(frozen=True, eq=False)
class TwistSample:
    """A ``geometry_msgs/TwistWithCovarianceStamped``: body velocities expressed in ``frame_id``.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the (body) frame the velocities are expressed in.
        linear_velocity: (3,) m/s.
        angular_velocity: (3,) rad/s.
        twist_cov: (6, 6) covariance of vx vy vz (m/s) and wx wy wz (rad/s).
    """

    stamp_s: float
    frame_id: str
    linear_velocity: Array
    angular_velocity: Array
    twist_cov: Array


@dataclass(frozen=True, eq=False)
class OdometrySample:
    """A ``nav_msgs/Odometry``: pose of ``child_frame_id`` in ``frame_id``, twist in the child.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the fixed frame of the pose (``odom``, ``map``…).
        child_frame_id: the body frame; the twist is expressed in it.
        position_xyz: (3,) metres.
        quat_xyzw: (4,) orientation quaternion, xyzw.
        pose_cov: (6, 6) covariance of x y z (m) and roll pitch yaw (rad).
        linear_velocity: (3,) m/s in ``child_frame_id``.
        angular_velocity: (3,) rad/s in ``child_frame_id``.
        twist_cov: (6, 6) covariance of the twist.
    """

    stamp_s: float
    frame_id: str
    child_frame_id: str
    position_xyz: Array
    quat_xyzw: Array
    pose_cov: Array
    linear_velocity: Array
    angular_velocity: Array
    twist_cov: Array


@dataclass(frozen=True, eq=False)
class StaticTransform:
    """A fixed transform ``T_parent_child`` (a ``/tf_static`` entry): child to parent coordinates.

    Attributes:
        parent_frame: the frame the child is placed in (``header.frame_id``).
        child_frame: the placed frame (``child_frame_id``).
        translation_xyz: (3,) origin of the child in the parent, metres.
        quat_xyzw: (4,) orientation of the child in the parent, xyzw.
    """

    parent_frame: str
    child_frame: str
    translation_xyz: Array
    quat_xyzw: Array


# --- Raw sensor messages (what the simulator records and the front-ends consume) ---------------


@dataclass(frozen=True, eq=False)
class NavSatFixSample:
    """A ``sensor_msgs/NavSatFix``, plus the receiver's fix quality when the source states it.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the antenna frame.
        latitude_deg: WGS-84 latitude, degrees (north positive).
        longitude_deg: WGS-84 longitude, degrees (east positive).
        altitude_m: height above the WGS-84 ellipsoid, metres.
        status: NavSatStatus: -1 no fix, 0 fix, 1 SBAS-augmented, 2 ground-based augmentation
            (RTK float and fixed are 2).
        position_cov: (3, 3) covariance in the local ENU frame at the fix, m² (row-major ENU).
        cov_type: NavSatFix covariance type: 0 unknown, 1 approximated, 2 diagonal known, 3 known.
        fix_quality: NMEA GGA quality: 0 invalid, 1 single, 2 DGPS, 4 RTK fixed, 5 RTK float,
            6 dead reckoning (what ``status`` cannot tell apart), as a receiver log or the
            simulator states it; ``None`` when the source is a ``NavSatFix`` message, which has
            no such field (:func:`vinenav.odometry.gnss.fix_quality_of` infers it then).
        service: NavSatStatus service bits: 1 GPS, 2 GLONASS, 4 COMPASS, 8 GALILEO.
    """

    stamp_s: float
    frame_id: str
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    status: int
    position_cov: Array
    cov_type: int
    fix_quality: int | None = None
    service: int = 1


STATUS_OF_FIX_QUALITY: dict[int, int] = {0: -1, 1: 0, 2: 1, 4: 2, 5: 2, 6: 0}
"""NMEA GGA fix quality -> NavSatStatus ``status`` when a fix is written as a message."""


def status_of_fix(fix: NavSatFixSample) -> int:
    """The NavSatStatus ``status`` written for ``fix``: that of its stated quality, else its own."""
    if fix.fix_quality is None:
        return int(fix.status)
    return STATUS_OF_FIX_QUALITY.get(int(fix.fix_quality), int(fix.status))


@dataclass(frozen=True, eq=False)
class JointStateSample:
    """A ``sensor_msgs/JointState``: wheel joints by name.

    Attributes:
        stamp_s: header stamp, seconds.
        names: joint names (e.g. ``front_left_wheel``).
        positions_rad: (N,) joint angles, radians (empty if not reported).
        velocities_rad_s: (N,) joint rates, rad/s (empty if not reported).
    """

    stamp_s: float
    names: tuple[str, ...]
    positions_rad: Array
    velocities_rad_s: Array


@dataclass(frozen=True, eq=False)
class LaserScanSample:
    """A ``sensor_msgs/LaserScan`` of a 2-D LiDAR; beam ``k`` points at ``angle_min + k·inc``.

    Attributes:
        stamp_s: header stamp (time of the first beam), seconds.
        frame_id: the scanner frame (x forward, z up; angles counter-clockwise about z).
        angle_min_rad: angle of the first beam, radians.
        angle_increment_rad: angle between beams, radians.
        range_min_m: shortest valid range, metres.
        range_max_m: longest valid range, metres.
        ranges_m: (N,) ranges, metres; values outside [range_min, range_max] or non-finite are
            no return.
        intensities: (N,) return intensities in the device's units (empty if not reported).
        time_increment_s: time between beams, seconds.
        scan_time_s: time between scans, seconds.
    """

    stamp_s: float
    frame_id: str
    angle_min_rad: float
    angle_increment_rad: float
    range_min_m: float
    range_max_m: float
    ranges_m: Array
    intensities: Array
    time_increment_s: float = 0.0
    scan_time_s: float = 0.0


@dataclass(frozen=True, eq=False)
class CameraInfoSample:
    """A ``sensor_msgs/CameraInfo``: pinhole intrinsics of an image stream.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the optical frame (z forward, x right, y down).
        width: image width, pixels.
        height: image height, pixels.
        K: (3, 3) camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
        D: distortion coefficients (``plumb_bob``: k1 k2 t1 t2 k3); empty when rectified.
        distortion_model: e.g. ``plumb_bob``.
    """

    stamp_s: float
    frame_id: str
    width: int
    height: int
    K: Array
    D: Array
    distortion_model: str = "plumb_bob"


@dataclass(frozen=True, eq=False)
class ImageSample:
    """A ``sensor_msgs/Image`` decoded to an array.

    Attributes:
        stamp_s: header stamp, seconds.
        frame_id: the optical frame.
        encoding: ROS encoding: ``rgb8``/``bgr8`` (H, W, 3) uint8, ``mono8`` (H, W) uint8,
            ``16UC1`` (H, W) uint16 depth in millimetres, ``32FC1`` (H, W) float32 depth in metres.
        data: the pixels, shaped as the encoding says.
    """

    stamp_s: float
    frame_id: str
    encoding: str
    data: NDArray[np.generic]
