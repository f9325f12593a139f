"""Named error definitions and the chi-square consistency bounds."""
import warnings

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


# ---- the properties and boundaries that pin each definition (benchmarks/mutation_score.py)
DEFINITIONS = ("mean_relative_norm", "frobenius_ratio", "rmse_over_range", "rmse_over_nominal",
               "mean_abs_over_nominal")


def _record(seed=3, N=40, n=3):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(N, n)) + np.arange(1, n + 1) * 5.0
    return x, x + rng.normal(scale=0.2, size=x.shape)


@pytest.mark.parametrize("name", DEFINITIONS)
def test_start_is_the_same_as_cutting_the_record(name):
    x, xh = _record()
    fn = metrics.NORMALISED_ERRORS[name][0]
    for k in (0, 1, 7, len(x) - 2):
        cut = fn(x[k:], xh[k:])
        assert fn(x, xh, start=k) == pytest.approx(cut, rel=1e-14)
        assert metrics.normalised_error(name, x, xh, start=k) == pytest.approx(cut, rel=1e-14)
        assert metrics.normalised_errors(x, xh, start=k)[name] == pytest.approx(cut, rel=1e-14)
    # by default nothing is skipped: an error on the first row alone counts
    xh0 = x.copy()
    xh0[0] += 1.0
    assert fn(x, xh0) > 0
    assert metrics.normalised_error(name, x, xh0) == fn(x, xh0, start=0)
    assert metrics.normalised_errors(x, xh0)[name] == fn(x, xh0, start=0)


def test_start_outside_the_record_is_refused_with_its_range():
    x, xh = _record(N=5)
    # the last row alone is a record too
    assert metrics.frobenius_ratio(x, xh, start=4) == metrics.frobenius_ratio(x[4:], xh[4:])
    for bad in (-1, 5, 1.5):
        with pytest.raises(ParameterError, match=r"parameter 'start' must be"):
            metrics.frobenius_ratio(x, xh, start=bad)
    with pytest.raises(ParameterError, match=r"parameter 'start' must be in \[0, 4\]"):
        metrics.mean_relative_norm(x, xh, start=-1)


@pytest.mark.parametrize("which", ["x", "x_hat"])
def test_a_non_finite_value_in_either_record_is_refused(which):
    x, xh = _record()
    (x if which == "x" else xh)[3, 1] = np.inf
    for name in DEFINITIONS:
        with pytest.raises(ParameterError, match=r"^x and x_hat must be finite"):
            metrics.normalised_error(name, x, xh)


@pytest.mark.parametrize("name", DEFINITIONS)
def test_single_precision_records_are_measured_in_double_precision(name):
    """A record kept in float32 (a logger's format) gives the number of its float64 copy:
    the definitions compute in double precision whatever the input's type."""
    x, xh = _record(N=200)
    x32 = x.astype(np.float32)
    fn = metrics.NORMALISED_ERRORS[name][0]
    assert fn(x32, xh) == fn(x32.astype(float), xh)


def test_each_undefined_denominator_is_named():
    cases = [(metrics.relative_error_series, np.zeros((3, 2)), r"\|\|x_k\|\| is zero"),
             (metrics.frobenius_ratio, np.zeros((3, 2)), r"\|\|X\|\|_F is zero"),
             (metrics.rmse_over_range, np.ones((3, 2)), "the range of a state is zero"),
             (metrics.rmse_over_nominal, np.zeros((3, 2)), "the mean magnitude of a state is zero"),
             (metrics.mean_abs_over_nominal, np.zeros((3, 2)),
              "the mean magnitude of a state is zero")]
    for fn, x, message in cases:
        with pytest.raises(ParameterError, match=message):
            fn(x, x + 1.0)


def test_a_state_at_zero_makes_the_per_state_definitions_nan_and_leaves_the_others():
    x = np.column_stack([np.zeros(6), 1.0 + np.arange(6.0)])     # the first state is zero
    e = metrics.normalised_errors(x, x + 0.5)
    for nm in ("rmse_over_range", "rmse_over_nominal", "mean_abs_over_nominal"):
        assert np.isnan(e[nm])
    assert e["mean_relative_norm"] == pytest.approx(metrics.mean_relative_norm(x, x + 0.5))
    assert e["frobenius_ratio"] == pytest.approx(metrics.frobenius_ratio(x, x + 0.5))
    with pytest.raises(ParameterError, match="is zero"):     # the vector norms do not excuse it
        metrics.normalised_errors(np.zeros((3, 2)), np.ones((3, 2)))


def test_names_choose_the_definitions_and_an_unknown_one_is_named():
    x, xh = _record()
    got = metrics.normalised_errors(x, xh, names=["frobenius_ratio", "rmse_over_range"])
    assert list(got) == ["frobenius_ratio", "rmse_over_range"]
    assert got["frobenius_ratio"] == metrics.frobenius_ratio(x, xh)
    for call in (lambda: metrics.normalised_errors(x, xh, names=["mape"]),
                 lambda: metrics.normalised_error("mape", x, xh)):
        with pytest.raises(ParameterError, match=r"parameter 'error definition' must be one of"):
            call()


def test_labels_and_the_definitions_column():
    for name in DEFINITIONS:
        assert metrics.error_label(name) == metrics.ERROR_LABELS[name]
    assert metrics.error_label("not_a_definition") == "not_a_definition"
    table = metrics.definitions_table()
    assert list(table.columns) == ["definition", "name in pvdse_helpers.metrics"]
    assert list(table["definition"]) == [metrics.NORMALISED_ERRORS[k][1] for k in DEFINITIONS]


def test_per_state_errors_on_a_worked_example():
    x = np.array([[1.0, -2.0], [3.0, -2.0], [5.0, -6.0], [7.0, -6.0]])
    xh = x + np.array([[9.0, 0.0], [1.0, 2.0], [-1.0, -2.0], [1.0, 2.0]])
    t = metrics.per_state_errors(x, xh, start=1)        # the first row dropped
    rmse = np.array([1.0, 2.0])                          # |e| = (1, 1, 1) and (2, 2, 2)
    rng = np.array([4.0, 4.0])                           # 3..7 and -6..-2
    mag = np.array([5.0, 14.0 / 3.0])
    assert list(t.index) == ["x1", "x2"]
    np.testing.assert_allclose(t["rmse"], rmse)
    np.testing.assert_allclose(t["range"], rng)
    np.testing.assert_allclose(t["mean |x|"], mag)
    np.testing.assert_allclose(t["rmse / range"], rmse / rng)
    np.testing.assert_allclose(t["rmse / mean|x|"], rmse / mag)
    np.testing.assert_allclose(t["mean|e| / mean|x|"], rmse / mag)
    assert list(t.columns) == ["rmse", "range", "mean |x|", "rmse / range", "rmse / mean|x|",
                               "mean|e| / mean|x|"]
    named = metrics.per_state_errors(x, xh, ["Vod", "Voq"])
    assert list(named.index) == ["Vod", "Voq"]
    assert named.loc["Vod", "rmse"] == pytest.approx(np.sqrt((81 + 1 + 1 + 1) / 4))
    # the mean definitions are the means of its columns
    assert metrics.rmse_over_range(x, xh, start=1) == pytest.approx(t["rmse / range"].mean())
    assert metrics.rmse_over_nominal(x, xh, 1) == pytest.approx(t["rmse / mean|x|"].mean())
    assert metrics.mean_abs_over_nominal(x, xh, 1) == pytest.approx(t["mean|e| / mean|x|"].mean())
    # a constant state's ratio to its range is infinite, a zero state's NaN: reported as
    # such, without a warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        const = metrics.per_state_errors(np.ones((3, 1)), np.zeros((3, 1)))
        zero = metrics.per_state_errors(np.zeros((3, 1)), np.zeros((3, 1)))
    assert np.isinf(const["rmse / range"].iloc[0])
    assert np.isnan(zero["rmse / range"].iloc[0]) and np.isnan(zero["rmse / mean|x|"].iloc[0])
    with pytest.raises(ParameterError, match="one shape"):
        metrics.per_state_errors(x, xh[:2])


def test_nees_refuses_a_covariance_of_another_shape_naming_the_expected_one():
    e = np.ones((30, 4))
    with pytest.raises(ParameterError, match=r"P must have shape \(30, 4, 4\), got \(30, 3, 3\)"):
        metrics.nees(e, np.zeros_like(e), np.ones((30, 3, 3)))
    with pytest.raises(ParameterError, match=r"S must have shape \(30, 4, 4\), got \(30, 4\)"):
        metrics.nis(e, np.ones((30, 4)))


def test_nees_of_an_error_of_one_standard_deviation_per_state_is_the_dimension():
    """e_k = the square roots of diag(P_k): each state one standard deviation off, NEES n."""
    n = 3
    P = np.stack([np.diag([1.0, 4.0, 9.0]) * (k + 1) for k in range(5)])
    e = np.sqrt(np.diagonal(P, axis1=1, axis2=2))
    np.testing.assert_allclose(metrics.nees(e, np.zeros_like(e), P), n)
    np.testing.assert_allclose(metrics.nees(e + 2.0, np.full_like(e, 2.0), P), n)
    np.testing.assert_allclose(metrics.nis(-e, P), n)


def test_chi2_bounds_are_the_textbook_quantiles():
    """``chi2.ppf([(1 - level)/2, (1 + level)/2], n_runs * dof) / n_runs``, one run by
    default, at 95 %; the smallest dof and run count (1) allowed."""
    for dof, runs, level in ((1, 1, 0.95), (3, 4, 0.9), (2, 1, 0.5)):
        want = stats.chi2.ppf([(1 - level) / 2, (1 + level) / 2], runs * dof) / runs
        np.testing.assert_allclose(metrics.chi2_bounds(dof, runs, level), want, rtol=1e-12)
    assert metrics.chi2_bounds(3) == metrics.chi2_bounds(3, 1, 0.95)
    assert metrics.time_average_bounds(3, 20) == metrics.chi2_bounds(3, 20)
    assert metrics.time_average_bounds(3, 20, 2, 0.9) == metrics.chi2_bounds(3, 40, 0.9)
    assert metrics.time_average_bounds(2, 1) == metrics.chi2_bounds(2)


@pytest.mark.parametrize("kwargs,message", [
    (dict(dof=0), r"parameter 'dof' must be in \[1, inf\)"),
    (dict(dof=2.5), r"parameter 'dof' must be a whole number"),
    (dict(dof=3, n_runs=0), r"parameter 'n_runs' must be in \[1, inf\)"),
    (dict(dof=3, n_runs=1.5), r"parameter 'n_runs' must be a whole number"),
    (dict(dof=3, level=0), r"parameter 'level' must be in \(0, 1\)"),
    (dict(dof=3, level=1), r"parameter 'level' must be in \(0, 1\)"),
    (dict(dof=3, level=-0.5), r"parameter 'level' must be in \(0, 1\)"),
])
def test_chi2_bounds_refuse_each_parameter_naming_its_range(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        metrics.chi2_bounds(**kwargs)


@pytest.mark.parametrize("n_steps,message", [(0, r"\[1, inf\)"), (2.5, "a whole number")])
def test_time_average_bounds_refuse_a_step_count_naming_it(n_steps, message):
    with pytest.raises(ParameterError, match=rf"parameter 'n_steps' must be (in )?{message}"):
        metrics.time_average_bounds(3, n_steps)


def test_fraction_inside_counts_the_bounds_themselves_as_inside():
    lo, hi = metrics.chi2_bounds(3, 2)
    on = np.array([lo, hi])
    past = np.array([np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)])
    assert metrics.fraction_inside(on, 3, 2) == 1.0
    assert metrics.fraction_inside(past, 3, 2) == 0.0
    assert metrics.fraction_inside(np.array([lo, past[0], hi, past[1]]), 3, 2) == 0.5
    lo1, hi1 = metrics.chi2_bounds(3)                  # one run by default
    assert metrics.fraction_inside([lo1, hi1], 3) == 1.0
    lo9, _ = metrics.chi2_bounds(3, 1, 0.9)            # the level is passed on
    assert metrics.fraction_inside([lo9], 3, level=0.9) == 1.0
    assert metrics.fraction_inside([lo9], 3) == 1.0 and lo9 > lo1
    assert metrics.fraction_inside([np.nextafter(lo9, -np.inf)], 3, level=0.9) == 0.0
    # single-precision values are compared in double precision
    v32 = np.array([lo1, hi1], dtype=np.float32)
    assert metrics.fraction_inside(v32, 3) == metrics.fraction_inside(v32.astype(float), 3)


def test_time_to_error_band_on_a_worked_record():
    """dt = 1 ms, the error's median 0.1 (the band with factor 1): samples 0, 2 and 5 above
    it, the others on its edge (inside). Holding for 0 s starts at the first inside
    sample (1 ms), for 1 ms (two samples) at 3 ms, for 2 and 3 ms at 6 ms, for 4 ms (five
    samples; four are left from 6 ms) never."""
    e = np.array([5.0, 0.1, 5.0, 0.1, 0.1, 5.0, 0.1, 0.1, 0.1, 0.1])
    t = np.arange(10) * 1e-3
    x = np.full((10, 1), 2.5)                          # the error is x - x_hat, not the sum
    xh = x - e[:, None]
    for hold, want in ((0.0, 1e-3), (1e-3, 3e-3), (2e-3, 6e-3), (3e-3, 6e-3), (4e-3, np.nan)):
        got = metrics.time_to_error_band(t, x, xh, after=0.0, factor=1.0, hold=hold)
        np.testing.assert_allclose(got, [want], rtol=1e-12)
        # the time runs from the record's start: the same on a clock that starts at 0.5 s
        late = metrics.time_to_error_band(t + 0.5, x, xh, after=0.5, factor=1.0, hold=hold)
        np.testing.assert_allclose(late, [want], rtol=1e-9, atol=1e-12)
    # the defaults: the band twice the median, held for 1 ms (two samples); 2.5 times the
    # median is outside it, inside three times the median
    e2 = np.array([2.5, 1.0, 2.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]) * 0.1
    assert metrics.time_to_error_band(t, x, x - e2[:, None], after=0.0).tolist() == [3e-3]
    assert metrics.time_to_error_band(t, x, x - e2[:, None], after=0.0, hold=0.0).tolist() == [1e-3]
    assert metrics.time_to_error_band(t, x, x - e2[:, None], after=0.0, factor=3.0).tolist() == [0.0]
    # two samples, the second inside: it holds for no time, not for the step to it
    two = dict(after=0.0, factor=1.0)
    assert metrics.time_to_error_band(t[:2], x[:2], xh[:2], hold=0.0, **two).tolist() == [1e-3]
    assert np.isnan(metrics.time_to_error_band(t[:2], x[:2], xh[:2], hold=1e-3, **two)).all()
    # one sample inside the band holds for no time at all
    assert metrics.time_to_error_band([0.0], [[0.0]], [[1.0]], after=0.0, hold=0.0).tolist() == [0.0]
    # a single-precision clock gives its float64 copy's answer (the time from the start
    # computed in double precision: 0.701 - 0.001 is not a float32 number)
    t32 = ((1 + np.arange(1000)) * 1e-3).astype(np.float32)
    e32 = np.where(np.arange(1000) < 700, 1.0, 0.01)[:, None]
    got = metrics.time_to_error_band(t32, np.zeros((1000, 1)), e32, after=0.8)
    assert got.tolist() == [float(t32[700]) - float(t32[0])]


def test_time_to_error_band_refuses_its_parameters_naming_them():
    t = np.arange(5) * 1e-3
    x = np.zeros((5, 1))
    assert np.isfinite(metrics.time_to_error_band(t, x, x + 1, after=0.0, factor=1.0, hold=0.0)).all()
    with pytest.raises(ParameterError, match=r"parameter 'factor' must be in \[1, inf\)"):
        metrics.time_to_error_band(t, x, x + 1, after=0.0, factor=0.5)
    with pytest.raises(ParameterError, match=r"parameter 'hold' must be in \[0, inf\)"):
        metrics.time_to_error_band(t, x, x + 1, after=0.0, hold=-1e-3)
    with pytest.raises(ParameterError, match=r"'after' must be at most the record's end \(0\.004 s\)"):
        metrics.time_to_error_band(t, x, x + 1, after=1.0)


def test_all_definitions_at_once_equal_each_formula_to_the_bit():
    """normalised_errors shares the error, the RMSE and the mean magnitudes between the
    definitions; each value is still its formula's, computed on its own, to the bit."""
    formulas = {
        "mean_relative_norm": lambda x, xh: float(np.mean(np.linalg.norm(x - xh, axis=1)
                                                          / np.linalg.norm(x, axis=1))),
        "frobenius_ratio": lambda x, xh: float(np.linalg.norm(x - xh) / np.linalg.norm(x)),
        "rmse_over_range": lambda x, xh: float(np.mean(np.sqrt(np.mean((x - xh) ** 2, axis=0))
                                                       / np.ptp(x, axis=0))),
        "rmse_over_nominal": lambda x, xh: float(np.mean(np.sqrt(np.mean((x - xh) ** 2, axis=0))
                                                         / np.mean(np.abs(x), axis=0))),
        "mean_abs_over_nominal": lambda x, xh: float(np.mean(np.mean(np.abs(x - xh), axis=0)
                                                             / np.mean(np.abs(x), axis=0))),
    }
    rng = np.random.default_rng(7)
    for n_steps, n in [(4, 1), (17, 3), (1000, 7), (4001, 9)]:
        x = rng.normal(size=(n_steps, n)) * rng.uniform(1e-3, 1e3, n) + rng.normal(size=n)
        xh = x + rng.normal(size=x.shape) * rng.uniform(1e-6, 1e2)
        for start in (0, n_steps // 2):
            got = metrics.normalised_errors(x, xh, start=start)
            for name, formula in formulas.items():
                assert got[name] == formula(x[start:], xh[start:]), (name, n_steps, n, start)
                assert metrics.normalised_error(name, x, xh, start) == got[name]
