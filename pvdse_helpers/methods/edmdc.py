"""(d) Extended DMD with control on a polynomial dictionary: a Koopman approximation.

The state is lifted to ``psi(z)``, every monomial of degree at most ``degree`` in the
centred, scaled states ``z = (x - mean) / std`` (the constant included); pydmd's DMDc
fits the lifted linear map ``psi[k+1] = K psi[k] + B u[k]`` (Korda and Mezic's
EDMD with control: the input enters linearly). The lifted state is mapped back to ``x``
through its linear monomials, ``x[k+1] = mean + std * (K psi(z[k]) + B u[k])[z rows]``,
one step at a time: the filter's state stays ``x``, so that its covariance, its
measurement ``y = x[measured]`` and its errors are those of every other method, and the
lifted state is recomputed from the estimate at each step rather than carried along.

The scaling is undone exactly: each monomial of ``z`` is expanded into monomials of the
raw ``x`` (:func:`expand_monomial`), so the model is a plain FeatureModel, a polynomial
of degree ``degree`` in ``x`` plus linear inputs, and the discrete map becomes the UKF's
right-hand side through :func:`.base.discrete_to_rhs`. The snapshots get the same
Savitzky-Golay smoothing as every other method (``smooth_snapshots``).
"""
from __future__ import annotations

import itertools
import time
from math import comb

import numpy as np

from ..features import FeatureSet
from ..validation import check, check_bool
from .base import MethodFit, check_record, discrete_to_rhs, smooth, varying_inputs
from .dmdc import dmdc_matrices


def monomial_powers(n, degree):
    """Exponent rows (M, n) of every monomial of degree 0..degree in n variables,
    ordered by degree (row 0 is the constant, rows 1..n the variables)."""
    rows = [np.zeros(n, dtype=np.int64)]
    for deg in range(1, degree + 1):
        for combo in itertools.combinations_with_replacement(range(n), deg):
            p = np.zeros(n, dtype=np.int64)
            for j in combo:
                p[j] += 1
            rows.append(p)
    return np.array(rows)


def lift(z, powers):
    """``psi(z)``: the monomials ``prod_j z_j ** p_j`` of each row of ``powers``, shape (N, M)."""
    z = np.asarray(z, dtype=float)
    out = np.ones((len(z), len(powers)))
    for i, p in enumerate(powers):
        for j in np.flatnonzero(p):
            out[:, i] *= z[:, j] ** int(p[j])
    return out


def expand_monomial(p, mean, std):
    """``prod_j ((x_j - mean_j) / std_j) ** p_j`` as ``{raw powers: coefficient}``
    (the binomial expansion of each factor)."""
    terms = {}
    choices = [range(int(pj) + 1) for pj in p]
    for ks in itertools.product(*choices):
        c = 1.0
        for j, (pj, kj) in enumerate(zip(p, ks)):
            if pj:
                c *= comb(int(pj), kj) * (-mean[j]) ** (int(pj) - kj) / std[j] ** int(pj)
        terms[ks] = terms.get(ks, 0.0) + c
    return terms


def fit_edmdc(x, u, dt, state_names, input_names, degree=2, savgol_window=51, savgol_order=3,
              smooth_snapshots=True) -> MethodFit:
    """EDMD with control on monomials of degree at most ``degree``, mapped back to ``x``.

    Parameters
    ----------
    x, u : ndarray, shape (N, n), (N, d)
    dt : float
        Sample time [s]; the model holds at this step only.
    state_names, input_names : sequence of str
    degree : int
        Highest degree of the dictionary, in [1, 3] (1 is DMDc on the scaled states).
    savgol_window, savgol_order : int
        Smoothing of the snapshots (the sparse regression's).
    smooth_snapshots : bool
    """
    degree = check("degree", degree, low=1, high=3, integer=True)
    x, u, dt, sn, inn = check_record(x, u, dt, state_names, input_names, min_samples=3 * savgol_window)
    smooth_snapshots = check_bool("smooth_snapshots", smooth_snapshots)
    n = len(sn)
    t0 = time.perf_counter()
    if smooth_snapshots:
        cut = slice(savgol_window // 2, len(x) - savgol_window // 2)
        x, u = smooth(x, savgol_window, savgol_order)[cut], smooth(u, savgol_window, savgol_order)[cut]
    mean, std = x.mean(axis=0), x.std(axis=0)
    std = np.where(std > 0, std, 1.0)
    P = monomial_powers(n, degree)
    psi = lift((x - mean) / std, P)
    keep = varying_inputs(u, inn)
    K, B = dmdc_matrices(psi, u[:, keep])
    # rows 1..n of the lifted map are z[k+1]; x[k+1] = mean + std * z[k+1]
    coef = {}
    for h in range(n):
        for i, p in enumerate(P):
            a = K[1 + h, i]
            if a == 0:
                continue
            for raw, c in expand_monomial(p, mean, std).items():
                coef.setdefault(raw, np.zeros(n))[h] += std[h] * a * c
        coef.setdefault((0,) * n, np.zeros(n))[h] += mean[h]
    raw = sorted(coef, key=lambda r: (sum(r), [-v for v in r]))
    nz = n + len(inn)
    powers = np.zeros((len(raw) + len(keep), nz), dtype=np.int64)
    W = np.zeros((len(raw) + len(keep), n))
    for r, key in enumerate(raw):
        powers[r, :n] = key
        W[r] = coef[key]
    for q, j in enumerate(keep):
        powers[len(raw) + q, n + j] = 1
        W[len(raw) + q] = std * B[1:1 + n, q]
    L = len(powers)
    features = FeatureSet(sn, inn, powers, np.zeros(L, dtype=np.int64), -np.ones(L, dtype=np.int64))
    model = discrete_to_rhs(features, W, dt)
    seconds = time.perf_counter() - t0
    return MethodFit("edmdc", model, seconds, dt, True,
                     info={"features": L, "lifted_dimension": len(P), "degree": degree,
                           "smoothed": smooth_snapshots})
