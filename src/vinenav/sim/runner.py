"""The simulation loop: vehicle steps, sensors sampled on their own clocks, streamed to a bag.

The vehicle advances in fixed steps of :data:`STEP_S`; every sensor has its own schedule
``k / rate_hz`` from t = 0 (:mod:`vinenav.sim.streams`), and each of its samples is made from the
true state interpolated at its exact stamp, so every topic keeps its rate and messages are written
in stamp order. Messages go to a :class:`~vinenav.io.rosbag.write.BagWriter` as they are made, and
to every :class:`SampleSink` beside it (``vinenav simulate --live``'s ROS 1 publisher), which is
also told the simulated time before each sample; only the few camera frames in flight in render
workers (:mod:`vinenav.sim.render_pool`) hold back what follows them. ``landmarks.csv`` and
``scenario.yaml`` go into the bag folder before it is moved into place, so it appears complete.
A ``KeyboardInterrupt`` (Ctrl-C, SIGTERM, SIGHUP) ends the run early with a valid, shorter bag.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from vinenav.io.landmarks import LandmarkTable, landmarks_text
from vinenav.io.rosbag.write import BagWriter
from vinenav.output_files import bag_kind
from vinenav.recording import DATUM_KEYS, LANDMARKS_FILE, SCENARIO_FILE, TF_STATIC_TOPIC
from vinenav.sim.plans import PathFollower, plan_path
from vinenav.sim.render_pool import RenderPool, usable_jobs
from vinenav.sim.scenario import Scenario
from vinenav.sim.scenario_files import scenario_yaml
from vinenav.sim.scene import build_scene, component_rng
from vinenav.sim.sensors import mounts
from vinenav.sim.streams import Deferred, Output, sensor_streams
from vinenav.sim.vehicle import SkidSteerVehicle, interpolate_state
from vinenav.types import StaticTransform

STEP_S = 0.01
PROGRESS_EVERY_S = 0.25
FRAMES_IN_FLIGHT_PER_JOB = 2
ProgressCallback = Callable[[float, float], None]


@dataclass(frozen=True)
class RunSummary:
    """What a run wrote.

    Attributes:
        bag_path: the rosbag2 directory.
        duration_s: simulated seconds recorded (shorter than planned if interrupted).
        planned_s: simulated seconds planned.
        wall_s: wall-clock seconds of the whole run (world building included).
        counts: messages per topic.
        interrupted: the run was stopped by ``KeyboardInterrupt``.
    """

    bag_path: Path
    duration_s: float
    planned_s: float
    wall_s: float
    counts: dict[str, int]
    interrupted: bool

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration_s / self.wall_s if self.wall_s > 0.0 else float("inf")


class SampleSink(Protocol):
    """An output of the run beside its bag: it gets what the bag gets, in the same order.

    ``start`` comes once before the first sample, with every topic the run writes and the
    sensor mounts (``T_base_sensor``); ``advance`` comes before each sample is made, with its
    stamp (simulated seconds, non-decreasing): a live sink paces the run there and publishes its
    clock. A camera frame is written when rendered, after the clock has passed its stamp.
    """

    def start(self, topics: Sequence[str], transforms: Sequence[StaticTransform]) -> None:
        """Before the first sample: the topics to come and the static transforms."""

    def advance(self, stamp_s: float) -> None:
        """The simulated clock reached ``stamp_s`` (s)."""

    def write(self, topic: str, sample: object) -> None:
        """One message of ``topic`` (a :mod:`vinenav.types` sample)."""


class _Recorder:
    """Writes outputs in emission order; a frame still rendering holds back what follows it."""

    def __init__(self, bag: BagWriter, sinks: Sequence[SampleSink], max_in_flight: int) -> None:
        self.bag = bag
        self.sinks = sinks
        self.max_in_flight = max_in_flight
        self.queue: deque[Output | Deferred] = deque()
        self.in_flight = 0
        self.counts: dict[str, int] = {}

    def add(self, item: Output | Deferred) -> None:
        self.queue.append(item)
        if isinstance(item, Deferred):
            self.in_flight += 1
        self.flush()

    def flush(self, drain: bool = False) -> None:
        """Write every ready output from the head; wait for frames if ``drain`` or too many."""
        while self.queue:
            head = self.queue[0]
            if isinstance(head, Deferred):
                ready = drain or head.future.done() or self.in_flight > self.max_in_flight
                if not ready:
                    return
                messages = head.finish(head.future.result())
                self.in_flight -= 1
            else:
                messages = head
            self.queue.popleft()
            for topic, sample in messages:
                self.bag.write(topic, sample)  # type: ignore[arg-type]
                for sink in self.sinks:
                    sink.write(topic, sample)
                self.counts[topic] = self.counts.get(topic, 0) + 1


def run_scenario(
    scenario: Scenario,
    out: Path,
    *,
    source: str = "scenario",
    on_progress: ProgressCallback | None = None,
    jobs: int = 0,
    overwrite: bool = False,
    sinks: Sequence[SampleSink] = (),
) -> RunSummary:
    """Simulate ``scenario`` and record it to the new rosbag2 directory ``out``.

    Args:
        scenario: what to simulate.
        out: the bag directory to create.
        source: the scenario's origin, named in errors.
        on_progress: called with (simulated seconds done, planned) as the run goes.
        jobs: camera render worker processes (0: render in this process; also 0 inside a
            daemonic process such as a Dask worker, which may not start children). The bag is
            the same whatever ``jobs``.
        overwrite: replace an existing ``out`` once the new recording is complete.
        sinks: outputs beside the bag (:class:`SampleSink`); the bag is the same with or without.

    Raises:
        InputError: a plan that leaves the field (naming the field), or ``out`` exists (without
            ``overwrite``).
    """
    start_wall = time.perf_counter()
    path = plan_path(scenario, source)
    planned = scenario.duration_s or path.nominal_duration_s()
    jobs = usable_jobs(jobs)
    use_pool = jobs > 0 and scenario.sensors.camera.enabled
    pool = RenderPool(scenario, jobs) if use_pool else None
    scene = build_scene(scenario)
    interrupted, done_s = False, 0.0
    try:
        x0, y0 = path.points_xy[0]
        vehicle = SkidSteerVehicle(
            scenario.vehicle, scene.terrain, (float(x0), float(y0), path.start_yaw_rad),
            scenario.vineyard.terrain.soil_slip, component_rng(scenario.seed, "vehicle"),
        )  # fmt: skip
        follower = PathFollower(path, scenario.plan, component_rng(scenario.seed, "driver"))
        streams = sensor_streams(scenario, scene, pool)
        bag_writer = BagWriter(
            out, metadata=_metadata(scenario), overwrite=overwrite, kind=bag_kind("simulate")
        )
        with bag_writer as bag:
            static = mounts.static_transforms(scenario.sensors)
            bag.write_static_transforms(static)
            recorder = _Recorder(bag, sinks, FRAMES_IN_FLIGHT_PER_JOB * max(jobs, 1))
            recorder.counts[TF_STATIC_TOPIC] = 1
            try:
                topics = [topic for stream in streams for topic in stream.topics]
                for sink in sinks:
                    sink.start(topics, static)
                prev = vehicle.state
                for sink in sinks:
                    sink.advance(prev.stamp_s)
                for stream in streams:
                    recorder.add(stream.emit(prev))
                    stream.k = 1
                next_report = 0.0
                while prev.stamp_s < planned - 1e-9:
                    v, w = follower.command(vehicle.x, vehicle.y, vehicle.yaw, STEP_S)
                    cur = vehicle.step(STEP_S, v, w)
                    horizon = min(cur.stamp_s, planned) + 1e-9
                    due = []
                    for order, stream in enumerate(streams):
                        while stream.next_s <= horizon:
                            due.append((stream.next_s, order))
                            stream.k += 1
                    for stamp, order in sorted(due):
                        for sink in sinks:
                            sink.advance(stamp)
                        recorder.add(streams[order].emit(interpolate_state(prev, cur, stamp)))
                    prev = cur
                    done_s = min(cur.stamp_s, planned)
                    if on_progress is not None and done_s >= next_report:
                        on_progress(done_s, planned)
                        next_report = done_s + PROGRESS_EVERY_S
                recorder.flush(drain=True)
                if on_progress is not None:
                    on_progress(done_s, planned)
            except KeyboardInterrupt:
                interrupted = True  # nothing more is written: the bag ends where it was cut
            layout = scene.layout
            for name, text in _side_files(scenario, layout.landmarks_xy, layout.landmark_radius_m):
                bag.add_file(name, text)
    finally:
        scene.world.close()
        if pool is not None:
            pool.close(cancel=True)
    return RunSummary(
        out, done_s, planned, time.perf_counter() - start_wall, recorder.counts, interrupted
    )


def _metadata(scenario: Scenario) -> dict[str, str]:
    d = scenario.datum
    return {
        "generator": "vinenav simulate",
        "scenario_name": scenario.name,
        "seed": str(scenario.seed),
        **dict(zip(DATUM_KEYS, (repr(d.lat_deg), repr(d.lon_deg), repr(d.alt_m)), strict=True)),
        "scenario": scenario_yaml(scenario),
    }


def _side_files(
    scenario: Scenario, landmarks_xy: NDArray[np.float64], radius: float
) -> list[tuple[str, str]]:
    """``landmarks.csv`` (map frame) and ``scenario.yaml``, which go inside the bag folder."""
    ids = tuple(str(k) for k in range(len(landmarks_xy)))
    table = LandmarkTable(ids, landmarks_xy, np.full(len(ids), radius))
    return [(LANDMARKS_FILE, landmarks_text(table)), (SCENARIO_FILE, scenario_yaml(scenario))]
