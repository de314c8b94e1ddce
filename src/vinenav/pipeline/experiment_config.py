"""The experiment YAML: what to run (a scenario or a recording), which filters, how to score.

Example (``configs/experiments/thesis_replica.yaml``)::

    name: thesis_replica
    scenario: {preset: thesis_straight}
    seed: 0
    filters:
      ekf_gps: ../thesis_ekf_gps.yaml
      ekf_vo: ../thesis_ekf_vo.yaml
      ekf_fused: ../fused.yaml
    gnss_params: ../navsat_rtk.yaml   # navsat parameters of the GNSS stage
    robot: ../robots/husky_sim.yaml   # topics by role, mounts, default filters
    re_lengths_m: [0.5, 1.0, 1.5]
    alignments: [posyaw, se3]

``estimates`` are trajectories computed elsewhere, scored beside the filters with the same
references and alignments: ``NAME: {topic: /odometry/filtered}`` (a pose topic of the recording:
what the robot's own robot_localization published), ``NAME: {file: run.tum}`` (a TUM, KITTI or
EuRoC file) or ``NAME: {file: other.bag, topic: /odometry/filtered}`` (a pose topic of another
bag, e.g. what ``vinenav node`` published live). ``--set estimates.NAME.topic=/odom`` adds one.

``robot`` is a robot description (:mod:`vinenav.pipeline.robot_config`; a shipped one by name,
e.g. ``jackal_test2``); without one every role is detected from the recording. ``topics``
overrides single roles (``--set topics.gnss=/fix``; the topic must be in the recording; ``""``: the
robot has no such sensor; ``null``: detect it), ``static_transforms`` (``--static-tf``) add
to and win over the description's. ``seed``, ``duration_s`` and ``camera`` shape a simulation
only: with a ``bag`` the plan notes them as not used. ``filters`` and ``gnss_params`` win over
the description's. ``reference`` is a TUM file to score against when the recording has no truth.
Relative paths are relative to the YAML file. Unknown keys are errors (a typo is never ignored).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from vinenav.errors import InputError, validated
from vinenav.evaluation.alignment import AlignMethod
from vinenav.io.yaml_files import load_yaml, resolve_relative
from vinenav.pipeline.robot_config import CONFIGS_DIR as CONFIGS_DIR  # re-exported
from vinenav.pipeline.robot_config import is_shipped_name
from vinenav.pipeline.static_tf import TransformWords

DEFAULT_EXPERIMENT = CONFIGS_DIR / "experiments" / "thesis_replica.yaml"


class ScenarioRef(BaseModel):
    """A shipped scenario by name, or a scenario YAML file; ``overrides`` are merged on top."""

    model_config = ConfigDict(extra="forbid")
    preset: str | None = None
    path: Path | None = None
    overrides: dict[str, Any] = Field(default_factory=dict)


class RecordedEstimate(BaseModel):
    """A trajectory the experiment scores without computing it: a pose topic of the recording
    (``topic``), a trajectory file (``file``), or a pose topic of another bag (both)."""

    model_config = ConfigDict(extra="forbid")
    file: Path | None = None
    topic: str | None = None

    @field_validator("topic")
    @classmethod
    def _global_name(cls, value: str | None) -> str | None:
        if value is not None and (not value.startswith("/") or len(value.split()) != 1):
            raise ValueError(f"expected a topic name starting with '/', got {value!r}")
        return value

    def describe(self) -> str:
        """Where it comes from, for the plan (``FILE:TOPIC``, ``FILE`` or ``TOPIC``)."""
        return ":".join(str(part) for part in (self.file, self.topic) if part is not None)


class ExperimentConfig(BaseModel):
    """One experiment. Exactly one of ``scenario`` (simulate) and ``bag`` (a user's recording)."""

    model_config = ConfigDict(extra="forbid")
    name: str = "experiment"
    scenario: ScenarioRef | None = None
    bag: Path | None = None
    seed: int = 0
    duration_s: float | None = Field(default=None, gt=0.0)
    camera: bool | None = None
    filters: dict[str, Path] = Field(default_factory=dict)
    gnss_params: Path | None = None
    robot: Path | None = None
    topics: dict[str, str | None] = Field(default_factory=dict)
    static_transforms: list[TransformWords] = Field(default_factory=list)
    reference: Path | None = None
    estimates: dict[str, RecordedEstimate] = Field(default_factory=dict)
    re_lengths_m: list[float] = Field(default_factory=lambda: [0.5, 1.0, 1.5])
    alignments: list[AlignMethod] = Field(
        default_factory=lambda: [AlignMethod.POSYAW, AlignMethod.SE3], min_length=1
    )
    groundtruth_methods: list[str] = Field(default_factory=lambda: ["lsq", "thesis"])
    t_max_diff_s: float = Field(default=0.02, gt=0.0)

    @field_validator("re_lengths_m")
    @classmethod
    def _positive_lengths(cls, value: list[float]) -> list[float]:
        if any(length <= 0.0 for length in value):
            raise ValueError("every RE length must be > 0")
        return value

    @field_validator("estimates")
    @classmethod
    def _estimate_sources(cls, value: dict[str, RecordedEstimate]) -> dict[str, RecordedEstimate]:
        for name, source in value.items():
            if not name.isidentifier():
                raise ValueError(f"estimate name {name!r}: expected letters, digits and _")
            if source.file is None and source.topic is None:
                raise ValueError(f"estimate {name!r}: give a topic, a file, or both")
        return value

    @field_validator("groundtruth_methods")
    @classmethod
    def _known_methods(cls, value: list[str]) -> list[str]:
        unknown = sorted(set(value) - {"lsq", "thesis"})
        if unknown:
            raise ValueError(f"unknown ground-truth method(s) {unknown}; known: lsq, thesis")
        return value


SIMULATION_ONLY = ("seed", "duration_s", "camera")
"""Settings that shape the simulated run and mean nothing for a recording."""


def simulation_only_settings(config: ExperimentConfig) -> list[str]:
    """``key=value`` of each :data:`SIMULATION_ONLY` setting ``config`` gives (other than its
    default), for a note when the experiment runs on a recording."""
    defaults = ExperimentConfig.model_fields
    return [f"{key}={getattr(config, key)}" for key in SIMULATION_ONLY
            if getattr(config, key) != defaults[key].default]  # fmt: skip


def _resolve_robot(base: Path, robot: Path | None) -> Path | None:
    """A robot description path, or a shipped robot's name (a bare word) kept as it is."""
    if robot is None or is_shipped_name(robot):
        return robot
    return resolve_relative(base, robot)


def experiment_from_dict(data: dict[str, Any], source: Path | None = None) -> ExperimentConfig:
    """Validate ``data``; paths are resolved against ``source``'s folder (else the cwd).

    Raises:
        InputError: one line naming the first bad field and what was expected.
    """
    config = validated(ExperimentConfig, data, source)
    if (config.scenario is None) == (config.bag is None):
        raise InputError("give exactly one of 'scenario' and 'bag'", path=source, field="scenario")
    base = source.parent if source is not None else Path.cwd()
    changes: dict[str, Any] = {
        "bag": resolve_relative(base, config.bag),
        "gnss_params": resolve_relative(base, config.gnss_params),
        "robot": _resolve_robot(base, config.robot),
        "reference": resolve_relative(base, config.reference),
        "filters": {name: resolve_relative(base, path) for name, path in config.filters.items()},
        "estimates": {
            name: source.model_copy(update={"file": resolve_relative(base, source.file)})
            for name, source in config.estimates.items()
        },
    }
    if config.scenario is not None and config.scenario.path is not None:
        changes["scenario"] = config.scenario.model_copy(
            update={"path": resolve_relative(base, config.scenario.path)}
        )
    return config.model_copy(update=changes)


def load_experiment(path: Path) -> ExperimentConfig:
    """Read and validate an experiment YAML file."""
    if not path.is_file():
        raise InputError("no such experiment file", path=path)
    data = load_yaml(path, "experiment file")
    if not isinstance(data, dict):
        raise InputError("expected a mapping of experiment settings", path=path)
    return experiment_from_dict(data, path)


def apply_settings(config: ExperimentConfig, settings: dict[str, Any]) -> ExperimentConfig:
    """``config`` with dotted-key overrides (``seed=3``, ``scenario.overrides.duration_s=5``)."""
    data = config.model_dump(mode="json")
    for key, value in settings.items():
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise InputError(f"cannot set a key inside '{part}'", field=key)
            node = child
        node[parts[-1]] = value
    return experiment_from_dict(data)
