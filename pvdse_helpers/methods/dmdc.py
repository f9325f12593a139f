"""(b) Dynamic mode decomposition with control (pydmd's ``DMDc``).

DMDc fits the discrete map ``x[k+1] = A x[k] + B u[k]`` to snapshot pairs. Here:

* the snapshots are the Savitzky-Golay-smoothed states and inputs, the same
  pre-processing the sparse regression gets (``smooth=False`` gives the raw snapshots), so
  that the comparison is one of model classes; half a window is trimmed at each end;
* the control holds the inputs that vary and a row of ones (the affine term: the states
  ride on large offsets, 1500 V on the DC link);
* no rank truncation (``svd_rank=-1``): with seven or eight states and raw units the
  truncation would drop the directions of the small currents first.

The map becomes the UKF's FeatureModel through :func:`.base.discrete_to_rhs` (exact at
the data's ``dt``).
"""
from __future__ import annotations

import time

import numpy as np
from pydmd import DMDc

from ..features import FeatureSet
from ..validation import ParameterError, check, check_bool
from .base import MethodFit, check_record, discrete_to_rhs, smooth, varying_inputs


def dmdc_matrices(x, u, svd_rank=-1, svd_rank_omega=-1):
    """``A (n, n)`` and ``B (n, m)`` of pydmd's DMDc on snapshots ``x (N, n)``, control
    ``u (N, m)`` (``u[k]`` acts between ``x[k]`` and ``x[k+1]``; its last row is unused)."""
    d = DMDc(svd_rank=svd_rank, svd_rank_omega=svd_rank_omega).fit(x.T, u[:-1].T)
    A = d.basis @ d.operator.as_numpy_array @ d.basis.conj().T
    return np.real(A), np.real(d.B)


def fit_dmdc(x, u, dt, state_names, input_names, savgol_window=51, savgol_order=3,
             smooth_snapshots=True, svd_rank=-1) -> MethodFit:
    """DMD with control, as a FeatureModel for the UKF.

    Parameters
    ----------
    x, u : ndarray, shape (N, n), (N, d)
    dt : float
        Sample time [s]; the model holds at this step only.
    state_names, input_names : sequence of str
    savgol_window, savgol_order : int
        Smoothing of the snapshots (the sparse regression's).
    smooth_snapshots : bool
        Smooth (default) or use the raw snapshots.
    svd_rank : int
        pydmd's truncation of the output snapshots: -1 none, k > 0 keeps k.
    """
    x, u, dt, sn, inn = check_record(x, u, dt, state_names, input_names, min_samples=3 * savgol_window)
    smooth_snapshots = check_bool("smooth_snapshots", smooth_snapshots)
    svd_rank = check("svd_rank", svd_rank, low=-1, high=len(sn), integer=True)
    if svd_rank == 0:
        raise ParameterError("parameter 'svd_rank' must be -1 (no truncation) or in [1, n]")
    t0 = time.perf_counter()
    if smooth_snapshots:
        cut = slice(savgol_window // 2, len(x) - savgol_window // 2)
        x, u = smooth(x, savgol_window, savgol_order)[cut], smooth(u, savgol_window, savgol_order)[cut]
    keep = varying_inputs(u, inn)
    control = np.column_stack([u[:, keep], np.ones(len(u))])
    A, B = dmdc_matrices(x, control, svd_rank=svd_rank)
    features = FeatureSet.from_names(sn, inn, list(sn) + [inn[j] for j in keep] + ["1"])
    model = discrete_to_rhs(features, np.vstack([A.T, B.T]), dt)
    seconds = time.perf_counter() - t0
    rho = float(np.abs(np.linalg.eigvals(A)).max())
    return MethodFit("dmdc", model, seconds, dt, True,
                     info={"features": len(features), "spectral_radius": rho,
                           "smoothed": smooth_snapshots, "svd_rank": svd_rank})
