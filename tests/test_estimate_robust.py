"""Dropouts and outliers: both engines skip missing samples and down-weight outliers
alike (equal to 1e-9), no NaN reaches the state, a long gap fails the health verdict,
and the robust updates beat the plain one under outlier bursts."""
import warnings

import numpy as np
import pytest

from pvdse_helpers.estimate import FilterHealthWarning, UKFSettings, health_of, run_ukf, run_ukf_batch
from pvdse_helpers.validation import ParameterError

from test_estimate import DT, single_stage_record


def _with_dropouts(y, rng, frac=0.1, gap=(600, 900)):
    y = y.copy()
    y[rng.random(len(y)) < frac] = np.nan            # single lost PMU frames
    y[gap[0]:gap[1]] = np.nan                        # a 30 ms gap
    y[5, 1] = np.nan                                 # one channel only: the frame is dropped
    return y


def _with_outliers(y, rng, frac=0.05, sigma=0.1):
    """Bursts of 5 % of the samples off by 10 to 50 sigma."""
    y = y.copy()
    N = len(y)
    starts = rng.choice(np.arange(10, N - 10), size=max(1, int(frac * N / 5)), replace=False)
    for s in starts:                                 # bursts of 5 samples
        y[s:s + 5] += rng.choice([-1, 1], size=(5, y.shape[1])) * rng.uniform(10, 50, (5, y.shape[1])) * sigma
    return y


def _equal(a, b, tol=1e-9):
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=tol)
    np.testing.assert_allclose(a.P_diag, b.P_diag, rtol=tol, atol=1e-12)
    np.testing.assert_allclose(a.nis, b.nis, rtol=1e-7, atol=tol)        # NaN at the same steps
    np.testing.assert_allclose(a.weight, b.weight, rtol=0, atol=tol)


@pytest.mark.parametrize("robust", ["none", "huber", "gate"])
def test_engines_agree_with_dropouts_and_outliers(robust):
    m, t, u, x, y = single_stage_record(N=1500, seed=3)
    rng = np.random.default_rng(4)
    y = _with_dropouts(_with_outliers(y, rng), rng)
    s = UKFSettings(Q=1e-4, robust=robust)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilterHealthWarning)
        a = run_ukf(m, t, u, y, x[0], np.eye(7), s, engine="numba", progress=False)
        b = run_ukf(m, t, u, y, x[0], np.eye(7), s, engine="filterpy", progress=False)
    _equal(a, b)
    assert np.all(np.isfinite(a.x)) and np.all(np.isfinite(a.P_diag))
    lost = np.isnan(y[1:]).any(axis=1)
    assert np.all(a.weight[lost] == 0) and np.all(np.isnan(a.nis[lost]))
    assert np.all(np.isfinite(a.nis[~lost]))
    # through the gap the filter only predicts: its variances grow
    assert np.all(np.diff(a.P_diag[601:900, 0]) > 0)
    if robust == "none":
        assert np.all(a.weight[~lost] == 1)
    else:
        assert np.any(a.weight[~lost] < 1)


def test_batch_equals_single_with_dropouts_and_robust_update():
    m, t, u, x, y = single_stage_record(N=800, seed=5)
    rng = np.random.default_rng(6)
    ys = np.stack([_with_dropouts(_with_outliers(y, rng), rng, gap=(100, 200)) for _ in range(3)])
    s = UKFSettings(Q=1e-4, robust="huber")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilterHealthWarning)
        batch = run_ukf_batch(m, t, u, ys, np.tile(x[0], (3, 1)), np.eye(7), s, progress=False)
        for b in range(3):
            one = run_ukf(m, t, u, ys[b], x[0], np.eye(7), s, progress=False)
            _equal(batch[b], one, tol=1e-12)


def test_robust_updates_beat_the_plain_one_under_outlier_bursts():
    m, t, u, x, y = single_stage_record(N=6000, seed=7)
    y_bad = _with_outliers(y, np.random.default_rng(8))
    err = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilterHealthWarning)
        for robust in ("none", "huber", "gate"):
            r = run_ukf(m, t, u, y_bad, x[0], np.eye(7), UKFSettings(Q=1e-4, robust=robust), progress=False)
            err[robust] = float(np.sqrt(np.mean((r.x[500:] - x[500:]) ** 2)))
        clean = {rb: run_ukf(m, t, u, y, x[0], np.eye(7), UKFSettings(Q=1e-4, robust=rb), progress=False)
                 for rb in ("none", "huber")}
    assert err["huber"] < 0.7 * err["none"] and err["gate"] < 0.7 * err["none"], err
    # on clean data the Huber-type update is (nearly) the plain one: it down-weights about
    # robust_alpha = 1 % of the samples
    share = float(np.mean(clean["huber"].weight < 1))
    assert share < 0.03, share
    e_clean = [float(np.sqrt(np.mean((clean[rb].x[500:] - x[500:]) ** 2))) for rb in ("none", "huber")]
    assert e_clean[1] < 1.1 * e_clean[0], e_clean


def test_a_gap_longer_than_the_limit_fails_the_health_verdict():
    m, t, u, x, y = single_stage_record(N=14000, seed=9)
    y = y.copy()
    y[1000:12000] = np.nan                           # 1.1 s without measurements
    with pytest.warns(FilterHealthWarning, match=r"missing for longer than 1 s in 0\.1-1\.2 s"):
        r = run_ukf(m, t, u, y, x[0], np.eye(7), UKFSettings(Q=1e-4), progress=False)
    assert not r.health.ok and len(r.health.gaps) == 1
    assert r.health.gaps[0] == pytest.approx((0.0999, 1.1999), abs=1e-9)
    assert r.health.longest_gap_s == pytest.approx(1.1, abs=2e-4)
    assert np.all(np.isfinite(r.x))
    # the same gap within a 2 s limit passes (the NIS of the rest is consistent)
    assert health_of(r, warn=False, max_gap_s=2.0).ok


def test_robust_settings_are_checked():
    with pytest.raises(ParameterError, match="'robust' must be one of"):
        UKFSettings(robust="tukey")
    with pytest.raises(ParameterError, match="'robust_alpha'"):
        UKFSettings(robust="gate", robust_alpha=0.9)
