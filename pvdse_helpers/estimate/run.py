"""The entry point :func:`run_ukf`: validation of the input, then one of the two engines."""
from __future__ import annotations

import time

import numpy as np
from tqdm.auto import tqdm

from ..validation import ParameterError, check, check_finite
from .engine import _run_numba
from .health import health_of
from .models import ModelSchedule
from .reference import _run_filterpy
from .result import UKFResult
from .settings import ENGINES, UKFSettings, _as_cov


def _validate(schedule, t, u, y, x0, P0, settings, engine, x_true):
    check("engine", engine, choices=ENGINES)
    if engine == "filterpy" and settings.variant != "julier":
        raise ParameterError("parameter 'variant' = 'paper' runs on engine 'numba' only "
                             "(filterpy's unscented transform is the 'julier' variant)")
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
    check_finite("u", u)
    check_finite("y", y, nan_ok=True)
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise ParameterError(f"parameter 'x0' must be {n} finite numbers for states {list(names)}, got shape {x0.shape}")
    P0 = _as_cov("P0", P0, n, definite=True)
    Q = settings.q_matrix(n)
    if x_true is not None:
        x_true = np.asarray(x_true, dtype=float)
        if x_true.shape != (N, n):
            raise ParameterError(f"parameter 'x_true' must have shape ({N}, {n}), got {x_true.shape}")
        check_finite("x_true", x_true)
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
        Measurements of ``settings.measured`` (``y[0]`` is not used). A row with a NaN
        is a dropout: the filter predicts through it without an update.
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
        With its health verdict (:func:`pvdse_helpers.estimate.health.health_of`): a
        :class:`FilterHealthWarning` names the time spans where the NIS left its band.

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
               S=np.empty((N - 1, m, m)), nis=np.empty(N - 1), w=np.empty(N - 1),
               nees=np.empty(N) if x_true is not None else None,
               P=np.empty((N, n, n)) if store_cov else None)
    if settings.adapt != "none":
        out["Qd"], out["Rd"] = np.empty((N - 1, n)), np.empty((N - 1, m))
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
        bar = tqdm(total=N - 1, desc=f"UKF ({engine})", unit="step", mininterval=0.5)
    t_start = time.perf_counter()
    try:
        jitter_count = run(schedule, starts, t, u, y, x0, P0, Q, settings, meas, x_true, out,
                           store_cov, bar, int(chunk))
    finally:
        if bar is not None:
            bar.close()
    elapsed = time.perf_counter() - t_start
    res = UKFResult(t, out["x"], out["Pd"], out["nu"], out["S"], out["nis"], out["nees"],
                    out["P"], jitter_count, engine, settings.variant, names,
                    settings.measured, starts[:-1], elapsed, weight=out["w"],
                    Q_diag=out.get("Qd"), R_diag=out.get("Rd"))
    res.health = health_of(res)
    return res
