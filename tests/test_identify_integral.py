"""The integral (weak) regression (pvdse_helpers/identify/integral.py): the trapezoid
integrals, recovery of a linear system with control, the gain over the derivative's
regression under noise, and bad window settings."""
import functools
import warnings

import numpy as np
import pysindy as ps
import pytest
from scipy.integrate import solve_ivp

from pvdse_helpers.identify import ContributionSelection
from pvdse_helpers.identify.integral import WINDOW, default_window, integral_fit, integral_regression
from pvdse_helpers.studies.benchmark import score
from pvdse_helpers.validation import ParameterError


def _powers(x, u):
    """Columns 1, x, x^2 of the first state."""
    return np.column_stack([np.ones(len(x)), x[:, 0], x[:, 0] ** 2])


def test_the_integrals_of_polynomial_columns_are_the_exact_integrals():
    """With x(t) = t the column 1 integrates to t_b - t_a and x to (t_b^2 - t_a^2)/2
    exactly (the trapezoid rule is exact for linear functions); x^2 to (t_b^3 - t_a^3)/3
    plus the trapezoid rule's error for a parabola, (t_b - t_a) h^2 / 6."""
    h = 0.05
    t = 0.3 + h * np.arange(41)
    x = t[:, None]
    A, Y = integral_regression(x, np.zeros((41, 0)), t, _powers, window=7, stride=3)
    a = np.arange(0, 41 - 7, 3)
    ta, tb = t[a], t[a + 7]
    assert A.shape == (len(a), 3) and Y.shape == (len(a), 1)
    np.testing.assert_allclose(Y[:, 0], tb - ta, rtol=1e-12)
    np.testing.assert_allclose(A[:, 0], tb - ta, rtol=1e-12)
    np.testing.assert_allclose(A[:, 1], (tb ** 2 - ta ** 2) / 2, rtol=1e-12)
    np.testing.assert_allclose(A[:, 2], (tb ** 3 - ta ** 3) / 3 + (tb - ta) * h ** 2 / 6, rtol=1e-12)
    # and the rule's own error is there: without it the x^2 column is off
    assert np.all(np.abs(A[:, 2] - (tb ** 3 - ta ** 3) / 3) > 1e-5)


# ----------------------------------------------------------------- a linear system with control
_A = np.array([[-1.0, 2.0], [-2.0, -0.5]])
_B = np.array([0.0, 1.0])


def _u(t):
    t = np.asarray(t, dtype=float)
    return (np.sin(1.3 * t) + 0.5 * np.sin(3.1 * t)).reshape(-1, 1)


@functools.lru_cache(maxsize=1)
def _linear():
    """The clean record (dt 0.01 s, 20 s), a degree-2 library over x, y, u and its truth."""
    t = np.arange(0.0, 20.005, 0.01)
    sol = solve_ivp(lambda s, x: _A @ x + _B * _u([s])[0, 0], (0.0, t[-1]), [1.0, 0.0], t_eval=t,
                    rtol=1e-10, atol=1e-12)
    x, u = sol.y.T, _u(t)
    lib = ps.PolynomialLibrary(degree=2).fit(np.column_stack([x, u]))
    names = lib.get_feature_names(["x", "y", "u"])
    truth = np.zeros((2, len(names)))
    for (j, f), c in {(0, "x"): -1.0, (0, "y"): 2.0, (1, "x"): -2.0, (1, "y"): -0.5, (1, "u"): 1.0}.items():
        truth[j, names.index(f)] = c
    return t, x, u, lib, truth


def _theta(lib, x, u):
    return lib.transform(np.column_stack([x, u]))


def test_a_clean_linear_record_gives_the_true_support_and_coefficients():
    t, x, u, lib, truth = _linear()
    theta = functools.partial(_theta, lib)
    out = score(integral_fit(x, u, t, theta, names=("x", "y")), truth)
    assert out["exact"] and out["max_rel_error"] < 1e-3, out
    # non-overlapping windows give the same model on clean data
    out = score(integral_fit(x, u, t, theta, window=50, stride=50), truth)
    assert out["exact"] and out["max_rel_error"] < 1e-3, out


def test_at_moderate_noise_the_integral_regression_is_closer_than_the_derivatives():
    """Noise of 0.1 of each state's std, seeds 0-2: the contribution rule on the integral
    regression finds the support and lands closer to the truth than the same rule on the
    smoothed finite-difference derivative (pysindy's defaults, as chapter 12's records)."""
    t, x, u, lib, truth = _linear()
    theta = functools.partial(_theta, lib)
    for seed in range(3):
        xn = x + 0.1 * x.std(axis=0) * np.random.default_rng(seed).standard_normal(x.shape)
        diff = ps.SmoothedFiniteDifference(save_smooth=True)
        xdot = np.asarray(diff(xn, t))[5:-5]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")        # the rule's SupportWarning on the derivative
            fd = ContributionSelection().fit(theta(np.asarray(diff.smoothed_x_), u)[5:-5], xdot).coef_
        weak = score(integral_fit(xn, u, t, theta), truth)
        strong = score(np.asarray(fd), truth)
        assert weak["exact"], (seed, weak)
        assert weak["max_rel_error"] < strong["max_rel_error"], (seed, weak, strong)


# ----------------------------------------------------------------- bad settings
@pytest.mark.parametrize("kw, name", [
    (dict(window=0), "window"),
    (dict(window=41), "window"),
    (dict(window=2.5), "window"),
    (dict(window=5, stride=0), "stride"),
    (dict(window=5, stride=6), "stride"),
])
def test_bad_window_settings_name_the_parameter(kw, name):
    t = np.linspace(0.0, 1.0, 41)
    with pytest.raises(ParameterError, match=f"'{name}'"):
        integral_regression(t[:, None], np.zeros((41, 0)), t, _powers, **kw)


def test_a_window_that_leaves_too_few_rows_names_the_window():
    t = np.linspace(0.0, 1.0, 41)
    with pytest.raises(ParameterError, match="'window'"):
        integral_fit(t[:, None], np.zeros((41, 0)), t, _powers, window=39)


def test_bad_samples_name_the_parameter():
    t = np.linspace(0.0, 1.0, 41)
    with pytest.raises(ParameterError, match="'t'"):
        integral_regression(t[:, None], np.zeros((41, 0)), t[::-1], _powers, window=5)
    with pytest.raises(ParameterError, match="'u'"):
        integral_regression(t[:, None], np.zeros((40, 0)), t, _powers, window=5)
    with pytest.raises(ParameterError, match="'library'"):
        integral_regression(t[:, None], np.zeros((41, 0)), t, lambda x, u: x[:-1], window=5)


def test_the_default_window_is_capped_by_the_record():
    assert default_window(5001) == WINDOW
    assert default_window(4 * WINDOW + 1) == WINDOW and default_window(4 * WINDOW) == WINDOW - 1
    assert default_window(101) == 25
    assert default_window(2) == 1
    with pytest.raises(ParameterError, match="'n_samples'"):
        default_window(1)
