"""Camera frames rendered in worker processes, each holding its own copy of the scene.

The CPU renderer takes most of a run's time with the camera on; frames only need the camera's
pose, so they are rendered in parallel by ``jobs`` processes (spawned, so no PyBullet state is
forked) while the main process goes on simulating. Workers return colour and true depth; depth
noise stays in the main process, drawn in frame order from the camera's one generator, so a run
gives the same bag whatever the number of workers.

A daemonic process (a Dask worker, a ``multiprocessing.Pool`` worker) may not start children;
there :func:`usable_jobs` gives 0 and the runner renders in its own process, which gives the
same bag.
"""

from __future__ import annotations

import multiprocessing
import signal
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vinenav.sim.scenario import Scenario
from vinenav.sim.scene import Scene, build_scene, component_rng
from vinenav.sim.sensors.camera import CameraModel
from vinenav.sim.world import pose_husky

Frame = tuple[NDArray[np.uint8], NDArray[np.float32]]
_worker: dict[str, Any] = {}


def _init_worker(scenario_data: dict[str, Any]) -> None:
    """Build this worker's scene; Ctrl-C, SIGTERM and SIGHUP are the main process' to handle
    (it closes the pool when it stops)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_IGN)
    scenario = Scenario.model_validate(scenario_data)
    scene = build_scene(scenario, textured=True)
    _worker["scene"] = scene
    _worker["camera"] = CameraModel(scenario.sensors.camera, component_rng(scenario.seed, "camera"))
    _worker["base_height_m"] = scenario.vehicle.base_height_m


def _ready() -> None:
    """A no-op task that makes the pool start a worker."""


def _render(
    T_map_base: NDArray[np.float64],
    T_map_optical: NDArray[np.float64],
    quat_xyzw: NDArray[np.float64],
    wheel_angles: NDArray[np.float64],
) -> Frame:
    scene: Scene = _worker["scene"]
    pose_husky(scene.world, T_map_base, quat_xyzw, wheel_angles, _worker["base_height_m"])
    rgb, z = _worker["camera"].render(scene.world.client, T_map_optical)
    return rgb, z.astype(np.float32)


def usable_jobs(jobs: int) -> int:
    """``jobs`` render workers, or 0 where this process may not start children (a daemon)."""
    return 0 if multiprocessing.current_process().daemon else jobs


class RenderPool:
    """``jobs`` worker processes rendering camera frames of ``scenario``."""

    def __init__(self, scenario: Scenario, jobs: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.jobs = jobs
        self._executor = ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=context,
            initializer=_init_worker,
            initargs=(scenario.model_dump(mode="json"),),
        )
        for _ in range(jobs):  # start every worker (and its scene) now, not at the first frame
            self._executor.submit(_ready)

    def submit(
        self,
        T_map_base: NDArray[np.float64],
        T_map_optical: NDArray[np.float64],
        quat_xyzw: NDArray[np.float64],
        wheel_angles: NDArray[np.float64],
    ) -> Future[Frame]:
        """Queue one frame; its future gives (rgb (H, W, 3) uint8, true z (H, W) float32 m)."""
        return self._executor.submit(_render, T_map_base, T_map_optical, quat_xyzw, wheel_angles)

    def close(self, cancel: bool = False) -> None:
        """Stop the workers (dropping queued frames if ``cancel``)."""
        self._executor.shutdown(wait=not cancel, cancel_futures=cancel)
