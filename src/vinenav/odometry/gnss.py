"""GNSS fixes to world-frame odometry, with robot_localization ``navsat_transform`` semantics.

A :class:`NavsatTransform` is fed ``sensor_msgs/Imu`` and ``sensor_msgs/NavSatFix`` samples in
time order. It fixes the transform ``T_world_cart`` between a Cartesian frame (``local``: ENU
tangent frame at the datum, via pymap3d; ``utm``: the datum's UTM zone, Krüger series) and the
world frame once, at the datum:

- datum from the first good fix (``datum=None``): the robot's world pose there is the origin with
  the yaw of the IMU (what a filter that fuses the IMU's absolute yaw reports); its Cartesian
  pose is the antenna's minus the rotated lever arm, with yaw = IMU yaw +
  ``magnetic_declination_radians`` + ``yaw_offset`` (+ the UTM meridian convergence). So the
  world axes are ENU turned by declination and offset; the origin is base_link at the first fix.
- datum from parameters (``datum=(lat, lon, alt)``, ``datum_yaw_rad``): the world origin is the
  datum point and its x axis points at ENU yaw ``datum_yaw_rad`` + declination + offset; no IMU
  is needed.

Every later good fix becomes ``nav_msgs/Odometry`` (``frame_id`` the world frame,
``child_frame_id`` base_link): the antenna's Cartesian position mapped into the world, minus the
antenna lever arm (``T_base_gps`` from ``/tf_static``) rotated by the robot's latest orientation;
orientation identity; position covariance rotated from ENU into the world frame;
``zero_altitude`` zeroes z. NO_FIX, NaN and out-of-range fixes are rejected (counted by reason),
as are fixes of ``rejected_qualities``. Fix quality (:func:`fix_quality_of`: the one a receiver
log states, else inferred from the ``NavSatFix`` fields) is carried into the covariance:
receivers' covariances are multiplied by ``quality_scale[fix_quality]`` and unknown covariances
(type 0) are replaced by the nominal 1-σ of the quality (RTK fixed 2 cm … single 2.5 m).
The lever arm is removed with an orientation that is itself uncertain: the IMU's reported
orientation covariance, carried through the lever arm (``J Σ Jᵀ``, ``J = -R [l]×``), is added
to the position covariance (``lever_arm_covariance``; navsat_transform leaves it out). With an
RTK receiver it is not small: 0.5° of roll at 0.75 m of antenna height is 6.5 mm, as much as
the receiver's own error (``tests/odometry/test_source_consistency.py``).
:meth:`NavsatTransform.fix_from_world` is the inverse (filtered odometry → latitude/longitude),
as ``navsat_transform`` publishes ``/gps/filtered``.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from vinenav import geometry
from vinenav.errors import InputError
from vinenav.odometry import geodesy
from vinenav.types import Array, ImuSample, NavSatFixSample, OdometrySample, StaticTransform

STATUS_NO_FIX = -1
STATUS_FIX = 0
STATUS_SBAS_FIX = 1
STATUS_GBAS_FIX = 2
COVARIANCE_TYPE_UNKNOWN = 0
COVARIANCE_TYPE_KNOWN = 3


class FixQuality(IntEnum):
    """NMEA GGA fix quality (field 6 of ``$GPGGA``)."""

    INVALID = 0
    SINGLE = 1
    DGPS = 2
    PPS = 3
    RTK_FIXED = 4
    RTK_FLOAT = 5
    DEAD_RECKONING = 6
    MANUAL = 7
    SIMULATION = 8
    SBAS = 9


RTK_FIXED_MAX_STD_M = 0.05
"""A GBAS fix reads as RTK fixed below this horizontal 1-σ (m), else as RTK float."""

_QUALITY_OF_STATUS = {
    STATUS_NO_FIX: FixQuality.INVALID,
    STATUS_FIX: FixQuality.SINGLE,
    STATUS_SBAS_FIX: FixQuality.DGPS,
}


def fix_quality_from_navsat(status: int, position_cov: Array, cov_type: int) -> FixQuality:
    """The GGA quality a ``NavSatFix`` implies, which the message cannot state itself.

    NavSatStatus -1 → invalid, 0 → single, 1 (SBAS) → DGPS, other unknown statuses → invalid;
    2 (GBAS) → RTK fixed when the covariance is known (``cov_type`` > 0), finite, and its largest
    horizontal standard deviation (square root of the largest eigenvalue of the east/north block
    of ``position_cov``, ENU, m²) is below :data:`RTK_FIXED_MAX_STD_M`, else RTK float. Dead
    reckoning therefore reads as single.
    """
    if status != STATUS_GBAS_FIX:
        return _QUALITY_OF_STATUS.get(status, FixQuality.INVALID)
    horizontal = np.asarray(position_cov, dtype=np.float64).reshape(3, 3)[:2, :2]
    if cov_type <= 0 or not np.all(np.isfinite(horizontal)):
        return FixQuality.RTK_FLOAT
    largest_std_m = math.sqrt(max(float(np.linalg.eigvalsh(horizontal)[-1]), 0.0))
    return FixQuality.RTK_FIXED if largest_std_m < RTK_FIXED_MAX_STD_M else FixQuality.RTK_FLOAT


def fix_quality_of(fix: NavSatFixSample) -> int:
    """The GGA quality of ``fix``: the one its source states (receiver log, simulator), else
    the one its ``NavSatFix`` fields imply (:func:`fix_quality_from_navsat`)."""
    if fix.fix_quality is not None:
        return int(fix.fix_quality)
    return int(fix_quality_from_navsat(fix.status, fix.position_cov, fix.cov_type))


# Nominal horizontal 1-σ (m) by GGA quality, used when a fix carries no covariance; vertical is 2x.
NOMINAL_SIGMA_M = {1: 2.5, 2: 0.7, 3: 2.5, 4: 0.02, 5: 0.3, 6: 10.0, 9: 1.0}


@dataclass(frozen=True)
class NavsatConfig:
    """Parameters of the GNSS front-end (robot_localization names where they exist).

    Attributes:
        magnetic_declination_radians: added to the IMU yaw (positive counter-clockwise, ENU).
        yaw_offset: further yaw added to the IMU's, rad.
        zero_altitude: publish z = 0.
        cartesian: ``local`` (ENU at the datum) or ``utm``.
        datum: manual datum (latitude °, longitude °, ellipsoidal height m); ``None`` = first fix.
        datum_yaw_rad: ENU heading of the world x axis with a manual datum, rad.
        world_frame, base_link_frame: frames of the output odometry.
        rejected_qualities: GGA qualities to drop (e.g. ``(1,)`` to refuse single fixes).
        quality_scale: covariance multiplier per GGA quality (missing qualities: 1).
        min_variance_m2: floor of the position variances, m².
        unobserved_variance: variance of orientation and twist (not measured), published so that
            nobody mistakes them for exact.
        datum_warning_distance_m: warn when the first fix is farther than this from a manual datum.
        lever_arm_covariance: add the IMU orientation's own covariance, carried through the
            antenna lever arm, to the position covariance (a vinenav extension: the antenna's
            offset is removed with a rotation that is itself uncertain; navsat_transform leaves
            it out, ``false`` to match it).
    """

    magnetic_declination_radians: float = 0.0
    yaw_offset: float = 0.0
    zero_altitude: bool = False
    cartesian: str = "local"
    datum: tuple[float, float, float] | None = None
    datum_yaw_rad: float = 0.0
    world_frame: str = "odom"
    base_link_frame: str = "base_link"
    rejected_qualities: tuple[int, ...] = ()
    quality_scale: dict[int, float] = field(default_factory=dict)
    min_variance_m2: float = 1e-6
    unobserved_variance: float = 1e6
    datum_warning_distance_m: float = 5000.0
    lever_arm_covariance: bool = True

    def check(self) -> NavsatConfig:
        """Return ``self`` or raise :class:`InputError` naming the bad field."""
        if self.cartesian not in ("local", "utm"):
            raise InputError(f"must be 'local' or 'utm', got {self.cartesian!r}", field="cartesian")
        if self.datum is not None:
            lat, lon, alt = self.datum
            if not (abs(lat) <= 90.0 and abs(lon) <= 180.0 and math.isfinite(alt)):
                raise InputError(f"datum {self.datum} is not a valid position", field="datum")
        if any(not s > 0.0 for s in self.quality_scale.values()):
            raise InputError("scales must be > 0", field="quality_scale")
        return self


def _clip_eigenvalues(matrix: Array, low: float, high: float) -> Array:
    """The symmetric part of ``matrix`` with its eigenvalues clipped to ``[low, high]``."""
    values, vectors = np.linalg.eigh(0.5 * (matrix + matrix.T))
    clipped: Array = (vectors * np.clip(values, low, high)) @ vectors.T
    return clipped


def _orientation_covariance(reported: Array, R_base_imu: Array) -> Array:
    """An IMU's orientation covariance (rad², 3x3) about base_link's axes: symmetrised, its
    negative eigenvalues clipped to 0; zero when unknown (ROS: all zeros) or not finite.

    ROS leaves the axes of ``orientation_covariance`` unstated; they are taken as the sensor's
    (rotated here by its mount), as robot_localization does. (The simulator perturbs its IMU about
    the world's axes; for a nearly level robot with equal roll and pitch σ the two agree.)"""
    cov = np.asarray(reported, dtype=np.float64)
    if not np.all(np.isfinite(cov)):
        return np.zeros((3, 3))
    rotated: Array = R_base_imu @ _clip_eigenvalues(cov, 0.0, np.inf) @ R_base_imu.T
    return rotated


def _rz(angle: float) -> Array:
    """Rotation matrix about +z by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class _Datum:
    """The fixed transform and the Cartesian frame it refers to (local ENU or a UTM zone)."""

    origin: tuple[float, float, float]
    zone: geodesy.UtmZone | None
    local: geodesy.LocalTangentFrame
    R_world_cart: Array
    t_world_cart: Array


class NavsatTransform:
    """Streaming ``navsat_transform``: IMU and fixes in, world-frame GNSS odometry out.

    Attributes:
        counts: fixes by outcome (``used``, ``no_fix``, ``nan``, ``out_of_range``,
            ``rejected_quality``, ``stale_stamp`` (not after the last used fix),
            ``waiting_for_imu``: before the first IMU orientation, when the datum needs the
            heading or the antenna's lever arm must be turned into the world frame).
        qualities: used fixes by GGA quality.
        warnings: human-readable warnings (datum far away, lever arm without orientation…).
        datum: (lat °, lon °, alt m) of the datum once known.
    """

    def __init__(
        self,
        config: NavsatConfig | None = None,
        transforms: list[StaticTransform] | None = None,
        imu_expected: bool = True,
    ) -> None:
        self.config = (config or NavsatConfig()).check()
        self._tfs = {(t.parent_frame, t.child_frame): t for t in transforms or []}
        self._imu_coming = imu_expected
        self._imu_expected = imu_expected and self.config.datum is None
        self._R_enu_base: Array | None = None
        self._orientation_cov_imu = np.zeros((3, 3))  # rad², the IMU's latest, as reported
        self._R_base_imu = np.eye(3)  # its mount
        self._R_base_sensor: dict[str, Array] = {}
        self._datum: _Datum | None = None
        self.counts: Counter[str] = Counter()
        self.qualities: Counter[int] = Counter()
        self.warnings: list[str] = []
        self._warned: set[str] = set()
        self.datum: tuple[float, float, float] | None = None
        self._last_stamp = -math.inf
        if self.config.datum is not None:
            self._set_datum(self.config.datum, self.config.datum_yaw_rad, np.zeros(3))

    def add_transform(self, tf: StaticTransform) -> None:
        """A static transform ``T_parent_child`` received later (a live node's ``/tf_static``);
        the antenna's lever arm and the IMU's mounting are looked up among them."""
        self._tfs[(tf.parent_frame, tf.child_frame)] = tf
        self._R_base_sensor.pop(tf.child_frame, None)

    def _warn(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(message)

    def _yaw_correction(self) -> float:
        return self.config.magnetic_declination_radians + self.config.yaw_offset

    def _lever_arm(self, frame_id: str) -> Array:
        tf = self._tfs.get((self.config.base_link_frame, frame_id))
        if tf is None:
            if self._tfs and frame_id and frame_id != self.config.base_link_frame:
                self._warn("no_tf", f"no transform {self.config.base_link_frame} → {frame_id}: "
                           "the antenna is taken to be at the robot's origin")  # fmt: skip
            return np.zeros(3)
        return np.asarray(tf.translation_xyz, dtype=np.float64)

    def feed_imu(self, sample: ImuSample) -> None:
        """Keep the IMU's orientation as base_link's orientation in ENU (mount rotation removed)."""
        if sample.orientation_cov[0, 0] == -1.0 or not np.all(np.isfinite(sample.quat_xyzw)):
            return
        if np.linalg.norm(sample.quat_xyzw) < 1e-9:
            return
        R_base_imu = self._R_base_sensor.get(sample.frame_id)
        if R_base_imu is None:
            tf = self._tfs.get((self.config.base_link_frame, sample.frame_id))
            R_base_imu = np.eye(3) if tf is None else geometry.rotation_from_quat(tf.quat_xyzw)
            self._R_base_sensor[sample.frame_id] = R_base_imu
        self._R_enu_base = geometry.rotation_from_quat(sample.quat_xyzw) @ R_base_imu.T
        self._orientation_cov_imu = sample.orientation_cov  # (checked when a fix needs it)
        self._R_base_imu = R_base_imu

    @staticmethod
    def _cartesian(datum: _Datum, lat: float, lon: float, alt: float) -> tuple[Array, float]:
        """Cartesian position of a point (m) and the ENU → Cartesian yaw there (convergence)."""
        if datum.zone is None:
            return datum.local.enu_of(lat, lon, alt), 0.0
        x, y, gamma = geodesy.utm_from_geodetic(lat, lon, datum.zone)
        return np.array([float(x), float(y), alt]), float(gamma)

    def _set_datum(
        self, origin: tuple[float, float, float], heading_rad: float, robot_offset: Array
    ) -> _Datum:
        """Fix ``T_world_cart`` = ``T_world_robot · inv(T_cart_robot)`` at the datum.

        ``heading_rad``: ENU yaw of the world x axis before declination and offset (the manual
        datum's yaw, else 0: the robot's world yaw there equals its IMU yaw); ``robot_offset``:
        the antenna lever arm rotated into the Cartesian frame (zero with a manual datum).
        """
        zone = None
        if self.config.cartesian == "utm":
            try:
                zone = geodesy.utm_zone_of(origin[0], origin[1])
            except ValueError as exc:
                raise InputError(str(exc), field="datum") from None
        local = geodesy.LocalTangentFrame(origin)
        antenna, gamma = self._cartesian(
            _Datum(origin, zone, local, np.eye(3), np.zeros(3)), *origin
        )
        R_world_cart = _rz(-(heading_rad + self._yaw_correction() + gamma))
        t_world_cart = -R_world_cart @ (antenna - robot_offset)
        self._datum = _Datum(origin, zone, local, R_world_cart, t_world_cart)
        self.datum = origin
        return self._datum

    def _convergence_at(self, origin: tuple[float, float, float]) -> float:
        """Meridian convergence (rad) at ``origin`` in its own UTM zone (0 for ``local``)."""
        if self.config.cartesian != "utm":
            return 0.0
        try:
            zone = geodesy.utm_zone_of(origin[0], origin[1])
        except ValueError as exc:
            raise InputError(str(exc), field="datum") from None
        return float(geodesy.utm_from_geodetic(origin[0], origin[1], zone)[2])

    def _rotation_cart_base(self, gamma: float) -> Array | None:
        """The robot's orientation in the Cartesian frame at a point of convergence ``gamma``."""
        if self._R_enu_base is None:
            return None
        return _rz(gamma + self._yaw_correction()) @ self._R_enu_base

    def _reason_to_reject(self, fix: NavSatFixSample, quality: int) -> str | None:
        if fix.status <= STATUS_NO_FIX or quality == FixQuality.INVALID:
            return "no_fix"
        values = (fix.latitude_deg, fix.longitude_deg, fix.altitude_m)
        if not all(math.isfinite(v) for v in values):
            return "nan"
        if abs(fix.latitude_deg) > 90.0 or abs(fix.longitude_deg) > 180.0:
            return "out_of_range"
        if quality in self.config.rejected_qualities:
            return "rejected_quality"
        if not fix.stamp_s > self._last_stamp:
            return "stale_stamp"
        return None

    def _enu_covariance(self, fix: NavSatFixSample, quality: int) -> Array:
        cov = np.asarray(fix.position_cov, dtype=np.float64).reshape(3, 3)
        if fix.cov_type == COVARIANCE_TYPE_UNKNOWN or not math.isfinite(float(cov.sum())):
            sigma = NOMINAL_SIGMA_M.get(quality, NOMINAL_SIGMA_M[1])
            cov = np.diag([sigma**2, sigma**2, (2.0 * sigma) ** 2])
        cov = (cov + cov.T) * (0.5 * self.config.quality_scale.get(quality, 1.0))
        floor = self.config.min_variance_m2
        for i in range(3):
            if not cov[i, i] >= floor:
                cov[i, i] = floor
        return cov

    def update(self, fix: NavSatFixSample) -> OdometrySample | None:
        """Convert one fix; ``None`` if it is rejected or no heading is known yet for the datum."""
        quality = fix_quality_of(fix)
        reason = self._reason_to_reject(fix, quality)
        if reason is not None:
            self.counts[reason] += 1
            return None
        lever_arm = self._lever_arm(fix.frame_id)
        lever_cov = np.zeros((3, 3))
        datum = self._datum
        if datum is None:
            if self._R_enu_base is None and self._imu_expected:
                self.counts["waiting_for_imu"] += 1
                return None
            origin = (fix.latitude_deg, fix.longitude_deg, fix.altitude_m)
            R0 = self._rotation_cart_base(self._convergence_at(origin))
            datum = self._set_datum(origin, 0.0, np.zeros(3) if R0 is None else R0 @ lever_arm)
        elif self.counts["used"] == 0 and self.config.datum is not None:
            self._check_distance_to_datum(fix, datum.origin)
        antenna, gamma = self._cartesian(datum, fix.latitude_deg, fix.longitude_deg, fix.altitude_m)
        position = datum.R_world_cart @ antenna + datum.t_world_cart
        if lever_arm.any():
            R_cart_base = self._rotation_cart_base(gamma)
            if R_cart_base is None and self._imu_coming:
                # The robot's heading is not known yet: the antenna's offset cannot be removed,
                # and a fix off by the lever arm would pull a filter away (wait for the IMU).
                self.counts["waiting_for_imu"] += 1
                return None
            if R_cart_base is None:
                self._warn("no_orientation", "no IMU orientation: the antenna lever arm "
                           f"{lever_arm.tolist()} m is not removed")  # fmt: skip
            else:
                R_world_base = datum.R_world_cart @ R_cart_base
                position = position - R_world_base @ lever_arm
                if self.config.lever_arm_covariance:
                    lever_cov = self._lever_arm_covariance(R_world_base, lever_arm)
        if self.config.zero_altitude:
            position[2] = 0.0
        R = datum.R_world_cart if gamma == 0.0 else datum.R_world_cart @ _rz(gamma)
        pose_cov = np.eye(6) * self.config.unobserved_variance
        pose_cov[:3, :3] = R @ self._enu_covariance(fix, quality) @ R.T
        pose_cov[:3, :3] += lever_cov
        self.counts["used"] += 1
        self.qualities[quality] += 1
        self._last_stamp = fix.stamp_s
        return OdometrySample(
            stamp_s=fix.stamp_s,
            frame_id=self.config.world_frame,
            child_frame_id=self.config.base_link_frame,
            position_xyz=position,
            quat_xyzw=np.array([0.0, 0.0, 0.0, 1.0]),
            pose_cov=pose_cov,
            linear_velocity=np.zeros(3),
            angular_velocity=np.zeros(3),
            twist_cov=np.eye(6) * self.config.unobserved_variance,
        )

    def _lever_arm_covariance(self, R_world_base: Array, lever_arm: Array) -> Array:
        """World-frame covariance (m²) of the removed antenna offset ``R_world_base @ lever_arm``
        when the orientation is off by a small rotation ``δθ`` about base_link's axes with the
        IMU's covariance: ``R Exp(δθ) l ≈ R l - R [l]× δθ``, so ``J = -R [l]×``.

        Its eigenvalues are capped at ``|l|²``: the offset's error cannot outgrow the arm (an
        IMU that reports its yaw as unknown, 1e6 rad², must not make the fix worthless). Its
        horizontal-vertical correlations are folded into the diagonal (``|c|`` added to both
        variances, which bounds the full matrix from above): a filter in two_d_mode
        (robot_localization's forceTwoD, and vinenav's) sets z's variance to 1e-6 and keeps z's
        correlations, which turns any x-z or y-z term into an indefinite covariance (a pitch
        error moves a high antenna in x and z at once: a fused filter jumped by metres)."""
        jacobian = -R_world_base @ geometry.skew(lever_arm)
        orientation_cov = _orientation_covariance(self._orientation_cov_imu, self._R_base_imu)
        cov = _clip_eigenvalues(
            jacobian @ orientation_cov @ jacobian.T, -np.inf, float(lever_arm @ lever_arm)
        )
        for i in (0, 1):
            c = abs(float(cov[i, 2]))
            cov[i, i] += c
            cov[2, 2] += c
            cov[i, 2] = cov[2, i] = 0.0
        return cov

    def _check_distance_to_datum(
        self, fix: NavSatFixSample, origin: tuple[float, float, float]
    ) -> None:
        e, n, _ = geodesy.enu_from_geodetic(
            fix.latitude_deg, fix.longitude_deg, fix.altitude_m, origin
        )
        distance = math.hypot(float(e), float(n))
        if distance > self.config.datum_warning_distance_m:
            self._warn("datum_far", f"the first fix is {distance / 1000.0:.1f} km from the datum "
                       f"{origin}: check the datum")  # fmt: skip

    def fix_from_world(self, sample: OdometrySample, frame_id: str = "gps") -> NavSatFixSample:
        """The latitude/longitude of a world-frame pose (``/gps/filtered``), covariance in ENU.

        Status is GBAS fix and covariance type known, as ``navsat_transform`` publishes them; the
        fix quality is 6 (estimated), since the position is the filter's, not a receiver's.

        Raises:
            InputError: no datum is known yet.
        """
        datum = self._datum
        if datum is None:
            raise InputError("no datum yet: cannot convert world positions to latitude/longitude")
        cart = datum.R_world_cart.T @ (np.asarray(sample.position_xyz) - datum.t_world_cart)
        if datum.zone is None:
            lat, lon, alt = geodesy.geodetic_from_enu(cart[0], cart[1], cart[2], datum.origin)
            gamma = 0.0
        else:
            lat, lon = geodesy.geodetic_from_utm(cart[0], cart[1], datum.zone)
            alt = np.asarray(cart[2], dtype=np.float64)
            gamma = float(geodesy.utm_from_geodetic(lat, lon, datum.zone)[2])
        R_enu_world = _rz(-gamma) @ datum.R_world_cart.T
        cov = R_enu_world @ np.asarray(sample.pose_cov)[:3, :3] @ R_enu_world.T
        return NavSatFixSample(
            stamp_s=sample.stamp_s,
            frame_id=frame_id,
            latitude_deg=float(lat),
            longitude_deg=float(lon),
            altitude_m=float(alt),
            status=STATUS_GBAS_FIX,
            position_cov=cov,
            cov_type=COVARIANCE_TYPE_KNOWN,
            fix_quality=int(FixQuality.DEAD_RECKONING),
        )
