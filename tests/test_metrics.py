"""Named error definitions and the chi-square consistency bounds."""
import numpy as np
import pytest
from scipy import stats

from pvdse_helpers import metrics
from pvdse_helpers.validation import ParameterError


def test_definitions_on_a_worked_example():
    x = np.array([[3.0, 4.0], [6.0, 8.0]])          # ||x_k|| = 5, 10
    xh = x + np.array([[0.0, 1.0], [2.0, 0.0]])     # ||e_k|| = 1, 2
    assert metrics.mean_relative_norm(x, xh) == pytest.approx(0.2)
    assert metrics.frobenius_ratio(x, xh) == pytest.approx(np.sqrt(5 / 125))
    rmse = np.sqrt([2.0, 0.5])                      # per state: e = (0, 2), (1, 0)
    assert metrics.rmse_over_range(x, xh) == pytest.approx(np.mean(rmse / [3.0, 4.0]))
    assert metrics.rmse_over_nominal(x, xh) == pytest.approx(np.mean(rmse / [4.5, 6.0]))
    assert metrics.mean_abs_over_nominal(x, xh) == pytest.approx(np.mean([1.0 / 4.5, 0.5 / 6.0]))


def test_relative_error_series_is_the_mean_relative_norm_per_step():
    x = np.ones((5, 2)) * [3.0, 4.0]
    xh = x.copy()
    xh[3:] += [0.0, 0.5]
    s = metrics.relative_error_series(x, xh)
    assert np.allclose(s, [0, 0, 0, 0.1, 0.1])
    assert np.allclose(metrics.relative_error_series(x, xh, start=3), [0.1, 0.1])
    assert metrics.mean_relative_norm(x, xh) == pytest.approx(s.mean())
    with pytest.raises(ParameterError, match="x_k"):
        metrics.relative_error_series(np.zeros((3, 2)), np.ones((3, 2)))


def test_perfect_estimate_is_zero_and_units_cancel():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(100, 4)) + 10
    xh = x + rng.normal(scale=0.1, size=x.shape)
    for name in metrics.NORMALISED_ERRORS:
        assert metrics.normalised_error(name, x, x) == 0.0
        # the same error in other units (kV instead of V) gives the same number
        assert metrics.normalised_error(name, x / 1000, xh / 1000) == pytest.approx(
            metrics.normalised_error(name, x, xh), rel=1e-12)
    all_ = metrics.normalised_errors(x, xh)
    assert set(all_) == set(metrics.NORMALISED_ERRORS)
    table = metrics.definitions_table()
    assert list(table["name in pvdse_helpers.metrics"]) == list(metrics.NORMALISED_ERRORS)
    assert list(table.index) == [metrics.ERROR_LABELS[k] for k in metrics.NORMALISED_ERRORS]
    assert table.index.is_unique and "_" not in "".join(table.index)   # words, not code names


def test_definitions_disagree_where_states_differ_in_scale():
    # a large voltage estimated well and a small current estimated badly: the vector
    # norm hides the current, the per-state definitions do not
    N = 200
    x = np.column_stack([np.full(N, 1500.0), np.full(N, 2.0) + np.sin(np.arange(N))])
    xh = x + np.column_stack([np.full(N, 0.1), np.full(N, 1.0)])
    e = metrics.normalised_errors(x, xh)
    assert e["mean_relative_norm"] < 1e-3
    assert e["rmse_over_nominal"] > 0.2


def test_start_skips_the_transient_and_bad_shapes_raise():
    x = np.ones((10, 2))
    xh = x.copy()
    xh[0] += 5
    assert metrics.mean_relative_norm(x, xh, start=1) == 0.0
    assert metrics.mean_relative_norm(x, xh) > 0
    with pytest.raises(ParameterError, match="one shape"):
        metrics.frobenius_ratio(x, xh[:5])
    with pytest.raises(ParameterError, match="'start'"):
        metrics.frobenius_ratio(x, xh, start=10)
    with pytest.raises(ParameterError, match="error definition"):
        metrics.normalised_error("mape", x, xh)
    with pytest.raises(ParameterError, match="undefined"):
        metrics.rmse_over_range(x, xh)       # a constant state has no range
    assert np.isnan(metrics.normalised_errors(x, xh)["rmse_over_range"])


def test_nees_and_nis_match_direct_formulas():
    rng = np.random.default_rng(1)
    N, n = 30, 4
    M = rng.normal(size=(N, n, n))
    P = M @ np.swapaxes(M, 1, 2) + np.eye(n)
    e = rng.normal(size=(N, n))
    direct = np.array([e[k] @ np.linalg.inv(P[k]) @ e[k] for k in range(N)])
    np.testing.assert_allclose(metrics.nees(e, np.zeros_like(e), P), direct, rtol=1e-10)
    np.testing.assert_allclose(metrics.nis(e, P), direct, rtol=1e-10)
    with pytest.raises(ParameterError):
        metrics.nis(e, P[:, :3, :3])


@pytest.mark.parametrize("dof,n_runs", [(3, 1), (7, 1), (7, 10)])
def test_chi2_bounds_hold_95_percent_of_consistent_draws(dof, n_runs):
    rng = np.random.default_rng(dof * 100 + n_runs)
    draws = stats.chi2.rvs(dof, size=(20000, n_runs), random_state=rng).mean(axis=1)
    frac = metrics.fraction_inside(draws, dof, n_runs)
    assert abs(frac - 0.95) < 0.01
    # an overconfident filter (errors twice their claimed size: NEES x 4) fails
    assert metrics.fraction_inside(4 * draws, dof, n_runs) < 0.5
    lo, hi = metrics.chi2_bounds(dof, n_runs)
    assert lo < dof < hi
    tlo, thi = metrics.time_average_bounds(dof, 50, n_runs)
    assert lo < tlo < dof < thi < hi


def test_chi2_bounds_validate():
    with pytest.raises(ParameterError, match="'level'"):
        metrics.chi2_bounds(3, level=1.5)
    with pytest.raises(ParameterError, match="'dof'"):
        metrics.chi2_bounds(0)


def test_time_to_error_band_finds_when_the_error_settles():
    """An error decaying as 10 exp(-t / 2 ms) onto a band of about 0.1 (median 0.1, so
    the band's edge is 0.2) stays inside from 10 exp(-t / 2 ms) + 0.1 = 0.2 on, at
    t = 2 ms ln(100), about 9.2 ms."""
    t = np.arange(0, 0.1, 1e-4)
    floor = 0.1 + 0.01 * np.sin(2 * np.pi * 1000 * t)
    err = 10 * np.exp(-t / 2e-3) + floor
    x = np.zeros((t.size, 2))
    xh = np.column_stack([err, np.where(t < 0.05, 0.0, 5.0)])    # 2nd: jumps away later
    got = metrics.time_to_error_band(t, x, xh, after=0.02, factor=2.0, hold=1e-3)
    assert abs(got[0] - 2e-3 * np.log(100)) < 3e-4
    # the second state's error is 0 until 50 ms, then 5 (its median over t >= 20 ms is 5,
    # the band 10): inside from the start
    assert got[1] == 0.0
    xh[:, 1] = 10.0 * (np.arange(t.size) % 2)                     # 0, 10, 0, 10, ...: the band
    got = metrics.time_to_error_band(t, x, xh, after=0.02, factor=1.0, hold=1e-4)  # is 5
    assert np.isnan(got[1])                                       # never two samples inside
    with pytest.raises(ParameterError, match="after"):
        metrics.time_to_error_band(t, x, xh, after=1.0)
