"""The reference engine: filterpy's ``UnscentedKalmanFilter`` set up as the paper's filter."""
from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, cholesky

from .adaptive import ReferenceAdaptation
from .engine import _diverged
from .settings import UKFSettings


def make_filterpy_ukf(model, x0, P0, settings: UKFSettings = UKFSettings(), counter=None):
    """filterpy's ``UnscentedKalmanFilter`` for ``model``, set up as the paper's filter.

    ``fx(x, dt, u)`` is the Euler step of ``model.rhs``, ``hx`` selects the measured
    states; the sigma points are ``JulierSigmaPoints(n, kappa)`` with a Cholesky that
    retries with jitter (counted in ``counter[0]``).
    """
    # filterpy takes 1.4 s (python -X importtime), which the numba engine needs not
    from filterpy.kalman import JulierSigmaPoints, UnscentedKalmanFilter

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


def _update(ukf, z, settings, meas, mode, c2):
    """filterpy's update, with the dropout and robust rules of the compiled engine
    (:func:`.kernels._ukf_steps`); returns (innovation, S, NIS, weight).

    A dropout (a NaN in ``z``) and a gated outlier call ``update(None)``, filterpy's
    "no measurement"; the Huber-type update passes ``R / w``. The NIS that decides is
    that of the predicted ``(x, P)`` through ``y = x[meas]``, where the unscented
    transform is exact: ``x[meas]`` and ``P[meas, meas] + R``.
    """
    if mode == 0 and not np.isnan(z).any():
        ukf.update(z)
        return ukf.y, ukf.S, float(ukf.y @ ukf.SI @ ukf.y), 1.0
    S = ukf.P[np.ix_(meas, meas)] + ukf.R
    nu = z - ukf.x[meas]
    if np.isnan(z).any():
        ukf.update(None)
        return nu, S, float("nan"), 0.0
    nis = float(nu @ np.linalg.solve(S, nu))
    w = 1.0
    if nis > c2:
        w = float(np.sqrt(c2 / nis)) if mode == 1 else 0.0
    if w == 0.0:
        ukf.update(None)
    elif w < 1.0:
        ukf.update(z, R=ukf.R / w)
    else:
        ukf.update(z)
    return nu, S, nis, w


def _run_filterpy(schedule, starts, t, u, y, x0, P0, Q, settings, meas, x_true, out, store_cov, bar, chunk):
    names = schedule.state_names
    counter = [0]
    mode, c2 = settings.robust_threshold()
    ukf = make_filterpy_ukf(schedule.models[0], x0, P0, settings, counter)
    adapt = ReferenceAdaptation(settings, ukf.Q, ukf.R, meas)
    adapt.start(ukf)
    done = 0
    for seg, model in enumerate(schedule.models):
        def fx(x, dt, u, model=model):
            return x + dt * model.rhs(x, u)

        for k in range(starts[seg], starts[seg + 1]):
            try:
                ukf.predict(fx=fx, u=u[k - 1])
                xm, Pm = ukf.x.copy(), ukf.P.copy()
                nu, S, nis, w = _update(ukf, y[k], settings, meas, mode, c2)
            except LinAlgError:
                raise _diverged(1, k, 0, t, names, settings) from None
            ukf.P = 0.5 * (ukf.P + ukf.P.T)
            adapt.step(ukf, xm, Pm, y[k], w)
            if "Qd" in out:
                out["Qd"][k - 1], out["Rd"][k - 1] = np.diag(ukf.Q), np.diag(ukf.R)
            xk, Pk = ukf.x, ukf.P
            for h in range(len(names)):
                if not np.isfinite(xk[h]):
                    raise _diverged(2, k, h, t, names, settings)
                if abs(xk[h]) > settings.divergence_bound:
                    raise _diverged(3, k, h, t, names, settings)
                if not Pk[h, h] >= 0:
                    raise _diverged(5, k, h, t, names, settings)
            out["x"][k], out["Pd"][k] = xk, np.diag(Pk)
            out["nu"][k - 1], out["S"][k - 1] = nu, S
            out["nis"][k - 1], out["w"][k - 1] = nis, w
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

