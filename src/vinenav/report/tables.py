"""Error tables of a report: per-pose and per-pair CSV files, and summary rows for the HTML page.

Every file of the report is written atomically (:func:`vinenav.output_files.write_bytes`): a
reader sees either the previous version or the complete new one, never a half-written file.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.evaluation.pairs import DeltaUnit
from vinenav.evaluation.stats import Statistics
from vinenav.names import unique_names
from vinenav.output_files import write_bytes

Array = NDArray[np.float64]
Metric = Literal["ate", "rpe", "re"]

ATE_COLUMNS = ("stamp_s", "distance_m", "trans_m", "rot_deg")
RPE_COLUMNS = ("i", "j", "stamp_i_s", "stamp_j_s", "trans_m", "rot_deg")
RE_COLUMNS = ("i", "j", "stamp_i_s", "stamp_j_s", "trans_m", "trans_pct", "yaw_deg")

UNIT_NAMES = {
    DeltaUnit.FRAMES: "frames",
    DeltaUnit.METRES: "m",
    DeltaUnit.RADIANS: "rad",
    DeltaUnit.DEGREES: "deg",
}

_MAX_STEM = 80
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_RESERVED = frozenset(
    ["CON", "PRN", "AUX", "NUL"] + [f"{p}{d}" for p in ("COM", "LPT") for d in range(1, 10)]
)


def safe_stem(name: str) -> str:
    """A filesystem-safe file stem for an estimate name: ``[A-Za-z0-9._-]``, no leading dot.

    Runs of other characters (separators, spaces, markup) become one ``_``; an empty result
    becomes ``estimate``; Windows device names get a leading ``_``.
    """
    stem = _UNSAFE.sub("_", name).strip("._-")[:_MAX_STEM].rstrip("._-") or "estimate"
    return f"_{stem}" if stem.split(".")[0].upper() in _RESERVED else stem


@dataclass(frozen=True)
class CsvFile:
    """One error CSV of one estimate.

    Attributes:
        metric: ``ate``, ``rpe`` or ``re``.
        key: the delta or length label (``""`` for ATE).
        description: for people, e.g. ``RPE Δ 0.5 m``.
        filename: file name inside the report folder.
    """

    metric: Metric
    key: str
    description: str
    filename: str


def csv_files(evaluations: Sequence[EstimateEvaluation]) -> list[list[CsvFile]]:
    """The CSV files :func:`write_error_csvs` writes, per estimate (same order as the input)."""
    plan: list[list[CsvFile]] = []
    for stem, ev in zip(
        unique_names(safe_stem(ev.name) for ev in evaluations), evaluations, strict=True
    ):
        files = [CsvFile("ate", "", "ATE", f"{stem}_ate.csv")]
        for key, rel in ev.rpe.items():
            unit = UNIT_NAMES[rel.unit]
            name = f"{stem}_rpe_{_UNSAFE.sub('', key)}.csv"
            files.append(CsvFile("rpe", key, f"RPE Δ {key} {unit}", name))
        for key in ev.re:
            name = f"{stem}_re_{_UNSAFE.sub('', key)}m.csv"
            files.append(CsvFile("re", key, f"RE {key} m", name))
        plan.append(files)
    return plan


def _fmt(value: float) -> str:
    """Shortest text that reads back as exactly ``value``."""
    return repr(float(value))


def _stamp_columns(stamps_s: Array | None, indices: NDArray[np.intp]) -> list[str]:
    if stamps_s is None:
        return [""] * indices.size
    return [_fmt(s) for s in stamps_s[indices]]


def _csv_bytes(header: Sequence[str], columns: Sequence[Sequence[str]]) -> bytes:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(zip(*columns, strict=True))
    return buffer.getvalue().encode("utf-8")


def _ate_csv(ev: EstimateEvaluation) -> bytes:
    ate = ev.ate
    n = ate.trans_m.size
    stamps = _stamp_columns(ate.stamps_s, np.arange(n, dtype=np.intp))
    return _csv_bytes(
        ATE_COLUMNS,
        [
            stamps,
            [_fmt(d) for d in ate.distances_m],
            [_fmt(t) for t in ate.trans_m],
            [_fmt(r) for r in np.rad2deg(ate.rot_rad)],
        ],
    )


def _pair_columns(ev: EstimateEvaluation, pairs: NDArray[np.intp]) -> list[list[str]]:
    return [
        [str(int(i)) for i in pairs[:, 0]],
        [str(int(j)) for j in pairs[:, 1]],
        _stamp_columns(ev.ref.stamps_s, pairs[:, 0]),
        _stamp_columns(ev.ref.stamps_s, pairs[:, 1]),
    ]


def _rpe_csv(ev: EstimateEvaluation, key: str) -> bytes:
    rel = ev.rpe[key]
    return _csv_bytes(
        RPE_COLUMNS,
        [
            *_pair_columns(ev, rel.pairs),
            [_fmt(t) for t in rel.trans_m],
            [_fmt(r) for r in np.rad2deg(rel.rot_rad)],
        ],
    )


def _re_csv(ev: EstimateEvaluation, key: str) -> bytes:
    seg = ev.re[key]
    return _csv_bytes(
        RE_COLUMNS,
        [
            *_pair_columns(ev, seg.pairs),
            [_fmt(t) for t in seg.trans_m],
            [_fmt(p) for p in seg.trans_pct],
            [_fmt(y) for y in np.rad2deg(seg.yaw_rad)],
        ],
    )


def write_error_csvs(evaluations: Sequence[EstimateEvaluation], out_dir: Path) -> list[Path]:
    """Write the per-pose ATE and per-pair RPE and RE errors of every estimate as CSV files.

    Per estimate (``<name>`` made filesystem-safe and unique, see :func:`csv_files`):

    - ``<name>_ate.csv``: ``stamp_s, distance_m, trans_m, rot_deg`` per associated pose
      (stamp empty without stamps; distance along the associated reference, metres);
    - ``<name>_rpe_<delta>.csv``: ``i, j, stamp_i_s, stamp_j_s, trans_m, rot_deg`` per pair;
    - ``<name>_re_<length>m.csv``: ``i, j, stamp_i_s, stamp_j_s, trans_m, trans_pct, yaw_deg``.

    Indices refer to the associated poses; floats are written with full precision.

    Args:
        evaluations: the evaluated estimates.
        out_dir: the report folder (created if missing).

    Returns:
        The written files, in the order of :func:`csv_files`.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for ev, files in zip(evaluations, csv_files(evaluations), strict=True):
        for file in files:
            if file.metric == "ate":
                data = _ate_csv(ev)
            elif file.metric == "rpe":
                data = _rpe_csv(ev, file.key)
            else:
                data = _re_csv(ev, file.key)
            written.append(write_bytes(out_dir / file.filename, data))
    return written


@dataclass(frozen=True)
class StatsRow:
    """Summary statistics of one error series of one estimate (one table row).

    Attributes:
        metric: ``ate``, ``rpe`` or ``re``.
        key: the RPE delta or RE length label (``""`` for ATE).
        index: the estimate's position in the evaluations.
        estimate: the estimate's name.
        trans_m: statistics of the translation error, metres.
        angle_deg: of the rotation angle (ATE, RPE) or absolute heading error (RE), degrees.
        trans_pct: RE only: of the translation error as a percentage of the length.
    """

    metric: Metric
    key: str
    index: int
    estimate: str
    trans_m: Statistics
    angle_deg: Statistics
    trans_pct: Statistics | None = None


def sorted_labels(keys: Iterable[str]) -> list[str]:
    """Delta or length labels, unique, in increasing numeric order."""
    return sorted(set(keys), key=float)


def stats_rows(evaluations: Sequence[EstimateEvaluation]) -> list[StatsRow]:
    """Table rows: ATE per estimate, then per RPE delta and per RE length, each per estimate.

    Deltas and lengths are in increasing order; an estimate without a given delta or length has
    no row for it (its evaluation notes say why).
    """
    rows = [
        StatsRow(
            "ate",
            "",
            k,
            ev.name,
            Statistics.of(ev.ate.trans_m),
            Statistics.of(np.rad2deg(ev.ate.rot_rad)),
        )
        for k, ev in enumerate(evaluations)
    ]
    for key in sorted_labels(k for ev in evaluations for k in ev.rpe):
        rows += [
            StatsRow(
                "rpe",
                key,
                k,
                ev.name,
                Statistics.of(ev.rpe[key].trans_m),
                Statistics.of(np.rad2deg(ev.rpe[key].rot_rad)),
            )
            for k, ev in enumerate(evaluations)
            if key in ev.rpe
        ]
    for key in sorted_labels(k for ev in evaluations for k in ev.re):
        rows += [
            StatsRow(
                "re",
                key,
                k,
                ev.name,
                Statistics.of(ev.re[key].trans_m),
                Statistics.of(np.rad2deg(ev.re[key].yaw_rad)),
                Statistics.of(ev.re[key].trans_pct),
            )
            for k, ev in enumerate(evaluations)
            if key in ev.re
        ]
    return rows
