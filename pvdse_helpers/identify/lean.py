"""pysindy's optimizers without scikit-learn's per-call overhead, the same numbers.

pysindy's ``STLSQ``, ``SSR``, ``FROLS`` and the ensembles of them call scikit-learn's
``ridge_regression`` thousands of times per record (chapter 12's benchmark: 28 363 calls on
the paper's two-stage records). Each call validates its parameters, asks for the arrays'
namespace (the array API), looks for a dataframe (narwhals) and scans for NaN before it
solves a system of a few dozen unknowns: measured with cProfile on those records, the calls
took 25.2 of the sweep's 42.0 s, of which scikit-learn's own solve (``_solve_cholesky``)
7.8 s.

:func:`lean_checks` turns scikit-learn's own switches off (``skip_parameter_validation``,
``assume_finite``) and, for its duration, gives pysindy's optimizer modules
:func:`lean_ridge_regression` in place of scikit-learn's: for the dense float64 arrays
pysindy passes, it takes the path scikit-learn takes (the normal equations by
``_solve_cholesky``, ``_solve_svd`` when they are singular), calling those same
functions, so every coefficient is the same to the bit (tests/test_identify_lean.py);
anything else (keywords, other dtypes, more unknowns than samples, an empty array) goes
to scikit-learn's own ``ridge_regression``. On the same records the sweep then took
24.2 s, of which the checks of pysindy's unbiasing refits (``LinearRegression(fit_intercept=
False)``, one per equation and fit) 4.2 s; for those it gives pysindy's base module
:class:`LeanLinearRegression`, whose ``fit`` on such arrays is scikit-learn's own least
squares (scipy's ``lstsq`` with the estimator's ``cond``) without the checks. Written here
because neither library offers a way to skip the per-call work; the solves stay theirs.
"""
from __future__ import annotations

import contextlib
import importlib

import numpy as np
from scipy import linalg
from sklearn import config_context
from sklearn.linear_model import LinearRegression, ridge_regression
from sklearn.linear_model._ridge import _solve_cholesky, _solve_svd

#: pysindy's modules that call ``ridge_regression`` by that name
_PYSINDY_MODULES = tuple(importlib.import_module(f"pysindy.optimizers.{name}")
                         for name in ("stlsq", "ssr", "frols"))
#: pysindy's module whose unbiasing refit calls ``LinearRegression`` by that name
_PYSINDY_BASE = importlib.import_module("pysindy.optimizers.base")


def _plain(X, y) -> bool:
    """Dense float64 arrays, X of shape (n, p) with n, p >= 1, y of n rows."""
    return (isinstance(X, np.ndarray) and isinstance(y, np.ndarray) and X.dtype == np.float64
            and y.dtype == np.float64 and X.ndim == 2 and y.ndim in (1, 2) and X.shape[0] >= 1
            and X.shape[1] >= 1 and X.shape[0] == y.shape[0])


def lean_ridge_regression(X, y, alpha, **kw):
    """scikit-learn's ``ridge_regression(X, y, alpha)`` (solver "auto", no intercept, no
    weights) for dense float64 arrays (of any memory order) with at least as many samples as
    unknowns; anything else is passed on to scikit-learn's. The caller has checked the
    arrays finite (as under ``assume_finite``)."""
    if kw or not _plain(X, y) or X.shape[1] > X.shape[0]:
        return ridge_regression(X, y, alpha, **kw)
    X = np.ascontiguousarray(X)             # check_array(order="C"): a copy only when not C-ordered
    Y = y.reshape(-1, 1) if y.ndim == 1 else y
    a = np.asarray(alpha, dtype=X.dtype).ravel()
    if a.shape[0] not in (1, Y.shape[1]):
        return ridge_regression(X, y, alpha, **kw)
    if a.shape[0] == 1 and Y.shape[1] > 1:
        a = np.full((Y.shape[1],), float(a[0]), dtype=a.dtype)
    try:
        coef = _solve_cholesky(X, Y, a)
    except linalg.LinAlgError:              # singular normal equations: scikit-learn's SVD
        coef = _solve_svd(X, Y, a, np)
    return np.ravel(coef, order="C") if Y.shape[1] == 1 else coef


class LeanLinearRegression(LinearRegression):
    """scikit-learn's ``LinearRegression``; without an intercept, weights or signs, on
    :func:`_plain` arrays, ``fit`` is what scikit-learn's computes for them (centring and
    scaling are off, so ``linalg.lstsq(X, y, cond=self.tol)``) without its checks; any
    other fit is scikit-learn's."""

    def fit(self, X, y, sample_weight=None):
        if sample_weight is not None or self.fit_intercept or self.positive or not _plain(X, y):
            return super().fit(X, y, sample_weight=sample_weight)
        coef, _, self.rank_, self.singular_ = linalg.lstsq(X, y, cond=self.tol)
        self.coef_ = coef.T            # 1-d for a 1-d y, as lstsq returns it
        self.intercept_ = 0.0
        self.n_features_in_ = X.shape[1]
        return self


@contextlib.contextmanager
def lean_checks():
    """scikit-learn without its per-call checks, and pysindy's optimizers calling
    :func:`lean_ridge_regression` and :class:`LeanLinearRegression`, for fits on records
    already checked finite (the module's docstring says why); restored on leaving, also on
    an error. It rebinds names in pysindy's modules, so one fit loop at a time (the
    benchmark's is serial)."""
    swaps = [(m, "ridge_regression", lean_ridge_regression) for m in _PYSINDY_MODULES]
    swaps.append((_PYSINDY_BASE, "LinearRegression", LeanLinearRegression))
    saved = [getattr(m, name) for m, name, _ in swaps]
    with config_context(skip_parameter_validation=True, assume_finite=True):
        try:
            for m, name, lean in swaps:
                setattr(m, name, lean)
            yield
        finally:
            for (m, name, _), original in zip(swaps, saved):
                setattr(m, name, original)
