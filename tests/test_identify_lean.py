"""The lean ridge regression gives scikit-learn's numbers to the bit, passes on what it
does not take, and lean_checks puts pysindy's own function back."""
import numpy as np
import pytest
from pysindy.optimizers import base, frols, ssr, stlsq
from sklearn.linear_model import LinearRegression, ridge_regression

from pvdse_helpers.identify import lean


def _data(n=200, p=12, k=3, seed=4):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, p)) * np.logspace(-3, 3, p)     # badly scaled columns
    Y = X[:, :4] @ rng.standard_normal((4, k)) + 1e-3 * rng.standard_normal((n, k))
    return X, Y


@pytest.mark.parametrize("case", ["1d", "one column", "three targets", "F-ordered", "a slice",
                                  "strided columns", "alpha per target", "alpha 0", "tiny"])
def test_the_lean_ridge_equals_scikit_learns_to_the_bit(case):
    X, Y = _data()
    alpha = 0.05
    if case == "1d":
        Y = Y[:, 0]
    elif case == "one column":
        Y = Y[:, :1]
    elif case == "F-ordered":
        X = np.asfortranarray(X)
    elif case == "a slice":
        X = X[::2, 1:]
        Y = Y[::2]
    elif case == "strided columns":       # X^T X of these strides rounds otherwise unless copied
        X, Y = _data(n=300, p=20)
        X = np.repeat(X, 2, axis=1)[:, ::2]
    elif case == "alpha per target":
        alpha = np.array([0.01, 0.1, 1.0])
    elif case == "alpha 0":
        alpha = 0.0
    elif case == "tiny":                  # FROLS's A[:i, :i] and g[:i]
        X, Y = np.triu(X[:3, :3]).T, Y[:3, 0]
    want = ridge_regression(X, Y, alpha)
    got = lean.lean_ridge_regression(X, Y, alpha)
    assert got.shape == want.shape and got.dtype == want.dtype
    assert np.array_equal(got, want)


def test_singular_normal_equations_take_scikit_learns_svd_as_it_does(monkeypatch):
    X, Y = _data()
    X[:, 5] = 0.0                                          # X^T X singular, alpha 0
    calls = []
    svd = lean._solve_svd
    monkeypatch.setattr(lean, "_solve_svd", lambda *a: calls.append(1) or svd(*a))
    want = ridge_regression(X, Y, 0.0)
    got = lean.lean_ridge_regression(X, Y, 0.0)
    assert calls == [1]
    assert np.array_equal(got, want)


@pytest.mark.parametrize("case", ["keyword", "float32", "wide", "no columns", "list"])
def test_what_it_does_not_take_goes_to_scikit_learn(case, monkeypatch):
    X, Y = _data()
    kw = {}
    if case == "keyword":
        kw = {"solver": "svd"}
    elif case == "float32":
        X = X.astype(np.float32)
    elif case == "wide":
        X, Y = X[:8], Y[:8]
    elif case == "no columns":
        X = X[:, :0]
    elif case == "list":
        X = X.tolist()
    passed = []
    monkeypatch.setattr(lean, "ridge_regression", lambda *a, **k: passed.append(k) or "sklearn's")
    assert lean.lean_ridge_regression(X, Y, 0.1, **kw) == "sklearn's"
    assert passed == [kw]


@pytest.mark.parametrize("case", ["1d", "two targets", "F-ordered", "strided columns", "rank deficient"])
def test_the_lean_least_squares_equal_scikit_learns_to_the_bit(case):
    X, Y = _data(n=300, p=20)
    y = Y[:, 0]
    if case == "two targets":
        y = Y[:, :2]
    elif case == "F-ordered":
        X = np.asfortranarray(X)
    elif case == "strided columns":
        X = np.repeat(X, 2, axis=1)[:, ::2]
    elif case == "rank deficient":
        X[:, 3] = 2 * X[:, 1]
    want = LinearRegression(fit_intercept=False).fit(X, y)
    got = lean.LeanLinearRegression(fit_intercept=False).fit(X, y)
    assert got.coef_.shape == want.coef_.shape and np.array_equal(got.coef_, want.coef_)
    assert got.rank_ == want.rank_ and np.array_equal(got.singular_, want.singular_)
    assert got.intercept_ == want.intercept_ == 0.0
    assert np.array_equal(got.predict(X), want.predict(X))


@pytest.mark.parametrize("case", ["intercept", "weights", "positive", "list"])
def test_other_least_squares_fits_are_scikit_learns(case):
    X, Y = _data()
    y, kw, fit_kw = Y[:, 0] + 3.0, {"fit_intercept": False}, {}
    if case == "intercept":
        kw = {}
    elif case == "weights":
        fit_kw = {"sample_weight": np.linspace(0.5, 2.0, len(y))}
    elif case == "positive":
        kw["positive"] = True
    elif case == "list":
        X = X.tolist()
    want = LinearRegression(**kw).fit(X, y, **fit_kw)
    got = lean.LeanLinearRegression(**kw).fit(X, y, **fit_kw)
    assert np.array_equal(got.coef_, want.coef_) and got.intercept_ == want.intercept_
    if case == "intercept":
        assert abs(got.intercept_) > 0.1


def _pysindys():
    return [m.ridge_regression for m in (stlsq, ssr, frols)] + [base.LinearRegression]


def test_lean_checks_rebind_pysindys_functions_and_put_them_back():
    before = _pysindys()
    assert before == [ridge_regression] * 3 + [LinearRegression]
    with lean.lean_checks():
        assert _pysindys() == [lean.lean_ridge_regression] * 3 + [lean.LeanLinearRegression]
    assert _pysindys() == before
    with pytest.raises(ZeroDivisionError):
        with lean.lean_checks():
            1 / 0
    assert _pysindys() == before
