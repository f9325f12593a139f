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
from dataclasses import dataclass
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


#: The regularisations of :func:`fit_edmdc`, in words.
REGULARISATIONS = {
    "none": "none (pydmd's exact DMDc)",
    "svd": "SVD truncation of [psi; u] at the optimal hard threshold (pydmd, Gavish and Donoho)",
    "ridge": "ridge, its weight by generalised cross-validation",
}


@dataclass(frozen=True)
class EdmdOptions:
    """The choices of :func:`fit_edmdc` beside its degree and smoothing, with its defaults
    (the chapter's own EDMDc).

    Attributes
    ----------
    regularisation : str
        One of :data:`REGULARISATIONS`.
    input_products : bool
        The control part also holds every state-input product.
    """

    regularisation: str = "none"
    input_products: bool = False

    def __post_init__(self):
        check("regularisation", self.regularisation, choices=tuple(REGULARISATIONS))
        check_bool("input_products", self.input_products)


#: The dictionary and regularisation variants chapter 09 runs beside the chapter's own
#: EDMDc (the first): ``name -> (EdmdOptions, words)``.
EDMD_VARIANTS = {
    "plain": (EdmdOptions(), "EDMDc as the chapter runs it (inputs linear, no regularisation)"),
    "svd": (EdmdOptions(regularisation="svd"), "EDMDc, SVD-truncated"),
    "ridge": (EdmdOptions(regularisation="ridge"), "EDMDc, ridge"),
    "products": (EdmdOptions(input_products=True), "EDMDc with state \u00d7 input products"),
    "products_ridge": (EdmdOptions(input_products=True, regularisation="ridge"),
                       "EDMDc with state \u00d7 input products, ridge"),
}


def ridge_gcv(A, Y, weights=None):
    """``(W, lam)``: the ridge solution of ``A W = Y`` (columns of ``A`` scaled to unit
    norm, the scaling undone in ``W``), ``lam`` chosen by generalised cross-validation
    over a log grid of ``s_max**2 * 10**-12 .. s_max**2`` (one SVD)."""
    scale = np.linalg.norm(A, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    U, s, Vt = np.linalg.svd(A / scale, full_matrices=False)
    UtY = U.T @ Y
    resid0 = float(np.sum(Y ** 2) - np.sum(UtY ** 2))     # outside the range of A
    best = None
    N = len(A)
    for lam in s[0] ** 2 * np.logspace(-12, 0, 49):
        f = s ** 2 / (s ** 2 + lam)
        rss = resid0 + float(np.sum(((1 - f)[:, None] * UtY) ** 2))
        gcv = rss / (N - f.sum()) ** 2
        if best is None or gcv < best[0]:
            best = (gcv, lam, f)
    _, lam, f = best
    W = Vt.T @ ((f / s)[:, None] * UtY)
    return W / scale[:, None], float(lam)


def fit_edmdc(x, u, dt, state_names, input_names, degree=2, savgol_window=51, savgol_order=3,
              smooth_snapshots=True, regularisation="none", input_products=False) -> MethodFit:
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
    regularisation : {"none", "svd", "ridge"}
        :data:`REGULARISATIONS`: the exact DMDc fit (pydmd), the same with the snapshot
        matrix ``[psi; u]`` truncated at pydmd's optimal hard threshold, or a ridge fit
        of the state rows with its weight by generalised cross-validation
        (:func:`ridge_gcv`).
    input_products : bool
        Add every product ``z_i v_j`` of a scaled state and a scaled varying input to the
        control part (``d * Vdc``, ``Vcd * Vdc``, ...), which a dictionary with linear
        inputs cannot represent.
    """
    degree = check("degree", degree, low=1, high=3, integer=True)
    regularisation = check("regularisation", regularisation, choices=tuple(REGULARISATIONS))
    input_products = check_bool("input_products", input_products)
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
    d = len(inn)
    # the control part over the variables w = [z, v] (v: every input, scaled; only the
    # varying ones used): the linear inputs, then the state x input products
    umean, ustd = u.mean(axis=0), u.std(axis=0)
    ustd = np.where(ustd > 0, ustd, 1.0)
    ctrl = []
    for j in keep:
        p = np.zeros(n + d, dtype=np.int64)
        p[n + j] = 1
        ctrl.append(p)
    if input_products:
        for i in range(n):
            for j in keep:
                p = np.zeros(n + d, dtype=np.int64)
                p[i] = p[n + j] = 1
                ctrl.append(p)
    ctrl = np.array(ctrl, dtype=np.int64).reshape(-1, n + d)
    wvals = np.column_stack([(x - mean) / std, (u - umean) / ustd])
    control = lift(wvals, ctrl)
    if regularisation == "ridge":
        Wz, lam = ridge_gcv(np.column_stack([psi, control])[:-1], psi[1:, 1:1 + n])
        Kz, Bz = Wz[:len(P)].T, Wz[len(P):].T                 # (n, M), (n, C)
    else:
        lam = None
        K, B = dmdc_matrices(psi, control, svd_rank_omega=0 if regularisation == "svd" else -1)
        Kz, Bz = K[1:1 + n], B[1:1 + n]
    # rows 1..n of the lifted map are z[k+1]; x[k+1] = mean + std * z[k+1]; every term
    # expanded into monomials of the raw [x, u]
    full_mean = np.concatenate([mean, umean])
    full_std = np.concatenate([std, ustd])
    terms = [(np.concatenate([p, np.zeros(d, dtype=np.int64)]), Kz[:, i]) for i, p in enumerate(P)]
    terms += [(p, Bz[:, q]) for q, p in enumerate(ctrl)]
    coef = {}
    for p, a in terms:
        if not np.any(a):
            continue
        for raw, c in expand_monomial(p, full_mean, full_std).items():
            coef.setdefault(raw, np.zeros(n))[:] += std * a * c
    coef.setdefault((0,) * (n + d), np.zeros(n))[:] += mean
    raw = sorted(coef, key=lambda r: (sum(r), [-v for v in r]))
    powers = np.array(raw, dtype=np.int64).reshape(-1, n + d)
    W = np.array([coef[key] for key in raw]).reshape(-1, n)
    L = len(powers)
    features = FeatureSet(sn, inn, powers, np.zeros(L, dtype=np.int64), -np.ones(L, dtype=np.int64))
    model = discrete_to_rhs(features, W, dt)
    seconds = time.perf_counter() - t0
    return MethodFit("edmdc", model, seconds, dt, True,
                     info={"features": L, "lifted_dimension": len(P), "degree": degree,
                           "smoothed": smooth_snapshots, "regularisation": regularisation,
                           "input_products": input_products, "control_terms": len(ctrl),
                           "ridge_weight": lam})
