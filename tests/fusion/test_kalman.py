"""The EKF's shortcuts against the plain dense formulas they replace (selector H, Joseph form)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, seed, settings
from hypothesis import strategies as st

from tests.fusion.helpers import meas
from vinenav.fusion import kalman, model
from vinenav.fusion.ekf import Ekf
from vinenav.fusion.filter import Measurement


def random_spd(rng, n, scale=1.0):
    A = rng.normal(size=(n, n)) * scale
    return A @ A.T + 0.1 * np.eye(n)


def dense_correct(x, P, idx, z, R, threshold):
    """Textbook EKF correction with a dense H and the Joseph form; None when gated out."""
    H = np.zeros((len(idx), 15))
    H[np.arange(len(idx)), idx] = 1.0
    S = H @ P @ H.T + R
    nu = z - H @ x
    for k, i in enumerate(idx):
        if i in model.ANGLES:
            nu[k] = model.wrap_angle(nu[k])
    S_inv = np.linalg.inv(S)
    if not nu @ S_inv @ nu < threshold**2:
        return None
    K = P @ H.T @ S_inv
    A = np.eye(15) - K @ H
    x_new = x + K @ nu
    for i in model.ANGLES:
        x_new[i] = model.wrap_angle(x_new[i])
    return x_new, A @ P @ A.T + K @ R @ K.T


@pytest.mark.parametrize("m", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("case", range(6))
def test_ekf_correction_equals_dense_joseph_form(m, case):
    rng = np.random.default_rng(100 * m + case)
    idx = np.sort(rng.choice(15, size=m, replace=False)).astype(np.intp)
    x = rng.normal(size=15)
    P = random_spd(rng, 15, 0.5)
    R = random_spd(rng, m, 0.2)
    z = x[idx] + rng.normal(size=m)
    threshold = math.inf if case % 2 else 4.0
    flt = Ekf()
    flt.initialized, flt.last_time_s = True, 0.0
    flt._x, flt._P = x.copy(), P.copy()
    fused = flt.process_measurement(Measurement(0.0, idx, z, R, threshold))
    expected = dense_correct(x, P, idx, z, R, threshold)
    if expected is None:
        assert fused == "rejected"
        np.testing.assert_array_equal(flt.state, x)
        return
    assert fused == "fused"
    np.testing.assert_allclose(flt.state, expected[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(flt.covariance, expected[1], rtol=0, atol=1e-9)
    P_new = flt.covariance
    np.testing.assert_array_equal(P_new, P_new.T)  # exactly symmetric
    assert np.linalg.eigvalsh(P_new).min() > 0.0


def test_ekf_prediction_equals_dense_jacobian_product():
    rng = np.random.default_rng(3)
    x = rng.normal(size=15)
    P = random_spd(rng, 15, 0.3)
    Q = np.diag(rng.uniform(0.01, 0.1, 15))
    flt = Ekf(process_noise=Q)
    flt.initialized, flt.last_time_s = True, 0.0
    flt._x, flt._P = x.copy(), P.copy()
    flt.predict_to(0.05)
    F, J = model.new_transfer(), model.new_transfer()
    model.transfer_and_jacobian(x, 0.05, F, J)
    x_ref = F @ x
    for i in model.ANGLES:
        x_ref[i] = model.wrap_angle(x_ref[i])
    np.testing.assert_allclose(flt.state, x_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(flt.covariance, J @ P @ J.T + Q * 0.05, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(flt.covariance, flt.covariance.T)


def test_angle_innovation_is_wrapped_for_the_selector_path():
    flt = Ekf(initial_covariance=np.full(15, 1.0))
    flt.process_measurement(meas(0.0, [3.1], [0.01], [model.YAW]))
    flt.process_measurement(meas(0.0, [-3.1], [0.01], [model.YAW]))
    # -3.1 is 0.083 rad from 3.1 across pi: the estimate moves across pi, not through 0.
    assert abs(flt.state[model.YAW]) > 3.1


@pytest.mark.parametrize("m", [1, 2, 3])
def test_explicit_inverse_matches_lapack(m):
    rng = np.random.default_rng(m)
    for _ in range(50):
        S = random_spd(rng, m, rng.uniform(1e-3, 1e3))
        inv = kalman.inverse_spd(S.tolist())
        assert inv is not None
        np.testing.assert_allclose(np.array(inv), np.linalg.inv(S), rtol=1e-9, atol=0)
        nu = rng.normal(size=m)
        d2 = kalman.mahalanobis2(nu.tolist(), inv)
        assert d2 == pytest.approx(float(nu @ np.linalg.inv(S) @ nu), rel=1e-9)


def test_explicit_inverse_declines_a_singular_matrix():
    assert kalman.inverse_spd([[1.0, 1.0], [1.0, 1.0]]) is None
    assert kalman.inverse_spd([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [3.0, 6.0, 9.0]]) is None
    assert kalman.inverse_spd([[0.0]]) is None


entry = st.one_of(
    st.floats(-2.0, 2.0),
    st.sampled_from([0.0, -0.5, 1e-12, 1e13, math.nan, math.inf, -math.inf]),
)


@seed(99)
@settings(max_examples=200, deadline=None)
@given(
    m=st.integers(1, 3),
    z=st.lists(entry, min_size=3, max_size=3),
    r=st.lists(entry, min_size=9, max_size=9),
    symmetric=st.booleans(),
)
def test_clean_measurement_shortcut_gives_what_the_full_clean_up_gives(m, z, r, symmetric):
    """The fast path of _prepare (clean inputs) must return what the full repair returns."""
    R = np.array(r).reshape(3, 3)[:m, :m]
    if symmetric:
        R = np.triu(R) + np.triu(R, 1).T
    values = np.array(z[:m])
    flt = Ekf()
    got = flt._prepare(Measurement(0.0, np.arange(m, dtype=np.intp), values, R))
    # The full clean-up, forced by a measurement one larger than the fast path takes.
    big = np.zeros((kalman.SMALL + 1, kalman.SMALL + 1))
    big[:m, :m] = R
    big[m:, m:] = np.eye(kalman.SMALL + 1 - m)
    z_big = np.concatenate((values, np.zeros(kalman.SMALL + 1 - m)))
    full = Ekf()._prepare(Measurement(0.0, np.arange(kalman.SMALL + 1, dtype=np.intp), z_big, big))
    assert full is not None
    if kalman.is_clean(values, R):
        assert got is not None
        np.testing.assert_array_equal(got[1], full[1][:m])
        np.testing.assert_array_equal(got[2], full[2][:m, :m])
