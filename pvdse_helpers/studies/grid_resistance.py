"""Chapter 07, the grid-resistance change (the paper's Section V-D).

:func:`grid_resistance_case`: ``Rg`` steps at ``t_step``; a physics UKF that keeps the
stale ``Rg``, a physics UKF told of the change (the paper's augmented input ``[u, Rg]``,
Assumption 1), and the data-driven UKF that collects data in
``[t_step, t_step + window)``, re-identifies, and continues with the new model.
:func:`reidentification_study` shows what the re-identification needs.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .. import seeding
from .. import estimate as est
from .. import identify as idf
from .. import metrics
from .. import simulate as sim
from ..knobs import catalogue as C
from ..streams import STREAMS, check_stream, measurement_stream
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
    t = np.asarray(t, dtype=float)
    masks = {}
    for wname, (t0, t1) in windows.items():
        masks[wname] = sel = window_mask(t, t0, t1)
        if sel.sum() < 2:
            raise ParameterError(f"window {wname!r} = [{t0}, {t1}) holds fewer than two samples")
    truths = {wname: x[sel] for wname, sel in masks.items()}    # each window's truth once
    rows = []
    for fname, xh in estimates.items():
        xh = np.asarray(xh)
        for wname, sel in masks.items():
            rows.append(dict(filter=fname, window=wname,
                             **metrics.normalised_errors(truths[wname], xh[sel])))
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
    stream : str
        The measurement stream of :attr:`estimates` and :attr:`errors`
        (``settings.stream``).
    stream_errors : pandas.DataFrame or None
        With several ``streams``: :func:`window_errors` of the three filters on each
        stream of the same truth and noise draw, indexed ``(stream, filter, window)``.
    stream_estimates : dict or None
        ``{stream: {filter: x_hat}}`` with several streams (``estimates`` is the entry of
        :attr:`stream`).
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
    stream: str = "pmu_interpolated"
    stream_errors: object = None
    stream_estimates: dict = None


FILTERS = ("physics, stale Rg", "physics, Rg known", "data-driven, re-identified")


def grid_resistance_case(system, t_step=20.0, t_end=25.0, Rg_before=3.5, Rg_after=2.90,
                         ident_window=0.5, gamma=None, seed=0, excitation="default",
                         settings: CaseSettings = CaseSettings(), streams=None,
                         progress=True) -> RgCase:
    """The grid-resistance step and the three filters, on one truth record.

    The truth is simulated once (``Rg_before`` until ``t_step``, then ``Rg_after``) with
    the identification excitation running throughout, and its measurements are
    filtered three times:

    * the physics UKF with the stale ``Rg_before`` (no recalibration);
    * the physics UKF with the augmented input ``u_a = [u, Rg]``, ``Rg`` known from
      ``t_step`` on (the paper's Section IV-C.4 and Assumption 1);
    * the data-driven UKF: its first model is identified from the record's window
      ``[settle, settle + settings.ident_window]``; from ``t_step`` it collects the measured
      states for ``ident_window`` seconds, re-identifies, and runs the new model from
      ``t_step + ident_window`` on.

    With ``streams``, the same truth and the same noise draw reach the three filters
    through each measurement stream (:mod:`pvdse_helpers.streams`), all filters of all
    streams batched (:func:`pvdse_helpers.estimate.run_ukf_batches`; the data-driven
    filter's model switch as a second call continuing from the first's state and full
    covariance, equal to the one-filter schedule).

    Parameters
    ----------
    system : str
    t_step : float
        Time of the step [s] (paper: 20).
    t_end : float
        End of the record [s] (paper's figure: 25); ``t_step + ident_window < t_end``.
    Rg_before, Rg_after : float
        Grid resistance before and after [ohm] (paper: 3.5 and 2.90).
    ident_window : float
        Data-collection (identification) window after the step [s], the knob
        ``ident_window`` (paper: 0.5).
    gamma : float, optional
        Sparsity parameter (default: the system's, :meth:`CaseSettings.ident`).
    seed : int
    excitation : Excitation, None or "default"
        The excitation of the record: "default" is the system's identification
        excitation (:meth:`CaseSettings.ident`), which the re-identification window
        needs; ``None``: none, the case where re-identification lacks data.
    settings : CaseSettings
        ``settings.stream`` is the stream of the case's estimates and errors.
    streams : sequence of str, optional
        Every stream to run (default: ``settings.stream`` alone); ``settings.stream`` is
        added when missing. Their errors are :attr:`RgCase.stream_errors`.
    progress : bool
        tqdm bars over the simulation and the filters.
    """
    check_systems("system", system)
    t_end = check("t_end", t_end, low=0.01, high=1000)
    t_step = check("t_step", t_step, low=settings.settle + settings.ident_window, high=t_end,
                   high_open=True)
    ident_window = C.IDENT_WINDOW.require(ident_window, name="ident_window")
    if ident_window >= t_end - t_step:
        raise ParameterError(f"parameter 'ident_window' ({ident_window:g} s) must be shorter than "
                             f"the time after the step, 't_end' - 't_step' = {t_end - t_step:g} s")
    Rg_before = check("Rg_before", Rg_before, low=0, low_open=True, high=100)
    Rg_after = C.RG_AFTER.check(Rg_after)
    streams = _case_streams(streams, settings.stream)
    ident = settings.ident(system)
    gamma = ident.gamma if gamma is None else C.GAMMA.check(gamma)
    if isinstance(excitation, str) and excitation == "default":
        excitation = ident.excitation_for(seed)
    p0 = PVParams().with_(Rg=Rg_before)
    scenario = sim.Scenario((sim.Event(t=t_step, kind="param", name="Rg", value=Rg_after),))
    bar = tqdm(total=3, desc=f"Rg step ({system})", unit="stage", disable=not progress)
    # the record as estimation_record draws it, its noisy measurements at every step kept
    # so that each stream is made from the same draw
    run, _ = estimation_record(system, seed, replace(settings, stream="every_step"), t_end=t_end,
                               scenario=scenario, excitation=excitation, params=p0)
    S = get_system(system)
    y_all = run_measurements(run, seed, settings)
    x_meas = ident.add_noise(run.x, seed)
    bar.update(1)
    # data-driven: identified before, re-identified from [t_step, t_step + ident_window]
    t_id0 = settings.settle
    before = identify_record(run, x_meas, gamma, settings, t0=t_id0,
                             t1=t_id0 + settings.ident_window)
    after = reidentify(run, x_meas, t_step, t_step + ident_window, gamma, settings)
    bar.update(1)
    aug_model = est.augmented_physics_model(system, p0, d_names=("Rg",))
    u_aug = est.augment_inputs(run.t, run.u, {"Rg": Rg_before}, (t_step,), ({"Rg": Rg_after},))
    ys = {st: measurement_stream(run.t, y_all, st, settings.pmu_period) for st in streams}
    xh = three_filters(run, ys, S.true_model(p0), (aug_model, u_aug),
                       (before.model, after.model, t_step + ident_window), settings)
    bar.update(1)
    bar.close()

    windows = {"before the step": (0.0, t_step),
               "collection window": (t_step, t_step + ident_window),
               "after re-identification": (t_step + ident_window, None),   # to the end
               "after the step": (t_step, None)}
    estimates = xh[settings.stream]
    errors = window_errors(run.t, run.x, estimates, windows)
    stream_errors = None
    if len(streams) > 1:
        stream_errors = pd.concat({st: window_errors(run.t, run.x, xh[st], windows) for st in streams},
                                  names=["stream"])
    return RgCase(system, run.t, run.x, estimates, errors, before.model, after.model,
                  rg_from_model(before.model), rg_from_model(after.model), windows,
                  dict(t_step=t_step, t_end=t_end, Rg_before=Rg_before, Rg_after=Rg_after,
                       ident_window=ident_window, gamma=gamma, seed=seed),
                  settings.stream, stream_errors, xh if len(streams) > 1 else None)


def _case_streams(streams, headline):
    """The streams a case runs: ``streams`` (each validated) with ``headline`` added."""
    if streams is None:
        return (headline,)
    if isinstance(streams, str):
        streams = [streams]
    out = [check_stream(st) for st in streams]
    if len(set(out)) != len(out):
        raise ParameterError(f"parameter 'streams' names a stream twice: {out!r}")
    return tuple(out) if headline in out else (headline, *out)


def run_measurements(run, seed, settings: CaseSettings = CaseSettings()):
    """The noisy measurements ``y = [Vod, Voq, Vdc]`` of a record at every step, the draw
    of :func:`estimation_record` (the stream ``(seed, "sensor_noise")``) before any stream."""
    return sim.measure(run, names=get_system(run.system).measured, R=settings.R_var,
                       seed=seeding.rng(int(seed), "sensor_noise"))


def three_filters(run, ys, stale_model, known, data_driven, settings: CaseSettings = CaseSettings()):
    """The three filters of :func:`grid_resistance_case` on each stream's measurements, in
    two batched calls.

    Parameters
    ----------
    run : SimResult
        The truth (inputs, initial state, time grid).
    ys : dict
        ``{stream: y}``, each of shape (N, m) (NaN rows: no update).
    stale_model : FeatureModel
    known : (FeatureModel, ndarray)
        The augmented physics model and its inputs ``[u, Rg]``.
    data_driven : (FeatureModel, FeatureModel, float)
        The models before and after re-identification and the time [s] the second takes
        over (as :class:`pvdse_helpers.estimate.ModelSchedule` would switch: the
        transition from the sample at that time on uses the new model).

    Returns
    -------
    dict
        ``{stream: {filter name (FILTERS): x_hat}}``.
    """
    S = get_system(run.system)
    names = list(ys)
    Y = np.stack([ys[st] for st in names])
    B, N = Y.shape[0], Y.shape[1]
    ukf = est.UKFSettings(dt=settings.dt, measured=S.measured, R=settings.R_var, Q=settings.Q_filter)
    x0 = np.repeat(run.x[:1], B, axis=0)
    m_before, m_after, t_switch = data_driven
    # the first transition of the new model is from sample j (ModelSchedule.switch_steps)
    j = est.ModelSchedule((0.0, t_switch), (m_before, m_after)).switch_steps(run.t)[1] - 1
    if not 1 <= j <= N - 2:
        raise ParameterError(f"the model switch at {t_switch:g} s must fall inside the record "
                             f"({run.t[0]:g} to {run.t[-1]:g} s) with a step after it")
    common = dict(t=run.t, P0=settings.P0, settings=ukf, x0=x0, y=Y)
    calls = [dict(common, models=stale_model, u=run.u),
             dict(common, models=known[0], u=known[1]),
             dict(common, models=m_before, u=run.u, spans=[(0, j + 1)] * B)]
    with warnings.catch_warnings():
        # the case studies run wrong models on purpose; the verdicts stay on the results
        warnings.simplefilter("ignore", est.FilterHealthWarning)
        stale, kn, first = est.run_ukf_batches(calls, progress=False)
        second = est.run_ukf_batch(m_after, run.t, run.u, Y, np.stack([r.x[-1] for r in first]),
                                   np.stack([r.P_end for r in first]), ukf,
                                   spans=[(j, N)] * B, progress=False)
    return {st: {FILTERS[0]: stale[b].x, FILTERS[1]: kn[b].x,
                 FILTERS[2]: np.concatenate([first[b].x[:j], second[b].x])}
            for b, st in enumerate(names)}


def reidentification_study(system="single_stage", levels=(0.0, 0.1, 0.3, 1.0), t_step=0.8,
                           ident_window=0.5, Rg_before=3.5, Rg_after=2.90, gamma=None, seed=0,
                           check_length=0.5, error=ERROR_USED, settings: CaseSettings = CaseSettings(),
                           progress=True):
    """What the re-identification needs: excitation in the window, and measured states.

    For each excitation level (a factor on every channel of the system's identification
    excitation, :meth:`CaseSettings.ident`; 0 is no excitation at all), a record
    with the ``Rg`` step is simulated and the window ``[t_step, t_step + ident_window]`` is
    re-identified twice: from the measured states (every state instrumented) and from
    the stale physics filter's estimates (only ``y = [Vod, Voq, Vdc]`` measured). The
    ``Rg`` and ``Lg`` read from the model (:func:`rg_from_model`) are compared with the
    truth, and each re-identified model drives the data-driven UKF on an independent
    excited record of the new plant (the stream ``(seed, "check_record")``): what a failed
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
    levels = check_list("levels", levels, low=0, high=10)
    check_systems("system", system)
    ident = settings.ident(system)
    gamma = ident.gamma if gamma is None else C.GAMMA.check(gamma)
    t_step = check("t_step", t_step, low=0.01, high=100)
    ident_window = C.IDENT_WINDOW.require(ident_window, name="ident_window")
    check_length = check("check_length", check_length, low=0.05, high=100)
    check("error", error, choices=tuple(metrics.NORMALISED_ERRORS))
    S = get_system(system)
    p0 = PVParams().with_(Rg=Rg_before)
    p1 = p0.with_(Rg=Rg_after)
    truth_after = S.true_model(p1)
    scenario = sim.Scenario((sim.Event(t=t_step, kind="param", name="Rg", value=Rg_after),))
    base = ident.excitation_for(seed)
    # an independent excited record of the new plant, to try each re-identified model on
    check_seed = seeding.derive(seed, "check_record")
    check_run, check_y = estimation_record(system, check_seed, settings, t_end=check_length,
                                           excitation=ident.excitation_for(check_seed), params=p1)
    stale_check = metrics.normalised_error(
        error, check_run.x, run_filter(S.true_model(p0), check_run, check_y, settings).x)
    rows = []
    for lev in tqdm(levels, desc="re-identification", unit="level", disable=not progress):
        exc = None if lev == 0 else replace(
            base, vc_dither=base.vc_dither * lev, grid=base.grid * lev,
            pv_current=base.pv_current * lev, pv_steps=base.pv_steps * lev,
            pv_voltage=base.pv_voltage * lev, duty=base.duty * lev)
        t1 = t_step + ident_window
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


def stream_seed_errors(system, seeds, streams=STREAMS, first=None, error=ERROR_USED, progress=True,
                       **case):
    """The three filters' errors on every measurement stream for each seed: one
    :func:`grid_resistance_case` per seed (its own truth, excitation and noise draws),
    each batched over the streams.

    Parameters
    ----------
    system : str
    seeds : sequence of int
    streams : sequence of str
        The streams (default every one, :data:`pvdse_helpers.streams.STREAMS`).
    first : RgCase, optional
        A case already run with these streams, reused for its seed.
    error : str
        The named error (default :data:`ERROR_USED`).
    **case
        The other arguments of :func:`grid_resistance_case` (times, resistances,
        ``ident_window``, ``gamma``, ``settings``).

    Returns
    -------
    pandas.DataFrame
        Indexed ``(seed, stream, filter)``, one column per window of :attr:`RgCase.windows`.
    """
    seeds = check_list("seeds", list(seeds), low=0, high=2 ** 31 - 1, integer=True)
    if not seeds:
        raise ParameterError("parameter 'seeds' must name at least one seed")
    check("error", error, choices=tuple(metrics.NORMALISED_ERRORS))
    streams = tuple(check_stream(st) for st in streams)
    frames = {}
    for s in tqdm(seeds, desc=f"Rg step over seeds ({system})", unit="seed", disable=not progress):
        c = first if (first is not None and first.params["seed"] == s
                      and first.stream_errors is not None
                      and set(streams) <= set(first.stream_errors.index.get_level_values("stream"))) \
            else grid_resistance_case(system, seed=s, streams=streams, progress=False, **case)
        e = c.stream_errors[error].unstack("window")
        frames[int(s)] = e.loc[list(streams)]
    return pd.concat(frames, names=["seed"])


#: the contrasts of :func:`contrast_table`: ``{name: (numerator filter, its window,
#: denominator filter, its window)}``
CONTRASTS = {
    "stale / data-driven, after re-identification": (FILTERS[0], "after re-identification",
                                                      FILTERS[2], "after re-identification"),
    "stale / data-driven, after the step": (FILTERS[0], "after the step", FILTERS[2], "after the step"),
    "data-driven after re-identification / before the step": (FILTERS[2], "after re-identification",
                                                              FILTERS[2], "before the step"),
    "data-driven / Rg known, after re-identification": (FILTERS[2], "after re-identification",
                                                        FILTERS[1], "after re-identification"),
}


def contrast_table(errors):
    """Ratios of the filters' errors (:data:`CONTRASTS`) per seed and stream, from
    :func:`stream_seed_errors`: indexed ``(seed, stream)``, one column per contrast."""
    cols = {}
    for name, (fa, wa, fb, wb) in CONTRASTS.items():
        a = errors.xs(fa, level="filter")[wa]
        b = errors.xs(fb, level="filter")[wb]
        cols[name] = a / b
    return pd.DataFrame(cols)
