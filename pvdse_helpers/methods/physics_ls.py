"""(f) Least-squares parameter identification: the physics model's structure, its
coefficients re-fitted by linear least squares.

The paper's Table I row *Least Squared Parameter Identification* fits the parameters of a
known physical model to data. Here the structure is the plant's (the features and the
pattern of nonzero coefficients of ``true_model``, ``pvdse_helpers/systems/``: which
resistance, inductance and capacitance enters which equation), and every nonzero
coefficient (``-(R + Rg)/L``, ``1/L``, ``1/Cf``, ``-3/(2 Cdc)``, ...) is re-fitted, equation
by equation, by ordinary least squares of the smoothed derivative on those features
alone: the same Savitzky-Golay derivative as the sparse regression
(pysindy's ``SmoothedFiniteDifference``, half a window trimmed at each end). Nothing is
selected and no coefficient outside the structure can appear; the coefficients are linear
in the features, so the fit is one least squares per equation (a fit of the few physical
parameters themselves, ``R``, ``L``, ``Rg``, would tie several coefficients together and
need a nonlinear fit; the coefficients are what the filter uses).
"""
from __future__ import annotations

import time

import numpy as np
from scipy.signal import savgol_filter

from ..features import FeatureModel
from ..systems import PVParams, get_system
from ..validation import ParameterError
from .base import MethodFit, check_record

__all__ = ["fit_physics_ls", "structure_derivative"]


def structure_derivative(x, u, dt, savgol_window=51, savgol_order=3):
    """``(x_smooth, u_smooth, xdot)`` of a record, as the sparse regression computes them
    (pysindy's smoothed finite difference; scipy's filter on the inputs; half a window
    trimmed at each end)."""
    # pysindy takes 2.9 s (python -X importtime): only the chapters that use it load it (issue 29)
    import pysindy as ps

    t = np.arange(len(x)) * dt
    diff = ps.SmoothedFiniteDifference(smoother_kws={"window_length": savgol_window,
                                                     "polyorder": savgol_order})
    xd = np.asarray(diff(x, t))
    xs = np.asarray(diff.smoothed_x_)
    us = savgol_filter(u, savgol_window, savgol_order, axis=0)
    const = np.ptp(u, axis=0) <= 1e-12 * np.maximum(np.abs(u).max(axis=0), 1e-300)
    us[:, const] = u[:, const]                # a constant input stays exactly constant
    sl = slice(savgol_window // 2, len(x) - savgol_window // 2)
    return xs[sl], us[sl], xd[sl]


def fit_physics_ls(system, x, u, dt, state_names, input_names, savgol_window=51, savgol_order=3,
                   params: PVParams | None = None) -> MethodFit:
    """The physics structure of ``system`` with its coefficients fitted by least squares.

    Parameters
    ----------
    system : str
        ``"single_stage"`` or ``"two_stage"``: whose structure.
    x, u : ndarray, shape (N, n), (N, d)
        Measured states and known inputs of the record.
    dt : float
        Sample time [s].
    state_names, input_names : sequence of str
        Must be the system's.
    savgol_window, savgol_order : int
        The smoothing of the derivative (the sparse regression's).
    params : PVParams, optional
        Only the structure is read from it (the nonzero pattern); default the paper's.

    Returns
    -------
    MethodFit
        ``info["structure_terms"]``: the number of coefficients fitted.
    """
    S = get_system(system)
    x, u, dt, sn, inn = check_record(x, u, dt, state_names, input_names, min_samples=3 * savgol_window)
    if sn != tuple(S.states) or inn != tuple(S.inputs):
        raise ParameterError(f"parameters 'state_names' and 'input_names' must be the {system} "
                             f"plant's {list(S.states)} and {list(S.inputs)}")
    t0 = time.perf_counter()
    ref = S.true_model(params or PVParams())
    xs, us, xd = structure_derivative(x, u, dt, savgol_window, savgol_order)
    theta = ref.features.evaluate(xs, us)
    xi = np.zeros_like(ref.xi)
    for h in range(len(sn)):
        rows = np.flatnonzero(ref.xi[:, h])
        if rows.size:
            xi[rows, h] = np.linalg.lstsq(theta[:, rows], xd[:, h], rcond=None)[0]
    model = FeatureModel(ref.features, xi)
    seconds = time.perf_counter() - t0
    return MethodFit("physics_ls", model, seconds, dt, False,
                     info={"features": len(ref.features), "structure_terms": int(np.count_nonzero(ref.xi))})
