"""The compiled engine of one filter: the record in chunks of :func:`.kernels._ukf_steps`
calls, one model of the schedule after the other."""
from __future__ import annotations

import numpy as np

from .adaptive import adaptation_arrays
from .kernels import _STATUS, _ukf_steps
from .models import _compile_model
from .settings import FilterDivergedError, sigma_weights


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
    adapt, Qc, Rc, apar, abuf, asum, aint = adaptation_arrays(settings, Q, settings.R)
    Qd = out["Qd"] if adapt else np.zeros((1, 1))
    Rd = out["Rd"] if adapt else np.zeros((1, 1))
    xt = np.ascontiguousarray(x_true) if x_true is not None else np.zeros((1, n))
    nees = out["nees"] if out["nees"] is not None else np.zeros(1)
    Pst = out["P"] if store_cov else np.zeros((1, 1, 1))
    counts = np.zeros(1, dtype=np.int64)
    mode, c2 = settings.robust_threshold()
    for seg, model in enumerate(schedule.models):
        arrays = _compile_model(model)
        for k0 in range(starts[seg], starts[seg + 1], chunk):
            k1 = min(k0 + chunk, starts[seg + 1])
            status, k, idx = _ukf_steps(
                x, P, U, Y, k0, k1, settings.dt, *arrays, Qc, Rc, meas, c, wm, wcx, wcy,
                redraw, settings.jitter, settings.max_jitter_tries, settings.divergence_bound,
                xt, x_true is not None, out["x"], out["Pd"], out["nu"], out["S"], out["nis"],
                nees, Pst, store_cov, counts, mode, c2, out["w"], adapt, apar, abuf, asum, aint,
                Qd, Rd)
            if status != 0:
                raise _diverged(status, k, idx, t, schedule.state_names, settings)
            if bar is not None:
                bar.update(k1 - k0)
    return int(counts[0])


