"""Estimation errors under named definitions, and the NEES/NIS consistency tests.

The paper reports a "normalised (estimation) error" (Sections V-B to V-D) but never
defines it. This module offers the candidates, each under its own name, so that every
claim in the book says which definition it uses:

``mean_relative_norm``
    ``mean_k ||x_k - x_hat_k||_2 / ||x_k||_2``: the time average of the relative error
    of the whole state vector.
``frobenius_ratio``
    ``||X - X_hat||_F / ||X||_F`` over the whole record.
``rmse_over_range``
    ``mean_i RMSE_i / (max_k x_ik - min_k x_ik)``: per-state RMSE over the state's range
    (per-state values from :func:`per_state_errors`).
``rmse_over_nominal``
    ``mean_i RMSE_i / mean_k |x_ik|``: per-state RMSE over the state's mean magnitude.
``mean_abs_over_nominal``
    ``mean_i mean_k |x_ik - x_hat_ik| / mean_k |x_ik|``: the "absolute normalised
    error" read literally, state by state.

All take the true states ``x`` and the estimates ``x_hat`` as ``(N, n)`` arrays in the
same units, optionally after a burn-in (``start``), and return dimensionless numbers.

Examples
--------
>>> import numpy as np
>>> x = np.array([[3.0, 4.0], [3.0, 4.0]])
>>> float(mean_relative_norm(x, x + [0.0, 0.5]))
0.1
"""
from __future__ import annotations

from functools import cached_property

import numpy as np
import pandas as pd
from scipy import stats

from .validation import ParameterError, check


def _pair(x, x_hat, start=0):
    x = np.asarray(x, dtype=float)
    x_hat = np.asarray(x_hat, dtype=float)
    if x.ndim != 2 or x.shape != x_hat.shape:
        raise ParameterError(f"x and x_hat must be (N, n) arrays of one shape, got {x.shape} and {x_hat.shape}")
    start = check("start", start, low=0, high=len(x) - 1, integer=True)
    x, x_hat = x[start:], x_hat[start:]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(x_hat))):
        raise ParameterError("x and x_hat must be finite")
    return x, x_hat


def _safe_div(a, b, what):
    b = np.asarray(b, dtype=float)
    if np.any(b == 0):
        raise ParameterError(f"{what} is zero for some state or step; this definition is undefined there")
    return a / b


class _Parts:
    """The pieces the definitions share, of one checked pair (:func:`_pair`), each worked
    out once and by the one expression every definition used on its own, so that
    :func:`normalised_errors` returns each definition's own value to the bit (tested)
    while the error, its magnitudes and the RMSE are computed once, not five times."""

    def __init__(self, x, x_hat):
        self.x, self.x_hat = x, x_hat

    @cached_property
    def e(self):
        return self.x - self.x_hat

    @cached_property
    def rmse(self):
        return np.sqrt(np.mean(self.e ** 2, axis=0))

    @cached_property
    def mean_abs_x(self):
        return np.mean(np.abs(self.x), axis=0)


def _relative_series(p: _Parts):
    return _safe_div(np.linalg.norm(p.e, axis=1), np.linalg.norm(p.x, axis=1), "||x_k||")


def _mean_relative_norm(p: _Parts):
    return float(np.mean(_relative_series(p)))


def _frobenius_ratio(p: _Parts):
    return float(_safe_div(np.linalg.norm(p.e), np.linalg.norm(p.x), "||X||_F"))


def _rmse_over_range(p: _Parts):
    return float(np.mean(_safe_div(p.rmse, np.ptp(p.x, axis=0), "the range of a state")))


def _rmse_over_nominal(p: _Parts):
    return float(np.mean(_safe_div(p.rmse, p.mean_abs_x, "the mean magnitude of a state")))


def _mean_abs_over_nominal(p: _Parts):
    mae = np.mean(np.abs(p.e), axis=0)
    return float(np.mean(_safe_div(mae, p.mean_abs_x, "the mean magnitude of a state")))


def relative_error_series(x, x_hat, start=0) -> np.ndarray:
    """``||x_k - x_hat_k|| / ||x_k||`` at every step from ``start`` (dimensionless), shape (N - start,)."""
    return _relative_series(_Parts(*_pair(x, x_hat, start)))


def mean_relative_norm(x, x_hat, start=0) -> float:
    """``mean_k ||x_k - x_hat_k|| / ||x_k||`` (dimensionless): the time mean of
    :func:`relative_error_series`."""
    return _mean_relative_norm(_Parts(*_pair(x, x_hat, start)))


def frobenius_ratio(x, x_hat, start=0) -> float:
    """``||X - X_hat||_F / ||X||_F`` (dimensionless)."""
    return _frobenius_ratio(_Parts(*_pair(x, x_hat, start)))


def time_to_error_band(t, x, x_hat, after, factor=2.0, hold=1e-3) -> np.ndarray:
    """Per state, the time [s] from which the estimation error stays within its steady
    band for at least ``hold`` seconds: ``|x - x_hat| <= factor * median`` of the error
    over ``t >= after`` (the band the filter settles in; the initial error has no scale
    of its own). NaN where the error never holds in the band.

    >>> t = np.arange(6) * 1e-3
    >>> x = np.zeros((6, 1)); xh = np.array([[5.0], [3.0], [0.1], [0.2], [0.1], [0.1]])
    >>> time_to_error_band(t, x, xh, after=2e-3, hold=2e-3).round(4).tolist()
    [0.002]
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(x, dtype=float) - np.asarray(x_hat, dtype=float))
    check("factor", factor, low=1)
    check("hold", hold, low=0)
    late = t >= after
    if not late.any():
        raise ParameterError(f"parameter 'after' must be at most the record's end ({t[-1]:g} s), got {after!r}")
    level = factor * np.median(e[late], axis=0)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    h = max(1, int(round(hold / dt)) + 1)              # samples the error must hold for
    out = np.full(e.shape[1], np.nan)
    for j in range(e.shape[1]):
        bad = np.concatenate([[0], np.cumsum(e[:, j] > level[j])])
        ok = bad[h:] - bad[:-h] == 0                    # no sample above in [k, k + h)
        k = np.flatnonzero(ok)
        if len(k):
            out[j] = t[k[0]] - t[0]
    return out


def per_state_errors(x, x_hat, state_names=None, start=0):
    """Per-state RMSE [state units], range, mean magnitude and their ratios, as a DataFrame."""
    x, x_hat = _pair(x, x_hat, start)
    e = x - x_hat
    rmse = np.sqrt(np.mean(e ** 2, axis=0))
    rng = np.ptp(x, axis=0)
    mag = np.mean(np.abs(x), axis=0)
    names = list(state_names) if state_names is not None else [f"x{i + 1}" for i in range(x.shape[1])]
    with np.errstate(divide="ignore", invalid="ignore"):
        return pd.DataFrame({"rmse": rmse, "range": rng, "mean |x|": mag,
                             "rmse / range": rmse / rng, "rmse / mean|x|": rmse / mag,
                             "mean|e| / mean|x|": np.mean(np.abs(e), axis=0) / mag}, index=names)


def rmse_over_range(x, x_hat, start=0) -> float:
    """``mean_i RMSE_i / range_i`` (dimensionless); undefined for a constant state."""
    return _rmse_over_range(_Parts(*_pair(x, x_hat, start)))


def rmse_over_nominal(x, x_hat, start=0) -> float:
    """``mean_i RMSE_i / mean_k |x_ik|`` (dimensionless)."""
    return _rmse_over_nominal(_Parts(*_pair(x, x_hat, start)))


def mean_abs_over_nominal(x, x_hat, start=0) -> float:
    """``mean_i mean_k |x_ik - x_hat_ik| / mean_k |x_ik|`` (dimensionless)."""
    return _mean_abs_over_nominal(_Parts(*_pair(x, x_hat, start)))


#: each definition's function of the shared parts (:class:`_Parts`)
_OF_PARTS = {"mean_relative_norm": _mean_relative_norm, "frobenius_ratio": _frobenius_ratio,
             "rmse_over_range": _rmse_over_range, "rmse_over_nominal": _rmse_over_nominal,
             "mean_abs_over_nominal": _mean_abs_over_nominal}


NORMALISED_ERRORS = {
    "mean_relative_norm": (mean_relative_norm, "mean over time of ||x - x_hat|| / ||x||"),
    "frobenius_ratio": (frobenius_ratio, "||X - X_hat||_F / ||X||_F over the record"),
    "rmse_over_range": (rmse_over_range, "mean over states of RMSE / (max - min) of the true state"),
    "rmse_over_nominal": (rmse_over_nominal, "mean over states of RMSE / mean |x| of the true state"),
    "mean_abs_over_nominal": (mean_abs_over_nominal,
                              "mean over states of mean |x - x_hat| / mean |x| of the true state"),
}


#: each definition as a table or an axis names it for a reader (e: the error x - x_hat,
#: E and X: the records' matrices); the code names stay the keys
ERROR_LABELS = {
    "mean_relative_norm": "mean \u2016e\u2016/\u2016x\u2016",
    "frobenius_ratio": "\u2016E\u2016F/\u2016X\u2016F",
    "rmse_over_range": "RMSE/range",
    "rmse_over_nominal": "RMSE/mean|x|",
    "mean_abs_over_nominal": "mean|e|/mean|x|",
}


def error_label(name) -> str:
    """A definition's label (:data:`ERROR_LABELS`), or the name itself when it has none."""
    return ERROR_LABELS.get(name, name)


def normalised_errors(x, x_hat, start=0, names=None) -> dict:
    """Every named definition of :data:`NORMALISED_ERRORS` (or those in ``names``)."""
    names = list(NORMALISED_ERRORS) if names is None else list(names)
    for nm in names:
        check("error definition", nm, choices=list(NORMALISED_ERRORS))
    parts = _Parts(*_pair(x, x_hat, start))      # checked once, shared by the definitions
    out = {}
    for nm in names:
        try:
            out[nm] = _OF_PARTS[nm](parts)
        except ParameterError:
            if nm in ("rmse_over_range", "rmse_over_nominal", "mean_abs_over_nominal"):
                out[nm] = float("nan")  # undefined for a state that is constant or zero; reported as such
            else:
                raise
    return out


def normalised_error(name, x, x_hat, start=0) -> float:
    """One named definition."""
    check("error definition", name, choices=list(NORMALISED_ERRORS))
    return NORMALISED_ERRORS[name][0](x, x_hat, start)


def definitions_table():
    """The definitions as a DataFrame for the book: the label the tables use
    (:data:`ERROR_LABELS`), the definition, and the name in this module."""
    return pd.DataFrame([(ERROR_LABELS[k], v[1], k) for k, v in NORMALISED_ERRORS.items()],
                        columns=["error", "definition", "name in pvdse_helpers.metrics"]
                        ).set_index("error")


# --------------------------------------------------------------------------- NEES / NIS
def nees(x_true, x_hat, P) -> np.ndarray:
    """Normalised estimation error squared ``e_k^T P_k^-1 e_k``, shape (N,).

    Parameters
    ----------
    x_true, x_hat : ndarray, shape (N, n)
    P : ndarray, shape (N, n, n)
        The filter's covariances (positive definite).
    """
    e = np.asarray(x_true, dtype=float) - np.asarray(x_hat, dtype=float)
    P = np.asarray(P, dtype=float)
    if P.shape != e.shape + e.shape[-1:]:
        raise ParameterError(f"P must have shape {e.shape + e.shape[-1:]}, got {P.shape}")
    return np.einsum("ki,ki->k", e, np.linalg.solve(P, e[..., None])[..., 0])


def nis(innovation, S) -> np.ndarray:
    """Normalised innovation squared ``nu_k^T S_k^-1 nu_k``, shape (N,)."""
    nu = np.asarray(innovation, dtype=float)
    S = np.asarray(S, dtype=float)
    if S.shape != nu.shape + nu.shape[-1:]:
        raise ParameterError(f"S must have shape {nu.shape + nu.shape[-1:]}, got {S.shape}")
    return np.einsum("ki,ki->k", nu, np.linalg.solve(S, nu[..., None])[..., 0])


#: the probability of the chi-square bounds of a consistent filter's NEES and NIS
CHI2_LEVEL = 0.95


def chi2_bounds(dof, n_runs=1, level=CHI2_LEVEL):
    """Two-sided bounds of the average of ``n_runs`` chi-square(dof) values.

    For a consistent filter, the NEES (dof = n) or NIS (dof = m) averaged over
    ``n_runs`` independent runs lies in these bounds with probability ``level``:
    ``chi2.ppf([(1-level)/2, (1+level)/2], n_runs * dof) / n_runs`` (Bar-Shalom, Li
    and Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 5.4).
    """
    dof = check("dof", dof, low=1, integer=True)
    n_runs = check("n_runs", n_runs, low=1, integer=True)
    level = check("level", level, low=0, high=1, low_open=True, high_open=True)
    a = (1 - level) / 2
    lo, hi = stats.chi2.ppf([a, 1 - a], n_runs * dof) / n_runs
    return float(lo), float(hi)


def fraction_inside(values, dof, n_runs=1, level=CHI2_LEVEL) -> float:
    """Fraction of the (run-averaged) NEES or NIS values inside :func:`chi2_bounds`."""
    v = np.asarray(values, dtype=float)
    lo, hi = chi2_bounds(dof, n_runs, level)
    return float(np.mean((v >= lo) & (v <= hi)))


def time_average_bounds(dof, n_steps, n_runs=1, level=CHI2_LEVEL):
    """Bounds of the average over ``n_steps`` steps and ``n_runs`` runs, were the steps
    independent (they are correlated in a filter, so this is the strict textbook test)."""
    n_steps = check("n_steps", n_steps, low=1, integer=True)
    return chi2_bounds(dof, n_runs * n_steps, level)
