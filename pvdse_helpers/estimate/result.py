"""What a filter run returns."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class UKFResult:
    """What one filter run returns.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time [s].
    x : ndarray, shape (N, n)
        Posterior state estimates (``x[0]`` is the initial guess).
    P_diag : ndarray, shape (N, n)
        Posterior variances.
    innovation : ndarray, shape (N-1, m)
        ``y[k] - y_hat[k]`` for ``k = 1..N-1``.
    S : ndarray, shape (N-1, m, m)
        Innovation covariances.
    nis : ndarray, shape (N-1,)
        Normalised innovation squared ``nu^T S^-1 nu`` (chi-square with m dof).
    nees : ndarray or None, shape (N,)
        Normalised estimation error squared (chi-square with n dof), when the truth
        was given.
    P : ndarray or None, shape (N, n, n)
        Full posterior covariances when ``store_cov=True``.
    jitter_count : int
        Cholesky factorisations that needed jitter.
    engine, variant : str
    state_names, measured : tuple of str
    switch_steps : list of int
        First transition of each model of the schedule.
    elapsed_s : float
        Wall time of the filter loop [s] (numba compile excluded when warmed up); for a
        filter of a batch, its share of the batch's wall time (by steps).
    health : Health or None
        The verdict from the NIS (:mod:`pvdse_helpers.estimate.health`).
    weight : ndarray or None, shape (N-1,)
        Weight of each update: 1 a full update, 0 none (a dropout, or an outlier the
        gate rejected), in between the Huber-type update's ``w``.
    Q_diag, R_diag : ndarray or None, shapes (N-1, n) and (N-1, m)
        With adaptive noise statistics (``UKFSettings.adapt``): the diagonals of the
        filter's Q and R after each step.
    P_end : ndarray or None, shape (n, n)
        The full posterior covariance at the last sample (:func:`run_ukf_batch`), to
        continue the filter from there in another call (a model switch).
    kept : dict or None
        ``{k: (x, P)}``: the posterior at the samples :func:`run_ukf_batch` was asked to
        ``keep``, to start another filter there (a model switch at ``t[k]``).
    """

    t: np.ndarray
    x: np.ndarray
    P_diag: np.ndarray
    innovation: np.ndarray
    S: np.ndarray
    nis: np.ndarray
    nees: object
    P: object
    jitter_count: int
    engine: str
    variant: str
    state_names: tuple
    measured: tuple
    switch_steps: list
    elapsed_s: float
    health: object = None
    weight: object = None
    Q_diag: object = None
    R_diag: object = None
    P_end: object = None
    kept: object = None

    @property
    def steps_per_s(self) -> float:
        return (len(self.t) - 1) / max(self.elapsed_s, 1e-12)

    def frame(self):
        """Estimates as a pandas DataFrame indexed by time."""
        # pandas takes about 0.5 s (python -X importtime); the numba warm-up process loads it not
        import pandas as pd

        return pd.DataFrame(self.x, index=pd.Index(self.t, name="t [s]"), columns=list(self.state_names))

