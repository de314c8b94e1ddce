"""The localizer: robot_localization's filter node without ROS.

Messages are fed in the order they arrive (``receive_s``, the bag's record time; the header stamp
when not given). Each is checked (stamp not older than, nor equal to, the sensor's previous one),
prepared into measurements (:mod:`.prepare`) and put in a queue ordered by stamp. A cycle runs
every ``1 / frequency`` seconds of arrival time: it fuses the queued measurements whose stamps are
not in the future, predicts to the cycle time after a ``sensor_timeout`` without data (or always
with ``predict_to_current_time``), and publishes the state (stamp = filter time) when its stamp is
newer than the last one published.

A measurement older than the filter time is fused without prediction (robot_localization's rule)
unless ``smooth_lagged_data`` is on: then the filter rewinds to the newest saved state before it
and replays the later measurements (``history_length`` seconds are kept).

The cycles run on one of two clocks. A replay (``timer_period_s=None``) runs them on the arrival
clock, each once the clock has passed it (:meth:`Localizer.advance`). Live, a timer of period
``timer_period_s`` calls :meth:`Localizer.on_timer` and the cycle due at an event runs at the
event itself; a message's arrival then runs only cycles over half a timer period overdue.

``publish_on_measurement`` (a vinenav extension) adds one cycle per message at its arrival
(:meth:`Localizer.on_arrival`): the queued measurements whose stamps are not in the future are
fused at once and the state is published when its stamp is newer than the last one published.
The periodic cycles still run, with robot_localization's rules unchanged: each one counts as
"without data" only when no message was queued since the previous one (even if an arrival's cycle
has fused it already), so the ``sensor_timeout`` and ``predict_to_current_time`` predictions run
at the same cycles, and it publishes only a state not published yet (those predictions) or, with
``permit_corrected_publication``, the current one again. The filter therefore runs the very same
predictions and corrections in both modes whenever messages arrive in stamp order, and publishes
in addition the state after each message; a message arriving after a newer-stamped one is fused
in arrival order, late (by the rule above), where a periodic cycle would have sorted the two by
stamp had both arrived within one period. (Where preparing a measurement reads the filter's
state, at the message's arrival: the lever arm of a twist sensor mounted away from base_link,
``t × ω``, and gravity for an IMU without orientation, that state already holds the previous
messages in the event mode, only those of the last cycle in the periodic one.)
"""

from __future__ import annotations

import functools
import heapq
import math
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields

import numpy as np
from scipy.stats import chi2

from vinenav import geometry
from vinenav.errors import VinenavError
from vinenav.filter_params import STATE_SIZE, FilterParams, SensorParams
from vinenav.fusion.ekf import Ekf
from vinenav.fusion.filter import (
    FUSED,
    INITIALIZED,
    REJECTED,
    SKIPPED,
    FilterBase,
    FilterSnapshot,
    Measurement,
)
from vinenav.fusion.frames import TransformTree
from vinenav.fusion.model import Array
from vinenav.fusion.prepare import (
    TWO_D_STATES,
    MeasurementBuilder,
    Sample,
    SensorMemory,
    check_sample,
)
from vinenav.fusion.ukf import Ukf
from vinenav.types import OdometrySample, PoseSample, StaticTransform


class LocalizerError(VinenavError, ValueError):
    """A sample fed to a sensor that does not exist or expects another message type."""


def stats_name(measurement_sensor: str) -> str:
    """The sensor a measurement label belongs to (``odom0_twist`` → ``odom0``)."""
    return measurement_sensor.rsplit("_", 1)[0]


@functools.cache
def nis_band(dof: int) -> tuple[float, float]:
    """The two-sided 95 % chi-square band of the NIS of a ``dof``-dimensional innovation."""
    return float(chi2.ppf(0.025, dof)), float(chi2.ppf(0.975, dof))


@dataclass
class InnovationStats:
    """Normalised innovation squared (NIS, ``νᵀ S⁻¹ ν``) of one sensor's corrections.

    For a consistent filter the NIS of an m-dimensional measurement follows χ²(m): its mean is m
    and 95 % of the values fall inside the two-sided band. Constant memory: sums only.
    """

    n: int = 0
    nis_sum: float = 0.0
    dof_sum: int = 0
    in_band: int = 0

    def add(self, nis: float, dof: int) -> None:
        """Count one correction's NIS of ``dof`` measured components."""
        low, high = nis_band(dof)
        self.n += 1
        self.nis_sum += nis
        self.dof_sum += dof
        self.in_band += int(low <= nis <= high)

    def summary(self) -> dict[str, float]:
        """``n``, ``mean_nis``, ``mean_dof`` (the ideal mean NIS) and ``in_band_pct``."""
        return {
            "n": float(self.n),
            "mean_nis": self.nis_sum / self.n,
            "mean_dof": self.dof_sum / self.n,
            "in_band_pct": 100.0 * self.in_band / self.n,
        }


@dataclass
class SensorStats:
    """Counts for one sensor (measurements are the parts of messages: pose, twist, accel).

    Attributes:
        messages: messages received.
        fused: measurements accepted by the filter (the first one initialises it).
        rejected: measurements refused by the Mahalanobis gate.
        skipped: measurements with no usable component (all NaN/inf, or nothing configured
            survived the transform).
        stale: messages dropped because their stamp is older than the sensor's previous one.
        duplicate: messages dropped because their stamp equals the sensor's previous one.
        dropped_components: NaN/inf values or variances left out of otherwise used measurements.
        fixed_variances: negative or huge (> 1e12) variances repaired.
        late: measurements older than the filter time (fused without prediction, or replayed).
        replayed: measurements fused again after a rewind (``smooth_lagged_data``).
    """

    messages: int = 0
    fused: int = 0
    rejected: int = 0
    skipped: int = 0
    stale: int = 0
    duplicate: int = 0
    dropped_components: int = 0
    fixed_variances: int = 0
    late: int = 0
    replayed: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counts by name."""
        return {f.name: int(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, eq=False)
class FilteredState:
    """One output of the localizer (a ``nav_msgs/Odometry`` on ``/odometry/filtered``).

    Attributes:
        stamp_s: the filter time, seconds.
        state: (15,) ``x`` (see :mod:`.model`): pose in ``frame_id``, twist in ``child_frame_id``.
        covariance: (15, 15) ``P``.
        frame_id: the world frame; child_frame_id: the body frame.
    """

    stamp_s: float
    state: Array
    covariance: Array
    frame_id: str
    child_frame_id: str

    @property
    def position_xyz(self) -> Array:
        """(3,) position, m."""
        return self.state[0:3].copy()

    @property
    def quat_xyzw(self) -> Array:
        """(4,) orientation quaternion, xyzw."""
        return geometry.quat_from_rpy(*(float(v) for v in self.state[3:6]))

    def odometry(self) -> OdometrySample:
        """This state as ``nav_msgs/Odometry``: the pose of ``child_frame_id`` in ``frame_id``
        (m, quaternion xyzw) and the twist in ``child_frame_id`` (m/s, rad/s), with their
        (6, 6) blocks of ``P``."""
        x = self.state
        return OdometrySample(
            stamp_s=self.stamp_s,
            frame_id=self.frame_id,
            child_frame_id=self.child_frame_id,
            position_xyz=x[0:3].copy(),
            quat_xyzw=self.quat_xyzw,
            pose_cov=self.covariance[0:6, 0:6].copy(),
            linear_velocity=x[6:9].copy(),
            angular_velocity=x[9:12].copy(),
            twist_cov=self.covariance[6:12, 6:12].copy(),
        )


def make_filter(config: FilterParams) -> FilterBase:
    """The EKF or UKF the configuration asks for."""
    args = (
        config.process_noise_covariance,
        config.initial_estimate_covariance,
        config.initial_state,
        config.dynamic_process_noise_covariance,
        config.control,
    )
    if config.filter_type == "ukf":
        return Ukf(
            *args,
            alpha=config.alpha,
            kappa=config.kappa,
            beta=config.beta,
            rl_correction=config.rl_ukf_correction,
        )
    return Ekf(*args)


class Localizer:
    """Queue, cycle, history and outputs around an :class:`Ekf` or :class:`Ukf`.

    Args:
        config: the filter node's robot_localization parameters.
        transforms: static transforms (``T_parent_child``) between sensor frames and base_link.
        on_output: called with each published :class:`FilteredState` (none kept otherwise but
            the latest, :attr:`latest`).
        warn: called with warning texts (default: collected in :attr:`warnings`).
        on_innovation: called after each correction (fused or gated out) with the measurement's
            label (``odom0_twist``…), its NIS ``νᵀ S⁻¹ ν``, ``S`` (m, m) and the components the
            sensor measured (see :meth:`_measured_dof`), e.g. to sum the innovation
            log-likelihood.
        timer_period_s: live: the period (s) of the timer that calls :meth:`on_timer` (at most
            ``1 / frequency``); ``None``: a replay, cycles on the arrival clock (module docstring).

    Raises:
        LocalizerError: ``timer_period_s`` not a positive number of seconds.
    """

    def __init__(
        self,
        config: FilterParams,
        transforms: Iterable[StaticTransform] = (),
        on_output: Callable[[FilteredState], None] | None = None,
        warn: Callable[[str], None] | None = None,
        on_innovation: Callable[[str, float, Array, int], None] | None = None,
        *,
        timer_period_s: float | None = None,
    ) -> None:
        self.config = config
        self.filter = make_filter(config)
        self.warnings: list[str] = []
        self._warn = warn or self.warnings.append
        self.tree = TransformTree(transforms)
        self.builder = MeasurementBuilder(config, self.tree, self._warn)
        self.sensors: dict[str, SensorParams] = {s.name: s for s in config.sensors}
        self.by_topic: dict[str, list[SensorParams]] = {}
        for s in config.sensors:
            self.by_topic.setdefault(s.topic, []).append(s)
        self.stats: dict[str, SensorStats] = {s.name: SensorStats() for s in config.sensors}
        self.innovation_stats: dict[str, InnovationStats] = {
            s.name: InnovationStats() for s in config.sensors
        }
        self._memory: dict[str, SensorMemory] = {s.name: SensorMemory() for s in config.sensors}
        self._on_output = on_output
        self._on_innovation = on_innovation
        self.latest: FilteredState | None = None
        self.outputs_published = 0
        self._period = 1.0 / config.frequency
        self._next_cycle_s: float | None = None
        if timer_period_s is not None and not (0.0 < timer_period_s < math.inf):
            raise LocalizerError(f"timer period must be positive seconds, got {timer_period_s}")
        self.timer_period_s = timer_period_s
        # live, a cycle is the timer's unless the timer is over half its period late
        self._timer_slack_s = 0.0 if timer_period_s is None else 0.5 * timer_period_s
        self._queued_since_cycle = False
        self._last_receive_s = -math.inf
        self._queue: list[tuple[float, int, Measurement, bool]] = []
        self._seq = 0
        self._last_published_s = -math.inf
        self._history_states: deque[FilterSnapshot] = deque()
        self._history_measurements: deque[tuple[int, Measurement]] = deque()
        self._set_pose_s = -math.inf

    # --- input ---------------------------------------------------------------------------------
    def add_transform(self, tf: StaticTransform) -> None:
        """Add a static transform (e.g. one read later from ``/tf_static``)."""
        self.tree.add(tf)

    def feed_topic(self, topic: str, sample: Sample, receive_s: float | None = None) -> None:
        """Feed a message of ``topic`` to every sensor reading that topic (none: ignored), then
        :meth:`on_arrival`."""
        sensors = self.by_topic.get(topic, ())
        for sensor in sensors:
            self.feed(sensor.name, sample, receive_s)
        if sensors:
            self.on_arrival(float(sample.stamp_s if receive_s is None else receive_s))

    def feed(self, sensor_name: str, sample: Sample, receive_s: float | None = None) -> None:
        """Feed one message to sensor ``sensor_name`` (``odom0``…), arriving at ``receive_s``.

        Cycles due before the arrival run first (live: only those more than half a timer period
        overdue, none before the first timer event). With ``publish_on_measurement``, call
        :meth:`on_arrival` once the message is fed to every sensor reading it (as
        :meth:`feed_topic` does). Raises :class:`LocalizerError` for an unknown sensor or a
        sample of the wrong type.
        """
        sensor = self.sensors.get(sensor_name)
        if sensor is None:
            raise LocalizerError(f"no sensor named {sensor_name!r}")
        if not check_sample(sensor, sample):
            raise LocalizerError(
                f"sensor {sensor_name} ({sensor.kind}) cannot read a {type(sample).__name__}"
            )
        arrival = float(sample.stamp_s if receive_s is None else receive_s)
        if math.isfinite(arrival) and (
            self.timer_period_s is None or self._next_cycle_s is not None
        ):
            self.advance(arrival - self._timer_slack_s)
        stats = self.stats[sensor_name]
        stats.messages += 1
        memory = self._memory[sensor_name]
        stamp = float(sample.stamp_s)
        if not math.isfinite(stamp) or stamp < memory.last_stamp_s or stamp < self._set_pose_s:
            stats.stale += 1
            return
        if stamp == memory.last_stamp_s:
            stats.duplicate += 1
            return
        for meas in self.builder.build(sensor, sample, memory, self.filter.state):
            self._push(meas, False)
            self._queued_since_cycle = True
        memory.last_stamp_s = stamp

    def set_pose(self, pose: PoseSample, now_s: float) -> None:
        """robot_localization's ``set_pose``: restart the filter at ``pose`` (its frame → world).

        The state becomes the pose (twist and acceleration zero), ``P`` the pose's covariance
        (rotated into the world frame; 1e-6 on the other variables), the filter time ``now_s``;
        queued measurements, the history and every sensor's first/previous pose are forgotten,
        and messages stamped before the pose's stamp are dropped (counted as ``stale``).
        """
        T = self.builder.lookup(self.config.world_frame, pose.frame_id or self.config.world_frame)
        quat = np.asarray(pose.quat_xyzw, dtype=np.float64)
        R = T.R @ geometry.rotation_from_quat(quat)
        x = np.zeros(STATE_SIZE)
        x[0:3] = T.R @ np.asarray(pose.position_xyz, dtype=np.float64) + T.t
        x[3:6] = geometry.rpy_from_rotation(R)
        rot6 = np.zeros((6, 6))
        rot6[:3, :3] = rot6[3:, 3:] = T.R
        P = np.eye(STATE_SIZE) * 1e-6
        P[0:6, 0:6] = rot6 @ np.asarray(pose.pose_cov, dtype=np.float64).reshape(6, 6) @ rot6.T
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
            self._warn(f"set_pose at {pose.stamp_s} s ignored: pose or covariance not finite")
            return
        self._queue.clear()
        self._queued_since_cycle = False
        self._history_states.clear()
        self._history_measurements.clear()
        for name in self._memory:
            self._memory[name] = SensorMemory(last_stamp_s=self._memory[name].last_stamp_s)
        self._set_pose_s = float(pose.stamp_s)
        self.filter.restore(FilterSnapshot(x, P, float(now_s), True))

    def _push(self, meas: Measurement, replay: bool) -> None:
        heapq.heappush(self._queue, (meas.stamp_s, self._seq, meas, replay))
        self._seq += 1

    # --- cycles --------------------------------------------------------------------------------
    def advance(self, now_s: float) -> None:
        """Run every cycle due before ``now_s`` (arrival clock, seconds)."""
        if self._next_cycle_s is None:
            self._next_cycle_s = now_s
        self._last_receive_s = max(self._last_receive_s, now_s)
        while self._next_cycle_s < now_s:
            self.cycle(self._next_cycle_s)
            self._next_cycle_s += self._period

    def on_timer(self, now_s: float) -> None:
        """A live timer event at ``now_s`` (robot_localization's periodic update).

        The cycle grid is anchored at the first event (its phase is the timer's); the event
        nearest a due grid point (within half the timer's period) runs that cycle at ``now_s``
        itself, so a measurement that arrived before the event is published by it. Grid points
        a stalled timer missed run first, at their own times; a message's arrival runs only
        cycles over half a timer period overdue. (:meth:`advance` runs cycles only once the
        clock has passed them: the right rule for a replay, whose clock is the messages'
        arrival, but live it would run each cycle at the next event, one timer period late
        whenever that event's jitter is below the first one's.)

        Raises:
            LocalizerError: the localizer was made for a replay (no ``timer_period_s``).
        """
        if self.timer_period_s is None:
            raise LocalizerError("on_timer needs the live timer's period (timer_period_s)")
        if self._next_cycle_s is None:
            self._next_cycle_s = now_s
        half = self._timer_slack_s
        self.advance(now_s - half)
        self._last_receive_s = max(self._last_receive_s, now_s)
        if now_s >= self._next_cycle_s - half:
            self.cycle(now_s)
            self._next_cycle_s += self._period

    def finish(self) -> FilteredState | None:
        """End of input: fuse everything still queued, publish, and return the latest output."""
        if self._next_cycle_s is not None:
            end = max([self._last_receive_s] + [entry[0] for entry in self._queue])
            self.advance(end)
            self.cycle(end)
        return self.latest

    def on_arrival(self, now_s: float) -> None:
        """A message was fed at ``now_s`` (arrival clock, s): with ``publish_on_measurement``,
        fuse the queued measurements stamped up to ``now_s`` and publish the state at once (no
        prediction to ``now_s``: that stays the periodic cycles'); otherwise nothing."""
        event_mode = self.config.publish_on_measurement and math.isfinite(now_s)
        if event_mode and self._integrate(now_s, at_arrival=True):
            self._publish()

    def cycle(self, now_s: float) -> None:
        """One filter cycle at ``now_s``: integrate, maybe predict, publish, trim history."""
        self._integrate(now_s)
        self._publish()

    def _publish(self) -> None:
        """Publish the state when its stamp is newer than the last published one (or with
        ``permit_corrected_publication``), then trim the history."""
        flt = self.filter
        if flt.initialized:
            stamp = flt.last_time_s
            if stamp > self._last_published_s or self.config.permit_corrected_publication:
                out = FilteredState(
                    stamp,
                    flt.state,
                    flt.covariance,
                    self.config.world_frame,
                    self.config.output_child_frame,
                )
                self.latest = out
                self.outputs_published += 1
                self._last_published_s = stamp
                if self._on_output is not None:
                    self._on_output(out)
        if self.config.smooth_lagged_data:
            self._trim_history(flt.last_time_s - self.config.history_length)

    def _integrate(self, now_s: float, *, at_arrival: bool = False) -> bool:
        """Fuse the queued measurements stamped up to ``now_s``; at a periodic cycle (not
        ``at_arrival``) predict to ``now_s`` after a ``sensor_timeout`` without data, or always
        with ``predict_to_current_time``. Returns whether a measurement was taken off the queue."""
        flt = self.filter
        queue = self._queue
        # ("without data": nothing queued since the last cycle, even if an arrival fused it)
        without_data = not (queue or self._queued_since_cycle)
        predict_now = self.config.predict_to_current_time and not at_arrival
        if not at_arrival:
            self._queued_since_cycle = False
        taken = False
        if queue:
            if self.config.smooth_lagged_data and queue[0][0] < flt.last_time_s:
                self._revert_to(queue[0][0])
            while queue and queue[0][0] <= now_s:
                _stamp, _, meas, replay = heapq.heappop(queue)
                taken = True
                self._process(meas, replay)
                if self.config.smooth_lagged_data:
                    self._history_measurements.append((self._seq, meas))
                    self._seq += 1
                    if not queue or queue[0][0] != flt.last_time_s:
                        self._history_states.append(flt.snapshot())
        timed_out = flt.initialized and now_s - flt.last_time_s >= self.config.timeout_s
        if without_data and timed_out and not at_arrival:
            predict_now = True
        if flt.initialized and predict_now:
            flt.predict_to(now_s)
        return taken

    def _process(self, meas: Measurement, replay: bool) -> None:
        flt = self.filter
        stats = self.stats[stats_name(meas.sensor)]
        dropped, fixed = flt.dropped_components, flt.fixed_variances
        late = flt.initialized and meas.stamp_s < flt.last_time_s
        result = flt.process_measurement(meas)
        if replay:
            stats.replayed += 1
            return
        stats.late += int(late)
        stats.dropped_components += flt.dropped_components - dropped
        stats.fixed_variances += flt.fixed_variances - fixed
        if result in (FUSED, INITIALIZED):
            stats.fused += 1
        elif result == REJECTED:
            stats.rejected += 1
        if result in (FUSED, REJECTED) and math.isfinite(flt.last_nis):
            dof = self._measured_dof(meas)
            if dof > 0:
                self.innovation_stats[stats_name(meas.sensor)].add(flt.last_nis, dof)
            if self._on_innovation is not None and flt.last_innovation_cov is not None and dof:
                self._on_innovation(meas.sensor, flt.last_nis, flt.last_innovation_cov, dof)
        elif result == SKIPPED:
            stats.skipped += 1

    def _measured_dof(self, meas: Measurement) -> int:
        """Components the sensor measured: in ``two_d_mode`` the planar constraints (z, roll,
        pitch, their rates, az measured as 0) are the filter's, not the sensor's, and their NIS
        share is ~0, so they are not counted in the NIS degrees of freedom."""
        if not self.config.two_d_mode:
            return int(meas.indices.shape[0])
        return sum(1 for i in meas.indices.tolist() if i not in TWO_D_STATES)

    # --- history (smooth_lagged_data) ----------------------------------------------------------
    def _revert_to(self, stamp_s: float) -> None:
        """Rewind to the newest saved state strictly before ``stamp_s``; re-queue what followed."""
        states = self._history_states
        oldest: FilterSnapshot | None = None
        while states and states[-1].last_time_s >= stamp_s:
            oldest = states.pop()
        target = states[-1] if states else oldest
        if target is None:
            return
        if not states:
            self._warn(
                f"history_length too short to rewind to {stamp_s:.6f} s; "
                f"rewound to {target.last_time_s:.6f} s"
            )
            states.append(target)
        self.filter.restore(target)
        history = self._history_measurements
        while history and history[-1][1].stamp_s >= stamp_s:
            _, meas = history.pop()
            if meas.stamp_s >= target.last_time_s:
                self._push(meas, True)

    def _trim_history(self, cutoff_s: float) -> None:
        while self._history_measurements and self._history_measurements[0][1].stamp_s < cutoff_s:
            self._history_measurements.popleft()
        while len(self._history_states) > 1 and self._history_states[0].last_time_s < cutoff_s:
            self._history_states.popleft()

    # --- summaries -----------------------------------------------------------------------------
    def innovations(self) -> dict[str, dict[str, float]]:
        """Per sensor, the NIS consistency summary (see :class:`InnovationStats`)."""
        return {name: st.summary() for name, st in self.innovation_stats.items() if st.n}

    def counts(self) -> dict[str, dict[str, int]]:
        """Per sensor, its :class:`SensorStats` as a dict."""
        return {name: st.as_dict() for name, st in self.stats.items()}


def final_position(localizer: Localizer) -> Array | None:
    """The position (3,) of the latest output, or ``None`` before the first."""
    return None if localizer.latest is None else np.array(localizer.latest.state[0:3])
