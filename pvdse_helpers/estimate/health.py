"""A filter's health verdict from its own innovations (no truth needed).

A consistent filter's normalised innovation squared (NIS) ``nu^T S^-1 nu`` is
chi-square with ``m`` degrees of freedom at every step. The verdict averages the NIS
over non-overlapping windows of ``window_s`` seconds and compares every window's mean
with its chi-square band:

* successive NIS values are correlated (measurements held between PMU samples, slow
  model errors), so a window of ``W`` steps counts as ``W / tau`` independent ones,
  ``tau`` the integrated autocorrelation time of the record's NIS (Geyer's initial
  positive sequence, :func:`integrated_autocorrelation_time`), at most ``W / 4`` so
  that a window always carries four independent samples' worth of evidence;
* the window mean of a consistent filter is then ``chi2(m W / tau) / (W / tau)``;
* every window is tested at the level ``false_alarm / n_windows`` (two-sided,
  Bonferroni), so a consistent filter's whole record is flagged with probability at
  most ``false_alarm`` (1 % by default);
* a window outside its band is flagged only when its mean is also more than ``ratio``
  (1.5, chosen here) times above ``m``, or below ``m / ratio``: long records resolve
  a Q or R misjudged by a few per cent, which makes a filter slightly over- or
  under-confident but not unhealthy (the seven microgrid filters' mean NIS is 2.8 for
  3 measurements, their Q identified from data).

Windows outside their band are merged into time spans and named in a
:class:`FilterHealthWarning`. Gaps in the measurements (dropouts, NaN samples that
the filter predicts through) longer than ``max_gap_s`` also make the verdict fail.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> h = nis_health(rng.chisquare(3, 20000), 3, dt=1e-4, warn=False)
>>> h.ok
True
>>> h = nis_health(10 * rng.chisquare(3, 20000), 3, dt=1e-4, warn=False)
>>> h.ok, h.flagged[0]
(False, (0.0, 2.0))
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.signal import correlate

from ..validation import check

WINDOW_S = 0.05
FALSE_ALARM = 0.01
MAX_GAP_S = 1.0
RATIO = 1.5


class FilterHealthWarning(UserWarning):
    """A filter's NIS left its chi-square band, or its measurements had a long gap."""


@dataclass(frozen=True)
class Health:
    """The health verdict of one filter run.

    Attributes
    ----------
    ok : bool
        True when no window's mean NIS left its band and no gap exceeded ``max_gap_s``.
    flagged : tuple of (float, float)
        Time spans [s] (start of the first, end of the last window) where the window
        mean NIS left its band.
    window_s : float
        Window length [s].
    tau : float
        Integrated autocorrelation time of the NIS [steps] used for the band.
    low, high : float
        Band of a window's mean NIS.
    false_alarm : float
        Probability that a consistent filter's record is flagged (at most).
    window_mean : ndarray
        Mean NIS of every window.
    gaps : tuple of (float, float)
        Measurement gaps [s] longer than ``max_gap_s``.
    longest_gap_s : float
        Longest run of missing measurements [s] (0 when none is missing).
    message : str
        What was found, in words.
    """

    ok: bool
    flagged: tuple
    window_s: float
    tau: float
    low: float
    high: float
    false_alarm: float
    window_mean: np.ndarray
    gaps: tuple = ()
    longest_gap_s: float = 0.0
    message: str = ""


def integrated_autocorrelation_time(v) -> float:
    """Integrated autocorrelation time [steps] of a stationary sequence.

    ``1 + 2 sum_k rho_k`` up to the first non-positive lag (Geyer's initial positive
    sequence), the autocorrelation from an FFT. Written here because no library of the
    environment offers it (statsmodels and arviz are not installed).
    """
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) < 4 or np.ptp(v) == 0:
        return 1.0
    v = v - v.mean()
    n = len(v)
    ac = correlate(v, v, mode="full", method="fft")[n - 1:]
    rho = ac / ac[0]
    k = int(np.argmax(rho[1:] <= 0)) + 1 if np.any(rho[1:] <= 0) else n
    return max(1.0, float(1.0 + 2.0 * rho[1:k].sum()))


def _spans(mask, t0, t1):
    """Runs of True in ``mask`` as (start, end) times of the runs' first and last items."""
    out = []
    i, n = 0, len(mask)
    while i < n:
        if mask[i]:
            j = i
            while j + 1 < n and mask[j + 1]:
                j += 1
            out.append((float(t0[i]), float(t1[j])))
            i = j + 1
        else:
            i += 1
    return tuple(out)


def _span_text(spans, most=4):
    """The first ``most`` spans in words, then how many more and their total length."""
    text = ", ".join(f"{round(a, 3):g}-{round(b, 3):g} s" for a, b in spans[:most])   # to the ms
    if len(spans) > most:
        rest = sum(b - a for a, b in spans[most:])
        text += f" and {len(spans) - most} more spans ({rest:.4g} s)"
    return text


def nis_health(nis, dof, dt, *, t0=0.0, window_s=WINDOW_S, false_alarm=FALSE_ALARM,
               missing=None, max_gap_s=MAX_GAP_S, warn=True, label="filter", tau=None,
               ratio=RATIO) -> Health:
    """The verdict on a NIS sequence (see the module docstring for the rule).

    Parameters
    ----------
    nis : ndarray, shape (K,)
        NIS of steps ``1..K``; NaN where no measurement was used.
    dof : int
        Measurements per step (the chi-square's degrees of freedom).
    dt : float
        Step [s].
    t0 : float
        Time [s] of step 0 (the initial estimate).
    window_s : float
        Window [s], in (0, 1e4].
    false_alarm : float
        Record-level false-alarm probability, in (0, 0.5].
    missing : ndarray of bool, shape (K,), optional
        Steps without a measurement (default: where ``nis`` is NaN).
    max_gap_s : float
        Longest acceptable run of missing measurements [s].
    warn : bool
        Emit a :class:`FilterHealthWarning` when the verdict fails.
    label : str
        The filter's name in the warning.
    tau : float, optional
        The NIS's integrated autocorrelation time [steps], >= 1, when known; default:
        estimated from ``nis``.
    ratio : float
        A window is flagged only when its mean NIS is also more than ``ratio`` times
        above, or below ``1 / ratio`` times, ``dof``; >= 1 (1: the band alone).
    """
    check("window_s", window_s, low=0, low_open=True, high=1e4)
    check("false_alarm", false_alarm, low=0, low_open=True, high=0.5)
    check("max_gap_s", max_gap_s, low=0)
    dof = check("dof", dof, low=1, integer=True)
    nis = np.asarray(nis, dtype=float)
    K = len(nis)
    missing = ~np.isfinite(nis) if missing is None else np.asarray(missing, dtype=bool)
    tk = t0 + dt * np.arange(1, K + 1)                  # time of each NIS value
    W = max(1, min(K, int(round(window_s / dt))))
    nw = max(1, K // W)
    edges = [i * W for i in range(nw)] + [K]           # the last window takes the remainder
    tau = integrated_autocorrelation_time(nis) if tau is None else check("tau", tau, low=1)
    tau = min(tau, max(1.0, W / 4))
    a_w = false_alarm / nw
    # every window's count and mean of its finite values at once (reduceat over the edges)
    finite = np.isfinite(nis)
    counts = np.add.reduceat(finite, edges[:-1]).astype(float)
    used = counts > 0
    sums = np.add.reduceat(np.where(finite, nis, 0.0), edges[:-1])
    means = np.full(nw, np.nan)
    means[used] = sums[used] / counts[used]
    lows, highs = np.full(nw, np.nan), np.full(nw, np.nan)
    # every window's band in one call of the chi-square quantile (one per window costs
    # more than the filter for long records)
    n_eff = np.maximum(1.0, counts[used] / tau)
    lows[used] = stats.chi2.ppf(0.5 * a_w, dof * n_eff) / n_eff
    highs[used] = stats.chi2.ppf(1 - 0.5 * a_w, dof * n_eff) / n_eff
    # outside the band, and off by more than the factor `ratio` from dof: a filter whose
    # innovation covariance is misjudged by less is miscalibrated (the chapters' NEES/NIS
    # tables measure that), not unhealthy; the AND keeps the false-alarm rate below the
    # band's
    ratio = check("ratio", ratio, low=1)
    out = used & (((means < lows) & (means < dof / ratio)) | ((means > highs) & (means > dof * ratio)))
    starts = np.array([tk[e] - dt for e in edges[:-1]])
    ends = np.array([tk[e - 1] for e in edges[1:]])
    flagged = _spans(out, starts, ends)
    # gaps: runs of missing measurements
    gaps_all = _spans(missing, tk - dt, tk) if missing.any() else ()
    longest = max((b - a for a, b in gaps_all), default=0.0)
    gaps = tuple(g for g in gaps_all if g[1] - g[0] > max_gap_s * (1 + 1e-9))
    lo_f, hi_f = (float(lows[used].min()), float(highs[used].max())) if used.any() else (np.nan, np.nan)
    parts = []
    if flagged:
        spans = _span_text(flagged)
        parts.append(f"the {window_s:g} s mean NIS left its chi-square band [{lo_f:.3g}, {hi_f:.3g}] "
                     f"and [{dof / ratio:.3g}, {dof * ratio:.3g}] ({dof} dof, tau = {tau:.3g} steps, "
                     f"record false-alarm rate {false_alarm:g}) in {spans}")
    if gaps:
        spans = _span_text(gaps)
        parts.append(f"measurements missing for longer than {max_gap_s:g} s in {spans}")
    ok = not parts
    message = "consistent: every window's mean NIS inside its band" if ok else "; ".join(parts)
    if warn and not ok:
        warnings.warn(f"{label}: {message}", FilterHealthWarning, stacklevel=3)
    return Health(ok, flagged, float(window_s), float(tau), lo_f, hi_f, float(false_alarm), means,
                  gaps, float(longest), message)


def health_of(result, *, warn=True, window_s=WINDOW_S, false_alarm=FALSE_ALARM, missing=None,
              max_gap_s=MAX_GAP_S, tau=None, ratio=RATIO) -> Health:
    """:func:`nis_health` of a :class:`pvdse_helpers.estimate.UKFResult`: its NIS, its
    measured channels as the degrees of freedom, its step and start time, its engine in
    the warning's label; the other keywords are :func:`nis_health`'s, with its defaults
    and ranges."""
    dt = float(result.t[1] - result.t[0])
    return nis_health(result.nis, len(result.measured), dt, t0=float(result.t[0]), window_s=window_s,
                      false_alarm=false_alarm, missing=missing, max_gap_s=max_gap_s, warn=warn,
                      label=f"UKF ({result.engine})", tau=tau, ratio=ratio)
