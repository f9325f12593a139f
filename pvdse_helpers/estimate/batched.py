"""Many independent filters in one call, in parallel over the filters.

Monte Carlo runs (seeds, noise levels, sparsity levels) and the microgrid's local
filters run many filters of the same shape on records of the same time grid. Each
filter is the single-filter engine's loop (:func:`.kernels._ukf_steps`, the same
compiled function, so the same arithmetic); :func:`run_ukf_batch` runs them side by
side in threads (the compiled step releases the GIL), one filter per thread at a time,
so nothing is compiled for the batch beyond the single engine's step. Filters whose models keep
different numbers of features share one call: the feature arrays are padded with
features of no coefficient, which add nothing (the sums run in the same order), so a
batched filter equals its single run exactly (``tests/test_estimate_batched.py``).

Examples
--------
>>> import numpy as np
>>> from pvdse_helpers.features import FeatureModel
>>> m = FeatureModel.from_terms(("x", "v"), ("a",), {"x": {"v": 1.0}, "v": {"a": 1.0}})
>>> t = np.arange(50) * 1e-2
>>> s = UKFSettings(dt=1e-2, measured=("x",), R=[[1e-2]], Q=1e-6)
>>> y = np.random.default_rng(0).normal(size=(3, 50, 1))
>>> res = run_ukf_batch(m, t, np.zeros((50, 1)), y, np.zeros((3, 2)), np.eye(2), s,
...                     progress=False)
>>> len(res), res[0].x.shape
(3, (50, 2))
"""
from __future__ import annotations

import threading
import time

import numba
import numpy as np
from tqdm.auto import tqdm

from ..validation import ParameterError, check, check_finite
from .engine import _diverged
from .health import health_of
from .adaptive import batch_adaptation_arrays
from .kernels import _ukf_steps
from .models import ModelSchedule, _compile_model
from .result import UKFResult
from .settings import UKFSettings, _as_cov, sigma_weights


def _restart(x, P, cut, out_x, out_Pd, out_nees, xt, k, has_truth):
    """The restart at sample ``k``: the states of ``cut`` set to zero, the covariance
    reduced to its diagonal; the outputs of sample ``k`` are the restarted ones."""
    x[cut != 0] = 0.0
    d = np.diag(P).copy()
    P[:] = np.diag(d)
    out_x[k], out_Pd[k] = x, d
    if has_truth:
        e = xt[k] - x
        out_nees[k] = float(np.sum(e * e / d))


def _filter_chunk(b, k0, k1, X, P, U, Y, start, stop, dt, arrays, Q, R, meas, c, Wm, Wcx, Wcy,
                  redraw, jitter, max_tries, bound, XT, has_truth, OX, OPd, Onu, OS, Onis, Onees,
                  counts, status, robust, c2, Ow, restart, cut, adaptation=None):
    # Steps k0..k1-1 of filter b, clipped to its span [start[b] + 1, stop[b]), in one or
    # two compiled calls (two around its restart when it falls in this chunk); U and XT
    # with a leading axis of 1 are shared by all filters. adaptation: None (Q and R fixed)
    # or (mode, APAR, ABUF, ASUM, AINT, OQd, ORd), each filter's
    # adaptation memory and outputs along the leading axis (kernels._ukf_steps, Q[b] and
    # R[b] adapted in place).
    if status[b, 0] != 0:
        return
    ka, kb = max(k0, start[b] + 1), min(k1, stop[b])
    if ka >= kb:
        return
    ub = 0 if U.shape[0] == 1 else b
    tb = 0 if XT.shape[0] == 1 else b
    r = int(restart[b])
    here = ka <= r < kb
    for a, e in ([(ka, r + 1), (r + 1, kb)] if here else [(ka, kb)]):
        if a >= e:
            continue
        common = (X[b], P[b], U[ub], Y[b], a, e, dt, *(x[b] for x in arrays), Q[b], R[b],
                  meas, c, Wm, Wcx, Wcy, redraw, jitter, max_tries, bound, XT[tb],
                  has_truth, OX[b], OPd[b], Onu[b], OS[b], Onis[b], Onees[b], _NO_COV,
                  False, counts[b:b + 1], robust, c2, Ow[b])
        if adaptation is None:
            # Q and R fixed: the arguments of the single engine's fixed filter
            # (adaptation_arrays' mode 0), so that both call one compiled specialisation
            # of _ukf_steps (a wrapper calling it with its own arguments made numba
            # compile the whole loop a second time: 8 s more from a cold cache)
            st, k, idx = _ukf_steps(*common, 0, _NO_APAR, _NO_ABUF, _NO_APAR, _NO_AINT,
                                    _NO_OUT, _NO_OUT)
        else:
            mode, *per_filter = adaptation
            st, k, idx = _ukf_steps(*common, mode, *(v[b] for v in per_filter))
        status[b] = st, k, idx
        if st != 0:
            return
        if here and e == r + 1:
            _restart(X[b], P[b], cut[b], OX[b], OPd[b], Onees[b], XT[tb], r, has_truth)


_NO_COV = np.zeros((1, 1, 1))
# the adaptation inputs of a fixed filter (never read by the kernel; as adaptation_arrays
# makes them for mode 0) and its unused outputs of the adapted diagonals
_NO_APAR, _NO_ABUF, _NO_AINT = np.zeros(1), np.zeros((1, 1)), np.zeros(4, dtype=np.int64)
_NO_OUT = np.zeros((1, 1))


def _threads(B):
    """Threads of a batch: numba's thread count (``NUMBA_NUM_THREADS``), at most one per
    filter."""
    return max(1, min(B, int(numba.config.NUMBA_NUM_THREADS)))


def _stack_models(models):
    """The compiled arrays of every model, padded to common shapes along a leading axis."""
    arrays = [_compile_model(m) for m in models]
    nf = max(a[0].shape[0] for a in arrays)
    wz = max(a[0].shape[1] for a in arrays)
    wx = max(a[5].shape[1] for a in arrays)
    B = len(arrays)
    nzj, nzp = np.zeros((B, nf, wz), np.int64), np.zeros((B, nf, wz), np.int64)
    nnz, trig, trigv = (np.zeros((B, nf), np.int64) for _ in range(3))
    xh, xv, cnt = np.zeros((B, nf, wx), np.int64), np.zeros((B, nf, wx)), np.zeros((B, nf), np.int64)
    for b, (j, p, z, tr, tv, h, v, c) in enumerate(arrays):
        r = j.shape[0]
        nzj[b, :r, :j.shape[1]], nzp[b, :r, :p.shape[1]], nnz[b, :r] = j, p, z
        trig[b, :r], trigv[b, :r] = tr, tv
        xh[b, :r, :h.shape[1]], xv[b, :r, :v.shape[1]], cnt[b, :r] = h, v, c
    return nzj, nzp, nnz, trig, trigv, xh, xv, cnt


def _keeps(keep, spans):
    """The samples at which each filter's (x, P) is kept, each a sorted tuple."""
    B = len(spans)
    if keep is None:
        return [()] * B
    keep = list(keep)
    if len(keep) != B:
        raise ParameterError(f"parameter 'keep' must hold {B} entries (one per filter, () for "
                             f"none), got {len(keep)}")
    out = []
    for b, ks in enumerate(keep):
        lo, hi = int(spans[b, 0]) + 1, int(spans[b, 1]) - 1
        out.append(tuple(sorted({check(f"keep[{b}]", k, low=lo, high=hi, integer=True) for k in ks})))
    return out


def _restarts(restarts, spans, names):
    """The restart step of every filter (-1: none) and the mask of the states it zeroes."""
    B, n = len(spans), len(names)
    restart, cut = np.full(B, -1, dtype=np.int64), np.zeros((B, n), dtype=np.int64)
    if restarts is None:
        return restart, cut
    restarts = list(restarts)
    if len(restarts) != B:
        raise ParameterError(f"parameter 'restarts' must hold {B} entries (one per filter, "
                             f"None for no restart), got {len(restarts)}")
    for b, r in enumerate(restarts):
        if r is None:
            continue
        k, states = r
        lo, hi = int(spans[b, 0]) + 1, int(spans[b, 1]) - 2
        check(f"restarts[{b}] step", k, low=lo, high=hi, integer=True)
        for st in states:
            if st not in names:
                raise ParameterError(f"parameter 'restarts[{b}]': unknown state {st!r}; "
                                     f"known: {list(names)}")
            cut[b, names.index(st)] = 1
        restart[b] = int(k)
    return restart, cut


def _per_filter(name, value, B, shape):
    """``value`` given once (shape ``shape``) or per filter (``(B,) + shape``)."""
    a = np.asarray(value, dtype=float)
    if a.shape == shape:
        return np.broadcast_to(a, (B,) + shape)
    if a.shape == (B,) + shape:
        return a
    raise ParameterError(f"parameter {name!r} must have shape {shape} (shared) or "
                         f"{(B,) + shape} (one per filter), got {a.shape}")


def _batch_settings(settings, B, n):
    """One settings object per filter; the sigma-point and step settings must agree."""
    s_list = [settings] * B if isinstance(settings, UKFSettings) else list(settings)
    if len(s_list) != B or not all(isinstance(s, UKFSettings) for s in s_list):
        raise ParameterError(f"parameter 'settings' must be a UKFSettings or {B} of them")
    s0 = s_list[0]
    for i, s in enumerate(s_list):
        for f in ("dt", "measured", "kappa", "variant", "jitter", "max_jitter_tries", "divergence_bound",
                  "robust", "robust_alpha", "adapt", "adapt_noise", "adapt_forgetting",
                  "adapt_window", "adapt_floor", "adapt_R_statistic"):
            if getattr(s, f) != getattr(s0, f):
                raise ParameterError(f"parameter 'settings[{i}].{f}' = {getattr(s, f)!r} differs from "
                                     f"settings[0].{f} = {getattr(s0, f)!r}; only Q and R may differ "
                                     "between the filters of a batch")
    Q = np.stack([s.q_matrix(n) for s in s_list])
    R = np.stack([s.R for s in s_list])
    return s_list, s0, Q, R


#: what a batch does when one of its filters diverges
ON_DIVERGENCE = ("raise", "return")


def run_ukf_batch(models, t, u, y, x0, P0, settings=UKFSettings(), *, x_true=None, spans=None,
                  restarts=None, keep=None, progress=True, chunk=5000, on_divergence="raise") -> list:
    """Run ``B`` independent unscented Kalman filters in one call, in parallel threads.

    Every filter is the one of :func:`pvdse_helpers.estimate.run_ukf` with
    ``engine="numba"`` (equal to it to rounding, in fact exactly); the filters run in
    parallel in ``NUMBA_NUM_THREADS`` threads.

    Parameters
    ----------
    models : FeatureModel or sequence of B FeatureModel
        One model for all filters, or one each; all with the same states and inputs
        (a :class:`ModelSchedule` of a single model is accepted, switching ones are not).
    t : ndarray, shape (N,)
        The common time grid [s], spaced by ``settings.dt``.
    u : ndarray, shape (N, d) or (B, N, d)
        Known inputs, shared or one record per filter.
    y : ndarray, shape (B, N, m)
        Each filter's measurements; a row with a NaN is a dropout (no update).
    x0 : ndarray, shape (B, n)
        Initial estimates (at each filter's first sample, see ``spans``).
    P0 : float, ndarray (n,), (n, n) or (B, n, n)
        Initial covariances (positive definite).
    settings : UKFSettings or sequence of B UKFSettings
        Shared settings, or one per filter differing only in ``Q`` and ``R``.
    x_true : ndarray, shape (N, n) or (B, N, n), optional
        True states, for the NEES.
    spans : sequence of B (start, stop), optional
        Filter ``b`` starts at sample ``start`` with ``x0[b]`` and runs to ``stop``
        (exclusive) of the grid; default ``(0, N)`` for all.
    restarts : sequence of B (k, states) or None, optional
        A known event that resets filter ``b``: after its step to sample ``k`` (of the
        grid, ``start + 1 <= k <= stop - 2``) the named states are set to zero and its
        covariance is reduced to its diagonal; it goes on from there in the same call
        (as a second run from sample ``k`` would). ``None``: no restart.
    keep : sequence of B sequences of int, optional
        Samples of the grid (``start + 1 <= k <= stop - 1``) at which filter ``b``'s
        posterior ``(x, P)`` (full covariance) is kept, in its result's ``kept``
        ``{k: (x, P)}`` (also on its FilterDivergedError with ``on_divergence="return"``,
        for the samples it reached, beside its estimates ``x`` until it diverged). A
        filter started there from them, with another model, is the filter whose model
        switches at ``t[k]`` (a :class:`ModelSchedule`): the batch runs such switches
        without running the first model twice.
    progress : bool
        Show a tqdm progress bar over the steps.
    chunk : int
        Steps per compiled call (the progress bar's granularity).
    on_divergence : {"raise", "return"}
        ``"raise"``: the first filter that diverges stops the batch (after the running
        chunks end) and its :class:`FilterDivergedError` is raised. ``"return"``: a
        diverged filter stops, the others run to their end, and its place in the
        returned list holds its :class:`FilterDivergedError` (the one :func:`run_ukf`
        raises for it, with ``.filter`` its index) instead of a result; the sweeps that
        run wrong models on purpose need every other filter of the batch.

    Returns
    -------
    list of UKFResult (or FilterDivergedError, with ``on_divergence="return"``)
        One per filter, over its span (``t[start:stop]``), with its health verdict.

    Raises
    ------
    ParameterError
        Bad input, before the run, naming the parameter (and the filter).
    FilterDivergedError
        With ``on_divergence="raise"``, when any filter diverges, naming the filter, step,
        time and state.
    """
    check("on_divergence", on_divergence, choices=ON_DIVERGENCE)
    batch = _prepare(models, t, u, y, x0, P0, settings, x_true=x_true, spans=spans,
                     restarts=restarts, keep=keep, chunk=chunk)
    going = on_divergence == "return"
    per_step = _run([batch], progress=progress, desc=f"UKF batch ({batch.B} filters)", keep_going=going)
    return batch.results(per_step, diverged_as_errors=going)


def _prepare(models, t, u, y, x0, P0, settings=UKFSettings(), *, x_true=None, spans=None,
             restarts=None, keep=None, chunk=5000):
    """One batch's arguments checked (a bad one named) and its arrays allocated."""
    mlist = [models] if not isinstance(models, (list, tuple)) else list(models)
    mlist = [ModelSchedule.of(m) for m in mlist]
    for i, s in enumerate(mlist):
        if len(s.models) != 1:
            raise ParameterError(f"parameter 'models[{i}]' switches models; run_ukf_batch takes "
                                 "one model per filter (use run_ukf for schedules)")
    mlist = [s.models[0] for s in mlist]
    y = np.asarray(y, dtype=float)
    if y.ndim != 3:
        raise ParameterError(f"parameter 'y' must have shape (B, N, m), got {y.shape}")
    B, N = y.shape[0], y.shape[1]
    if B < 1:
        raise ParameterError("parameter 'y' must hold at least one filter's measurements")
    if len(mlist) == 1:
        mlist = mlist * B
    if len(mlist) != B:
        raise ParameterError(f"parameter 'models': {len(mlist)} models for {B} filters")
    names, inputs = mlist[0].state_names, mlist[0].input_names
    for i, m in enumerate(mlist):
        if m.state_names != names or m.input_names != inputs:
            raise ParameterError(f"parameter 'models[{i}]': states {m.state_names} / inputs "
                                 f"{m.input_names} differ from models[0]'s {names} / {inputs}")
    n, d = len(names), len(inputs)
    s_list, s0, Q, R = _batch_settings(settings, B, n)
    m_ = len(s0.measured)
    for s in s0.measured:
        if s not in names:
            raise ParameterError(f"parameter 'measured': unknown state {s!r}; known: {list(names)}")
    check("chunk", chunk, low=1, integer=True)
    t = np.asarray(t, dtype=float)
    if t.shape != (N,) or N < 2:
        raise ParameterError(f"parameter 't' must be a time grid of N = {N} >= 2 points (y's second "
                             f"axis), got shape {t.shape}")
    steps = np.diff(t)
    if not np.allclose(steps, s0.dt, rtol=1e-6, atol=0):
        raise ParameterError(f"parameter 't' must be spaced by dt = {s0.dt:g} s, got steps "
                             f"in [{steps.min():g}, {steps.max():g}] s")
    if y.shape[2] != m_:
        raise ParameterError(f"parameter 'y' must have shape (B, N, m) = ({B}, {N}, {m_}) for measured "
                             f"{list(s0.measured)}, got {y.shape}")
    u = np.asarray(u, dtype=float)
    if u.shape == (N, d):
        u = u[None]
    if u.shape not in ((1, N, d), (B, N, d)):
        raise ParameterError(f"parameter 'u' must have shape (N, d) = ({N}, {d}) or (B, N, d) for "
                             f"inputs {list(inputs)}, got {u.shape}")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (B, n):
        raise ParameterError(f"parameter 'x0' must have shape (B, n) = ({B}, {n}), got {x0.shape}")
    P0 = np.asarray(P0, dtype=float)
    P0s = (np.stack([_as_cov(f"P0[{b}]", P0[b], n, definite=True) for b in range(B)])
           if P0.shape == (B, n, n) else
           np.broadcast_to(_as_cov("P0", P0, n, definite=True), (B, n, n)))
    if x_true is not None:
        x_true = np.asarray(x_true, dtype=float)
        if x_true.shape == (N, n):
            x_true = x_true[None]
        if x_true.shape not in ((1, N, n), (B, N, n)):
            raise ParameterError(f"parameter 'x_true' must have shape ({N}, {n}) or ({B}, {N}, {n}), "
                                 f"got {x_true.shape}")
    if spans is None:
        spans = [(0, N)] * B
    spans = np.asarray(spans, dtype=np.int64)
    if spans.shape != (B, 2) or np.any(spans[:, 0] < 0) or np.any(spans[:, 1] > N) \
            or np.any(spans[:, 1] - spans[:, 0] < 2):
        raise ParameterError(f"parameter 'spans' must be {B} (start, stop) pairs with "
                             f"0 <= start, start + 2 <= stop <= {N}")
    restart, cut = _restarts(restarts, spans, names)
    keeps = _keeps(keep, spans)
    check_finite("u", u)
    check_finite("y", y, nan_ok=True)
    check_finite("x0", x0)
    if x_true is not None:
        check_finite("x_true", x_true)

    c, wm, wcx, wcy, redraw = sigma_weights(n, s0.kappa, s0.variant)
    arrays = _stack_models(mlist)
    meas = np.array([names.index(s) for s in s0.measured], dtype=np.int64)
    X = np.ascontiguousarray(x0).copy()
    P = np.ascontiguousarray(P0s).copy()
    U, Y = np.ascontiguousarray(u), np.ascontiguousarray(y)
    has_truth = x_true is not None
    XT = np.ascontiguousarray(x_true) if has_truth else np.zeros((1, 1, n))
    OX, OPd = np.full((B, N, n), np.nan), np.full((B, N, n), np.nan)
    Onu, OS, Onis = np.full((B, N - 1, m_), np.nan), np.full((B, N - 1, m_, m_), np.nan), np.full((B, N - 1), np.nan)
    Onees = np.full((B, N), np.nan) if has_truth else np.zeros((B, 1))
    Ow = np.full((B, N - 1), np.nan)
    mode, c2 = s0.robust_threshold()
    adapt = s0.adapt != "none"
    OQd = ORd = None
    if adapt:
        amode, Q, R, APAR, ABUF, ASUM, AINT = batch_adaptation_arrays(s_list, Q, R)
        OQd, ORd = np.full((B, N - 1, n), np.nan), np.full((B, N - 1, m_), np.nan)
    for b in range(B):
        s = spans[b, 0]
        OX[b, s], OPd[b, s] = X[b], np.diag(P[b])
        if has_truth:
            e = XT[0 if XT.shape[0] == 1 else b, s] - X[b]
            Onees[b, s] = float(e @ np.linalg.solve(P[b], e))
    counts = np.zeros(B, dtype=np.int64)
    status = np.zeros((B, 3), dtype=np.int64)
    args = (X, P, U, Y, spans[:, 0], spans[:, 1], s0.dt, arrays, Q, R, meas, c, wm, wcx, wcy, redraw,
            s0.jitter, s0.max_jitter_tries, s0.divergence_bound, XT, has_truth, OX, OPd, Onu, OS,
            Onis, Onees, counts, status, mode, c2, Ow, restart, cut,
            (amode, APAR, ABUF, ASUM, AINT, OQd, ORd) if adapt else None)
    return _Batch(B=B, t=t, spans=spans, names=names, settings=s0, args=args, status=status,
                  outputs=(OX, OPd, Onu, OS, Onis, Onees if has_truth else None, counts, Ow, OQd, ORd),
                  restart=restart, keeps=keeps, kept=[{} for _ in range(B)], chunk=int(chunk))


class _Batch:
    """One prepared batch: its filters' arrays (``args`` of :func:`_filter_chunk`), spans
    and outputs; :func:`_run` steps it, :meth:`results` reads its filters out."""

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def steps(self, b):
        """Filter ``b``'s steps: to samples ``start + 1 .. stop - 1`` of the grid."""
        return int(self.spans[b, 1] - self.spans[b, 0] - 1)

    def diverged(self, b):
        """Filter ``b``'s :class:`FilterDivergedError` (with the states it kept), or None
        while it has not diverged."""
        st = self.status[b]
        if st[0] == 0:
            return None
        err = _diverged(int(st[0]), int(st[1]), int(st[2]), self.t, self.names, self.settings)
        err.filter = b
        err.kept = self.kept[b]
        return err

    def chunk_end(self, b, k0, stop):
        """The end of filter ``b``'s chunk from step ``k0``: ``chunk`` steps, or fewer to
        end on a kept sample (steps ``k0 .. k1 - 1`` reach sample ``k1 - 1``)."""
        k1 = min(k0 + self.chunk, stop)
        return min([k1] + [k + 1 for k in self.keeps[b] if k0 <= k < k1])

    def after_chunk(self, b, k1):
        """Keep filter ``b``'s (x, P) when its chunk ended on a sample of ``keeps``."""
        if k1 - 1 in self.keeps[b] and self.status[b, 0] == 0:
            self.kept[b][k1 - 1] = (self.args[0][b].copy(), self.args[1][b].copy())

    def results(self, elapsed_per_step, diverged_as_errors=False):
        """Each filter's UKFResult; with ``diverged_as_errors``, a diverged filter's
        FilterDivergedError in its place."""
        OX, OPd, Onu, OS, Onis, Onees, counts, Ow, OQd, ORd = self.outputs
        out = []
        for b in range(self.B):
            s, e = int(self.spans[b, 0]), int(self.spans[b, 1])
            err = self.diverged(b) if diverged_as_errors else None
            if err is not None:
                err.x = OX[b, s:e].copy()    # its estimates until it diverged (NaN after)
                out.append(err)
                continue
            r = int(self.restart[b])
            res = UKFResult(self.t[s:e], OX[b, s:e], OPd[b, s:e], Onu[b, s:e - 1], OS[b, s:e - 1],
                            Onis[b, s:e - 1], None if Onees is None else Onees[b, s:e], None,
                            int(counts[b]), "numba-batch", self.settings.variant, self.names,
                            self.settings.measured, [1] if r < 0 else [1, r - s + 1],
                            elapsed_per_step * self.steps(b), weight=Ow[b, s:e - 1],
                            Q_diag=None if OQd is None else OQd[b, s:e - 1],
                            R_diag=None if ORd is None else ORd[b, s:e - 1],
                            P_end=self.args[1][b].copy(), kept=self.kept[b])
            res.health = health_of(res)
            out.append(res)
        return out


def _run(batches, progress=False, desc=None, keep_going=False):
    """Step every filter of ``batches`` to its end, in parallel threads; returns the wall
    seconds per filter-step.

    Each filter is a chain of chunks (``chunk`` steps each, one compiled call); a free
    thread takes the next chunk of the filter with the most steps left that no other
    thread is running. So the threads stay busy until fewer filters than threads are
    left, also over batches of different sizes or kinds (the microgrid's three
    single-stage and four two-stage units share the threads; a pool mapped over each
    batch in turn, chunk by chunk, idled a thread on every chunk of the three). The
    filters are independent, so the order does not change any result. Written here
    because ``concurrent.futures`` schedules independent tasks, not chains.

    Raises the :class:`FilterDivergedError` of the first filter that diverges (naming
    it), after the running chunks end; with ``keep_going`` a diverged filter only stops
    (its status says why) and the others go on.
    """
    items = [[bi, b, int(bt.spans[b, 0]) + 1, int(bt.spans[b, 1])]
             for bi, bt in enumerate(batches) for b in range(bt.B)]
    total = sum(it[3] - it[2] for it in items)
    bar = None
    if progress:
        bar = tqdm(total=total, desc=desc or f"UKF batch ({len(items)} filters)", unit="step",
                   mininterval=0.5)
    lock = threading.Lock()
    busy = [False] * len(items)
    failed = []

    def take():
        with lock:
            if failed:
                return None
            free = [i for i, it in enumerate(items) if not busy[i] and it[2] < it[3]]
            if not free:
                return None
            i = max(free, key=lambda j: items[j][3] - items[j][2])
            busy[i] = True
            bi, b, k0, stop = items[i]
            return i, bi, b, k0, batches[bi].chunk_end(b, k0, stop)

    def worker():
        while True:
            job = take()
            if job is None:
                return
            i, bi, b, k0, k1 = job
            _filter_chunk(b, k0, k1, *batches[bi].args)     # compiled, releases the GIL
            batches[bi].after_chunk(b, k1)
            with lock:
                items[i][2] = k1
                busy[i] = False
                if batches[bi].status[b, 0] != 0:
                    if keep_going:
                        items[i][2] = stop = items[i][3]   # this filter is done
                        if bar is not None:
                            bar.update(stop - k1)
                    else:
                        failed.append((bi, b))
            if bar is not None:
                bar.update(k1 - k0)

    t0 = time.perf_counter()
    threads = _threads(len(items))
    try:
        if threads > 1:
            pool = [threading.Thread(target=worker, daemon=True) for _ in range(threads)]
            for th in pool:
                th.start()
            for th in pool:
                th.join()
        else:
            worker()
    finally:
        if bar is not None:
            bar.close()
    if failed:
        bi, b = min(failed)
        err = batches[bi].diverged(b)
        where = f"filter {b} of the batch" if len(batches) == 1 else f"filter {b} of batch {bi}"
        err.args = (f"{where}: {err.args[0]}",)
        err.batch = bi
        raise err
    return (time.perf_counter() - t0) / max(1, total)


def run_ukf_batches(calls, progress=True, on_divergence="raise") -> list:
    """Several :func:`run_ukf_batch` calls run together, sharing the threads.

    Parameters
    ----------
    calls : sequence of dict
        The arguments of each call (as keywords: ``models, t, u, y, x0, P0, settings``
        and the optional ones); each may have its own states, inputs and grid.
    progress : bool
        One progress bar over every filter's steps.
    on_divergence : {"raise", "return"}
        As in :func:`run_ukf_batch`.

    Returns
    -------
    list of list of UKFResult
        One list per call, as :func:`run_ukf_batch` returns it; each result's
        ``elapsed_s`` is its share of the shared loop's wall time, by steps.

    Examples
    --------
    >>> import numpy as np
    >>> from pvdse_helpers.features import FeatureModel
    >>> m = FeatureModel.from_terms(("x", "v"), ("a",), {"x": {"v": 1.0}, "v": {"a": 1.0}})
    >>> t = np.arange(50) * 1e-2
    >>> s = UKFSettings(dt=1e-2, measured=("x",), R=[[1e-2]], Q=1e-6)
    >>> y = np.random.default_rng(0).normal(size=(3, 50, 1))
    >>> call = dict(models=m, t=t, u=np.zeros((50, 1)), P0=np.eye(2), settings=s)
    >>> out = run_ukf_batches([dict(call, y=y, x0=np.zeros((3, 2))),
    ...                        dict(call, y=y[:2], x0=np.ones((2, 2)))], progress=False)
    >>> [len(r) for r in out]
    [3, 2]
    """
    check("on_divergence", on_divergence, choices=ON_DIVERGENCE)
    calls = list(calls)
    if not calls or not all(isinstance(c, dict) for c in calls):
        raise ParameterError("parameter 'calls' must be a non-empty sequence of dicts of "
                             "run_ukf_batch arguments")
    batches = []
    for i, c in enumerate(calls):
        try:
            batches.append(_prepare(**c))
        except ParameterError as e:
            raise ParameterError(f"calls[{i}]: {e}") from None
        except TypeError as e:          # a missing or unknown argument
            raise ParameterError(f"calls[{i}]: {e}".replace("_prepare()", "run_ukf_batch()")) from None
    keep = on_divergence == "return"
    per_step = _run(batches, progress=progress, keep_going=keep,
                    desc=f"UKF batches ({sum(bt.B for bt in batches)} filters)")
    return [bt.results(per_step, diverged_as_errors=keep) for bt in batches]
