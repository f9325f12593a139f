"""Support selection without a per-plant gamma: backward elimination by contribution,
stopped at the residual's knee.

Algorithm 1 of the paper zeros every coefficient below ``max|xi| / gamma`` of its
equation. That compares coefficients in physical units, so it fails whenever one
equation's true coefficients span more than gamma (``1/Cf`` against ``w0`` in the
capacitor rows of a plant with a small filter capacitor), and no single gamma serves
every plant (measured over :data:`pvdse_helpers.systems.variants.VARIANTS` by
:func:`pvdse_helpers.studies.identification_choices.selection_study`).

:class:`ContributionSelection` (a pysindy optimizer, like
:class:`pvdse_helpers.identify.Algorithm1`) does, in every equation ``xdot_j``:

1. The **contribution** of term ``i`` over the record is
   ``|xi_i| * std(theta_i) / std(xdot_j)``: the share of the derivative's spread that
   the term carries. It is unchanged when a variable or the derivative is rescaled (a
   change of units), unlike ``|xi_i|``. A column that never varies has contribution 0.
2. **Backward elimination**: starting from the full least-squares fit, remove the terms
   of smallest contribution and re-fit on the rest, giving a path of nested supports
   and their residual sums of squares ``RSS``.
3. **Knee**: keep the last support before the first removal that multiplies the RSS
   by more than ``ratio`` (default 2). Removing a term the data need leaves its whole
   contribution in the residual (a jump of one to several orders of magnitude on the
   variants); removing a spurious term changes the residual by the little noise it
   fitted (at most about 20 % per removal on the variants at noise std 0.1).
   The ratio is a ratio of residuals, so it needs no units and no plant. A residual
   below ``1e-10`` of the derivative's variance counts as that floor (rounding, on
   exact data, where ratios of tiny residuals are meaningless).

Far from the knee a path removes a fixed fraction of the support at a time; when such a
chunk crosses the knee it is retried one term at a time, so the stop is decided by
single removals; those use the exact least-squares downdate (the residual rises by
``b_i^2 / (G^-1)_ii``) instead of a re-fit. Which terms leave together changes the path, and near-collinear terms
can then trade places (a capacitor row keeping ``Vcd, Vgd`` for ``w0 Vod``), so two
paths are run (halves and fifths) and the sparser knee is kept: on the variants at
noise 0.1, seeds 0-2, each path alone missed two records in 24 (one of them a
different record for each path), the pair one, ``single_stiff_ac`` at seed 0, whose
selected support fits the record better than the plant's (below)
(:func:`pvdse_helpers.studies.identification_choices.selection_study`).

4. **Exchange**: a path can drop a true term early, while its near-collinear neighbours
   carry its share (``I1d`` for ``Iod`` in a current row, where ``I1 - Io`` is the small
   capacitor current), and then stop at a knee of the wrong terms (seven rows of
   the 72 records of the 8 plants at seeds 0-8, each recovered by the exchange).
   So each path's knee is refined: one kept term is exchanged for one removed term
   while that lowers the residual, then the next single removal is tried with the
   knee's rule, until neither changes the support; the sparser of the refined knees is
   kept. Measured on the 8 plants at noise 0.1 (``tests/test_selection.py``): the exact
   support on 46 of the 48 records of seeds 0-5 without the exchange, 47 with it, and
   on seeds 6-8 17 of 24 without it, 23 with it. (The exchange was chosen on an earlier
   draw of these records, 45 against 46 of 48; each path's knee is refined because
   refining only the chosen one gave 45 there.) A final choice by a held-out time block
   (fit on the first 70 % of the record, error on the rest) or by BIC does not mend the
   two records still missed: in ``single_high_power`` at seed 8 the plant's ``dIod/dt``
   support has half the residual and the lower held-out error and BIC, but it lies on
   neither path and three terms must change at once, which no single exchange does; in
   the stiff plant's ``dVoq/dt`` at seed 0 the six-term support the rule keeps has a
   lower residual, held-out error and BIC than the plant's three terms, so neither
   criterion would pick the plant's.

All re-fits solve small problems on the triangular factor of one QR decomposition of
the column-normalised library (``scipy.linalg.qr``), so the library is factorised once
for all equations.

A warning names every equation whose selected support explains less than half of the
variance the full least-squares fit explains (``1 - RSS/TSS``): the rule then removed
what the data call for, usually because the library lacks the right term.

A sparse model can also be confidently wrong: on pysindy's Lorenz record at noise of
one signal std the rule keeps three terms of the wrong variables, and the first warning
says only that they explain less than the full fit, not that neither can be trusted.
So the selected support
and the whole library are re-fitted on the first ``1 - holdout`` of the rows (the
record's start, for a single trajectory) and both predict the rest. An equation whose
selected model's held-out error, as a share of the held-out derivative's variance,
exceeds the whole library's by more than ``heldout_margin`` (default 0.01), or which
explains less than that share of it, gets an :class:`UnsupportedModelWarning` that
says what to try. The margin is needed because a right support is not always the better
predictor, and it sets what the check can see. Measured by
``benchmarks/bench_heldout.py`` (seeds 6 and 7 of chapter 12's suite, per equation):
on the 8 plants at noise std 0.1 no equation was flagged, and the 118 right ones lost
at most 0.004 of the variance against the whole library; on noise-free records a right
support loses at most 1.3e-8 (the whole library also fits the derivative's rounding).
At noise std 1.0 on the plants 84 of the 101 wrong equations were flagged, the others
losing at most 0.0091, and 4 of the 17 right ones; on pysindy's systems at noise of 0.1
and 1 signal std 35 of the 39 wrong equations, and 3 of the 5 right ones, whose
derivatives are then so noisy that no model predicts 1 % of their held-out variance.
A missing term that carries less than the margin of the variance is not caught.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> theta = rng.standard_normal((400, 5))
>>> y = theta @ np.array([[2.0], [0.0], [-1e-3], [0.0], [0.0]]) * np.array([[1.0]])
>>> y[:, 0] += 1e-5 * rng.standard_normal(400)
>>> opt = ContributionSelection().fit(theta, y)
>>> (opt.coef_ != 0).astype(int).tolist()
[[1, 0, 1, 0, 0]]
"""
from __future__ import annotations

import warnings

import numpy as np
import pysindy as ps
from sklearn.exceptions import ConvergenceWarning
from scipy.linalg import LinAlgError, cho_factor, cho_solve, lstsq, qr_multiply

from ..validation import check, check_bool, check_list

__all__ = ["ContributionSelection", "contributions", "SupportWarning", "UnsupportedModelWarning"]


class SupportWarning(UserWarning):
    """The selected support of an equation lost most of the explained variance."""


class UnsupportedModelWarning(SupportWarning):
    """The selected model of an equation predicts held-out data worse than least squares
    on the whole library: the record does not support it, however well it fits."""


def contributions(theta, xi, xdot):
    """Contribution of each term: ``|xi_i| std(theta_i) / std(xdot_j)`` (a derivative
    that never varies counts as of spread 1).

    Parameters
    ----------
    theta : ndarray, shape (N, L)
        Library columns in physical units.
    xi : ndarray, shape (L, n)
        Coefficients (columns are equations).
    xdot : ndarray, shape (N, n)

    Returns
    -------
    ndarray, shape (L, n)
    """
    theta, xi, xdot = (np.asarray(a, dtype=float) for a in (theta, xi, xdot))
    sy = xdot.std(axis=0)
    sy[sy == 0] = 1.0
    return np.abs(xi) * theta.std(axis=0)[:, None] / sy[None, :]


class ContributionSelection(ps.optimizers.BaseOptimizer):
    """Backward elimination by contribution, stopped at the residual's knee.

    Parameters
    ----------
    ratio : float
        A removal that multiplies the equation's residual sum of squares by more than
        this stops the elimination; in (1, 1e6]. The default 2 is the rule's only
        constant, the same for every plant (module docstring).
    chunks : sequence of float
        One elimination path per value: the fraction of the support removed per step
        far from the knee, each in (0, 0.9]. Each path stops at its own knee; the
        sparsest of those supports is kept (ties: the smaller residual).
    swaps : bool
        Refine each path's knee by exchanges and removals (step 4 of the module
        docstring); False gives the elimination alone.
    coef_map : ndarray, shape (L, L), optional
        As for :class:`pvdse_helpers.identify.Algorithm1`: the selection acts on the
        physical coefficients ``coef_map @ xi_fit``.
    names : sequence of str, optional
        Equation names for the warning (default ``x0, x1, ...``).
    warn_fraction : float
        Warn when the selected support explains less than this fraction of the
        variance the full fit explains; in [0, 1].
    max_iter : int
        Bound on the re-fits of one equation's path (elimination and exchanges); a path
        stopped by it is a :class:`sklearn.exceptions.ConvergenceWarning`.
    normalize_columns : bool
        pysindy's meaning: the fit sees unit-norm library columns and the coefficients
        are scaled back (the rule normalises its columns internally anyway, so the
        support is the same).
    copy_X : bool
        Copy the library matrix before fitting (pysindy's meaning).
    initial_guess : ndarray, shape (n_equations, L), optional
        Each equation's path starts from the support of its row (the nonzero entries)
        instead of the full library; the exchanges may still bring other terms in. An
        all-zero row gives its equation no term.
    verbose : bool
        Print each equation's selected support size and re-fits.
    unbias : bool
        pysindy's final least-squares re-fit on the support (the rule's coefficients
        are already that re-fit, so it changes nothing but rounding).
    holdout : float
        Share of the rows, at the end, held out for the check of the selected model
        against least squares on the whole library (module docstring); in [0, 0.5],
        0 skips the check.
    heldout_margin : float
        A selected model whose held-out error exceeds the whole library's by more than
        this share of the held-out variance, or that explains less than this share, is
        flagged; in [0, 0.5].

    Attributes
    ----------
    coef_ : ndarray, shape (n_equations, L)
        Coefficients in the fit basis (rows are equations, as in pysindy).
    coef_physical_ : ndarray, shape (n_equations, L)
    coef_lstsq_physical_ : ndarray, shape (n_equations, L)
        The full least-squares fit (physical basis).
    path_ : list of list of (int, float)
        Per equation: (support size, RSS) along the elimination.
    explained_ : ndarray, shape (n_equations, 2)
        ``1 - RSS/TSS`` of the full fit and of the selected support.
    heldout_error_ : ndarray, shape (n_equations, 2)
        The held-out rows' sum of squared errors over their sum of squares about their
        mean, of the whole library's least squares and of the selected support, both
        fitted on the other rows (NaN when ``holdout`` is 0).
    unsupported_ : ndarray of bool, shape (n_equations,)
        The equations flagged by the held-out check (``heldout_margin``).
    n_passes_ : int
        Re-fits done (all equations).
    """

    def __init__(self, ratio=2.0, chunks=(0.5, 0.2), swaps=True, coef_map=None, names=None,
                 warn_fraction=0.5, max_iter=10000, normalize_columns=False, copy_X=True,
                 initial_guess=None, verbose=False, unbias=False, holdout=0.3,
                 heldout_margin=0.01):
        super().__init__(max_iter=max_iter, normalize_columns=normalize_columns,
                         initial_guess=initial_guess, copy_X=copy_X, unbias=unbias)
        self.ratio = ratio
        self.chunks = chunks
        self.swaps = swaps
        self.coef_map = coef_map
        self.names = names
        self.warn_fraction = warn_fraction
        self.verbose = verbose
        self.holdout = holdout
        self.heldout_margin = heldout_margin

    def fit(self, x_, y, sample_weight=None, **reduce_kws):
        """As :meth:`pysindy.optimizers.BaseOptimizer.fit`, without its initial guess.

        The base class starts every optimizer from a full least-squares fit
        (``numpy.linalg.lstsq``, an SVD of the whole library) unless an initial guess is
        given; :meth:`_reduce` makes its own fit from one QR, so a zero guess is passed
        and the SVD (about a sixth of the rule's time at the paper's size) is skipped.
        """
        y_arr = np.asarray(y)
        n_eq = 1 if y_arr.ndim == 1 else y_arr.shape[1]
        user = self.initial_guess
        self._start = None if user is None else np.asarray(user, dtype=float) != 0
        self.initial_guess = np.zeros((n_eq, np.asarray(x_).shape[1])) if user is None else user
        try:
            return super().fit(x_, y, sample_weight=sample_weight, **reduce_kws)
        finally:
            self.initial_guess = user          # the user's guess, kept as given

    # one equation ------------------------------------------------------------
    def _eliminate(self, R, z, rss0, spread, sy, floor, b_full, chunk, start=None):
        """Backward path on the reduced problem ``min ||R[:, s] b - z||``, from the full
        support or from ``start``."""
        L = R.shape[1]
        cur = [R, z, rss0]           # triangle, rotated target, residual outside it

        def fit(s):
            """Re-fit on the kept columns through their own triangle, returned with it.

            ``||Rc[:, s] b - zc||^2 = ||Rt b - zt||^2 + |zc|^2 - |zt|^2`` for the QR
            ``Rc[:, s] = Q Rt``, ``zt = Q^T zc``: the same least-squares problem on a
            k x k triangle, and the triangle is the next step's problem when the
            removal is kept (one QR per step instead of a solve and a QR).
            """
            Rc, zc, r0 = cur
            idx = np.flatnonzero(s)
            b = np.zeros(L)
            if not len(idx):
                return b, r0 + float(zc @ zc), None
            zt, Rt = qr_multiply(Rc[:, idx], zc[None, :], mode="right")
            zt = zt[0]
            b[idx] = lstsq(Rt, zt, lapack_driver="gelsy", check_finite=False)[0]
            r1 = r0 + max(float(zc @ zc - zt @ zt), 0.0)
            r = zt - Rt @ b[idx]
            return b, r1 + float(r @ r), (idx, Rt, zt, r1)

        def shrink(tri):
            """Keep the kept columns' triangle from fit(), so later re-fits have k rows, not L."""
            idx, Rt, zt, r1 = tri
            Rn = np.zeros((len(idx), L))
            Rn[:, idx] = Rt
            cur[:] = [Rn, zt, r1]

        s = np.ones(L, dtype=bool)
        b = b_full
        r = z - R @ b
        rss = rss0 + float(r @ r)
        full = (b.copy(), rss)
        n_fit = 1
        if start is not None and not start.all():
            s = start.copy()
            b, rss, tri = fit(s)
            n_fit += 1
            if tri is not None:          # an all-zero row of initial_guess: no term, no triangle
                shrink(tri)
        path = [(int(s.sum()), rss)]
        while s.sum() > 1:
            if n_fit >= self.max_iter:
                self._stopped = True
                break
            k = int(s.sum())
            m = max(1, int(chunk * k))
            c = np.abs(b) * spread / sy
            c[~s] = np.inf
            drop = np.argsort(c, kind="stable")[:m]
            t = s.copy()
            t[drop] = False
            bt, rt, tri = fit(t)
            n_fit += 1
            if rt > self.ratio * max(rss, floor):
                if m == 1:
                    return b, full, path, n_fit, rss
                break                    # retry the crossing one term at a time
            s, b, rss = t, bt, rt
            shrink(tri)
            path.append((int(s.sum()), rss))
        # one term at a time. Removing term i from a least-squares fit raises the RSS by
        # b_i^2 / (G^-1)_ii and moves the others by -b_i (G^-1)_{:,i} / (G^-1)_ii, with
        # G = R^T R on the support; G^-1 is downdated in O(k^2) per removal (its Schur
        # complement), instead of a re-fit in O(k^3). The triangle in cur is already that
        # of s: the full one, or the one shrink() kept at s's last change
        sup = np.flatnonzero(s)
        Rc = cur[0][:, sup]
        Rinv = np.linalg.pinv(Rc)
        Gi = Rinv @ Rinv.T
        bs = b[sup].copy()
        while len(sup) > 1:
            c = np.abs(bs) * spread[sup] / sy
            i = int(np.argmin(c))
            gii = Gi[i, i]
            if not gii > 0:
                break
            rt = rss + bs[i] ** 2 / gii
            n_fit += 1
            if rt > self.ratio * max(rss, floor):
                break
            bs = bs - (bs[i] / gii) * Gi[:, i]
            Gi = Gi - np.outer(Gi[:, i], Gi[i, :]) / gii
            keep = np.arange(len(sup)) != i
            sup, bs, Gi, rss = sup[keep], bs[keep], Gi[np.ix_(keep, keep)], rt
            path.append((len(sup), rss))
        b = np.zeros(L)
        b[sup] = bs
        return b, full, path, n_fit, rss

    # the support's neighbours -------------------------------------------------
    def _refine(self, R, G, z, rss0, b, spread, sy, floor):
        """Exchanges and removals around the knee's support.

        Exchange: replace one kept term by one removed term when that lowers the
        residual (the best exchange first), at most twice per kept term; then try the
        single removal of smallest contribution with the knee's rule, and repeat.
        Written here because neither pysindy nor scipy offers subset exchange.

        Every exchange of one step is scored at once from the Gram matrix ``G = R^T R``:
        removing kept term ``i`` raises the residual by ``beta_i^2`` (``beta_i = b_i /
        sqrt((G_SS^-1)_ii)``, ``w_i`` the unit direction only ``i`` adds), and adding term
        ``k`` then lowers it by ``(r.R_k + beta_i w_i.R_k)^2 / (|C_k|^2 + (w_i.R_k)^2)``,
        ``C_k`` the part of ``R_k`` off the support: ``O(L k^2)`` per step. The best
        exchange is then re-fitted on the triangle and kept only if its residual is
        lower.
        """
        L = R.shape[1]
        sup = list(np.flatnonzero(b))
        h = R.T @ z
        gd = np.diag(G)

        def solve(idx):
            # corrected semi-normal equations: a Cholesky factor of G_SS and one
            # correction step with the triangle (as accurate as a QR of R_S while
            # cond(R_S) < 1e8, and k^3/3 instead of L k^2); the QR when G_SS is singular
            bb = np.zeros(L)
            if idx:
                Rs = R[:, idx]
                try:
                    c = cho_factor(G[np.ix_(idx, idx)], check_finite=False)
                    x = cho_solve(c, h[idx], check_finite=False)
                    x += cho_solve(c, Rs.T @ (z - Rs @ x), check_finite=False)
                except LinAlgError:
                    x = lstsq(Rs, z, lapack_driver="gelsy", check_finite=False)[0]
                bb[idx] = x
                r = z - Rs @ x
            else:
                r = z
            return bb, rss0 + float(r @ r)

        b, rss = solve(sup)
        n_fit, n_swap, tried = 1, 0, set()
        while sup:
            if n_fit >= self.max_iter:
                self._stopped = True
                break
            GS = G[sup, :]
            try:
                Gi = cho_solve(cho_factor(GS[:, sup], check_finite=False), np.eye(len(sup)),
                               check_finite=False)
            except LinAlgError:
                Gi = np.linalg.pinv(GS[:, sup])
            gii = np.diag(Gi).copy()
            gii[gii <= 0] = np.inf
            if n_swap < 2 * len(sup):
                GiGS = Gi @ GS
                T = GiGS / np.sqrt(gii)[:, None]                # w_i . R_k
                cn = gd - np.sum(GS * GiGS, axis=0)             # |C_k|^2
                beta = b[sup] / np.sqrt(gii)
                num = (h - G[:, sup] @ b[sup])[None, :] + beta[:, None] * T
                den = cn[None, :] + T ** 2
                ok = cn > 1e-10 * gd
                ok[sup] = False
                gain = np.where(ok[None, :], num ** 2 / np.where(den > 0, den, 1.0), -np.inf)
                cand = beta[:, None] ** 2 - gain
                i, k = np.unravel_index(np.argmin(cand), cand.shape)
                trial = sorted(sup[:i] + sup[i + 1:] + [int(k)])
                if cand[i, k] < 0 and tuple(trial) not in tried:
                    tried.add(tuple(trial))
                    bt, rt = solve(trial)
                    n_fit += 1
                    if rt < rss * (1 - self._min_gain):
                        sup, b, rss = trial, bt, rt
                        n_swap += 1
                        continue
            if len(sup) <= 1:
                break
            # the removal of smallest contribution, judged by its downdate b_i^2 / (G^-1)_ii
            c = np.abs(b[sup]) * spread[sup] / sy
            i = int(np.argmin(c))
            if rss + b[sup[i]] ** 2 / gii[i] > self.ratio * max(rss, floor):
                break
            trial = sup[:i] + sup[i + 1:]
            bt, rt = solve(trial)
            n_fit += 1
            if rt > self.ratio * max(rss, floor):
                break
            sup, b, rss = trial, bt, rt
        return b, rss, n_fit

    _min_gain = 1e-9

    def _check_heldout(self, A, y, B, names):
        """Fill ``heldout_error_`` and ``unsupported_`` and warn (module docstring).

        ``A`` is the column-normalised library, ``B`` (n_eq, L) the selected supports'
        coefficients in its basis; only their supports are used. One least-squares solve
        of the training rows serves every equation's full fit; each support's re-fit is
        a solve of its few columns."""
        n_eq, N = y.shape[1], y.shape[0]
        self.heldout_error_ = np.full((n_eq, 2), np.nan)
        self.unsupported_ = np.zeros(n_eq, dtype=bool)
        n_test = int(round(self.holdout * N))
        n_train = N - n_test
        if n_test < 2 or n_train <= A.shape[1]:
            return            # too few rows to hold any out beside a full fit
        At, yt, Ah, yh = A[:n_train], y[:n_train], A[n_train:], y[n_train:]
        full = lstsq(At, yt, lapack_driver="gelsy", check_finite=False)[0]
        for j in range(n_eq):
            tss = float(np.sum((yh[:, j] - yh[:, j].mean()) ** 2))
            floor = 1e-10 * tss      # as for the knee: errors below it are rounding
            keep = np.flatnonzero(B[j])
            b = np.zeros(A.shape[1])
            if keep.size:
                b[keep] = lstsq(At[:, keep], yt[:, j], lapack_driver="gelsy", check_finite=False)[0]
            err = [max(float(np.sum((yh[:, j] - Ah @ c) ** 2)), floor) for c in (full[:, j], b)]
            self.heldout_error_[j] = np.array(err) / (tss or 1.0)
            e_full, e_sel = self.heldout_error_[j]
            margin = self.heldout_margin
            if e_sel > e_full + margin or e_sel > 1 - margin:
                self.unsupported_[j] = True
                warnings.warn(
                    f"equation d{names[j]}/dt: on the held-out last {self.holdout:.0%} of "
                    f"the record the selected model leaves {e_sel:.3g} of the derivative's "
                    f"variance unexplained, least squares on the whole library {e_full:.3g}; "
                    "the record does not support this model (try a longer or less noisy "
                    "record, a wider smoothing window, or several records)",
                    UnsupportedModelWarning, stacklevel=4)

    def _reduce(self, x, y):
        check("ratio", self.ratio, low=1, low_open=True, high=1e6)
        check_bool("swaps", self.swaps)
        chunks = check_list("chunks", self.chunks, low=0, low_open=True, high=0.9)
        check("warn_fraction", self.warn_fraction, low=0, high=1)
        check("max_iter", self.max_iter, low=1, integer=True)
        check("holdout", self.holdout, low=0, high=0.5)
        check("heldout_margin", self.heldout_margin, low=0, high=0.5)
        self._stopped = False
        start = getattr(self, "_start", None)
        M = self.coef_map
        Minv = None if M is None else np.linalg.inv(M)
        raw = np.asarray(x if M is None else x @ Minv, dtype=float)   # physical columns
        y = np.asarray(y, dtype=float)
        nrm = np.linalg.norm(raw, axis=0)
        nrm[nrm == 0] = 1.0
        # one QR for every equation: ||A b - y||^2 = ||R b - Q^T y||^2 + ||y||^2 - ||Q^T y||^2
        # (qr_multiply applies Q^T without forming Q)
        ZT, R = qr_multiply(raw / nrm, y.T, mode="right")
        Z = ZT.T
        B_full = lstsq(R, Z, lapack_driver="gelsy", check_finite=False)[0]
        G = R.T @ R if self.swaps else None
        spread = raw.std(axis=0) / nrm        # spread of a normalised column
        n_eq, L = y.shape[1], raw.shape[1]
        phys = np.zeros((n_eq, L))
        full = np.zeros((n_eq, L))
        self.path_, self.n_passes_ = [], 0
        self.explained_ = np.zeros((n_eq, 2))
        names = self.names if self.names is not None else [f"x{j}" for j in range(n_eq)]
        for j in range(n_eq):
            yj = y[:, j]
            rss0 = max(float(yj @ yj - Z[:, j] @ Z[:, j]), 0.0)
            sy = yj.std() or 1.0
            tss = float(np.sum((yj - yj.mean()) ** 2)) or 1.0
            # residuals below 1e-10 of the variance are rounding (exact data): their
            # ratios mean nothing, so they count as this floor
            ends = []
            for chunk in chunks:
                b, (bf, rf), path, n_fit, rss = self._eliminate(
                    R, Z[:, j], rss0, spread, sy, 1e-10 * tss, B_full[:, j], chunk,
                    None if start is None else start[j])
                if self.swaps:
                    b, rss, n_swap = self._refine(R, G, Z[:, j], rss0, b, spread, sy, 1e-10 * tss)
                    n_fit += n_swap
                ends.append((int((b != 0).sum()), rss, len(ends), b, path))
                self.n_passes_ += n_fit
            _, _, _, b, path = min(ends, key=lambda e: e[:3])
            phys[j], full[j] = b / nrm, bf / nrm
            if self.verbose:
                print(f"ContributionSelection d{names[j]}/dt: {int((b != 0).sum())} of {L} terms kept")
            self.path_.append(path)
            r_sel = float(np.sum((yj - raw @ phys[j]) ** 2))
            self.explained_[j] = 1 - rf / tss, 1 - r_sel / tss
            e_full, e_sel = self.explained_[j]
            if e_full > 0 and e_sel < self.warn_fraction * e_full:
                warnings.warn(
                    f"equation d{names[j]}/dt: the selected support explains {e_sel:.3g} of "
                    f"the variance, the full least-squares fit {e_full:.3g}; the selection "
                    "removed terms the data need (is the library missing a term?)",
                    SupportWarning, stacklevel=3)
        if self._stopped:
            warnings.warn(f"ContributionSelection stopped a path at max_iter = {self.max_iter} "
                          "re-fits; its support may not be final (raise max_iter)",
                          ConvergenceWarning, stacklevel=3)
        self._check_heldout(raw / nrm, y, phys * nrm, names)
        self.coef_lstsq_physical_ = full
        self.coef_physical_ = phys
        self.coef_ = phys if M is None else phys @ Minv.T
