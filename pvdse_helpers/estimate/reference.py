"""The reference engine: filterpy's ``UnscentedKalmanFilter`` set up as the paper's filter."""
from __future__ import annotations

import numpy as np

from .engine import _diverged
from .settings import UKFSettings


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

