"""Extended Kalman filter over the 15-state omnidirectional model (robot_localization's ``Ekf``).

Only :meth:`~Ekf.predict` and :meth:`~Ekf.correct` differ from
:class:`~vinenav.fusion.filter.FilterBase`. The EKF never forms ``H``: its correction works on the
measured rows and columns of ``P`` (see :mod:`.kalman`), and its prediction evaluates the model
and the non-constant Jacobian entries on floats (:func:`.model.predict_state`). Notation as in
:mod:`.filter`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vinenav.fusion import kalman, model
from vinenav.fusion.filter import FilterBase
from vinenav.fusion.model import Array

_ANGLES = model.ANGLES
_ANGLE_SET = frozenset(_ANGLES)
_PI = math.pi


class Ekf(FilterBase):
    """Extended Kalman filter over the omnidirectional model (robot_localization's ``Ekf``)."""

    def _init_workspace(self) -> None:
        # J's constant entries (identity pattern) are set once; predict writes only the others
        # (through the flat view _J_flat).
        self._J = model.new_transfer()
        self._J_flat = self._J.reshape(-1)
        # Per set of measured indices (their bytes): where roll, pitch, yaw are in the measurement.
        self._angle_slots: dict[bytes, tuple[int, ...]] = {}

    def predict(self, stamp_s: float, dt: float) -> None:
        """EKF prediction over ``dt`` seconds."""
        # (1) Control: commanded velocities become accelerations in x.
        if self._control_mask:
            self._apply_control(stamp_s, dt)
        # (2) x = F(x) x and the entries of its Jacobian J that depend on x, dt, on floats.
        x_new, jac = model.predict_state(self._x.tolist(), dt)
        self._J_flat[model.JACOBIAN_ENTRIES] = jac
        J = self._J
        # (3) Angles wrapped (on floats) and the new x bound.
        for i in _ANGLES:
            if not -_PI <= x_new[i] <= _PI:
                x_new[i] = model.wrap_angle(x_new[i])
        self._x = np.array(x_new)
        # (4) P = J P Jᵀ + Q dt. Two dense 15x15 products: at this size numpy's per-call cost
        # dominates, so splitting J into its blocks is slower (and ndarray.dot costs less than
        # the matmul operator on small arrays). J P Jᵀ is symmetric up to rounding; mirroring
        # its upper triangle (one take) makes it exactly so, as the correction relies on.
        M = J.dot(self._P).dot(J.T)
        self._P = M.take(kalman.MIRROR_UPPER) + self._process_noise(dt)

    def correct(self, indices: NDArray[np.intp], z: Array, R: Array, threshold: float) -> bool:
        """EKF correction with the selector ``H`` of ``indices`` (Joseph-form covariance)."""
        P = self._P
        # (1) H P is the measured rows of P (Hp), H P Hᵀ their measured columns: S = H P Hᵀ + R.
        Hp = P.take(indices, 0)
        S = Hp.take(indices, 1) + R
        # (2) Innovation ν = z - H x, with the roll/pitch/yaw differences wrapped.
        nu = (z - self._x.take(indices)).tolist()
        key = indices.tobytes()
        slots = self._angle_slots.get(key)
        if slots is None:
            slots = tuple(k for k, i in enumerate(indices.tolist()) if i in _ANGLE_SET)
            self._angle_slots[key] = slots
        for k in slots:
            nu[k] = model.wrap_angle(nu[k])
        # (3) S⁻¹ (on floats when small) and the Mahalanobis gate νᵀ S⁻¹ ν < threshold².
        # The normalised innovation squared νᵀ S⁻¹ ν is kept as a consistency diagnostic (NIS),
        # S for the innovation likelihood.
        self.last_innovation_cov = S
        small = kalman.inverse_spd(S.tolist()) if len(nu) <= kalman.SMALL else None
        if small is not None:
            self.last_nis = kalman.mahalanobis2(nu, small)
            S_inv = np.array(small)
        else:
            S_inv = kalman.inverse_lapack(S)
            self.last_nis = float(np.array(nu) @ S_inv @ np.array(nu))
        if threshold != math.inf and not self.last_nis < threshold * threshold:
            return False
        # (4) Kᵀ = (P Hᵀ S⁻¹)ᵀ = S⁻ᵀ H P (P symmetric): K is never formed, only its transpose.
        Kt = S_inv.T.dot(Hp)
        # (5) x = x + K ν (angles wrapped by _commit); the Joseph form
        # P = (I - K H) P (I - K H)ᵀ + K R Kᵀ from Hp, S and Kᵀ only.
        x_new = self._x + Kt.T.dot(nu)
        return self._commit(x_new, kalman.joseph_selector_update(P, Hp, S, Kt))
