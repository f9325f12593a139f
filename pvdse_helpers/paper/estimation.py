"""Claim rules of chapter 04 (the unscented Kalman filter): the ``sim.*`` settings it
runs with and the ``ukf.*`` claims.

The criterion of ``ukf.tracks_single_stage`` is chosen here (the paper's Fig. 4 shows the
estimates follow the truth and states no measure): every state's RMSE after the burn-in
below :data:`TRACK_RANGE_FRACTION` of its range, and the run-averaged NEES inside its 95 %
bounds at :data:`NEES_INSIDE_FRACTION` of the steps or more.
"""
from __future__ import annotations

import numpy as np

from .. import estimate as est
from .. import metrics
from ..streams import PAPER_STREAM, STREAM_WORDS, look_ahead
from ..systems import get_system

#: largest RMSE / range of any state for "tracks" (5 %, chosen here)
TRACK_RANGE_FRACTION = 0.05
#: smallest fraction of steps with the run-averaged NEES inside its 95 % bounds (90 %, chosen here)
NEES_INSIDE_FRACTION = 0.9


def record_estimation_claims(rec, cfg, fits, truths, runs, consistency, settings, k0):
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
        The table of :func:`pvdse_helpers.studies.estimation.consistency_runs`.
    settings : pvdse_helpers.estimate.UKFSettings
    k0 : int
        First sample after the burn-in.
    """
    out = [rec.record("sim.dt", cfg.dt, note="truth (RK4) and filter (Euler) step"),
           rec.record("sim.pmu_period", cfg.pmu_period,
                      status="reproduced" if cfg.stream == PAPER_STREAM else "differs",
                      note=("the headline runs take PMU samples interpolated to dt, as the paper "
                            f"(non-causal: {1e3 * look_ahead(PAPER_STREAM, cfg.pmu_period):g} ms of look-ahead); "
                            "every other stream is compared in the chapter's stream table")
                      if cfg.stream == PAPER_STREAM
                      else (f"this run's headline filters take the stream '{STREAM_WORDS[cfg.stream]}', not "
                            "the paper's interpolated PMU samples; the chapter's stream table shows both")),
           rec.record("ukf.R", cfg.R_var, note="R = R_var times the 3 x 3 identity, in the filter and in the measurement noise")]
    model = fits["single_stage"].model
    tr1 = truths["single_stage"]
    ukf_obj = est.make_filterpy_ukf(model, tr1.x[0], np.eye(7), settings)
    pts = ukf_obj.points_fn
    sig_ok = pts.num_sigmas() == 15 and bool(np.allclose(pts.Wm, 1 / 15)) and bool(np.allclose(pts.Wc, 1 / 15))
    # The weights are the paper's (2n + 1 equal ones); the spread is the claim's other half:
    # the Julier set spreads by sqrt((n + kappa) P), the paper's eq. (17) by sqrt(n P), which
    # only the literal 'paper' variant uses.
    paper_spread = cfg.variant == "paper"
    out.append(rec.record(
        "ukf.sigma_points", sig_ok, status="reproduced" if sig_ok and paper_spread else "differs",
        note=(f"weights as the paper's: {pts.num_sigmas()} points of weight 1/{pts.num_sigmas()} each"
              if sig_ok else f"{pts.num_sigmas()} points, weights {pts.Wm.min():.4g} to {pts.Wm.max():.4g}")
             + f" (filterpy JulierSigmaPoints(7, kappa={pts.kappa})); "
             + ("the spread is the paper's sqrt(n P) (variant 'paper')" if paper_spread else
                f"the spread is sqrt((n + kappa) P) = sqrt({7 + pts.kappa:g} P), not the paper's sqrt(n P): "
                "the headline filter is the 'julier' variant, the paper's literal formulas are the "
                "'paper' variant, compared in the chapter")))
    xs, us = tr1.x[100], tr1.u[100]
    euler_ok = bool(np.allclose(ukf_obj.fx(xs, cfg.dt, us), xs + cfg.dt * model.rhs(xs, us), rtol=1e-14))
    out.append(rec.record("ukf.euler", euler_ok, note="fx(x, dt, u) equals x + dt * identified rhs(x, u)"))
    per = metrics.per_state_errors(tr1.x, runs[("single_stage", "data-driven")].x,
                                   get_system("single_stage").states, start=k0)
    row = consistency.set_index(["system", "filter"]).loc[("single_stage", "data-driven")]
    close = bool((per["rmse / range"] < TRACK_RANGE_FRACTION).all())
    consistent = bool(row.get("NEES inside 95 % bounds", 0) >= NEES_INSIDE_FRACTION)
    out.append(rec.record(
        "ukf.tracks_single_stage", close and consistent,
        quantity={"name": "largest RMSE / range of a state", "value": float(per["rmse / range"].max()),
                  "at_most": TRACK_RANGE_FRACTION},
        note=f"criterion chosen here: every state's RMSE after {cfg.burn_in:g} s below "
             f"{100 * TRACK_RANGE_FRACTION:g} % of its range "
             f"(worst {per['rmse / range'].max():.3g}, {per['rmse / range'].idxmax()}) and the run-averaged NEES "
             f"inside its 95 % bounds at {100 * NEES_INSIDE_FRACTION:g} % of the steps or more "
             f"({row.get('NEES inside 95 % bounds', float('nan')):.2f}); the RMSE from the headline run "
             f"({STREAM_WORDS[cfg.stream]}), the NEES from the "
             "every-step consistency runs"))
    return out
