"""(c) A least-squares linear state-space model ``xdot = A x + B u + c``.

The same pipeline as the sparse regression (Savitzky-Golay derivative, pysindy, in
``pvdse_helpers/identify/``) with the linear library and no threshold: the model is the
least-squares solution before Algorithm 1's threshold (``IdentifiedModel.xi_lstsq``), so
the two methods differ only in the library and the sparsity. The affine term ``c`` is
carried by a constant input where the record has one (``w0`` on the PV plants:
identify() keeps a never-varying input as a linear term, which is then the constant);
otherwise a constant column is added for the fit and becomes the feature ``1``.
"""
from __future__ import annotations

import time

import numpy as np

from ..features import FeatureModel
from ..features import FeatureSet
from ..identify import IdentificationSettings, constant_columns
from ..validation import ParameterError
from .base import MethodFit, check_record


def fit_linear_ls(x, u, dt, state_names, input_names, settings: IdentificationSettings) -> MethodFit:
    """Least squares of the smoothed derivative on ``[x, u]``.

    Parameters
    ----------
    x, u : ndarray, shape (N, n), (N, d)
    dt : float
    state_names, input_names : sequence of str
    settings : IdentificationSettings
        Only its Savitzky-Golay window and order are used.
    """
    if not isinstance(settings, IdentificationSettings):
        raise ParameterError(f"parameter 'settings' must be an IdentificationSettings, got {type(settings).__name__}")
    x, u, dt, sn, inn = check_record(x, u, dt, state_names, input_names, min_samples=3 * settings.savgol_window)
    t0 = time.perf_counter()
    add_one = not constant_columns(u, inn)
    one = "_one"
    if add_one:
        u, inn_fit = np.column_stack([u, np.ones(len(u))]), inn + (one,)
    else:
        inn_fit = inn
    # xi_lstsq is the least squares before any selection: the selection's setting (here
    # Algorithm 1 at gamma 1, the cheapest) does not act on it
    fit = settings.with_(library="linear").algorithm1(1.0).identify(
        x, u, dt, sn, inn_fit, compute_cond=False)
    if add_one:
        names = ["1" if f == one else f for f in fit.features.names]
        model = FeatureModel(FeatureSet.from_names(sn, inn, names), fit.xi_lstsq)
    else:
        model = FeatureModel(fit.features, fit.xi_lstsq)
    seconds = time.perf_counter() - t0
    return MethodFit("linear_ls", model, seconds, dt, False, info={"features": len(fit.features)})
