"""Unscented Kalman filter over the same model and measurement handling as the EKF.

Sigma points (scaled unscented transform, parameters ``alpha``, ``kappa``, ``beta`` as
robot_localization's ``Ukf``) are drawn from ``x`` and ``P``: ``χ₀ = x``, ``χᵢ = x ± columns of
chol((n + λ) P)`` with ``λ = α²(n + κ) - n``. In the prediction every sigma point goes through
the full non-linear model, as robot_localization's ``projectSigmaPoint`` does. The correction
redraws them from the current ``x``, ``P`` so that the process noise added by the prediction is
part of ``Pzz`` and ``Pxz`` (the additive-noise UKF), and updates ``P -= K S Kᵀ``.

robot_localization 2.7.5 (``ukf.cpp``) differs in two ways, which ``rl_correction`` reproduces:
the first correction after a prediction reuses the propagated sigma points, drawn before ``Q dt``
was added to ``P`` (they are redrawn from the posterior once a correction is accepted), so
``Pzz`` and ``Pxz`` leave the process noise out and the gain is smaller; and it updates
``P -= K Pzz Kᵀ``, without ``R``, so ``P`` shrinks less. On robot_localization's test2.bag this
moves the final position 6 cm away from the EKF's, as robot_localization's own UKF does (the
textbook UKF ends 0.3 mm from the EKF). Only :meth:`predict` and :meth:`correct` differ from
:class:`~vinenav.fusion.filter.FilterBase`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vinenav.filter_params import STATE_SIZE, ControlConfig
from vinenav.fusion import model
from vinenav.fusion.filter import FilterBase, FilterError, FilterSnapshot
from vinenav.fusion.kalman import small_inverse
from vinenav.fusion.model import Array

_ANGLE_COLUMNS = list(model.ANGLES)


def sqrt_psd(A: Array) -> Array:
    """A factor ``L`` with ``L Lᵀ = A`` (Cholesky, else eigenvalues clipped at 0)."""
    try:
        return np.asarray(np.linalg.cholesky(A), dtype=np.float64)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(0.5 * (A + A.T))
        return np.asarray(V * np.sqrt(np.clip(w, 0.0, None)), dtype=np.float64)


class Ukf(FilterBase):
    """Unscented Kalman filter (robot_localization's ``filter_type: ukf``).

    Args:
        alpha, kappa, beta: unscented transform parameters (robot_localization's defaults
            0.001, 0, 2).
        rl_correction: correct as robot_localization 2.7.5 does (see the module docstring).
        Other arguments as :class:`~vinenav.fusion.filter.FilterBase`.
    """

    def __init__(
        self,
        process_noise: Array | None = None,
        initial_covariance: Array | None = None,
        initial_state: Array | None = None,
        dynamic_process_noise: bool = False,
        control: ControlConfig | None = None,
        alpha: float = 0.001,
        kappa: float = 0.0,
        beta: float = 2.0,
        rl_correction: bool = False,
    ) -> None:
        super().__init__(
            process_noise, initial_covariance, initial_state, dynamic_process_noise, control
        )
        n = STATE_SIZE
        lam = alpha * alpha * (n + kappa) - n
        if not (n + lam) > 0.0 or not all(map(math.isfinite, (alpha, kappa, beta))):
            raise FilterError(f"UKF parameters give n + lambda = {n + lam} <= 0")
        self.scale = n + lam
        count = 2 * n + 1
        self.mean_weights = np.full(count, 1.0 / (2.0 * self.scale))
        self.covariance_weights = self.mean_weights.copy()
        self.mean_weights[0] = lam / self.scale
        self.covariance_weights[0] = self.mean_weights[0] + (1.0 - alpha * alpha + beta)
        self.rl_correction = rl_correction
        self._propagated: Array | None = None
        """The sigma points of the last prediction, until a correction is accepted."""

    def sigma_points(self) -> Array:
        """(31, 15) sigma points of the current ``x``, ``P``."""
        L = sqrt_psd(self.scale * self._P)
        return np.vstack((self._x, self._x + L.T, self._x - L.T))

    def predict(self, stamp_s: float, dt: float) -> None:
        """UKF prediction over ``dt`` seconds."""
        # (1) Control: commanded velocities become accelerations in x.
        self._apply_control(stamp_s, dt)
        # (2) Sigma points from x and P, each moved through the model f.
        chi = model.propagate_states(self.sigma_points(), dt)
        # (3) Predicted state: weighted mean of the propagated points (angles unwrapped here).
        x_mean = self.mean_weights @ chi
        # (4) Predicted covariance: weighted outer products of the deviations, + Q dt.
        D = chi - x_mean
        P = (D.T * self.covariance_weights) @ D + self._process_noise(dt)
        self._P = 0.5 * (P + P.T)
        self._x = x_mean
        self._wrap_angles()
        self._propagated = chi if self.rl_correction else None

    @staticmethod
    def _innovation(indices: NDArray[np.intp], z: Array, predicted: Array) -> Array:
        """``ν = z - ẑ`` with roll, pitch and yaw differences wrapped to [-pi, pi]."""
        nu = z - predicted
        for k, i in enumerate(indices.tolist()):
            if i in model.ANGLES:
                nu[k] = model.wrap_angle(float(nu[k]))
        return nu

    def correct(self, indices: NDArray[np.intp], z: Array, R: Array, threshold: float) -> bool:
        """UKF correction for measured states ``indices``."""
        # (1) Sigma points of the current x, P (or, robot_localization's way, those of the last
        # prediction) and their measurements Z = H χ.
        reused = self._propagated is not None
        chi = self.sigma_points() if self._propagated is None else self._propagated
        Z = chi[:, indices]
        z_hat = self.mean_weights @ Z
        # (2) Pzz and the cross-covariance Pxz from the weighted deviations (the angles of reused
        # points are unwrapped, x's were wrapped after the prediction).
        dZ = Z - z_hat
        dX = chi - self._x
        if reused:
            dX[:, _ANGLE_COLUMNS] = np.arctan2(
                np.sin(dX[:, _ANGLE_COLUMNS]), np.cos(dX[:, _ANGLE_COLUMNS])
            )
        weighted = dZ.T * self.covariance_weights
        Pzz = weighted @ dZ
        Pxz = (weighted @ dX).T
        # (3) S = Pzz + R and K = Pxz S⁻¹.
        S = 0.5 * (Pzz + Pzz.T) + R
        S_inv = small_inverse(S)
        # (4) Innovation ν = z - ẑ (angles wrapped) and the Mahalanobis gate.
        nu = self._innovation(indices, z, z_hat)
        self.last_nis = float(nu @ S_inv @ nu)
        self.last_innovation_cov = S
        if not self.passes_gate(nu, S_inv, threshold):
            return False
        K = Pxz @ S_inv
        # (5) x = x + K ν; P = P - K S Kᵀ (robot_localization: P - K Pzz Kᵀ); bound if finite,
        # angles wrapped, by _commit.
        P = self._P - K @ (Pzz if self.rl_correction else S) @ K.T
        self._propagated = None
        return self._commit(self._x + K @ nu, 0.5 * (P + P.T))

    def restore(self, snap: FilterSnapshot) -> None:
        """Return to a snapshot; sigma points are redrawn from it at the next correction."""
        super().restore(snap)
        self._propagated = None
