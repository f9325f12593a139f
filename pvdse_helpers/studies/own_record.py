"""Chapter 11: the book's method on a record of one's own, from its file to the filter.

A record (:mod:`pvdse_helpers.record`) is split in time: the first part identifies the
model (the chapter's identification settings), the rest is held out for validation and
for the filter, which sees only the measured channels and estimates the others. The
book ships a sample record made by its own simulator from a plant no other chapter uses
(:func:`sample_plant`), so the sample's identified model can be compared with the plant
that made it.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from .. import seeding
from .. import estimate as est
from .. import identify as idf
from .. import simulate as sim
from ..identify.compare import compare_models, compare_summary
from ..methods.prediction import free_run_error, one_step_error
from ..observability import trajectory_observability
from ..record import Record, read_record, write_record
from ..systems import PVParams, get_system
from ..systems.control import OperatingPoint
from ..systems.variants import retuned_controller
from ..validation import ParameterError, check

REPO_ROOT = Path(__file__).resolve().parents[2]

#: The sample record the book ships (``python -m pvdse_helpers.studies.own_record`` writes it).
SAMPLE_PATH = REPO_ROOT / "data" / "sample_record.csv"

#: The sample's sensor noise (std on every state) [A or V] and its length [s]: the
#: estimation chapters' identification noise (0.1, chapter 02's reasons), over 0.8 s.
SAMPLE_NOISE_STD = 0.1
SAMPLE_T = 0.8
SAMPLE_SEED = 11


def sample_plant():
    """``(system, params, operating point, controller)`` of the sample record's plant: a
    single-stage inverter on a 50 Hz grid with other filter and DC-link values than every
    plant of the other chapters (the paper's and :data:`pvdse_helpers.systems.variants.VARIANTS`);
    its controllers retuned to it by the variants' rule. Chosen here so that the sample
    is a plant the book's identification has not been shown."""
    params = PVParams(w0=2 * np.pi * 50.0, Rc=2.5, Lc=18e-3, Rg=2.0, Lg=22e-3, Cf=300e-6, Cdc=5e-3)
    op = OperatingPoint.default("single_stage")
    return "single_stage", params, op, retuned_controller("single_stage", params, op)


def write_sample(path=SAMPLE_PATH, t_end=SAMPLE_T, seed=SAMPLE_SEED, noise_std=SAMPLE_NOISE_STD):
    """Simulate the sample plant (excited as in the estimation chapters' identification),
    add white sensor noise of ``noise_std`` to every state, write the record CSV; returns
    the noise-free :class:`~pvdse_helpers.simulate.SimResult`."""
    system, params, op, ctrl = sample_plant()
    s = idf.ESTIMATION_DEFAULTS[system]
    run = sim.identification_run(system, params=params, window=t_end, settle=s.settle, seed=seed,
                                 excitation=s.excitation_for(seed), operating_point=op,
                                 controller=ctrl, progress=False)
    S = get_system(system)
    x = run.x + seeding.rng(seed, "ident_noise").normal(0.0, noise_std, run.x.shape)
    signals = {**{n: x[:, j] for j, n in enumerate(S.states)},
               **{n: run.u[:, j] for j, n in enumerate(S.inputs)}}
    write_record(path, run.t - run.t[0], signals, S.units)
    return run


def parse_columns(pairs) -> dict:
    """``["Vod=v_pcc_d", ...]`` (the chapter's ``columns`` knob) as ``{signal: column}``."""
    out = {}
    for p in pairs:
        if not isinstance(p, str) or p.count("=") != 1 or not all(s.strip() for s in p.split("=")):
            raise ParameterError(f"parameter 'columns': each entry must read 'signal=column', got {p!r}")
        sig, col = (s.strip() for s in p.split("="))
        if sig in out:
            raise ParameterError(f"parameter 'columns': signal {sig!r} is mapped twice")
        out[sig] = col
    return out


def record_path(path) -> Path:
    """The record's path: as given when absolute or found from the working directory,
    else relative to the repository (so ``data/sample_record.csv`` works from anywhere)."""
    p = Path(path)
    if p.is_absolute() or p.exists():
        return p
    return REPO_ROOT / p


def load(cfg) -> Record:
    """The chapter's record (``cfg.record``, ``states``, ``inputs``, ``measured``,
    ``columns``, ``resample``), every check of :func:`pvdse_helpers.record.read_record` done."""
    return read_record(record_path(cfg.record), cfg.states, cfg.inputs, cfg.measured,
                       columns=parse_columns(cfg.columns), resample=cfg.resample,
                       min_samples=4 * cfg.savgol_window)


def ident_settings(cfg, selection=None):
    """The identification settings of the chapter: its library and smoothing, with its
    selection rule (``cfg.selection``, or ``selection`` for the other one): Algorithm 1 at
    ``cfg.gamma`` with re-fits, or the contribution rule."""
    selection = cfg.selection if selection is None else selection
    return idf.IdentificationSettings(
        library=cfg.library, selection=selection,
        gamma=cfg.gamma if selection == "gamma" else None,
        method="stls" if selection == "gamma" else None,
        savgol_window=cfg.savgol_window, ident_noise_std=0.0)


def fit_record(rec: Record, settings):
    """Identify the record with ``settings`` (an IdentificationSettings)."""
    return settings.identify(rec.x, rec.u, rec.dt, rec.states, rec.inputs)


def bootstrap(fit, n_boot=100, block=None, seed=0):
    """Moving-block bootstrap of the identified coefficients, support fixed: the chapter's
    view of :func:`pvdse_helpers.identify.coefficient_uncertainty` (``reselect=False``).

    The regression rows (the smoothed, trimmed samples of the fit) are resampled in
    blocks of ``block`` consecutive rows (default: 4 Savitzky-Golay windows, so that a
    block outlasts the smoothing's correlation), ``n_boot`` times, and each equation's
    kept coefficients are re-fitted by least squares.

    Returns
    -------
    pandas.DataFrame
        One row per kept entry, equation by equation: feature, equation, value, std,
        2.5 % and 97.5 % quantiles, and the std relative to |value|.
    """
    n_boot = check("n_boot", n_boot, low=idf.uncertainty.N_MODELS_MIN, integer=True)
    cu = idf.coefficient_uncertainty(fit, n_boot, block=block, reselect=False,
                                     quantiles=(0.025, 0.975), seed=seed, progress=False)
    t = cu.table(kept_only=True)
    return pd.DataFrame({"feature": t["feature"], "equation": [f"d{s}/dt" for s in t["state"]],
                         "value": t["value"], "std": t["std"], "q2.5": t["low"],
                         "q97.5": t["high"], "relative std": t["std"] / t["value"].abs()})


def validation(model, fit_rec: Record, held: Record) -> dict:
    """One-step and free-run errors of ``model`` on the fit part and on the held-out part
    (:mod:`pvdse_helpers.methods.prediction`; both dimensionless)."""
    return {"one-step, fit part": one_step_error(model, fit_rec.x, fit_rec.u, fit_rec.dt),
            "one-step, held out": one_step_error(model, held.x, held.u, held.dt),
            "free run, held out": free_run_error(model, held.x, held.u, held.dt)}


def observability(model, rec: Record):
    """Local observability of the identified model from the measured channels along the
    held-out record (:func:`pvdse_helpers.observability.trajectory_observability`)."""
    return trajectory_observability(model, rec.t, rec.x, rec.u, measured=rec.measured,
                                    n_windows=20)


def prediction_Q(model, rec: Record) -> np.ndarray:
    """The filter's Q: the diagonal of the covariance of the identified Euler model's
    one-step prediction error on the fit part (as the microgrid's local filters;
    the sensor noise of the record is in it too, which makes Q conservative)."""
    pred = rec.x[:-1] + rec.dt * model.rhs(rec.x[:-1], rec.u[:-1])
    return np.diag(np.var(rec.x[1:] - pred, axis=0))


def filter_record(model, fit_rec: Record, held: Record, R_var, engine="numba"):
    """The UKF on the held-out part: measurements are the record's measured channels
    (as logged, every sample), R = ``R_var`` I, Q from :func:`prediction_Q`, the initial
    estimate the first held-out row (P0 = I). Returns the :class:`UKFResult` (with its
    NIS health verdict) and a table of every state's RMSE against the record."""
    settings = est.UKFSettings(dt=held.dt, measured=held.measured, R=R_var,
                               Q=prediction_Q(model, fit_rec))
    with warnings.catch_warnings():            # the verdict is shown on the page
        warnings.simplefilter("ignore", est.FilterHealthWarning)
        res = est.run_ukf(model, held.t, held.u, held.y, held.x[0], np.eye(len(held.states)),
                          settings, engine=engine, progress=False)
    err = res.x - held.x
    rows = [{"state": s, "measured": s in held.measured,
             "RMSE against the record": float(np.sqrt(np.mean(err[1:, j] ** 2))),
             "range in the record": float(np.ptp(held.x[:, j]))}
            for j, s in enumerate(held.states)]
    table = pd.DataFrame(rows)
    table["RMSE / range"] = table["RMSE against the record"] / table["range in the record"]
    return res, table


def sample_comparison(model):
    """The identified model against the sample plant's exact one: counts
    (:func:`~pvdse_helpers.identify.compare.compare_summary`, 5 %) and the entries."""
    system, params, _, _ = sample_plant()
    exact = get_system(system).true_model(params)
    return compare_summary(model, exact, rtol=0.05), compare_models(model, exact, rtol=0.05)


if __name__ == "__main__":      # writes the sample record the book ships
    write_sample()
    print(f"wrote {SAMPLE_PATH}")
