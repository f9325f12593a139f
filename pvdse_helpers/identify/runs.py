"""Identification runs with one :class:`~.settings.IdentificationSettings`:
:func:`identify_system` simulates an excited record of a plant, adds the sensor noise and
identifies it; :func:`gamma_sweep` and :func:`conditioning_table` repeat
:func:`~.fit.identify` over gammas and libraries."""
from __future__ import annotations

import warnings

import pandas as pd
from tqdm import tqdm

from .. import simulate as sim
from ..knobs import catalogue as C
from ..systems import get_system
from ..validation import ParameterError, check
from .compare import compare_summary
from .fit import condition_number
from .settings import ESTIMATION_DEFAULTS, IdentificationSettings


def identify_system(system, settings=None, seed=0, params=None, dt=1e-4, progress=False):
    """Simulate an excited identification record, add the sensor noise, identify.

    Parameters
    ----------
    system : {"single_stage", "two_stage"}
    settings : IdentificationSettings, optional
        Default ``ESTIMATION_DEFAULTS[system]``.
    seed : int
        Seed of the excitation (:meth:`IdentificationSettings.excitation_for`) and of
        the sensor noise (:meth:`IdentificationSettings.add_noise`).
    params : PVParams, optional
        The plant (default: the paper's).
    dt : float
        Sample time [s], in the range of the knob ``dt``.
    progress : bool
        tqdm bar of the simulation.

    Returns
    -------
    fit : IdentifiedModel
    run : pvdse_helpers.simulate.SimResult
        The true (noise-free) record.
    """
    check("system", system, choices=tuple(ESTIMATION_DEFAULTS))
    s = ESTIMATION_DEFAULTS[system] if settings is None else settings
    if not isinstance(s, IdentificationSettings):
        raise ParameterError(f"parameter 'settings' must be an IdentificationSettings, got {type(s).__name__}")
    seed = C.SEED.check(seed)
    dt = C.DT.check(dt)
    run = sim.identification_run(system, params=params, window=s.ident_window, settle=s.settle,
                                 seed=seed, dt=dt, excitation=s.excitation_for(seed),
                                 progress=progress)
    S = get_system(system)
    fit = s.identify(s.add_noise(run.x, seed), run.u, run.dt, S.states, S.inputs)
    return fit, run


def gamma_sweep(x, u, dt, state_names, input_names, gammas, settings, reference=None,
                derivative="savgol", xdot=None, progress=True):
    """Support size and coefficient error of Algorithm 1 over several gammas.

    Parameters
    ----------
    x, u, dt, state_names, input_names
        As for :func:`identify`.
    gammas : sequence of float
        Values of gamma, each in the range of the knob ``gamma`` (the knob ``gammas``).
    settings : IdentificationSettings
        Library, Algorithm 1's variant and the smoothing (``selection="gamma"``; its
        gamma is replaced by each of ``gammas``).
    reference : FeatureModel, optional
        The true model; adds the counts of matching, missing and spurious entries and
        the largest relative error of the kept true entries.
    derivative, xdot
        As for :func:`identify`.
    progress : bool
        Show a tqdm bar.

    Returns
    -------
    pandas.DataFrame, dict
        One row per gamma; and the IdentifiedModel of each gamma.
    """
    settings = _gamma_settings(settings)
    gammas = C.GAMMAS.check(gammas)
    rows, fits = [], {}
    for g in tqdm(gammas, desc="gamma sweep", disable=not progress):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            fit = settings.with_(gamma=g).identify(x, u, dt, state_names, input_names,
                                                   derivative=derivative, xdot=xdot)
        fits[g] = fit
        row = dict(gamma=g, support=int(fit.support.sum()))
        if reference is not None:
            c = compare_summary(fit.model, reference)
            c["max_rel_error_kept"] = c.pop("max_rel_error")
            row.update(c)
        rows.append(row)
    return pd.DataFrame(rows), fits


def _gamma_settings(settings):
    if not isinstance(settings, IdentificationSettings):
        raise ParameterError(f"parameter 'settings' must be an IdentificationSettings, got {type(settings).__name__}")
    if settings.selection != "gamma":
        raise ParameterError("parameter 'settings' must have selection='gamma' (a sweep over gamma "
                             f"is Algorithm 1's), got selection={settings.selection!r}")
    return settings


def conditioning_table(x, u, dt, state_names, input_names, libraries, settings, progress=True):
    """cond(Theta) of each library, raw and conditioned, on the same data.

    Parameters
    ----------
    x, u, dt, state_names, input_names
        As for :func:`identify`.
    libraries : sequence of str
        Names of :data:`LIBRARIES`.
    settings : IdentificationSettings
        The selection rule and the smoothing (its library is replaced by each of
        ``libraries``).
    progress : bool

    Returns
    -------
    pandas.DataFrame
        library, features, cond of the raw library matrix, cond with unit-norm columns,
        cond of the centred and scaled library matrix.
    """
    if not isinstance(settings, IdentificationSettings):
        raise ParameterError(f"parameter 'settings' must be an IdentificationSettings, got {type(settings).__name__}")
    rows = []
    for lib in tqdm(list(libraries), desc="conditioning", disable=not progress):
        s = settings.with_(library=lib)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            raw = s.identify(x, u, dt, state_names, input_names)
            cen = s.identify(x, u, dt, state_names, input_names, conditioned=True)
        theta = raw.features.evaluate(raw.x, raw.u)
        rows.append(dict(library=lib, features=len(raw.features), cond_raw=raw.cond,
                         cond_unit_columns=condition_number(theta, scaled=True),
                         cond_centred=cen.cond))
    return pd.DataFrame(rows)
