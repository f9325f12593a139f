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
from dataclasses import replace

import numpy as np
import pandas as pd

from .. import estimate as est
from .. import metrics, seeding
from ..identify import compare_models, identify_system
from ..knobs.catalogue import R_MODEL
from ..simulate import Event, Excitation, Scenario, measure, simulate
from ..streams import check_stream, look_ahead, measurement_stream, stream_R
from ..systems import get_system
from ..systems.control import OperatingPoint
from ..validation import ParameterError
from .noise import R_MODEL_WORDS, stream_error_stats, stream_variants, variant_words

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
    rows = []
    for name, f in fits.items():
        c = compare_models(f.model, get_system(name).true_model(params)).status.value_counts()
        rows.append({"system": name, "terms": int(f.support.sum()), **c.to_dict()})
    return pd.DataFrame(rows).fillna(0)


def truth_run(cfg, params, system, horizon, q, seed):
    """The closed-loop truth (RK4 at ``cfg.dt``) with the PV-current step when it falls
    inside ``horizon`` [s], process noise of variance ``q`` per step, inputs excited
    (the streams ``truth_excitation`` and ``process_noise`` of ``seed``,
    :mod:`pvdse_helpers.seeding`) when ``cfg.excite``."""
    op = OperatingPoint.default(system)
    ev = ((Event(cfg.pv_step_time, "pv_current", value=cfg.pv_step_factor * op.Ipv),)
          if cfg.pv_step_time < horizon else ())
    return simulate(system, t_end=horizon, dt=cfg.dt, params=params,
                    excitation=Excitation(seed=seeding.derive(seed, "truth_excitation")) if cfg.excite else None,
                    scenario=Scenario(ev), process_noise=q if q > 0 else None,
                    seed=seeding.rng(seed, "process_noise"),
                    progress=False)


def measurements(cfg, res, seed, stream, measured=("Vod", "Voq", "Vdc")):
    """Noisy measurements of ``res`` (variance ``cfg.R_var``, the stream ``(seed, "sensor_noise")``), as
    ``stream`` delivers them to the filter (:func:`pvdse_helpers.streams.measurement_stream`,
    PMU period ``cfg.pmu_period``)."""
    y = measure(res, names=measured, R=cfg.R_var, seed=seeding.rng(seed, "sensor_noise"))
    return measurement_stream(res.t, y, stream, cfg.pmu_period)


def initial_estimate(cfg, res):
    """``(x0, P0)``: the first true state off by ``cfg.init_error`` in every state, and
    ``P0 = diag((init_error |x0|)^2 + 1)``."""
    x0 = res.x[0]
    P0 = np.diag((cfg.init_error * np.abs(x0)) ** 2 + 1.0)
    return x0 * (1 + cfg.init_error), P0


def stream_settings(cfg, settings, truth, stream=None, r_model=None):
    """``settings`` with the R of ``stream`` and ``r_model`` (default ``cfg.stream`` and
    ``cfg.R_model``) on ``truth`` (:func:`pvdse_helpers.streams.stream_R`: the sensor's
    ``R_var I``, or plus the stream's own error variance on the noise-free record)."""
    stream = cfg.stream if stream is None else stream
    r_model = getattr(cfg, "R_model", "sensor") if r_model is None else r_model
    meas = [get_system(truth.system).states.index(m) for m in settings.measured]
    return replace(settings, R=stream_R(cfg.R_var, truth.t, truth.x[:, meas], stream, cfg.pmu_period, r_model))


def _models(name, fits, params):   # the two filters' models of one system
    return (("data-driven", fits[name].model), ("physics", get_system(name).true_model(params)))


def main_runs(cfg, params, fits, settings):
    """One truth per system (``cfg.t_end`` long, process noise ``cfg.q_truth``) and both
    filters on it (measurements as ``cfg.stream`` delivers them, R as ``cfg.R_model`` sets
    it: :func:`stream_settings`).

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
        st = stream_settings(cfg, settings, truths[name])
        for label, model in _models(name, fits, params):
            with warnings.catch_warnings():   # the verdict is the runs table's "healthy" column
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                runs[(name, label)] = est.run_ukf(model, truths[name].t, truths[name].u, ys[name], x0,
                                                  P0, st, engine=cfg.engine,
                                                  x_true=truths[name].x, progress=False)
    return truths, ys, runs


def consistency_runs(cfg, params, fits, settings, variants=(("every_step", "sensor"),)):
    """NEES and NIS of both filters over ``cfg.n_seeds`` runs of ``cfg.consistency_horizon``
    whose truth carries the process noise the filter assumes (``cfg.q_filter`` per step)
    and whose initial error is drawn from ``P0``, on each measurement stream of
    ``variants`` (the same truths and sensor noise delivered by each stream, the filter's R
    set by its R model, :func:`pvdse_helpers.streams.stream_R`).

    Parameters
    ----------
    variants : sequence of (stream, R model)
        The streams and R models run; the first is the one ``cons`` holds.

    Returns
    -------
    cons : dict
        ``{(system, filter label): {"nees": [array], "nis": [array]}}`` of the first
        variant (diverged runs left out).
    t : ndarray
        Time of the runs [s].
    table : pandas.DataFrame
        Per system, filter and variant (``stream``, ``R_model``, ``measurements`` in
        words): runs, mean NEES and NIS and the fraction of steps inside the 95 % bounds
        (:func:`pvdse_helpers.metrics.fraction_inside`).
    diverged : list of str
        One line per run that diverged.
    """
    variants = [tuple(v) for v in variants]
    if not variants:
        raise ParameterError("parameter 'variants' must name at least one (stream, R model) pair")
    for stream, r_model in variants:
        check_stream(stream)
        R_MODEL.check(r_model)
    every, diverged, t = {}, [], None
    measured = list(settings.measured)
    for name in fits:
        S = get_system(name)
        n, meas = S.n, [S.states.index(m) for m in measured]
        for v in variants:
            for label in FILTER_LABELS:
                every[(name, label, v)] = {"nees": [], "nis": []}
        jobs = []   # (label, seed, model, truth, y, x0, P0, settings, variant) of every run
        for s in range(cfg.n_seeds):
            rs = seeding.derive(cfg.seed, "consistency_record", s)
            tr = truth_run(cfg, params, name, cfg.consistency_horizon, cfg.q_filter, rs)
            y_all = measure(tr, names=measured, R=cfg.R_var, seed=seeding.rng(rs, "sensor_noise"))
            _, P0 = initial_estimate(cfg, tr)
            x0 = tr.x[0] + seeding.rng(rs, "initial_error").multivariate_normal(
                np.zeros(n), P0)
            t = tr.t
            for v in variants:
                y = measurement_stream(tr.t, y_all, v[0], cfg.pmu_period)
                st = stream_settings(cfg, settings, tr, *v)
                for label, model in _models(name, fits, params):
                    jobs.append((label, s, model, tr, y, x0, P0, st, v))
        for job, r in zip(jobs, _consistency_filters(name, jobs, cfg.engine, diverged)):
            if r is not None:
                every[(name, job[0], job[8])]["nees"].append(r.nees)
                every[(name, job[0], job[8])]["nis"].append(r.nis)
    rows = []
    for (name, label, v), d in every.items():
        row = {"system": name, "filter": label, "stream": v[0], "R_model": v[1],
               "measurements": variant_words(*v), "runs": len(d["nees"])}
        if d["nees"]:
            nis = np.asarray(d["nis"], dtype=float)
            used = np.isfinite(nis).all(axis=0)            # the steps with an update (every run alike)
            nees_avg, nis_avg = np.mean(d["nees"], axis=0), np.where(used, nis.mean(axis=0), np.nan)
            n = get_system(name).n
            fin = np.isfinite(nis_avg)
            row.update({"mean NEES": float(nees_avg.mean()), "n": n,
                        "NEES inside 95 % bounds": metrics.fraction_inside(nees_avg, n, len(d["nees"])),
                        "mean NIS": float(nis_avg[fin].mean()),
                        "NIS inside 95 % bounds": metrics.fraction_inside(nis_avg[fin], 3, len(d["nees"]))})
        rows.append(row)
    cons = {(name, label): d for (name, label, v), d in every.items() if v == variants[0]}
    return cons, t, pd.DataFrame(rows), diverged


def _consistency_filters(name, jobs, engine, diverged):
    """The filters of :func:`consistency_runs` of one system (every seed, variant and
    model, one time grid): one :func:`pvdse_helpers.estimate.run_ukf_batch` call with the
    numba engine, parallel over the filters; one run per filter on filterpy or when one
    diverges, so that the diverged one is named in ``diverged`` and gives ``None``."""
    with warnings.catch_warnings():   # the verdicts are the tables' "healthy" columns
        warnings.simplefilter("ignore", est.FilterHealthWarning)
        return _consistency_filters_quiet(name, jobs, engine, diverged)


def _consistency_filters_quiet(name, jobs, engine, diverged):
    if engine == "numba":       # one batch; a diverged filter stops, the others go on
        res = est.run_ukf_batch([j[2] for j in jobs], jobs[0][3].t,
                                np.stack([j[3].u for j in jobs]), np.stack([j[4] for j in jobs]),
                                np.stack([j[5] for j in jobs]), np.stack([j[6] for j in jobs]),
                                [j[7] for j in jobs], x_true=np.stack([j[3].x for j in jobs]),
                                progress=False, on_divergence="return")
    else:
        res = []
        for label, s, model, tr, y, x0, P0, st, v in jobs:
            try:
                res.append(est.run_ukf(model, tr.t, tr.u, y, x0, P0, st, engine=engine,
                                       x_true=tr.x, progress=False))
            except est.FilterDivergedError as exc:
                res.append(exc)
    out = []
    for (label, s, *_, v), r in zip(jobs, res):
        if isinstance(r, est.FilterDivergedError):
            diverged.append(f"{name}, {label}, seed {s}" + ("" if v == ("every_step", "sensor") else
                                                            f", {variant_words(*v)}") + f": {r}")
            r = None
        out.append(r)
    return out


def variant_comparison(cfg, params, fits, truths, ys, runs, k0):
    """The main runs again with the other sigma-point variant than ``cfg.variant`` (numba
    engine): errors after sample ``k0``, the largest difference of the estimates against
    each state's range, and mean NEES."""
    variant = cfg.variant
    other = "paper" if variant == "julier" else "julier"
    s_other = est.UKFSettings(dt=cfg.dt, R=cfg.R_var, Q=cfg.q_filter, variant=other)
    rows = []
    for name, tr in truths.items():
        x0, P0 = initial_estimate(cfg, tr)
        s_other = stream_settings(cfg, s_other, tr)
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


def stream_comparison(cfg, params, fits, settings, k0, variants=None):
    """Both filters fed each measurement stream (and R model) of the same truth and noise
    draw, over the chapter's seeds (``cfg.n_seeds`` from ``cfg.seed``: truth and noise as
    :func:`main_runs` draws them for that seed), errors after sample ``k0``.

    The filters of one seed (every variant and both models of a system, one grid) run in
    one :func:`pvdse_helpers.estimate.run_ukf_batch` call.

    Parameters
    ----------
    variants : sequence of (stream, R model), optional
        Default: every stream with ``cfg.R_model``, and the interpolated and held streams
        with the other R model too (:func:`pvdse_helpers.studies.noise.stream_variants`).

    Returns
    -------
    pandas.DataFrame
        One row per system, filter, seed and variant: ``stream``, ``R_model``,
        ``measurements`` (in words), ``look-ahead [ms]``, ``rmse/range`` (over the states),
        ``worst rmse / range`` and ``worst state``, ``mean_relative_norm``, ``mean NEES``
        (against the truth), ``mean NIS`` over the updates, ``NIS tau`` (its integrated
        autocorrelation time [steps]) and ``healthy`` (the NIS health verdict,
        :mod:`pvdse_helpers.estimate.health`); ``diverged`` where a filter diverged.
    """
    variants = default_variants(cfg) if variants is None else [tuple(v) for v in variants]
    for stream, r_model in variants:
        check_stream(stream)
        R_MODEL.check(r_model)
    measured = list(settings.measured)
    rows = []
    for name in fits:
        S = get_system(name)
        meas = [S.states.index(m) for m in measured]
        for seed in range(cfg.seed, cfg.seed + cfg.n_seeds):
            tr = truth_run(cfg, params, name, cfg.t_end, cfg.q_truth, seed)
            y_all = measure(tr, names=measured, R=cfg.R_var, seed=seeding.rng(seed, "sensor_noise"))
            x0, P0 = initial_estimate(cfg, tr)
            jobs = []
            for v in variants:
                y = measurement_stream(tr.t, y_all, v[0], cfg.pmu_period)
                st = stream_settings(cfg, settings, tr, *v)
                for label, model in _models(name, fits, params):
                    jobs.append((label, seed, model, tr, y, x0, P0, st, v))
            lost = []
            for job, r in zip(jobs, _consistency_filters(name, jobs, cfg.engine, lost)):
                label, _, _, _, _, _, _, _, v = job
                row = {"system": name, "filter": label, "seed": seed, "stream": v[0], "R_model": v[1],
                       "measurements": variant_words(*v),
                       "look-ahead [ms]": 1e3 * look_ahead(v[0], cfg.pmu_period)}
                if r is None:
                    row["diverged"] = True
                else:
                    per = metrics.per_state_errors(tr.x, r.x, S.states, start=k0)["rmse / range"]
                    nis = r.nis[k0:]
                    row.update({"diverged": False, "rmse/range": metrics.rmse_over_range(tr.x, r.x, k0),
                                "worst rmse / range": float(per.max()), "worst state": per.idxmax(),
                                "mean_relative_norm": metrics.mean_relative_norm(tr.x, r.x, k0),
                                "mean NEES": float(np.mean(r.nees[k0:])),
                                "mean NIS": float(np.nanmean(nis)), "NIS tau": float(r.health.tau),
                                "healthy": bool(r.health.ok)})
                rows.append(row)
    return pd.DataFrame(rows)


def stream_summary(table):
    """:func:`stream_comparison` over the seeds, per system, filter and measurements: the
    mean and the largest over the seeds of each error, mean NEES and NIS, and the seeds
    the NIS health verdict passes, in words with units."""
    g = table.groupby(["system", "filter", "measurements"], sort=False)
    out = pd.DataFrame({
        "look-ahead [ms]": g["look-ahead [ms]"].first(),
        "mean ‖e‖/‖x‖, mean over seeds [1]": g["mean_relative_norm"].mean(),
        "worst state's RMSE/range, mean over seeds [1]": g["worst rmse / range"].mean(),
        "worst state's RMSE/range, largest seed [1]": g["worst rmse / range"].max(),
        "mean NEES [1]": g["mean NEES"].mean(),
        "mean NIS (3 measurements) [1]": g["mean NIS"].mean(),
        "NIS autocorrelation time [steps]": g["NIS tau"].mean(),
        "healthy (NIS) [seeds]": g["healthy"].sum().astype(int).astype(str) + " of " + g["healthy"].size().astype(str),
    })
    return out.rename(index=lambda k: k.replace("_", "-") if isinstance(k, str) else k)


def default_variants(cfg):
    """The (stream, R model) pairs chapter 04 runs: the headline (``cfg.stream``,
    ``cfg.R_model``) first, every stream with ``cfg.R_model``, and the interpolated and
    held streams with the other R model."""
    other = "sensor+stream" if cfg.R_model == "sensor" else "sensor"
    out = stream_variants(cfg.R_model, extra=(("pmu_interpolated", other), ("pmu_hold", other)))
    head = (cfg.stream, cfg.R_model)
    return [head] + [v for v in out if v != head]


def interpolation_error(cfg, truth, measured=("Vod", "Voq", "Vdc"), stream="pmu_interpolated",
                        bands=None):
    """What a PMU stream misses on the noise-free record ``truth`` (after the first
    sample), per channel: the RMS of ``stream(y_true) - y_true`` [V], its variance (what
    ``R_model = "sensor+stream"`` adds to R) [V^2], its lag-one autocorrelation [1], and
    the share of its power below, between and above the frequencies ``bands`` [Hz] [%]
    (one-sided periodogram of the error), beside the share of the truth's own power
    (its mean removed) above ``bands[0]``. Default ``bands``: 10 Hz (chosen here) and the
    PMU stream's Nyquist frequency ``0.5 / cfg.pmu_period`` (50 Hz at the paper's period)."""
    S = get_system(truth.system)
    y = truth.x[:, [S.states.index(m) for m in measured]]
    var, lag1 = stream_error_stats(truth.t, y, stream, cfg.pmu_period)
    e = measurement_stream(truth.t, y, stream, cfg.pmu_period)[1:] - y[1:]
    f = np.fft.rfftfreq(len(e), cfg.dt)
    lo, hi = (10.0, 0.5 / cfg.pmu_period) if bands is None else bands
    rows = []
    for j, m in enumerate(measured):
        pe = np.abs(np.fft.rfft(e[:, j] - e[:, j].mean())) ** 2
        px = np.abs(np.fft.rfft(y[1:, j] - y[1:, j].mean())) ** 2
        tot, totx = pe.sum(), px.sum()
        share = (lambda sel: 100 * float(pe[sel].sum() / tot) if tot > 0 else float("nan"))
        rows.append({"channel": m, "RMS [V]": float(np.sqrt(np.mean(e[:, j] ** 2))),
                     "variance [V²]": float(var[j]), "lag-one autocorrelation [1]": float(lag1[j]),
                     f"below {lo:g} Hz [%]": share(f < lo),
                     f"{lo:g} to {hi:g} Hz [%]": share((f >= lo) & (f < hi)),
                     f"above {hi:g} Hz [%]": share(f >= hi),
                     f"truth's power above {lo:g} Hz [%]": 100 * float(px[f >= lo].sum() / totx) if totx > 0 else float("nan")})
    out = pd.DataFrame(rows).set_index("channel")
    out.attrs["bands"] = (float(lo), float(hi))
    return out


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


#: short names of the streams in the glued values of :func:`stream_facts`
_SHORT = {"every_step": "every", "pmu_interpolated": "interp", "pmu_causal": "causal", "pmu_hold": "hold"}


def stream_facts(streams, interpolation, consistency=None, system="single_stage", label="data-driven") -> dict:
    """The values chapter 04's prose reads (plain Python numbers and words, ``s_<name>``):
    per (stream, R model) of the stream table (:func:`stream_comparison`) for ``system``
    and ``label``, the mean over the seeds of ``mean_relative_norm`` (``s_err_<stream>``,
    ``_r`` appended for the R model with the stream's error), of the worst state's
    RMSE / range (``s_worst_...``), of the NIS (``s_nis_...``) and of its autocorrelation
    time (``s_tau_...``), the seeds the health verdict passes (``s_healthy_...``, "k of
    n"); and from ``interpolation`` (:func:`interpolation_error`) each channel's RMS,
    variance and lag-one autocorrelation and its error's power shares
    (``s_miss_<channel>``, ``s_var_<channel>``, ``s_lag1_<channel>``,
    ``s_band_<channel>_<below|mid|above>``, ``s_truth_hf_<channel>``); with the
    ``consistency`` table (:func:`consistency_runs`), per variant the mean NEES
    (``s_nees_...``), the percentage of steps with the NEES inside its bounds
    (``s_nees_in_...``) and the mean NIS (``s_cnis_...``)."""
    out = {}
    if consistency is not None:
        c = consistency[(consistency["system"] == system) & (consistency["filter"] == label)]
        for _, row in c.iterrows():
            key = _SHORT[row["stream"]] + ("_r" if row["R_model"] == "sensor+stream" else "")
            out[f"s_nees_{key}"] = float(row.get("mean NEES", float("nan")))
            out[f"s_nees_in_{key}"] = 100 * float(row.get("NEES inside 95 % bounds", float("nan")))
            out[f"s_cnis_{key}"] = float(row.get("mean NIS", float("nan")))
    sub = streams[(streams["system"] == system) & (streams["filter"] == label)]
    for (stream, r_model), g in sub.groupby(["stream", "R_model"], sort=False):
        key = _SHORT[stream] + ("_r" if r_model == "sensor+stream" else "")
        out[f"s_err_{key}"] = float(g["mean_relative_norm"].mean())
        out[f"s_worst_{key}"] = float(g["worst rmse / range"].mean())
        out[f"s_nis_{key}"] = float(g["mean NIS"].mean())
        out[f"s_tau_{key}"] = float(g["NIS tau"].mean())
        out[f"s_healthy_{key}"] = f"{int(g['healthy'].sum())} of {len(g)}"
    cols = list(interpolation.columns)
    lo, hi = interpolation.attrs.get("bands", (float("nan"), float("nan")))
    out["s_band_lo"], out["s_band_hi"] = float(lo), float(hi)
    for ch, row in interpolation.iterrows():
        out[f"s_miss_{ch}"] = float(row["RMS [V]"])
        out[f"s_var_{ch}"] = float(row["variance [V²]"])
        out[f"s_lag1_{ch}"] = float(row["lag-one autocorrelation [1]"])
        for name, col in zip(("below", "mid", "above"), cols[3:6]):
            out[f"s_band_{ch}_{name}"] = float(row[col])
        out[f"s_truth_hf_{ch}"] = float(row[cols[6]])
    return out
