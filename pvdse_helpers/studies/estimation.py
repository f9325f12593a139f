"""Chapter 04, the unscented Kalman filter on the identified model (the paper's
Section IV-C and its Fig. 4): the truth runs, the filters on them, the NEES/NIS
consistency runs and the comparisons of the chapter.

The functions take the chapter's configuration ``cfg`` (``configure("04_ukf", ...)`` of
:mod:`pvdse_helpers.config`: ``dt``, ``R_var``, ``pmu_period``, ``init_error``,
``pv_step_time``, ``pv_step_factor``, ``excite``, ``engine``, ...), validated once there and
read here unchanged, and the plant ``params`` (:class:`~pvdse_helpers.systems.PVParams`).
The filter itself is :func:`pvdse_helpers.estimate.run_ukf` with a
:class:`~pvdse_helpers.estimate.UKFSettings` (the consistency runs of a system in one
:func:`pvdse_helpers.estimate.run_ukf_batch` call); the errors are the named definitions of
:mod:`pvdse_helpers.metrics`.
"""
from __future__ import annotations

import warnings

import numpy as np

from .. import estimate as est
from .. import metrics
from ..identify import compare_models, identify_system
from ..simulate import Event, Excitation, Scenario, measure, simulate
from ..streams import STREAM_WORDS, STREAMS, look_ahead, measurement_stream
from ..systems import get_system
from ..systems.control import OperatingPoint

#: the two filters of every comparison: the identified model and the exact plant
FILTER_LABELS = ("data-driven", "physics")


def identify_models(cfg, params, ident: dict) -> dict:
    """``{system: IdentifiedModel}``: each system identified with its settings in ``ident``
    (:func:`pvdse_helpers.identify.identify_system`, seed ``cfg.seed``)."""
    return {name: identify_system(name, s, seed=cfg.seed, params=params, dt=cfg.dt)[0]
            for name, s in ident.items()}


def model_counts(fits: dict, params):
    """Terms of each identified model and the counts of its comparison with the exact Xi
    (``match``: within 2 %), one row per system."""
    import pandas as pd

    rows = []
    for name, f in fits.items():
        c = compare_models(f.model, get_system(name).true_model(params)).status.value_counts()
        rows.append({"system": name, "terms": int(f.support.sum()), **c.to_dict()})
    return pd.DataFrame(rows).fillna(0)


def truth_run(cfg, params, system, horizon, q, seed):
    """The closed-loop truth (RK4 at ``cfg.dt``) with the PV-current step when it falls
    inside ``horizon`` [s], process noise of variance ``q`` per step, inputs excited
    (excitation seed ``seed + 10``) when ``cfg.excite``."""
    op = OperatingPoint.default(system)
    ev = ((Event(cfg.pv_step_time, "pv_current", value=cfg.pv_step_factor * op.Ipv),)
          if cfg.pv_step_time < horizon else ())
    return simulate(system, t_end=horizon, dt=cfg.dt, params=params,
                    excitation=Excitation(seed=seed + 10) if cfg.excite else None,
                    scenario=Scenario(ev), process_noise=q if q > 0 else None, seed=seed,
                    progress=False)


def measurements(cfg, res, seed, stream, measured=("Vod", "Voq", "Vdc")):
    """Noisy measurements of ``res`` (variance ``cfg.R_var``, noise seed ``seed + 100``), as
    ``stream`` delivers them to the filter (:func:`pvdse_helpers.streams.measurement_stream`,
    PMU period ``cfg.pmu_period``)."""
    y = measure(res, names=measured, R=cfg.R_var, seed=seed + 100)
    return measurement_stream(res.t, y, stream, cfg.pmu_period)


def initial_estimate(cfg, res):
    """``(x0, P0)``: the first true state off by ``cfg.init_error`` in every state, and
    ``P0 = diag((init_error |x0|)^2 + 1)``."""
    x0 = res.x[0]
    P0 = np.diag((cfg.init_error * np.abs(x0)) ** 2 + 1.0)
    return x0 * (1 + cfg.init_error), P0


def _models(name, fits, params):   # the two filters' models of one system
    return (("data-driven", fits[name].model), ("physics", get_system(name).true_model(params)))


def main_runs(cfg, params, fits, settings):
    """One truth per system (``cfg.t_end`` long, process noise ``cfg.q_truth``) and both
    filters on it (measurements as ``cfg.stream`` delivers them).

    Returns
    -------
    truths : dict
        ``{system: SimResult}``.
    ys : dict
        ``{system: measurements}``.
    runs : dict
        ``{(system, filter label): UKFResult}``.
    """
    truths, ys, runs = {}, {}, {}
    for name in fits:
        truths[name] = truth_run(cfg, params, name, cfg.t_end, cfg.q_truth, cfg.seed)
        ys[name] = measurements(cfg, truths[name], cfg.seed, cfg.stream, settings.measured)
        x0, P0 = initial_estimate(cfg, truths[name])
        for label, model in _models(name, fits, params):
            with warnings.catch_warnings():   # the verdict is the runs table's "healthy" column
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                runs[(name, label)] = est.run_ukf(model, truths[name].t, truths[name].u, ys[name], x0,
                                                  P0, settings, engine=cfg.engine,
                                                  x_true=truths[name].x, progress=False)
    return truths, ys, runs


def consistency_runs(cfg, params, fits, settings):
    """NEES and NIS of both filters over ``cfg.n_seeds`` runs of ``cfg.consistency_horizon``
    whose truth carries the process noise the filter assumes (``cfg.q_filter`` per step)
    and whose initial error is drawn from ``P0``.

    Returns
    -------
    cons : dict
        ``{(system, filter label): {"nees": [array], "nis": [array]}}`` (diverged runs left out).
    t : ndarray
        Time of the runs [s].
    table : pandas.DataFrame
        Per system and filter: runs, mean NEES and NIS and the fraction of steps inside
        the 95 % bounds (:func:`pvdse_helpers.metrics.fraction_inside`).
    diverged : list of str
        One line per run that diverged.
    """
    import pandas as pd

    cons, diverged, t = {}, [], None
    for name in fits:
        n = get_system(name).n
        for label in FILTER_LABELS:
            cons[(name, label)] = {"nees": [], "nis": []}
        jobs = []   # (label, seed, model, truth, y, x0, P0) of every consistency run
        for s in range(cfg.n_seeds):
            tr = truth_run(cfg, params, name, cfg.consistency_horizon, cfg.q_filter,
                           cfg.seed + 1000 + s)
            y = measurements(cfg, tr, cfg.seed + 1000 + s, "every_step", settings.measured)
            _, P0 = initial_estimate(cfg, tr)
            x0 = tr.x[0] + np.random.default_rng(cfg.seed + 2000 + s).multivariate_normal(
                np.zeros(n), P0)
            t = tr.t
            for label, model in _models(name, fits, params):
                jobs.append((label, s, model, tr, y, x0, P0))
        for (label, s, *_), r in zip(jobs, _consistency_filters(name, jobs, settings, cfg.engine,
                                                                 diverged)):
            if r is not None:
                cons[(name, label)]["nees"].append(r.nees)
                cons[(name, label)]["nis"].append(r.nis)
    rows = []
    for (name, label), d in cons.items():
        if not d["nees"]:
            rows.append({"system": name, "filter": label, "runs": 0})
            continue
        nees_avg, nis_avg = np.mean(d["nees"], axis=0), np.mean(d["nis"], axis=0)
        runs_ok, n = len(d["nees"]), get_system(name).n
        rows.append({"system": name, "filter": label, "runs": runs_ok,
                     "mean NEES": float(nees_avg.mean()), "n": n,
                     "NEES inside 95 % bounds": metrics.fraction_inside(nees_avg, n, runs_ok),
                     "mean NIS": float(nis_avg.mean()),
                     "NIS inside 95 % bounds": metrics.fraction_inside(nis_avg, 3, runs_ok)})
    return cons, t, pd.DataFrame(rows), diverged


def _consistency_filters(name, jobs, settings, engine, diverged):
    """The filters of :func:`consistency_runs` of one system (every seed, both models, one
    time grid): one :func:`pvdse_helpers.estimate.run_ukf_batch` call with the numba engine,
    parallel over the filters; one run per filter on filterpy or when one diverges, so that
    the diverged one is named in ``diverged`` and gives ``None``."""
    if engine == "numba":
        try:
            return est.run_ukf_batch([j[2] for j in jobs], jobs[0][3].t,
                                     np.stack([j[3].u for j in jobs]), np.stack([j[4] for j in jobs]),
                                     np.stack([j[5] for j in jobs]), np.stack([j[6] for j in jobs]),
                                     settings, x_true=np.stack([j[3].x for j in jobs]),
                                     progress=False)
        except est.FilterDivergedError:
            pass    # a diverging filter: one run each, to name it
    out = []
    for label, s, model, tr, y, x0, P0 in jobs:
        try:
            out.append(est.run_ukf(model, tr.t, tr.u, y, x0, P0, settings, engine=engine,
                                   x_true=tr.x, progress=False))
        except est.FilterDivergedError as exc:
            diverged.append(f"{name}, {label}, seed {s}: {exc}")
            out.append(None)
    return out


def variant_comparison(cfg, params, fits, truths, ys, runs, k0):
    """The main runs again with the other sigma-point variant than ``cfg.variant`` (numba
    engine): errors after sample ``k0``, the largest difference of the estimates against
    each state's range, and mean NEES."""
    import pandas as pd

    variant = cfg.variant
    other = "paper" if variant == "julier" else "julier"
    s_other = est.UKFSettings(dt=cfg.dt, R=cfg.R_var, Q=cfg.q_filter, variant=other)
    rows = []
    for name, tr in truths.items():
        x0, P0 = initial_estimate(cfg, tr)
        for label, model in _models(name, fits, params):
            with warnings.catch_warnings():   # the main runs' verdicts are shown with them
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                r2 = est.run_ukf(model, tr.t, tr.u, ys[name], x0, P0, s_other, engine="numba",
                                 x_true=tr.x, progress=False)
            r1 = runs[(name, label)]
            rows.append({"system": name, "filter": label,
                         f"rmse/range ({variant})": metrics.rmse_over_range(tr.x, r1.x, k0),
                         f"rmse/range ({other})": metrics.rmse_over_range(tr.x, r2.x, k0),
                         "max |x_julier - x_paper| / range": float(np.max(
                             np.abs(r1.x[k0:] - r2.x[k0:]) / np.ptp(tr.x[k0:], axis=0))),
                         f"mean NEES ({variant})": float(np.mean(r1.nees[k0:])),
                         f"mean NEES ({other})": float(np.mean(r2.nees[k0:]))})
    return pd.DataFrame(rows)


def stream_comparison(cfg, params, fits, truths, runs, settings, k0):
    """Both filters fed each measurement stream (:data:`pvdse_helpers.streams.STREAMS`) of
    the same truth and noise draw (the main runs reused for ``cfg.stream``); errors after
    sample ``k0``, mean NIS over the updates and the filter's NIS health verdict
    (``healthy``, :mod:`pvdse_helpers.estimate.health`)."""
    import pandas as pd

    rows = []
    for name, tr in truths.items():
        x0, P0 = initial_estimate(cfg, tr)
        for stream in STREAMS:
            y = measurements(cfg, tr, cfg.seed, stream, settings.measured)
            for label, model in _models(name, fits, params):
                with warnings.catch_warnings():   # the verdict is the table's "healthy" column
                    warnings.simplefilter("ignore", est.FilterHealthWarning)
                    r = runs[(name, label)] if stream == cfg.stream else est.run_ukf(
                        model, tr.t, tr.u, y, x0, P0, settings, engine=cfg.engine, x_true=tr.x,
                        progress=False)
                rows.append({"system": name, "filter": label, "measurements": STREAM_WORDS[stream],
                             "look-ahead [ms]": 1e3 * look_ahead(stream, cfg.pmu_period),
                             "rmse/range": metrics.rmse_over_range(tr.x, r.x, k0),
                             "mean_relative_norm": metrics.mean_relative_norm(tr.x, r.x, k0),
                             "mean NIS": float(np.nanmean(r.nis[k0:])), "healthy": r.health.ok})
    return pd.DataFrame(rows)


def identification_setup_comparison(cfg, params, setups: dict, truth, y, settings, k0,
                                    system="two_stage"):
    """The same filter on models identified with each set-up, one identification record
    per seed (``cfg.n_seeds`` from ``cfg.seed``): the wrong terms of each model and the
    filter's error after sample ``k0`` and its NIS health verdict (``healthy``).

    Parameters
    ----------
    setups : dict
        ``{label: IdentificationSettings}``.
    truth, y
        The main run's truth and measurements of ``system``.
    """
    import pandas as pd

    S = get_system(system)
    x0, P0 = initial_estimate(cfg, truth)
    rows = []
    for s in range(cfg.seed, cfg.seed + cfg.n_seeds):
        for label, st in setups.items():
            f, _ = identify_system(system, st, seed=s, params=params, dt=cfg.dt)
            c = compare_models(f.model, S.true_model(params)).status.value_counts()
            row = {"seed": s, "excitation": label,
                   "wrong terms": int(c.drop("match", errors="ignore").sum())}
            try:
                with warnings.catch_warnings():   # the verdict is the table's "healthy" column
                    warnings.simplefilter("ignore", est.FilterHealthWarning)
                    r = est.run_ukf(f.model, truth.t, truth.u, y, x0, P0, settings,
                                    engine=cfg.engine, x_true=truth.x, progress=False)
                per = metrics.per_state_errors(truth.x, r.x, S.states, start=k0)["rmse / range"]
                row.update({"worst rmse / range": float(per.max()), "worst state": per.idxmax(),
                            "mean_relative_norm": metrics.mean_relative_norm(truth.x, r.x, k0),
                            "healthy": r.health.ok})
            except est.FilterDivergedError as exc:
                row["diverged"] = str(exc)
            rows.append(row)
    return pd.DataFrame(rows)
