"""Adaptive noise statistics (``UKFSettings(adapt=...)``): both engines and the batch
agree with adaptation on (with dropouts and robust updates), Q and R stay positive
definite, the estimates converge to the true variances of a linear-Gaussian system,
and bad settings are refused naming the parameter."""
import warnings

import numpy as np
import pytest

from pvdse_helpers.estimate import FilterHealthWarning, UKFSettings, run_ukf, run_ukf_batch
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.validation import ParameterError

from test_estimate import single_stage_record
from test_estimate_robust import _with_dropouts, _with_outliers

METHODS = ("sage_husa", "matching")


def _run(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilterHealthWarning)
        return run_ukf(*args, progress=False, **kw)


def _bad_record(N, seed):
    m, t, u, x, y = single_stage_record(N=N, seed=seed)
    rng = np.random.default_rng(seed + 1)
    return m, t, u, x, _with_dropouts(_with_outliers(y, rng), rng, gap=(300, 400))


@pytest.mark.parametrize("method, robust", [("sage_husa", "huber"), ("matching", "gate"),
                                            ("matching", "none")])
def test_engines_agree_with_adaptation_dropouts_and_robust_updates(method, robust):
    m, t, u, x, y = _bad_record(800, 3)
    s = UKFSettings(Q=1e-2, R=1.0, robust=robust, adapt=method, adapt_window=200,
                    adapt_forgetting=0.99)
    a = _run(m, t, u, y, x[0], np.eye(7), s, engine="numba")
    b = _run(m, t, u, y, x[0], np.eye(7), s, engine="filterpy")
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.P_diag, b.P_diag, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.Q_diag, b.Q_diag, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(a.R_diag, b.R_diag, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(a.weight, b.weight, rtol=0, atol=1e-9)
    # the adaptation did act: R moved away from its start
    assert np.abs(a.R_diag[-1] - 1.0).max() > 0.2
    # a dropped or gated sample leaves Q and R as they were
    skipped = np.flatnonzero(a.weight[1:] == 0) + 1
    np.testing.assert_array_equal(a.R_diag[skipped], a.R_diag[skipped - 1])


@pytest.mark.parametrize("method", METHODS)
def test_batch_equals_single_runs_with_adaptation(method):
    m, t, u, x, y = single_stage_record(N=700, seed=5)
    rng = np.random.default_rng(6)
    ys = np.stack([_with_dropouts(_with_outliers(y, rng), rng, gap=(100, 200)) for _ in range(3)])
    settings = [UKFSettings(Q=q, R=r, robust="huber", adapt=method, adapt_window=100)
                for q, r in ((1e-4, 1e-2), (1e-2, 1.0), (1e-6, 1e-4))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FilterHealthWarning)
        batch = run_ukf_batch(m, t, u, ys, np.tile(x[0], (3, 1)), np.eye(7), settings, progress=False)
    for b in range(3):
        one = _run(m, t, u, ys[b], x[0], np.eye(7), settings[b])
        for f in ("x", "P_diag", "Q_diag", "R_diag", "nis"):
            np.testing.assert_allclose(getattr(batch[b], f), getattr(one, f), rtol=0, atol=1e-12,
                                       err_msg=f"filter {b}, {f}")
    assert np.abs(batch[0].R_diag[-1] - batch[2].R_diag[-1]).max() > 0   # filters of their own


@pytest.mark.parametrize("method", METHODS)
def test_covariances_stay_positive_definite_at_their_floor(method):
    m, t, u, x, y = _bad_record(1500, 9)
    s = UKFSettings(Q=1e-2, R=1e-2, adapt=method, adapt_window=50, adapt_forgetting=0.9,
                    adapt_floor=1e-2)
    r = _run(m, t, u, y, x[0], np.eye(7), s)
    assert np.all(r.Q_diag >= 1e-2 * 1e-2 * (1 - 1e-12))
    assert np.all(r.R_diag >= 1e-2 * 1e-2 * (1 - 1e-12))
    assert np.all(np.isfinite(r.Q_diag)) and np.all(np.isfinite(r.R_diag))
    # Sage-Husa's and the window's Q statistic go negative on this record: the floor acts
    assert np.isclose(r.Q_diag.min(), 1e-4)


def _linear_case(N=20000, seed=0):
    """Two coupled, damped states, both measured, with white process and measurement
    noise of known variances (Euler steps, as the filter's transition)."""
    dt = 0.01
    m = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0, "u": 1.0}, "b": {"b": -2.0, "a": 1.0}})
    rng = np.random.default_rng(seed)
    q, r = np.array([1e-2, 4e-3]), np.array([1e-1, 5e-2])
    t = np.arange(N) * dt
    u = np.sin(t)[:, None]
    x = np.zeros((N, 2))
    for k in range(1, N):
        x[k] = x[k - 1] + dt * m.rhs(x[k - 1], u[k - 1]) + rng.normal(0, np.sqrt(q))
    y = x + rng.normal(0, np.sqrt(r), (N, 2))
    return m, t, u, x, y, q, r, dt


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", ["Q", "R"])
@pytest.mark.parametrize("factor", [0.01, 100.0])
def test_estimates_converge_to_the_true_variances(method, which, factor):
    m, t, u, x, y, q, r, dt = _linear_case()
    fq, fr = (factor, 1.0) if which == "Q" else (1.0, factor)
    s = UKFSettings(dt=dt, measured=("a", "b"), Q=np.diag(fq * q), R=np.diag(fr * r), adapt=method,
                    adapt_noise=which)
    res = _run(m, t, u, y, x[0], np.eye(2), s)
    est_ = (res.Q_diag if which == "Q" else res.R_diag)[-1]
    true = q if which == "Q" else r
    # started a factor 100 off, the estimate ends within a factor 1.5 of the truth (its
    # memory of 1000 updates leaves a sampling error of some per cent for R, more for Q)
    assert np.all(est_ / true < 1.5) and np.all(est_ / true > 1 / 1.5), est_ / true
    fixed = res.R_diag[-1] if which == "Q" else res.Q_diag[-1]
    np.testing.assert_array_equal(fixed, r if which == "Q" else q)      # the other stays


@pytest.mark.parametrize("kw, name", [
    (dict(adapt="kalman"), "adapt"),
    (dict(adapt="sage_husa", adapt_forgetting=1.0), "adapt_forgetting"),
    (dict(adapt="sage_husa", adapt_forgetting=0.0), "adapt_forgetting"),
    (dict(adapt="matching", adapt_window=1), "adapt_window"),
    (dict(adapt="matching", adapt_window=10.5), "adapt_window"),
    (dict(adapt="matching", adapt_floor=0.0), "adapt_floor"),
    (dict(adapt="matching", adapt_floor=2.0), "adapt_floor"),
    (dict(adapt="matching", adapt_noise="P"), "adapt_noise"),
    (dict(adapt="sage_husa", Q=0.0), "Q"),
])
def test_bad_adaptation_settings_are_refused(kw, name):
    with pytest.raises(ParameterError, match=f"'{name}'"):
        UKFSettings(**kw)


def test_a_batch_refuses_filters_adapting_differently():
    m, t, u, x, y = single_stage_record(N=50, seed=1)
    s = [UKFSettings(adapt="sage_husa"), UKFSettings(adapt="matching")]
    with pytest.raises(ParameterError, match="adapt"):
        run_ukf_batch(m, t, u, np.stack([y, y]), np.tile(x[0], (2, 1)), np.eye(7), s, progress=False)


def test_a_semidefinite_Q_matrix_is_refused_when_adapted():
    m, t, u, x, y = single_stage_record(N=50, seed=1)
    s = UKFSettings(Q=np.diag([1e-4] * 6 + [0.0]), adapt="matching")
    with pytest.raises(ParameterError, match="'Q' must be positive definite"):
        _run(m, t, u, y, x[0], np.eye(7), s)


def test_sage_husa_weights_follow_its_definition_and_forget_the_start():
    """d_j = (1 - b) / (1 - b^(j+1)) (Sage and Husa's weights, d_0 = 1): after j updates
    the estimate is the exponentially weighted mean of the j samples, whatever Q and R
    it started from. Fed samples q_j = dx_j^2 (the prediction's covariance set to
    P + Q, so the removed covariance cancels Q) and r_j = eps_j^2 (P = 0)."""
    from types import SimpleNamespace

    from pvdse_helpers.estimate.adaptive import ReferenceAdaptation

    b = 0.9
    rng = np.random.default_rng(0)
    dx, eps = rng.normal(0, 1.0, (6, 1)), rng.normal(0, 2.0, (6, 1))
    ends = []
    for start in (1e-3, 1e3):
        s = UKFSettings(Q=start, R=start, adapt="sage_husa", adapt_forgetting=b, adapt_floor=1e-9,
                        measured=("Vod",))
        a = ReferenceAdaptation(s, np.eye(1) * start, np.eye(1) * start, meas=[0])
        ukf = SimpleNamespace(Q=np.eye(1) * start, R=np.eye(1) * start, P=np.zeros((1, 1)), x=np.zeros(1))
        for j in range(6):
            ukf.x = dx[j].copy()
            a.step(ukf, np.zeros(1), np.zeros((1, 1)) + ukf.Q, eps[j] + ukf.x, 1.0)
            w = b ** np.arange(j, -1, -1)
            np.testing.assert_allclose(ukf.Q[0, 0], w @ dx[:j + 1, 0] ** 2 / w.sum(), rtol=1e-9)
            np.testing.assert_allclose(ukf.R[0, 0], w @ eps[:j + 1, 0] ** 2 / w.sum(), rtol=1e-9)
        ends.append((ukf.Q[0, 0], ukf.R[0, 0]))
    np.testing.assert_allclose(ends[0], ends[1], rtol=1e-9)           # the start carries no weight


@pytest.mark.parametrize("method", METHODS)
def test_the_innovation_based_R_runs_alike_in_both_engines_and_converges(method):
    m, t, u, x, y = _bad_record(800, 4)
    s = UKFSettings(Q=1e-2, R=1.0, robust="huber", adapt=method, adapt_window=200, adapt_forgetting=0.99,
                    adapt_R_statistic="innovation")
    a = _run(m, t, u, y, x[0], np.eye(7), s, engine="numba")
    b = _run(m, t, u, y, x[0], np.eye(7), s, engine="filterpy")
    # nu^2 - Pm is a difference of numbers of the size of Pm (up to 1 here): the engines'
    # round-off of 1e-16 relative on those leaves 1e-12 absolute on R
    np.testing.assert_allclose(a.R_diag, b.R_diag, rtol=1e-9, atol=1e-11)
    # R at its floor: a stiffer update, which carries round-off on (the states reach 1500).
    # The compiled engine's own results differ by up to 1.2e-9 here between compiles of
    # the same source (fastmath reassociation; the machine code depends on what the
    # process compiled before, estimate/kernels.py); four such compiles were 1.1e-9 to
    # 2.3e-9 from filterpy (3e-10 to 4e-10 relative)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-8)
    residual = _run(m, t, u, y, x[0], np.eye(7), UKFSettings(**{**s.__dict__, "adapt_R_statistic": "residual"}))
    assert np.abs(residual.R_diag[-1] - a.R_diag[-1]).max() > 0          # another statistic
    # R alone, started 100 times too large, on the linear system with known noise
    m, t, u, x, y, q, r, dt = _linear_case()
    s = UKFSettings(dt=dt, measured=("a", "b"), Q=np.diag(q), R=np.diag(100 * r), adapt=method,
                    adapt_noise="R", adapt_R_statistic="innovation")
    est_ = _run(m, t, u, y, x[0], np.eye(2), s).R_diag[-1]
    assert np.all(est_ / r < 1.5) and np.all(est_ / r > 1 / 1.5), est_ / r


def test_a_bad_R_statistic_is_refused():
    with pytest.raises(ParameterError, match="'adapt_R_statistic'"):
        UKFSettings(adapt="matching", adapt_R_statistic="posterior")
