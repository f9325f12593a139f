"""Time windows over sampled records: the one interval convention of the package.

A window ``[t0, t1)`` is half-open: it holds the samples with ``t0 <= t < t1``, so two
adjacent windows ``[a, b)`` and ``[b, c)`` share no sample and a window of length ``T``
at step ``dt`` holds ``round(T / dt)`` samples. ``t1=None`` means "to the end of the
record", last sample included. Comparisons allow half a sample step of rounding, so that
``t0 = 20.0`` finds the sample stored as ``19.99999999``.

Examples
--------
>>> import numpy as np
>>> t = np.arange(0, 1.0001, 0.1)
>>> int(window_mask(t, 0.2, 0.5).sum())
3
>>> int(window_mask(t, 0.5).sum())
6
"""
from __future__ import annotations

import numpy as np


def _half_step(t: np.ndarray) -> float:
    return 0.5 * float(np.min(np.diff(t))) if t.size > 1 else 0.0


def window_mask(t, t0, t1=None) -> np.ndarray:
    """Boolean mask of the samples of ``t`` in ``[t0, t1)`` (``t1=None``: to the end).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, increasing [s].
    t0, t1 : float
        Window start (included) and end (excluded) [s].
    """
    t = np.asarray(t, dtype=float)
    tol = _half_step(t)
    mask = t >= t0 - tol
    if t1 is not None:
        mask &= t < t1 - tol
    return mask


def window_slice(t, t0, t1=None) -> slice:
    """The same window as a slice of the record (``t`` increasing)."""
    idx = np.flatnonzero(window_mask(t, t0, t1))
    return slice(0, 0) if idx.size == 0 else slice(int(idx[0]), int(idx[-1]) + 1)


def named_series(name, x, u, state_names, input_names) -> np.ndarray:
    """The column of state ``name`` in ``x`` or of input ``name`` in ``u`` (records with
    named states and inputs share this look-up)."""
    if name in state_names:
        return x[:, list(state_names).index(name)]
    if name in input_names:
        return u[:, list(input_names).index(name)]
    raise ValueError(f"name must be one of {list(state_names) + list(input_names)}, got {name!r}")
