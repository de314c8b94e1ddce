"""The thesis' Tables 2 (ATE) and 3 (RE) as data, and the side-by-side rows of the experiment page.

The thesis (NTUA 2021, see ``SPEC.md`` §9) evaluated its two filters, "GPS" (GPS-RTK + wheel
odometry + IMU orientation) and "VO" (visual odometry + wheel odometry + IMU orientation), with
evo against its LiDAR/reflector reference on the real field run: 9 m straight at 0.4 m/s in a
vineyard at Spata, July 2021. All numbers are translation errors in metres, ``std`` being the
population standard deviation. vinenav's counterparts of the two filters are ``ekf_gps`` and
``ekf_vo``.

Rows are grouped by reference and ordered as the page shows them (:func:`ordered_estimates`,
:func:`ordered_references`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.evaluation.result import reference_key
from vinenav.evaluation.stats import Statistics
from vinenav.recording import STAGES

STAT_COLUMNS = ("rmse", "mean", "median", "std", "min", "max")

ESTIMATE_ORDER = ("ekf_gps", "ekf_vo", "ekf_fused", "wheel", "vo", "gnss")
REFERENCE_ORDER = (STAGES.truth, STAGES.lidar("lsq"), STAGES.lidar("thesis"))
FILTER_PREFIX = "ekf_"

THESIS_COUNTERPARTS = {"ekf_gps": "GPS", "ekf_vo": "VO"}
THESIS_NOTE = (
    "The thesis' own numbers (its Tables 2 and 3), measured against the thesis' LiDAR reference "
    "on the real field run (9 m straight at 0.4 m/s, Spata vineyard, July 2021), not on this run."
)


@dataclass(frozen=True)
class StatValues:
    """The six statistics of a table row, metres (``std`` is the population value)."""

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float

    @classmethod
    def of(cls, stats: Statistics) -> StatValues:
        """The six table columns of ``stats``."""
        return cls(stats.rmse, stats.mean, stats.median, stats.std, stats.min, stats.max)

    def columns(self) -> tuple[float, ...]:
        """The values in the order of :data:`STAT_COLUMNS`."""
        return (self.rmse, self.mean, self.median, self.std, self.min, self.max)


THESIS_ATE: dict[str, StatValues] = {
    "GPS": StatValues(1.411699, 1.18604, 1.129886, 0.765639, 0.00831, 2.645071),
    "VO": StatValues(1.390569, 1.160025, 0.907171, 0.766827, 0.005895, 2.931806),
}
"""Table 2 of the thesis: ATE of each filter, metres."""

THESIS_RE: dict[str, dict[str, StatValues]] = {
    "0.5": {
        "GPS": StatValues(0.90823, 0.595154, 0.446935, 0.686056, 0.027145, 3.793027),
        "VO": StatValues(0.835691, 0.553271, 0.423303, 0.626314, 0.010553, 3.44751),
    },
    "1": {
        "GPS": StatValues(1.517633, 0.991048, 0.747935, 1.149363, 0.278803, 4.92492),
        "VO": StatValues(1.504759, 0.898958, 0.671792, 1.206721, 0.100229, 4.770477),
    },
    "1.5": {
        "GPS": StatValues(1.668263, 1.365958, 1.219342, 0.957736, 0.19558, 3.681922),
        "VO": StatValues(1.729689, 1.276643, 1.063465, 1.16705, 0.02933, 4.151513),
    },
}
"""Table 3 of the thesis: RE by sub-trajectory length label (metres), then by filter, metres."""

Metric = Literal["ate", "re"]


REFERENCE_DESCRIPTIONS = {
    STAGES.truth: "the true pose",
    STAGES.lidar("lsq"): "the LiDAR reference (least squares)",
    STAGES.lidar("thesis"): "the LiDAR reference (the thesis' method)",
    "rtk_gnss": "the RTK-fixed GNSS fixes",
    "gnss": "every GNSS fix (a weak reference)",
    "file": "the given reference file",
}


def reference_description(reference: str) -> str:
    """A reference's name for sentences: ``the true pose``, ``the LiDAR reference (…)``."""
    return REFERENCE_DESCRIPTIONS.get(reference, f"the reference {reference}")


def _ordered(names: Iterable[str], order: tuple[str, ...]) -> list[str]:
    unique = set(names)
    known = [n for n in order if n in unique]
    return known + sorted(unique.difference(order))


def ordered_estimates(names: Iterable[str]) -> list[str]:
    """Estimate names in the page's order: :data:`ESTIMATE_ORDER`, then the references evaluated
    as estimates (``lidar_lsq``, ``lidar_thesis``), then any other name alphabetically."""
    return _ordered(names, ESTIMATE_ORDER + REFERENCE_ORDER[1:])


def ordered_references(names: Iterable[str]) -> list[str]:
    """Reference names in the page's order: truth, lidar_lsq, lidar_thesis, then the rest."""
    return _ordered(names, REFERENCE_ORDER)


def is_filter(name: str) -> bool:
    """Whether an estimate name is one of the EKFs (``ekf_gps``, ``ekf_vo``, ``ekf_fused``…)."""
    return name.startswith(FILTER_PREFIX)


@dataclass(frozen=True)
class TableRow:
    """One row of a replicated table.

    Attributes:
        name: the estimate (vinenav rows) or the thesis' filter name (thesis rows).
        values: the six statistics, metres.
        n: number of poses (ATE) or sub-trajectories (RE); ``None`` for the thesis' rows.
        thesis_rmse: for ``ekf_gps``/``ekf_vo`` rows, the RMSE of the thesis' counterpart.
        is_reference: the row evaluates a reference (``lidar_*``) against the truth.
    """

    name: str
    values: StatValues
    n: int | None = None
    thesis_rmse: float | None = None
    is_reference: bool = False


@dataclass(frozen=True)
class RowGroup:
    """The rows of one reference (or the thesis' rows) in a replicated table.

    Attributes:
        key: ``vs_truth``, ``vs_lidar``, ``vs_lidar_thesis``… or ``thesis``.
        reference: the reference's name (``""`` for the thesis group).
        rows: the rows, estimates in page order.
        missing: estimates evaluated against this reference but without this series.
    """

    key: str
    reference: str
    rows: list[TableRow]
    missing: list[str]


def _series_stats(ev: EstimateEvaluation, metric: Metric, length: str) -> Statistics | None:
    if metric == "ate":
        return Statistics.of(ev.ate.trans_m)
    segments = ev.re.get(length)
    return None if segments is None else Statistics.of(segments.trans_m)


def _thesis_stats(name: str, metric: Metric, length: str) -> StatValues | None:
    counterpart = THESIS_COUNTERPARTS.get(name)
    if counterpart is None:
        return None
    table = THESIS_ATE if metric == "ate" else THESIS_RE.get(length, {})
    return table.get(counterpart)


def vinenav_groups(
    evaluations: Mapping[str, Mapping[str, EstimateEvaluation]],
    metric: Metric,
    length: str = "",
    *,
    with_thesis: bool = True,
) -> list[RowGroup]:
    """vinenav's rows of Table 2 (``metric="ate"``) or Table 3 (``"re"`` at ``length``).

    Args:
        evaluations: ``evaluations[reference][estimate]`` for one alignment.
        metric: ``ate`` or ``re``.
        length: the RE length label (``"0.5"``, ``"1"``…); ignored for the ATE.
        with_thesis: fill :attr:`TableRow.thesis_rmse` of the thesis' counterparts.

    Returns:
        One group per reference (page order) that has at least one evaluation.
    """
    groups: list[RowGroup] = []
    for reference in ordered_references(evaluations):
        by_name = evaluations[reference]
        if not by_name:
            continue
        rows: list[TableRow] = []
        missing: list[str] = []
        for name in ordered_estimates(by_name):
            stats = _series_stats(by_name[name], metric, length)
            if stats is None:
                missing.append(name)
                continue
            thesis = _thesis_stats(name, metric, length) if with_thesis else None
            rows.append(
                TableRow(
                    name=name,
                    values=StatValues.of(stats),
                    n=stats.n,
                    thesis_rmse=None if thesis is None else thesis.rmse,
                    is_reference=name in REFERENCE_ORDER,
                )
            )
        groups.append(RowGroup(reference_key(reference), reference, rows, missing))
    return groups


def thesis_group(metric: Metric, length: str = "") -> RowGroup | None:
    """The thesis' own GPS and VO rows of Table 2 (``ate``) or Table 3 (``re`` at ``length``),
    or ``None`` when the thesis has no row for that length."""
    table = THESIS_ATE if metric == "ate" else THESIS_RE.get(length)
    if not table:
        return None
    rows = [TableRow(name=name, values=values) for name, values in table.items()]
    return RowGroup("thesis", "", rows, [])
