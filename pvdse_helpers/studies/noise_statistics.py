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
are known. The measurements are not PMU samples interpolated to the step: those carry
noise correlated over a PMU period, whose covariance is not R.
"""
from __future__ import annotations

import warnings

import numpy as np

from .. import estimate as est
from ..identify import identify_system
from ..simulate import Excitation, measure, simulate
from ..systems import PVParams, get_system
from ..timeseries import window_mask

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
        r = simulate(system, t_end=horizon, dt=cfg.dt, params=params, excitation=Excitation(seed=s + 10),
                     process_noise=cfg.q_truth, seed=s, progress=False)
        runs.append(r)
        ys.append(measure(r, names=get_system(system).measured, R=cfg.R_var, seed=s + 100))
    return runs, ys


def initial_estimates(runs, seed, p0=1.0):
    """``x0`` drawn from ``N(x_true(0), p0 I)`` for each run, so the NEES starts consistent."""
    rng = np.random.default_rng(seed + 2000)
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
    from ..microgrid.estimation import euler_residual_cov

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


def misspecification_study(cfg, models, params=None):
    """Every filter of the comparison on ``cfg.n_seeds`` records per system.

    (a) Q and R fixed at ``fq Q*`` and ``fr R_var`` for every pair of factors of
    ``cfg.factors``, ``Q*`` the true Q of the filter (:func:`one_step_Q`); (b) each
    adaptive method of ``cfg.methods`` started from the same pairs; (c) the fixed filter
    at factors (1, 1), the bound.

    Returns
    -------
    runs : pandas.DataFrame
        One row per filter: system, model, filter (``"fixed"`` or the method), Q and R
        factors, seed, the errors of the measured and unmeasured states, NEES / n, NIS /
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
    import pandas as pd

    seeds = list(range(cfg.seed, cfg.seed + cfg.n_seeds))
    rows, examples = [], {}
    big, small = max(cfg.factors), min(cfg.factors)
    for name in cfg.systems:
        runs, ys = truth_records(cfg, name, cfg.t_estimate, seeds, params)
        x0 = initial_estimates(runs, cfg.seed)
        n = get_system(name).n
        for label in MODEL_LABELS:
            model = models[(name, label)]
            q_true = [one_step_Q(model, r) for r in runs]
            pairs = [(fq, fr) for fq in cfg.factors for fr in cfg.factors]
            for filt in ("fixed",) + tuple(cfg.methods):
                settings, keys = [], []
                for fq, fr in pairs:
                    for j, s in enumerate(seeds):
                        settings.append(est.UKFSettings(dt=cfg.dt, Q=fq * q_true[j], R=fr * cfg.R_var,
                                                        adapt="none" if filt == "fixed" else filt,
                                                        adapt_forgetting=cfg.adapt_forgetting,
                                                        adapt_window=cfg.adapt_window))
                        keys.append((fq, fr, s))
                results = _batch(model, runs, ys, x0, settings)
                for (fq, fr, s), res in zip(keys, results):
                    j = seeds.index(s)
                    rows.append({"system": name, "model": label, "filter": filt, "Q factor": fq,
                                 "R factor": fr, "seed": s,
                                 **_row(res, runs[j], cfg, n, np.diag(q_true[j]))})
                    if s == seeds[0] and fq == big and fr == small:
                        examples[(name, label, filt)] = res
                    if s == seeds[0] and filt == "fixed" and fq == 1 and fr == 1:
                        examples[(name, label, "true Q, R")] = res
    df = pd.DataFrame(rows)
    err = df["error measured [V]"] + df["error unmeasured [A]"]
    bound = df[(df["filter"] == "fixed") & (df["Q factor"] == 1) & (df["R factor"] == 1)]
    ref = bound.set_index(["system", "model", "seed"])
    bound_err = ref["error measured [V]"] + ref["error unmeasured [A]"]
    df["ratio"] = err.to_numpy() / bound_err.loc[list(zip(df.system, df.model, df.seed))].to_numpy()
    return df, examples, runs[0].t


def method_summary(runs):
    """Per filter (fixed and each method), over systems, models, seeds and every
    mis-specified pair of factors (all but (1, 1)): the geometric mean of the error
    ratio to the bound, the mean |log10(NEES / n)| (0 when consistent), the median
    convergence times with the share of filters that never converged, and the median
    ratios of the final adapted Q and R to the true ones."""
    import pandas as pd

    d = runs[(runs["Q factor"] != 1) | (runs["R factor"] != 1)]
    out = {}
    for filt, g in d.groupby("filter", sort=False):
        row = {"error ratio (geometric mean)": float(np.exp(np.mean(np.log(g["ratio"])))),
               "|log10 NEES/n|": float(np.mean(np.abs(np.log10(g["NEES / n"]))))}
        for c in ("Q converged [s]", "R converged [s]"):
            if c in g and g[c].notna().any():
                row[f"{c} (median)"] = float(np.nanmedian(g[c]))
                row[f"{c[0]} never converged"] = float(g[c].isna().mean())
        for c in ("Q end / true", "R end / true"):
            if c in g:
                row[f"{c} (median)"] = float(np.median(g[c]))
        out[filt] = row
    return pd.DataFrame(out).T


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
    import pandas as pd

    seeds = list(range(cfg.seed + 500, cfg.seed + 500 + cfg.n_seeds))
    rows = []
    for name in cfg.systems:
        runs, ys = truth_records(cfg, name, cfg.t_robust, seeds, params)
        x0 = initial_estimates(runs, cfg.seed + 500)
        n = get_system(name).n
        rng = np.random.default_rng(cfg.seed + 700)
        bad = {"dropouts": [with_dropouts(y, r.t, rng, cfg.pmu_period, cfg.frame_loss,
                                          rng.uniform(cfg.pmu_period, cfg.max_gap))
                            for y, r in zip(ys, runs)],
               "outliers": [with_outliers(y, rng, cfg.outlier_share, (10, 50), np.sqrt(cfg.R_var))
                            for y in ys]}
        for scenario, yb in bad.items():
            for robust in est.ROBUST:
                settings = [est.UKFSettings(dt=cfg.dt, Q=cfg.q_truth, R=cfg.R_var, robust=robust)] * len(seeds)
                for s, run, res in zip(seeds, runs, _batch(models[(name, "data-driven")], runs, yb, x0, settings)):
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
    runs, ys = truth_records(cfg, name, horizon, [cfg.seed + 900], params)
    y = ys[0].copy()
    gap = window_mask(runs[0].t, 0.2, 0.2 + cfg.long_gap)
    y[gap] = np.nan
    res = _batch(models[(name, "data-driven")], runs, [y], initial_estimates(runs, cfg.seed + 900),
                 [est.UKFSettings(dt=cfg.dt, Q=cfg.q_truth, R=cfg.R_var)])[0]
    return res, runs[0]


# --------------------------------------------------------------------- microgrid
def microgrid_case(cfg, method):
    """The seven units' local filters on the physics model of each unit (no events,
    ``cfg.t_microgrid`` long), R off by ``cfg.mg_R_factor``: fixed, adapted (R only,
    ``method``) and the bound with the true R.

    The units' models are their exact plants, not identified ones: the local
    identification of chapter 08 alone takes longer than this chapter's budget. The
    truth carries process noise ``cfg.q_truth`` per step; every filter's Q is the true
    one of its unit (:func:`one_step_Q`), and only R is adapted.

    Returns
    -------
    pandas.DataFrame
        One row per unit and filter: the errors, NEES / n, NIS / m and the R
        convergence time [s]; ``ratio`` the error over the bound's.
    """
    import pandas as pd

    from .. import microgrid as mg
    from ..microgrid.estimation import MEASURED, _unit_inputs

    grid = mg.Microgrid(mg.load_feeder())
    run = grid.simulate(cfg.t_microgrid, dt=cfg.dt, events=mg.NO_EVENTS, process_noise=cfg.q_truth,
                        seed=cfg.seed, progress=False)
    lf = mg.LocalFilter(R_var=cfg.R_var, Q=cfg.q_truth, seed=cfg.seed)
    unit_params = mg.per_unit_params(PVParams(), len(run.feeder.unit_names))
    filters = {"fixed": dict(R=cfg.mg_R_factor * cfg.R_var),
               method: dict(R=cfg.mg_R_factor * cfg.R_var, adapt=method, adapt_noise="R",
                            adapt_forgetting=cfg.adapt_forgetting, adapt_window=cfg.adapt_window),
               "true R": dict(R=cfg.R_var)}
    rows = []
    for name in run.feeder.unit_names:
        i, res, y, x0, _ = _unit_inputs(run, None, lf, name)
        kind = run.feeder.units[i].kind
        model = get_system(kind).true_model(unit_params[i])
        q_true = one_step_Q(model, res)
        for filt, kw in filters.items():
            s = est.UKFSettings(dt=cfg.dt, measured=MEASURED, Q=q_true,
                                **{k: v for k, v in kw.items()})
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                r = est.run_ukf(model, run.t, res.u, y, x0, np.eye(len(res.state_names)), s,
                                x_true=res.x, progress=False)
            meas_err, unmeas_err = state_errors(r, res, cfg.burn_in)
            k = window_mask(run.t, cfg.burn_in)
            rows.append({"unit": name, "kind": kind, "filter": filt, "error measured [V]": meas_err,
                         "error unmeasured [A]": unmeas_err,
                         "NEES / n": float(np.mean(r.nees[k])) / len(res.state_names),
                         "NIS / m": float(np.nanmean(r.nis[k[1:]])) / 3,
                         "R converged [s]": (convergence_time(run.t[1:], r.R_diag, cfg.R_var)
                                             if r.R_diag is not None else float("nan"))})
    df = pd.DataFrame(rows)
    e = (df["error measured [V]"] + df["error unmeasured [A]"]).to_numpy()
    bound = dict(zip(df.unit[df["filter"] == "true R"], e[(df["filter"] == "true R").to_numpy()]))
    df["ratio"] = e / df.unit.map(bound).to_numpy()
    return df
