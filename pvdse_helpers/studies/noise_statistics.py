"""Chapter 10, unknown noise statistics and bad measurements: the filter with Q and R
mis-specified, the adaptive filter (:mod:`pvdse_helpers.estimate.adaptive`) started from
the same wrong values, and the filter given the true Q and R (the bound); then
dropouts and outlier bursts against the plain, Huber-type and gated updates, and the
seven microgrid units' local filters with a mis-specified R.

The functions take the chapter's configuration ``cfg`` (``configure("10_noise_statistics",
...)``: ``dt``, ``t_estimate``, ``burn_in``, ``q_truth``, ``R_var``, ``factors``,
``n_seeds``, ``methods``, ``t_robust``, ...), validated there and read here unchanged.
Every Monte Carlo set of filters of one system and model is one
:func:`pvdse_helpers.estimate.run_ukf_batch` call per adaptation method.

The truth carries process noise of variance ``q_truth`` per step on every state and
the measurements white noise of variance ``R_var`` at every step, so the true Q and R
are known: the chapter's stated set-up (stream ``"every_step"``). The same comparison
runs on every measurement stream of :mod:`pvdse_helpers.streams` (``stream=``); on the
PMU streams the filter's input is no longer white noise of variance ``R_var`` (the
interpolated stream's error is correlated over a PMU period and far larger), so their
"true R" is only the sensor's and their bound is the fixed filter given it.

An adaptive filter's memory is one number here, ``memory`` updates: covariance
matching's window, and Sage-Husa's forgetting factor ``b = 1 - 1 / memory`` (the same
effective memory, :func:`forgetting_of`).
"""
from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from .. import estimate as est
from .. import microgrid as mg
from .. import seeding
from ..estimate.health import MAX_GAP_S
from ..features import FeatureModel
from ..identify import identify_system
from ..microgrid.estimation import MEASURED, _unit_inputs, euler_residual_cov
from ..simulate import Excitation, measure, simulate
from ..streams import STREAM_WORDS, STREAMS, measurement_stream
from ..systems import PVParams, get_system
from ..timeseries import window_mask
from ..validation import ParameterError

MODEL_LABELS = ("data-driven", "physics")
#: an estimate of Q or R has converged once its mean variance stays within this factor of the truth's
CONVERGED_FACTOR = 2.0


def models_of(cfg, params=None) -> dict:
    """``{(system, label): FeatureModel}``: the identified model (the estimation
    chapters' set-up, seed ``cfg.seed``) and the exact plant of each system."""
    params = PVParams() if params is None else params
    out = {}
    for name in cfg.systems:
        out[(name, "data-driven")] = identify_system(name, seed=cfg.seed, params=params, dt=cfg.dt)[0].model
        out[(name, "physics")] = get_system(name).true_model(params)
    return out


def truth_records(cfg, system, horizon, seeds, params=None):
    """The excited truth runs (process noise ``cfg.q_truth`` per step) and their
    every-step measurements (variance ``cfg.R_var``), one per seed."""
    runs, ys = [], []
    for s in seeds:
        r = simulate(system, t_end=horizon, dt=cfg.dt, params=params, excitation=Excitation(seed=seeding.derive(s, "truth_excitation")),
                     process_noise=cfg.q_truth, seed=seeding.rng(s, "process_noise"), progress=False)
        runs.append(r)
        ys.append(measure(r, names=get_system(system).measured, R=cfg.R_var, seed=seeding.rng(s, "sensor_noise")))
    return runs, ys


def forgetting_of(memory):
    """Sage-Husa's forgetting factor with an effective memory of ``memory`` updates, ``1 - 1 / memory``."""
    return 1.0 - 1.0 / float(memory)


def initial_estimates(runs, seed, p0=1.0):
    """``x0`` drawn from ``N(x_true(0), p0 I)`` for each run, so the NEES starts consistent."""
    rng = seeding.rng(seed, "initial_error")
    return np.stack([r.x[0] + rng.normal(0.0, np.sqrt(p0), r.x.shape[1]) for r in runs])


def _batch(model, runs, ys, x0, settings):
    """One run_ukf_batch call over ``len(settings)`` filters; filter ``i`` runs on record
    ``i % len(runs)`` (the records repeat for every setting)."""
    B = len(settings)
    idx = [i % len(runs) for i in range(B)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", est.FilterHealthWarning)    # verdicts kept on the results
        return est.run_ukf_batch(model, runs[0].t, np.stack([runs[i].u for i in idx]),
                                 np.stack([ys[i] for i in idx]), x0[idx], 1.0, settings,
                                 x_true=np.stack([runs[i].x for i in idx]), progress=False)


def state_errors(res, run, burn_in):
    """RMS error of the measured states [V] and of the unmeasured ones [A] after ``burn_in``."""
    k = window_mask(run.t, run.t[0] + burn_in)
    meas = np.isin(res.state_names, res.measured)
    e = run.x[k] - res.x[k]
    return float(np.sqrt(np.mean(e[:, meas] ** 2))), float(np.sqrt(np.mean(e[:, ~meas] ** 2)))


def convergence_time(t, estimate, true, factor=CONVERGED_FACTOR):
    """First time [s] after which the mean of ``estimate``'s entries stays within
    ``factor`` of the mean of ``true``'s (NaN when it never settles there)."""
    ratio = np.mean(estimate, axis=1) / np.mean(true)
    bad = np.flatnonzero((ratio > factor) | (ratio < 1 / factor))
    if len(bad) == 0:
        return float(t[0])
    if bad[-1] == len(ratio) - 1:
        return float("nan")
    return float(t[bad[-1] + 1])


def one_step_Q(model, run):
    """The true Q of an Euler filter with ``model`` on ``run``: the covariance of its
    one-step errors on the true states, the truth's process noise plus what the Euler
    step of the model misses (:func:`pvdse_helpers.microgrid.estimation.euler_residual_cov`)."""
    return euler_residual_cov(model, run.x, run.u, float(run.t[1] - run.t[0]))


def _row(res, run, cfg, n, q_true):
    meas_err, unmeas_err = state_errors(res, run, cfg.burn_in)
    k = window_mask(run.t, run.t[0] + cfg.burn_in)
    row = {"error measured [V]": meas_err, "error unmeasured [A]": unmeas_err,
           "NEES / n": float(np.mean(res.nees[k])) / n,
           "NIS / m": float(np.nanmean(res.nis[k[1:]])) / len(res.measured)}
    if res.Q_diag is not None:
        row["Q converged [s]"] = convergence_time(run.t[1:], res.Q_diag, q_true)
        row["R converged [s]"] = convergence_time(run.t[1:], res.R_diag, cfg.R_var)
        row["Q end / true"] = float(np.mean(res.Q_diag[-1]) / np.mean(q_true))
        row["R end / true"] = float(np.mean(res.R_diag[-1]) / cfg.R_var)
    return row


def misspecification_study(cfg, models, params=None, *, stream="every_step", t_estimate=None,
                           memories=None, filters=None, factors=None, records=None,
                           r_statistic="residual"):
    """Every filter of the comparison on ``cfg.n_seeds`` records per system.

    ``stream`` (one of :data:`pvdse_helpers.streams.STREAMS`, default every step, the
    chapter's set-up) is how the measurements reach the filters; ``t_estimate`` the
    record length [s] (default ``cfg.t_estimate``); ``memories`` the adaptive filters'
    memories in updates (default ``[cfg.adapt_window]``, Sage-Husa then at
    ``cfg.adapt_forgetting``; given, each memory sets both, :func:`forgetting_of`);
    ``filters`` the filters (default ``"fixed"`` and ``cfg.methods``); ``factors``
    default ``cfg.factors``; ``records`` ``{system: (runs, ys)}`` of
    :func:`truth_records` to reuse (their length is then the record length);
    ``r_statistic`` the adapted R's statistic (``UKFSettings.adapt_R_statistic``:
    ``"residual"``, the default, or ``"innovation"``).

    (a) Q and R fixed at ``fq Q*`` and ``fr R_var`` for every pair of factors of
    ``cfg.factors``, ``Q*`` the true Q of the filter (:func:`one_step_Q`); (b) each
    adaptive method of ``cfg.methods`` started from the same pairs; (c) the fixed filter
    at factors (1, 1), the bound.

    Returns
    -------
    runs : pandas.DataFrame
        One row per filter: system, model, filter (``"fixed"`` or the method), stream,
        memory [updates] (NaN for the fixed filter), record [s], Q and R factors, seed, the errors of the measured and unmeasured states, NEES / n, NIS /
        m (1 when consistent), the convergence times of the adapted Q and R [s], the
        final adapted Q and R over the true ones (their mean variances), and
        ``ratio``: the measured-plus-unmeasured error over the bound's on the same record.
    examples : dict
        ``{(system, model, filter): UKFResult}`` of the first seed, at Q off by the
        largest factor and R by the smallest, for the figures (and the bound, filter
        ``"true Q, R"``).
    t : ndarray
        Time grid of the records [s].
    """
    if stream not in STREAMS:
        raise ParameterError(f"parameter 'stream' must be one of {list(STREAMS)}, got {stream!r}")
    horizon = cfg.t_estimate if t_estimate is None else float(t_estimate)
    factors = list(cfg.factors if factors is None else factors)
    filters = ("fixed",) + tuple(cfg.methods) if filters is None else tuple(filters)
    if memories is None:
        memories, forget = [int(cfg.adapt_window)], {int(cfg.adapt_window): cfg.adapt_forgetting}
    else:
        memories = [int(m) for m in memories]
        forget = {m: forgetting_of(m) for m in memories}
    seeds = list(range(cfg.seed, cfg.seed + cfg.n_seeds))
    rows, examples = [], {}
    big, small = max(factors), min(factors)
    pairs = [(fq, fr) for fq in factors for fr in factors]
    for name in cfg.systems:
        runs, ys = (truth_records(cfg, name, horizon, seeds, params) if records is None
                    else records[name])
        horizon_s = float(runs[0].t[-1] - runs[0].t[0])
        ys = [measurement_stream(r.t, y, stream, cfg.pmu_period) for r, y in zip(runs, ys)]
        x0 = initial_estimates(runs, cfg.seed)
        n = get_system(name).n
        for label in MODEL_LABELS:
            model = models[(name, label)]
            q_true = [one_step_Q(model, r) for r in runs]
            for filt in filters:
                for mem in ([None] if filt == "fixed" else memories):
                    settings, keys = [], []
                    for fq, fr in pairs:
                        for j, s in enumerate(seeds):
                            if mem is None:
                                ukf = est.UKFSettings(dt=cfg.dt, Q=fq * q_true[j], R=fr * cfg.R_var)
                            else:
                                ukf = est.UKFSettings(dt=cfg.dt, Q=fq * q_true[j], R=fr * cfg.R_var, adapt=filt,
                                                      adapt_forgetting=forget[mem], adapt_window=mem,
                                                      adapt_R_statistic=r_statistic)
                            settings.append(ukf)
                            keys.append((fq, fr, s))
                    results = _batch(model, runs, ys, x0, settings)
                    for (fq, fr, s), res in zip(keys, results):
                        j = seeds.index(s)
                        rows.append({"system": name, "model": label, "filter": filt, "stream": stream,
                                     "memory": np.nan if mem is None else mem, "record [s]": horizon_s,
                                     "R statistic": "" if mem is None else r_statistic,
                                     "Q factor": fq, "R factor": fr, "seed": s,
                                     **_row(res, runs[j], cfg, n, np.diag(q_true[j]))})
                        if mem not in (None, memories[0]):
                            continue
                        if s == seeds[0] and fq == big and fr == small:
                            examples[(name, label, filt)] = res
                        if s == seeds[0] and filt == "fixed" and fq == 1 and fr == 1:
                            examples[(name, label, "true Q, R")] = res
    df = pd.DataFrame(rows)
    err = df["error measured [V]"] + df["error unmeasured [A]"]
    bound = df[(df["filter"] == "fixed") & (df["Q factor"] == 1) & (df["R factor"] == 1)]
    if bound.empty:
        raise ParameterError(f"parameter 'factors' must hold 1 and 'filters' 'fixed' (the bound), "
                             f"got {factors!r} and {list(filters)!r}")
    ref = bound.set_index(["system", "model", "seed"])
    bound_err = ref["error measured [V]"] + ref["error unmeasured [A]"]
    df["ratio"] = err.to_numpy() / bound_err.loc[list(zip(df.system, df.model, df.seed))].to_numpy()
    return df, examples, runs[0].t


def mis_specified(runs, noise=None):
    """The rows of filters started from mis-specified noise statistics: every pair of
    factors but (1, 1), or with ``noise`` ``"Q"`` or ``"R"`` those whose Q (or R) factor
    is not 1 (a filter started at the true R is no test of R's convergence)."""
    if noise is None:
        return runs[(runs["Q factor"] != 1) | (runs["R factor"] != 1)]
    return runs[runs[f"{noise} factor"] != 1]


def settling(runs, filt, noise):
    """``(median, share never)`` of ``filt``'s settling time of ``noise`` (``"Q"`` or
    ``"R"``) [s] over every filter started from a wrong ``noise`` (:func:`mis_specified`),
    a filter that never settles within its record counting as never (an infinite time):
    the median is infinite once half of them never settle."""
    g = mis_specified(runs[runs["filter"] == filt], noise)[f"{noise} converged [s]"].to_numpy(float)
    if g.size == 0:
        return float("nan"), float("nan")
    never = np.isnan(g)
    return float(np.median(np.where(never, np.inf, g))), float(never.mean())


def geometric_ratio(runs, filt, by=None):
    """Geometric mean of ``filt``'s error ratio to the bound over the mis-specified pairs
    (and systems, models, seeds); with ``by`` (a column, e.g. ``"seed"``) one value per
    group, as a pandas Series."""
    d = mis_specified(runs[runs["filter"] == filt])
    if by is None:
        return float(np.exp(np.mean(np.log(d["ratio"]))))
    return np.exp(np.log(d["ratio"]).groupby(d[by]).mean())


def nees_distance(runs, filt, by=None):
    """Mean |log10(NEES / n)| of ``filt`` over the mis-specified pairs (0: consistent;
    ``10 ** value`` the typical factor off consistency); ``by`` as in :func:`geometric_ratio`."""
    d = mis_specified(runs[runs["filter"] == filt])
    v = np.abs(np.log10(d["NEES / n"]))
    return float(v.mean()) if by is None else v.groupby(d[by]).mean()


def method_summary(runs):
    """Per filter (fixed and each method), over systems, models, seeds and every
    mis-specified pair of factors (all but (1, 1)): the geometric mean of the error
    ratio to the bound, the mean |log10(NEES / n)| (0 when consistent), the median
    settling times over the filters started from a wrong Q (or R), a never-settled one
    counting as never (:func:`settling`), with the share that never settled, and the
    median ratios of the final adapted Q and R to the true ones."""
    d = mis_specified(runs)
    out = {}
    for filt, g in d.groupby("filter", sort=False):
        row = {"error ratio (geometric mean)": geometric_ratio(runs, filt),
               "|log10 NEES/n|": nees_distance(runs, filt)}
        for q in ("Q", "R"):
            c = f"{q} converged [s]"
            if c in g and g[c].notna().any():
                row[f"{c} (median)"], row[f"{q} never converged"] = settling(runs, filt, q)
        for c in ("Q end / true", "R end / true"):
            if c in g:
                row[f"{c} (median)"] = float(np.median(g[c]))
        out[filt] = row
    return pd.DataFrame(out).T


def at_true_start(runs, filt):
    """Median final Q and R over the true ones of ``filt`` started at the true Q and R
    (factors (1, 1)): where an adaptive filter goes when nothing needs correcting."""
    d = runs[(runs["filter"] == filt) & (runs["Q factor"] == 1) & (runs["R factor"] == 1)]
    return float(np.median(d["Q end / true"])), float(np.median(d["R end / true"]))


def stream_study(cfg, models, method, params=None, headline=None):
    """The adaptive-vs-fixed comparison of :func:`misspecification_study` (the fixed
    filter and ``method``) on every measurement stream, on the same truth records.
    ``headline``: the rows already run on the every-step stream (reused). Returns the
    rows of every stream (column ``stream``)."""
    seeds = list(range(cfg.seed, cfg.seed + cfg.n_seeds))
    records = {name: truth_records(cfg, name, cfg.t_estimate, seeds, params) for name in cfg.systems}
    parts = []
    for stream in STREAMS:
        if stream == "every_step" and headline is not None:
            parts.append(headline[headline["filter"].isin(["fixed", method])])
            continue
        parts.append(misspecification_study(cfg, models, params, stream=stream, filters=("fixed", method),
                                            records=records)[0])
    return pd.concat(parts, ignore_index=True)


def stream_summary(runs, method):
    """Per stream (in words): the geometric-mean error ratio of the fixed filter and of
    ``method``, their quotient (below 1: adapting paid) and the NEES distance of both."""
    rows = {}
    for stream, g in runs.groupby("stream", sort=False):
        a, f = geometric_ratio(g, method), geometric_ratio(g, "fixed")
        rows[STREAM_WORDS[stream]] = {"adaptive": a, "fixed": f, "adaptive / fixed": a / f,
                                      "NEES distance, adaptive": nees_distance(g, method),
                                      "NEES distance, fixed": nees_distance(g, "fixed")}
    return pd.DataFrame(rows).T


def statistic_study(cfg, models, method, params=None, headline=None):
    """``method`` with its R averaging the innovation statistic (``nu^2 - Pm``) instead
    of the posterior residual, over every pair of factors on the headline records,
    beside the fixed filter (from ``headline``, the rows of :func:`misspecification_study`,
    reused with their bound): the rows of both, column ``R statistic``."""
    inn = misspecification_study(cfg, models, params, filters=("fixed", method), r_statistic="innovation")[0]
    if headline is None:
        return inn
    keep = headline[headline["filter"] == "fixed"]
    return pd.concat([keep, inn[inn["filter"] == method]], ignore_index=True)


def memory_study(cfg, models, method, params=None):
    """``method`` against the fixed filter over the memories ``cfg.memories`` [updates]
    and record lengths ``cfg.memory_records`` [s], with Q and R off by the smallest and
    largest factor of ``cfg.factors`` (and 1): the rows of every filter (columns
    ``memory``, ``record [s]``)."""
    ends = sorted({min(cfg.factors), 1.0, max(cfg.factors)})
    parts = [misspecification_study(cfg, models, params, t_estimate=T, memories=cfg.memories,
                                    filters=("fixed", method), factors=ends)[0]
             for T in cfg.memory_records]
    return pd.concat(parts, ignore_index=True)


def memory_grid(runs, method):
    """From :func:`memory_study`: per (record [s], memory [updates]) the geometric-mean
    error ratio of ``method`` over the fixed filter's on the same records (below 1:
    adapting paid), with the per-seed values (column ``per seed``)."""
    rows = []
    for T, g in runs.groupby("record [s]"):
        fixed, fixed_seed = geometric_ratio(g, "fixed"), geometric_ratio(g, "fixed", by="seed")
        for mem, h in g[g["filter"] == method].groupby("memory"):
            a = pd.concat([h, g[g["filter"] == "fixed"]])
            per_seed = geometric_ratio(a, method, by="seed") / fixed_seed
            rows.append({"record [s]": float(T), "memory": int(mem),
                         "adaptive / fixed": geometric_ratio(a, method) / fixed,
                         "per seed": per_seed.to_numpy().tolist()})
    return pd.DataFrame(rows)


def choose_method(summary, methods):
    """The adaptive method with the smallest geometric-mean error ratio; a tie (within
    1 %) goes to the one whose NEES is nearer consistent."""
    s = summary.loc[list(methods)]
    best = s["error ratio (geometric mean)"].min()
    near = s[s["error ratio (geometric mean)"] <= 1.01 * best]
    return str(near["|log10 NEES/n|"].idxmin())


def ratio_at(runs, filt, q_factor, r_factor):
    """Geometric mean of the error ratio of ``filt`` with Q and R off by the factors."""
    d = runs[(runs["filter"] == filt) & (runs["Q factor"] == q_factor) & (runs["R factor"] == r_factor)]
    return float(np.exp(np.mean(np.log(d["ratio"]))))


def ratio_grid(runs, filt):
    """The geometric-mean error ratio of ``filt`` on the grid: Q factors as rows, R factors as columns."""
    d = runs[runs["filter"] == filt].copy()
    d["log"] = np.log(d["ratio"])
    return np.exp(d.pivot_table(index="Q factor", columns="R factor", values="log"))


# --------------------------------------------------------------------- bad measurements
def with_dropouts(y, t, rng, period, frame_loss, gap_s):
    """Whole PMU frames (``period`` [s] of samples) lost with probability ``frame_loss``,
    and one gap of ``gap_s`` [s] at a random place: NaN rows."""
    y = y.copy()
    frame = np.floor((t - t[0]) / period).astype(int)
    lost = rng.random(frame.max() + 1) < frame_loss
    y[lost[frame]] = np.nan
    g = int(round(gap_s / (t[1] - t[0])))
    if g > 0:
        k = int(rng.integers(1, max(2, len(t) - g)))
        y[k:k + g] = np.nan
    return y


def with_outliers(y, rng, share, sigma_range, std, burst=5):
    """Bursts of ``burst`` samples, ``share`` of all samples, off by ``sigma_range``
    (low, high) standard deviations ``std`` in a random direction per channel; the
    bursts do not overlap."""
    y = y.copy()
    N, m = y.shape
    blocks = (N - 1) // burst                 # bursts in disjoint blocks after y[0]: none overlap
    starts = 1 + burst * rng.choice(blocks, size=max(1, min(blocks, int(share * N / burst))), replace=False)
    for s in starts:
        y[s:s + burst] += (rng.choice([-1.0, 1.0], size=(burst, m))
                           * rng.uniform(*sigma_range, (burst, m)) * std)
    return y


def robust_study(cfg, models, params=None):
    """Plain, Huber-type and gated updates on the identified model under dropouts and
    under outlier bursts (``cfg.n_seeds`` records of ``cfg.t_robust`` per system), Q and
    R the true ones.

    Returns
    -------
    runs : pandas.DataFrame
        One row per filter: system, scenario, update, seed, the errors, NEES / n, the
        health verdict, the longest measurement gap [s] and the share of samples given
        weight < 1.
    """
    records = [seeding.derive(cfg.seed, "robust_record", i) for i in range(cfg.n_seeds)]
    rows = []
    for name in cfg.systems:
        runs, ys = truth_records(cfg, name, cfg.t_robust, records, params)
        x0 = initial_estimates(runs, records[0])
        n = get_system(name).n
        rng = seeding.rng(cfg.seed, "outliers")
        bad = {"dropouts": [with_dropouts(y, r.t, rng, cfg.pmu_period, cfg.frame_loss,
                                          rng.uniform(cfg.pmu_period, cfg.max_gap))
                            for y, r in zip(ys, runs)],
               "outliers": [with_outliers(y, rng, cfg.outlier_share, (10, 50), np.sqrt(cfg.R_var))
                            for y in ys]}
        for scenario, yb in bad.items():
            for robust in est.ROBUST_UPDATES:
                settings = [est.UKFSettings(dt=cfg.dt, Q=cfg.q_truth, R=cfg.R_var, robust=robust)] * len(records)
                for s, run, res in zip(range(cfg.n_seeds), runs, _batch(models[(name, "data-driven")], runs, yb, x0, settings)):
                    meas_err, unmeas_err = state_errors(res, run, cfg.burn_in)
                    k = window_mask(run.t, run.t[0] + cfg.burn_in)
                    rows.append({"system": name, "scenario": scenario, "update": robust, "seed": s,
                                 "error measured [V]": meas_err, "error unmeasured [A]": unmeas_err,
                                 "NEES / n": float(np.mean(res.nees[k])) / n,
                                 "healthy": res.health.ok, "longest gap [s]": res.health.longest_gap_s,
                                 "down-weighted": float(np.mean(res.weight[~np.isnan(res.nis)] < 1))})
    return pd.DataFrame(rows)


def robust_gain(runs, scenario, update):
    """Mean over systems and seeds of ``update``'s error (measured plus unmeasured) over
    the plain update's on the same record."""
    d = runs[runs.scenario == scenario].copy()
    d["e"] = d["error measured [V]"] + d["error unmeasured [A]"]
    p = d.pivot_table(index=["system", "seed"], columns="update", values="e")
    return float((p[update] / p["none"]).mean())


def long_gap_run(cfg, models, params=None):
    """One filter (the first system's identified model) through a gap of ``cfg.long_gap``
    seconds, longer than the health verdict's ``max_gap_s``: its result and the record."""
    name = cfg.systems[0]
    horizon = cfg.long_gap + 0.4
    record = seeding.derive(cfg.seed, "gap_record")
    runs, ys = truth_records(cfg, name, horizon, [record], params)
    y = ys[0].copy()
    gap = window_mask(runs[0].t, 0.2, 0.2 + cfg.long_gap)
    y[gap] = np.nan
    res = _batch(models[(name, "data-driven")], runs, [y], initial_estimates(runs, record),
                 [est.UKFSettings(dt=cfg.dt, Q=cfg.q_truth, R=cfg.R_var)])[0]
    return res, runs[0]


# --------------------------------------------------------------------- microgrid
def microgrid_run(cfg):
    """The microgrid's truth run of :func:`microgrid_case` (no events, ``cfg.t_microgrid``,
    process noise ``cfg.q_truth``), to share between its cases."""
    grid = mg.Microgrid(mg.load_feeder())
    return grid.simulate(cfg.t_microgrid, dt=cfg.dt, events=mg.NO_EVENTS, process_noise=cfg.q_truth,
                         seed=cfg.seed, progress=False)


def microgrid_case(cfg, method, stream="every_step", memory=None, run=None):
    """The seven units' local filters on the physics model of each unit (no events,
    ``cfg.t_microgrid`` long), R off by ``cfg.mg_R_factor``: fixed, adapted (R only,
    ``method``) and the bound with the true R.

    The units' models are their exact plants, not identified ones: the local
    identification of chapter 08 alone takes longer than this chapter's budget. The
    truth carries process noise ``cfg.q_truth`` per step; every filter's Q is the true
    one of its unit (:func:`one_step_Q`), and only R is adapted. ``stream``: how the
    measurements reach the filters (default every step, the chapter's set-up);
    ``memory``: the adaptation's memory in updates (default ``cfg.adapt_window``, Sage-Husa
    at ``cfg.adapt_forgetting``; given, both from it, :func:`forgetting_of`); ``run``:
    :func:`microgrid_run`'s record to reuse.

    Returns
    -------
    pandas.DataFrame
        One row per unit and filter: the errors, NEES / n, NIS / m and the R
        convergence time [s]; ``ratio`` the error over the bound's.
    """
    run = microgrid_run(cfg) if run is None else run
    lf = mg.LocalFilter(R_var=cfg.R_var, Q=cfg.q_truth, seed=cfg.seed, stream=stream, pmu_period=cfg.pmu_period)
    window, forgetting = ((cfg.adapt_window, cfg.adapt_forgetting) if memory is None
                          else (int(memory), forgetting_of(memory)))
    unit_params = mg.per_unit_params(PVParams(), len(run.feeder.unit_names))
    # each filter's UKFSettings, given a unit's process-noise Q
    filters = {"fixed": lambda Q: est.UKFSettings(dt=cfg.dt, measured=MEASURED, Q=Q, R=cfg.mg_R_factor * cfg.R_var),
               method: lambda Q: est.UKFSettings(dt=cfg.dt, measured=MEASURED, Q=Q, R=cfg.mg_R_factor * cfg.R_var,
                                                 adapt=method, adapt_noise="R", adapt_forgetting=forgetting,
                                                 adapt_window=window),
               "true R": lambda Q: est.UKFSettings(dt=cfg.dt, measured=MEASURED, Q=Q, R=cfg.R_var)}
    units = {}
    for name in run.feeder.unit_names:
        i, res, y, x0, _ = _unit_inputs(run, None, lf, name)
        kind = run.feeder.units[i].kind
        model = get_system(kind).true_model(unit_params[i])
        units[name] = (kind, model, res, y, x0, one_step_Q(model, res))
    rows = []
    for kind in dict.fromkeys(u[0] for u in units.values()):       # one batch per kind and filter
        names = [n for n, u in units.items() if u[0] == kind]
        group = [units[n] for n in names]
        for filt, ukf_settings in filters.items():
            settings = [ukf_settings(g[5]) for g in group]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                results = est.run_ukf_batch([g[1] for g in group], run.t, np.stack([g[2].u for g in group]),
                                            np.stack([g[3] for g in group]), np.stack([g[4] for g in group]),
                                            np.eye(len(group[0][2].state_names)), settings,
                                            x_true=np.stack([g[2].x for g in group]), progress=False)
            for name, g, r in zip(names, group, results):
                res = g[2]
                meas_err, unmeas_err = state_errors(r, res, cfg.burn_in)
                k = window_mask(run.t, cfg.burn_in)
                rows.append({"unit": name, "kind": kind, "filter": filt, "error measured [V]": meas_err,
                             "error unmeasured [A]": unmeas_err,
                             "NEES / n": float(np.mean(r.nees[k])) / len(res.state_names),
                             "NIS / m": float(np.nanmean(r.nis[k[1:]])) / 3,
                             "R converged [s]": (convergence_time(run.t[1:], r.R_diag, cfg.R_var)
                                                 if r.R_diag is not None else float("nan"))})
    order = {n: j for j, n in enumerate(run.feeder.unit_names)}
    rows.sort(key=lambda r: (order[r["unit"]], list(filters).index(r["filter"])))
    df = pd.DataFrame(rows)
    e = (df["error measured [V]"] + df["error unmeasured [A]"]).to_numpy()
    bound = dict(zip(df.unit[df["filter"] == "true R"], e[(df["filter"] == "true R").to_numpy()]))
    df["ratio"] = e / df.unit.map(bound).to_numpy()
    return df


# --------------------------------------------------------------------- why the estimators go where they go
def start_spread(runs, filt):
    """How much ``filt``'s final Q depends on where Q started: per system, model, seed
    and R factor, the largest over the smallest final Q among the Q factors; the median
    of those (1: the start is forgotten)."""
    d = runs[runs["filter"] == filt]
    g = d.groupby(["system", "model", "seed", "R factor"])["Q end / true"]
    return float(np.median(g.max() / g.min()))


def residual_statistic(res, y, burn_in=0.0):
    """Mean over the updates after ``burn_in`` and the channels of the R statistic both
    estimators average, ``eps^2 + P_mm`` (``eps = y - x_post[measured]``), over the
    filter's own R at that step: 1 wherever the statistic only reproduces the R it was
    given, whatever the true R."""
    meas = [list(res.state_names).index(m) for m in res.measured]
    k = window_mask(res.t, res.t[0] + burn_in)[1:]
    eps = (y[1:] - res.x[1:, meas])[k]
    r = eps ** 2 + res.P_diag[1:, meas][k]
    R = res.R_diag[k] if res.R_diag is not None else None
    ok = np.all(np.isfinite(r), axis=1)
    return float(np.mean(r[ok] / R[ok]))


#: the linear check's noise variances per step: Q of the two states, R of the two channels
LINEAR_Q = (1e-2, 4e-3)
LINEAR_R = (1e-1, 5e-2)


def linear_record(n_steps=20000, seed=0):
    """Two coupled, damped states, both measured, driven by a sine and white process
    noise of the variances :data:`LINEAR_Q` per Euler step of 0.01 s, measured with
    white noise of :data:`LINEAR_R`: a system whose true Q and R are exactly known.
    Returns ``(model, t, u, x, y)``."""
    dt = 0.01
    m = FeatureModel.from_terms(("a", "b"), ("u",), {"a": {"a": -1.0, "u": 1.0}, "b": {"b": -2.0, "a": 1.0}})
    rng = np.random.default_rng(seed)
    q, r = np.array(LINEAR_Q), np.array(LINEAR_R)
    t = np.arange(n_steps) * dt
    u = np.sin(t)[:, None]
    A, B = np.array([[-1.0, 0.0], [1.0, -2.0]]), np.array([1.0, 0.0])    # the model's terms, as matrices
    F = np.eye(2) + dt * A
    w = rng.normal(0, np.sqrt(q), (n_steps, 2))
    x = np.zeros((n_steps, 2))
    for k in range(1, n_steps):
        x[k] = F @ x[k - 1] + dt * B * u[k - 1, 0] + w[k]
    y = x + rng.normal(0, np.sqrt(r), (n_steps, 2))
    return m, t, u, x, y


def linear_check(methods, starts=((1.0, 1.0), (100.0, 0.01)), seeds=(0, 1, 2), n_steps=20000, memory=1000):
    """Each adaptive method adapting Q and R together on :func:`linear_record`, started
    at the true Q and R and at the ``starts`` (Q factor, R factor): per method and start,
    the median over ``seeds`` of the final Q and R over the true ones (the entry farthest
    from 1 of each, as a factor: 1 when exact) and of the mean NIS / m over the second
    half of the record (1: innovations consistent with the filter's own S).

    Returns
    -------
    pandas.DataFrame
        Columns method, Q factor, R factor, ``"Q off [factor]"``, ``"R off [factor]"``, ``"NIS / m"``.
    """
    q, r = np.array(LINEAR_Q), np.array(LINEAR_R)
    rows = []
    recs = [linear_record(n_steps, s) for s in seeds]
    for method in methods:
        for fq, fr in starts:
            settings = [est.UKFSettings(dt=0.01, measured=("a", "b"), Q=np.diag(fq * q), R=np.diag(fr * r),
                                        adapt=method, adapt_window=memory,
                                        adapt_forgetting=forgetting_of(memory))] * len(seeds)
            m = recs[0][0]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                res = est.run_ukf_batch(m, recs[0][1], np.stack([c[2] for c in recs]),
                                        np.stack([c[4] for c in recs]), np.stack([c[3][0] for c in recs]),
                                        1.0, settings, progress=False)
            off = lambda v, true: float(np.max(np.abs(np.log(v / true))))       # noqa: E731
            rows.append({"method": method, "Q factor": fq, "R factor": fr,
                         "Q off [factor]": float(np.exp(np.median([off(z.Q_diag[-1], q) for z in res]))),
                         "R off [factor]": float(np.exp(np.median([off(z.R_diag[-1], r) for z in res]))),
                         "NIS / m": float(np.median([np.nanmean(z.nis[n_steps // 2:]) / 2 for z in res]))})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------- the facts the page states
def lock_facts(examples, y, cfg) -> dict:
    """Where covariance matching locks, on the first record of the first system's exact
    plant (``examples``: ``{method: result}`` of :func:`misspecification_study`'s examples,
    ``y`` that record's measurements), by glue name: its R statistic over its own R
    (:func:`residual_statistic`, ``lock_matching``), its mean NIS over the three
    measured channels (``lock_nis``) and its final R over the true one (``lock_r_end``);
    NaN when covariance matching did not run."""
    if "matching" not in examples:
        return dict.fromkeys(("lock_matching", "lock_nis", "lock_r_end"), float("nan"))
    m = examples["matching"]
    return {"lock_matching": residual_statistic(m, y, cfg.burn_in), "lock_nis": float(np.nanmean(m.nis)) / 3,
            "lock_r_end": float(np.mean(m.R_diag[-1]) / cfg.R_var)}


def linear_facts(lin) -> dict:
    """:func:`linear_check`'s table ``lin`` by glue name: each method's final Q and R off
    the truth started at the truth and at the wrong start (``lin_q_<method>_true``,
    ``lin_r_<method>_wrong``, ...), and the smallest and largest NIS / m."""
    out = {}
    for method, fq, q_off, r_off in zip(lin["method"], lin["Q factor"], lin["Q off [factor]"], lin["R off [factor]"]):
        at = "true" if fq == 1 else "wrong"
        out[f"lin_q_{method}_{at}"] = q_off
        out[f"lin_r_{method}_{at}"] = r_off
    out["lin_nis_min"] = float(lin["NIS / m"].min())
    out["lin_nis_max"] = float(lin["NIS / m"].max())
    return out


def statistic_facts(inn_runs, runs, method, big, small) -> dict:
    """R adapted from the innovation (:func:`statistic_study`'s ``inn_runs``) against the
    posterior residual (``runs``, the headline), by glue name: the geometric-mean error
    ratio, the ratio at the corner (Q ``big`` times, R ``small`` times the truth) of both,
    the corner's median final R over the true one, the share of filters whose R never
    settled [%], and whether that final R sits on the adaptation's floor (words)."""
    corner = inn_runs[(inn_runs["filter"] == method) & (inn_runs["Q factor"] == big)
                      & (inn_runs["R factor"] == small)]
    r_end = float(np.median(corner["R end / true"]))
    # at the floor (a fraction adapt_floor of the start) only when the statistic averaged below it
    at_floor = np.isclose(r_end, est.UKFSettings().adapt_floor * small, rtol=1e-6)
    return {"inn_ratio": geometric_ratio(inn_runs, method), "inn_corner": ratio_at(inn_runs, method, big, small),
            "corner_best": ratio_at(runs, method, big, small), "inn_r_end": r_end,
            "inn_never": 100 * settling(inn_runs, method, "R")[1],
            "inn_floor_words": ", on its floor: with Q too large the predicted variance Pm exceeds the "
                               "innovation's square, and the statistic is negative" if at_floor else ""}


def stream_facts(summary) -> dict:
    """:func:`stream_summary`'s adaptive over fixed error on each stream, by glue name
    (``stream_q_<stream>``)."""
    return {f"stream_q_{s}": float(summary.loc[words, "adaptive / fixed"]) for s, words in STREAM_WORDS.items()}


#: the columns of :func:`robust_means`
ROBUST_COLUMNS = ["error measured [V]", "error unmeasured [A]", "NEES / n", "down-weighted", "longest gap [s]"]


def robust_means(runs):
    """:func:`robust_study`'s rows averaged over systems and seeds, one row per
    (scenario, update)."""
    return runs.groupby(["scenario", "update"])[ROBUST_COLUMNS].mean()


def robust_facts(runs) -> dict:
    """The robust updates' error over the plain one's (:func:`robust_gain`) under each
    kind of bad measurements, by glue name (``gain_<update>_<scenario>``)."""
    return {f"gain_{update}_{scen}": robust_gain(runs, scen, update)
            for update in ("huber", "gate") for scen in ("outliers", "dropouts")}


def gap_facts(res) -> dict:
    """The health verdict on :func:`long_gap_run`'s filter ``res`` by glue name: passes or
    fails, the longest gap [s], the limit ``max_gap_s`` [s] and what it finds, in words."""
    h = res.health
    spans = ", ".join(f"from {a:.2f} s to {b:.2f} s" for a, b in h.gaps)
    return {"gap_ok": "passes" if h.ok else "fails", "gap_len": h.longest_gap_s, "max_gap_s": MAX_GAP_S,
            "gap_finding": f"it finds the measurements missing for longer than {MAX_GAP_S:g} s {spans}"
            if h.gaps else f"it finds no gap longer than {MAX_GAP_S:g} s"}


def microgrid_alternatives(cfg, method, run) -> dict:
    """:func:`microgrid_case` on the PMU streams and with the other memories of
    ``cfg.memories``, on the same truth run ``run``: the microgrid claim's alternatives,
    by label (the stream in words, ``"memory <m> updates"``)."""
    return {**{STREAM_WORDS[sn]: microgrid_case(cfg, method, stream=sn, run=run) for sn in STREAM_WORDS
               if sn != "every_step"},
            **{f"memory {m:g} updates": microgrid_case(cfg, method, memory=m, run=run) for m in cfg.memories
               if m != cfg.adapt_window}}
