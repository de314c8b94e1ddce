"""The experiment page's short conclusion, computed from the numbers (nothing is hard-coded).

Each sentence states one comparison read from the evaluations of the primary alignment:

1. which filter (``ekf_*``) has the lowest ATE RMSE against the true pose (or, without one, the
   run's reference: a file, the RTK fixes, else the first LiDAR reference), and by how much it
   beats the next one;
2. whether the filters that fuse GNSS meet the RTK-level bound (:data:`RTK_LEVEL_BOUND_M` ATE
   RMSE);
3. how the visual odometry drifts: the mean RE translation error in % of the sub-trajectory
   length, at each RE length;
4. how the LiDAR references themselves compare with that reference (when the run has them);
5. how the GPS and VO filters compare with the thesis' metre-level errors (thesis replica only).

When a part is absent the sentence says so. Errors are translation errors in metres.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from vinenav.evaluation.evaluate import EstimateEvaluation
from vinenav.evaluation.stats import Statistics
from vinenav.recording import STAGES
from vinenav.report.experiment_data import ExperimentReportData
from vinenav.report.thesis_tables import (
    THESIS_ATE,
    THESIS_COUNTERPARTS,
    is_filter,
    ordered_estimates,
    ordered_references,
    reference_description,
)

RTK_LEVEL_BOUND_M = 0.05
"""ATE RMSE (m) a GPS-RTK filter should reach: RTK fixes are good to ≈ 2 cm (SPEC §3)."""

Evaluations = Mapping[str, EstimateEvaluation]


def _m(value: float) -> str:
    """A length for a sentence: three significant digits and the unit."""
    return f"{value:.3g} m"


def _rmse(ev: EstimateEvaluation) -> float:
    return Statistics.of(ev.ate.trans_m).rmse


def _primary(data: ExperimentReportData) -> dict[str, Evaluations]:
    """``{reference: {estimate: evaluation}}`` of the primary alignment, non-empty only."""
    found: dict[str, Evaluations] = {}
    for reference in ordered_references(data.evaluations):
        evs = data.evaluations[reference].get(data.primary_alignment, {})
        if evs:
            found[reference] = evs
    return found


def _main_reference(primary: Mapping[str, Evaluations], planned: str) -> str | None:
    """The truth when evaluated against, else the run's own reference (``planned``: a file,
    the RTK fixes…), else the first reference in page order."""
    for name in (STAGES.truth, planned):
        if name in primary:
            return name
    return next(iter(primary), None)


def _versus(reference: str) -> str:
    """``against the true pose``, with a remark when the truth is absent."""
    text = f"against {reference_description(reference)}"
    return text if reference == STAGES.truth else f"{text} (this run has no true pose)"


def most_accurate_filter(evaluations: Evaluations) -> tuple[str, float] | None:
    """The filter (``ekf_*``) with the lowest ATE RMSE and that RMSE (m); ``None`` without one.

    Ties go to the first filter in page order (ekf_gps, ekf_vo, ekf_fused, others).
    """
    filters = [name for name in ordered_estimates(evaluations) if is_filter(name)]
    if not filters:
        return None
    rmses = [_rmse(evaluations[name]) for name in filters]
    best = int(np.argmin(rmses))
    return filters[best], rmses[best]


def _best_filter_sentence(evs: Evaluations, reference: str) -> str:
    best = most_accurate_filter(evs)
    if best is None:
        return f"No filter was evaluated {_versus(reference)}."
    name, rmse = best
    others = sorted(
        (_rmse(evs[n]), n) for n in ordered_estimates(evs) if is_filter(n) and n != name
    )
    if not others:
        return (
            f"{name} is the only filter evaluated; its ATE RMSE {_versus(reference)} is {_m(rmse)}."
        )
    runner_rmse, runner = others[0]
    if runner_rmse - rmse < 0.0005:
        return (
            f"{name} and {runner} are equally accurate {_versus(reference)}: ATE RMSE "
            f"{_m(rmse)} and {_m(runner_rmse)}."
        )
    less = 100.0 * (runner_rmse - rmse) / runner_rmse
    return (
        f"{name} is the most accurate filter {_versus(reference)}: ATE RMSE {_m(rmse)} against "
        f"{_m(runner_rmse)} for the next best, {runner} ({_m(runner_rmse - rmse)} or "
        f"{less:.0f} % less)."
    )


def _rtk_sentence(evs: Evaluations, reference: str, gnss_filters: tuple[str, ...]) -> str:
    bound = _m(RTK_LEVEL_BOUND_M)
    names = [name for name in ordered_estimates(evs) if name in gnss_filters]
    if not names:
        fusing = "was evaluated" if gnss_filters else "ran"
        return (
            f"No filter that fuses GNSS {fusing} in this run, so the RTK-level bound of {bound} "
            "is not checked."
        )
    rmses = [_rmse(evs[name]) for name in names]
    verdicts = ["meets" if r <= RTK_LEVEL_BOUND_M else "does not meet" for r in rmses]
    if len(names) == 1:
        return (
            f"The filter that fuses GNSS, {names[0]}, {verdicts[0]} the RTK-level bound of "
            f"{bound} ATE RMSE {_versus(reference)}: {_m(rmses[0])}."
        )
    parts = [f"{n} {v} it ({_m(r)})" for n, v, r in zip(names, verdicts, rmses, strict=True)]
    return (
        f"Of the filters that fuse GNSS, against the RTK-level bound of {bound} ATE RMSE "
        f"{_versus(reference)}: {'; '.join(parts)}."
    )


def _drift_sentence(evs: Evaluations, reference: str) -> str:
    name = next((n for n in ("vo", "ekf_vo") if n in evs), None)
    if name is None:
        return (
            "There is no visual odometry (vo or ekf_vo) in this run, so its drift is not measured."
        )
    segments = evs[name].re
    if not segments:
        return f"The path is too short for any RE length, so the drift of {name} is not measured."
    lengths = sorted(segments, key=float)
    pct = {key: float(np.mean(segments[key].trans_pct)) for key in lengths}
    longest = lengths[-1]
    shorter = "; ".join(f"{pct[key]:.1f} % over {key} m" for key in lengths[:-1])
    rest = f"; {shorter}" if shorter else ""
    what = "the visual odometry" if name == "vo" else "the VO filter"
    return (
        f"{what.capitalize()} ({name}) drifts by {pct[longest]:.1f} % of the distance travelled "
        f"over {longest} m sub-trajectories (mean RE {_versus(reference)}{rest})."
    )


def _lidar_sentence(primary: Mapping[str, Evaluations], reference: str) -> str | None:
    """How the LiDAR references compare with ``reference`` (the truth, a file, the RTK fixes);
    ``None`` when the run has no LiDAR reference at all."""
    names = (STAGES.lidar("lsq"), STAGES.lidar("thesis"))
    present = {n for evs in primary.values() for n in evs} | set(primary)
    if not present.intersection(names):
        return None
    if STAGES.is_lidar(reference):
        return "Without a true pose, the accuracy of the LiDAR reference itself is not measured."
    evs = primary[reference]
    lidar = [n for n in names if n in evs]
    against = reference_description(reference)
    if not lidar:
        return f"No LiDAR reference was compared with {against}."
    values = " and ".join(f"{_m(_rmse(evs[n]))} ({n})" for n in lidar)
    sentence = f"Against {against}, the LiDAR reference itself has an ATE RMSE of {values}"
    if len(lidar) == 2:
        lsq, thesis = (_rmse(evs[n]) for n in lidar)
        closer = STAGES.lidar("lsq") if lsq <= thesis else STAGES.lidar("thesis")
        sentence += f", {closer} being the closer of the two by {_m(abs(thesis - lsq))}"
    return sentence + "."


def _factor(mine: float, theirs: float) -> str:
    """``9.7 times smaller`` / ``1.2 times larger``: ``mine`` relative to ``theirs`` (> 0)."""
    if mine <= 0.0:
        return "no error at all"
    if mine < theirs:
        return f"{theirs / mine:.2g} times smaller"
    return f"{mine / theirs:.2g} times larger"


def _thesis_sentence(primary: Mapping[str, Evaluations]) -> str | None:
    reference = next(
        (r for r in (STAGES.lidar("thesis"), STAGES.lidar("lsq"), STAGES.truth) if r in primary),
        None,
    )
    if reference is None:
        return None
    evs = primary[reference]
    names = [name for name in THESIS_COUNTERPARTS if name in evs]
    if not names:
        return None
    mine = [_rmse(evs[name]) for name in names]
    theirs = [THESIS_ATE[THESIS_COUNTERPARTS[name]].rmse for name in names]
    factors = [_factor(m, t) for m, t in zip(mine, theirs, strict=True)]
    verb = "reaches" if len(names) == 1 else "reach"
    return (
        f"Against {reference_description(reference)}, {' and '.join(names)} {verb} an ATE RMSE "
        f"of {' and '.join(_m(m) for m in mine)}, against the thesis' "
        f"{' and '.join(_m(t) for t in theirs)} on its real field run "
        f"({', '.join(factors)})."
    )


def _no_truth_sentences(primary: Mapping[str, Evaluations]) -> list[str]:
    """Without ground truth: say so, then how far the estimates are from the base filter."""
    sentences = ["This recording has no ground truth (no true pose, GNSS or reference file), so "
                 "nothing in this report measures accuracy."]  # fmt: skip
    base = next((r for r in primary if not r.startswith(STAGES.lidar_prefix)), None)
    if base is None:
        return sentences
    others = sorted((_rmse(ev), name) for name, ev in primary[base].items() if name != base)
    if others:
        parts = ", ".join(f"{name} {_m(rmse)}" for rmse, name in others)
        sentences.append(
            f"The estimates differ from {base} by (RMSE of the difference, after alignment): "
            f"{parts}; a difference is not an error, only the spread between the filters."
        )
    return sentences


def conclusion_sentences(data: ExperimentReportData) -> list[str]:
    """The conclusion: three to five plain-language sentences computed from ``data``.

    Uses the evaluations of ``data.primary_alignment``; the thesis comparison only when
    ``data.thesis_tables`` is set.
    """
    primary = _primary(data)
    reference = _main_reference(primary, data.reference_name or data.reference)
    if data.reference == "none":
        return _no_truth_sentences(primary)
    if reference is None:
        return [
            "No estimate could be evaluated against any reference, so there is nothing to "
            "conclude from this run."
        ]
    evs = primary[reference]
    sentences = [
        _best_filter_sentence(evs, reference),
        _rtk_sentence(evs, reference, data.gnss_filters),
        _drift_sentence(evs, reference),
    ]
    lidar = _lidar_sentence(primary, reference)
    if lidar is not None:
        sentences.append(lidar)
    thesis = _thesis_sentence(primary) if data.thesis_tables else None
    if thesis is not None:
        sentences.append(thesis)
    return sentences
