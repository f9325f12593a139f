"""The compiled (numba) filter step: sigma points, propagation through the feature model,
predict and update, for a range of steps of one filter (:func:`_ukf_steps`)."""
import math

import numpy as np
from numba import njit

from .adaptive import _adapt_step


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

# Floating-point contraction (fused multiply-add), reassociation (the sums over the
# sigma points run in SIMD lanes), reciprocals and signless zeros only: no "nnan" or
# "ninf", because the loop's NaN and infinity checks (dropouts, divergence) must stay.
# The results change at rounding level only (the tests compare with filterpy to 1e-9).
# The machine code, and so that rounding, also depends on what the process compiled
# before: a process that had compiled the adaptation step on its own first wrote a
# _ukf_steps of another size, and compiles of the same source gave states up to 1.2e-9
# apart on a robust, adaptive filter (tests/test_estimate_adaptive.py). The book
# compiles them in one order (warmup.py).
_FASTMATH = {"contract", "reassoc", "nsz", "arcp"}


@njit(cache=True, fastmath=_FASTMATH)
def _propagate_t(sigT, u, dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, v, outT):
    # outT[:, s] = sigT[:, s] + dt * (theta(sigT[:, s], u) @ xi) for all sigma points at
    # once, with the points along the last (contiguous) axis: every branch (state or
    # input, power, sin/cos) is taken once per feature, not once per point, and the
    # loops over the points are plain SIMD loops. v: work array of one row per point.
    n, ns = sigT.shape
    nf = xh.shape[0]
    for h in range(n):
        for s in range(ns):
            outT[h, s] = 0.0
    for l in range(nf):
        for s in range(ns):
            v[s] = 1.0
        for q in range(nnz[l]):
            j = nzj[l, q]
            p = nzp[l, q]
            if j >= n:
                f = _ipow(u[j - n], p)      # an input: one value for every point
                for s in range(ns):
                    v[s] *= f
            elif p == 1:
                for s in range(ns):
                    v[s] *= sigT[j, s]
            elif p == 2:
                for s in range(ns):
                    v[s] *= sigT[j, s] * sigT[j, s]
            else:
                for s in range(ns):
                    v[s] *= _ipow(sigT[j, s], p)
        if trig[l] != 0:
            j = trig_var[l]
            for s in range(ns):
                zj = sigT[j, s] if j < n else u[j - n]
                v[s] *= math.sin(zj) if trig[l] == 1 else math.cos(zj)
        for q in range(cnt[l]):
            h = xh[l, q]
            w = xv[l, q]
            for s in range(ns):
                outT[h, s] += w * v[s]
    for h in range(n):
        for s in range(ns):
            outT[h, s] = sigT[h, s] + dt * outT[h, s]


@njit(cache=True)
def _propagate(sig, u, dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, out):
    # out[s] = sig[s] + dt * (theta(sig[s], u) @ xi), points along the first axis
    # (the layout of filterpy's sigma points), through _propagate_t
    ns, n = sig.shape
    outT = np.empty((n, ns))
    _propagate_t(np.ascontiguousarray(sig.T), u, dt, nzj, nzp, nnz, trig, trig_var, xh, xv,
                 cnt, np.empty(ns), outT)
    out[:, :] = outT.T


@njit(cache=True, fastmath=_FASTMATH, nogil=True)
def _ukf_steps(x, P, U, Y, k0, k1, dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, Q, R, meas,
               c, Wm, Wcx, Wcy, redraw, jitter, max_tries, bound, xtrue, has_truth,
               out_x, out_Pd, out_nu, out_S, out_nis, out_nees, out_P, store_cov, counts,
               robust, c2, out_w, adapt, apar, abuf, asum, aint, out_Qd, out_Rd):
    # The whole predict/update loop for steps k0..k1-1; x, P updated in place.
    # A measurement row with a NaN is a dropout: no update (x, P stay predicted, NIS NaN,
    # weight 0). robust: 0 plain update; 1 Huber-type, R inflated by 1/w with
    # w = min(1, sqrt(c2 / NIS)); 2 chi-square gate, w = 0 (no update) when NIS > c2.
    # Returns (status, step, index): 0 ok; 1 Cholesky failed; 2 non-finite state;
    # 3 state beyond bound; 4 innovation covariance singular; 5 negative variance.
    # adapt: 0 Q and R fixed; 1, 2 adapted after every update (adaptive._adapt_step, in
    # place), their diagonals written to out_Qd, out_Rd.
    # Every work array is allocated once per call, none inside the loop; the sigma
    # points are stored transposed (state, point) so that the sums over points are
    # contiguous. The sigma points are x +- sqrt(c) chol(P) (= chol(c P)), so the factor
    # the NEES needs at the end of a step is the next step's, computed once (adaptation
    # changes Q and R, never P).
    n = x.shape[0]
    m = meas.shape[0]
    ns = 2 * n + 1
    sc = math.sqrt(c)
    A = np.empty((n, n))
    L = np.empty((n, n))
    sigT = np.empty((n, ns))
    sigfT = np.empty((n, ns))
    E = np.empty((n, ns))
    v = np.empty(ns)
    xm = np.empty(n)
    zm = np.empty(m)
    Pm = np.empty((n, n))
    S = np.empty((m, m))
    Pxz = np.empty((n, m))
    K = np.empty((n, m))
    nu = np.empty(m)
    e = np.empty(n)
    SI = np.empty((m, m))
    Sw = np.empty((m, m))
    LS = np.empty((m, m))
    have_L = False
    for k in range(k0, k1):
        # --- sigma points of (x, P)
        if not have_L:
            tries = _sqrt_jitter(P, 1.0, jitter, max_tries, A, L)
            if tries < 0:
                return 1, k, 0
            if tries > 0:
                counts[0] += 1
        have_L = False
        for h in range(n):
            sigT[h, 0] = x[h]
            for i in range(n):
                d = sc * L[h, i]
                sigT[h, 1 + i] = x[h] + d
                sigT[h, 1 + n + i] = x[h] - d
        # --- predict through F(x, u[k-1])
        _propagate_t(sigT, U[k - 1], dt, nzj, nzp, nnz, trig, trig_var, xh, xv, cnt, v, sigfT)
        for h in range(n):
            acc = 0.0
            for s in range(ns):
                acc += Wm[s] * sigfT[h, s]
            xm[h] = acc
            for s in range(ns):
                E[h, s] = sigfT[h, s] - xm[h]
        # the predicted covariance: its upper triangle, mirrored (symmetric by construction)
        for a in range(n):
            for b in range(a, n):
                acc = 0.0
                for s in range(ns):
                    acc += Wcx[s] * E[a, s] * E[b, s]
                vv = acc + Q[a, b]
                Pm[a, b] = vv
                Pm[b, a] = vv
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
            for j in range(m):
                acc = 0.0
                for s in range(ns):
                    acc += Wm[s] * sigfT[meas[j], s]
                zm[j] = acc
            for a in range(m):
                for b in range(m):
                    acc = 0.0
                    for s in range(ns):
                        acc += Wcy[s] * (sigfT[meas[a], s] - zm[a]) * (sigfT[meas[b], s] - zm[b])
                    S[a, b] = R[a, b] + acc
            for a in range(n):
                for b in range(m):
                    acc = 0.0
                    for s in range(ns):
                        acc += Wcy[s] * E[a, s] * (sigfT[meas[b], s] - zm[b])
                    Pxz[a, b] = acc
        # --- update
        if not _spd_inverse(S, LS, SI):
            return 4, k, 0
        dropped = False
        for j in range(m):
            nu[j] = Y[k, j] - zm[j]
            if math.isnan(Y[k, j]):
                dropped = True
        w = 1.0
        if dropped:
            nis = math.nan
            w = 0.0
        else:
            nis = 0.0
            for a in range(m):
                for b in range(m):
                    nis += nu[a] * SI[a, b] * nu[b]
            if not (nis >= 0.0) or not math.isfinite(nis):
                return 4, k, 0
            if robust == 1 and nis > c2:
                w = math.sqrt(c2 / nis)
            elif robust == 2 and nis > c2:
                w = 0.0
        if w == 0.0:
            # no update: the prediction is the estimate
            for h in range(n):
                x[h] = xm[h]
                for b in range(n):
                    P[h, b] = Pm[h, b]
        else:
            if w < 1.0:
                # the update with R / w: S' = S + (1/w - 1) R
                for a in range(m):
                    for b in range(m):
                        Sw[a, b] = S[a, b] + (1.0 / w - 1.0) * R[a, b]
                if not _spd_inverse(Sw, LS, SI):
                    return 4, k, 0
            for a in range(n):
                for b in range(m):
                    acc = 0.0
                    for q in range(m):
                        acc += Pxz[a, q] * SI[q, b]
                    K[a, b] = acc
            for h in range(n):
                acc = 0.0
                for j in range(m):
                    acc += K[h, j] * nu[j]
                x[h] = xm[h] + acc
            # P = Pm - K S K^T = Pm - K Pxz^T (K S = Pxz): its upper triangle, mirrored
            for a in range(n):
                for b in range(a, n):
                    acc = 0.0
                    for q in range(m):
                        acc += K[a, q] * Pxz[b, q]
                    vv = Pm[a, b] - acc
                    P[a, b] = vv
                    P[b, a] = vv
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
        out_w[k - 1] = w
        if store_cov:
            for a in range(n):
                for b in range(n):
                    out_P[k, a, b] = P[a, b]
        if has_truth:
            # e^T P^-1 e = |L^-1 e|^2 with P = L L^T: one forward substitution; L is
            # kept for the next step's sigma points
            if not _chol_lower(P, L):
                return 1, k, 0
            have_L = True
            acc = 0.0
            for a in range(n):
                vv = xtrue[k, a] - x[a]
                for b in range(a):
                    vv -= L[a, b] * e[b]
                vv /= L[a, a]
                e[a] = vv
                acc += vv * vv
            out_nees[k] = acc
        if adapt != 0:
            _adapt_step(adapt, x, xm, P, Pm, Y[k], meas, w, Q, R, apar, abuf, asum, aint)
            for h in range(n):
                out_Qd[k - 1, h] = Q[h, h]
            for j in range(m):
                out_Rd[k - 1, j] = R[j, j]
    return 0, k1, 0


_STATUS = {1: "the covariance lost positive definiteness (Cholesky failed after jitter)",
           2: "the estimate became non-finite", 3: "the estimate exceeded the divergence bound",
           4: "the innovation covariance became singular", 5: "a variance became negative"}

