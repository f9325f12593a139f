"""One-step and free-run (multi-step) prediction of a model on a held-out record.

Both use the filter's own transition, one Euler step ``x + dt f(x, u)``
(``pvdse_helpers/estimate/kernels.py``), so that a prediction error here is the model error the
UKF sees. A free run is sequential (one sample per step); ``FeatureSet.evaluate`` is
built for many samples at once and costs about a millisecond per call, so the free run
is a small compiled loop over the same integer-power features (numba, as the filter).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..features import FeatureModel
from ..validation import ParameterError, check

__all__ = ["one_step_error", "free_run", "free_run_error"]


@njit(cache=True)
def _free_run(x0, U, dt, powers, trig, trig_var, xi, bound, out):
    n = x0.shape[0]
    N = U.shape[0]
    L = powers.shape[0]
    nz = powers.shape[1]
    z = np.empty(nz)
    for h in range(n):
        out[0, h] = x0[h]
    for k in range(1, N):
        for h in range(n):
            z[h] = out[k - 1, h]
        for j in range(U.shape[1]):
            z[n + j] = U[k - 1, j]
        for h in range(n):
            out[k, h] = out[k - 1, h]
        for l in range(L):
            v = 1.0
            for j in range(nz):
                p = powers[l, j]
                if p != 0:
                    v *= z[j] ** p
            if trig[l] == 1:
                v *= math.sin(z[trig_var[l]])
            elif trig[l] == 2:
                v *= math.cos(z[trig_var[l]])
            for h in range(n):
                if xi[l, h] != 0.0:
                    out[k, h] += dt * v * xi[l, h]
        for h in range(n):
            if not (abs(out[k, h]) < bound):
                return k
    return N


def _check(model, x, u, dt):
    if not isinstance(model, FeatureModel):
        raise ParameterError(f"parameter 'model' must be a FeatureModel, got {type(model).__name__}")
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    n, d = len(model.state_names), len(model.input_names)
    if x.ndim != 2 or x.shape[1] != n or u.shape != (len(x), d) or len(x) < 2:
        raise ParameterError(f"parameters 'x' and 'u' must have shapes (N >= 2, {n}) and (N, {d}), "
                             f"got {x.shape} and {u.shape}")
    dt = check("dt", dt, low=0, low_open=True, high=1e-2)
    return x, u, dt


def one_step_error(model: FeatureModel, x, u, dt) -> float:
    """Mean ``||x[k+1] - (x[k] + dt f(x[k], u[k]))||`` over the record, relative to the
    mean step ``||x[k+1] - x[k]||`` (dimensionless: 1 is as bad as predicting no change).

    ``x`` are the true states of a held-out record, ``u`` its inputs.
    """
    x, u, dt = _check(model, x, u, dt)
    pred = x[:-1] + dt * model.rhs(x[:-1], u[:-1])
    step = np.linalg.norm(np.diff(x, axis=0), axis=1).mean()
    return float(np.linalg.norm(pred - x[1:], axis=1).mean() / step)


def free_run(model: FeatureModel, x0, u, dt, bound=1e6) -> np.ndarray:
    """Simulate the model alone from ``x0`` under the inputs ``u`` (N, d); rows after a
    state leaves ``[-bound, bound]`` (or becomes non-finite) are NaN."""
    x0 = np.asarray(x0, dtype=float)
    u = np.asarray(u, dtype=float)
    _check(model, np.vstack([x0, x0]), u[:2], dt)
    fs = model.features
    out = np.full((len(u), len(x0)), np.nan)
    k = _free_run(x0, np.ascontiguousarray(u), float(dt), np.ascontiguousarray(fs.powers),
                  np.ascontiguousarray(fs.trig), np.ascontiguousarray(fs.trig_var),
                  np.ascontiguousarray(model.xi), float(bound), out)
    out[k:] = np.nan
    return out


def free_run_error(model: FeatureModel, x, u, dt) -> float:
    """Time mean of ``||x - x_free|| / ||x||`` of a free run from the true ``x[0]``
    (``inf`` when the free run diverges)."""
    x, u, dt = _check(model, x, u, dt)
    xf = free_run(model, x[0], u, dt)
    if not np.all(np.isfinite(xf)):
        return math.inf
    return float(np.mean(np.linalg.norm(x - xf, axis=1) / np.linalg.norm(x, axis=1)))
