"""The filter's settings (pvdse_helpers.estimate.settings): each check refuses a value
just outside its range naming the parameter and the range, and takes the bound itself;
covariances are read as scalar, diagonal or matrix; the sigma-point weights have the
moments their definitions give; the settings table and the divergence error say what
they hold."""
import re
from fractions import Fraction

import numpy as np
import pytest
from scipy.stats import chi2, norm

from pvdse_helpers.estimate import FilterDivergedError, UKFSettings, sigma_weights
from pvdse_helpers.estimate.settings import ADAPT, ROBUST_UPDATES, _as_cov
from pvdse_helpers.validation import ParameterError


# --------------------------------------------------------------------------- covariances
def test_a_scalar_a_vector_and_a_matrix_are_read_as_covariances():
    np.testing.assert_array_equal(_as_cov("R", 2.0, 3, definite=True), 2.0 * np.eye(3))
    np.testing.assert_array_equal(_as_cov("R", [1.0, 2.0, 3.0], 3, definite=True), np.diag([1.0, 2.0, 3.0]))
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    np.testing.assert_array_equal(_as_cov("R", M, 2, definite=True), M)
    np.testing.assert_array_equal(_as_cov("R", [[2, 1], [1, 2]], 2, definite=True), [[2.0, 1.0], [1.0, 2.0]])


def test_a_covariance_is_returned_read_only_and_exactly_symmetric():
    M = np.array([[1.0, 0.3], [0.3 * (1 + 1e-13), 1.0]])          # symmetric to rounding: taken
    a = _as_cov("Q", M, 2, definite=False)
    assert not a.flags.writeable
    np.testing.assert_array_equal(a, a.T)
    np.testing.assert_array_equal(a, 0.5 * (M + M.T))
    assert a is not M


def test_the_shape_of_a_covariance_is_checked_naming_it():
    with pytest.raises(ParameterError, match=r"parameter 'R' as a diagonal must have 3 entries, got shape \(2,\)"):
        _as_cov("R", [1.0, 2.0], 3, definite=True)
    with pytest.raises(ParameterError, match=r"parameter 'Q' must be a 3 x 3 matrix, got shape \(2, 2\)"):
        _as_cov("Q", np.eye(2), 3, definite=False)
    with pytest.raises(ParameterError, match=r"parameter 'Q' must be a 2 x 2 matrix, got shape \(2, 2, 1\)"):
        _as_cov("Q", np.ones((2, 2, 1)), 2, definite=False)


@pytest.mark.parametrize("bad", [np.nan, np.inf, [1.0, np.nan], [[1.0, np.inf], [np.inf, 1.0]]])
def test_a_non_finite_covariance_is_refused(bad):
    with pytest.raises(ParameterError, match="parameter 'R' must be finite"):
        _as_cov("R", bad, 2, definite=True)


def test_the_entries_may_be_any_real_numbers():
    np.testing.assert_array_equal(_as_cov("R", [Fraction(1, 2), Fraction(3, 2)], 2, definite=True),
                                  np.diag([0.5, 1.5]))
    np.testing.assert_array_equal(_as_cov("R", [[Fraction(1), Fraction(0)], [Fraction(0), Fraction(2)]], 2,
                                          definite=True), np.diag([1.0, 2.0]))


@pytest.mark.parametrize("M", [[[1.0, 0.0], [1e-6, 1.0]],            # off by a relative 1e-6
                               [[1.0, 0.5], [0.5 * (1 + 1e-9), 1.0]],
                               [[1e-3, 1e-4], [0.0, 1e-3]],           # small entries: no absolute tolerance
                               [[1e-9, 1e-10], [0.0, 1e-9]]])
def test_an_asymmetric_covariance_is_refused(M):
    with pytest.raises(ParameterError, match="parameter 'R' must be symmetric"):
        _as_cov("R", M, 2, definite=False)


def test_definiteness_is_checked_at_its_edge():
    # positive definite: an eigenvalue 0 is refused, the smallest eigenvalue given
    with pytest.raises(ParameterError, match="parameter 'R' must be positive definite, its smallest eigenvalue is 0"):
        _as_cov("R", np.diag([1.0, 0.0]), 2, definite=True)
    with pytest.raises(ParameterError, match=f"smallest eigenvalue is {-0.02:.3g}$"):
        _as_cov("R", np.diag([1.0, -0.02]), 2, definite=True)
    np.testing.assert_array_equal(_as_cov("R", np.diag([1.0, 0.5]), 2, definite=True), np.diag([1.0, 0.5]))
    np.testing.assert_array_equal(_as_cov("R", np.diag([1.0, 1e-300]), 2, definite=True), np.diag([1.0, 1e-300]))
    # semi-definite: zero (even all of it) is taken, a negative eigenvalue beyond
    # 1e-12 of the largest magnitude is refused
    np.testing.assert_array_equal(_as_cov("Q", 0.0, 2, definite=False), np.zeros((2, 2)))
    _as_cov("Q", np.diag([1.0, -1e-13]), 2, definite=False)
    _as_cov("Q", np.diag([1.0, -1e-12]), 2, definite=False)            # the edge itself is taken
    _as_cov("Q", np.diag([1e6, -1e-7]), 2, definite=False)            # the scale is the largest |eigenvalue|
    with pytest.raises(ParameterError, match=f"parameter 'Q' must be positive semi-definite, its smallest "
                                             f"eigenvalue is {-1e-7:.3g}"):
        _as_cov("Q", np.diag([1.0, -1e-7]), 2, definite=False)
    with pytest.raises(ParameterError, match="semi-definite"):
        _as_cov("Q", np.diag([1.0, -1e-11]), 2, definite=False)
    with pytest.raises(ParameterError, match="semi-definite"):
        _as_cov("Q", np.diag([1e-20, -1e-20]), 2, definite=False)   # the largest |eigenvalue| is the negative one


# --------------------------------------------------------------------------- the checks
def _refused(name, rng, **kw):
    with pytest.raises(ParameterError, match=rf"parameter '{name}' must be in {rng}, got "):
        UKFSettings(**kw)


@pytest.mark.parametrize("name, rng, inside, outside", [
    ("dt", r"\(0, inf\)", [1e-300, 1e3], [0.0, -1e-4]),
    ("kappa", r"\[0, 100\]", [0.0, 100.0], [-1e-9, 100.000001]),
    ("jitter", r"\(0, 0.001\]", [1e-300, 1e-3], [0.0, 1.000001e-3, 2e-3]),
    ("max_jitter_tries", r"\[0, 30\]", [0, 30], [-1, 31]),
    ("divergence_bound", r"\(0, inf\)", [1e-300], [0.0]),
    ("robust_alpha", r"\(0, 0.5\]", [1e-300, 0.5], [0.0, 0.500001]),
    ("adapt_forgetting", r"\(0, 1\)", [1e-12, 1 - 1e-12], [0.0, 1.0]),
    ("adapt_window", r"\[2, 1000000\]", [2, 10 ** 6], [1, 10 ** 6 + 1]),
    ("adapt_floor", r"\(0, 1\]", [1e-300, 1.0], [0.0, 1.000001]),
])
def test_each_range_is_checked_at_its_bounds(name, rng, inside, outside):
    for v in inside:
        assert getattr(UKFSettings(**{name: v}), name) == v
    for v in outside:
        _refused(name, rng, **{name: v})


@pytest.mark.parametrize("name, value", [("max_jitter_tries", 2.5), ("adapt_window", 10.5)])
def test_counts_must_be_whole(name, value):
    with pytest.raises(ParameterError, match=f"parameter '{name}' must be a whole number"):
        UKFSettings(**{name: value})


@pytest.mark.parametrize("name, good, bad", [
    ("variant", ("julier", "paper"), "merwe"),
    ("robust", ROBUST_UPDATES, "tukey"),
    ("adapt", ADAPT, "kalman"),
    ("adapt_noise", ("both", "Q", "R"), "P"),
    ("adapt_R_statistic", ("residual", "innovation"), "posterior"),
])
def test_each_choice_is_checked(name, good, bad):
    for v in good:
        assert getattr(UKFSettings(**{name: v}), name) == v
    with pytest.raises(ParameterError, match=rf"parameter '{name}' must be one of \[.*'{good[-1]}'\], got '{bad}'"):
        UKFSettings(**{name: bad})


def test_the_measured_states_are_a_non_empty_tuple_without_repeats():
    s = UKFSettings(measured=["Vdc"], R=2.0)
    assert s.measured == ("Vdc",)
    np.testing.assert_array_equal(s.R, [[2.0]])
    assert UKFSettings(measured=("Vod", "Vdc")).R.shape == (2, 2)
    for bad in ("Vdc", (), []):
        with pytest.raises(ParameterError, match=re.escape("parameter 'measured' must be a non-empty tuple of "
                                                           f"state names, got {bad!r}")):
            UKFSettings(measured=bad)
    with pytest.raises(ParameterError, match=r"parameter 'measured' names a state twice: \('Vod', 'Vod'\)"):
        UKFSettings(measured=("Vod", "Vod"))


def test_R_must_be_positive_definite_and_is_stored_as_a_matrix():
    np.testing.assert_array_equal(UKFSettings().R, 1e-2 * np.eye(3))
    with pytest.raises(ParameterError, match="parameter 'R' must be positive definite"):
        UKFSettings(R=np.diag([1.0, 1.0, 0.0]))


def test_an_adapted_scalar_Q_must_be_positive():
    for adapt in ("sage_husa", "matching"):
        with pytest.raises(ParameterError, match=f"parameter 'Q' must be positive when adapt = '{adapt}' "
                                                 r"\(the floor is a fraction of it\), got 0.0"):
            UKFSettings(adapt=adapt, Q=0.0)
        assert UKFSettings(adapt=adapt, Q=1e-300).Q == 1e-300
    assert UKFSettings(Q=0.0).Q == 0.0                       # not adapted: no process noise is allowed
    assert UKFSettings(adapt="matching", Q=np.diag([1e-4, 1e-4])).Q.shape == (2, 2)   # checked by q_matrix


def test_q_matrix_is_definite_when_adapted_only():
    np.testing.assert_array_equal(UKFSettings(Q=0.0).q_matrix(3), np.zeros((3, 3)))
    np.testing.assert_array_equal(UKFSettings(Q=[1.0, 2.0]).q_matrix(2), np.diag([1.0, 2.0]))
    singular = np.diag([1e-4, 0.0])
    np.testing.assert_array_equal(UKFSettings(Q=singular).q_matrix(2), singular)
    with pytest.raises(ParameterError, match="parameter 'Q' must be positive definite"):
        UKFSettings(Q=singular, adapt="sage_husa").q_matrix(2)
    with pytest.raises(ParameterError, match="parameter 'Q' must be a 3 x 3"):
        UKFSettings(Q=singular).q_matrix(3)


@pytest.mark.parametrize("m, alpha", [(1, 0.05), (3, 0.01), (2, 0.5)])
def test_the_robust_threshold_is_the_chi_square_quantile(m, alpha):
    measured = ("Vod", "Voq", "Vdc")[:m]
    for mode, robust in enumerate(ROBUST_UPDATES):
        got_mode, c2 = UKFSettings(measured=measured, robust=robust, robust_alpha=alpha).robust_threshold()
        assert got_mode == mode and isinstance(c2, float)
        np.testing.assert_allclose(chi2.sf(c2, m), alpha, rtol=1e-9)
    if m == 1:                                   # the square of the two-sided normal quantile
        np.testing.assert_allclose(c2, norm.ppf(1 - alpha / 2) ** 2, rtol=1e-9)


# --------------------------------------------------------------------------- the table
def test_the_settings_table_says_what_the_settings_hold():
    rows = UKFSettings().as_rows()
    S = UKFSettings.SOURCES
    assert rows == [
        ("time step [s]", "0.0001", S["dt"]),
        ("measured states", "Vod, Voq, Vdc", S["measured"]),
        ("measurement-noise covariance R [V\u00b2]", "0.01 I", S["R"]),
        ("process-noise covariance Q [A\u00b2 or V\u00b2 per step]", "1e-06 I", S["Q"]),
        ("\u03ba of the sigma points [1]", "0.5", S["kappa"]),
        ("unscented-transform variant", "julier", S["variant"]),
        ("relative jitter when a Cholesky factorisation fails [1]", "1e-12", S["jitter"]),
        ("update", "plain", S["robust"]),
        ("noise adaptation", "none", S["adapt"]),
    ]
    rows = dict((r[0], r[1]) for r in UKFSettings(R=np.diag([1.0, 1.0, 2.0]), Q=np.eye(7), robust="huber",
                                                   robust_alpha=0.05).as_rows(7))
    assert rows["measurement-noise covariance R [V\u00b2]"] == "matrix"
    assert rows["process-noise covariance Q [A\u00b2 or V\u00b2 per step]"] == "matrix"
    assert rows["update"] == "Huber-type (\u03b1 = 0.05)"
    rows = dict((r[0], r[1]) for r in UKFSettings(R=2.0, robust="gate").as_rows())
    assert rows["measurement-noise covariance R [V\u00b2]"] == "2 I"
    assert rows["update"] == "chi-square gate (\u03b1 = 0.01)"


def test_the_adaptation_in_words_names_its_parameters():
    assert UKFSettings().adapt_text() == "none"
    assert UKFSettings(adapt="sage_husa").adapt_text() == "sage_husa (both, b = 0.999, floor 0.0001)"
    assert (UKFSettings(adapt="matching", adapt_noise="R", adapt_window=50, adapt_floor=0.01,
                        adapt_R_statistic="innovation").adapt_text()
            == "matching (R, window 50 updates, floor 0.01, R from the innovation)")


# --------------------------------------------------------------------------- sigma points
def test_the_default_weights_are_julier_s_at_kappa_one_half():
    a, b = sigma_weights(3), sigma_weights(3, 0.5, "julier")
    assert a[0] == b[0] and a[4] == b[4]
    for x, y in zip(a[1:4], b[1:4]):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("kappa", [0.0, 2.0, 3.0])
def test_julier_s_weights_give_the_mean_and_covariance(kappa):
    n = 4
    c, wm, wcx, wcy, redraw = sigma_weights(n, kappa, "julier")
    assert c == n + kappa and isinstance(c, float) and redraw is True
    assert wm.shape == (2 * n + 1,)
    np.testing.assert_allclose(wm.sum(), 1.0, rtol=1e-14)
    assert wm[0] == kappa / (n + kappa)
    np.testing.assert_allclose(wm[1:], 0.5 / (n + kappa), rtol=1e-15)
    np.testing.assert_array_equal(wcx, wm)
    np.testing.assert_array_equal(wcy, wm)
    wm[1] = -1.0                                   # the three are arrays of their own
    assert wcx[1] != -1.0 and wcy[1] != -1.0
    rng = np.random.default_rng(1)
    M = rng.normal(size=(n, n))
    P, x = M @ M.T + np.eye(n), rng.normal(size=n)
    L = np.linalg.cholesky(c * P)
    d = np.vstack([np.zeros(n), L.T, -L.T])
    np.testing.assert_allclose(d.T @ np.diag(wcx) @ d, P, rtol=1e-12)


def test_the_paper_s_weights_follow_its_equations():
    n = 3
    c, wm, wcx, wcy, redraw = sigma_weights(n, 7.0, "paper")      # kappa is not used
    assert c == 3.0 and isinstance(c, float) and redraw is False
    assert wm.shape == wcx.shape == wcy.shape == (7,)
    np.testing.assert_allclose(wm, np.full(7, 1 / 7), rtol=1e-15)
    assert wcx[0] == 0.0
    np.testing.assert_allclose(wcx[1:], 1 / 6, rtol=1e-15)
    np.testing.assert_array_equal(wcy, wm)
    wm[0] = -1.0
    assert wcy[0] != -1.0


def test_sigma_weights_refuse_an_unknown_variant():
    with pytest.raises(ParameterError, match=r"parameter 'variant' must be one of \['julier', 'paper'\], got 'merwe'"):
        sigma_weights(3, 0.5, "merwe")


def test_the_divergence_error_carries_its_step_time_and_state():
    e = FilterDivergedError("the filter diverged", 12, 0.0012, "Vdc")
    assert str(e) == "the filter diverged"
    assert (e.step, e.time, e.state) == (12, 0.0012, "Vdc")
    assert isinstance(e, RuntimeError)
