"""The filterpy engine (pvdse_helpers.estimate.reference) on small linear systems, where
the unscented transform is exact: every output is the Kalman filter's, written out here
step by step with the engine's rules (a dropout or a gated outlier: no update; a Huber
weight w: the update with R / w; the adaptation of :mod:`.adaptive` after the update);
its Cholesky retries with the jitter its settings give; a bad step is reported as the
divergence of its state at its step."""
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import LinAlgError

from pvdse_helpers.estimate import FilterDivergedError, ModelSchedule, UKFSettings, make_filterpy_ukf, run_ukf
from pvdse_helpers.estimate import reference
from pvdse_helpers.estimate import run as run_module
from pvdse_helpers.estimate.adaptive import ReferenceAdaptation
from pvdse_helpers.features import FeatureModel

DT = 0.01
A1 = np.array([[-1.0, 0.5], [-2.0, -0.5]])
A2 = np.array([[-3.0, 0.0], [1.0, -1.0]])
B = np.array([[1.0], [0.0]])


def _model(A):
    return FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": A[0, 0], "b": A[0, 1], "u": B[0, 0]},
                                                        "b": {"a": A[1, 0], "b": A[1, 1]}})


def _record(N, seed=0, meas=(1,), r=0.04):
    rng = np.random.default_rng(seed)
    t = np.arange(N) * DT
    u = np.sin(3 * t)[:, None] + rng.normal(0, 0.1, (N, 1))
    x = np.zeros((N, 2))
    x[0] = [1.0, -0.5]
    for k in range(1, N):
        x[k] = x[k - 1] + DT * (A1 @ x[k - 1] + B @ u[k - 1]) + rng.normal(0, 0.03, 2)
    y = x[:, list(meas)] + rng.normal(0, np.sqrt(r), (N, len(meas)))
    return t, u, x, y


def kalman(F_of, s, meas, x0, P0, u, y, x_true=None):
    """The Kalman filter with the engine's robust, dropout and adaptation rules."""
    mode, c2 = s.robust_threshold()
    n = len(x0)
    H = np.eye(n)[list(meas)]
    f = SimpleNamespace(x=np.array(x0, float), P=np.array(P0, float), Q=s.q_matrix(n).copy(), R=s.R.copy())
    adapt = ReferenceAdaptation(s, f.Q, f.R, np.array(meas))
    adapt.start(f)
    N = len(y)
    out = dict(x=[f.x.copy()], Pd=[np.diag(f.P)], P=[f.P.copy()], nu=[], S=[], nis=[], w=[], Qd=[], Rd=[],
               nees=[])
    for k in range(1, N):
        F = F_of(k)
        f.x = F @ f.x + DT * B @ u[k - 1]
        f.P = F @ f.P @ F.T + f.Q
        xm, Pm = f.x.copy(), f.P.copy()
        S = H @ Pm @ H.T + f.R
        nu = y[k] - H @ xm
        if np.isnan(y[k]).any():
            nis, w = np.nan, 0.0
        else:
            nis = float(nu @ np.linalg.solve(S, nu))
            w = 1.0 if not nis > c2 or mode == 0 else (np.sqrt(c2 / nis) if mode == 1 else 0.0)
        if w > 0:
            Sw = H @ Pm @ H.T + f.R / w
            K = Pm @ H.T @ np.linalg.inv(Sw)
            f.x = xm + K @ nu
            f.P = Pm - K @ Sw @ K.T
        adapt.step(f, xm, Pm, y[k], w)
        out["x"].append(f.x.copy())
        out["Pd"].append(np.diag(f.P))
        out["P"].append(f.P.copy())
        for key, v in (("nu", nu), ("S", S), ("nis", nis), ("w", w), ("Qd", np.diag(f.Q)), ("Rd", np.diag(f.R))):
            out[key].append(v)
    out = {k: np.array(v) for k, v in out.items()}
    if x_true is not None:
        e = x_true - out["x"]
        out["nees"] = np.einsum("ki,ki->k", e, np.linalg.solve(out["P"], e[..., None])[..., 0])
    return out


def _same(res, kf, fields=("x", "P_diag", "innovation", "S", "nis", "weight"), atol=1e-10):
    names = {"innovation": "nu", "P_diag": "Pd", "weight": "w", "Q_diag": "Qd", "R_diag": "Rd"}
    for fld in fields:
        np.testing.assert_allclose(getattr(res, fld), kf[names.get(fld, fld)], rtol=1e-9, atol=atol, err_msg=fld)


def _run(model, t, u, y, s, **kw):
    kw.setdefault("progress", False)
    return run_ukf(model, t, u, y, [0.5, 0.0], np.diag([1.0, 2.0]), s, engine="filterpy", **kw)


def _F(A):
    return np.eye(2) + DT * A


# --------------------------------------------------------------------------- the Kalman filter
def test_the_engine_is_the_kalman_filter_with_its_nees_and_covariances():
    t, u, x, y = _record(150)
    s = UKFSettings(dt=DT, measured=("b",), R=0.04, Q=np.diag([1e-3, 2e-3]))
    res = _run(_model(A1), t, u, y, s, x_true=x, store_cov=True)
    kf = kalman(lambda k: _F(A1), s, (1,), [0.5, 0.0], np.diag([1.0, 2.0]), u, y, x_true=x)
    _same(res, kf, ("x", "P_diag", "innovation", "S", "nis", "weight", "nees", "P"))
    np.testing.assert_array_equal(res.weight, 1.0)
    np.testing.assert_array_equal(res.P, np.swapaxes(res.P, 1, 2))          # symmetric at every step
    assert res.jitter_count == 0 and res.Q_diag is None


def test_two_measured_states_and_a_schedule_of_models():
    t, u, x, y = _record(160, seed=1, meas=(1, 0))
    s = UKFSettings(dt=DT, measured=("b", "a"), R=np.diag([0.04, 0.01]), Q=1e-3)
    sched = ModelSchedule((0.0, t[70]), (_model(A1), _model(A2)))
    res = _run(sched, t, u, y, s)
    kf = kalman(lambda k: _F(A1) if k <= 70 else _F(A2), s, (1, 0), [0.5, 0.0], np.diag([1.0, 2.0]), u, y)
    _same(res, kf)


@pytest.mark.parametrize("robust", ["none", "huber", "gate"])
def test_dropouts_and_outliers_follow_the_robust_rule(robust):
    t, u, x, y = _record(200, seed=2)
    y[[20, 21, 90]] = np.nan
    y[[40, 41, 120]] += np.array([[3.0], [-4.0], [6.0]])        # outliers of 15 to 30 sigma
    s = UKFSettings(dt=DT, measured=("b",), R=0.04, Q=1e-3, robust=robust, robust_alpha=0.05)
    res = _run(_model(A1), t, u, y, s)
    kf = kalman(lambda k: _F(A1), s, (1,), [0.5, 0.0], np.diag([1.0, 2.0]), u, y)
    _same(res, kf)
    for k in (20, 21, 90):                                     # a dropout: no update, its NIS unknown
        assert res.weight[k - 1] == 0.0 and np.isnan(res.nis[k - 1]) and np.isnan(res.innovation[k - 1]).all()
        np.testing.assert_allclose(res.S[k - 1], kf["S"][k - 1], rtol=1e-12)
    w_out = res.weight[[39, 40, 119]]
    if robust == "none":
        np.testing.assert_array_equal(w_out, 1.0)
    elif robust == "huber":
        c2 = s.robust_threshold()[1]
        np.testing.assert_allclose(w_out, np.sqrt(c2 / res.nis[[39, 40, 119]]), rtol=1e-12)
        assert np.all((w_out > 0) & (w_out < 1))
    else:
        np.testing.assert_array_equal(w_out, 0.0)
        assert np.all(res.nis[[39, 40, 119]] > s.robust_threshold()[1])


def test_a_sample_at_the_threshold_is_not_down_weighted():
    for mode in (1, 2):
        ukf = make_filterpy_ukf(_model(A1), [0.0, 0.0], np.eye(2), UKFSettings(dt=DT, measured=("b",), R=1.0))
        ukf.predict(u=np.zeros(1))
        S = ukf.P[np.ix_([1], [1])] + ukf.R
        z = np.array([2.0 * np.sqrt(S[0, 0])])
        nu = z - ukf.x[[1]]
        c2 = float(nu @ np.linalg.solve(S, nu))               # the NIS of z: c^2 exactly
        x_pred = ukf.x.copy()
        got_nu, got_S, nis, w = reference._update(ukf, z, None, [1], mode, c2)
        assert w == 1.0 and nis == c2
        np.testing.assert_array_equal(got_nu, nu)
        np.testing.assert_array_equal(got_S, S)
        np.testing.assert_allclose(ukf.x[1], x_pred[1] + (S[0, 0] - 1.0) / S[0, 0] * nu[0], rtol=1e-12)


@pytest.mark.parametrize("method", ["sage_husa", "matching"])
@pytest.mark.parametrize("which", ["both", "Q", "R"])
def test_the_adapted_Q_and_R_are_those_of_the_adaptation(method, which):
    t, u, x, y = _record(150, seed=3)
    y[[30, 31]] = np.nan
    y[60] += 5.0
    Q = np.array([[2e-3, 5e-4], [5e-4, 1e-3]])
    s = UKFSettings(dt=DT, measured=("b",), R=0.1, Q=Q, adapt=method, adapt_noise=which, adapt_window=20,
                    adapt_forgetting=0.95, robust="huber")
    res = _run(_model(A1), t, u, y, s)
    kf = kalman(lambda k: _F(A1), s, (1,), [0.5, 0.0], np.diag([1.0, 2.0]), u, y)
    _same(res, kf, ("x", "P_diag", "innovation", "S", "nis", "weight", "Q_diag", "R_diag"))
    assert res.Q_diag.shape == (149, 2) and res.R_diag.shape == (149, 1)
    if which != "R":
        assert np.abs(res.Q_diag[-1] - np.diag(Q)).max() > 1e-5       # it adapted


# --------------------------------------------------------------------------- the filter object
def test_make_filterpy_ukf_sets_up_the_papers_filter():
    s = UKFSettings(dt=DT, measured=("b",), R=0.3, Q=[1e-3, 2e-3], kappa=2.0)
    ukf = make_filterpy_ukf(_model(A1), [1, 2], [[2, 0], [0, 3]], s)
    assert ukf.x.dtype == float and ukf.P.dtype == float
    np.testing.assert_array_equal(ukf.x, [1.0, 2.0])
    np.testing.assert_array_equal(ukf.P, np.diag([2.0, 3.0]))
    np.testing.assert_array_equal(ukf.Q, np.diag([1e-3, 2e-3]))
    np.testing.assert_array_equal(ukf.R, [[0.3]])
    assert ukf.Q.flags.writeable and ukf.R.flags.writeable               # copies, not the settings' own
    assert ukf._dim_x == 2 and ukf._dim_z == 1 and ukf._dt == DT
    assert ukf.points_fn.kappa == 2.0 and ukf.points_fn.n == 2
    x, uu = np.array([0.3, -0.7]), np.array([2.0])
    np.testing.assert_allclose(ukf._pvdse_fx(x, DT, uu), x + DT * (A1 @ x + B @ uu), rtol=1e-14)
    np.testing.assert_array_equal(ukf.hx(x), [-0.7])


def _jittered(A, **kw):
    counter = [0]
    s = UKFSettings(dt=DT, measured=("b",), R=1.0, **kw)
    ukf = make_filterpy_ukf(_model(A1), [0.0, 0.0], np.eye(2), s, counter)
    U = ukf.points_fn.sqrt(A)
    np.testing.assert_array_equal(ukf.points_fn.sqrt(A), U)       # the same again, counted again
    assert counter[0] % 2 == 0
    return U, counter[0] // 2


def test_the_cholesky_retries_with_growing_jitter():
    # the smallest eigenvalue is -3e-10, the mean |diagonal| 2 (plus 1.5e-10): 1e-12 x 2 x 10^k
    # lifts it from k = 3 on (2e-9)
    A = np.diag([4.0, -3e-10])
    mdiag = float(np.mean(np.abs(np.diag(A))))
    U, count = _jittered(A)
    assert count == 1
    np.testing.assert_allclose(U.T @ U, A + 1e-12 * mdiag * 1e3 * np.eye(2), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(U, np.triu(U))
    U, count = _jittered(A, max_jitter_tries=4)
    np.testing.assert_allclose(U.T @ U, A + 1e-12 * mdiag * 1e3 * np.eye(2), rtol=0, atol=1e-15)
    with pytest.raises(LinAlgError, match="^Cholesky failed after jitter$"):
        _jittered(A, max_jitter_tries=3)
    U, count = _jittered(A, jitter=1e-9)                            # k = 0 suffices
    np.testing.assert_allclose(U.T @ U, A + 1e-9 * mdiag * np.eye(2), rtol=0, atol=1e-15)
    U, count = _jittered(np.eye(2) * 4.0)                           # no retry needed
    assert count == 0
    np.testing.assert_array_equal(U, 2.0 * np.eye(2))
    U, count = _jittered(np.zeros((2, 2)))                          # a zero diagonal: jitter relative to 1
    assert count == 1
    np.testing.assert_allclose(U, 1e-6 * np.eye(2), rtol=1e-12)
    U, count = _jittered(np.diag([0.5, -3e-13]))                    # the mean |diagonal| 0.25: k = 1
    np.testing.assert_allclose(U.T @ U, np.diag([0.5, -3e-13]) + 1e-12 * (0.5 + 3e-13) / 2 * 10 * np.eye(2),
                               rtol=0, atol=1e-16)
    U, count = _jittered(np.diag([-1.0, 3.0]), jitter=1e-3)       # the mean |diagonal| 2: 2 I lifts it at k = 3
    np.testing.assert_allclose(U.T @ U, np.diag([1.0, 5.0]), rtol=1e-12)
    assert make_filterpy_ukf(_model(A1), [0, 0], np.eye(2), UKFSettings(measured=("b",), R=1.0)).points_fn.sqrt(
        np.zeros((2, 2))) is not None                              # without a counter


def test_a_state_with_zero_variance_is_not_diverged():
    # b' = -b / dt with dt a power of 2: one Euler step sets b to exactly 0 and its variance
    # to exactly 0 (Q = 0, b not measured, no cross-covariance); the Cholesky then needs
    # jitter at every step
    dt = 2.0 ** -7
    m = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0, "u": 1.0}, "b": {"b": -1.0 / dt}})
    N = 30
    t = np.arange(N) * dt
    s = UKFSettings(dt=dt, measured=("a",), R=0.1, Q=0.0)
    res = run_ukf(m, t, np.ones((N, 1)), np.ones((N, 1)), [0.0, 1.0], np.eye(2), s, engine="filterpy",
                  progress=False)
    assert np.all(res.P_diag[1:, 1] == 0.0) and np.all(res.x[1:, 1] == 0.0)
    assert res.jitter_count > 0


# --------------------------------------------------------------------------- divergence
@pytest.mark.parametrize("what, value, status, state", [
    ("x", np.nan, "non-finite", "b"), ("x", np.inf, "non-finite", "b"), ("x", 20.0, "bound", "b"),
    ("x", -20.0, "bound", "b"), ("P", -1e-3, "negative", "b"), ("P", np.nan, "negative", "b"),
    ("raise", None, "covariance", "covariance"), ("xa", 20.0, "bound", "a")])
def test_a_bad_step_is_reported_at_its_step_and_state(monkeypatch, what, value, status, state):
    from pvdse_helpers.estimate.kernels import _STATUS

    real = reference._update
    calls = []

    def update(ukf, z, settings, meas, mode, c2):
        calls.append(1)
        if len(calls) == 7 and what == "raise":
            raise LinAlgError("a singular matrix")
        got = real(ukf, z, settings, meas, mode, c2)
        if len(calls) == 7:
            if what == "x":
                ukf.x[1] = value
            elif what == "xa":
                ukf.x[0] = value
            else:
                ukf.P[1, 1] = value
        return got

    monkeypatch.setattr(reference, "_update", update)
    t, u, x, y = _record(20)
    s = UKFSettings(dt=DT, measured=("b",), R=0.04, Q=1e-3, divergence_bound=10.0)
    with pytest.raises(FilterDivergedError) as info:
        _run(_model(A1), t, u, y, s)
    e = info.value
    assert (e.step, e.time, e.state) == (7, t[7], state)
    code = {"non-finite": 2, "bound": 3, "negative": 5, "covariance": 1}[status]
    assert f"step 7 (t = {t[7]:.6g} s), state {state}: {_STATUS[code]}" in str(e)
    assert str(e).endswith(" (|x| > 10)") == (status == "bound")
    assert len(calls) == 7


def test_a_state_at_the_bound_is_not_diverged(monkeypatch):
    real = reference._update
    calls = []

    def update(ukf, *args):
        got = real(ukf, *args)
        calls.append(1)
        if len(calls) == 3:
            ukf.x[1] = -10.0
        return got

    monkeypatch.setattr(reference, "_update", update)
    t, u, x, y = _record(4)
    res = _run(_model(A1), t, u, y, UKFSettings(dt=DT, measured=("b",), R=0.04, Q=1e-3, divergence_bound=10.0))
    assert res.x[3, 1] == -10.0


# --------------------------------------------------------------------------- progress
@pytest.mark.parametrize("N, updates", [(451, [200, 200, 50]), (401, [200, 200, 0]), (150, [149])])
def test_the_progress_bar_counts_every_step(monkeypatch, N, updates):
    got = []

    class Bar:
        def __init__(self, **kw):
            pass

        def update(self, k):
            got.append(k)

        def close(self):
            pass

    monkeypatch.setattr(run_module, "tqdm", Bar)
    t, u, x, y = _record(N)
    _run(_model(A1), t, u, y, UKFSettings(dt=DT, measured=("b",), R=0.04, Q=1e-3), progress=True)
    assert got == updates
