"""The result of an experiment: every estimate's scores against every reference, typed.

``summary.json`` is :meth:`ExperimentResult.to_json`; :meth:`ExperimentResult.from_json` reads it
back (and refuses another schema version). Its layout, per estimate::

    {"vs_truth": SCORE, "vs_lidar": SCORE, ..., "by_alignment": {"se3": {"vs_truth": SCORE}}}

with ``SCORE = {"ate": STATS, "re": {length: STATS}, "re_pct": {length: STATS}, "n": int}``
(``STATS`` as :meth:`vinenav.evaluation.stats.Statistics.as_dict`: metres, or percent for
``re_pct``). The ``vs_*`` key of a reference is :func:`reference_key`, defined only here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from vinenav.errors import InputError
from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.recording import STAGES

SCHEMA_VERSION = 1
Stats = dict[str, float]
_KEY_OF = {STAGES.lidar("lsq"): "vs_lidar", STAGES.lidar("thesis"): "vs_lidar_thesis"}
_REFERENCE_OF = {key: name for name, key in _KEY_OF.items()}


def reference_key(reference: str) -> str:
    """The ``summary.json`` key of a reference: ``vs_truth``, ``vs_lidar`` (the LiDAR
    least-squares reference), ``vs_lidar_thesis``, ``vs_<name>`` for any other."""
    return _KEY_OF.get(reference, f"vs_{reference}")


def reference_of_key(key: str) -> str:
    """The reference named by a ``vs_*`` key (the inverse of :func:`reference_key`)."""
    return _REFERENCE_OF.get(key, key.removeprefix("vs_"))


@dataclass(frozen=True)
class Score:
    """One estimate against one reference with one alignment.

    Attributes:
        ate: statistics of the absolute translation error, metres.
        re: per sub-trajectory length (metres, as written), relative translation error, metres.
        re_pct: the same in percent of the length.
        n: associated poses.
    """

    ate: Stats
    re: dict[str, Stats]
    re_pct: dict[str, Stats]
    n: int

    @classmethod
    def of(cls, evaluation: EstimateEvaluation) -> Score:
        """The score of an evaluation (its JSON-ready statistics)."""
        full = evaluation.summary()
        return cls(full["ate"], full["re"], full["re_pct"], full["n"])

    def to_json(self) -> dict[str, Any]:
        """The ``SCORE`` block of ``summary.json``."""
        return {"ate": self.ate, "re": self.re, "re_pct": self.re_pct, "n": self.n}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Score:
        """The inverse of :meth:`to_json`."""
        return cls(dict(data["ate"]), dict(data["re"]), dict(data["re_pct"]), int(data["n"]))


@dataclass(frozen=True)
class EstimateScores:
    """An estimate's scores: ``by_alignment[alignment][reference]``."""

    by_alignment: dict[str, dict[str, Score]] = field(default_factory=dict)


@dataclass(frozen=True)
class GnssDegraded:
    """The intervals without an RTK fixed solution and each estimate's worst error inside them.

    Attributes:
        intervals_s: ``[start, end]`` pairs, seconds (recording time).
        seconds: their total length, seconds.
        max_error_m: per estimate, the largest translation error inside them (primary
            alignment, against the truth), metres.
    """

    intervals_s: list[list[float]]
    seconds: float
    max_error_m: dict[str, float]


@dataclass(frozen=True)
class ExperimentResult:
    """What an experiment measured (``summary.json``).

    Attributes:
        experiment: the experiment's name.
        primary_alignment: the alignment the ``vs_*`` blocks use (the others are under
            ``by_alignment``).
        estimates: per estimate (filters, odometries, LiDAR references scored against the
            truth), its scores.
        notes: what was skipped and why.
        gnss_degraded: see :class:`GnssDegraded`; ``None`` when GNSS was fixed throughout, or
            there was no truth or no GNSS.
        reference: what the estimates were scored against: ``truth`` (the simulator's pose),
            ``file`` (a TUM file), ``rtk_gnss`` (RTK-fixed GNSS), ``gnss`` (every fix, a weak
            reference) or ``none`` (no ground truth); the LiDAR references come on top.
        plan: the run's plan (roles, topics, frames, stages) as plain data.
        t_max_diff_s: the association window of every score (s): a pose of an estimate is
            paired with the reference's nearest one when their stamps differ by at most this;
            each score's ``n`` is the number of pairs. ``None`` when not recorded.
    """

    experiment: str
    primary_alignment: str
    estimates: dict[str, EstimateScores]
    notes: list[str] = field(default_factory=list)
    gnss_degraded: GnssDegraded | None = None
    reference: str = STAGES.truth
    plan: dict[str, Any] = field(default_factory=dict)
    t_max_diff_s: float | None = None

    def primary(self, estimate: str, reference: str) -> Score | None:
        """The score of ``estimate`` against ``reference`` with the primary alignment."""
        scores = self.estimates.get(estimate)
        if scores is None:
            return None
        return scores.by_alignment.get(self.primary_alignment, {}).get(reference)

    def ate_rmse(self, estimate: str, reference: str) -> float | None:
        """ATE RMSE (m) of ``estimate`` against ``reference``, primary alignment."""
        score = self.primary(estimate, reference)
        return None if score is None else score.ate["rmse"]

    @staticmethod
    def key_of(reference: str) -> str:
        """:func:`reference_key` (for callers that hold only the result)."""
        return reference_key(reference)

    def references(self) -> list[str]:
        """Every reference some estimate was scored against (primary alignment), truth first."""
        found = {
            ref
            for scores in self.estimates.values()
            for ref in scores.by_alignment.get(self.primary_alignment, {})
        }
        return sorted(found, key=lambda r: (r != STAGES.truth, r))

    def to_json(self) -> dict[str, Any]:
        """``summary.json`` (see the module's docstring)."""
        estimates: dict[str, Any] = {}
        for name, scores in self.estimates.items():
            entry: dict[str, Any] = {}
            for align, by_ref in scores.by_alignment.items():
                blocks = {reference_key(ref): score.to_json() for ref, score in by_ref.items()}
                if align == self.primary_alignment:
                    entry.update(blocks)
                else:
                    entry.setdefault("by_alignment", {})[align] = blocks
            estimates[name] = entry
        out: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "experiment": self.experiment,
            "primary_alignment": self.primary_alignment,
            "reference": self.reference,
            "t_max_diff_s": self.t_max_diff_s,
            "plan": self.plan,
            "estimates": estimates,
            "notes": list(self.notes),
        }
        if self.gnss_degraded is not None:
            degraded = self.gnss_degraded
            out["gnss_degraded"] = {
                "intervals_s": degraded.intervals_s,
                "seconds": degraded.seconds,
                "max_error_m": degraded.max_error_m,
            }
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any], source: str = "summary.json") -> ExperimentResult:
        """The inverse of :meth:`to_json`.

        Raises:
            InputError: another schema version, or a missing or malformed field (naming it).
        """
        version = data.get("schema_version") if isinstance(data, dict) else None
        if version != SCHEMA_VERSION:
            raise InputError(
                f"schema version {version!r}, expected {SCHEMA_VERSION}",
                path=source,
                field="schema_version",
            )
        try:
            primary = str(data["primary_alignment"])
            estimates = {
                name: _estimate_from_json(entry, primary)
                for name, entry in data["estimates"].items()
            }
            degraded = data.get("gnss_degraded")
            return cls(
                experiment=str(data["experiment"]),
                primary_alignment=primary,
                estimates=estimates,
                notes=[str(n) for n in data.get("notes", [])],
                reference=str(data["reference"]),
                plan=dict(data["plan"]),
                t_max_diff_s=None if data.get("t_max_diff_s") is None
                else float(data["t_max_diff_s"]),
                gnss_degraded=None if degraded is None else GnssDegraded(
                    [list(map(float, pair)) for pair in degraded["intervals_s"]],
                    float(degraded["seconds"]),
                    {k: float(v) for k, v in degraded["max_error_m"].items()},
                ),
            )  # fmt: skip
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"malformed result: {exc!r}", path=source) from None


def _estimate_from_json(entry: dict[str, Any], primary: str) -> EstimateScores:
    by_alignment: dict[str, dict[str, Score]] = {}
    for key, block in entry.items():
        if key.startswith("vs_"):
            by_alignment.setdefault(primary, {})[reference_of_key(key)] = Score.from_json(block)
    for align, blocks in entry.get("by_alignment", {}).items():
        by_alignment[align] = {
            reference_of_key(key): Score.from_json(block) for key, block in blocks.items()
        }
    return EstimateScores(by_alignment)
