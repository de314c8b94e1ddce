"""From sensor messages to filter measurements (robot_localization's ``prepare*`` steps).

Each message is split as robot_localization splits it: an odometry message gives a pose part
(in ``world_frame``) and a twist part (in ``base_link_frame``); an IMU message gives an orientation
part, an angular-velocity part and a linear-acceleration part (each skipped when the message's
first covariance entry is -1, the ROS convention for "not provided"). Every part is transformed
with the static transforms (rotated update masks decide which transformed variables are fused,
covariances are rotated with the data), then:

* ``differential`` pose data become the body velocity between consecutive messages, with the
  covariance ``R_k-1ᵀ (Σ_k + Σ_k-1) R_k-1 / dt²`` (or robot_localization's ``(Σ_k + Σ_k-1) dt``
  with ``rl_differential_covariance``);
* ``relative`` pose data are taken relative to the sensor's first message;
* the covariance of each part is multiplied by the sensor's ``covariance_scale`` for it (pose,
  twist, acceleration; 1 unless tuned);
* in ``two_d_mode`` z, roll, pitch, vz, vroll, vpitch and az are measured as 0 (variance 1e-6).

IMU orientation: the IMU reports ``R_world_imu``; with the mounting ``T_base_imu`` the base
orientation is ``R_world_imu R_base_imuᵀ`` (robot_localization subtracts Euler offsets instead).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.filter_params import STATE_SIZE, FilterParams, SensorParams
from vinenav.fusion import model
from vinenav.fusion.filter import Measurement
from vinenav.fusion.frames import IDENTITY, Rigid, TransformTree
from vinenav.fusion.model import Array
from vinenav.types import ImuSample, OdometrySample, PoseSample, TwistSample

Sample = ImuSample | OdometrySample | PoseSample | TwistSample
TWO_D_STATES = (model.Z, model.ROLL, model.PITCH, model.VZ, model.VROLL, model.VPITCH, model.AZ)
_PLANAR = np.isin(np.arange(STATE_SIZE), TWO_D_STATES)
""":data:`TWO_D_STATES` as a mask of the state vector."""
_SCALE_SLOT = {"pose": 0, "twist": 1, "accel": 2}
_EXPECTED = {
    "odom": OdometrySample,
    "pose": PoseSample,
    "twist": TwistSample,
    "imu": ImuSample,
}


@dataclass
class SensorMemory:
    """What one sensor's later messages depend on: last stamp, first and previous poses."""

    last_stamp_s: float = -math.inf
    initial_pose: Rigid | None = None
    previous_pose: Rigid | None = None
    previous_cov: Array | None = None


def _block_rotation(R: Array) -> Array:
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[3:, 3:] = R
    return out


_EYE = {n: np.eye(n).tolist() for n in (3, 6)}


def _is_identity(rot: Array) -> bool:
    """True when the (3, 3) or (6, 6) ``rot`` is exactly the identity (compared on floats)."""
    return rot is IDENTITY.R or bool(rot.tolist() == _EYE[rot.shape[0]])


def _rotate(rot: Array, v: Array) -> Array:
    """``rot v``; for the identity and a finite ``v`` that is ``v`` itself (no product needed:
    with a NaN/inf entry the product spreads it over all three, which is kept)."""
    if math.isfinite(sum(v.tolist())) and _is_identity(rot):
        return v
    return np.asarray(rot @ v, dtype=np.float64)


def _cross(a: Array, b: Array) -> Array:
    """``a x b`` of two 3-vectors (np.cross's formula, on floats)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _rotate_cov(rot: Array, cov: Array) -> Array:
    """``rot cov rotᵀ``, skipped for the identity (so that one NaN entry stays where it is)."""
    if _is_identity(rot):
        return cov
    return np.asarray(rot @ cov @ rot.T, dtype=np.float64)


def _rotated_mask(R: Array, mask: Array) -> NDArray[np.bool_]:
    """Which rows of ``R diag(mask)`` are non-zero: the variables the transformed data fuse."""
    if _is_identity(R):  # the row norms are |mask|
        return np.asarray(np.abs(mask) >= 1e-6, dtype=bool)
    return np.asarray(np.linalg.norm(R * mask[None, :], axis=1) >= 1e-6, dtype=bool)


def _cov(matrix: Array, n: int) -> Array:
    return np.asarray(matrix, dtype=np.float64).reshape(n, n)


class MeasurementBuilder:
    """Turns samples of configured sensors into :class:`~vinenav.fusion.filter.Measurement` s.

    Args:
        config: the localizer settings (frames, two_d_mode, gravity, covariance convention).
        tree: static transforms; a missing one is assumed to be the identity and reported once
            through ``warn``.
        warn: receives warning texts.
    """

    def __init__(
        self, config: FilterParams, tree: TransformTree, warn: Callable[[str], None]
    ) -> None:
        self.config = config
        self.tree = tree
        self.warn = warn
        self._warned: set[tuple[str, str]] = set()
        self._masks: dict[tuple[bool, ...], NDArray[Any]] = {}  # sensor config -> as an array

    def lookup(self, target: str, source: str) -> Rigid:
        """``T_target_source``, the identity (with one warning per pair) when unknown."""
        T = self.tree.lookup(target, source)
        if T is None:
            if (target, source) not in self._warned:
                self._warned.add((target, source))
                self.warn(
                    f"no transform from '{source}' to '{target}': assuming identity "
                    "(give it with --static-tf or record /tf_static)"
                )
            return IDENTITY
        return T

    def build(
        self, sensor: SensorParams, sample: Sample, memory: SensorMemory, state: Array
    ) -> list[Measurement]:
        """The measurements of one message (0 to 3); ``state`` is the filter's current ``x``."""
        flags = sensor.config  # (any() on the tuple is cheaper than on the array)
        cfg = self._masks.get(flags)
        if cfg is None:
            cfg = self._masks[flags] = np.asarray(flags, dtype=bool)
        out: list[Measurement] = []
        base = self.config.base_link_frame
        if isinstance(sample, ImuSample):
            return self._imu(sensor, sample, cfg, memory, state)
        # An Odometry carries a pose (in frame_id) and a twist (in child_frame_id); the
        # PoseWithCovariance and TwistWithCovariance messages carry one of the two.
        if isinstance(sample, (OdometrySample, PoseSample)) and any(flags[:6]):
            out += self._pose(
                sensor,
                sample.stamp_s,
                sample.frame_id,
                sample.position_xyz,
                sample.quat_xyzw,
                _cov(sample.pose_cov, 6),
                cfg[:6],
                False,
                memory,
                state,
            )
        if isinstance(sample, (OdometrySample, TwistSample)) and any(flags[6:12]):
            twist_frame = (
                sample.child_frame_id if isinstance(sample, OdometrySample) else sample.frame_id
            )
            out += self._twist(
                sensor,
                sample.stamp_s,
                twist_frame or base,
                sample.linear_velocity,
                sample.angular_velocity,
                _cov(sample.twist_cov, 6),
                cfg[6:12],
                state,
            )
        return out

    # --- parts ---------------------------------------------------------------------------------
    def _imu(
        self, sensor: SensorParams, imu: ImuSample, cfg: Array, memory: SensorMemory, state: Array
    ) -> list[Measurement]:
        out: list[Measurement] = []
        frame = imu.frame_id or self.config.base_link_frame
        orientation_cov = _cov(imu.orientation_cov, 3)
        has_orientation = abs(float(orientation_cov[0, 0]) + 1.0) >= 1e-9
        if any(sensor.config[3:6]) and has_orientation:
            cov6 = np.zeros((6, 6))
            cov6[3:, 3:] = orientation_cov
            mask6 = cfg[:6].copy()
            mask6[:3] = False
            out += self._pose(
                sensor,
                imu.stamp_s,
                frame,
                np.zeros(3),
                imu.quat_xyzw,
                cov6,
                mask6,
                True,
                memory,
                state,
            )
        angular_cov = _cov(imu.angular_velocity_cov, 3)
        if any(sensor.config[9:12]) and abs(float(angular_cov[0, 0]) + 1.0) >= 1e-9:
            cov6 = np.zeros((6, 6))
            cov6[3:, 3:] = angular_cov
            mask6 = cfg[6:12].copy()
            mask6[:3] = False
            out += self._twist(
                sensor, imu.stamp_s, frame, np.zeros(3), imu.angular_velocity, cov6, mask6, state
            )
        accel_cov = _cov(imu.linear_acceleration_cov, 3)
        if any(sensor.config[12:15]) and abs(float(accel_cov[0, 0]) + 1.0) >= 1e-9:
            out.append(
                self._accel(sensor, imu, frame, has_orientation, accel_cov, cfg[12:15], state)
            )
        return out

    def _accel(
        self,
        sensor: SensorParams,
        imu: ImuSample,
        frame: str,
        has_orientation: bool,
        cov3: Array,
        mask3: Array,
        state: Array,
    ) -> Measurement:
        acc = np.asarray(imu.linear_acceleration, dtype=np.float64).copy()
        T = self.lookup(self.config.base_link_frame, frame)
        if sensor.remove_gravitational_acceleration:
            if has_orientation and np.all(np.isfinite(imu.quat_xyzw)):
                R_world_imu = geometry.rotation_from_quat(imu.quat_xyzw)
            else:
                R_world_base = geometry.rotation_from_rpy(*(float(v) for v in state[3:6]))
                R_world_imu = R_world_base @ T.R
            # Gravity in the IMU frame: R_world_imuᵀ [0 0 g].
            acc = acc - R_world_imu.T @ np.array([0.0, 0.0, self.config.gravitational_acceleration])
        values = np.zeros(STATE_SIZE)
        cov = np.zeros((STATE_SIZE, STATE_SIZE))
        mask = np.zeros(STATE_SIZE, dtype=bool)
        values[12:15] = _rotate(T.R, acc)
        cov[12:15, 12:15] = _rotate_cov(T.R, cov3)
        mask[12:15] = _rotated_mask(T.R, mask3.astype(float))
        return self._finish(
            sensor, imu.stamp_s, values, cov, mask, sensor.acceleration_rejection_threshold, "accel"
        )

    def _twist(
        self,
        sensor: SensorParams,
        stamp_s: float,
        frame: str,
        linear: Array,
        angular: Array,
        cov6: Array,
        mask6: NDArray[np.bool_] | Array,
        state: Array,
    ) -> list[Measurement]:
        T = self.lookup(self.config.base_link_frame, frame)
        values = np.zeros(STATE_SIZE)
        cov = np.zeros((STATE_SIZE, STATE_SIZE))
        mask = np.zeros(STATE_SIZE, dtype=bool)
        # Body velocity of base_link: v_b = R v_s + t x w (w from the state), w_b = R w_s.
        linear_b = _rotate(T.R, np.asarray(linear, dtype=np.float64))
        values[6:9] = linear_b + _cross(T.t, state[9:12])
        values[9:12] = _rotate(T.R, np.asarray(angular, dtype=np.float64))
        cov[6:12, 6:12] = cov6 if _is_identity(T.R) else _rotate_cov(_block_rotation(T.R), cov6)
        mask_f = mask6.astype(float)
        mask[6:9] = _rotated_mask(T.R, mask_f[:3])
        mask[9:12] = _rotated_mask(T.R, mask_f[3:])
        return [
            self._finish(
                sensor, stamp_s, values, cov, mask, sensor.twist_rejection_threshold, "twist"
            )
        ]

    def _pose(
        self,
        sensor: SensorParams,
        stamp_s: float,
        frame: str,
        position: Array,
        quat_xyzw: Array,
        cov6: Array,
        mask6: Array,
        imu: bool,
        memory: SensorMemory,
        state: Array,
    ) -> list[Measurement]:
        quat = np.asarray(quat_xyzw, dtype=np.float64)
        orientation_ok = all(map(math.isfinite, quat.tolist()))
        pose = Rigid(
            geometry.rotation_from_quat(quat) if orientation_ok else np.eye(3),
            np.asarray(position, dtype=np.float64).copy(),
        )
        if imu:
            # IMU: the data describe the IMU frame; move them to base_link (R_w_b = R_w_i R_b_iᵀ).
            T_bi = self.lookup(self.config.base_link_frame, frame)
            if not _is_identity(T_bi.R):  # (R_w_i I = R_w_i: the product is skipped)
                pose = Rigid(pose.R @ T_bi.R.T, pose.t)
            rot = T_bi.R
            target = IDENTITY
        elif sensor.differential:
            target = IDENTITY
            rot = np.eye(3)
        else:
            target = self.lookup(self.config.world_frame, frame or self.config.world_frame)
            rot = target.R
        if not _is_identity(rot):
            cov6 = _rotate_cov(_block_rotation(rot), cov6)
        mask_f = mask6.astype(float)
        mask_pos = _rotated_mask(rot, mask_f[:3])
        mask_rot = _rotated_mask(rot, mask_f[3:])
        if sensor.differential:
            return self._differential(
                sensor, stamp_s, pose, cov6, mask_pos, mask_rot, memory, state
            )
        if sensor.relative:
            if memory.initial_pose is None:
                memory.initial_pose = pose
            pose = memory.initial_pose.inverse().compose(pose)
        finite_t = math.isfinite(sum(pose.t.tolist()))
        if finite_t and _is_identity(target.R):  # only the translation moves (R_w_f = I)
            pose = Rigid(pose.R, pose.t + target.t)
        else:
            pose = target.compose(pose)
        values = np.zeros(STATE_SIZE)
        cov = np.zeros((STATE_SIZE, STATE_SIZE))
        mask = np.zeros(STATE_SIZE, dtype=bool)
        values[0:3] = pose.t
        values[3:6] = geometry.rpy_from_rotation(pose.R) if orientation_ok else math.nan
        cov[0:6, 0:6] = cov6
        mask[0:3] = mask_pos
        mask[3:6] = mask_rot
        return [
            self._finish(
                sensor, stamp_s, values, cov, mask, sensor.pose_rejection_threshold, "pose"
            )
        ]

    def _differential(
        self,
        sensor: SensorParams,
        stamp_s: float,
        pose: Rigid,
        cov6: Array,
        mask_pos: NDArray[np.bool_],
        mask_rot: NDArray[np.bool_],
        memory: SensorMemory,
        state: Array,
    ) -> list[Measurement]:
        out: list[Measurement] = []
        prev, prev_cov = memory.previous_pose, memory.previous_cov
        dt = stamp_s - memory.last_stamp_s
        if prev is not None and prev_cov is not None and dt > 0.0:
            delta = prev.inverse().compose(pose)
            linear = delta.t / dt
            angular = np.asarray(geometry.rpy_from_rotation(delta.R)) / dt
            summed = cov6 + prev_cov
            if self.config.rl_differential_covariance:
                twist_cov = summed * dt
            else:
                # The position delta is expressed in the previous body frame.
                rot6 = np.eye(6)
                rot6[:3, :3] = prev.R.T
                twist_cov = _rotate_cov(rot6, summed) / (dt * dt)
            mask6 = np.concatenate((mask_pos, mask_rot))
            out = self._twist(
                sensor,
                stamp_s,
                self.config.base_link_frame,
                linear,
                angular,
                twist_cov,
                mask6,
                state,
            )
        memory.previous_pose = pose
        memory.previous_cov = cov6
        return out

    def _finish(
        self,
        sensor: SensorParams,
        stamp_s: float,
        values: Array,
        cov: Array,
        mask: Array,
        threshold: float,
        part: str,
    ) -> Measurement:
        scale = sensor.covariance_scale[_SCALE_SLOT[part]]
        if scale != 1.0:
            cov = cov * scale
        if self.config.two_d_mode:
            self._check_planar_correlation(sensor, cov, mask, part)
            for i in TWO_D_STATES:
                values[i] = 0.0
                cov[i, i] = 1e-6
                mask[i] = True
        return Measurement.from_state_vectors(
            stamp_s, values, cov, mask, threshold, f"{sensor.name}_{part}"
        )

    def _check_planar_correlation(
        self, sensor: SensorParams, cov: Array, mask: Array, part: str
    ) -> None:
        """Warn once per sensor part when the covariance two_d_mode builds is indefinite: the
        planar constraint sets the constrained variances to 1e-6 and keeps their correlations
        with the fused components (robot_localization's forceTwoD does the same, and so does this
        filter), so a correlation larger than that leaves a negative eigenvalue. (The visual
        odometry's twist has such correlations: dropping them moved the fused filter's ATE by
        under 0.1 mm on thesis_replica seeds 9, 10 and a gnss_outage run, so the
        robot_localization behaviour stays.)"""
        key = (sensor.name, f"planar-{part}")
        if key in self._warned:
            return
        fused = np.asarray(mask, dtype=bool) & ~_PLANAR
        if not np.any(cov[np.ix_(fused, _PLANAR)]):
            return
        used = fused | _PLANAR
        built = cov[np.ix_(used, used)].copy()
        built[_PLANAR[used], _PLANAR[used]] = 1e-6
        if np.linalg.eigvalsh(built).min() < 0.0:
            self._warned.add(key)
            self.warn(
                f"{sensor.name} ({sensor.topic}) {part}: its covariance correlates fused "
                "components with z/roll/pitch (or their rates), whose variances two_d_mode sets "
                "to 1e-6: the covariance fused is indefinite, as in robot_localization "
                "(harmless when the correlations are small; a GNSS covariance correlating x "
                "with z threw a simulated run by metres)"
            )


def check_sample(sensor: SensorParams, sample: object) -> bool:
    """True when ``sample`` has the message type ``sensor`` reads."""
    return isinstance(sample, _EXPECTED[sensor.kind])
