"""The numerical core pinned by what its definitions mean, not by values copied from a run:
the error definitions on awkward data, observability under changes of units and of state
order, the sigma points' moments, the robust update's documented quantile and its
down-weighted share on clean data, and identification's input alignments on a known
linear system."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import stats

from pvdse_helpers import metrics
from pvdse_helpers import observability as obs
from pvdse_helpers.validation import ParameterError

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


# ------------------------------------------------------------------ error definitions
def test_error_definitions_on_worked_cases_with_signs_and_zero_means():
    # a zero-mean state: its "nominal" is mean |x| (here 2), not |mean x| (0)
    x = np.array([[2.0, 10.0], [-2.0, 10.0], [2.0, 10.0], [-2.0, 10.0]])
    e = np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    assert metrics.rmse_over_nominal(x, x + e) == pytest.approx((1.0 / 2.0 + 0.0) / 2)
    assert metrics.mean_abs_over_nominal(x, x - e) == pytest.approx(0.25)
    with pytest.raises(ParameterError, match="range of a state"):
        metrics.rmse_over_range(x, x + e)               # the second state is constant
    # the relative norm: |e| / |x| per step
    assert metrics.mean_relative_norm([[3.0, 4.0]], [[3.0, 4.5]]) == pytest.approx(0.1)
    assert metrics.frobenius_ratio(x, x) == 0.0
    with pytest.raises(ParameterError, match="finite"):
        metrics.mean_relative_norm([[1.0, np.nan]], [[1.0, 1.0]])
    with pytest.raises(ParameterError, match=r"\|\|x_k\|\|"):
        metrics.mean_relative_norm([[0.0, 0.0]], [[1.0, 1.0]])


@settings(max_examples=40, deadline=None)
@given(arrays(float, (12, 3), elements=st.floats(0.5, 100)), arrays(float, (12, 3), elements=finite),
       st.floats(1e-3, 1e3))
def test_every_error_definition_is_scale_invariant_and_zero_at_the_truth(x, e, c):
    x = x * np.where(np.arange(12)[:, None] % 2, 1.0, -1.0)     # signs vary
    x[0] += 1.0                                                   # no constant column
    for name, (fn, _) in metrics.NORMALISED_ERRORS.items():
        assert fn(x, x) == 0.0, name
        a = fn(x, x + e)
        assert a >= 0
        assert fn(c * x, c * (x + e)) == pytest.approx(a, rel=1e-9, abs=1e-12), name


# ------------------------------------------------------------------ observability
def _system(seed, n=5):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    C = np.zeros((2, n))
    C[0, 0], C[1, n - 1] = 1.0, 1.0
    return A, C


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), arrays(float, 5, elements=st.floats(1e-2, 1e2)))
def test_scale_is_a_change_of_units_x_equals_diag_s_xbar(seed, s):
    """``rank_test(A, C, scale=s)`` is the test of the system in the units x = diag(s) x̄:
    A_bar = T^-1 A T, C_bar = C T (a transposed scaling fails this)."""
    A, C = _system(seed)
    T = np.diag(s)
    scaled = obs.rank_test(A, C, scale=s)
    explicit = obs.rank_test(np.linalg.solve(T, A @ T), C @ T)
    np.testing.assert_allclose(scaled.singular_values, explicit.singular_values, rtol=1e-7, atol=1e-12)
    assert scaled.rank == explicit.rank


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.permutations(range(5)))
def test_rank_and_singular_values_do_not_depend_on_the_state_order(seed, perm):
    A, C = _system(seed)
    Pm = np.eye(5)[list(perm)]
    a, b = obs.rank_test(A, C), obs.rank_test(Pm @ A @ Pm.T, C @ Pm.T)
    assert a.rank == b.rank
    np.testing.assert_allclose(a.singular_values, b.singular_values, rtol=1e-8, atol=1e-13)


def test_an_unmeasured_decoupled_state_is_unobservable_whatever_its_units():
    A = np.diag([-1.0, -2.0, -3.0])
    A[0, 1] = 1.0
    C = np.array([[1.0, 0.0, 0.0]])
    for s in (None, np.array([1.0, 1e3, 1e-3])):
        t = obs.rank_test(A, C, scale=s)
        assert t.rank == 2 and np.allclose(t.unobservable_modes.real, [-3.0])


# ------------------------------------------------------------------ sigma points
@settings(max_examples=30, deadline=None)
@given(st.integers(2, 8), st.integers(0, 10_000))
def test_julier_points_reproduce_mean_and_covariance_exactly(n, seed):
    from filterpy.kalman import JulierSigmaPoints

    from pvdse_helpers.estimate import UKFSettings, sigma_weights

    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    P = M @ M.T + n * np.eye(n)
    x = rng.normal(size=n) * 10
    kappa = UKFSettings().kappa
    pts = JulierSigmaPoints(n, kappa=kappa)
    sig = pts.sigma_points(x, P)
    np.testing.assert_allclose(pts.Wm @ sig, x, rtol=1e-12, atol=1e-10)
    d = sig - x
    np.testing.assert_allclose((pts.Wc[:, None] * d).T @ d, P, rtol=1e-10, atol=1e-10)
    # the package's weights are filterpy's: 2n + 1 equal ones at kappa = 1/2
    c, Wm, Wcx, Wcy, _ = sigma_weights(n, kappa)
    np.testing.assert_allclose(Wm, pts.Wm, rtol=1e-12)
    np.testing.assert_allclose(Wcx, pts.Wc, rtol=1e-12)
    assert c == pytest.approx(n + kappa) and np.allclose(Wm, 1 / (2 * n + 1))


# ------------------------------------------------------------------ robust updates
def test_robust_threshold_is_the_documented_chi_square_quantile():
    from pvdse_helpers.estimate import UKFSettings

    for alpha in (0.01, 0.05, 0.2):
        for m in (1, 3):
            s = UKFSettings(measured=("Vod", "Voq", "Vdc")[:m], R=1e-2, robust="huber", robust_alpha=alpha)
            mode, c2 = s.robust_threshold()
            assert mode == 1 and c2 == pytest.approx(stats.chi2.ppf(1 - alpha, m), rel=1e-12)
    assert UKFSettings(robust="gate").robust_threshold()[0] == 2


def test_down_weighted_share_on_clean_data_is_alpha_within_its_binomial_spread():
    """On a linear system with known noise (a consistent filter) the Huber-type update
    down-weights the share alpha of the updates, within 4 binomial standard deviations
    (the NIS steps are independent there)."""
    from pvdse_helpers.estimate import UKFSettings, run_ukf
    from pvdse_helpers.features import FeatureModel

    rng = np.random.default_rng(5)
    dt, N, alpha = 1e-2, 20_000, 0.05
    m = FeatureModel.from_terms(("x", "v"), ("a",), {"x": {"v": 1.0}, "v": {"x": -4.0, "v": -0.4, "a": 1.0}})
    q, r = 1e-4, 1e-2
    t = np.arange(N) * dt
    u = np.sin(0.7 * t)[:, None]
    x = np.zeros((N, 2))
    for k in range(1, N):
        x[k] = x[k - 1] + dt * m.rhs(x[k - 1], u[k - 1]) + rng.normal(0, math.sqrt(q), 2)
    y = x[:, :1] + rng.normal(0, math.sqrt(r), (N, 1))
    s = UKFSettings(dt=dt, measured=("x",), R=[[r]], Q=q, robust="huber", robust_alpha=alpha)
    res = run_ukf(m, t, u, y, x[0], np.eye(2) * 1e-2, s, engine="numba", progress=False)
    w = res.weight[500:]
    share = float(np.mean(w < 1.0))
    sd = math.sqrt(alpha * (1 - alpha) / len(w))
    assert abs(share - alpha) < 4 * sd, (share, alpha, sd)


# ------------------------------------------------------------------ identification options
@pytest.mark.parametrize("alignment", ["none", "zoh"])
def test_input_alignments_recover_a_known_linear_system(alignment):
    """A linear system sampled two ways: inputs continuous in time (alignment "none" is
    right) and inputs held over each step, a discrete controller's (alignment "zoh",
    which averages adjacent input samples, is right). Each alignment recovers A and B on
    its own kind of data within 0.5 %; "none" on held inputs is visibly worse in B."""
    from scipy.integrate import solve_ivp
    from scipy.signal import cont2discrete

    from pvdse_helpers.identify import identify

    a, b, dt, N = 3.0, 2.0, 1e-3, 4000
    t = np.arange(N) * dt
    A = np.array([[0.0, 1.0], [-a * a, -0.3 * a]])
    B = np.array([[0.0], [b]])
    uf = lambda tt: np.sin(2 * np.pi * 2 * tt) + 0.6 * np.sin(2 * np.pi * 5.3 * tt + 1)
    if alignment == "none":
        sol = solve_ivp(lambda tt, z: A @ z + B[:, 0] * uf(tt), (0, t[-1]), [0.0, 0.0], t_eval=t,
                        rtol=1e-11, atol=1e-13)
        x, u = sol.y.T, uf(t)
    else:
        Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
        u = uf(t)
        x = np.zeros((N, 2))
        for k in range(1, N):
            x[k] = Ad @ x[k - 1] + Bd[:, 0] * u[k - 1]
    fit = identify(x, u[:, None], dt, ["p", "v"], ["u"], library="linear", selection="gamma",
                   gamma=100, method="stls", savgol_window=21, input_alignment=alignment)
    xi = fit.model
    assert xi.coefficient("v", "p") == pytest.approx(1.0, rel=5e-3)
    assert xi.coefficient("p", "v") == pytest.approx(-a * a, rel=5e-3)
    assert xi.coefficient("u", "v") == pytest.approx(b, rel=5e-3)
    if alignment == "zoh":
        wrong = identify(x, u[:, None], dt, ["p", "v"], ["u"], library="linear", selection="gamma",
                         gamma=100, method="stls", savgol_window=21, input_alignment="none")
        err_wrong = abs(wrong.model.coefficient("u", "v") - b) / b
        err_right = abs(xi.coefficient("u", "v") - b) / b
        assert err_wrong > 3 * err_right


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (7, 2), elements=st.floats(-10, 10)),
       arrays(np.float64, (7, 1), elements=st.floats(-5, 5)),
       st.floats(1e-4, 1e-1))
def test_euler_residual_covariance_is_its_defining_formula(x, u, dt):
    """Cov of r_k = x[k+1] - x[k] - dt f(x[k], u[k]) (the step's start, not its end),
    written out: mean, then the sum of outer products over n - 1."""
    from pvdse_helpers.features import FeatureModel
    from pvdse_helpers.microgrid.estimation import euler_residual_cov

    m = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -2.0, "b": 1.0, "u": 3.0},
                                                    "b": {"a": 0.5, "b": -1.0}})
    f = np.column_stack([-2.0 * x[:-1, 0] + x[:-1, 1] + 3.0 * u[:-1, 0],
                         0.5 * x[:-1, 0] - x[:-1, 1]])
    r = x[1:] - x[:-1] - dt * f
    c = r - r.mean(axis=0)
    expected = c.T @ c / (len(r) - 1)
    np.testing.assert_allclose(euler_residual_cov(m, x, u, dt), expected, rtol=1e-9, atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(1e-3, 10.0))
def test_identification_noise_is_the_draw_its_docstring_names(seed, std):
    """IdentificationSettings.add_noise: ``x + std`` times a standard normal draw of the
    stream ``(seed, "ident_noise")``, that is numpy's SeedSequence of ``seed`` with the
    purpose's code as its spawn key, the one draw the case studies share."""
    from pvdse_helpers.identify import estimation_settings
    from pvdse_helpers.seeding import PURPOSES

    s = estimation_settings("single_stage", ident_noise_std=std)
    x = np.linspace(0.0, 1.0, 24).reshape(8, 3)
    stream = np.random.SeedSequence(seed, spawn_key=(PURPOSES["ident_noise"],))
    expected = x + std * np.random.default_rng(stream).standard_normal(x.shape)
    np.testing.assert_array_equal(s.add_noise(x, seed), expected)
    np.testing.assert_array_equal(estimation_settings("single_stage", ident_noise_std=0.0).add_noise(x, seed), x)
