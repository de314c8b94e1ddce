"""Seeded property tests of the filters: covariance stays SPD, NEES is consistent."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, seed, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from tests.fusion.helpers import meas
from vinenav.fusion import model
from vinenav.fusion.ekf import Ekf
from vinenav.fusion.ukf import Ukf

finite = st.floats(-5.0, 5.0, allow_nan=False)
variance = st.floats(1e-6, 10.0, allow_nan=False)
update = st.tuples(
    st.just("update"),
    st.lists(st.integers(0, 14), min_size=1, max_size=6, unique=True),
    st.lists(finite, min_size=6, max_size=6),
    st.lists(variance, min_size=6, max_size=6),
)
predict = st.tuples(st.just("predict"), st.floats(1e-3, 0.5))
operations = st.lists(st.one_of(update, predict), min_size=1, max_size=25)


def assert_spd(P):
    assert np.all(np.isfinite(P))
    np.testing.assert_allclose(P, P.T, atol=1e-12 * max(1.0, np.abs(P).max()))
    assert np.linalg.eigvalsh(P).min() > 0.0


@pytest.mark.parametrize("cls", [Ekf, Ukf])
def test_covariance_stays_symmetric_positive_definite(cls):
    @seed(1234)
    @settings(max_examples=60, deadline=None)
    @given(ops=operations, q=st.lists(variance, min_size=15, max_size=15))
    def run(ops, q):
        flt = cls(process_noise=np.array(q), initial_covariance=np.full(15, 0.5))
        t = 0.0
        flt.process_measurement(meas(t, [0.0], [1.0], [model.X]))
        for op in ops:
            if op[0] == "predict":
                t += op[1]
                flt.predict_to(t)
            else:
                _, idx, values, variances = op
                idx = sorted(idx)
                n = len(idx)
                flt.process_measurement(meas(t, values[:n], variances[:n], idx))
            assert_spd(flt.covariance)
            assert np.all(np.isfinite(flt.state))

    run()


def test_nees_of_a_simulated_2d_run_is_within_its_95_percent_band():
    """x, y, vx, vy of a planar constant-velocity run (yaw 0: body = world) with position fixes."""
    rng = np.random.default_rng(42)
    runs, steps, dt = 100, 40, 0.1
    sel = [model.X, model.Y, model.VX, model.VY]
    q = np.zeros(15)
    q[sel] = [0.01, 0.01, 0.2, 0.2]
    p0 = np.zeros(15)
    p0[sel] = [1.0, 1.0, 0.5, 0.5]
    r = 0.3
    nees = np.zeros((runs, steps))
    for run in range(runs):
        truth = np.zeros(15)
        truth[sel] = rng.normal(size=4) * np.sqrt(p0[sel])
        flt = Ekf(process_noise=q, initial_covariance=p0)
        flt.initialized, flt.last_time_s = True, 0.0
        for k in range(steps):
            truth[model.X] += truth[model.VX] * dt
            truth[model.Y] += truth[model.VY] * dt
            truth[sel] += rng.normal(size=4) * np.sqrt(q[sel] * dt)
            z = truth[[model.X, model.Y]] + rng.normal(size=2) * np.sqrt(r)
            flt.process_measurement(meas((k + 1) * dt, z, [r, r], [model.X, model.Y]))
            err = flt.state[sel] - truth[sel]
            P = flt.covariance[np.ix_(sel, sel)]
            nees[run, k] = err @ np.linalg.solve(P, err)
    mean_nees = nees.mean(axis=0)
    low, high = chi2.ppf([0.025, 0.975], df=4 * runs) / runs
    inside = (mean_nees >= low) & (mean_nees <= high)
    assert inside.mean() >= 0.9, mean_nees
    assert low <= nees.mean() <= high * 1.05
