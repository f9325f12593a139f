"""Adaptive noise statistics: the filter's Q and R estimated from its own innovations.

The paper assumes Q and R known (Section II) and leaves their estimation to future
work. Two innovation-based estimators run here, in both engines
(``UKFSettings(adapt="sage_husa" | "matching")``):

* **Sage-Husa** with forgetting factor ``b`` (Sage and Husa 1969, in its usual
  exponentially weighted form): at the ``j``-th update the weight is
  ``d_j = (1 - b) / (1 - b^(j+1))`` and

  ``Q_ii <- (1 - d_j) Q_ii + d_j q_i``,  ``q_i = dx_i^2 - (Pm_ii - P_ii) + Q_ii``,

  ``R_jj <- (1 - d_j) R_jj + d_j r_j``,  ``r_j = eps_j^2 + P_{mj, mj}``,

  with ``dx = x_post - x_pred`` the state correction (``K nu``), ``Pm - P = K S K^T``
  the covariance it removed, ``eps = y - x_post[measured]`` the posterior residual and
  ``P_{mj, mj}`` the posterior variance of the measured state. ``q`` is the classic
  ``K nu nu^T K^T + P - (Pm - Q)``; ``r`` uses the residual, whose expectation is
  ``R - H P H^T`` for a consistent filter, so ``r`` is unbiased and positive. With
  ``UKFSettings(adapt_R_statistic="innovation")`` R averages instead
  ``r_j = nu_j^2 - Pm_{mj, mj}`` (``nu = y - x_pred[measured]`` the innovation, Mehra's
  innovation-based estimate, unbiased too and not bounded below: the floor keeps R
  positive).
* **Covariance matching** over a sliding window of the last ``L`` updates (Mehra 1972,
  Myers and Tapley 1976): the same per-sample statistics ``q`` and ``r``, averaged over
  the window instead of exponentially; the estimate replaces Q and R once the window
  is full (before that, the averages of a few samples would be too noisy to use).

Both adapt the **diagonals only** (the off-diagonal entries of an adapted Q or R
are dropped; one not adapted is kept as given): the truth's noises here are independent per state and per channel, a
diagonal estimate needs ``n + m`` statistics instead of ``n(n+1)/2 + m(m+1)/2``, and a
diagonal matrix is positive definite exactly when its entries are positive, which a
floor guarantees: every entry is kept at or above ``adapt_floor`` times its initial
value. ``adapt_noise`` restricts the adaptation to Q or to R.

A sample enters the statistics with the robust update's weight ``w``
(:mod:`.kernels`): a dropout or a gated outlier not at all, a Huber-weighted one with
``d_j w`` (or weight ``w`` in the window), so an outlier cannot inflate R by its
square.

The compiled step :func:`_adapt_step` is called by the filter loop
(:func:`.kernels._ukf_steps`) once per step; :class:`ReferenceAdaptation` is the same
estimator in numpy for the filterpy engine, written from the formulas above (not
from the compiled code), so that the test of the two engines checks both.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .settings import ADAPT, ADAPT_NOISE, ADAPT_R_STATISTICS


@njit(cache=True)
def _adapt_step(mode, x, xm, P, Pm, y, meas, w, Q, R, apar, abuf, asum, aint):
    # One step of the adaptation; Q and R (diagonal) updated in place.
    # mode 1 Sage-Husa, 2 covariance matching. apar = [b, qfloor (n), rfloor (m)];
    # abuf (L, n + m + 1) the window of w q, w r, w; asum its column sums;
    # aint = [window position, samples in the window, updates so far, which (0 both, 1 Q, 2 R),
    #         R statistic (0 posterior residual, 1 innovation)].
    if not (w > 0.0):
        return
    n = x.shape[0]
    m = meas.shape[0]
    which = aint[3]
    j = aint[2]
    aint[2] = j + 1
    if mode == 1:
        b = apar[0]
        d = w * (1.0 - b) / (1.0 - b ** (j + 1))
        if which != 2:
            for i in range(n):
                dx = x[i] - xm[i]
                q = dx * dx - (Pm[i, i] - P[i, i]) + Q[i, i]
                Q[i, i] = max((1.0 - d) * Q[i, i] + d * q, apar[1 + i])
        if which != 1:
            for a in range(m):
                if aint[4] == 1:
                    nu = y[a] - xm[meas[a]]
                    r = nu * nu - Pm[meas[a], meas[a]]
                else:
                    eps = y[a] - x[meas[a]]
                    r = eps * eps + P[meas[a], meas[a]]
                R[a, a] = max((1.0 - d) * R[a, a] + d * r, apar[1 + n + a])
        return
    # covariance matching: replace the oldest window entry by this sample's
    L = abuf.shape[0]
    pos = aint[0]
    full = aint[1] == L
    for c in range(n + m + 1):
        if c < n:
            dx = x[c] - xm[c]
            v = w * (dx * dx - (Pm[c, c] - P[c, c]) + Q[c, c])
        elif c < n + m:
            a = c - n
            if aint[4] == 1:
                nu = y[a] - xm[meas[a]]
                v = w * (nu * nu - Pm[meas[a], meas[a]])
            else:
                eps = y[a] - x[meas[a]]
                v = w * (eps * eps + P[meas[a], meas[a]])
        else:
            v = w
        if full:
            asum[c] -= abuf[pos, c]
        asum[c] += v
        abuf[pos, c] = v
    aint[0] = (pos + 1) % L
    if not full:
        aint[1] += 1
    if aint[1] < L:
        return
    sw = asum[n + m]
    if not (sw > 0.0):
        return
    if which != 2:
        for i in range(n):
            Q[i, i] = max(asum[i] / sw, apar[1 + i])
    if which != 1:
        for a in range(m):
            R[a, a] = max(asum[n + a] / sw, apar[1 + n + a])


def adaptation_arrays(settings, Q, R):
    """The compiled engine's adaptation inputs for a filter starting from ``Q``, ``R``:
    ``(mode, Q, R, apar, abuf, asum, aint)``, Q and R diagonal writable copies."""
    n, m = Q.shape[0], R.shape[0]
    mode = ADAPT.index(settings.adapt)
    if mode == 0:
        return (0, np.ascontiguousarray(Q).copy(), np.ascontiguousarray(R).copy(), np.zeros(1),
                np.zeros((1, 1)), np.zeros(1), np.zeros(5, dtype=np.int64))
    qd, rd = np.diag(Q).copy(), np.diag(R).copy()
    apar = np.concatenate(([settings.adapt_forgetting], settings.adapt_floor * qd,
                           settings.adapt_floor * rd))
    L = settings.adapt_window if mode == 2 else 1
    aint = np.array([0, 0, 0, ADAPT_NOISE.index(settings.adapt_noise),
                     ADAPT_R_STATISTICS.index(settings.adapt_R_statistic)], dtype=np.int64)
    Qa = np.ascontiguousarray(Q).copy() if settings.adapt_noise == "R" else np.diag(qd)
    Ra = np.ascontiguousarray(R).copy() if settings.adapt_noise == "Q" else np.diag(rd)
    return mode, Qa, Ra, apar, np.zeros((L, n + m + 1)), np.zeros(n + m + 1), aint


def batch_adaptation_arrays(settings_list, Q, R):
    """:func:`adaptation_arrays` of every filter of a batch, stacked along a leading axis."""
    parts = [adaptation_arrays(s, Q[b], R[b]) for b, s in enumerate(settings_list)]
    return (parts[0][0],) + tuple(np.stack([p[i] for p in parts]) for i in range(1, 7))


class ReferenceAdaptation:
    """The adaptation of the filterpy engine, in numpy, from the module's formulas.

    Parameters
    ----------
    settings : UKFSettings
    Q, R : ndarray
        The initial covariances; the filter's are replaced by their diagonals.
    meas : ndarray of int
        Indices of the measured states.
    """

    def __init__(self, settings, Q, R, meas):
        self.mode = settings.adapt
        self.which = settings.adapt_noise
        self.b = settings.adapt_forgetting
        self.L = settings.adapt_window
        self.qfloor = settings.adapt_floor * np.diag(Q)
        self.rfloor = settings.adapt_floor * np.diag(R)
        self.meas = np.asarray(meas)
        self.r_statistic = settings.adapt_R_statistic
        self.updates = 0
        # rows [w q, w r, w] of the last L samples in a ring (the oldest at ``self.pos``
        # once full), summed row after row from the oldest: np.add.reduce along the rows
        # adds in that order, as Python's sum did over a list of the samples, to the bit,
        # in one call instead of 3 L additions of small arrays per step
        self.window = None
        self.pos = 0

    @property
    def filled(self) -> int:
        """Samples of positive weight in the matching window (at most its length L)."""
        return min(self.pos, self.L)

    def start(self, ukf):
        """Give ``ukf`` the diagonals of its Q and R, as the adaptation keeps them."""
        if self.mode != "none" and self.which != "R":
            ukf.Q = np.diag(np.diag(ukf.Q))
        if self.mode != "none" and self.which != "Q":
            ukf.R = np.diag(np.diag(ukf.R))

    def step(self, ukf, xm, Pm, y, w):
        """Adapt ``ukf.Q`` and ``ukf.R`` after an update (``xm, Pm`` the prediction)."""
        if self.mode == "none" or not w > 0:
            return
        x, P = ukf.x, ukf.P
        q = (x - xm) ** 2 - (np.diag(Pm) - np.diag(P)) + np.diag(ukf.Q)
        if self.r_statistic == "innovation":
            r = (y - xm[self.meas]) ** 2 - np.diag(Pm)[self.meas]
        else:
            r = (y - x[self.meas]) ** 2 + np.diag(P)[self.meas]
        j = self.updates
        self.updates += 1
        if self.mode == "sage_husa":
            d = w * (1 - self.b) / (1 - self.b ** (j + 1))
            q_new = (1 - d) * np.diag(ukf.Q) + d * q
            r_new = (1 - d) * np.diag(ukf.R) + d * r
        else:
            n = len(q)
            if self.window is None:
                self.window = np.zeros((self.L, n + len(r) + 1))
            row = self.window[self.pos % self.L]
            row[:n], row[n:-1], row[-1] = w * q, w * r, w
            self.pos += 1
            if self.pos < self.L:
                return
            k = self.pos % self.L
            total = np.add.reduce(np.concatenate((self.window[k:], self.window[:k])), axis=0)
            sw = total[-1]
            q_new = total[:n] / sw
            r_new = total[n:-1] / sw
        if self.which != "R":
            ukf.Q = np.diag(np.maximum(q_new, self.qfloor))
        if self.which != "Q":
            ukf.R = np.diag(np.maximum(r_new, self.rfloor))
