"""Claim rules of chapter 04 (the unscented Kalman filter): the ``sim.*`` settings it
runs with and the ``ukf.*`` claims.

The criterion of ``ukf.tracks_single_stage`` is chosen here (the paper's Fig. 4 shows the
estimates follow the truth and states no measure): the worst state's RMSE after the
burn-in, averaged over the chapter's seeds, below :data:`TRACK_RANGE_FRACTION` of its
range, and the NEES averaged over the consistency runs inside its 95 % bounds at
:data:`NEES_INSIDE_FRACTION` of the steps or more, both on the paper's stream
(:data:`PAPER_VARIANT`); every other stream the chapter runs is an alternative judged by the
same rule.
"""
from __future__ import annotations

import numpy as np

from .. import estimate as est
from ..numtext import listed
from ..streams import PAPER_STREAM, STREAM_WORDS, look_ahead
from ..studies.noise import variant_words

#: largest RMSE / range of any state for "tracks" (5 %, chosen here)
TRACK_RANGE_FRACTION = 0.05
#: smallest fraction of steps with the run-averaged NEES inside its 95 % bounds (90 %, chosen here)
NEES_INSIDE_FRACTION = 0.9
#: the paper's set-up the verdicts are judged on: its stream (Section V-A) and the sensor's R
PAPER_VARIANT = (PAPER_STREAM, "sensor")


def tracking_evidence(streams, consistency, variant, system="single_stage", label="data-driven"):
    """The two parts of ``ukf.tracks_single_stage`` on one (stream, R model) ``variant``:
    the per-seed worst state's RMSE / range after the burn-in (from the stream table of
    :func:`pvdse_helpers.studies.estimation.stream_comparison`), their mean, and the
    fraction of steps with the run-averaged NEES inside its 95 % bounds (from the
    consistency table on the same variant); ``tracks`` when the mean is below
    :data:`TRACK_RANGE_FRACTION` and the fraction at least :data:`NEES_INSIDE_FRACTION`."""
    sel = ((streams["system"] == system) & (streams["filter"] == label)
           & (streams["stream"] == variant[0]) & (streams["R_model"] == variant[1]))
    sub = streams[sel]
    if sub.empty:
        raise ValueError(f"the stream table has no runs of {system}, {label} on {variant!r}")
    c = consistency[(consistency["system"] == system) & (consistency["filter"] == label)
                    & (consistency["stream"] == variant[0]) & (consistency["R_model"] == variant[1])]
    if c.empty:
        raise ValueError(f"the consistency table has no runs of {system}, {label} on {variant!r}")
    worst = sub["worst rmse / range"].astype(float)
    frac = float(c["NEES inside 95 % bounds"].iloc[0]) if "NEES inside 95 % bounds" in c else float("nan")
    mean_nees = float(c["mean NEES"].iloc[0]) if "mean NEES" in c else float("nan")
    close = bool(worst.mean() < TRACK_RANGE_FRACTION)
    consistent = bool(frac >= NEES_INSIDE_FRACTION)
    return {"samples": worst.tolist(), "seeds": sub["seed"].tolist(), "mean": float(worst.mean()),
            "std": float(worst.std()) if len(worst) > 1 else 0.0, "largest": float(worst.max()),
            "largest state": sub.loc[worst.idxmax(), "worst state"], "nees_inside": frac,
            "mean_nees": mean_nees, "close": close, "consistent": consistent,
            "tracks": close and consistent}


def tracking_words(ev, alternatives=None) -> str:
    """``ukf.tracks_single_stage``'s verdict on its evidence (:func:`tracking_evidence`) as a
    clause of the pages: each part of the criterion with its value, the verdict, and the
    alternatives (``{label: verdict}``, or a record's ``{label: {"value": ...}}``) that give
    the other one."""
    close = (f"keeps the worst single-stage state's RMSE at {100 * ev['mean']:.2g} % of its range "
             f"({'below' if ev['close'] else 'not below'} the criterion's {100 * TRACK_RANGE_FRACTION:g} %)")
    nees = (f"its NEES is inside its 95 % bounds at {100 * ev['nees_inside']:.0f} % of the steps "
            f"({'at least' if ev['consistent'] else 'below'} the criterion's {100 * NEES_INSIDE_FRACTION:g} %)")
    text = f"{close} and {nees}, so it {'meets' if ev['tracks'] else 'does not meet'} the book's tracking criterion"
    alts = {k: (v["value"] if isinstance(v, dict) else v) for k, v in dict(alternatives or {}).items()}
    flips = [k for k, v in alts.items() if bool(v) != ev["tracks"]]
    if flips:
        quoted = listed(f"\u201c{f}\u201d" for f in flips)       # a label may hold a ';'
        text += f" (it {'does not' if ev['tracks'] else 'does'} with {quoted})"
    return text


def tracking_facts(streams, consistency, record) -> dict:
    """``tracking_words`` (:func:`tracking_words`) of the tracking claim's ``record`` on the
    paper's set-up (:data:`PAPER_VARIANT`) and its alternatives, for the pages (the intro
    reads it)."""
    return {"tracking_words": tracking_words(tracking_evidence(streams, consistency, PAPER_VARIANT),
                                             record["alternatives"])}


def _evidence_text(ev):
    parts = []
    parts.append(f"worst state's RMSE/range {ev['mean']:.3g} over the seeds (std {ev['std']:.2g}, largest "
                 f"{ev['largest']:.3g} on {ev['largest state']}; "
                 f"{'below' if ev['close'] else 'not below'} {100 * TRACK_RANGE_FRACTION:g} %)")
    parts.append(f"NEES inside its bounds at {100 * ev['nees_inside']:.0f} % of the steps (mean NEES "
                 f"{ev['mean_nees']:.3g}; {'at least' if ev['consistent'] else 'below'} "
                 f"{100 * NEES_INSIDE_FRACTION:g} %)")
    return ", ".join(parts)


def record_pmu_period(rec, cfg):
    """``sim.pmu_period``: the headline filters take PMU samples at ``cfg.pmu_period``
    interpolated to dt. On the paper's stream the ledger's rule judges the period (the
    paper's 0.01 s); on any other stream the claim differs whatever the period, since the
    filters then do not take interpolated PMU samples."""
    if cfg.stream == PAPER_STREAM:
        return rec.record("sim.pmu_period", cfg.pmu_period,
                          note=("the headline runs take PMU samples interpolated to dt, as the paper "
                                f"(non-causal: {1e3 * look_ahead(PAPER_STREAM, cfg.pmu_period):g} ms of "
                                "look-ahead); every other stream is compared in the chapter's stream table"))
    return rec.record("sim.pmu_period", cfg.pmu_period, status="differs",
                      note=(f"this run's headline filters take the stream '{STREAM_WORDS[cfg.stream]}', not "
                            "the paper's interpolated PMU samples; the chapter's stream table shows both"))


def record_estimation_claims(rec, cfg, fits, truths, runs, consistency, settings, k0, streams, variants):
    """Record chapter 04's claims; returns the records.

    Parameters
    ----------
    rec : pvdse_helpers.paper.Recorder
    cfg
        The chapter's configuration (``dt``, ``stream``, ``pmu_period``, ``R_var``, ``burn_in``,
        ``variant``).
    fits : dict
        ``{system: IdentifiedModel}``.
    truths, runs : dict
        The main runs (:func:`pvdse_helpers.studies.estimation.main_runs`).
    consistency : pandas.DataFrame
        The table of :func:`pvdse_helpers.studies.estimation.consistency_runs`, on every
        (stream, R model) of ``streams``.
    settings : pvdse_helpers.estimate.UKFSettings
    k0 : int
        First sample after the burn-in.
    streams : pandas.DataFrame
        :func:`pvdse_helpers.studies.estimation.stream_comparison` (every seed and
        variant); ``ukf.tracks_single_stage`` is judged on the paper's stream with the
        sensor's R (:data:`PAPER_VARIANT`), the other variants recorded as alternatives.
    variants : pandas.DataFrame
        :func:`pvdse_helpers.studies.estimation.variant_comparison` (the paper's literal
        sigma-point formulas beside the headline's).
    """
    out = [rec.record("sim.dt", cfg.dt, note="truth (RK4) and filter (Euler) step"),
           record_pmu_period(rec, cfg),
           rec.record("ukf.R", cfg.R_var, note="R = R_var times the 3 x 3 identity, in the filter and in the measurement noise"
                      + ("" if getattr(cfg, "R_model", "sensor") == "sensor" else
                         "; this run's headline filters add the stream's own error variance to it (R_model)"))]
    model = fits["single_stage"].model
    tr1 = truths["single_stage"]
    ukf_obj = est.make_filterpy_ukf(model, tr1.x[0], np.eye(7), settings)
    pts = ukf_obj.points_fn
    sig_ok = pts.num_sigmas() == 15 and bool(np.allclose(pts.Wm, 1 / 15)) and bool(np.allclose(pts.Wc, 1 / 15))
    # The claim's criterion is the point count and the weights; the paper's literal spread
    # sqrt(n P) (and its averaging, variant 'paper') is measured beside it and stated.
    vrow = variants.set_index(["system", "filter"]).loc[("single_stage", "data-driven")]
    diff = float(vrow["max |x_julier - x_paper| / range"])
    nees_cols = [c for c in variants.columns if c.startswith("mean NEES (")]
    spread = (f"sqrt({7 + pts.kappa:g} P), the paper's sqrt(7 P) in its literal formulas (variant 'paper')"
              if cfg.variant == "julier" else "sqrt(7 P), the paper's (variant 'paper')")
    out.append(rec.record(
        "ukf.sigma_points", sig_ok, status="reproduced" if sig_ok else "differs",
        note=(f"{pts.num_sigmas()} points of weight 1/{pts.num_sigmas()} each"
              if sig_ok else f"{pts.num_sigmas()} points, weights {pts.Wm.min():.4g} to {pts.Wm.max():.4g}")
             + f" (filterpy JulierSigmaPoints(7, kappa={pts.kappa})); the spread is {spread}: the other "
               f"variant changes the single-stage data-driven estimate by at most {100 * diff:.2g} % of a "
               "state's range after the burn-in; mean NEES on the headline stream "
             + ", ".join(f"{float(vrow[c]):.3g} {c.replace('mean NEES ', '')}" for c in nees_cols),
        quantity=f"largest |x_julier - x_paper| / range, single-stage data-driven filter: {diff:.3g}"))
    xs, us = tr1.x[100], tr1.u[100]
    euler_ok = bool(np.allclose(ukf_obj.fx(xs, cfg.dt, us), xs + cfg.dt * model.rhs(xs, us), rtol=1e-14))
    out.append(rec.record("ukf.euler", euler_ok, note="fx(x, dt, u) equals x + dt * identified rhs(x, u)"))
    keys = list(dict.fromkeys(zip(streams["stream"], streams["R_model"])))
    head = PAPER_VARIANT if PAPER_VARIANT in keys else keys[0]
    ev = {k: tracking_evidence(streams, consistency, k) for k in keys}
    h = ev[head]
    others = "; ".join(f"{variant_words(*k)}: {'tracks' if e['tracks'] else 'does not track'} ({_evidence_text(e)})"
                       for k, e in ev.items() if k != head)
    over = [s for s, v in zip(h["seeds"], h["samples"]) if v >= TRACK_RANGE_FRACTION]
    out.append(rec.record(
        "ukf.tracks_single_stage", h["tracks"],
        note=f"criterion chosen here: the worst state's RMSE after {cfg.burn_in:g} s, averaged over "
             f"{len(h['samples'])} seeds, below {100 * TRACK_RANGE_FRACTION:g} % of its range, and the "
             f"NEES averaged over the consistency runs inside its 95 % bounds at "
             f"{100 * NEES_INSIDE_FRACTION:g} % of the steps or more, both on the paper's set-up "
             f"({variant_words(*head)}): " + _evidence_text(h)
             + (f"; seeds above {100 * TRACK_RANGE_FRACTION:g} %: " + ", ".join(map(str, over)) if over else "")
             + ("; on the other streams: " + others if others else ""),
        # each seed's worst RMSE / range: its spread (the NEES part is judged on the runs
        # averaged over the seeds, so a seed alone has no verdict of the claim)
        samples=h["samples"],
        alternatives={variant_words(*k): e["tracks"] for k, e in ev.items() if k != head},
        quantity=f"{variant_words(*head)}: " + _evidence_text(h)))
    return out
