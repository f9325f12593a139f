"""How well the record supports each term of an identified model: a bootstrap of the
identification.

:func:`coefficient_uncertainty` resamples the regression rows of an
:class:`~pvdse_helpers.identify.IdentifiedModel` (its smoothed, trimmed samples and their
derivatives) ``n_models`` times and runs the fit's own support rule again on each
resample (a clone of the optimizer the identification used: Algorithm 1 at its gamma and
method, or the contribution rule), or, with ``reselect=False``, re-fits the selected
support by least squares. Per (state equation, feature) the result gives the share of
resamples that keep the term (its inclusion), the spread of the coefficient over the
resamples that keep it (two quantiles and the standard deviation) and the selected
model's value: :class:`CoefficientUncertainty`, with :meth:`~CoefficientUncertainty.table`.

Resampling: blocks of consecutive rows (a moving-block bootstrap, the default) or single
rows drawn independently (what pysindy's ``EnsembleOptimizer(bagging=True)`` does).
The Savitzky-Golay smoothing spreads each sample's sensor noise over a window of rows,
so neighbouring regression rows share their errors; drawing rows one by one treats them
as independent and understates the spread (measured in :data:`RESAMPLINGS`). The rows
are resampled here rather than by ``EnsembleOptimizer`` because that draws from numpy's
global random state (no ``Generator``, so no reproducible ``seed`` without touching
global state), cannot draw blocks and shows no progress; its scheme is kept as
``resampling="rows"``.

The identification itself is not repeated: the resamples reuse the fit's rows, so the
cost is ``n_models`` runs of the optimizer on an ``N x L`` matrix, not ``n_models``
smoothings, and a cached :func:`~pvdse_helpers.identify.identify` result (``cache.py``)
serves as well as a fresh one.

Examples
--------
>>> import numpy as np
>>> from pvdse_helpers.identify import identify
>>> rng = np.random.default_rng(0)
>>> t = np.arange(3000) * 1e-3
>>> u = np.column_stack([np.sin(2 * np.pi * 3 * t), np.cos(2 * np.pi * 5 * t)])
>>> x = np.zeros((3000, 1))
>>> for k in range(2999):                      # x' = -5 x + 2 u0, u1 unused
...     x[k + 1] = x[k] + 1e-3 * (-5 * x[k] + 2 * u[k, 0])
>>> fit = identify(x + 1e-4 * rng.standard_normal(x.shape), u, 1e-3, ["x"], ["u0", "u1"],
...                library="linear", selection="gamma", gamma=50, method="stls")
>>> cu = coefficient_uncertainty(fit, n_models=20, seed=1, progress=False)
>>> cu.table(kept_only=True)[["state", "feature", "inclusion"]].to_dict("records")
[{'state': 'x', 'feature': 'x', 'inclusion': 1.0}, {'state': 'x', 'feature': 'u0', 'inclusion': 1.0}]
"""
from __future__ import annotations

import math
import warnings
from collections import Counter
from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.base import clone
from tqdm import tqdm

from .. import seeding
from ..validation import ParameterError, check, check_bool
from .algorithm1 import refit_on_support
from .fit import IdentifiedModel

__all__ = ["CoefficientUncertainty", "coefficient_uncertainty", "RESAMPLINGS", "N_MODELS_MIN",
           "default_block"]

#: the resampling schemes: ``"blocks"`` (moving blocks of consecutive rows, the default)
#: and ``"rows"`` (rows drawn one by one, with replacement: pysindy's bagging). Measured on
#: the single-stage record of ESTIMATION_DEFAULTS (benchmarks/bench_uncertainty.py: seed 0,
#: 100 resamples, support re-selected), the bootstrap std of the 25 kept terms over their
#: std across 20 other sensor-noise draws on the same run has the median 1.04 with blocks of
#: four smoothing windows and 0.70 with single rows (0.22 at the worst term): rows drawn one
#: by one understate the spread, blocks do not, so blocks are the default. Where the
#: regressors are slow against the smoothing window (the linear system of
#: tests/test_identify_uncertainty.py), the differentiated noise nearly cancels over its
#: lags and both schemes overstate the spread, single rows more than blocks (tested): the
#: blocks' interval errs on the safe side there.
RESAMPLINGS = ("blocks", "rows")

#: the fewest resamples :func:`coefficient_uncertainty` takes (as chapter 11's knob
#: ``n_boot``); quantiles as far out as 5 % and 95 % need many more to be stable
N_MODELS_MIN = 10


def default_block(fit: IdentifiedModel) -> int:
    """The block length [rows] of :func:`coefficient_uncertainty`: four Savitzky-Golay
    windows, so that a block outlasts the smoothing's correlation of neighbouring rows;
    one row for exact derivatives (no smoothing: each row's sensor noise is its own)."""
    window = fit.settings.savgol_window
    return 4 * int(window) if window else 1


@dataclass(frozen=True)
class CoefficientUncertainty:
    """Result of :func:`coefficient_uncertainty`. Arrays are ``(L, n)`` like Xi: rows are
    the features, columns the state equations.

    Attributes
    ----------
    features : tuple of str
        The features' names (:class:`~pvdse_helpers.features.FeatureSet` names).
    states : tuple of str
        The states, one equation ``d<state>/dt`` each.
    value : ndarray
        The selected model's coefficients (``fit.model.xi``), physical units.
    inclusion : ndarray
        Share of the resamples that keep the term, in [0, 1].
    low, high : ndarray
        The quantiles ``quantiles`` of the coefficient over the resamples that keep it
        (NaN where none does).
    std : ndarray
        Standard deviation (ddof 1) of the coefficient over the resamples that keep it
        (NaN where fewer than two do).
    draws : ndarray, shape (n_models, L, n)
        Every resample's coefficients (0 where a resample drops the term).
    quantiles : tuple of float
        The levels of ``low`` and ``high``.
    resampling : str
        ``"blocks"`` or ``"rows"`` (:data:`RESAMPLINGS`).
    block : int
        Rows per block (1 for ``"rows"``).
    fraction : float
        Rows per resample as a share of the record's rows.
    reselect : bool
        Whether each resample chose its own support (else the selected one, re-fitted).
    warnings : tuple of (str, int)
        The warnings the resamples' fits raised, with how many resamples raised each.
    """

    features: tuple
    states: tuple
    value: np.ndarray
    inclusion: np.ndarray
    low: np.ndarray
    high: np.ndarray
    std: np.ndarray
    draws: np.ndarray
    quantiles: tuple
    resampling: str
    block: int
    fraction: float
    reselect: bool
    warnings: tuple = ()

    @property
    def n_models(self) -> int:
        return len(self.draws)

    @property
    def kept(self) -> np.ndarray:
        """Boolean ``(L, n)``: the selected model's support."""
        return self.value != 0

    def table(self, kept_only=False) -> pd.DataFrame:
        """One row per (state, feature), equation by equation in the states' order:
        ``state, feature, value, kept, inclusion, low, high, std``; ``kept_only`` leaves
        out the terms the selected model does not keep."""
        h, i = (a.ravel() for a in np.indices(self.value.shape[::-1]))   # state-major
        out = pd.DataFrame({"state": [self.states[k] for k in h],
                            "feature": [self.features[k] for k in i],
                            "value": self.value[i, h], "kept": self.kept[i, h],
                            "inclusion": self.inclusion[i, h], "low": self.low[i, h],
                            "high": self.high[i, h], "std": self.std[i, h]})
        return out[out["kept"]].reset_index(drop=True) if kept_only else out


def _resample_rows(rng, n, m, block):
    """``m`` row indices of ``range(n)``: ``ceil(m / block)`` blocks of ``block``
    consecutive rows, each starting uniformly in ``[0, n - block]``, cut to ``m``."""
    starts = rng.integers(0, n - block + 1, int(math.ceil(m / block)))
    return (starts[:, None] + np.arange(block)[None, :]).ravel()[:m]


def _physical(opt, coef_map):
    """An optimizer's coefficients ``(n, L)`` in the physical basis."""
    phys = getattr(opt, "coef_physical_", None)
    if phys is not None:
        return np.asarray(phys, dtype=float)
    coef = np.asarray(opt.coef_, dtype=float)
    return coef if coef_map is None else coef @ np.asarray(coef_map).T


def coefficient_uncertainty(fit, n_models=100, *, fraction=1.0, resampling="blocks", block=None,
                            reselect=True, quantiles=(0.05, 0.95), seed=0, progress=True):
    """Bootstrap the identification of ``fit``: how often each term is kept, and how far
    its coefficient moves.

    Parameters
    ----------
    fit : IdentifiedModel
        A result of :func:`pvdse_helpers.identify.identify` (cached or fresh).
    n_models : int
        Resamples, at least :data:`N_MODELS_MIN`.
    fraction : float
        Rows per resample as a share of the fit's rows, in (0, 1]; drawn with
        replacement (1: the ordinary bootstrap; less gives wider spreads).
    resampling : {"blocks", "rows"}
        Moving blocks of ``block`` consecutive rows, or single rows (module docstring).
    block : int, optional
        Rows per block, in [1, number of rows]; default :func:`default_block` (four
        Savitzky-Golay windows, at most the rows). Only with ``resampling="blocks"``.
    reselect : bool
        Run the fit's support rule again on every resample (True, the inclusion then
        says how often the record supports the term), or keep the selected support and
        re-fit its coefficients by least squares (False: the inclusion is 1 on the
        support, 0 elsewhere).
    quantiles : (float, float)
        The levels of ``low`` and ``high``, ``0 <= low < high <= 1``.
    seed : int or numpy.random.Generator
        Seed of the resampling: an int >= 0 (the stream ``(seed, "bootstrap")`` of
        :mod:`pvdse_helpers.seeding`) or a Generator.
    progress : bool
        Show a tqdm bar over the resamples.

    Returns
    -------
    CoefficientUncertainty

    Raises
    ------
    ParameterError
        For a bad parameter, before any resample.
    """
    if not isinstance(fit, IdentifiedModel):
        raise ParameterError("parameter 'fit' must be an IdentifiedModel (a result of "
                             f"pvdse_helpers.identify.identify), got {type(fit).__name__}")
    n_models = check("n_models", n_models, low=N_MODELS_MIN, integer=True)
    fraction = check("fraction", fraction, low=0, low_open=True, high=1)
    resampling = check("resampling", resampling, choices=RESAMPLINGS)
    reselect = check_bool("reselect", reselect)
    progress = check_bool("progress", progress)
    if isinstance(quantiles, (str, bytes)) or not hasattr(quantiles, "__len__") or len(quantiles) != 2:
        raise ParameterError(f"parameter 'quantiles' must be two levels (low, high), got {quantiles!r}")
    q_lo = check("quantiles[0]", quantiles[0], low=0, high=1)
    q_hi = check("quantiles[1]", quantiles[1], low=q_lo, low_open=True, high=1)
    N = len(fit.x)
    if resampling == "rows":
        if block is not None:
            raise ParameterError("parameter 'block' belongs to resampling='blocks'; with "
                                 f"resampling='rows' it must be None, got {block!r}")
        block = 1
    else:
        block = check("block", min(default_block(fit), N) if block is None else block, low=1, high=N,
                      integer=True)
    rng = seed if isinstance(seed, np.random.Generator) else seeding.rng(int(seed), "bootstrap")
    m = max(1, int(round(fraction * N)))

    lib, Y = fit.library, np.asarray(fit.xdot, dtype=float)
    if reselect:
        # the library matrix in the basis the optimizer fitted (centred when conditioned)
        theta = lib.fit_matrix(fit.x, fit.u)
        template = fit.sindy.optimizer
    else:
        theta = fit.features.evaluate(fit.x, fit.u)
    support = fit.support
    L, n = support.shape
    draws = np.zeros((n_models, L, n))
    caught = Counter()
    for b in tqdm(range(n_models), desc="coefficient bootstrap", disable=not progress):
        rows = _resample_rows(rng, N, m, block)
        if reselect:
            opt = clone(template)
            with warnings.catch_warnings(record=True) as ws:
                warnings.simplefilter("always")
                opt.fit(theta[rows], Y[rows])
            caught.update({f"{w.category.__name__}: {w.message}" for w in ws})
            draws[b] = _physical(opt, lib.coef_map).T
        else:
            draws[b] = refit_on_support(theta[rows], Y[rows], support.T).T

    keep = draws != 0
    inclusion = keep.mean(axis=0)
    where = np.where(keep, draws, np.nan)
    n_keep = keep.sum(axis=0)
    with warnings.catch_warnings():          # all-NaN slices (never kept) give NaN, as meant
        warnings.simplefilter("ignore", RuntimeWarning)
        low, high = np.nanquantile(where, [q_lo, q_hi], axis=0)
        std = np.where(n_keep >= 2, np.nanstd(where, axis=0, ddof=1), np.nan)
    return CoefficientUncertainty(
        features=tuple(fit.features.names), states=tuple(fit.model.state_names),
        value=np.asarray(fit.model.xi, dtype=float).copy(), inclusion=inclusion, low=low,
        high=high, std=std, draws=draws, quantiles=(q_lo, q_hi), resampling=resampling,
        block=block, fraction=fraction, reselect=reselect, warnings=tuple(sorted(caught.items())))
