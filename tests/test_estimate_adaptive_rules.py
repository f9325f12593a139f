"""The adaptive noise statistics (pvdse_helpers.estimate.adaptive) step by step: the
compiled engine's inputs hold the settings, Sage-Husa's recursion and the covariance
matching window follow the module's formulas (weights, floors, which noise, which R
statistic), the compiled step equals the numpy one, and on a linear system with known
noise both estimators find the true Q and R from a start a hundred times off."""
from types import SimpleNamespace

import numpy as np
import pytest

from pvdse_helpers.estimate import UKFSettings
from pvdse_helpers.estimate.adaptive import (ReferenceAdaptation, _adapt_step, adaptation_arrays,
                                             batch_adaptation_arrays)

Q3 = np.array([[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 3.0]]) * 1e-3
R2 = np.array([[4.0, 1.0], [1.0, 2.0]]) * 1e-2
MEAS = np.array([2, 0])


def _settings(**kw):
    return UKFSettings(measured=("Vod", "Vdc"), R=R2, Q=Q3, **kw)


# --------------------------------------------------------------------------- the compiled engine's inputs
def test_without_adaptation_the_inputs_are_writable_copies():
    Qf = np.asfortranarray(Q3)
    mode, Q, R, apar, abuf, asum, aint = adaptation_arrays(_settings(), Qf, _settings().R)
    assert mode == 0
    np.testing.assert_array_equal(Q, Q3)
    np.testing.assert_array_equal(R, R2)
    assert Q.flags.c_contiguous and Q.flags.writeable and not np.shares_memory(Q, Qf)
    assert R.flags.c_contiguous and R.flags.writeable
    assert apar.shape == (1,) and abuf.shape == (1, 1) and asum.shape == (1,)
    assert aint.dtype == np.int64
    np.testing.assert_array_equal(aint, np.zeros(5))


@pytest.mark.parametrize("adapt, mode", [("sage_husa", 1), ("matching", 2)])
@pytest.mark.parametrize("which, iw", [("both", 0), ("Q", 1), ("R", 2)])
@pytest.mark.parametrize("stat, istat", [("residual", 0), ("innovation", 1)])
def test_the_inputs_hold_the_settings(adapt, mode, which, iw, stat, istat):
    s = _settings(adapt=adapt, adapt_noise=which, adapt_forgetting=0.9, adapt_window=7, adapt_floor=0.25,
                  adapt_R_statistic=stat)
    Qf = np.asfortranarray(Q3)
    got_mode, Q, R, apar, abuf, asum, aint = adaptation_arrays(s, Qf, s.R)
    assert got_mode == mode
    np.testing.assert_array_equal(apar, [0.9, 0.5e-3, 0.25e-3, 0.75e-3, 1e-2, 0.5e-2])
    L = 7 if adapt == "matching" else 1
    assert abuf.shape == (L, 6) and asum.shape == (6,)
    assert not abuf.any() and not asum.any()
    assert aint.dtype == np.int64
    np.testing.assert_array_equal(aint, [0, 0, 0, iw, istat])
    # an adapted covariance starts as the diagonal of the one given, one not adapted as given
    np.testing.assert_array_equal(Q, Q3 if which == "R" else np.diag(np.diag(Q3)))
    np.testing.assert_array_equal(R, R2 if which == "Q" else np.diag(np.diag(R2)))
    for a in (Q, R):
        assert a.flags.c_contiguous and a.flags.writeable and not np.shares_memory(a, Qf)
        assert not np.shares_memory(a, s.R)


def test_a_batch_stacks_each_filters_inputs():
    settings = [_settings(adapt="matching", adapt_window=4, adapt_floor=f) for f in (0.1, 0.2, 0.5)]
    Q = np.stack([Q3 * k for k in (1, 2, 3)])
    R = np.stack([R2 * k for k in (1, 2, 3)])
    got = batch_adaptation_arrays(settings, Q, R)
    assert len(got) == 7 and got[0] == 2
    for b in range(3):
        one = adaptation_arrays(settings[b], Q[b], R[b])
        for i in range(1, 7):
            assert got[i].shape == (3,) + one[i].shape
            np.testing.assert_array_equal(got[i][b], one[i])
    np.testing.assert_array_equal(got[3][:, 1], [0.1 * 2e-3, 0.2 * 4e-3, 0.5 * 6e-3])
    one = batch_adaptation_arrays(settings[:1], Q[:1], R[:1])             # a batch of one filter
    assert one[0] == 2 and one[1].shape == (1, 3, 3)


# --------------------------------------------------------------------------- the numpy estimator
def _sample(rng, n=3):
    """One step's numbers: a prediction (xm, Pm) and an update (x, P) that removed covariance."""
    M = rng.normal(size=(n, n))
    P = M @ M.T * 1e-3 + 1e-3 * np.eye(n)
    G = rng.normal(size=(n, n)) * 0.03
    Pm = P + G @ G.T
    xm = rng.normal(size=n)
    x = xm + rng.normal(size=n) * 0.05
    y = x[MEAS] + rng.normal(size=len(MEAS)) * 0.2
    return x, xm, P, Pm, y


def _filter(s):
    a = ReferenceAdaptation(s, Q3, s.R, MEAS)
    f = SimpleNamespace(Q=Q3.copy(), R=s.R.copy(), x=None, P=None)
    a.start(f)
    return a, f


def _statistics(f, x, xm, P, Pm, y, stat):
    q = (x - xm) ** 2 - (np.diag(Pm) - np.diag(P)) + np.diag(f.Q)
    if stat == "innovation":
        r = (y - xm[MEAS]) ** 2 - np.diag(Pm)[MEAS]
    else:
        r = (y - x[MEAS]) ** 2 + np.diag(P)[MEAS]
    return q, r


def test_the_start_keeps_the_diagonals_of_what_is_adapted():
    for which in ("both", "Q", "R"):
        a, f = _filter(_settings(adapt="sage_husa", adapt_noise=which))
        np.testing.assert_array_equal(f.Q, Q3 if which == "R" else np.diag(np.diag(Q3)))
        np.testing.assert_array_equal(f.R, R2 if which == "Q" else np.diag(np.diag(R2)))
    a, f = _filter(_settings())
    np.testing.assert_array_equal(f.Q, Q3)
    np.testing.assert_array_equal(f.R, R2)
    assert a.updates == 0 and a.filled == 0


@pytest.mark.parametrize("which", ["both", "Q", "R"])
@pytest.mark.parametrize("stat", ["residual", "innovation"])
def test_sage_husa_follows_its_recursion(which, stat):
    """Q_ii <- max((1 - d_j) Q_ii + d_j q_i, floor), d_j = w (1 - b) / (1 - b^(j+1)), j the
    updates so far (a sample of weight 0 is no update)."""
    b, floor = 0.8, 0.3
    s = _settings(adapt="sage_husa", adapt_noise=which, adapt_forgetting=b, adapt_floor=floor,
                  adapt_R_statistic=stat)
    a, f = _filter(s)
    rng = np.random.default_rng(4)
    Q, R, j = np.diag(Q3).copy(), np.diag(R2).copy(), 0
    floored = set()
    for k, w in enumerate([1.0, 0.5, 0.0, 1.0, 0.25, 1.0, 0.0, 0.7, 1.0, 1.0]):
        x, xm, P, Pm, y = _sample(rng)
        f.x, f.P = x, P
        q, r = _statistics(f, x, xm, P, Pm, y, stat)
        a.step(f, xm, Pm, y, w)
        if w > 0:
            d = w * (1 - b) / (1 - b ** (j + 1))
            j += 1
            if which != "R":
                Q = np.maximum((1 - d) * Q + d * q, floor * np.diag(Q3))
            if which != "Q":
                R = np.maximum((1 - d) * R + d * r, floor * np.diag(R2))
        assert a.updates == j
        floored |= {("Q", bool(np.any(Q == floor * np.diag(Q3)))), ("R", bool(np.any(R == floor * np.diag(R2))))}
        np.testing.assert_allclose(np.diag(f.Q), Q, rtol=1e-13, err_msg=f"Q at {k}")
        np.testing.assert_allclose(np.diag(f.R), R, rtol=1e-13, err_msg=f"R at {k}")
        np.testing.assert_array_equal(f.Q, Q3 if which == "R" else np.diag(np.diag(f.Q)))
        np.testing.assert_array_equal(f.R, R2 if which == "Q" else np.diag(np.diag(f.R)))
    if which != "R":
        assert ("Q", True) in floored and ("Q", False) in floored        # the floor acted, not always


@pytest.mark.parametrize("which", ["both", "Q", "R"])
@pytest.mark.parametrize("stat", ["residual", "innovation"])
def test_covariance_matching_averages_its_window(which, stat):
    """Once L samples of positive weight are in, Q and R are the weighted means
    sum w q / sum w over the last L of them (floored); before, they stay."""
    L, floor = 3, 0.2
    s = _settings(adapt="matching", adapt_noise=which, adapt_window=L, adapt_floor=floor, adapt_R_statistic=stat)
    a, f = _filter(s)
    rng = np.random.default_rng(5)
    kept = []
    Q0, R0 = f.Q.copy(), f.R.copy()
    for k, w in enumerate([1.0, 0.0, 0.5, 1.0, 0.25, 0.0, 1.0, 0.8, 1.0]):
        x, xm, P, Pm, y = _sample(rng)
        f.x, f.P = x, P
        q, r = _statistics(f, x, xm, P, Pm, y, stat)
        before_Q, before_R = f.Q.copy(), f.R.copy()
        a.step(f, xm, Pm, y, w)
        if w > 0:
            kept = (kept + [(w, q, r)])[-L:]
        assert a.filled == len(kept)
        if len(kept) < L or w == 0:
            np.testing.assert_array_equal(f.Q, before_Q)
            np.testing.assert_array_equal(f.R, before_R)
            if len(kept) < L:
                np.testing.assert_array_equal(f.Q, Q0)
            continue
        sw = sum(e[0] for e in kept)
        Q = np.maximum(sum(e[0] * e[1] for e in kept) / sw, floor * np.diag(Q3))
        R = np.maximum(sum(e[0] * e[2] for e in kept) / sw, floor * np.diag(R2))
        np.testing.assert_allclose(f.Q, Q3 if which == "R" else np.diag(Q), rtol=1e-13, err_msg=f"Q at {k}")
        np.testing.assert_allclose(f.R, R2 if which == "Q" else np.diag(R), rtol=1e-13, err_msg=f"R at {k}")
    assert a.updates == 7


def test_covariance_matching_sums_its_window_from_the_oldest_to_the_bit():
    """Past many turns of its ring, the window's means are the sums of the last L
    samples taken in order from the oldest, as a plain Python sum over them gives them,
    to the bit (a sum in another order rounds otherwise)."""
    L = 7
    s = _settings(adapt="matching", adapt_noise="both", adapt_window=L, adapt_floor=1e-12)
    a, f = _filter(s)
    rng = np.random.default_rng(8)
    kept = []
    for k in range(60):
        x, xm, P, Pm, y = _sample(rng)
        f.x, f.P = x, P
        w = float(rng.uniform(0.1, 3.0))
        q, r = _statistics(f, x, xm, P, Pm, y, "residual")
        a.step(f, xm, Pm, y, w)
        kept = (kept + [(w * q, w * r, w)])[-L:]
        if len(kept) == L:
            sw = sum(e[2] for e in kept)
            np.testing.assert_array_equal(np.diag(f.Q), np.maximum(sum(e[0] for e in kept) / sw,
                                                                   1e-12 * np.diag(Q3)), err_msg=f"Q at {k}")
            np.testing.assert_array_equal(np.diag(f.R), np.maximum(sum(e[1] for e in kept) / sw,
                                                                   1e-12 * np.diag(R2)), err_msg=f"R at {k}")


def test_the_compiled_step_equals_the_numpy_one():
    rng = np.random.default_rng(6)
    for adapt in ("sage_husa", "matching"):
        for which in ("both", "Q", "R"):
            for stat in ("residual", "innovation"):
                s = _settings(adapt=adapt, adapt_noise=which, adapt_window=4, adapt_forgetting=0.7,
                              adapt_floor=0.3, adapt_R_statistic=stat)
                mode, Q, R, apar, abuf, asum, aint = adaptation_arrays(s, Q3, s.R)
                a, f = _filter(s)
                for k in range(12):
                    x, xm, P, Pm, y = _sample(rng)
                    w = (1.0, 0.0, 0.6)[k % 3]
                    f.x, f.P = x, P
                    a.step(f, xm, Pm, y, w)
                    _adapt_step(mode, x, xm, P, Pm, y, MEAS, w, Q, R, apar, abuf, asum, aint)
                    np.testing.assert_allclose(Q, f.Q, rtol=1e-12, err_msg=f"{adapt} {which} {stat} Q at {k}")
                    np.testing.assert_allclose(R, f.R, rtol=1e-12, err_msg=f"{adapt} {which} {stat} R at {k}")


def test_no_adaptation_leaves_Q_and_R():
    a, f = _filter(_settings())
    x, xm, P, Pm, y = _sample(np.random.default_rng(7))
    f.x, f.P = x, P
    a.step(f, xm, Pm, y, 1.0)
    np.testing.assert_array_equal(f.Q, Q3)
    np.testing.assert_array_equal(f.R, R2)
    assert a.updates == 0


# --------------------------------------------------------------------------- convergence
def _linear_filter(s, q, r, N, seed):
    """The Kalman filter of two coupled, damped states (the Euler steps of a' = -a + u,
    b' = a - 2 b at dt = 0.01), both measured, with white process and measurement noise
    of variances q and r, its Q and R adapted by ReferenceAdaptation."""
    rng = np.random.default_rng(seed)
    F = np.eye(2) + 0.01 * np.array([[-1.0, 0.0], [1.0, -2.0]])
    G = np.array([0.01, 0.0])
    x_true = np.zeros(2)
    f = SimpleNamespace(x=np.zeros(2), P=np.eye(2), Q=s.q_matrix(2).copy(), R=s.R.copy())
    a = ReferenceAdaptation(s, f.Q, f.R, np.array([0, 1]))
    a.start(f)
    wq, wr = rng.normal(0, np.sqrt(q), (N, 2)), rng.normal(0, np.sqrt(r), (N, 2))
    u = np.sin(0.01 * np.arange(N))
    for k in range(N):
        x_true = F @ x_true + G * u[k] + wq[k]
        y = x_true + wr[k]
        xm, Pm = F @ f.x + G * u[k], F @ f.P @ F.T + f.Q
        S = Pm + f.R
        K = Pm @ np.linalg.inv(S)
        f.x, f.P = xm + K @ (y - xm), Pm - K @ S @ K.T
        a.step(f, xm, Pm, y, 1.0)
    return np.diag(f.Q), np.diag(f.R)


@pytest.mark.parametrize("adapt, memory", [("sage_husa", dict(adapt_forgetting=0.999)),
                                           ("matching", dict(adapt_window=300))])
@pytest.mark.parametrize("which, factor, stat", [("Q", 0.01, "residual"), ("Q", 100.0, "residual"),
                                                 ("R", 100.0, "residual"), ("R", 100.0, "innovation")])
def test_both_estimators_find_the_true_noise(adapt, memory, which, factor, stat):
    q, r = np.array([1e-2, 4e-3]), np.array([1e-1, 5e-2])
    fq, fr = (factor, 1.0) if which == "Q" else (1.0, factor)
    s = UKFSettings(measured=("Vod", "Vdc"), R=np.diag(fr * r), Q=np.diag(fq * q), adapt=adapt, adapt_noise=which,
                    adapt_floor=1e-4, adapt_R_statistic=stat, **memory)
    Qe, Re = _linear_filter(s, q, r, 12000, seed=11)
    est, true = (Qe, q) if which == "Q" else (Re, r)
    # started a factor 100 off, the estimate ends within a factor 1.5 of the truth: a
    # memory of 300 to 1000 updates leaves a sampling error of 5 to 8 % for R (an average
    # of squares: sqrt(2 / 300) = 8 %), more for Q, which is seen through the gain
    assert np.all(est / true < 1.5) and np.all(est / true > 1 / 1.5), est / true
    np.testing.assert_array_equal(Re if which == "Q" else Qe, r if which == "Q" else q)   # the other stays
