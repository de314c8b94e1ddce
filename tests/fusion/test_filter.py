"""The filter core: initialisation, gating, bad inputs, time order, a textbook Kalman filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.fusion.helpers import meas
from vinenav.filter_params import ControlConfig
from vinenav.fusion import model
from vinenav.fusion.ekf import Ekf
from vinenav.fusion.filter import (
    FUSED,
    INITIALIZED,
    REJECTED,
    SKIPPED,
    FilterError,
    Measurement,
)
from vinenav.fusion.ukf import Ukf

FILTERS = [Ekf, Ukf]


@pytest.mark.parametrize("cls", FILTERS)
def test_first_measurement_initialises_measured_states(cls):
    flt = cls(initial_covariance=np.full(15, 1.0))
    assert (
        flt.process_measurement(meas(1.0, [2.0, 0.3], [0.5, 0.1], [model.X, model.YAW]))
        == INITIALIZED
    )
    x, P = flt.state, flt.covariance
    assert x[model.X] == 2.0 and x[model.YAW] == 0.3 and x[model.Y] == 0.0
    assert P[0, 0] == 0.5 and P[5, 5] == 0.1 and P[1, 1] == 1.0
    assert flt.last_time_s == 1.0


@pytest.mark.parametrize("cls", FILTERS)
def test_gate_rejects_10_sigma_and_accepts_1_sigma(cls):
    flt = cls(initial_covariance=np.full(15, 1.0))
    flt.process_measurement(meas(0.0, [0.0], [1.0], [model.X]))
    P = flt.covariance
    R = 1.0
    sigma = math.sqrt(P[0, 0] + R)
    before = flt.state
    assert (
        flt.process_measurement(meas(0.0, [10 * sigma], [R], [model.X], threshold=3.0)) == REJECTED
    )
    np.testing.assert_array_equal(flt.state, before)
    assert (
        flt.process_measurement(meas(0.0, [0.999 * sigma], [R], [model.X], threshold=1.0)) == FUSED
    )
    assert flt.state[model.X] > 0.0


@pytest.mark.parametrize("cls", FILTERS)
def test_nan_and_inf_components_are_skipped_and_counted(cls):
    flt = cls()
    flt.process_measurement(meas(0.0, [1.0, 2.0], [0.1, 0.1], [0, 1]))
    result = flt.process_measurement(
        meas(0.1, [math.nan, 3.0, math.inf], [0.1, 0.1, 0.1], [0, 1, 2])
    )
    assert result == FUSED
    assert flt.dropped_components == 2
    assert np.all(np.isfinite(flt.state))
    assert flt.process_measurement(meas(0.2, [math.nan], [0.1], [0])) == SKIPPED


@pytest.mark.parametrize("cls", FILTERS)
@pytest.mark.parametrize("variance", [math.nan, -0.5, 1e308, 0.0, math.inf])
def test_bad_variances_never_give_nan(cls, variance):
    flt = cls(initial_covariance=np.full(15, 1.0))
    flt.process_measurement(meas(0.0, [0.0, 0.0], [0.1, 0.1], [0, 1]))
    for k in range(1, 20):
        flt.process_measurement(meas(0.1 * k, [1.0, 2.0], [variance, 0.2], [0, 1]))
    assert np.all(np.isfinite(flt.state)) and np.all(np.isfinite(flt.covariance))
    if variance < 0 or variance == 1e308:
        assert flt.fixed_variances > 0
    if not math.isfinite(variance):
        assert flt.dropped_components > 0


def test_nan_off_diagonal_covariance_is_zeroed():
    flt = Ekf()
    flt.process_measurement(meas(0.0, [0.0, 0.0], [0.1, 0.1], [0, 1]))
    R = np.array([[0.1, math.nan], [math.nan, 0.1]])
    m = Measurement(0.1, np.array([0, 1]), np.array([1.0, 1.0]), R)
    assert flt.process_measurement(m) == FUSED
    assert np.all(np.isfinite(flt.covariance))


def test_older_measurement_corrects_without_prediction():
    flt = Ekf(initial_covariance=np.full(15, 1.0))
    flt.process_measurement(meas(1.0, [0.0], [0.1], [model.VX]))
    flt.process_measurement(meas(2.0, [1.0], [0.1], [model.VX]))
    P_before = flt.covariance
    assert flt.process_measurement(meas(1.5, [1.0], [0.1], [model.VX])) == FUSED
    assert flt.last_time_s == 2.0
    assert flt.covariance[6, 6] < P_before[6, 6]


def test_bad_matrices_are_refused():
    with pytest.raises(FilterError, match="process_noise"):
        Ekf(process_noise=np.ones((3, 3)))
    with pytest.raises(FilterError, match="initial_state"):
        Ekf(initial_state=np.ones(4))


def test_initial_state_is_kept_for_unmeasured_states():
    x0 = np.zeros(15)
    x0[model.Y] = 5.0
    flt = Ekf(initial_state=x0)
    flt.process_measurement(meas(0.0, [1.0], [0.1], [model.X]))
    assert flt.state[model.Y] == 5.0 and flt.state[model.X] == 1.0


def test_control_accelerates_toward_the_command():
    control = ControlConfig(
        update_mask=(True, False, False, False, False, True),
        timeout_s=1.0,
        acceleration_limits=(1.0,) * 6,
        acceleration_gains=(1.0,) * 6,
        deceleration_limits=(1.0,) * 6,
        deceleration_gains=(1.0,) * 6,
    )
    flt = Ekf(control=control)
    flt.process_measurement(meas(0.0, [0.0], [0.1], [model.X]))
    flt.set_control(np.array([0.5, 0, 0, 0, 0, 0.2]), 0.0)
    flt.predict_to(0.1)
    assert flt.state[model.AX] == pytest.approx(0.5)
    assert flt.state[model.VYAW] == pytest.approx(0.2 * 0.1)
    flt.predict_to(5.0)  # the command has timed out: decelerate toward 0
    assert flt.state[model.AX] < 0.0


def test_dynamic_process_noise_is_zero_at_rest():
    dynamic = Ekf(process_noise=np.full(15, 0.1), dynamic_process_noise=True)
    q_without_pose = np.full(15, 0.1)
    q_without_pose[:6] = 0.0
    static = Ekf(process_noise=q_without_pose)
    for flt in (dynamic, static):
        flt.process_measurement(meas(0.0, [0.0] * 6, [0.01] * 6, list(range(6, 12))))
        flt.predict_to(1.0)
    np.testing.assert_allclose(dynamic.covariance, static.covariance, atol=1e-15)
    moving = Ekf(process_noise=np.full(15, 0.1), dynamic_process_noise=True)
    moving.process_measurement(meas(0.0, [2.0] + [0.0] * 5, [0.01] * 6, list(range(6, 12))))
    moving.predict_to(1.0)
    assert moving.covariance[1, 1] > dynamic.covariance[1, 1]


def textbook_kf(x, P, zs, dt, q, r):
    """Standard 1-D constant-velocity Kalman filter: x = [p, v], z = p."""
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = np.diag(q) * dt
    H = np.array([[1.0, 0.0]])
    out = []
    for z in zs:
        x = F @ x
        P = F @ P @ F.T + Q
        S = H @ P @ H.T + r
        K = P @ H.T / S
        x = x + (K * (z - H @ x)).ravel()
        P = (np.eye(2) - K @ H) @ P
        out.append((x.copy(), P.copy()))
    return out


def test_linear_constant_velocity_matches_textbook_kalman_filter():
    rng = np.random.default_rng(7)
    dt, qp, qv, r = 0.1, 0.02, 0.3, 0.25
    Q = np.zeros(15)
    Q[model.X], Q[model.VX] = qp, qv
    P0 = np.zeros(15)
    P0[model.X], P0[model.VX] = 1.0, 2.0
    flt = Ekf(process_noise=Q, initial_covariance=P0)
    flt.initialized = True
    flt.last_time_s = 0.0
    zs = np.cumsum(np.full(60, 0.1)) + rng.normal(scale=0.5, size=60)
    expected = textbook_kf(np.zeros(2), np.diag([1.0, 2.0]), zs, dt, [qp, qv], r)
    for k, z in enumerate(zs, start=1):
        flt.process_measurement(meas(k * dt, [z], [r], [model.X]))
        x_ref, P_ref = expected[k - 1]
        sel = [model.X, model.VX]
        np.testing.assert_allclose(flt.state[sel], x_ref, atol=1e-9, rtol=0)
        np.testing.assert_allclose(flt.covariance[np.ix_(sel, sel)], P_ref, atol=1e-9, rtol=0)
