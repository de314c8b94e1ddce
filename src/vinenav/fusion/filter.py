"""The 15-state filter core: measurements and the predict/correct cycle the filters share.

Layering follows robot_localization: the state layout and motion model (:mod:`.model`) →
:class:`Measurement` (which states it measures, values, covariance, gate) → :class:`FilterBase`
(time handling, first-measurement initialisation, clean-up of measurement values and covariances,
control input, process noise, gating) → :class:`~vinenav.fusion.ekf.Ekf` /
:class:`~vinenav.fusion.ukf.Ukf`, which override only :meth:`FilterBase.predict` and
:meth:`FilterBase.correct`.

Notation (robot_localization's): ``x`` state, ``P`` its covariance, ``F`` transfer matrix, ``J`` its
Jacobian, ``Q`` process noise (per second: ``P += Q dt``), ``H`` the selector of measured states,
``R`` measurement covariance, ``S = H P Hᵀ + R`` innovation covariance, ``K`` Kalman gain.
Times are float seconds on the measurements' clock.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import VinenavError
from vinenav.filter_params import (
    DEFAULT_INITIAL_VARIANCE,
    DEFAULT_PROCESS_NOISE_DIAGONAL,
    STATE_SIZE,
    ControlConfig,
)
from vinenav.fusion import kalman, model
from vinenav.fusion.kalman import MAX_VARIANCE as MAX_VARIANCE
from vinenav.fusion.kalman import MIN_VARIANCE as MIN_VARIANCE
from vinenav.fusion.model import Array

FUSED, REJECTED, SKIPPED, INITIALIZED = "fused", "rejected", "skipped", "initialized"
_ANGLES = model.ANGLES
_ANGLE_SET = frozenset(_ANGLES)
_PI = math.pi


class FilterError(VinenavError, ValueError):
    """A filter set up with matrices of the wrong shape or non-finite values."""


class Measurement:
    """One measurement of some of the 15 state variables at one time.

    Attributes:
        stamp_s: measurement time, seconds.
        indices: (m,) state indices measured, ascending (see :mod:`.model`).
        values: (m,) measured values in the state's units and frames (body-frame velocities).
        covariance: (m, m) measurement covariance ``R``.
        mahalanobis_threshold: gate in standard deviations: the measurement is rejected when
            ``νᵀ S⁻¹ ν >= threshold²`` (``inf``: never).
        sensor: label for statistics (``odom0_twist``…).
    """

    __slots__ = ("covariance", "indices", "mahalanobis_threshold", "sensor", "stamp_s", "values")

    def __init__(
        self,
        stamp_s: float,
        indices: NDArray[np.intp],
        values: Array,
        covariance: Array,
        mahalanobis_threshold: float = math.inf,
        sensor: str = "",
    ) -> None:
        self.stamp_s = float(stamp_s)
        self.indices = np.asarray(indices, dtype=np.intp)
        self.values = np.asarray(values, dtype=np.float64)
        self.covariance = np.asarray(covariance, dtype=np.float64)
        self.mahalanobis_threshold = float(mahalanobis_threshold)
        self.sensor = sensor

    @classmethod
    def from_state_vectors(
        cls,
        stamp_s: float,
        values: Array,
        covariance: Array,
        update_mask: NDArray[Any] | list[bool],
        mahalanobis_threshold: float = math.inf,
        sensor: str = "",
    ) -> Measurement:
        """Build from a full (15,) value vector, (15, 15) covariance and (15,) boolean mask."""
        indices = np.asarray(update_mask, dtype=bool).nonzero()[0].astype(np.intp, copy=False)
        values = np.asarray(values, dtype=np.float64)
        covariance = np.asarray(covariance, dtype=np.float64)
        return cls(
            stamp_s,
            indices,
            values.take(indices),  # take: a copy of the selected entries
            covariance.take(indices, 0).take(indices, 1),
            mahalanobis_threshold,
            sensor,
        )


@dataclass(frozen=True)
class FilterSnapshot:
    """A copy of everything the filter carries between measurements (for history and replay)."""

    state: Array
    covariance: Array
    last_time_s: float
    initialized: bool
    control: Array = field(default_factory=lambda: np.zeros(6))
    control_stamp_s: float = -math.inf


def check_square(matrix: Array | None, name: str, default: Array) -> Array:
    """``matrix`` as a finite symmetric (15, 15) float array (a copy), ``default`` when ``None``."""
    if matrix is None:
        return default.copy()
    arr = np.array(matrix, dtype=np.float64)
    if arr.shape == (STATE_SIZE,):
        arr = np.diag(arr)
    if arr.shape != (STATE_SIZE, STATE_SIZE):
        raise FilterError(f"{name} must be (15, 15) or its (15,) diagonal, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise FilterError(f"{name} holds NaN or inf")
    return 0.5 * (arr + arr.T)


class FilterBase(ABC):
    """Time handling and measurement bookkeeping shared by the EKF and the UKF (template method).

    Subclasses implement :meth:`predict` (advance ``x``, ``P`` by ``dt``) and :meth:`correct`
    (fuse one cleaned measurement); :meth:`process_measurement` drives them. After a correction
    (fused or gated out) ``last_nis`` holds its ``νᵀ S⁻¹ ν`` and ``last_innovation_cov`` its
    ``S`` (NaN and ``None`` otherwise).

    Args:
        process_noise: ``Q`` per second (15, 15) or its diagonal (default robot_localization's,
            :data:`~vinenav.filter_params.DEFAULT_PROCESS_NOISE_DIAGONAL`).
        initial_covariance: ``P`` before the first measurement (default robot_localization's,
            :data:`~vinenav.filter_params.DEFAULT_INITIAL_VARIANCE` ``I``).
        initial_state: ``x`` before the first measurement (default zeros).
        dynamic_process_noise: scale the pose block of ``Q`` by the squared norm of the twist.
        control: the control term's settings, or ``None`` for no control input.
    """

    def __init__(
        self,
        process_noise: Array | None = None,
        initial_covariance: Array | None = None,
        initial_state: Array | None = None,
        dynamic_process_noise: bool = False,
        control: ControlConfig | None = None,
    ) -> None:
        self.process_noise = check_square(
            process_noise, "process_noise", np.diag(DEFAULT_PROCESS_NOISE_DIAGONAL)
        )
        self._initial_covariance = check_square(
            initial_covariance, "initial_covariance", np.eye(STATE_SIZE) * DEFAULT_INITIAL_VARIANCE
        )
        init = np.zeros(STATE_SIZE) if initial_state is None else np.array(initial_state, float)
        if init.shape != (STATE_SIZE,) or not np.all(np.isfinite(init)):
            raise FilterError(f"initial_state must be 15 finite numbers, got shape {init.shape}")
        self._initial_state = init
        self.dynamic_process_noise = dynamic_process_noise
        self.control = control
        self._control_mask = (
            [i for i, on in enumerate(control.update_mask) if on] if control is not None else []
        )
        self._init_workspace()
        self.reset()

    def _init_workspace(self) -> None:  # noqa: B027 (an optional hook: most filters need none)
        """Allocate a subclass's preallocated arrays (called once by ``__init__``)."""

    # --- state access --------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget every measurement: back to the initial state and covariance, uninitialised."""
        self._x = self._initial_state.copy()
        self._P = self._initial_covariance.copy()
        self.initialized = False
        self.last_time_s = -math.inf
        self._command = np.zeros(6)
        self._command_stamp_s = -math.inf
        self.dropped_components = 0
        self.fixed_variances = 0
        self.last_nis = math.nan
        self.last_innovation_cov: Array | None = None

    @property
    def state(self) -> Array:
        """A copy of ``x`` (15,)."""
        return self._x.copy()

    @property
    def covariance(self) -> Array:
        """A copy of ``P`` (15, 15)."""
        return self._P.copy()

    def snapshot(self) -> FilterSnapshot:
        """Everything needed to come back to this moment with :meth:`restore`."""
        return FilterSnapshot(
            self._x.copy(),
            self._P.copy(),
            self.last_time_s,
            self.initialized,
            self._command.copy(),
            self._command_stamp_s,
        )

    def restore(self, snap: FilterSnapshot) -> None:
        """Return to a :meth:`snapshot` (the snapshot itself is not modified)."""
        self._x = snap.state.copy()
        self._P = snap.covariance.copy()
        self.last_time_s = snap.last_time_s
        self.initialized = snap.initialized
        self._command = snap.control.copy()
        self._command_stamp_s = snap.control_stamp_s

    def set_control(self, command: Array, stamp_s: float) -> None:
        """The latest commanded body twist (6,) (m/s, rad/s) and its time, seconds."""
        self._command = np.array(command, dtype=np.float64).reshape(6)
        self._command_stamp_s = float(stamp_s)

    # --- the cycle -----------------------------------------------------------------------------
    def process_measurement(self, meas: Measurement) -> str:
        """Predict to the measurement's time (if later than the filter's) and correct with it.

        The first measurement initialises the states it measures (values and covariance block).
        A measurement older than the filter time is corrected without prediction and leaves the
        filter time unchanged (robot_localization's rule).

        Returns:
            ``"fused"``, ``"rejected"`` (failed the Mahalanobis gate), ``"skipped"`` (nothing
            usable: every component non-finite) or ``"initialized"``.
        """
        self.last_nis = math.nan
        self.last_innovation_cov = None
        prepared = self._prepare(meas)
        if prepared is None:
            return SKIPPED
        indices, z, R = prepared
        if not self.initialized:
            # (0) First measurement: x and the P block of the measured states come from it.
            self._x[indices] = z
            self._P[np.ix_(indices, indices)] = R
            self._wrap_angles()
            self.initialized = True
            self.last_time_s = meas.stamp_s
            return INITIALIZED
        dt = meas.stamp_s - self.last_time_s
        if dt > 0.0:
            self.predict(meas.stamp_s, dt)
        accepted = self.correct(indices, z, R, meas.mahalanobis_threshold)
        if dt >= 0.0:
            self.last_time_s = meas.stamp_s
        return FUSED if accepted else REJECTED

    def predict_to(self, time_s: float) -> None:
        """Advance the state to ``time_s`` without a measurement (sensor timeout), if later."""
        if self.initialized and time_s > self.last_time_s:
            self.predict(time_s, time_s - self.last_time_s)
            self.last_time_s = time_s

    @abstractmethod
    def predict(self, stamp_s: float, dt: float) -> None:
        """Advance ``x`` and ``P`` by ``dt`` > 0 seconds to ``stamp_s`` (subclass hook)."""

    @abstractmethod
    def correct(self, indices: NDArray[np.intp], z: Array, R: Array, threshold: float) -> bool:
        """Fuse measured values ``z`` of states ``indices`` with covariance ``R`` (subclass hook).

        Returns ``False`` (leaving ``x``, ``P`` untouched) when the Mahalanobis gate rejects it
        or the result is not finite; implementations bind their result through :meth:`_commit`.
        """

    # --- helpers shared by the subclasses ------------------------------------------------------
    def _prepare(self, meas: Measurement) -> tuple[NDArray[np.intp], Array, Array] | None:
        """Drop NaN/inf components, repair the covariance; ``None`` if nothing is left.

        Components whose value or variance is NaN/inf are dropped (counted in
        ``dropped_components``); non-finite covariances between components become 0; negative
        variances are made positive and variances are clamped to [MIN_VARIANCE, MAX_VARIANCE]
        (counted in ``fixed_variances`` unless only raised to the floor).
        """
        z = meas.values
        R = meas.covariance
        indices = meas.indices
        if 0 < indices.shape[0] <= kalman.SMALL and kalman.is_clean(z, R):
            # Nothing to repair: the steps below would return z and R unchanged.
            return indices, z, R
        diag = np.diagonal(R)
        keep = np.isfinite(z) & np.isfinite(diag)
        if not keep.all():
            self.dropped_components += int(np.count_nonzero(~keep))
            indices, z, R = indices[keep], z[keep], R[np.ix_(keep, keep)]
            diag = np.diagonal(R)
        if indices.size == 0:
            return None
        bad_diag = (diag < MIN_VARIANCE) | (diag > MAX_VARIANCE)
        needs_fix = bool(bad_diag.any()) or not bool(np.isfinite(R).all())
        if indices.size > 1 or needs_fix:
            R = np.where(np.isfinite(R), R, 0.0)
            R = 0.5 * R + 0.5 * R.T
        if needs_fix:
            fixed = np.clip(np.abs(np.diagonal(R)), MIN_VARIANCE, MAX_VARIANCE)
            self.fixed_variances += int(np.count_nonzero((diag < 0.0) | (diag > MAX_VARIANCE)))
            R = R.copy()
            np.fill_diagonal(R, fixed)
            # Off-diagonals may not exceed what the repaired variances allow.
            bound = np.sqrt(np.outer(fixed, fixed))
            R = np.clip(R, -bound, bound)
            np.fill_diagonal(R, fixed)
        return indices, z, R

    @staticmethod
    def passes_gate(nu: Array, S_inv: Array, threshold: float) -> bool:
        """robot_localization's gate: accept when ``νᵀ S⁻¹ ν < threshold²`` (in sigmas)."""
        if threshold == math.inf:
            return True
        d2 = float(nu @ S_inv @ nu)
        return d2 < threshold * threshold

    def _apply_control(self, stamp_s: float, dt: float) -> None:
        """Turn the latest command into accelerations: angular rates += acc dt, linear a = acc."""
        if self.control is None or not self._control_mask:
            return
        cfg = self.control
        timed_out = stamp_s - self._command_stamp_s >= cfg.timeout_s
        for i in self._control_mask:
            acc = model.control_acceleration(
                float(self._x[model.VX + i]),
                0.0 if timed_out else float(self._command[i]),
                cfg.acceleration_limits[i],
                cfg.acceleration_gains[i],
                cfg.deceleration_limits[i],
                cfg.deceleration_gains[i],
            )
            if i < 3:
                self._x[model.AX + i] = acc
            else:
                self._x[model.VX + i] += acc * dt

    def _process_noise(self, dt: float) -> Array:
        """``Q dt``; with dynamic noise the pose block is scaled by ``|twist|²`` first."""
        if not self.dynamic_process_noise:
            return self.process_noise * dt
        Q = self.process_noise.copy()
        speed2 = float(self._x[model.TWIST] @ self._x[model.TWIST])
        Q[model.POSE, model.POSE] *= speed2
        return Q * dt

    def _wrap_angles(self) -> None:
        for i in model.ANGLES:
            self._x[i] = model.wrap_angle(float(self._x[i]))

    def _commit(self, x: Array, P: Array) -> bool:
        """Make the corrected ``x`` (its angles wrapped here) and ``P`` the filter's, if finite.

        A non-finite result (overflow, a singular ``S``) leaves the previous ``x`` and ``P`` in
        place and counts as rejected.
        """
        values = x.tolist()
        for i in _ANGLES:
            if not -_PI <= values[i] <= _PI:
                x[i] = values[i] = model.wrap_angle(values[i])
        if not math.isfinite(sum(values) + float(np.add.reduce(P, None))):
            return False
        self._x, self._P = x, P
        return True
