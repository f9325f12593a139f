"""Observability of the PV systems: the paper's Kalman rank test and numerical tests
of the (identified) nonlinear model (paper, Section IV-B).

* :func:`rank_test` -- the Kalman test ``rank [C; CA; ...; CA^(n-1)] = n`` with a stated
  numerical tolerance and the singular values, cross-checked by the
  Popov-Belevitch-Hautus test (``rank [A - lambda I; C] = n`` for every eigenvalue).
* :func:`model_jacobian` -- the exact Jacobian ``df/dx`` of any
  :class:`~pvdse_helpers.features.FeatureModel` (the physics model's or the identified
  one's), from its integer powers and trig codes.
* :func:`subsystem_tests` -- the paper's decomposition: the ac subsystem with
  ``y = [Vod, Voq]``, the dc subsystem, the whole linearisation with ``y = [Vod, Voq, Vdc]``.
* :func:`measurement_sets` -- every subset of measured states, and which make the
  linearised system observable.
* :func:`trajectory_observability` -- beyond the paper: the Jacobian of the map from the
  initial state to the outputs of the Euler-discretised model over a window,
  ``[H; H Phi_1; H Phi_2 Phi_1; ...]`` with ``Phi`` the products of the step Jacobians
  ``I + dt df/dx`` along a trajectory: the local (weak) observability test of the
  nonlinear filter model, at many points of the record.

Numerical rank. The matrices mix rates from ~2 1/s (DC link) to 4000 1/s (1/Cf), so
``C A^k`` grows like ``4000^k``. The tests therefore work on ``A / rho`` (``rho`` the
spectral radius; a time rescaling, which leaves the rank unchanged) and on states
scaled by a typical magnitude (``scale``; a change of units, which leaves it unchanged
too), and count singular values above ``rtol * s_max`` with ``rtol = 1e-9`` by
default: far above rounding (1e-16 relative) and far below any physical coupling.

Examples
--------
>>> import numpy as np
>>> r = rank_test(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0]]))
>>> r.rank, r.observable
(2, True)
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

from .features import TRIG_COS, TRIG_NONE, TRIG_SIN, FeatureModel
from .validation import ParameterError, check

DEFAULT_RTOL = 1e-9


@dataclass(frozen=True)
class RankTest:
    """Result of a Kalman rank test.

    Attributes
    ----------
    n : int
        Number of states.
    rank : int
        Numerical rank of the (normalised) observability matrix.
    singular_values : ndarray
        Its singular values divided by the largest (dimensionless, decreasing).
    rtol : float
        Relative tolerance used for the rank.
    pbh_min : float
        Smallest over the eigenvalues ``lambda`` of ``A / rho`` of
        ``s_min([A/rho - lambda I; C]) / s_max``: zero (to rounding) iff a mode is unobservable.
    unobservable_modes : ndarray
        Eigenvalues [1/s] of ``A`` whose PBH value is below ``rtol``.
    """

    n: int
    rank: int
    singular_values: np.ndarray
    rtol: float
    pbh_min: float
    unobservable_modes: np.ndarray

    @property
    def observable(self) -> bool:
        return self.rank == self.n

    @property
    def smallest(self) -> float:
        """Smallest normalised singular value (0 if fewer than n)."""
        sv = self.singular_values
        return float(sv[self.n - 1]) if len(sv) >= self.n else 0.0


def _system(A, C):
    """``A`` (n, n) and ``C`` (m, n; one row may be given as a vector, ``m`` may be 0) as
    float arrays, and ``n``; ParameterError naming both otherwise."""
    A = np.asarray(A, dtype=float)
    C = np.atleast_2d(np.asarray(C, dtype=float))
    n = A.shape[0]
    if A.shape != (n, n) or C.shape[1] != n:
        raise ParameterError(f"A must be square and C have as many columns, got {A.shape} and {C.shape}")
    return A, C, n


def observability_matrix(A, C) -> np.ndarray:
    """``[C; C A; ...; C A^(n-1)]``, shape ``(m n, n)``."""
    A, C, n = _system(A, C)
    blocks, M = [], C
    for _ in range(n):
        blocks.append(M)
        M = M @ A
    return np.vstack(blocks)


def rank_test(A, C, rtol=DEFAULT_RTOL, scale=None) -> RankTest:
    """The Kalman rank test of ``(A, C)``, normalised (see the module docstring).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix [1/s].
    C : ndarray, shape (m, n)
        Output matrix (may have zero rows: nothing measured).
    rtol : float
        Singular values below ``rtol * s_max`` count as zero.
    scale : ndarray, shape (n,), optional
        Typical magnitude of each state (``x = diag(scale) x_bar``).
    """
    rtol = check("rtol", rtol, low=0, high=1, low_open=True, high_open=True)
    A, C, n = _system(A, C)
    if scale is not None:
        s = np.asarray(scale, dtype=float)
        if s.shape != (n,) or np.any(s <= 0):
            raise ParameterError(f"scale must be {n} positive numbers, got {scale!r}")
        A = A * s[None, :] / s[:, None]
        C = C * s[None, :]
    eig = np.linalg.eigvals(A)
    rho = float(np.max(np.abs(eig))) or 1.0
    An = A / rho
    if C.shape[0] == 0:
        return RankTest(n, 0, np.zeros(0), rtol, 0.0, eig)
    C = C / np.linalg.norm(C, axis=1, keepdims=True).clip(min=np.finfo(float).tiny)
    O = observability_matrix(An, C)
    sv = np.linalg.svd(O, compute_uv=False)
    sv = sv / sv[0] if sv[0] > 0 else sv
    rank = int(np.sum(sv > rtol))
    pbh = []
    for lam in eig / rho:
        M = np.vstack([An - lam * np.eye(n), C])
        s = np.linalg.svd(M, compute_uv=False)
        pbh.append(s[-1] / s[0])
    pbh = np.array(pbh)
    return RankTest(n, rank, sv, rtol, float(pbh.min()), eig[pbh < rtol])


def selection_matrix(state_names, measured) -> np.ndarray:
    """``C`` selecting ``measured`` among ``state_names``."""
    names = list(state_names)
    C = np.zeros((len(measured), len(names)))
    for i, s in enumerate(measured):
        if s not in names:
            raise ParameterError(f"measured: unknown state {s!r}; known: {names}")
        C[i, names.index(s)] = 1.0
    return C


# --------------------------------------------------------------------------- Jacobians
def model_jacobian(model: FeatureModel, x, u) -> np.ndarray:
    """Exact ``df/dx`` of a FeatureModel, shape ``(..., n, n)`` (rows: equations).

    Each feature ``trig(z_k) prod_j z_j^p_j`` is differentiated term by term: the
    power rule on the monomial and ``sin' = cos``, ``cos' = -sin`` on the trig factor.
    """
    fs = model.features
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    n = len(fs.state_names)
    lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    z = np.concatenate([np.broadcast_to(x, lead + (n,)),
                        np.broadcast_to(u, lead + u.shape[-1:])], axis=-1)
    keep = np.flatnonzero(np.any(model.xi != 0, axis=1))
    P = fs.powers[keep]
    mono = _monomials(z, P)
    trig, tv = fs.trig[keep], fs.trig_var[keep]
    tval = np.ones_like(mono)
    tder = np.zeros_like(mono)
    for i in range(len(keep)):
        if trig[i] == TRIG_SIN:
            tval[..., i], tder[..., i] = np.sin(z[..., tv[i]]), np.cos(z[..., tv[i]])
        elif trig[i] == TRIG_COS:
            tval[..., i], tder[..., i] = np.cos(z[..., tv[i]]), -np.sin(z[..., tv[i]])
    J = np.zeros(lead + (n, n))
    xi = model.xi[keep]
    for j in range(n):
        pj = P[:, j]
        dfeat = np.where(tv == j, tder, 0.0) * mono * (trig != TRIG_NONE)
        rows = np.flatnonzero(pj)
        if rows.size:
            lowered = P[rows].copy()
            lowered[:, j] -= 1
            # the power rule with the power lowered (no division by z_j, finite at z_j = 0)
            dfeat[..., rows] += pj[rows] * _monomials(z, lowered) * tval[..., rows]
        J[..., :, j] = dfeat @ xi
    return J


def _monomials(z, P):
    """``prod_q z_q ** P[:, q]`` for every row of the integer powers ``P``."""
    out = np.ones(z.shape[:-1] + (P.shape[0],))
    for q in range(z.shape[-1]):
        col = P[:, q]
        for p in np.unique(col[col != 0]):
            out[..., col == p] *= (z[..., q] ** float(p))[..., None]
    return out


def fd_jacobian(fun, x, u, rel=1e-6) -> np.ndarray:
    """Central finite-difference ``d fun(x, u) / dx`` at one point (a cross-check), the
    step of ``x_j`` ``rel * max(|x_j|, 1)``."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    J = np.zeros((n, n))
    for j in range(n):
        h = rel * max(abs(x[j]), 1.0)
        e = np.zeros(n)
        e[j] = h
        J[:, j] = (np.asarray(fun(x + e, u)) - np.asarray(fun(x - e, u))) / (2 * h)
    return J


# --------------------------------------------------------------------------- the paper's tests
AC_STATES = ("I1d", "I1q", "Iod", "Ioq", "Vod", "Voq")


def dc_states(state_names):
    """The dc-side states: Vdc (single-stage), Vdc and Ipv (two-stage)."""
    return tuple(s for s in state_names if s not in AC_STATES)


def modes_text(modes) -> str:
    """Modes as a table shows them: a conjugate pair once, as ``-133.6 \u00b1 377j``, a real
    mode as a number, ``none`` for no mode.

    >>> modes_text([complex(-133.58, -377.0), complex(-133.58, 377.0), complex(2.222, 0.0)])
    '-133.6 \u00b1 377j, 2.222'
    """
    out = []
    for m in sorted((complex(m) for m in modes), key=lambda m: (m.real, abs(m.imag))):
        if abs(m.imag) <= 1e-9 * max(1.0, abs(m.real)):
            out.append(f"{m.real:.4g}")
        else:
            out.append(f"{m.real:.4g} \u00b1 {abs(m.imag):.4g}j")
    return ", ".join(dict.fromkeys(out)) or "none"


def subsystem_tests(model: FeatureModel, x_op, u_op, measured=("Vod", "Voq", "Vdc"),
                    rtol=DEFAULT_RTOL, scale=None):
    """The paper's cascade decomposition tested at one operating point, as a DataFrame.

    Rows: the ac subsystem with ``y = [Vod, Voq]``; the dc subsystem with each dc state
    alone and with none; the whole linearisation with ``measured`` and with the ac
    measurements only. Columns: subsystem, measured, n, rank, observable, smallest
    normalised singular value, PBH value, unobservable modes.

    The cascade holds when the ac equations do not depend on the dc states
    (``df_ac/dx_dc = 0``, reported as ``coupling dc->ac``).
    """
    names = model.state_names
    A = model_jacobian(model, x_op, u_op)
    idx = {s: i for i, s in enumerate(names)}
    ac = [idx[s] for s in AC_STATES]
    dcs = dc_states(names)
    dc = [idx[s] for s in dcs]
    sc = None if scale is None else np.asarray(scale, dtype=float)
    rows = []

    def add(label, sub, meas):
        Asub = A[np.ix_(sub, sub)]
        subnames = [names[i] for i in sub]
        C = selection_matrix(subnames, meas)
        r = rank_test(Asub, C, rtol, None if sc is None else sc[sub])
        rows.append({"subsystem": label, "measured": ", ".join(meas) if meas else "(none)",
                     "n": len(sub), "rank": r.rank, "observable": r.observable,
                     "smallest sv": r.smallest, "PBH": r.pbh_min,
                     "unobservable modes [1/s]": modes_text(r.unobservable_modes)})

    add("ac", ac, ("Vod", "Voq"))
    for s in dcs:
        add("dc", dc, (s,))
    add("dc", dc, ())
    add("whole", list(range(len(names))), tuple(measured))
    add("whole", list(range(len(names))), ("Vod", "Voq"))
    df = pd.DataFrame(rows)
    df.attrs["coupling dc->ac"] = float(np.max(np.abs(A[np.ix_(ac, dc)])))
    return df


def measurement_sets(A, state_names, rtol=DEFAULT_RTOL, scale=None, max_size=None):
    """The Kalman test for every subset of measured states, as a DataFrame.

    Columns: measured (names joined by ", "), states (tuple), size, rank, observable, smallest normalised singular
    value, minimal (observable and no observable proper subset).
    """
    names = tuple(state_names)
    n = len(names)
    max_size = n if max_size is None else check("max_size", max_size, low=1, high=n, integer=True)
    rows = []
    for k in range(1, max_size + 1):
        for sub in combinations(names, k):
            r = rank_test(A, selection_matrix(names, sub), rtol, scale)
            rows.append({"measured": ", ".join(sub), "states": sub, "size": k, "rank": r.rank,
                         "observable": r.observable, "smallest sv": r.smallest})
    df = pd.DataFrame(rows)
    obs = [set(m) for m, o in zip(df["states"], df["observable"]) if o]
    df["minimal"] = [bool(o) and not any(s < set(m) for s in obs)
                     for m, o in zip(df["states"], df["observable"])]
    return df


# --------------------------------------------------------------------------- beyond the paper
@dataclass(frozen=True)
class TrajectoryObservability:
    """Local observability of the Euler-discretised model along a trajectory.

    Attributes
    ----------
    t : ndarray
        Start time of each window [s].
    rank : ndarray of int
        Numerical rank of the window's observability matrix.
    smallest : ndarray
        Its smallest normalised singular value.
    n : int
    rtol : float
    window_s : float
        Window length [s].
    """

    t: np.ndarray
    rank: np.ndarray
    smallest: np.ndarray
    n: int
    rtol: float
    window_s: float

    @property
    def fraction_full_rank(self) -> float:
        return float(np.mean(self.rank == self.n))


def trajectory_observability(model: FeatureModel, t, x, u, measured=("Vod", "Voq", "Vdc"),
                             n_samples=None, sample_every=10, n_windows=50, rtol=DEFAULT_RTOL,
                             scale=None) -> TrajectoryObservability:
    """Rank of ``d(y_0, y_s, y_2s, ...)/d x_0`` for the filter's model along a trajectory.

    For windows starting at ``n_windows`` points of the record, the Jacobian of the map
    from the window's initial state to its outputs every ``sample_every`` steps is
    ``[H; H Phi_1; H Phi_2; ...]``, ``Phi_i`` the product of the step Jacobians
    ``I + dt df/dx(x_k, u_k)`` (Euler, the filter's transition) along the trajectory.
    Full rank means the initial state is locally determined by the window's outputs.

    Parameters
    ----------
    model : FeatureModel
        The filter's model (e.g. the identified one).
    t : ndarray, shape (N,)
        Time grid [s] (uniform).
    x, u : ndarray, shapes (N, n), (N, d)
        The trajectory (e.g. the truth) and its inputs.
    measured : tuple of str
    n_samples : int, optional
        Output samples per window (default n, the Kalman test's depth).
    sample_every : int
        Steps between output samples.
    n_windows : int
        Windows spread over the record.
    rtol : float
    scale : ndarray, shape (n,), optional
        State magnitudes for the scaling (default: mean |x| along the trajectory, at least 1).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    names = model.state_names
    n = len(names)
    if x.shape != (len(t), n) or u.shape[0] != len(t):
        raise ParameterError(f"x must be ({len(t)}, {n}) and u have {len(t)} rows, got {x.shape}, {u.shape}")
    n_samples = n if n_samples is None else check("n_samples", n_samples, low=1, integer=True)
    sample_every = check("sample_every", sample_every, low=1, integer=True)
    n_windows = check("n_windows", n_windows, low=1, integer=True)
    span = (n_samples - 1) * sample_every
    if span >= len(t):
        raise ParameterError(f"the window ({span} steps) is longer than the record ({len(t)} steps)")
    dt = float(t[1] - t[0])
    H = selection_matrix(names, measured)
    s = np.maximum(np.mean(np.abs(x), axis=0), 1.0) if scale is None else np.asarray(scale, float)
    starts = np.linspace(0, len(t) - 1 - span, n_windows).astype(int)
    ranks, smallest = [], []
    for k0 in starts:
        J = model_jacobian(model, x[k0:k0 + span], u[k0:k0 + span])  # (span, n, n)
        Phi = np.eye(n)
        blocks = [H]
        for i in range(span):
            Phi = (np.eye(n) + dt * J[i]) @ Phi
            if (i + 1) % sample_every == 0:
                blocks.append(H @ Phi)
        O = np.vstack(blocks) * s[None, :]
        sv = np.linalg.svd(O, compute_uv=False)
        sv = sv / sv[0]
        ranks.append(int(np.sum(sv > rtol)))
        smallest.append(float(sv[n - 1]) if len(sv) >= n else 0.0)
    return TrajectoryObservability(t[starts], np.array(ranks), np.array(smallest), n, rtol,
                                   span * dt)
