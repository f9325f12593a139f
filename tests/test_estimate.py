"""The UKF: exact on linear models, the numba engine equal to filterpy, consistent on the
physics model, robust, and strict about its input."""
import numpy as np
import pytest

from pvdse_helpers.estimate import (FilterDivergedError, ModelSchedule, UKFSettings,
                                    augment_inputs, augmented_physics_model,
                                    make_filterpy_ukf, physics_model_for, run_ukf,
                                    schedule_from_parameters, sigma_weights)
from pvdse_helpers.features import FeatureModel
from pvdse_helpers.systems import PVParams, get_system, single_stage
from pvdse_helpers.validation import ParameterError

DT = 1e-4


def operating_point(p=PVParams(), Vgd=800.0, Vcd=830.0, Vcq=300.0, Vdc=1500.0):
    """An equilibrium of the single-stage plant with its inputs held (ac side solved
    linearly, Ipv balancing the DC link)."""
    A, B = single_stage.linear_ac(p)
    u = np.array([Vcd, Vcq, Vgd, 0.0, p.w0, 0.0])
    xa = -np.linalg.solve(A, B @ u)
    u[5] = 1.5 * (xa[4] * xa[2] + xa[5] * xa[3]) / Vdc
    return np.r_[xa, Vdc], u


def euler_truth(model, x0, u, Q, seed):
    """The filter's own discrete model with process noise: the setting where the UKF
    must be consistent."""
    rng = np.random.default_rng(seed)
    N, n = len(u), len(x0)
    Lq = np.linalg.cholesky(Q)
    x = np.empty((N, n))
    x[0] = x0
    for k in range(1, N):
        x[k] = x[k - 1] + DT * model.rhs(x[k - 1], u[k - 1]) + Lq @ rng.standard_normal(n)
    return x


def single_stage_record(N=2000, seed=0, q=1e-4):
    m = get_system("single_stage").true_model(PVParams())
    x0, u0 = operating_point()
    t = np.arange(N) * DT
    u = np.tile(u0, (N, 1))
    u[:, 0] += 5 * np.sin(2 * np.pi * 50 * t)      # excitation on Vcd
    x = euler_truth(m, x0, u, q * np.eye(7), seed)
    rng = np.random.default_rng(seed + 100)
    y = x[:, 4:7] + rng.normal(0, 0.1, (N, 3))      # R = 1e-2 I
    return m, t, u, x, y


# --------------------------------------------------------------------------- sigma points
def test_equal_weights_at_kappa_half_match_filterpy():
    from filterpy.kalman import JulierSigmaPoints

    for n in (7, 8):
        c, wm, wcx, wcy, redraw = sigma_weights(n, 0.5, "julier")
        jp = JulierSigmaPoints(n, kappa=0.5)
        assert len(wm) == jp.num_sigmas() == 2 * n + 1
        np.testing.assert_allclose(wm, 1 / (2 * n + 1), rtol=1e-15)
        np.testing.assert_allclose(wm, jp.Wm, rtol=1e-15)
        np.testing.assert_allclose(wcx, jp.Wc, rtol=1e-15)
        assert c == n + 0.5 and redraw


@pytest.mark.parametrize("variant", ["julier", "paper"])
def test_sigma_point_moments(variant):
    rng = np.random.default_rng(3)
    n = 5
    M = rng.normal(size=(n, n))
    P = M @ M.T + n * np.eye(n)
    x = rng.normal(size=n)
    c, wm, wcx, wcy, _ = sigma_weights(n, 0.5, variant)
    L = np.linalg.cholesky(c * P)
    sig = np.vstack([x, x + L.T, x - L.T])
    mean = wm @ sig
    np.testing.assert_allclose(mean, x, rtol=1e-12, atol=1e-12)
    d = sig - x
    np.testing.assert_allclose(d.T @ np.diag(wcx) @ d, P, rtol=1e-12)
    cov_y = d.T @ np.diag(wcy) @ d
    # the paper's output covariance averages 2n outer points over 2n+1: 2n/(2n+1) of P
    factor = 1.0 if variant == "julier" else 2 * n / (2 * n + 1)
    np.testing.assert_allclose(cov_y, factor * P, rtol=1e-12)


# --------------------------------------------------------------------------- exactness
def kalman_filter(F, G, H, Q, R, x0, P0, u, y):
    x, P = np.array(x0, float), np.array(P0, float)
    xs, Ps = [x.copy()], [np.diag(P).copy()]
    for k in range(1, len(y)):
        x = F @ x + G @ u[k - 1]
        P = F @ P @ F.T + Q
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        x = x + K @ (y[k] - H @ x)
        P = P - K @ S @ K.T
        xs.append(x.copy())
        Ps.append(np.diag(P).copy())
    return np.array(xs), np.array(Ps)


@pytest.mark.parametrize("engine", ["numba", "filterpy"])
def test_linear_model_equals_exact_kalman_filter(engine):
    # a damped oscillator driven by an input, position measured: the unscented transform
    # is exact for linear maps, so the UKF must be the Kalman filter
    m = FeatureModel.from_terms(("p", "v"), ("a",), {"p": {"v": 1.0},
                                                     "v": {"p": -400.0, "v": -3.0, "a": 1.0}})
    N = 600
    t = np.arange(N) * DT
    rng = np.random.default_rng(1)
    u = rng.normal(size=(N, 1))
    y = rng.normal(size=(N, 1))
    A = np.array([[0.0, 1.0], [-400.0, -3.0]])
    F = np.eye(2) + DT * A
    G = DT * np.array([[0.0], [1.0]])
    Q = np.diag([1e-6, 1e-4])
    R = np.array([[1e-2]])
    s = UKFSettings(dt=DT, measured=("p",), R=R, Q=Q)
    res = run_ukf(m, t, u, y, [0.5, 0.0], np.eye(2), s, engine=engine, progress=False)
    xs, Ps = kalman_filter(F, G, np.array([[1.0, 0.0]]), Q, R, [0.5, 0.0], np.eye(2), u, y)
    np.testing.assert_allclose(res.x, xs, rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.P_diag, Ps, rtol=1e-9, atol=1e-15)


def test_numba_engine_equals_filterpy_over_2000_steps():
    m, t, u, x, y = single_stage_record(N=2000)
    rng = np.random.default_rng(7)
    x0 = x[0] + rng.normal(0, 1.0, 7)
    s = UKFSettings(Q=1e-4)
    a = run_ukf(m, t, u, y, x0, np.eye(7), s, engine="numba", x_true=x, progress=False)
    b = run_ukf(m, t, u, y, x0, np.eye(7), s, engine="filterpy", x_true=x, progress=False)
    assert len(t) - 1 >= 2000 - 1
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.P_diag, b.P_diag, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.innovation, b.innovation, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.nis, b.nis, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(a.nees, b.nees, rtol=1e-7, atol=1e-9)
    assert a.engine == "numba" and b.engine == "filterpy"


def test_paper_variant_differs_from_julier_but_tracks():
    """The paper's unscented transform is a different filter that still follows the
    truth: its errors, measured by the consistent (Julier) filter's posterior covariance,
    are no larger than a consistent filter's own, i.e. their time average stays below the
    upper chi-square bound of the time-averaged NEES (:func:`_nees_time_bounds`)."""
    from pvdse_helpers.metrics import nees

    m, t, u, x, y = single_stage_record(N=1500)
    a = run_ukf(m, t, u, y, x[0], np.eye(7), UKFSettings(Q=1e-4), store_cov=True, progress=False)
    b = run_ukf(m, t, u, y, x[0], np.eye(7), UKFSettings(Q=1e-4, variant="paper"), progress=False)
    diff = np.abs(a.x - b.x).max()
    assert diff > 1e-6                     # a different filter ...
    e = nees(x, b.x, a.P)
    lo, hi = _nees_time_bounds(e, 7)
    assert e.mean() < hi, (e.mean(), hi)   # ... that still follows the truth


def _integrated_autocorrelation_time(runs):
    """Integrated autocorrelation time [steps] of stationary sequences (one per row):
    ``1 + 2 sum_k rho_k``, the autocorrelation averaged over the rows and summed up to
    its first non-positive lag (Geyer's initial positive sequence). Written here because
    no library of the environment offers it (statsmodels, arviz are not installed)."""
    from scipy.signal import correlate

    runs = np.atleast_2d(np.asarray(runs, float))
    n = runs.shape[1]
    acs = []
    for v in runs:
        v = v - v.mean()
        ac = correlate(v, v, mode="full", method="fft")[n - 1:]
        acs.append(ac / ac[0])
    rho = np.mean(acs, axis=0)
    k = int(np.argmax(rho[1:] <= 0)) + 1
    return 1.0 + 2.0 * rho[1:k].sum()


def _nees_time_bounds(runs, dof, level=0.95):
    """95 % bounds of a NEES or NIS averaged over runs and steps. Successive steps of a
    filter are correlated, so the average of K steps counts as K / tau independent ones
    (tau from the data, :func:`_integrated_autocorrelation_time`): chi-square with
    ``dof * n_runs * K / tau`` degrees of freedom (metrics.time_average_bounds)."""
    from pvdse_helpers.metrics import time_average_bounds

    runs = np.atleast_2d(runs)
    n_eff = max(1, int(runs.shape[1] / _integrated_autocorrelation_time(runs)))
    return time_average_bounds(dof, n_eff, n_runs=runs.shape[0], level=level)


# --------------------------------------------------------------------------- consistency
def test_nees_and_nis_inside_their_bounds_on_the_physics_model():
    """A consistent filter's NEES and NIS, averaged over independent runs and over the
    run's steps, lie inside their chi-square bounds (:func:`_nees_time_bounds`)."""
    seeds, N, q = range(5), 1500, 1e-4
    nees, nis = [], []
    for seed in seeds:
        m, t, u, x, y = single_stage_record(N=N, seed=seed, q=q)
        rng = np.random.default_rng(50 + seed)
        P0 = np.eye(7)
        x0 = x[0] + rng.multivariate_normal(np.zeros(7), P0)   # the initial error is drawn from P0
        r = run_ukf(m, t, u, y, x0, P0, UKFSettings(Q=q), x_true=x, progress=False)
        nees.append(r.nees)
        nis.append(r.nis)
    for values, dof in ((np.array(nees), 7), (np.array(nis), 3)):
        lo, hi = _nees_time_bounds(values, dof)
        assert lo < values.mean() < hi, (dof, values.mean(), lo, hi)
    # the test can fail: a filter that believes in 100 times less process noise than
    # the truth has is overconfident, and its NEES leaves the bounds
    m, t, u, x, y = single_stage_record(N=N, seed=0, q=q)
    bad = run_ukf(m, t, u, y, x[0], np.eye(7), UKFSettings(Q=q / 100), x_true=x, progress=False)
    assert bad.nees.mean() > _nees_time_bounds(bad.nees, 7)[1]


# --------------------------------------------------------------------------- robustness
@pytest.mark.parametrize("engine", ["numba", "filterpy"])
def test_divergence_raises_naming_step_and_state(engine):
    # "b" grows by exp(5000 t) and is not measured: its estimate explodes
    m = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0}, "b": {"b": 5000.0}})
    N = 200
    t = np.arange(N) * DT
    with pytest.raises(FilterDivergedError, match=r"step \d+ .*state b") as info:
        run_ukf(m, t, np.zeros((N, 1)), np.zeros((N, 1)), [0.0, 1.0], np.eye(2),
                UKFSettings(measured=("a",), R=1e-2, Q=0.0), engine=engine, progress=False)
    assert info.value.state == "b" and 1 <= info.value.step < N
    assert info.value.time == pytest.approx(t[info.value.step])


def test_failed_cholesky_retries_with_jitter_and_counts():
    from pvdse_helpers import estimate as est

    singular = np.array([[1.0, 1.0], [1.0, 1.0]])   # PSD, not PD: plain Cholesky fails
    A, L = np.empty((2, 2)), np.empty((2, 2))
    tries = est._sqrt_jitter(singular, 1.0, 1e-12, 8, A, L)
    assert tries >= 1
    np.testing.assert_allclose(L @ L.T, singular, atol=1e-6)
    assert est._sqrt_jitter(-np.eye(2), 1.0, 1e-12, 8, A, L) == -1   # hopeless: reported
    m = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0}, "b": {"b": -1.0}})
    counter = [0]
    ukf = make_filterpy_ukf(m, [0, 0], np.eye(2), UKFSettings(measured=("a",), R=1e-2), counter)
    ukf.points_fn.sqrt(singular)
    assert counter[0] == 1


def test_covariance_stays_symmetric():
    m, t, u, x, y = single_stage_record(N=300)
    r = run_ukf(m, t, u, y, x[0], np.eye(7), UKFSettings(Q=1e-4), store_cov=True, progress=False)
    assert np.array_equal(r.P, np.swapaxes(r.P, 1, 2))
    assert r.jitter_count == 0


# --------------------------------------------------------------------------- switching and adaptive form
def test_schedule_switches_and_equals_augmented_input():
    p = PVParams()
    sysm = get_system("single_stage")
    x0, u0 = operating_point(p)
    N = 1200
    t = np.arange(N) * DT
    u = np.tile(u0, (N, 1))
    t_change = 0.06
    sched = schedule_from_parameters([t_change], [{"Rg": 2.9}], physics_model_for(sysm, p), {"Rg": 3.5})
    assert sched.switch_steps(t) == [1, int(round(t_change / DT)) + 1]
    rng = np.random.default_rng(0)
    y = np.tile(x0[4:7], (N, 1)) + rng.normal(0, 0.1, (N, 3))
    s = UKFSettings(Q=1e-4)
    a = run_ukf(sched, t, u, y, x0, np.eye(7), s, progress=False)
    b = run_ukf(sched, t, u, y, x0, np.eye(7), s, engine="filterpy", progress=False)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-9)
    aug = augmented_physics_model(sysm, p, ("Rg",))
    ua = augment_inputs(t, u, {"Rg": 3.5}, [t_change], [{"Rg": 2.9}])
    c = run_ukf(aug, t, ua, y, x0, np.eye(7), s, progress=False)
    np.testing.assert_allclose(a.x, c.x, rtol=0, atol=1e-8)
    # and the switch matters: without it the estimate differs after the change
    d = run_ukf(sysm.true_model(p), t, u, y, x0, np.eye(7), s, progress=False)
    k = int(t_change / DT) + 5
    assert np.array_equal(a.x[:k - 5], d.x[:k - 5])
    assert np.abs(a.x[k:] - d.x[k:]).max() > 1e-3


def test_augmented_model_is_exact_for_every_rg_and_refuses_nonaffine():
    p = PVParams()
    sysm = get_system("two_stage")
    aug = augmented_physics_model(sysm, p, ("Rg", "Rc"))
    assert aug.input_names == sysm.inputs + ("Rg", "Rc")
    rng = np.random.default_rng(2)
    x = rng.normal(size=(4, 8)) * 50 + [0, 0, 0, 0, 800, 0, 1500, 40]
    u = rng.normal(size=(4, 7)) * 10 + [800, 300, 800, 0, 377, 750, 0.5]
    for rg, rc in [(3.5, 3.5), (2.9, 3.5), (1.0, 5.0)]:
        ua = np.column_stack([u, np.full(4, rg), np.full(4, rc)])
        ref = sysm.true_model(p.with_(Rg=rg, Rc=rc)).rhs(x, u)
        np.testing.assert_allclose(aug.rhs(x, ua), ref, rtol=1e-12, atol=1e-9)
    with pytest.raises(ParameterError, match="Cf"):
        augmented_physics_model(sysm, p, ("Cf",))


# --------------------------------------------------------------------------- bad input
@pytest.fixture
def small():
    m = get_system("single_stage").true_model(PVParams())
    N = 20
    x0, u0 = operating_point()
    return m, np.arange(N) * DT, np.tile(u0, (N, 1)), np.tile(x0[4:7], (N, 1)), x0


def test_bad_inputs_get_clear_errors(small):
    m, t, u, y, x0 = small
    with pytest.raises(ParameterError, match="'R' must be positive definite"):
        UKFSettings(R=[[1e-2, 0, 0], [0, -1e-2, 0], [0, 0, 1e-2]])
    with pytest.raises(ParameterError, match="'R' must be a 3 x 3"):
        UKFSettings(R=np.eye(2))
    with pytest.raises(ParameterError, match="'y' must have shape"):
        run_ukf(m, t, u, y[:, :2], x0, np.eye(7), progress=False)
    with pytest.raises(ParameterError, match="'engine' must be one of"):
        run_ukf(m, t, u, y, x0, np.eye(7), engine="cuda", progress=False)
    with pytest.raises(ParameterError, match="unknown state 'Vab'"):
        run_ukf(m, t, u, y, x0, np.eye(7), UKFSettings(measured=("Vod", "Vab", "Vdc")), progress=False)
    with pytest.raises(ParameterError, match="'variant'"):
        run_ukf(m, t, u, y, x0, np.eye(7), UKFSettings(variant="paper"), engine="filterpy", progress=False)
    with pytest.raises(ParameterError, match="'variant' must be one of"):
        UKFSettings(variant="merwe")
    with pytest.raises(ParameterError, match="'u' must have shape"):
        run_ukf(m, t, u[:, :5], y, x0, np.eye(7), progress=False)
    with pytest.raises(ParameterError, match="'t' must be spaced by dt"):
        run_ukf(m, t * 2, u, y, x0, np.eye(7), progress=False)
    with pytest.raises(ParameterError, match="'P0' must be positive definite"):
        run_ukf(m, t, u, y, x0, np.zeros((7, 7)), progress=False)
    with pytest.raises(ParameterError, match="'Q' must be a 7 x 7"):
        run_ukf(m, t, u, y, x0, np.eye(7), UKFSettings(Q=np.eye(3)), progress=False)
    with pytest.raises(ParameterError, match="ModelSchedule"):
        ModelSchedule((0.0, 0.0), (m, m))


def test_non_finite_truth_or_records_are_named(small):
    m, t, u, y, x0 = small
    xt = np.tile(x0, (len(t), 1))
    xt[5, 2] = np.nan
    with pytest.raises(ParameterError, match=r"'x_true' must be finite; x_true\[5, 2\]"):
        run_ukf(m, t, u, y, x0, np.eye(7), x_true=xt, progress=False)
    y2 = y.copy()
    y2[3, 1] = np.inf
    with pytest.raises(ParameterError, match=r"'y' must be finite or NaN \(a dropout\); y\[3, 1\]"):
        run_ukf(m, t, u, y2, x0, np.eye(7), progress=False)
    u2 = u.copy()
    u2[0, 4] = np.nan
    with pytest.raises(ParameterError, match=r"'u' must be finite; u\[0, 4\]"):
        run_ukf(m, t, u2, y, x0, np.eye(7), progress=False)
