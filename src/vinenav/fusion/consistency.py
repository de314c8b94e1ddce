"""Innovation consistency and likelihood of a filter run, per measurement part.

For a filter whose noise models are right, each innovation ``ν`` of an m-dimensional
measurement is zero-mean Gaussian with the covariance ``S = H P Hᵀ + R`` the filter computes, so
its NIS ``νᵀ S⁻¹ ν`` follows χ²(m) (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to
Tracking and Navigation*, 2001, §5.4) and the innovations' log-likelihood

    log L = -½ Σ_k (log det S_k + νₖᵀ S_k⁻¹ νₖ + m_k log 2π)

is the likelihood of the noise parameters given the recording (the prediction-error
decomposition; Mehra, "On the identification of variances and adaptive Kalman filtering",
IEEE Trans. Automatic Control 15(2), 1970). :class:`InnovationLog` collects both, per measurement
label (``odom0_twist``, ``imu0_pose``…), as the ``on_innovation`` hook of a
:class:`~vinenav.fusion.localizer.Localizer`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from vinenav.fusion.localizer import InnovationStats
from vinenav.fusion.model import Array

_LOG_2PI = math.log(2.0 * math.pi)


@dataclass
class PartConsistency(InnovationStats):
    """The NIS sums of :class:`~vinenav.fusion.localizer.InnovationStats` for one measurement
    label, and what the likelihood needs besides (constant memory).

    Attributes:
        log_det_sum: ``Σ log det S`` (S in the measurement's units squared).
        size_sum: ``Σ m``, the sizes of the innovations (for the likelihood's constant).
    """

    log_det_sum: float = 0.0
    size_sum: int = 0

    def log_likelihood(self) -> float:
        """``-½ Σ (log det S + NIS + m log 2π)`` of these corrections."""
        return -0.5 * (self.log_det_sum + self.nis_sum + self.size_sum * _LOG_2PI)

    def merge(self, other: PartConsistency) -> None:
        """Add ``other``'s sums to these."""
        for f in fields(self):
            setattr(self, f.name, getattr(self, f.name) + getattr(other, f.name))

    def summary(self) -> dict[str, float]:
        """``n``, ``mean_nis``, ``mean_dof`` (ideal mean), ``in_band_pct``, ``log_likelihood``."""
        return {**super().summary(), "log_likelihood": self.log_likelihood()}


class InnovationLog:
    """Per-label :class:`PartConsistency`; call it with (label, NIS, S) after each correction."""

    def __init__(self) -> None:
        self.parts: dict[str, PartConsistency] = {}

    def __call__(self, label: str, nis: float, S: Array, dof: int | None = None) -> None:
        """Count one correction of ``label``: NIS ``nis``, innovation covariance ``S``, and the
        NIS degrees of freedom ``dof`` (default: S's size; fewer when some components are
        constraints of the filter rather than measurements, as in two_d_mode)."""
        sign, log_det = np.linalg.slogdet(S)
        part = self.parts.get(label)
        if part is None:
            part = self.parts[label] = PartConsistency()
        m = S.shape[0]
        part.add(nis, m if dof is None else dof)
        part.size_sum += m
        part.log_det_sum += float(log_det) if sign > 0 else math.inf

    def log_likelihood(self) -> float:
        """The innovations' log-likelihood over every label (``-inf`` if an S was singular)."""
        total = sum(p.log_likelihood() for p in self.parts.values())
        return total if math.isfinite(total) else -math.inf

    def by_sensor(self) -> dict[str, dict[str, float]]:
        """The summaries with the labels of each sensor merged (``odom0_twist`` → ``odom0``)."""
        merged: dict[str, PartConsistency] = {}
        for label, part in self.parts.items():
            merged.setdefault(label.rsplit("_", 1)[0], PartConsistency()).merge(part)
        return {name: part.summary() for name, part in sorted(merged.items())}

    def by_label(self) -> dict[str, dict[str, float]]:
        """The summary of each measurement label."""
        return {label: part.summary() for label, part in sorted(self.parts.items())}
