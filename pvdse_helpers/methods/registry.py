"""Identify any of chapter 09's methods by its key (:data:`.names.METHODS`)."""
from __future__ import annotations

import time
from dataclasses import replace

from ..identify import IdentificationSettings
from ..validation import ParameterError
from .base import MethodFit
from .dmdc import fit_dmdc
from .edmdc import EdmdOptions, fit_edmdc
from .linear_ls import fit_linear_ls
from .names import METHODS
from .physics import fit_physics
from .physics_ls import fit_physics_ls
from .sparse import fit_sparse


def fit_method(key, system, x, u, dt, state_names, input_names, settings: IdentificationSettings,
               params=None, edmd_degree=2, edmd: EdmdOptions = EdmdOptions()) -> MethodFit:
    """Identify ``key`` on one record (``settings``: the system's identification set-up,
    whose Savitzky-Golay smoothing every method but the physics model uses; ``params``:
    the plant the physics model is told of; ``edmd_degree`` and ``edmd``: the dictionary's
    degree and the variant of :func:`.edmdc.fit_edmdc`, its regularisation and input
    products).

    The fit carries its wall time (``fit_seconds``) and the CPU time this thread spent
    on it (``cpu_seconds``, ``time.thread_time``), which a busy neighbour on the same
    core does not inflate.
    """
    if key not in METHODS:
        raise ParameterError(f"parameter 'method' must be one of {list(METHODS)}, got {key!r}")
    if not isinstance(edmd, EdmdOptions):
        raise ParameterError(f"parameter 'edmd' must be an EdmdOptions, got {type(edmd).__name__}")
    c0 = time.thread_time()
    fit = _fit(key, system, x, u, dt, state_names, input_names, settings, params, edmd_degree, edmd)
    return replace(fit, cpu_seconds=time.thread_time() - c0)


def _fit(key, system, x, u, dt, state_names, input_names, settings, params, edmd_degree, edmd):
    if key == "sparse":
        return fit_sparse(x, u, dt, state_names, input_names, settings)
    if key == "linear_ls":
        return fit_linear_ls(x, u, dt, state_names, input_names, settings)
    if key == "dmdc":
        return fit_dmdc(x, u, dt, state_names, input_names, savgol_window=settings.savgol_window,
                        savgol_order=settings.savgol_order)
    if key == "edmdc":
        return fit_edmdc(x, u, dt, state_names, input_names, degree=edmd_degree,
                         regularisation=edmd.regularisation, input_products=edmd.input_products,
                         savgol_window=settings.savgol_window, savgol_order=settings.savgol_order)
    if key == "physics_ls":
        return fit_physics_ls(system, x, u, dt, state_names, input_names, savgol_window=settings.savgol_window,
                              savgol_order=settings.savgol_order)
    return fit_physics(system, dt=dt, params=params)
