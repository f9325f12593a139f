"""(a) The book's sparse regression: Algorithm 1 on pysindy (``pvdse_helpers/identify/``),
with the estimation chapters' set-up (library, gamma, Savitzky-Golay derivative)."""
from __future__ import annotations

import time

from ..identify import IdentificationSettings
from ..validation import ParameterError
from .base import MethodFit, check_record


def fit_sparse(x, u, dt, state_names, input_names, settings: IdentificationSettings) -> MethodFit:
    """Identify ``xdot = theta(x, u) @ Xi`` with the book's Algorithm 1.

    Parameters
    ----------
    x, u : ndarray, shape (N, n), (N, d)
        Measured states and known inputs of one identification record.
    dt : float
        Sample time [s].
    state_names, input_names : sequence of str
    settings : IdentificationSettings
        Library, gamma, variant and smoothing (``ESTIMATION_DEFAULTS[system]``).
    """
    if not isinstance(settings, IdentificationSettings):
        raise ParameterError(f"parameter 'settings' must be an IdentificationSettings, got {type(settings).__name__}")
    x, u, dt, sn, inn = check_record(x, u, dt, state_names, input_names, min_samples=3 * settings.savgol_window)
    t0 = time.perf_counter()
    fit = settings.identify(x, u, dt, sn, inn, compute_cond=False)
    seconds = time.perf_counter() - t0
    return MethodFit("sparse", fit.model, seconds, dt, False,
                     info={"library": settings.library, "gamma": settings.gamma,
                           "features": len(fit.features)})
