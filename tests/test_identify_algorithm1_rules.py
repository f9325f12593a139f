"""Rules of pvdse_helpers.identify.algorithm1 pinned on small systems: the threshold's
edge cases, the re-fit on a support, the cache of least-squares solutions, the physical
basis of ``coef_map`` and each argument of :class:`Algorithm1` (exact linear data with
known coefficients, a few hundred samples)."""
import inspect
import warnings
from unittest import mock

import numpy as np
import pysindy as ps
import pytest
from sklearn.exceptions import ConvergenceWarning

from pvdse_helpers.claimdata.ledger import load_ledger
from pvdse_helpers.identify import algorithm1 as A
from pvdse_helpers.identify.algorithm1 import Algorithm1, refit_on_support, threshold_relative
from pvdse_helpers.validation import ParameterError

LSTSQ = "pysindy.optimizers.base.np.linalg.lstsq"


def exact(xi, n=300, seed=0, offset=0.0):
    """Library columns (n, L) and their exact derivatives ``theta @ xi.T`` (rows of xi
    are equations)."""
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    theta = np.random.default_rng(seed).standard_normal((n, xi.shape[1])) + offset
    return theta, theta @ xi.T


def three_passes():
    """a, b, d orthonormal, c = d - b, y = 4a + 1.1b + 0.9c: at gamma 4 pass 1 removes c,
    the re-fit on {a, b} gives b = 0.2 (removed in pass 2) and pass 3 keeps {a}."""
    q = np.linalg.qr(np.random.default_rng(4).standard_normal((500, 3)))[0]
    a, b, d = q.T
    theta = np.column_stack([a, b, d - b])
    return theta, (4 * a + 1.1 * b + 0.9 * (d - b))[:, None]


@pytest.fixture
def empty_cache():
    A._LSTSQ.clear()
    yield
    A._LSTSQ.clear()


# ------------------------------------------------------------ threshold_relative
def test_threshold_returns_a_float_copy_of_integer_coefficients():
    coef = [[8, 1, -1, 0]]
    out = threshold_relative(coef, gamma=8)
    assert out.dtype == np.float64
    assert out.tolist() == [[8.0, 1.0, -1.0, 0.0]]           # 1 = 8 / 8 is not below


def test_signed_rule_takes_the_largest_signed_value():
    coef = [[-133.58, -377.0, 38.17]]
    # signed maximum 38.17: every magnitude is at least 38.17 / 8, all kept; the
    # magnitude rule (377 / 8 = 47.1) removes 38.17
    assert threshold_relative(coef, 8, absolute=False).tolist() == coef
    assert threshold_relative(coef, 8).tolist() == [[-133.58, -377.0, 0.0]]


@pytest.mark.parametrize("shape", [(2, 0), (0, 3), (0, 0)])
def test_threshold_of_an_empty_matrix_is_empty(shape):
    out = threshold_relative(np.zeros(shape), gamma=8)
    assert out.shape == shape


# ------------------------------------------------------------ refit_on_support
def test_refit_on_a_support_with_a_zero_column_gives_it_zero():
    rng = np.random.default_rng(1)
    x, z = rng.standard_normal((2, 200))
    raw = np.column_stack([x, np.zeros(200), 1e6 * z])
    y = (2 * x - 3e6 * z)[:, None]
    out = refit_on_support(raw, y, np.ones((1, 3), dtype=bool))
    np.testing.assert_allclose(out, [[2.0, 0.0, -3.0]], rtol=1e-9, atol=0)


def test_refit_leaves_entries_off_the_support_and_empty_rows_zero():
    theta, y = exact([[1.0, 2.0, 3.0], [4.0, 0.0, 5.0]])
    support = np.array([[True, False, True], [False, False, False]])
    out = refit_on_support(theta, y, support)
    s = [0, 2]
    np.testing.assert_allclose(out[0, s], np.linalg.lstsq(theta[:, s], y[:, 0], rcond=None)[0], rtol=1e-12)
    assert out[0, 1] == 0.0 and out[1].tolist() == [0.0, 0.0, 0.0]


# ------------------------------------------------------------ defaults
def test_the_default_gamma_is_table_1s():
    """Algorithm1() thresholds at the gamma of Table 1's entries: a coefficient 1 %
    below max / gamma is removed, one 1 % above it kept."""
    g = {c["gamma"] for c in load_ledger() if c["id"].startswith("table1.")}
    assert len(g) == 1
    g = g.pop()
    theta, y = exact([[1.0, 0.99 / g, 1.01 / g]])
    opt = Algorithm1().fit(theta, y)
    assert (opt.coef_ != 0).tolist() == [[True, False, True]]


def test_the_default_max_iter_is_pysindys():
    default = inspect.signature(ps.optimizers.BaseOptimizer).parameters["max_iter"].default
    assert Algorithm1().max_iter == default


# ------------------------------------------------------------ coef_map
def _centred(xi_phys, seed=2):
    """Physical columns (with offsets), an invertible map M and the fit basis raw @ M:
    ``xi_physical = M @ xi_fit``."""
    raw, y = exact(xi_phys, seed=seed, offset=np.array([5.0, -2.0, 1.0]))
    M = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, -2.0], [0.3, 0.0, 1.0]])
    return raw, y, M, raw @ M


def test_coef_map_thresholds_the_physical_coefficients():
    xi = np.array([[4.0, 0.0, 0.3], [0.0, 2.0, 0.0]])
    raw, y, M, fit_cols = _centred(xi)
    opt = Algorithm1(gamma=8.0, coef_map=M).fit(fit_cols, y)
    np.testing.assert_allclose(opt.coef_lstsq_physical_, xi, atol=1e-9)
    # 0.3 < 4 / 8 is removed in the physical basis, though its fit-basis coefficients are dense
    assert np.all(np.linalg.solve(M, xi.T) != 0)
    np.testing.assert_allclose(opt.coef_physical_, [[4.0, 0.0, 0.0], [0.0, 2.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(opt.coef_, opt.coef_physical_ @ np.linalg.inv(M).T, rtol=1e-12)
    np.testing.assert_allclose(fit_cols @ opt.coef_.T, raw @ opt.coef_physical_.T, rtol=1e-9, atol=1e-9)


def test_coef_map_stls_refits_on_the_physical_columns():
    xi = np.array([[4.0, 0.0, 0.3], [0.0, 2.0, 0.0]])
    raw, y, M, fit_cols = _centred(xi)
    opt = Algorithm1(gamma=8.0, method="stls", coef_map=M).fit(fit_cols, y)
    refit = np.linalg.lstsq(raw[:, [0]], y[:, 0], rcond=None)[0][0]   # 0.3 r2 moves it off 4
    assert abs(refit - 4.0) > 1e-3
    np.testing.assert_allclose(opt.coef_physical_, [[refit, 0.0, 0.0], [0.0, 2.0, 0.0]], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(opt.coef_, opt.coef_physical_ @ np.linalg.inv(M).T, rtol=1e-12)
    assert opt.n_passes_ == 2
    np.testing.assert_allclose(opt.history_[-1], opt.coef_, rtol=1e-12)     # the fit basis


# ------------------------------------------------------------ fit's arguments
def test_sample_weight_is_honoured():
    theta, y = exact([[3.0, -1.0, 0.5]], n=200, seed=3)
    bad = y.copy()
    bad[:40] += 10.0
    w = np.ones(200)
    w[:40] = 0.0
    weighted = Algorithm1(gamma=100.0).fit(theta, bad, sample_weight=w)
    np.testing.assert_allclose(weighted.coef_, [[3.0, -1.0, 0.5]], rtol=1e-9)


@pytest.mark.parametrize("kw", [{}, {"normalize_columns": True}])
def test_an_unknown_fit_keyword_is_refused(kw, empty_cache):
    theta, y = exact([[1.0, 2.0]])
    with pytest.raises(TypeError, match="not_an_option"):
        Algorithm1(**kw).fit(theta, y, not_an_option=1)


def test_invalid_max_iter_set_after_construction_is_named():
    theta, y = exact([[1.0, 2.0]])
    for bad, why in ((0, r"in \[1, "), (2.5, "a whole number")):
        opt = Algorithm1()
        opt.set_params(max_iter=bad)
        with pytest.raises(ParameterError, match=r"parameter 'max_iter' must be " + why):
            opt.fit(theta, y)


def test_an_integer_initial_guess_gives_float_least_squares():
    theta, y = exact([[1.0, 2.0, 0.1]])
    opt = Algorithm1(gamma=1.5, initial_guess=np.array([[1, 3, 2]])).fit(theta, y)
    assert opt.coef_lstsq_physical_.dtype == np.float64 and opt.coef_lstsq_.dtype == np.float64
    assert opt.coef_lstsq_physical_.tolist() == [[1.0, 3.0, 2.0]]


# ------------------------------------------------------------ the cache of least squares
def test_the_same_library_with_other_derivatives_is_solved_anew(empty_cache):
    theta, y1 = exact([[1.0, 2.0, 3.0]])
    y2 = theta @ np.array([[-4.0, 0.0, 1.0]]).T
    Algorithm1(gamma=100.0).fit(theta, y1)
    np.testing.assert_allclose(Algorithm1(gamma=100.0).fit(theta, y2).coef_, [[-4.0, 0.0, 1.0]], atol=1e-9)


def test_data_of_other_shapes_with_the_same_bytes_are_not_confused(empty_cache):
    buf = np.random.default_rng(6).standard_normal(120)
    x1, y1 = buf[:60].reshape(30, 2), buf[60:].reshape(30, 2)
    x2, y2 = buf[:60].reshape(20, 3), buf[60:].reshape(20, 3)
    Algorithm1().fit(x1, y1)
    opt = Algorithm1().fit(x2, y2)
    np.testing.assert_allclose(opt.coef_lstsq_, np.linalg.lstsq(x2, y2, rcond=None)[0].T, rtol=1e-10)


def test_integer_data_share_the_solve_of_the_same_float_data(empty_cache):
    rng = np.random.default_rng(7)
    theta = rng.integers(-5, 6, size=(100, 3))
    y = theta @ np.array([[2], [-1], [3]])
    first = Algorithm1(gamma=100.0).fit(theta, y).coef_
    with mock.patch(LSTSQ, side_effect=np.linalg.lstsq) as spy:
        again = Algorithm1(gamma=100.0).fit(theta.astype(float), y.astype(float)).coef_
    assert spy.call_count == 0
    np.testing.assert_array_equal(again, first)


def test_the_cache_keeps_the_latest_fits_and_drops_the_oldest(empty_cache):
    data = [exact([[1.0, 2.0]], n=50, seed=s) for s in range(A._LSTSQ_SIZE + 1)]
    for theta, y in data:
        Algorithm1().fit(theta, y)
    assert len(A._LSTSQ) == A._LSTSQ_SIZE
    with mock.patch(LSTSQ, side_effect=np.linalg.lstsq) as spy:
        for theta, y in data[1:]:
            Algorithm1().fit(theta, y)
        assert spy.call_count == 0                   # the latest _LSTSQ_SIZE are remembered
        Algorithm1().fit(*data[0])
        assert spy.call_count == 1                   # the oldest was dropped


# ------------------------------------------------------------ the passes of stls
def test_verbose_prints_every_pass_with_its_support_size(capsys):
    theta, y = three_passes()
    opt = Algorithm1(gamma=4.0, method="stls", verbose=True).fit(theta, y)
    lines = capsys.readouterr().out.splitlines()
    first = int(np.count_nonzero(threshold_relative(opt.coef_lstsq_physical_, 4.0)))
    sizes = [first] + [int(np.count_nonzero(h)) for h in opt.history_[1:]]
    assert len(lines) == opt.n_passes_ == 3
    assert lines == [f"Algorithm1 pass {k + 1}: {n} terms kept" for k, n in enumerate(sizes)]
    assert sizes == [2, 1, 1]


def test_max_iter_counts_the_first_pass():
    theta, y = three_passes()
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        opt = Algorithm1(gamma=4.0, method="stls", max_iter=3).fit(theta, y)   # pass 3 confirms
    assert opt.n_passes_ == 3
    msg = (r"^Algorithm1 \(stls\) stopped at max_iter = 2 passes with its support still changing "
           r"\(at max_iter = 1 no re-fit is done\); raise max_iter$")
    with pytest.warns(ConvergenceWarning, match=msg):
        opt = Algorithm1(gamma=4.0, method="stls", max_iter=2).fit(theta, y)
    assert opt.n_passes_ == 2
    np.testing.assert_allclose(opt.coef_, [[4.0, 0.0, 0.0]], atol=1e-12)
