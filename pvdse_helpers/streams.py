"""How measurements reach the filter: the measurement streams, one named choice.

The paper (Section V-A) simulates at ``dt = 1e-4`` s, says PMUs report every 0.01 s, and
that their samples are linearly interpolated to ``dt``. That sentence admits several
designs, and the book's results depend on which one runs, so every filter chapter takes
the stream as a parameter (``stream``) and shows its headline figures on each:

``every_step``
    A noisy measurement at every filter step (``dt``); causal.
``pmu_interpolated``
    The paper's wording: PMU samples every ``period`` s, linearly interpolated to ``dt``
    (:func:`pvdse_helpers.simulate.pmu_resample`). **Not causal**: the value between two
    PMU instants needs the next one, a look-ahead of one period (10 ms at the paper's
    period) that a real-time filter cannot have. The interpolated values are also not
    independent samples of variance ``R``: the noise is correlated from step to step, and
    the interpolation misses every dynamic between two frames (the LCL resonance driven
    by process noise), an error the sensor's ``R`` does not describe (:func:`stream_R`).
``pmu_causal``
    The design a real-time filter can run: predict every ``dt``, update only at the PMU
    instants. Rows between PMU instants are NaN, which every engine (filterpy, the
    compiled filter, the batch) reads as "no measurement": predict without an update.
``pmu_hold``
    PMU samples held until the next one (zero-order hold), an update every step; causal.

The PMU instants are ``t[0] + j * period`` (``j = 0, 1, ...``), each taken at the
nearest sample of the grid.

Examples
--------
>>> import numpy as np
>>> t = np.arange(6) * 0.1
>>> y = np.arange(6.0)[:, None]
>>> measurement_stream(t, y, "pmu_causal", period=0.2)[:, 0]
array([ 0., nan,  2., nan,  4., nan])
>>> measurement_stream(t, y, "pmu_hold", period=0.2)[:, 0]
array([0., 0., 2., 2., 4., 4.])
>>> look_ahead("pmu_interpolated", 0.01), look_ahead("pmu_causal", 0.01)
(0.01, 0.0)
"""
from __future__ import annotations

import numpy as np

from .knobs.catalogue import R_MODEL as _R_MODEL, R_VAR as _R_VAR, STREAM as _STREAM
from .simulate import pmu_resample
from .validation import ParameterError, check

#: The measurement streams, in the order the chapters' tables show them (the knob
#: ``stream`` declares them, once).
STREAMS = _STREAM.choices

#: The paper's stated set-up (Section V-A): PMU samples linearly interpolated to dt.
PAPER_STREAM = _STREAM.paper

#: Whether a filter on the stream uses only samples up to its own time.
CAUSAL = {"every_step": True, "pmu_interpolated": False, "pmu_causal": True, "pmu_hold": True}

#: Each stream in words, for tables and prose.
STREAM_WORDS = {
    "every_step": "every step",
    "pmu_interpolated": "PMU, interpolated (non-causal)",
    "pmu_causal": "PMU, update at PMU instants",
    "pmu_hold": "PMU, last sample held",
}

#: How the filter's measurement covariance is set: ``"sensor"``, the sensor noise alone
#: (``R_var I``, the paper's R); ``"sensor+stream"``, plus the variance of the stream's own
#: error measured on the noise-free record (:func:`stream_R`).
R_MODELS = _R_MODEL.choices


def check_stream(stream):
    """The stream name, validated (a ParameterError naming the allowed values)."""
    return _STREAM.check(stream)


def look_ahead(stream, period=0.01) -> float:
    """How far ahead of the filter's time the stream reads [s]: one PMU period for the
    interpolated stream, 0 for the causal ones."""
    check_stream(stream)
    return float(period) if stream == "pmu_interpolated" else 0.0


def pmu_indices(t, period=0.01) -> np.ndarray:
    """Indices of the PMU instants ``t[0] + j * period`` on the grid ``t`` (nearest sample)."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2:
        raise ParameterError(f"parameter 't' must be a 1-d time grid with at least 2 points, got shape {t.shape}")
    dt = float(t[1] - t[0])
    check("period", period, low=dt * (1 - 1e-9), high=float(t[-1] - t[0]) + dt)
    t_pmu = np.arange(t[0], t[-1] + 0.5 * dt, period)
    return np.unique(np.clip(np.round((t_pmu - t[0]) / dt).astype(int), 0, len(t) - 1))


def measurement_stream(t, y, stream, period=0.01) -> np.ndarray:
    """The measurements ``y`` (one row per sample of ``t``) as the filter receives them.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Uniform sample times [s] (the filter's grid).
    y : ndarray, shape (N,) or (N, m)
        Noisy measurements at every sample.
    stream : str
        One of :data:`STREAMS`.
    period : float
        PMU reporting period [s] (the paper: 0.01), at least the sample step.

    Returns
    -------
    ndarray, same shape as ``y``
        ``pmu_causal``: NaN between PMU instants (no update there).
    """
    check_stream(stream)
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.shape[:1] != t.shape:
        raise ParameterError(f"parameters 't' and 'y' must have the same length along axis 0, "
                             f"got {t.shape} and {y.shape}")
    if stream == "every_step":
        return y.copy()
    if stream == "pmu_interpolated":
        return pmu_resample(t, y, period=period, method="linear")
    if stream == "pmu_hold":
        return pmu_resample(t, y, period=period, method="hold")
    out = np.full_like(y, np.nan)
    idx = pmu_indices(t, period)
    out[idx] = y[idx]
    return out


def stream_error_variance(t, y_true, stream, period=0.01) -> np.ndarray:
    """Per channel, the variance of the stream's own error on noise-free measurements:
    ``var(stream(y_true) - y_true)`` over the samples the filter uses [units^2].

    Zero for ``every_step`` and ``pmu_causal`` (the filter sees the samples themselves);
    for ``pmu_interpolated`` and ``pmu_hold`` it is what the interpolation or the hold
    misses between PMU instants. Measured on the truth, which a real filter does not
    have: it tells what ``R`` the stream would need, not a way to run without the truth.
    """
    y_true = np.asarray(y_true, dtype=float)
    y2 = y_true.reshape(len(y_true), -1)
    s = measurement_stream(t, y2, stream, period)
    err = s[1:] - y2[1:]                        # y[0] is never used by the filter
    err = err[np.all(np.isfinite(err), axis=1)]
    return err.var(axis=0) if len(err) else np.zeros(y2.shape[1])


def stream_R(R_var, t, y_true, stream, period=0.01, model="sensor") -> np.ndarray:
    """The filter's measurement covariance for a stream [units^2], shape (m, m).

    ``model="sensor"``: ``R_var I`` (the paper's R, the sensor noise alone);
    ``"sensor+stream"``: ``diag(R_var + stream_error_variance(...))``.
    """
    _R_MODEL.check(model)
    _R_VAR.check(R_var)
    m = np.asarray(y_true).reshape(len(y_true), -1).shape[1]
    extra = stream_error_variance(t, y_true, stream, period) if model == "sensor+stream" else 0.0
    return np.diag(np.full(m, float(R_var)) + extra)


__all__ = ["STREAMS", "PAPER_STREAM", "CAUSAL", "STREAM_WORDS", "R_MODELS", "check_stream",
           "look_ahead", "pmu_indices", "measurement_stream", "stream_error_variance", "stream_R"]
