"""Chapter 06, the noise sweep (the paper's Section V-C): process noise ``Q = sigma I`` in
the truth and in the filter, Monte Carlo over seeds, the error per sigma.
"""
from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .. import estimate as est
from .. import metrics
from ..knobs import catalogue as C
from ..knobs.catalogue import R_MODEL
from ..streams import STREAM_WORDS, STREAMS, measurement_stream, stream_error_variance, stream_R
from ..systems import get_system
from ..validation import ParameterError, check, check_list
from .common import (CaseSettings, StudySweep, _filter_errors_many, _seed_list, check_systems,
                     error_row, estimation_record, identify_record, training_data)


def _sweep_arguments(system, sigmas, n_seeds, first_seed):
    """A sweep's one system, its sigmas and its seeds, each checked."""
    system = check_systems("system", system)
    if len(system) != 1:
        raise ParameterError("parameter 'system' must name one system")
    return system[0], check_list("sigmas", sigmas, low=0, high=10), _seed_list(n_seeds, first_seed)


def noise_sweep(sigmas, n_seeds=10, system="single_stage", settings: CaseSettings = CaseSettings(),
                first_seed=0, gamma=None, progress=True) -> StudySweep:
    """The process-noise sweep: ``Q = sigma I`` in the truth and the filter, over seeds.

    For each seed, the model is identified once (from a record without process noise,
    so that every sigma is filtered with the same model), and one truth record per
    sigma is simulated with process noise ``w_k ~ N(0, sigma I)`` added to the plant
    states after every step (the paper's discrete model; per-step covariance in the
    states' units squared). The filter's Q is the same ``sigma I``.

    Parameters
    ----------
    sigmas : list of float
        Process-noise variances per step, each in [0, 10] [A^2, V^2].
    n_seeds : int
        Monte-Carlo seeds, >= 1.
    system : str
    settings : CaseSettings
    gamma : float, optional
        Sparsity parameter of the model (default: the system's, :meth:`CaseSettings.ident`).
    progress : bool

    Returns
    -------
    StudySweep
        ``runs`` columns: system, sigma, seed, diverged, healthy (the filter's NIS health
        verdict) and one column per named error.
    """
    system, sigmas, seeds = _sweep_arguments(system, sigmas, n_seeds, first_seed)
    gamma = settings.ident(system).gamma if gamma is None else C.GAMMA.check(gamma)
    n = get_system(system).n
    rows, models, examples = [], {}, {}
    bar = tqdm(total=len(seeds) * len(sigmas), desc="noise sweep", unit="run",
               disable=not progress)
    for seed in seeds:
        train, x_meas = training_data(system, seed, settings)
        model = identify_record(train, x_meas, gamma, settings).model
        models[(system, seed)] = model
        recs = [estimation_record(system, seed, settings,
                                  process_noise=s * np.eye(n) if s > 0 else None) for s in sigmas]
        # every sigma's filter (same grid, own record and Q) in one batched call
        errs = _filter_errors_many([model] * len(sigmas), [r for r, _ in recs], [y for _, y in recs],
                                   settings, Qs=[s if s > 0 else settings.Q_filter for s in sigmas])
        for s, (run, y), err in zip(sigmas, recs, errs):
            row = dict(system=system, sigma=s, seed=seed)
            row.update(err)
            x_hat = row.pop("_x_hat")
            if seed == seeds[0] and x_hat is not None:
                examples[(system, s)] = (run.t, run.x, x_hat)
            rows.append(row)
            bar.update(1)
    bar.close()
    return StudySweep(pd.DataFrame(rows), models, examples, settings)


#: How the filter's R is set, in words (the knob ``R_model``, :func:`pvdse_helpers.streams.stream_R`)
R_MODEL_WORDS = {"sensor": "R of the sensor", "sensor+stream": "R of the sensor and the stream's error"}

#: The state groups whose shares of the squared error the sweep reports
STATE_GROUPS = {"currents": ("I1d", "I1q", "Iod", "Ioq"), "Vod, Voq": ("Vod", "Voq"), "Vdc": ("Vdc",)}


def variant_words(stream, r_model) -> str:
    """A (stream, R model) pair in words, for tables and legends."""
    return f"{STREAM_WORDS[stream]}; {R_MODEL_WORDS[r_model]}"


def stream_variants(r_model="sensor", extra=(("pmu_interpolated", "sensor+stream"),)):
    """The (stream, R model) pairs a chapter runs: every stream with ``r_model``, then the
    pairs of ``extra`` not already among them."""
    R_MODEL.check(r_model)
    out = [(s, r_model) for s in STREAMS]
    for s, m in extra:
        R_MODEL.check(m)
        if (s, m) not in out:
            out.append((s, m))
    return out


def error_shares(x, x_hat, names, groups=STATE_GROUPS) -> dict:
    """Each state group's share of the squared error summed over the record, ``sum_k
    |e_k[group]|^2 / sum_k |e_k|^2`` [1] (``{"share <group>": value}``)."""
    e2 = (np.asarray(x, dtype=float) - np.asarray(x_hat, dtype=float)) ** 2
    total = float(e2.sum())
    names = list(names)
    return {f"share {g}": float(e2[:, [names.index(s) for s in states]].sum()) / total
            if total > 0 else float("nan") for g, states in groups.items()}


def stream_error_stats(t, y_true, stream, period=0.01):
    """Per channel, the variance [units^2] of a stream's own error on noise-free
    measurements ``y_true`` (:func:`pvdse_helpers.streams.stream_error_variance`) and the
    error's lag-one autocorrelation [1] (NaN where the error is zero: every step, or the
    PMU instants alone)."""
    y2 = np.asarray(y_true, dtype=float).reshape(len(y_true), -1)
    var = stream_error_variance(t, y2, stream, period)
    e = measurement_stream(t, y2, stream, period)[1:] - y2[1:]
    lag1 = np.full(y2.shape[1], np.nan)
    for j in range(y2.shape[1]):
        a, b = e[:-1, j], e[1:, j]
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() > 2 and np.std(a[ok]) > 0 and np.std(b[ok]) > 0:
            lag1[j] = float(np.corrcoef(a[ok], b[ok])[0, 1])
    return var, lag1


def stream_facts(runs, error, paper, bound) -> dict:
    """The values the chapter's prose reads from a :func:`noise_stream_sweep` at its largest
    sigma (``f_<name>``, plain Python numbers and words): the Monte-Carlo mean error of
    each stream with the sensor's R (``f_err_every``, ``f_err_paper``, ``f_err_causal``,
    ``f_err_hold``) and of the interpolated stream with the stream's error in R (ratio
    ``f_ratio_rstream`` to the paper's), the paper's over ``bound`` (``f_ratio_paper``),
    what the interpolation misses (``f_miss_vod``, ``f_miss_voq`` [V], ``f_lag1_vod``), the
    state groups' shares of the squared error [%], the mean NIS, its autocorrelation time
    and the healthy runs per stream, and ``f_within``: the streams whose mean meets
    ``bound`` (the chapter passes the ledger's ``noise.max_error``), in words, and
    ``f_nearest`` the stream nearest to it (on a log scale), ``f_nearest_ratio`` its mean
    over the bound."""
    bound = check("bound", bound, low=0, low_open=True)
    smax = float(runs["sigma"].max())
    top = runs[runs["sigma"] == smax]

    def part(stream, r_model="sensor"):
        g = top[(top["stream"] == stream) & (top["R_model"] == r_model)]
        if g.empty:
            raise ValueError(f"the sweep has no runs of the stream {stream!r} with R model {r_model!r}")
        return g

    out = {"f_sigma_max": smax}
    short = {"every_step": "every", "pmu_interpolated": "paper", "pmu_causal": "causal", "pmu_hold": "hold"}
    for stream, key in short.items():
        g = part(stream, paper[1] if stream == paper[0] else "sensor")
        out[f"f_err_{key}"] = float(g[error].mean())
        out[f"f_nis_{key}"] = float(g["mean NIS"].mean())
        out[f"f_tau_{key}"] = float(g["NIS tau"].mean())
        out[f"f_healthy_{key}"] = f"{int(g['healthy'].sum())} of {len(g)}"
        for grp in STATE_GROUPS:
            out[f"f_share_{'cur' if grp == 'currents' else 'vo' if grp == 'Vod, Voq' else 'vdc'}_{key}"] = \
                100 * float(g[f"share {grp}"].mean())
    p = part(*paper)
    out["f_ratio_paper"] = out["f_err_paper"] / bound
    out["f_miss_vod"] = float(p["stream error std Vod"].mean())
    out["f_miss_voq"] = float(p["stream error std Voq"].mean())
    out["f_lag1_vod"] = float(p["stream error lag-1 Vod"].mean())
    other = "sensor+stream" if paper[1] == "sensor" else "sensor"
    out["f_ratio_rstream"] = float(part(paper[0], other)[error].mean()) / out["f_err_paper"]
    means = top.groupby("variant", sort=False)[error].mean()
    within = [v for v, m in means.items() if m <= bound]
    out["f_within"] = ", ".join(within) if within else "none of the streams"
    nearest = min(means.index, key=lambda v: abs(np.log(means[v] / bound)))
    out["f_nearest"] = nearest
    out["f_nearest_ratio"] = float(means[nearest] / bound)
    return out


def noise_stream_sweep(sigmas, n_seeds=10, system="single_stage", settings: CaseSettings = CaseSettings(),
                       variants=None, first_seed=0, gamma=None, progress=True) -> StudySweep:
    """The process-noise sweep of :func:`noise_sweep` on every measurement stream.

    Each (seed, sigma) has one truth record and one draw of the sensor noise; every
    (stream, R model) pair of ``variants`` delivers that same draw to the filter
    (:func:`pvdse_helpers.streams.measurement_stream`) with its R
    (:func:`pvdse_helpers.streams.stream_R`: ``"sensor"``, ``R_var I``; ``"sensor+stream"``,
    plus the stream's own error variance on the noise-free record). The filters of one
    seed (every sigma and variant, same model, one time grid) run in one
    :func:`pvdse_helpers.estimate.run_ukf_batch` call.

    Parameters
    ----------
    sigmas, n_seeds, system, settings, first_seed, gamma, progress
        As :func:`noise_sweep` (``settings.stream`` is not read: the variants name the
        streams).
    variants : sequence of (stream, R model), optional
        Default :func:`stream_variants` (every stream with the sensor's R, and the
        interpolated stream with the stream's error added to R).

    Returns
    -------
    StudySweep
        ``runs`` columns: system, sigma, seed, stream, R_model, variant (in words),
        diverged, healthy, mean NIS, NIS tau (the integrated autocorrelation time of the
        NIS [steps]), every named error, ``share <group>`` (:func:`error_shares`) and, per
        measured channel, ``stream error std <channel>`` [V] (the stream's own error on
        the noise-free record) and ``stream error lag-1 <channel>`` (its lag-one
        autocorrelation, :func:`stream_error_stats`). ``examples`` keyed ``(system, sigma, stream, R_model)``.
    """
    system, sigmas, seeds = _sweep_arguments(system, sigmas, n_seeds, first_seed)
    variants = stream_variants() if variants is None else [tuple(v) for v in variants]
    if not variants:
        raise ParameterError("parameter 'variants' must name at least one (stream, R model) pair")
    for s, m in variants:                          # each named stream and R model checked
        C.STREAM.check(s)
        C.R_MODEL.check(m)
    gamma = settings.ident(system).gamma if gamma is None else C.GAMMA.check(gamma)
    S = get_system(system)
    n, meas = S.n, [S.states.index(m) for m in S.measured]
    raw = replace(settings, stream="every_step")     # one sensor-noise draw, streamed below
    rows, models, examples = [], {}, {}
    bar = tqdm(total=len(seeds), desc="noise sweep (every stream)", unit="seed", disable=not progress)
    for seed in seeds:
        train, x_meas = training_data(system, seed, settings)
        model = identify_record(train, x_meas, gamma, settings).model
        models[(system, seed)] = model
        jobs = []    # (sigma, stream, R model, record, y, R, stream error var)
        for s in sigmas:
            run, y = estimation_record(system, seed, raw, process_noise=s * np.eye(n) if s > 0 else None)
            y_true = run.x[:, meas]
            for stream, r_model in variants:
                var, lag1 = stream_error_stats(run.t, y_true, stream, settings.pmu_period)
                jobs.append((s, stream, r_model, run,
                             measurement_stream(run.t, y, stream, settings.pmu_period),
                             stream_R(settings.R_var, run.t, y_true, stream, settings.pmu_period, r_model),
                             var, lag1))
        ukfs = [est.UKFSettings(dt=settings.dt, measured=S.measured, R=R,
                                Q=s if s > 0 else settings.Q_filter) for s, _, _, _, _, R, _, _ in jobs]
        results = _batch_or_each(model, jobs, ukfs, settings)
        for (s, stream, r_model, run, y, R, var, lag1), r in zip(jobs, results):
            row = dict(system=system, sigma=s, seed=seed, stream=stream, R_model=r_model,
                       variant=variant_words(stream, r_model))
            if r is None:
                row.update(diverged=True, healthy=False,
                           **{k: float("nan") for k in ("mean NIS", "NIS tau")},
                           **{k: float("nan") for k in metrics.NORMALISED_ERRORS})
            else:
                row.update(diverged=False, healthy=bool(r.health.ok),
                           **{"mean NIS": float(np.nanmean(r.nis)), "NIS tau": float(r.health.tau)},
                           **error_row(run.x, r.x), **error_shares(run.x, r.x, S.states))
                if seed == seeds[0]:
                    examples[(system, s, stream, r_model)] = (run.t, run.x, r.x)
            row.update({f"stream error std {c}": float(np.sqrt(v)) for c, v in zip(S.measured, var)})
            row.update({f"stream error lag-1 {c}": float(a) for c, a in zip(S.measured, lag1)})
            rows.append(row)
        bar.update(1)
    bar.close()
    return StudySweep(pd.DataFrame(rows), models, examples, settings)


def _batch_or_each(model, jobs, ukfs, settings):
    """The filters of one seed in one batched call (engine "numba"; a diverged filter
    stops, the others go on); the filterpy engine runs them one by one. A diverged one: None."""
    runs = [j[3] for j in jobs]
    with warnings.catch_warnings():          # the verdicts are the runs' "healthy" column
        warnings.simplefilter("ignore", est.FilterHealthWarning)
        if settings.engine == "numba" and len(jobs) > 1:
            res = est.run_ukf_batch(model, runs[0].t, np.stack([r.u for r in runs]),
                                    np.stack([j[4] for j in jobs]), np.stack([r.x[0] for r in runs]),
                                    settings.P0, ukfs, progress=False, on_divergence="return")
            return [None if isinstance(r, est.FilterDivergedError) else r for r in res]
        out = []
        for j, u in zip(jobs, ukfs):
            try:
                out.append(est.run_ukf(model, j[3].t, j[3].u, j[4], j[3].x[0], settings.P0, u,
                                       engine=settings.engine, progress=False))
            except est.FilterDivergedError:
                out.append(None)
        return out
