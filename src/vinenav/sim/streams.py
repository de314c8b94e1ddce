"""The recorded topics: one stream per enabled sensor, each turning true states into messages.

A stream samples at ``k / rate_hz`` (k = 0, 1, …). Its emitter returns the messages of one
sample, or a :class:`Deferred` when a render worker still has to draw the camera frame.
Topic names follow the vinenav recording contract.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from vinenav.recording import FRAMES, SIM_TOPICS
from vinenav.sim.render_pool import Frame, RenderPool
from vinenav.sim.scenario import Scenario
from vinenav.sim.scene import Scene, component_rng
from vinenav.sim.sensors import mounts
from vinenav.sim.sensors.camera import CameraModel
from vinenav.sim.sensors.gnss import GnssReceiver, constellation, visible_satellites
from vinenav.sim.sensors.imu import ImuModel
from vinenav.sim.sensors.lidar import LidarModel
from vinenav.sim.sensors.wheels import WheelEncoderModel
from vinenav.sim.vehicle import VehicleState
from vinenav.sim.world import MATERIALS, pose_husky
from vinenav.types import ImageSample, OdometrySample

Output = list[tuple[str, object]]


@dataclass(frozen=True)
class Deferred:
    """Messages that wait for a rendered frame: ``finish(frame)`` makes them."""

    future: Future[Frame]
    finish: Callable[[Frame], Output]


Emitter = Callable[[VehicleState], Output | Deferred]


@dataclass
class Stream:
    """A sensor's clock, emitter and the topics it writes; ``k`` is the index of its next sample."""

    rate_hz: float
    emit: Emitter
    topics: tuple[str, ...]
    k: int = 0

    @property
    def next_s(self) -> float:
        """Stamp of the next sample, seconds."""
        return self.k / self.rate_hz


def sensor_streams(scenario: Scenario, scene: Scene, pool: RenderPool | None) -> list[Stream]:
    """One stream per enabled sensor, in a fixed order (ties at equal stamps keep it)."""
    sensors, seed = scenario.sensors, scenario.seed
    world = scene.world
    client = world.client
    streams = []
    if sensors.ground_truth.enabled:
        streams.append(
            Stream(sensors.ground_truth.rate_hz, _ground_truth, (SIM_TOPICS.ground_truth,))
        )
    if sensors.imu.enabled:
        imu = ImuModel(sensors.imu, component_rng(seed, "imu"))
        streams.append(
            Stream(
                sensors.imu.rate_hz, lambda s: [(SIM_TOPICS.imu, imu.sample(s))], (SIM_TOPICS.imu,)
            )
        )
    if sensors.wheels.enabled:
        wheels = WheelEncoderModel(sensors.wheels, component_rng(seed, "wheels"))
        streams.append(
            Stream(
                sensors.wheels.rate_hz,
                lambda s: [(SIM_TOPICS.joint_states, wheels.sample(s))],
                (SIM_TOPICS.joint_states,),
            )
        )
    if sensors.lidar.enabled:
        rng = component_rng(seed, "lidar")
        lidar = LidarModel(sensors.lidar, MATERIALS, world.material_of, rng)
        T_base_laser = mounts.mount_matrix(sensors.lidar.mount)

        def scan(s: VehicleState) -> Output:
            T = mounts.base_matrix(s) @ T_base_laser
            return [(SIM_TOPICS.scan, lidar.scan(client, s.stamp_s, T))]

        streams.append(Stream(sensors.lidar.rate_hz, scan, (SIM_TOPICS.scan,)))
    if sensors.gnss.enabled:
        receiver = GnssReceiver(sensors.gnss, scenario.datum, component_rng(seed, "gnss"))
        directions = constellation(sensors.gnss, component_rng(seed, "constellation"))
        T_base_gps = mounts.mount_matrix(sensors.gnss.mount)

        def fix(s: VehicleState) -> Output:
            antenna = (mounts.base_matrix(s) @ T_base_gps)[:3, 3]
            n_visible = visible_satellites(client, antenna, directions)
            return [(SIM_TOPICS.gnss, receiver.sample(s.stamp_s, antenna, n_visible))]

        streams.append(Stream(sensors.gnss.rate_hz, fix, (SIM_TOPICS.gnss,)))
    if sensors.camera.enabled:
        camera_topics = (SIM_TOPICS.camera_info, SIM_TOPICS.colour, SIM_TOPICS.depth)
        emitter = _camera_emitter(scenario, scene, pool)
        streams.append(Stream(sensors.camera.rate_hz, emitter, camera_topics))
    return streams


def _camera_emitter(scenario: Scenario, scene: Scene, pool: RenderPool | None) -> Emitter:
    spec = scenario.sensors.camera
    camera = CameraModel(spec, component_rng(scenario.seed, "camera"))
    T_base_optical = mounts.optical_matrix(spec.mount)
    base_height = scenario.vehicle.base_height_m

    def frames(s: VehicleState) -> Output | Deferred:
        T_map_base = mounts.base_matrix(s)
        T_map_optical = T_map_base @ T_base_optical
        stamp = s.stamp_s

        def finish(frame: Frame) -> Output:
            rgb, z = frame
            colour = ImageSample(stamp, FRAMES.camera_optical, "rgb8", rgb)
            depth = ImageSample(stamp, FRAMES.camera_optical, "16UC1", camera.measure_depth(z))
            return [(SIM_TOPICS.camera_info, camera.info(stamp)), (SIM_TOPICS.colour, colour),
                    (SIM_TOPICS.depth, depth)]  # fmt: skip

        if pool is not None:
            future = pool.submit(T_map_base, T_map_optical, s.quat_xyzw, s.wheel_angles_rad)
            return Deferred(future, finish)
        pose_husky(scene.world, T_map_base, s.quat_xyzw, s.wheel_angles_rad, base_height)
        rgb, z = camera.render(scene.world.client, T_map_optical)
        return finish((rgb, z.astype(np.float32)))

    return frames


def _ground_truth(s: VehicleState) -> Output:
    sample = OdometrySample(
        stamp_s=s.stamp_s,
        frame_id=FRAMES.map,
        child_frame_id=FRAMES.base_link,
        position_xyz=s.position_xyz,
        quat_xyzw=s.quat_xyzw,
        pose_cov=np.zeros((6, 6)),
        linear_velocity=s.velocity_body,
        angular_velocity=s.omega_body,
        twist_cov=np.zeros((6, 6)),
    )
    return [(SIM_TOPICS.ground_truth, sample)]
