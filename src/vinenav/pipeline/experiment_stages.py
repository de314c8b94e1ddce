"""The stages of an experiment run as planned: front-ends, filters, LiDAR references.

Each stage runs through the stage cache (:mod:`.stage_cache`), keyed by everything it depends on
(its parameter files, topics and transforms, and the keys of its input stages). A stage the plan
skips is noted with the plan's reason; one that fails on the recording's content (every fix
unusable…) is noted with the error.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from vinenav.errors import VinenavError
from vinenav.output_files import write_json
from vinenav.pipeline.experiment_config import ExperimentConfig
from vinenav.pipeline.experiment_setup import Setup, landmarks_path
from vinenav.pipeline.recording_plan import PlannedStage, RecordingPlan
from vinenav.pipeline.stage_cache import StageCache, file_fingerprint
from vinenav.pipeline.stage_files import FILTER_COUNTS, FILTERED, REFERENCE, VO_FRAMES
from vinenav.recording import STAGES
from vinenav.types import StaticTransform

StageCallback = Callable[[str, str, float], None]
"""``on_stage(stage, status, seconds)``; status is running, done, cached or skipped."""
Outcome = TypeVar("Outcome", bound="Interruptible")
FRONT_END_FILES = {STAGES.wheel: "wheel.tum", STAGES.gnss: "gnss.tum", STAGES.vo: "vo.tum"}
"""The TUM file each front-end stage leaves in its folder."""


class Interruptible(Protocol):
    """An outcome that says whether the run was cut short by Ctrl-C or SIGTERM."""

    @property
    def interrupted(self) -> bool:
        """True when the outputs hold only what was computed before the interrupt."""


def completed(outcome: Outcome) -> Outcome:
    """``outcome``, unless its stage was interrupted: then the interrupt goes on, so that the
    stage cache keeps nothing (a shortened stage must never pass for the whole one)."""
    if outcome.interrupted:
        raise KeyboardInterrupt
    return outcome


class StageRunner:
    """Shared state of one experiment run: cache, stage bookkeeping, notes, outputs so far."""

    def __init__(
        self, config: ExperimentConfig, cache: StageCache, on_stage: StageCallback | None
    ) -> None:
        self.config = config
        self.cache = cache
        self.on_stage = on_stage or (lambda _s, _st, _t: None)
        self.seconds: dict[str, float] = {}
        self.notes: list[str] = []
        self.keys: dict[str, str] = {}
        self.folders: dict[str, Path] = {}

    def stage(
        self, name: str, params: dict[str, Any], inputs: list[str], produce: Callable[[Path], None]
    ) -> Path:
        """Run (or fetch) one stage and record its timing."""
        self.on_stage(name, "running", 0.0)
        start = time.perf_counter()
        result = self.cache.run(name, params, [self.keys.get(i, i) for i in inputs], produce)
        elapsed = time.perf_counter() - start
        self.seconds[name] = elapsed
        self.keys[name] = result.key
        self.folders[name] = result.folder
        self.on_stage(name, "cached" if result.cached else "done", elapsed)
        return result.folder

    def skip(self, name: str, why: str) -> None:
        """Record that a stage could not run."""
        self.notes.append(f"{name} skipped: {why}")
        self.on_stage(name, "skipped", 0.0)

    def planned(self, plan: RecordingPlan, name: str) -> PlannedStage | None:
        """The stage ``name`` if the plan runs it; a planned stage that does not run is noted
        as skipped with the plan's reason (``None`` for both)."""
        stage = plan.planned(name)
        if stage is not None and not stage.runs:
            self.skip(name, stage.reason)
            return None
        return stage

    def attempt(
        self, name: str, params: dict[str, Any], inputs: list[str], produce: Callable[[Path], None]
    ) -> Path | None:
        """:meth:`stage`, noting a stage that fails on the recording's content as skipped."""
        try:
            return self.stage(name, params, inputs, produce)
        except VinenavError as exc:
            self.skip(name, str(exc))
            return None


def _text(path: Path | None) -> str | None:
    return None if path is None else path.read_text(encoding="utf-8")


def transforms_key(transforms: list[StaticTransform]) -> list[list[Any]]:
    """The transforms as plain data for a stage key."""
    return [[t.parent_frame, t.child_frame, t.translation_xyz.tolist(), t.quat_xyzw.tolist()]
            for t in transforms]  # fmt: skip


def run_front_ends(
    run: StageRunner,
    bag: Path,
    plan: RecordingPlan,
    setup: Setup,
    given: list[StaticTransform],
) -> dict[str, Path]:
    """The wheel, GNSS and visual odometry stages the plan runs (their folders, by name)."""
    from vinenav.pipeline.frontends import (
        GnssRequest,
        WheelOdomRequest,
        run_gnss,
        run_wheel_odometry,
    )
    from vinenav.pipeline.vo import VoRequest, VoTopics, run_vo

    robot = setup.robot
    out: dict[str, Path] = {}
    for name in FRONT_END_FILES:
        stage = run.planned(plan, name)
        if stage is None or stage.note:  # a note: the recording's own odometry, used as is
            continue
        if stage.name == STAGES.wheel:
            topic = stage.inputs[0]
            params: dict[str, Any] = {"params": _text(robot.wheel_params), "topic": topic}

            def produce_wheel(folder: Path, topic: str = topic) -> None:
                completed(run_wheel_odometry(WheelOdomRequest(
                    bag=bag, out_bag=folder / "bag", tum_path=folder / "wheel.tum",
                    config_path=robot.wheel_params, joint_topic=topic)))  # fmt: skip

            folder = run.attempt(stage.name, params, ["recording"], produce_wheel)
        elif stage.name == STAGES.gnss:
            fix, imu = stage.inputs[0], plan.topic("imu") or ""
            params = {"params": _text(setup.gnss_params), "fix": fix, "imu": imu,
                      "datum": robot.gnss.datum, "transforms": transforms_key(given)}  # fmt: skip

            def produce_gnss(folder: Path, fix: str = fix, imu: str = imu) -> None:
                completed(run_gnss(GnssRequest(
                    source=bag, params_path=setup.gnss_params, datum=robot.gnss.datum,
                    out_bag=folder / "bag", tum_path=folder / "gnss.tum", fix_topic=fix,
                    imu_topic=imu, static_transforms=tuple(given))))  # fmt: skip

            folder = run.attempt(stage.name, params, ["recording"], produce_gnss)
        else:
            colour, depth, info = stage.inputs
            topics = VoTopics(colour=colour, depth=depth, camera_info=info)
            params = {"topics": [colour, depth, info], "transforms": transforms_key(given),
                      "camera": robot.camera.model_dump(mode="json")}  # fmt: skip

            def produce_vo(folder: Path, topics: VoTopics = topics) -> None:
                outcome = completed(run_vo(VoRequest(
                    input_path=bag, out_bag=folder / "bag", tum_path=folder / "vo.tum",
                    topics=topics, static_transforms=tuple(given),
                    camera=robot.camera.intrinsics,
                    distortion=tuple(robot.camera.distortion))))  # fmt: skip
                frames = np.array(
                    [[r.stamp_s, r.n_inliers, r.status.value == "lost"] for r in outcome.results],
                    dtype=np.float64,
                ).reshape(-1, 3)
                np.savetxt(folder / VO_FRAMES, frames, delimiter=",",
                           header="stamp_s,inliers,lost", comments="")  # fmt: skip

            folder = run.attempt(stage.name, params, ["recording"], produce_vo)
        if folder is not None:
            out[stage.name] = folder
    return out


def run_filters(
    run: StageRunner,
    bag: Path,
    plan: RecordingPlan,
    setup: Setup,
    odometry: dict[str, Path],
    given: list[StaticTransform],
) -> dict[str, Path]:
    """The filter stages the plan runs, over the recording and the front-ends' bags."""
    from vinenav.pipeline.fuse import FuseRequest, run_fuse

    bags = [bag, *(folder / "bag" for folder in odometry.values())]
    remap = plan.remap()
    out: dict[str, Path] = {}
    for name, params_path in (setup.filters or {}).items():
        stage = run.planned(plan, name)
        if stage is None:
            continue

        def produce(folder: Path, params_path: Path = params_path) -> None:
            request = FuseRequest(bag_paths=bags, params_path=params_path,
                                  tum_path=folder / FILTERED, remap=remap,
                                  static_transforms=tuple(given))  # fmt: skip
            outcome = completed(run_fuse(request))
            counts = {"counts": outcome.counts, "innovations": outcome.innovations,
                      "warnings": outcome.warnings}  # fmt: skip
            write_json(folder / FILTER_COUNTS, counts)

        params = {"params": _text(params_path), "remap": [list(p) for p in remap],
                  "transforms": transforms_key(given)}  # fmt: skip
        folder = run.attempt(name, params, ["recording", *odometry], produce)
        if folder is not None:
            out[name] = folder
    return out


def run_lidar(
    run: StageRunner, bag: Path, plan: RecordingPlan, setup: Setup, given: list[StaticTransform]
) -> dict[str, Path]:
    """The LiDAR reference stages the plan runs."""
    from vinenav.pipeline.groundtruth import GroundTruthMethod, GroundTruthRequest, run_groundtruth

    robot = setup.robot
    landmarks = landmarks_path(robot, bag)
    out: dict[str, Path] = {}
    for method in run.config.groundtruth_methods:
        name = STAGES.lidar(method)
        stage = run.planned(plan, name)
        if stage is None:
            continue
        scan = stage.inputs[0]

        def produce(folder: Path, method: str = method, scan: str = scan) -> None:
            run_groundtruth(GroundTruthRequest(
                bag=bag, method=GroundTruthMethod(method), tum_path=folder / REFERENCE,
                landmarks_path=landmarks, scan_topic=scan, base_frame=robot.base_frame,
                gnss_topic=plan.topic("gnss") or "", static_transforms=tuple(given),
                joint_states_topic=plan.topic("joint_states") or "",
            ))  # fmt: skip

        params: dict[str, Any] = {"method": method, "scan": scan,
                                  "transforms": transforms_key(given)}  # fmt: skip
        if robot.landmarks is not None:
            params["landmarks"] = file_fingerprint(robot.landmarks)
        folder = run.attempt(name, params, ["recording"], produce)
        if folder is not None:
            out[name] = folder
    return out
