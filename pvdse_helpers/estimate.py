"""The paper's unscented Kalman filter (Section IV-C), on filterpy and as a compiled engine.

The filter estimates the states of a model written as a feature library times Xi
(:class:`pvdse_helpers.features.FeatureModel`): the identified model for the
data-driven filter, ``true_model(params)`` for the physics-based one. As in the paper:

* transition ``F(x, u) = x + dt * f(x, u)`` (Euler, eq. 22), with the inputs ``u``
  known at every step; the transition into step ``k`` uses ``u[k-1]``;
* measurement ``y = x[measured]`` (default ``[Vod, Voq, Vdc]``), ``R = 1e-2 I``;
* 2n+1 sigma points with equal weights: filterpy's ``JulierSigmaPoints(n, kappa=0.5)``
  gives ``Wm = Wc = 1/(2n+1)`` and the spread ``sqrt((n + 1/2) P)``.

Two engines run the same filter: ``"filterpy"`` (filterpy's ``UnscentedKalmanFilter``,
a Python loop over sigma points, the reference) and ``"numba"`` (the whole loop as one
compiled function, about two orders of magnitude faster, equal to the reference to
1e-9: ``tests/test_estimate.py``). filterpy 2.0.0 redraws the sigma points from the
predicted ``(x, P + Q)`` before the update; for the linear measurement ``y = x[measured]``
that unscented transform is exact, and the numba engine uses its closed form.

The paper's own formulas (eqs. 23-28) are not one consistent unscented transform: they
spread the points by ``sqrt(n P)``, average the mean over 2n+1 points, the state
covariance over the 2n outer points, and the output covariances over 2n+1 points,
with the outputs of the propagated (not redrawn) points. ``variant="paper"`` runs them
literally (numba engine only); the chapter shows what it changes.

The adaptive form (Section IV-C.4) with the augmented input ``u_a = [u, d]``: ``d``
are parameters that may change and are known when they change (the paper's
Assumption 1). The filter takes them either as a :class:`ModelSchedule` (the model
rebuilt, or re-identified, for each new ``d``: :func:`schedule_from_parameters`) or
literally as extra input columns of a model whose Xi is affine in ``d``
(:func:`augmented_physics_model`, :func:`augment_inputs`).

Examples
--------
>>> import numpy as np
>>> from pvdse_helpers.features import FeatureModel
>>> m = FeatureModel.from_terms(("x", "v"), ("a",), {"x": {"v": 1.0}, "v": {"a": 1.0}})
>>> t = np.arange(50) * 1e-2
>>> s = UKFSettings(dt=1e-2, measured=("x",), R=[[1e-2]], Q=1e-6)
>>> res = run_ukf(m, t, np.zeros((50, 1)), np.zeros((50, 1)), [0.0, 0.0], np.eye(2),
...               s, engine="filterpy", progress=False)
>>> res.x.shape
(50, 2)
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .features import TRIG_COS, TRIG_SIN, FeatureModel
from .validation import ParameterError, check

try:  # numba is pinned in environment.txt; the filterpy engine works without it
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

ENGINES = ("numba", "filterpy")
VARIANTS = ("julier", "paper")

SOURCE_PAPER = "the paper, Section V-A"


class FilterDivergedError(RuntimeError):
    """The filter's estimate or covariance left the finite, bounded region.

    Attributes
    ----------
    step : int
        Index of the time step at which it happened.
    time : float
        Its time [s].
    state : str
        The state (or covariance entry) that failed.
    """

    def __init__(self, message, step, time, state):
        super().__init__(message)
        self.step, self.time, self.state = step, time, state


# --------------------------------------------------------------------------- settings
def _as_cov(name, value, size, *, definite):
    """A covariance given as a scalar (times I), a vector (diagonal) or a matrix."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.ndim == 1:
        if a.shape != (size,):
            raise ParameterError(f"parameter {name!r} as a diagonal must have {size} entries, "
                                 f"got shape {a.shape}")
        a = np.diag(a)
    if a.shape != (size, size):
        raise ParameterError(f"parameter {name!r} must be a {size} x {size} matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"parameter {name!r} must be finite")
    if not np.allclose(a, a.T, rtol=1e-12, atol=0.0):
        raise ParameterError(f"parameter {name!r} must be symmetric")
    w = np.linalg.eigvalsh(a)
    scale = max(float(np.max(np.abs(w))), np.finfo(float).tiny)
    if definite and not w.min() > 0:
        raise ParameterError(f"parameter {name!r} must be positive definite, "
                             f"its smallest eigenvalue is {w.min():.3g}")
    if not definite and w.min() < -1e-12 * scale:
        raise ParameterError(f"parameter {name!r} must be positive semi-definite, "
                             f"its smallest eigenvalue is {w.min():.3g}")
    a = 0.5 * (a + a.T)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class UKFSettings:
    """Settings of the unscented Kalman filter (SI units).

    Attributes
    ----------
    dt : float
        Filter time step [s]; must equal the spacing of the time grid. 1e-4 s: the
        paper's sample time (Section V-A).
    measured : tuple of str
        Measured states: ``("Vod", "Voq", "Vdc")``, the paper's ``y = [x5, x6, x7]``
        (Section IV-B).
    R : float or array, shape (m, m)
        Measurement-noise covariance [V^2]; a scalar means ``R * I``. ``1e-2 I``: the
        paper (Section V-A).
    Q : float or array, shape (n, n)
        Process-noise covariance per step, in the states' units squared; a scalar means
        ``Q * I``. The paper gives the truth's process noise (sigma I, Section V-C) but
        not the filter's: 1e-6 I chosen here, because a filter needs some process noise
        to keep its gain and 1e-6 is small against every state's variation.
    kappa : float
        Julier's spread parameter [1]; 0.5 gives the paper's equal weights 1/(2n+1)
        (Section IV-C.2).
    variant : str
        ``"julier"`` (filterpy's unscented transform) or ``"paper"`` (the paper's
        formulas literally, see the module docstring).
    jitter : float
        Relative jitter added to the diagonal when a Cholesky factorisation fails:
        ``jitter * mean(diag) * 10**k`` at the k-th retry. 1e-12 chosen here, because
        it is far below any covariance the filter reports yet lifts rounding-level
        indefiniteness.
    max_jitter_tries : int
        Retries before the filter gives up with :class:`FilterDivergedError`. 8 chosen
        here (up to a relative 1e-5 of the diagonal).
    divergence_bound : float
        A state estimate larger in magnitude than this [V or A] counts as diverged. 1e6
        chosen here: a thousand times the largest voltage of the systems.
    """

    dt: float = 1e-4
    measured: tuple = ("Vod", "Voq", "Vdc")
    R: object = 1e-2
    Q: object = 1e-6
    kappa: float = 0.5
    variant: str = "julier"
    jitter: float = 1e-12
    max_jitter_tries: int = 8
    divergence_bound: float = 1e6

    SOURCES = {
        "dt": SOURCE_PAPER, "measured": "the paper, Section IV-B", "R": SOURCE_PAPER,
        "Q": "chosen here, because the paper gives the filter's Q nowhere",
        "kappa": "gives the paper's equal weights 1/(2n+1), Section IV-C.2",
        "variant": "chosen here: a consistent unscented transform (the paper's is not)",
        "jitter": "chosen here", "max_jitter_tries": "chosen here",
        "divergence_bound": "chosen here",
    }

    def __post_init__(self):
        check("dt", self.dt, low=0, low_open=True)
        if isinstance(self.measured, str) or len(self.measured) == 0:
            raise ParameterError(f"parameter 'measured' must be a non-empty tuple of state names, "
                                 f"got {self.measured!r}")
        object.__setattr__(self, "measured", tuple(self.measured))
        if len(set(self.measured)) != len(self.measured):
            raise ParameterError(f"parameter 'measured' names a state twice: {self.measured!r}")
        object.__setattr__(self, "R", _as_cov("R", self.R, len(self.measured), definite=True))
        check("kappa", self.kappa, low=0, high=100)
        check("variant", self.variant, choices=VARIANTS)
        check("jitter", self.jitter, low=0, low_open=True, high=1e-3)
        check("max_jitter_tries", self.max_jitter_tries, low=0, high=30, integer=True)
        check("divergence_bound", self.divergence_bound, low=0, low_open=True)

    def q_matrix(self, n):
        """Q as an ``n x n`` matrix (validated)."""
        return _as_cov("Q", self.Q, n, definite=False)

    def as_rows(self, n=None):
        """(setting, value, source) rows for the chapter's settings table."""
        q = self.Q if np.ndim(self.Q) == 0 else "matrix"
        r = self.R
        r_text = f"{r[0, 0]:g} I" if np.allclose(r, r[0, 0] * np.eye(len(r))) else "matrix"
        return [("dt [s]", f"{self.dt:g}", self.SOURCES["dt"]),
                ("measured", ", ".join(self.measured), self.SOURCES["measured"]),
                ("R", r_text, self.SOURCES["R"]),
                ("Q", f"{q:g} I" if not isinstance(q, str) else q, self.SOURCES["Q"]),
                ("kappa", f"{self.kappa:g}", self.SOURCES["kappa"]),
                ("variant", self.variant, self.SOURCES["variant"]),
                ("jitter", f"{self.jitter:g}", self.SOURCES["jitter"])]


def sigma_weights(n, kappa=0.5, variant="julier"):
    """Spread factor and weights of the 2n+1 sigma points.

    Parameters
    ----------
    n : int
        State dimension.
    kappa : float
        Julier's parameter (``variant="julier"``).
    variant : str
        ``"julier"`` or ``"paper"``.

    Returns
    -------
    c : float
        Sigma points are ``x`` and ``x +- columns of chol(c P)``.
    Wm, Wc_x, Wc_y : ndarray, shape (2n+1,)
        Weights of the mean, the state covariance and the output (cross-)covariances.
    redraw : bool
        Whether the update redraws sigma points from the predicted ``(x, P)`` (filterpy
        2.0.0) or uses the propagated ones (the paper).
    """
    check("variant", variant, choices=VARIANTS)
    if variant == "julier":
        w = np.full(2 * n + 1, 0.5 / (n + kappa))
        w[0] = kappa / (n + kappa)
        return float(n + kappa), w, w.copy(), w.copy(), True
    wm = np.full(2 * n + 1, 1.0 / (2 * n + 1))       # eq. (25): mean over 2n+1 points
    wcx = np.full(2 * n + 1, 1.0 / (2 * n))          # eq. (26): covariance over i = 1..2n
    wcx[0] = 0.0
    return float(n), wm, wcx, wm.copy(), False       # eqs. (27)-(28): over 2n+1 points


# --------------------------------------------------------------------------- models
@dataclass(frozen=True)
class ModelSchedule:
    """Models that take over at given times (a re-identified model, new parameters, ...).

    Attributes
    ----------
    times : tuple of float
        Start time [s] of each model, increasing; the first model runs before
        ``times[1]`` whatever ``times[0]`` is.
    models : tuple of FeatureModel
        One per time, all with the same state and input names.
    """

    times: tuple
    models: tuple

    def __post_init__(self):
        times = tuple(float(t) for t in self.times)
        models = tuple(self.models)
        if len(times) != len(models) or not models:
            raise ParameterError("ModelSchedule needs one model per start time, at least one")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ParameterError(f"ModelSchedule times must increase, got {times}")
        for m in models:
            if not isinstance(m, FeatureModel):
                raise ParameterError(f"ModelSchedule models must be FeatureModel, got {type(m).__name__}")
            if m.state_names != models[0].state_names or m.input_names != models[0].input_names:
                raise ParameterError("all models of a ModelSchedule must share state and input names")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "models", models)

    @classmethod
    def of(cls, model) -> "ModelSchedule":
        """A schedule from a FeatureModel, a schedule, or a list of (time, model) pairs."""
        if isinstance(model, ModelSchedule):
            return model
        if isinstance(model, FeatureModel):
            return cls((0.0,), (model,))
        try:
            pairs = list(model)
            return cls(tuple(p[0] for p in pairs), tuple(p[1] for p in pairs))
        except (TypeError, IndexError):
            raise ParameterError(f"model must be a FeatureModel, a ModelSchedule or (time, model) "
                                 f"pairs, got {type(model).__name__}") from None

    @property
    def state_names(self):
        return self.models[0].state_names

    @property
    def input_names(self):
        return self.models[0].input_names

    def switch_steps(self, t):
        """Index of the first transition each model makes on the grid ``t``.

        The transition from step ``k - 1`` to ``k`` uses the model active at ``t[k-1]``.
        """
        t = np.asarray(t, dtype=float)
        starts = [1] + [int(np.searchsorted(t, s - 1e-9 * (t[1] - t[0]), side="left")) + 1
                        for s in self.times[1:]]
        return [min(max(s, 1), len(t)) for s in starts]


def schedule_from_parameters(change_times, values, model_for, initial) -> ModelSchedule:
    """The adaptive filter's models for parameters ``d`` known when they change.

    Parameters
    ----------
    change_times : sequence of float
        Times [s] at which ``d`` changes (Assumption 1 of the paper: changes are known).
    values : sequence of dict
        The new ``d`` at each change, e.g. ``[{"Rg": 2.90}]``.
    model_for : callable
        ``model_for(d)`` -> FeatureModel for the parameters ``d`` (e.g. the physics model
        rebuilt, :func:`physics_model_for`, or a re-identified model).
    initial : dict
        ``d`` before the first change.
    """
    if len(change_times) != len(values):
        raise ParameterError("schedule_from_parameters: one value dict per change time")
    models = [model_for(dict(initial))]
    d = dict(initial)
    for v in values:
        d.update(v)
        models.append(model_for(dict(d)))
    return ModelSchedule((0.0,) + tuple(float(c) for c in change_times), tuple(models))


def physics_model_for(system, params):
    """``d -> system.true_model(params.with_(**d))``: the physics filter's model for ``d``."""
    from .systems import get_system

    sysm = get_system(system)
    return lambda d: sysm.true_model(params.with_(**d))


def augmented_physics_model(system, params, d_names=("Rg",)) -> FeatureModel:
    """The physics model with the parameters ``d`` as extra inputs: ``f(x, [u, d])``.

    Each feature whose coefficient depends on a parameter of ``d_names`` gets a copy
    multiplied by that parameter (e.g. ``Iod`` with ``-Rg/Lg`` becomes ``Iod*Rg`` with
    ``-1/Lg``), so that one fixed Xi is exact for every value of ``d``: the paper's
    augmented input ``u_a = [u, d]``. Works for parameters that enter Xi affinely
    (the resistances); others raise.
    """
    from .features import FeatureSet
    from .systems import get_system

    sysm = get_system(system)
    base = sysm.true_model(params)
    fs = base.features
    names = list(fs.names)
    xi = base.xi.copy()
    extra_names, extra_rows = [], []
    for dn in d_names:
        if not hasattr(params, dn):
            raise ParameterError(f"d_names: {dn!r} is not a parameter of {type(params).__name__}")
        v0 = getattr(params, dn)
        xs = [sysm.true_model(params.with_(**{dn: v0 * s})).xi for s in (1.0, 1.5, 2.0)]
        if any(x.shape != base.xi.shape for x in xs):
            raise ParameterError(f"d_names: changing {dn!r} changes the model's features")
        slope = (xs[1] - xs[0]) / (0.5 * v0)
        if not np.allclose(xs[2], xs[0] + slope * v0, rtol=1e-9, atol=1e-9 * np.abs(xs[0]).max()):
            raise ParameterError(f"d_names: {dn!r} does not enter the model affinely; "
                                 "use schedule_from_parameters instead")
        xi -= slope * v0          # the part of Xi that does not depend on dn
        for i in np.flatnonzero(np.any(slope != 0, axis=1)):
            extra_names.append(_times(names[i], dn))
            extra_rows.append(slope[i])
    new_inputs = fs.input_names + tuple(d_names)
    fs2 = FeatureSet.from_names(fs.state_names, new_inputs, names + extra_names)
    return FeatureModel(fs2, np.vstack([xi] + [r[None] for r in extra_rows]))


def _times(feature, var):
    """The name of ``feature * var`` (``var`` into the numerator)."""
    num, slash, den = feature.partition("/")
    num = var if num in ("", "1") else f"{num}*{var}"
    return num + slash + den


def augment_inputs(t, u, initial, change_times=(), values=()):
    """Append the parameter columns ``d`` to the inputs: ``u_a = [u, d]``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time grid [s].
    u : ndarray, shape (N, d)
        Inputs.
    initial : dict
        ``d`` before the first change, e.g. ``{"Rg": 3.5}`` (column order = key order).
    change_times, values :
        As in :func:`schedule_from_parameters`: ``d`` holds its new value from each time on.
    """
    t = np.asarray(t, dtype=float)
    cols = {k: np.full(len(t), float(v)) for k, v in initial.items()}
    for tc, v in zip(change_times, values):
        for k, val in v.items():
            if k not in cols:
                raise ParameterError(f"augment_inputs: {k!r} is not in the initial parameters {list(cols)}")
            cols[k][t >= tc] = float(val)
    return np.column_stack([np.asarray(u, dtype=float)] + list(cols.values()))


def _compile_model(model: FeatureModel):
    """The arrays the numba engine evaluates: features with a nonzero coefficient only."""
    fs = model.features
    keep = np.flatnonzero(np.any(model.xi != 0, axis=1))
    if keep.size == 0:
        keep = np.array([0])
    powers = fs.powers[keep]
    nnz = np.count_nonzero(powers, axis=1).astype(np.int64)
    width = max(int(nnz.max()), 1)
    nzj = np.zeros((len(keep), width), dtype=np.int64)
    nzp = np.zeros((len(keep), width), dtype=np.int64)
    for r, row in enumerate(powers):
        js = np.flatnonzero(row)
        nzj[r, :len(js)] = js
        nzp[r, :len(js)] = row[js]
    xi = model.xi[keep]
    # Xi is sparse (each feature enters one to three equations): keep its nonzeros per row
    cnt = np.count_nonzero(xi, axis=1).astype(np.int64)
    xh = np.zeros((len(keep), max(int(cnt.max()), 1)), dtype=np.int64)
    xv = np.zeros(xh.shape)
    for r, row in enumerate(xi):
        hs = np.flatnonzero(row)
        xh[r, :len(hs)] = hs
        xv[r, :len(hs)] = row[hs]
    return (nzj, nzp, nnz, np.ascontiguousarray(fs.trig[keep], dtype=np.int64),
            np.ascontiguousarray(fs.trig_var[keep], dtype=np.int64), xh, xv, cnt)


# --------------------------------------------------------------------------- numba engine
if njit is not None:

    @njit(cache=True)
    def _chol_lower(A, L):
        # A hand-written Cholesky (7-8 states) because numba's np.linalg.cholesky reports
        # failure only by raising; this one returns a flag the loop retries on with jitter.
        n = A.shape[0]
        for i in range(n):
            for j in range(n):
                L[i, j] = 0.0
        for j in range(n):
            s = A[j, j]
            for k in range(j):
                s -= L[j, k] * L[j, k]
            if not (s > 0.0):  # also catches NaN
                return False
            d = math.sqrt(s)
            L[j, j] = d
            for i in range(j + 1, n):
                s = A[i, j]
                for k in range(j):
                    s -= L[i, k] * L[j, k]
                L[i, j] = s / d
        return True

    @njit(cache=True)
    def _sqrt_jitter(P, c, jitter, max_tries, A, L):
        # chol(c P), retrying with A + jitter*mean(diag A)*10^k I; returns tries used, -1 if failed
        n = P.shape[0]
        for i in range(n):
            for j in range(n):
                A[i, j] = c * P[i, j]
        if _chol_lower(A, L):
            return 0
        m = 0.0
        for i in range(n):
            m += abs(A[i, i])
        m /= n
        if not (m > 0.0) or not math.isfinite(m):
            m = 1.0
        for k in range(max_tries):
            eps = jitter * m * 10.0 ** k
            for i in range(n):
                for j in range(n):
                    A[i, j] = c * P[i, j]
                A[i, i] += eps
            if _chol_lower(A, L):
                return k + 1
        return -1

    @njit(cache=True)
    def _spd_inverse(S, L, out):
        # inverse of a symmetric positive definite matrix through its Cholesky factor,
        # written here to avoid a LAPACK call and two allocations per filter step
        n = S.shape[0]
        if not _chol_lower(S, L):
            return False
        for c in range(n):
            # solve L L^T v = e_c: forward, then backward substitution
            for i in range(n):
                acc = 1.0 if i == c else 0.0
                for k in range(i):
                    acc -= L[i, k] * out[k, c]
                out[i, c] = acc / L[i, i]
            for i in range(n - 1, -1, -1):
                acc = out[i, c]
                for k in range(i + 1, n):
                    acc -= L[k, i] * out[k, c]
                out[i, c] = acc / L[i, i]
        return True

    @njit(cache=True)
    def _ipow(z, p):
        if p == 1:
            return z
        if p == 2:
            return z * z
        if p == -1:
            return 1.0 / z
        return z ** float(p)

    @njit(cache=True)
    def _propagate(sig, u, dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, out):
        # out[s] = sig[s] + dt * (theta(sig[s], u) @ xi) for all sigma points at once
        ns, n = sig.shape
        nf = xh.shape[0]
        for s in range(ns):
            for h in range(n):
                out[s, h] = 0.0
            for l in range(nf):
                v = 1.0
                for q in range(nnz[l]):
                    j = nzj[l, q]
                    zj = sig[s, j] if j < n else u[j - n]
                    v *= _ipow(zj, nzp[l, q])
                if trig[l] != 0:
                    j = trig_var[l]
                    zj = sig[s, j] if j < n else u[j - n]
                    if trig[l] == 1:
                        v *= math.sin(zj)
                    else:
                        v *= math.cos(zj)
                for q in range(cnt[l]):
                    out[s, xh[l, q]] += v * xv[l, q]
            for h in range(n):
                out[s, h] = sig[s, h] + dt * out[s, h]

    @njit(cache=True)
    def _ukf_chunk(x, P, U, Y, k0, k1, dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, Q, R, meas,
                   c, Wm, Wcx, Wcy, redraw, jitter, max_tries, bound, xtrue, has_truth,
                   out_x, out_Pd, out_nu, out_S, out_nis, out_nees, out_P, store_cov, counts):
        # The whole predict/update loop for steps k0..k1-1; x, P updated in place.
        # Returns (status, step, index): 0 ok; 1 Cholesky failed; 2 non-finite state;
        # 3 state beyond bound; 4 innovation covariance singular; 5 negative variance.
        n = x.shape[0]
        m = meas.shape[0]
        ns = 2 * n + 1
        A = np.empty((n, n))
        L = np.empty((n, n))
        sig = np.empty((ns, n))
        sigf = np.empty((ns, n))
        zs = np.empty((ns, m))
        xm = np.empty(n)
        zm = np.empty(m)
        Pm = np.empty((n, n))
        S = np.empty((m, m))
        Pxz = np.empty((n, m))
        K = np.empty((n, m))
        nu = np.empty(m)
        e = np.empty(n)
        SI = np.empty((m, m))
        LS = np.empty((m, m))
        PI = np.empty((n, n))
        for k in range(k0, k1):
            # --- sigma points of (x, P)
            tries = _sqrt_jitter(P, c, jitter, max_tries, A, L)
            if tries < 0:
                return 1, k, 0
            if tries > 0:
                counts[0] += 1
            for h in range(n):
                sig[0, h] = x[h]
            for i in range(n):
                for h in range(n):
                    sig[1 + i, h] = x[h] + L[h, i]
                    sig[1 + n + i, h] = x[h] - L[h, i]
            # --- predict through F(x, u[k-1])
            _propagate(sig, U[k - 1], dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, sigf)
            for h in range(n):
                acc = 0.0
                for s in range(ns):
                    acc += Wm[s] * sigf[s, h]
                xm[h] = acc
            for a in range(n):
                for b in range(n):
                    Pm[a, b] = 0.0
            for s in range(ns):
                w = Wcx[s]
                if w == 0.0:
                    continue
                for a in range(n):
                    da = sigf[s, a] - xm[a]
                    for b in range(n):
                        Pm[a, b] += w * da * (sigf[s, b] - xm[b])
            for a in range(n):
                for b in range(n):
                    Pm[a, b] += Q[a, b]
            # --- output moments
            if redraw:
                # filterpy redraws sigma points from (xm, Pm) and pushes them through the
                # linear selection y = x[meas]: for symmetric points with weights summing
                # to one that transform is exact, zm = xm[meas], S = Pm[meas, meas] + R and
                # Pxz = Pm[:, meas], so the engine uses the closed form (equal to rounding)
                for j in range(m):
                    zm[j] = xm[meas[j]]
                for a in range(m):
                    for b in range(m):
                        S[a, b] = Pm[meas[a], meas[b]] + R[a, b]
                for a in range(n):
                    for b in range(m):
                        Pxz[a, b] = Pm[a, meas[b]]
            else:
                # the paper's eqs. (27)-(28): outputs of the propagated points, weights Wcy
                for s in range(ns):
                    for j in range(m):
                        zs[s, j] = sigf[s, meas[j]]
                for j in range(m):
                    acc = 0.0
                    for s in range(ns):
                        acc += Wm[s] * zs[s, j]
                    zm[j] = acc
                for a in range(m):
                    for b in range(m):
                        S[a, b] = R[a, b]
                for a in range(n):
                    for b in range(m):
                        Pxz[a, b] = 0.0
                for s in range(ns):
                    w = Wcy[s]
                    for b in range(m):
                        db = zs[s, b] - zm[b]
                        for a in range(m):
                            S[a, b] += w * (zs[s, a] - zm[a]) * db
                        for a in range(n):
                            Pxz[a, b] += w * (sigf[s, a] - xm[a]) * db
            # --- update
            if not _spd_inverse(S, LS, SI):
                return 4, k, 0
            for a in range(n):
                for b in range(m):
                    acc = 0.0
                    for q in range(m):
                        acc += Pxz[a, q] * SI[q, b]
                    K[a, b] = acc
            for j in range(m):
                nu[j] = Y[k, j] - zm[j]
            nis = 0.0
            for a in range(m):
                for b in range(m):
                    nis += nu[a] * SI[a, b] * nu[b]
            if not (nis >= 0.0) or not math.isfinite(nis):
                return 4, k, 0
            for h in range(n):
                acc = 0.0
                for j in range(m):
                    acc += K[h, j] * nu[j]
                x[h] = xm[h] + acc
            # P = Pm - K S K^T, symmetrised
            for a in range(n):
                for b in range(n):
                    acc = 0.0
                    for q in range(m):
                        ks = 0.0
                        for r in range(m):
                            ks += K[a, r] * S[r, q]
                        acc += ks * K[b, q]
                    P[a, b] = Pm[a, b] - acc
            for a in range(n):
                for b in range(a + 1, n):
                    v = 0.5 * (P[a, b] + P[b, a])
                    P[a, b] = v
                    P[b, a] = v
            # --- checks and outputs
            for h in range(n):
                if not math.isfinite(x[h]):
                    return 2, k, h
                if abs(x[h]) > bound:
                    return 3, k, h
                if not (P[h, h] >= 0.0):
                    return 5, k, h
                out_x[k, h] = x[h]
                out_Pd[k, h] = P[h, h]
            for j in range(m):
                out_nu[k - 1, j] = nu[j]
                for q in range(m):
                    out_S[k - 1, j, q] = S[j, q]
            out_nis[k - 1] = nis
            if store_cov:
                for a in range(n):
                    for b in range(n):
                        out_P[k, a, b] = P[a, b]
            if has_truth:
                for h in range(n):
                    e[h] = xtrue[k, h] - x[h]
                if not _spd_inverse(P, L, PI):
                    return 1, k, 0
                acc = 0.0
                for a in range(n):
                    for b in range(n):
                        acc += e[a] * PI[a, b] * e[b]
                out_nees[k] = acc
        return 0, k1, 0


_STATUS = {1: "the covariance lost positive definiteness (Cholesky failed after jitter)",
           2: "the estimate became non-finite", 3: "the estimate exceeded the divergence bound",
           4: "the innovation covariance became singular", 5: "a variance became negative"}


# --------------------------------------------------------------------------- results
@dataclass
class UKFResult:
    """What one filter run returns.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time [s].
    x : ndarray, shape (N, n)
        Posterior state estimates (``x[0]`` is the initial guess).
    P_diag : ndarray, shape (N, n)
        Posterior variances.
    innovation : ndarray, shape (N-1, m)
        ``y[k] - y_hat[k]`` for ``k = 1..N-1``.
    S : ndarray, shape (N-1, m, m)
        Innovation covariances.
    nis : ndarray, shape (N-1,)
        Normalised innovation squared ``nu^T S^-1 nu`` (chi-square with m dof).
    nees : ndarray or None, shape (N,)
        Normalised estimation error squared (chi-square with n dof), when the truth
        was given.
    P : ndarray or None, shape (N, n, n)
        Full posterior covariances when ``store_cov=True``.
    jitter_count : int
        Cholesky factorisations that needed jitter.
    engine, variant : str
    state_names, measured : tuple of str
    switch_steps : list of int
        First transition of each model of the schedule.
    elapsed_s : float
        Wall time of the filter loop [s] (numba compile excluded when warmed up).
    """

    t: np.ndarray
    x: np.ndarray
    P_diag: np.ndarray
    innovation: np.ndarray
    S: np.ndarray
    nis: np.ndarray
    nees: object
    P: object
    jitter_count: int
    engine: str
    variant: str
    state_names: tuple
    measured: tuple
    switch_steps: list
    elapsed_s: float

    @property
    def steps_per_s(self) -> float:
        return (len(self.t) - 1) / max(self.elapsed_s, 1e-12)

    def frame(self):
        """Estimates as a pandas DataFrame indexed by time."""
        import pandas as pd

        return pd.DataFrame(self.x, index=pd.Index(self.t, name="t [s]"), columns=list(self.state_names))


# --------------------------------------------------------------------------- entry point
def _validate(schedule, t, u, y, x0, P0, settings, engine, x_true):
    check("engine", engine, choices=ENGINES)
    if engine == "filterpy" and settings.variant != "julier":
        raise ParameterError("parameter 'variant' = 'paper' runs on engine 'numba' only "
                             "(filterpy's unscented transform is the 'julier' variant)")
    if engine == "numba" and njit is None:  # pragma: no cover
        raise ParameterError("engine 'numba' needs numba installed")
    names = schedule.state_names
    n = len(names)
    for s in settings.measured:
        if s not in names:
            raise ParameterError(f"parameter 'measured': unknown state {s!r}; known: {list(names)}")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2:
        raise ParameterError(f"parameter 't' must be a 1-d time grid with at least 2 points, got shape {t.shape}")
    steps = np.diff(t)
    if not np.allclose(steps, settings.dt, rtol=1e-6, atol=0):
        raise ParameterError(f"parameter 't' must be spaced by dt = {settings.dt:g} s, got steps "
                             f"in [{steps.min():g}, {steps.max():g}] s")
    N = len(t)
    u = np.asarray(u, dtype=float)
    d = len(schedule.input_names)
    if u.shape != (N, d):
        raise ParameterError(f"parameter 'u' must have shape (N, d) = ({N}, {d}) for inputs "
                             f"{list(schedule.input_names)}, got {u.shape}")
    y = np.asarray(y, dtype=float)
    m = len(settings.measured)
    if y.shape != (N, m):
        raise ParameterError(f"parameter 'y' must have shape (N, m) = ({N}, {m}) for measured "
                             f"{list(settings.measured)}, got {y.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ParameterError("parameters 'u' and 'y' must be finite")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise ParameterError(f"parameter 'x0' must be {n} finite numbers for states {list(names)}, got shape {x0.shape}")
    P0 = _as_cov("P0", P0, n, definite=True)
    Q = settings.q_matrix(n)
    if x_true is not None:
        x_true = np.asarray(x_true, dtype=float)
        if x_true.shape != (N, n):
            raise ParameterError(f"parameter 'x_true' must have shape ({N}, {n}), got {x_true.shape}")
    return t, u, y, x0, P0, Q, x_true


def run_ukf(model, t, u, y, x0, P0, settings: UKFSettings = UKFSettings(), *, engine="numba",
            x_true=None, store_cov=False, progress=True, chunk=5000) -> UKFResult:
    """Run the unscented Kalman filter over a whole record.

    Parameters
    ----------
    model : FeatureModel, ModelSchedule or list of (time, FeatureModel)
        The filter's model of ``dx/dt``; a schedule switches models at given times
        (re-identification, parameter changes).
    t : ndarray, shape (N,)
        Time grid [s], spaced by ``settings.dt``.
    u : ndarray, shape (N, d)
        Known inputs, columns in the model's input order.
    y : ndarray, shape (N, m)
        Measurements of ``settings.measured`` (``y[0]`` is not used).
    x0 : ndarray, shape (n,)
        Initial estimate.
    P0 : float, ndarray (n,) or (n, n)
        Initial covariance (positive definite).
    settings : UKFSettings
    engine : {"numba", "filterpy"}
        The compiled engine or filterpy's ``UnscentedKalmanFilter``.
    x_true : ndarray, shape (N, n), optional
        The true states, for the NEES.
    store_cov : bool
        Keep every full covariance (memory ``N n^2`` floats).
    progress : bool
        Show a tqdm progress bar.
    chunk : int
        Steps per compiled call (the progress bar's granularity).

    Returns
    -------
    UKFResult

    Raises
    ------
    ParameterError
        Bad input, before the run.
    FilterDivergedError
        When the estimate becomes non-finite or exceeds ``settings.divergence_bound``,
        naming the step, the time and the state.
    """
    schedule = ModelSchedule.of(model)
    t, u, y, x0, P0, Q, x_true = _validate(schedule, t, u, y, x0, P0, settings, engine, x_true)
    check("chunk", chunk, low=1, integer=True)
    names = schedule.state_names
    n, m, N = len(names), len(settings.measured), len(t)
    meas = np.array([names.index(s) for s in settings.measured], dtype=np.int64)
    out = dict(x=np.empty((N, n)), Pd=np.empty((N, n)), nu=np.empty((N - 1, m)),
               S=np.empty((N - 1, m, m)), nis=np.empty(N - 1),
               nees=np.empty(N) if x_true is not None else None,
               P=np.empty((N, n, n)) if store_cov else None)
    out["x"][0], out["Pd"][0] = x0, np.diag(P0)
    if store_cov:
        out["P"][0] = P0
    if x_true is not None:
        e = x_true[0] - x0
        out["nees"][0] = float(e @ np.linalg.solve(P0, e))
    starts = schedule.switch_steps(t) + [N]
    run = _run_numba if engine == "numba" else _run_filterpy
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=N - 1, desc=f"UKF ({engine})", unit="step", mininterval=0.5)
    t_start = time.perf_counter()
    try:
        jitter_count = run(schedule, starts, t, u, y, x0, P0, Q, settings, meas, x_true, out,
                           store_cov, bar, int(chunk))
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t_start
    return UKFResult(t, out["x"], out["Pd"], out["nu"], out["S"], out["nis"], out["nees"],
                     out["P"], jitter_count, engine, settings.variant, names,
                     settings.measured, starts[:-1], elapsed)


def _diverged(status, k, idx, t, names, settings):
    what = names[idx] if status in (2, 3, 5) else "covariance"
    msg = (f"UKF diverged at step {k} (t = {t[k]:.6g} s), state {what}: {_STATUS[status]}"
           + (f" (|x| > {settings.divergence_bound:g})" if status == 3 else ""))
    return FilterDivergedError(msg, k, float(t[k]), what)


def _run_numba(schedule, starts, t, u, y, x0, P0, Q, settings, meas, x_true, out, store_cov, bar, chunk):
    n = len(schedule.state_names)
    c, wm, wcx, wcy, redraw = sigma_weights(n, settings.kappa, settings.variant)
    x, P = x0.copy(), P0.copy()
    U, Y = np.ascontiguousarray(u), np.ascontiguousarray(y)
    Qc, Rc = np.ascontiguousarray(Q), np.ascontiguousarray(settings.R)
    xt = np.ascontiguousarray(x_true) if x_true is not None else np.zeros((1, n))
    nees = out["nees"] if out["nees"] is not None else np.zeros(1)
    Pst = out["P"] if store_cov else np.zeros((1, 1, 1))
    counts = np.zeros(1, dtype=np.int64)
    for seg, model in enumerate(schedule.models):
        arrays = _compile_model(model)
        for k0 in range(starts[seg], starts[seg + 1], chunk):
            k1 = min(k0 + chunk, starts[seg + 1])
            status, k, idx = _ukf_chunk(
                x, P, U, Y, k0, k1, settings.dt, *arrays, Qc, Rc, meas, c, wm, wcx, wcy,
                redraw, settings.jitter, settings.max_jitter_tries, settings.divergence_bound,
                xt, x_true is not None, out["x"], out["Pd"], out["nu"], out["S"], out["nis"],
                nees, Pst, store_cov, counts)
            if status != 0:
                raise _diverged(status, k, idx, t, schedule.state_names, settings)
            if bar is not None:
                bar.update(k1 - k0)
    return int(counts[0])


def make_filterpy_ukf(model, x0, P0, settings: UKFSettings = UKFSettings(), counter=None):
    """filterpy's ``UnscentedKalmanFilter`` for ``model``, set up as the paper's filter.

    ``fx(x, dt, u)`` is the Euler step of ``model.rhs``, ``hx`` selects the measured
    states; the sigma points are ``JulierSigmaPoints(n, kappa)`` with a Cholesky that
    retries with jitter (counted in ``counter[0]``).
    """
    from filterpy.kalman import JulierSigmaPoints, UnscentedKalmanFilter
    from scipy.linalg import LinAlgError, cholesky

    names = model.state_names
    n = len(names)
    meas = [names.index(s) for s in settings.measured]
    counter = counter if counter is not None else [0]

    def sqrt_jitter(A):
        try:
            return cholesky(A)
        except LinAlgError:
            pass
        mdiag = float(np.mean(np.abs(np.diag(A))))
        mdiag = mdiag if (mdiag > 0 and np.isfinite(mdiag)) else 1.0
        for k in range(settings.max_jitter_tries):
            try:
                U = cholesky(A + settings.jitter * mdiag * 10.0 ** k * np.eye(n))
                counter[0] += 1
                return U
            except LinAlgError:
                continue
        raise LinAlgError("Cholesky failed after jitter")

    def fx(x, dt, u, model=model):
        return x + dt * model.rhs(x, u)

    def hx(x):
        return x[meas]

    points = JulierSigmaPoints(n, kappa=settings.kappa, sqrt_method=sqrt_jitter)
    ukf = UnscentedKalmanFilter(dim_x=n, dim_z=len(meas), dt=settings.dt, hx=hx, fx=fx, points=points)
    ukf.x = np.array(x0, dtype=float)
    ukf.P = np.array(P0, dtype=float)
    ukf.Q = settings.q_matrix(n).copy()
    ukf.R = settings.R.copy()
    ukf._pvdse_fx = fx
    return ukf


def _run_filterpy(schedule, starts, t, u, y, x0, P0, Q, settings, meas, x_true, out, store_cov, bar, chunk):
    from scipy.linalg import LinAlgError

    names = schedule.state_names
    counter = [0]
    ukf = make_filterpy_ukf(schedule.models[0], x0, P0, settings, counter)
    done = 0
    for seg, model in enumerate(schedule.models):
        def fx(x, dt, u, model=model):
            return x + dt * model.rhs(x, u)

        for k in range(starts[seg], starts[seg + 1]):
            try:
                ukf.predict(fx=fx, u=u[k - 1])
                ukf.update(y[k])
            except LinAlgError:
                raise _diverged(1, k, 0, t, names, settings) from None
            ukf.P = 0.5 * (ukf.P + ukf.P.T)
            xk, Pk = ukf.x, ukf.P
            for h in range(len(names)):
                if not np.isfinite(xk[h]):
                    raise _diverged(2, k, h, t, names, settings)
                if abs(xk[h]) > settings.divergence_bound:
                    raise _diverged(3, k, h, t, names, settings)
                if not Pk[h, h] >= 0:
                    raise _diverged(5, k, h, t, names, settings)
            out["x"][k], out["Pd"][k] = xk, np.diag(Pk)
            out["nu"][k - 1], out["S"][k - 1] = ukf.y, ukf.S
            out["nis"][k - 1] = float(ukf.y @ ukf.SI @ ukf.y)
            if store_cov:
                out["P"][k] = Pk
            if x_true is not None:
                e = x_true[k] - xk
                out["nees"][k] = float(e @ np.linalg.solve(Pk, e))
            done += 1
            if bar is not None and done % 200 == 0:
                bar.update(200)
    if bar is not None:
        bar.update(done % 200)
    return counter[0]


def warm_up(n=7, progress=False):
    """Compile (or load from numba's on-disk cache) the engine; returns the seconds it took."""
    from .features import FeatureModel as _FM

    t0 = time.perf_counter()
    names = tuple(f"s{i}" for i in range(n))
    m = _FM.from_terms(names, ("u",), {s: {s: -1.0, "u": 1.0} for s in names})
    tt = np.arange(3) * 1e-4
    run_ukf(m, tt, np.zeros((3, 1)), np.zeros((3, 1)), np.zeros(n), np.eye(n),
            UKFSettings(measured=(names[0],)), engine="numba", progress=progress)
    return time.perf_counter() - t0
