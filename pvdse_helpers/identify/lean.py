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
to scikit-learn's own ``ridge_regression``. Written here because neither library offers
a way to skip the per-call work; the solves stay scikit-learn's. On the same records the
sweep then took 24.2 s; pysindy's unbiasing refits (``LinearRegression``, left as they are)
are the largest overhead left, their ``check_array`` 4.2 s of it.
"""
from __future__ import annotations

import contextlib
import importlib

import numpy as np
from scipy import linalg
from sklearn import config_context
from sklearn.linear_model import ridge_regression
from sklearn.linear_model._ridge import _solve_cholesky, _solve_svd

#: pysindy's modules that call ``ridge_regression`` by that name
_PYSINDY_MODULES = tuple(importlib.import_module(f"pysindy.optimizers.{name}")
                         for name in ("stlsq", "ssr", "frols"))


def lean_ridge_regression(X, y, alpha, **kw):
    """scikit-learn's ``ridge_regression(X, y, alpha)`` (solver "auto", no intercept, no
    weights) for C- or F-ordered float64 arrays with at least as many samples as
    unknowns; anything else is passed on to scikit-learn's. The caller has checked the
    arrays finite (as under ``assume_finite``)."""
    if (kw or not isinstance(X, np.ndarray) or not isinstance(y, np.ndarray)
            or X.dtype != np.float64 or y.dtype != np.float64 or X.ndim != 2 or y.ndim not in (1, 2)
            or X.shape[0] != y.shape[0] or X.shape[1] == 0 or X.shape[1] > X.shape[0]):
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


@contextlib.contextmanager
def lean_checks():
    """scikit-learn without its per-call checks, and pysindy's optimizers calling
    :func:`lean_ridge_regression`, for fits on records already checked finite (the
    module's docstring says why); restored on leaving, also on an error. It rebinds a
    name in pysindy's modules, so one fit loop at a time (the benchmark's is serial)."""
    saved = [m.ridge_regression for m in _PYSINDY_MODULES]
    with config_context(skip_parameter_validation=True, assume_finite=True):
        try:
            for m in _PYSINDY_MODULES:
                m.ridge_regression = lean_ridge_regression
            yield
        finally:
            for m, f in zip(_PYSINDY_MODULES, saved):
                m.ridge_regression = f
