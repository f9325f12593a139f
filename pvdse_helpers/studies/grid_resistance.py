"""Chapter 07, the grid-resistance change (the paper's Section V-D).

:func:`grid_resistance_case`: ``Rg`` steps at ``t_step``; a physics UKF that keeps the
stale ``Rg``, a physics UKF told of the change (the paper's augmented input ``[u, Rg]``,
Assumption 1), and the data-driven UKF that collects data in
``[t_step, t_step + window)``, re-identifies, and continues with the new model.
:func:`reidentification_study` shows what the re-identification needs.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import estimate as est
from .. import identify as idf
from .. import metrics
from .. import simulate as sim
from ..systems import PVParams, get_system
from ..timeseries import window_mask
from ..validation import ParameterError, check, check_list
from .common import (ERROR_USED, CaseSettings, _filter_errors, check_systems,
                     estimation_record, identify_record, missing_true_terms, run_filter)


def window_errors(t, x, estimates: dict, windows: dict):
    """Every named error of every estimate over every time window.

    Parameters
    ----------
    t : ndarray, shape (N,)
    x : ndarray, shape (N, n)
        The truth.
    estimates : dict
        ``{filter name: x_hat}``.
    windows : dict
        ``{window name: (t0, t1)}``, half-open ``[t0, t1)``, ``t1=None`` to the end of
        the record (:func:`pvdse_helpers.timeseries.window_mask`).

    Returns
    -------
    pandas.DataFrame
        One row per (filter, window), one column per named error.
    """
    import pandas as pd

    t = np.asarray(t, dtype=float)
    rows = []
    for fname, xh in estimates.items():
        for wname, (t0, t1) in windows.items():
            sel = window_mask(t, t0, t1)
            if sel.sum() < 2:
                raise ParameterError(f"window {wname!r} = [{t0}, {t1}) holds fewer than two samples")
            rows.append(dict(filter=fname, window=wname,
                             **metrics.normalised_errors(x[sel], np.asarray(xh)[sel])))
    return pd.DataFrame(rows).set_index(["filter", "window"])


def rg_from_model(model, state="Iod"):
    """Grid resistance and inductance read from an identified model's ``Iod`` row.

    ``dIod/dt = -Rg/Lg Iod + Vod/Lg - ...``: ``Lg = 1 / xi[Vod]``, ``Rg = -xi[Iod] Lg``
    (the ``Ioq`` row gives them again with ``Ioq`` and ``Voq``).

    Returns
    -------
    (Rg [ohm], Lg [H])
        NaN when the model lacks the terms.
    """
    pairs = {"Iod": ("Iod", "Vod"), "Ioq": ("Ioq", "Voq")}
    check("state", state, choices=tuple(pairs))
    own, volt = pairs[state]
    a = model.coefficient(own, state)
    b = model.coefficient(volt, state)
    if b == 0:
        return float("nan"), float("nan")
    Lg = 1.0 / b
    return float(-a * Lg), float(Lg)


def reidentify(run, x_source, t0, t1, gamma, settings: CaseSettings = CaseSettings()):
    """Identify a new model from the window ``[t0, t1]`` of a record.

    ``x_source`` are the state samples the identification sees: the measured states
    (all states instrumented during the window, as in the identification phase) or a
    filter's estimates (when only ``y = [Vod, Voq, Vdc]`` is measured).
    """
    return identify_record(run, x_source, gamma, settings, t0=t0, t1=t1)


@dataclass
class RgCase:
    """Result of :func:`grid_resistance_case`.

    Attributes
    ----------
    system : str
    t : ndarray, shape (N,)
    x : ndarray, shape (N, n)
        The truth.
    estimates : dict
        ``{"physics, stale Rg": x_hat, "physics, Rg known": x_hat,
        "data-driven, re-identified": x_hat}``.
    errors : pandas.DataFrame
        :func:`window_errors` over the windows before the step, during the collection
        window, after it, and after the step.
    model_before, model_after : FeatureModel
        The data-driven filter's models.
    rg_before, rg_after : (float, float)
        ``(Rg, Lg)`` read from them.
    windows : dict
        ``{window name: (t0, t1)}`` of :attr:`errors`, half-open, ``t1=None`` to the end.
    params : dict
        The scenario's values (Rg before and after, times).
    """

    system: str
    t: np.ndarray
    x: np.ndarray
    estimates: dict
    errors: object
    model_before: object
    model_after: object
    rg_before: tuple
    rg_after: tuple
    windows: dict
    params: dict


FILTERS = ("physics, stale Rg", "physics, Rg known", "data-driven, re-identified")


def grid_resistance_case(system, t_step=20.0, t_end=25.0, Rg_before=3.5, Rg_after=2.90,
                         window=0.5, gamma=None, seed=0, excitation="default",
                         settings: CaseSettings = CaseSettings(), progress=True) -> RgCase:
    """The grid-resistance step and the three filters, on one truth record.

    The truth is simulated once (``Rg_before`` until ``t_step``, then ``Rg_after``) with
    the identification excitation running throughout, and its measurements are
    filtered three times:

    * the physics UKF with the stale ``Rg_before`` (no recalibration);
    * the physics UKF with the augmented input ``u_a = [u, Rg]``, ``Rg`` known from
      ``t_step`` on (the paper's Section IV-C.4 and Assumption 1);
    * the data-driven UKF: its first model is identified from the record's window
      ``[settle, settle + t_train]``; from ``t_step`` it collects the measured states
      for ``window`` seconds, re-identifies, and runs the new model from
      ``t_step + window`` on.

    Parameters
    ----------
    system : str
    t_step : float
        Time of the step [s] (paper: 20).
    t_end : float
        End of the record [s] (paper's figure: 25); ``t_step + window < t_end``.
    Rg_before, Rg_after : float
        Grid resistance before and after [ohm] (paper: 3.5 and 2.90).
    window : float
        Data-collection window after the step [s] (paper: 0.5).
    gamma : float, optional
        Sparsity parameter (default: the system's, :meth:`CaseSettings.ident`).
    seed : int
    excitation : Excitation, None or "default"
        The excitation of the record: "default" is the system's identification
        excitation (:meth:`CaseSettings.ident`), which the re-identification window
        needs; ``None``: none, the case where re-identification lacks data.
    settings : CaseSettings
    progress : bool
        tqdm bars over the simulation and the filters.
    """
    from tqdm.auto import tqdm

    check_systems("system", system)
    t_end = check("t_end", t_end, low=0.01, high=1000)
    t_step = check("t_step", t_step, low=settings.settle + settings.t_train, high=t_end,
                   high_open=True)
    window = check("window", window, low=0.01, high=t_end - t_step, high_open=True)
    Rg_before = check("Rg_before", Rg_before, low=0, low_open=True, high=100)
    Rg_after = check("Rg_after", Rg_after, low=0, low_open=True, high=100)
    ident = settings.ident(system)
    gamma = ident.gamma if gamma is None else check("gamma", gamma, low=1, high=1e6)
    if isinstance(excitation, str) and excitation == "default":
        excitation = ident.excitation_for(seed)
    p0 = PVParams().with_(Rg=Rg_before)
    scenario = sim.Scenario((sim.Event(t=t_step, kind="param", name="Rg", value=Rg_after),))
    bar = tqdm(total=5, desc=f"Rg step ({system})", unit="stage", disable=not progress)
    run, y = estimation_record(system, seed, settings, t_end=t_end, scenario=scenario,
                               excitation=excitation, params=p0)
    x_meas = ident.add_noise(run.x, seed)
    bar.update(1)
    S = get_system(system)

    # 1. the physics filter keeps the stale Rg
    stale = run_filter(S.true_model(p0), run, y, settings)
    bar.update(1)
    # 2. the physics filter with the augmented input [u, Rg], Rg known at t_step
    aug_model = est.augmented_physics_model(system, p0, d_names=("Rg",))
    u_aug = est.augment_inputs(run.t, run.u, {"Rg": Rg_before}, (t_step,), ({"Rg": Rg_after},))
    known = run_filter(aug_model, run, y, settings, u=u_aug)
    bar.update(1)
    # 3. data-driven: identified before, re-identified from [t_step, t_step + window]
    t_id0 = settings.settle
    before = identify_record(run, x_meas, gamma, settings, t0=t_id0, t1=t_id0 + settings.t_train)
    after = reidentify(run, x_meas, t_step, t_step + window, gamma, settings)
    bar.update(1)
    schedule = est.ModelSchedule((0.0, t_step + window), (before.model, after.model))
    dd = run_filter(schedule, run, y, settings)
    bar.update(1)
    bar.close()

    estimates = {FILTERS[0]: stale.x, FILTERS[1]: known.x, FILTERS[2]: dd.x}
    windows = {"before the step": (0.0, t_step),
               "collection window": (t_step, t_step + window),
               "after re-identification": (t_step + window, None),   # to the end
               "after the step": (t_step, None)}
    errors = window_errors(run.t, run.x, estimates, windows)
    return RgCase(system, run.t, run.x, estimates, errors, before.model, after.model,
                  rg_from_model(before.model), rg_from_model(after.model), windows,
                  dict(t_step=t_step, t_end=t_end, Rg_before=Rg_before, Rg_after=Rg_after,
                       window=window, gamma=gamma, seed=seed))


def reidentification_study(system="single_stage", levels=(0.0, 0.1, 0.3, 1.0), t_step=0.8,
                           window=0.5, Rg_before=3.5, Rg_after=2.90, gamma=None, seed=0,
                           check_length=0.5, error=ERROR_USED, settings: CaseSettings = CaseSettings(),
                           progress=True):
    """What the re-identification needs: excitation in the window, and measured states.

    For each excitation level (a factor on every channel of the system's identification
    excitation, :meth:`CaseSettings.ident`; 0 is no excitation at all), a record
    with the ``Rg`` step is simulated and the window ``[t_step, t_step + window]`` is
    re-identified twice: from the measured states (every state instrumented) and from
    the stale physics filter's estimates (only ``y = [Vod, Voq, Vdc]`` measured). The
    ``Rg`` and ``Lg`` read from the model (:func:`rg_from_model`) are compared with the
    truth, and each re-identified model drives the data-driven UKF on an independent
    excited record of the new plant (seed ``seed + 1``): what a failed
    re-identification costs the estimates. A quiet record cannot show that cost, since
    any model that holds the steady state tracks a plant that does not move.

    Parameters
    ----------
    check_length : float
        Length of the excited check record [s], in [0.05, 100] (0.5 s, chosen here: many
        periods of the excitation's and the grid's dynamics, a short run).
    error : str
        The named error of the filters on the check record (default :data:`ERROR_USED`).

    Returns
    -------
    pandas.DataFrame
        One row per (level, source): Rg, Lg, their relative errors, the condition
        number of the library matrix, the terms of the true model that are missing,
        ``filter_error`` (the UKF with the re-identified model on the check record; NaN
        if it diverged) and ``stale_filter_error`` (the stale physics UKF on the same
        record).
    """
    import pandas as pd
    from tqdm.auto import tqdm

    levels = check_list("levels", levels, low=0, high=10)
    check_systems("system", system)
    ident = settings.ident(system)
    gamma = ident.gamma if gamma is None else check("gamma", gamma, low=1, high=1e6)
    t_step = check("t_step", t_step, low=0.01, high=100)
    window = check("window", window, low=0.01, high=10)
    check_length = check("check_length", check_length, low=0.05, high=100)
    check("error", error, choices=tuple(metrics.NORMALISED_ERRORS))
    S = get_system(system)
    p0 = PVParams().with_(Rg=Rg_before)
    p1 = p0.with_(Rg=Rg_after)
    truth_after = S.true_model(p1)
    scenario = sim.Scenario((sim.Event(t=t_step, kind="param", name="Rg", value=Rg_after),))
    base = ident.excitation_for(seed)
    # an independent excited record of the new plant, to try each re-identified model on
    check_run, check_y = estimation_record(system, seed + 1, settings, t_end=check_length,
                                           excitation=ident.excitation_for(seed + 1), params=p1)
    stale_check = metrics.normalised_error(
        error, check_run.x, run_filter(S.true_model(p0), check_run, check_y, settings).x)
    rows = []
    for lev in tqdm(levels, desc="re-identification", unit="level", disable=not progress):
        exc = None if lev == 0 else replace(
            base, vc_dither=base.vc_dither * lev, grid=base.grid * lev,
            pv_current=base.pv_current * lev, pv_steps=base.pv_steps * lev,
            pv_voltage=base.pv_voltage * lev, duty=base.duty * lev)
        t1 = t_step + window
        run, y = estimation_record(system, seed, settings, t_end=t1 + 0.01, scenario=scenario,
                                   excitation=exc, params=p0)
        x_meas = ident.add_noise(run.x, seed)
        stale = run_filter(S.true_model(p0), run, y, settings)
        for source, xs in (("measured states", x_meas), ("stale filter's estimates", stale.x)):
            fit = reidentify(run, xs, t_step, t1, gamma, settings)
            Rg, Lg = rg_from_model(fit.model)
            sel = (run.t >= t_step) & (run.t <= t1)
            theta = fit.features.evaluate(run.x[sel], run.u[sel])
            err = _filter_errors(fit.model, check_run, check_y, settings)
            rows.append(dict(level=lev, source=source, Rg=Rg, Lg=Lg,
                             Rg_rel_error=abs(Rg - Rg_after) / Rg_after,
                             Lg_rel_error=abs(Lg - p1.Lg) / p1.Lg,
                             cond=idf.condition_number(theta, scaled=True),
                             n_missing=len(missing_true_terms(fit.model, truth_after)),
                             filter_error=err[error], stale_filter_error=stale_check))
    return pd.DataFrame(rows)
