"""Measured studies of the identification phase, each returning a tidy pandas table.

* :func:`selection_study`: the support-selection rules (the paper's Algorithm 1 at
  several gammas, single pass and re-fit, and
  :class:`pvdse_helpers.identify.selection.ContributionSelection`) on the plants of
  :data:`pvdse_helpers.systems.variants.VARIANTS` and the paper's plants: exact support?
  largest coefficient error?
* :func:`derivative_study`: Savitzky-Golay against pysindy's ``SINDyDerivative`` kinds
  (spline, Kalman, trend filtered = total variation) over the noise level and seeds.
  The weak (integral) form is not compared: pysindy 2.1's ``WeakPDELibrary`` offers no
  control inputs (``WeakSINDy`` with control exists only on pysindy's unreleased main
  branch), and the plants here are driven by inputs.
* :func:`decomposition_study`: why entries of the paper's Tables 1 and 2 disagree:
  excitation level x single pass or re-fit x noise x Savitzky-Golay window, against the
  paper's printed entries and against the plant's exact Xi.

The identification records are those of the estimation chapters
(:data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`: 0.5 s at 1e-4 s after 0.2 s of
settling, their excitation, white sensor noise on every state) unless a study changes one
of them.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.signal import savgol_filter
from tqdm import tqdm

from .. import identify as idf
from .. import seeding
from .. import simulate as sim
from ..claimdata.ledger import load_ledger
from ..claimdata.tables import compare_with_paper, paper_summary
from ..identify import ESTIMATION_DEFAULTS, ESTIMATION_EXCITATION, compare_summary
from ..knobs import catalogue as C
from ..knobs.knob import keep_if_none
from ..systems import PVParams, get_system
from ..systems.variants import VARIANTS
from ..validation import ParameterError, check, check_list

__all__ = ["Rule", "RULES", "Decomposition", "variant_record", "selection_study", "derivative_study",
           "decomposition_study", "DERIVATIVE_METHODS", "WEAK_EXCITATION"]

@dataclass(frozen=True)
class Rule:
    """A support rule: the contribution rule (``gamma`` None), or the paper's Algorithm 1
    at ``gamma``, one pass as printed or re-fitted (``refit``)."""

    gamma: float | None = None
    refit: bool = False

    def apply(self, settings):
        """``settings`` (an :class:`~pvdse_helpers.identify.IdentificationSettings`) with
        this rule."""
        return settings.contribution() if self.gamma is None else settings.algorithm1(self.gamma, self.refit)


#: The selection rules compared, by name.
RULES = {
    "contribution": Rule(),
    "stls_gamma15": Rule(15.0, refit=True),
    "stls_gamma30": Rule(30.0, refit=True),
    "single_gamma8": Rule(8.0),
    "single_gamma15": Rule(15.0),
}

#: Differentiation methods of :func:`derivative_study`. Smoothing parameters chosen
#: here: the spline's residual budget ``s = N sd^2`` from the record's noise level ``sd``
#: (scipy ``UnivariateSpline``'s rule); the Kalman smoother's ``alpha = 1e-9``, the best
#: of 1e-6, 1e-9, 1e-12 on one state at sd 0.1; the trend filter's (order 2)
#: ``alpha = 1e-3``, a single untuned value (it takes about a minute per record).
DERIVATIVE_METHODS = ("savgol", "spline", "kalman", "trend_filtered")

#: The weak excitation of the decomposition: simulate.Excitation's defaults.
WEAK_EXCITATION = ()


def _systems_and_variants(names):
    names = list(VARIANTS) + ["paper_single_stage", "paper_two_stage"] if names is None else list(names)
    for n in names:
        if n not in VARIANTS and n not in ("paper_single_stage", "paper_two_stage"):
            raise ParameterError(f"parameter 'variants' must hold names of {list(VARIANTS)} or "
                                 f"'paper_single_stage', 'paper_two_stage'; got {n!r}")
    return names


def variant_record(name, seed=0, settings=None, ident_noise_std=None, excitation=None,
                   ident_window=None):
    """An identification record of a variant or of the paper's plant.

    Parameters
    ----------
    name : str
        A name of :data:`~pvdse_helpers.systems.variants.VARIANTS`, or
        ``"paper_single_stage"`` / ``"paper_two_stage"`` (the paper's parameters).
    seed : int
        Seed of the excitation and the sensor noise (the knob ``seed``).
    settings : IdentificationSettings, optional
        Default: the estimation defaults of the variant's system.
    ident_noise_std : float, optional
        Overrides ``settings.ident_noise_std`` [A or V] (the knob ``ident_noise_std``).
    excitation : tuple of (str, float), optional
        Overrides ``settings.excitation``.
    ident_window : float, optional
        Overrides ``settings.ident_window`` [s] (the knob ``ident_window``).

    Returns
    -------
    x_noisy : ndarray, shape (N, n)
    run : pvdse_helpers.simulate.SimResult
        The noise-free record (``run.x``, ``run.u``, ``run.dt``).
    truth : FeatureModel
        The plant's exact Xi.
    settings : IdentificationSettings
        The settings used.
    """
    _systems_and_variants([name])
    seed = C.SEED.check(seed)
    if name in VARIANTS:
        v = VARIANTS[name]
        system, params, op, ctrl = v.system, v.params, v.operating_point, v.controller
    else:
        system = name.removeprefix("paper_")
        params = op = ctrl = None
    s = idf.ESTIMATION_DEFAULTS[system] if settings is None else settings
    s = s.with_(ident_noise_std=keep_if_none(ident_noise_std), excitation=keep_if_none(excitation),
                ident_window=keep_if_none(ident_window))
    run = sim.identification_run(system, params=params, operating_point=op, controller=ctrl,
                                 window=s.ident_window, settle=s.settle, seed=seed,
                                 excitation=s.excitation_for(seed))

    truth = get_system(system).true_model(params if params is not None else PVParams())
    return s.add_noise(run.x, seed), run, truth, s


def _score(model, truth):
    c = compare_summary(model, truth)
    exact = c["missing"] == 0 and c["spurious"] == 0
    return dict(exact=bool(exact), missing=c["missing"], spurious=c["spurious"],
                max_rel_error=c["max_rel_error"] if exact else
                float(max(c["max_rel_error"], 1.0 if c["missing"] else 0.0)))


def selection_study(variants=None, seeds=(0,), ident_noise_std=0.1, rules=("contribution", "stls_gamma15",
                    "stls_gamma30", "single_gamma8"), progress=True):
    """Exact support and largest coefficient error of each rule on each plant.

    Parameters
    ----------
    variants : sequence of str, optional
        Names of :data:`~pvdse_helpers.systems.variants.VARIANTS` and/or
        ``"paper_single_stage"``, ``"paper_two_stage"`` (default: all of them).
    seeds : sequence of int
        Seeds of the records (excitation and noise), each >= 0.
    ident_noise_std : float
        Sensor noise std on every state [A or V], in the range of the knob ``ident_noise_std``.
    rules : sequence of str
        Names of :data:`RULES`.
    progress : bool
        tqdm bar over the records.

    Returns
    -------
    pandas.DataFrame
        One row per (variant, seed, rule): system, exact (the support equals the
        plant's), missing and spurious entries, max_rel_error (largest relative error of
        a true entry; 1 for a missing one).
    """
    names = _systems_and_variants(variants)
    seeds = check_list("seeds", seeds, low=0, integer=True)
    ident_noise_std = C.IDENT_NOISE_STD.require(ident_noise_std)
    for r in rules:
        check("rules", r, choices=tuple(RULES))
    rows = []
    jobs = [(n, s) for n in names for s in seeds]
    for name, seed in tqdm(jobs, desc="selection study", disable=not progress):
        x, run, truth, st = variant_record(name, seed, ident_noise_std=ident_noise_std)
        for rule in rules:
            fit = RULES[rule].apply(st).identify(x, run.u, run.dt, truth.state_names,
                                                 truth.input_names, compute_cond=False)
            rows.append(dict(variant=name, system="two_stage" if "Ipv" in truth.state_names
                             else "single_stage", seed=seed, rule=rule, **_score(fit.model, truth)))
    return pd.DataFrame(rows)


def _derivative(method, x, t, sd, window):
    """``(x_smoothed, xdot)`` of one method (pysindy's differentiation classes)."""
    # pysindy takes 2.9 s (python -X importtime): only the chapters that use it load it (issue 29)
    import pysindy as ps

    if method == "savgol":
        d = ps.SmoothedFiniteDifference(smoother_kws={"window_length": window, "polyorder": 3})
        xd = np.asarray(d(x, t))
        return np.asarray(d.smoothed_x_), xd
    kw = {"spline": dict(kind="spline", s=len(t) * max(sd, 1e-6) ** 2),
          "kalman": dict(kind="kalman", alpha=1e-9),
          "trend_filtered": dict(kind="trend_filtered", order=2, alpha=1e-3)}[method]
    d = ps.SINDyDerivative(save_smooth=True, **kw)
    xd = np.asarray(d(x, t))
    xs = np.asarray(getattr(d, "smoothed_x_", x))
    return xs, xd


def derivative_study(variant="paper_single_stage", noise_stds=(1e-3, 1e-2, 1e-1, 1.0), seeds=(0,),
                     methods=("savgol", "spline"), selection="contribution", ident_window=None,
                     savgol_window=51, progress=True):
    """Coefficient error of the identification against the differentiation method.

    Each method smooths and differentiates the noisy states; the inputs enter as
    logged (they are not noisy), except that Savitzky-Golay smooths them with the same
    filter, as :func:`pvdse_helpers.identify.identify` does. The identification then
    uses the given derivative (``derivative="exact"`` of ``identify``, ``trim`` 25
    samples at each end).

    Parameters
    ----------
    variant : str
        As for :func:`variant_record`.
    noise_stds : sequence of float
        Sensor noise levels [A or V], each in [0, 10].
    seeds : sequence of int
    methods : sequence of str
        Names of :data:`DERIVATIVE_METHODS`. Kalman and trend filtering take seconds per
        thousand samples and state (pysindy's ``derivative`` backend), so they are not in
        the default.
    selection : {"contribution", "gamma"}
        Passed to ``identify`` ("gamma": re-fit at gamma 15).
    ident_window : float, optional
        Identification window [s] (the knob ``ident_window``; default: the estimation
        settings' 0.5 s).
    savgol_window : int
        Savitzky-Golay window [samples], in the range of the knob ``savgol_window``.
    progress : bool

    Returns
    -------
    pandas.DataFrame
        One row per (method, ident_noise_std, seed): exact, missing, spurious, max_rel_error,
        seconds (the differentiation's wall time).
    """
    sds = check_list("noise_stds", noise_stds, low=0, high=10)
    seeds = check_list("seeds", seeds, low=0, integer=True)
    for m in methods:
        check("methods", m, choices=DERIVATIVE_METHODS)
    check("selection", selection, choices=("contribution", "gamma"))
    savgol_window = C.SAVGOL_WINDOW.require(savgol_window)
    rows = []
    jobs = [(s, sd, m) for s in seeds for sd in sds for m in methods]
    cache = {}
    for seed, sd, method in tqdm(jobs, desc="derivative study", disable=not progress):
        if seed not in cache:
            cache[seed] = variant_record(variant, seed, ident_noise_std=0.0, ident_window=ident_window)
        x0, run, truth, st = cache[seed]
        x = x0 + sd * seeding.rng(seed, "ident_noise").standard_normal(x0.shape)
        t = np.arange(len(x)) * run.dt
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            xs, xd = _derivative(method, x, t, sd, savgol_window)
        sec = time.perf_counter() - t0
        u = run.u
        if method == "savgol":
            u = savgol_filter(u, savgol_window, 3, axis=0)
            u[:, 4] = run.u[:, 4]                       # w0 stays exactly constant
        rule = RULES["contribution" if selection == "contribution" else "stls_gamma15"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = rule.apply(st).identify(xs, u, run.dt, truth.state_names, truth.input_names,
                                          derivative="exact", xdot=xd, trim=25, compute_cond=False)
        rows.append(dict(method=method, ident_noise_std=sd, seed=seed, seconds=sec,
                         **_score(fit.model, truth)))
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class Decomposition:
    """What :func:`decomposition_study` returns.

    Attributes
    ----------
    summary : pandas.DataFrame
        One row per (excitation, method, noise, window, table): the counts, and
        ``flagged``, the fit's equations the selection flagged as unsupported.
    entries : pandas.DataFrame
        One row per (set-up, printed entry): ``id``, the set-up's columns
        (excitation, method, ident_noise_std, savgol_window) and ``agree``.
    """

    summary: object
    entries: object


def _flagged_fit(setting, x, run, truth):
    """One fit of the decomposition and how many of its equations the selection flagged
    (:class:`~pvdse_helpers.identify.SupportWarning`, :class:`~pvdse_helpers.identify.
    UnsupportedModelWarning`): counted into the study's rows and shown in its table, where
    a reader sees which set-up they belong to, instead of on the chapter's stderr. Every
    other warning passes through."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = setting.identify(x, run.u, run.dt, truth.state_names, truth.input_names,
                               compute_cond=False)
    flags = (idf.SupportWarning, idf.UnsupportedModelWarning)
    for w in caught:
        if not issubclass(w.category, flags):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return fit, sum(issubclass(w.category, flags) for w in caught)


def decomposition_study(excitations=None, methods=("single", "stls"), noise_stds=(0.01, 0.1),
                        savgol_windows=(21, 51), seed=0, ledger=None, progress=True, records=None,
                        unit_noise=None):
    """Agreement with the paper's Tables 1 and 2 over the set-up choices of chapter 02.

    For every combination of excitation, Algorithm 1's mode, noise level and
    Savitzky-Golay window, the paper's single-stage plant is identified with the
    paper's library for the tables ("linear+rational") at gamma 8 (Table 1) and 15
    (Table 2), and, beside them, with :class:`~pvdse_helpers.identify.selection.ContributionSelection`.

    Parameters
    ----------
    excitations : dict of str -> tuple, optional
        Named excitations (fields of :class:`pvdse_helpers.simulate.Excitation` that
        differ from its defaults). Default: ``{"weak": WEAK_EXCITATION, "estimation":
        ESTIMATION_EXCITATION}``.
    methods : sequence of {"single", "stls"}
    noise_stds : sequence of float
        Each in [0, 10].
    savgol_windows : sequence of int
        Odd, each in [5, 501].
    seed : int
    ledger : list of dict, optional
        The claims ledger (default :func:`pvdse_helpers.paper.load_ledger`).
    progress : bool
    records : dict of str -> SimResult, optional
        Noise-free records to use for some of the excitations (by name) instead of
        simulating them (a chapter's own record: its set-up is then the chapter's draw).
    unit_noise : ndarray, optional
        A standard normal draw of the states' shape: a noise std ``s`` then adds
        ``s * unit_noise`` to every record (the chapter's noise draw) instead of the
        settings' own draw from ``seed``.

    Returns
    -------
    Decomposition
        ``summary``: one row per (excitation, vcd_std, method, ident_noise_std, savgol_window, table):
        ``agree`` and ``entries`` (printed entries in agreement with the paper),
        ``paper_spurious`` (terms neither the paper nor the plant has), and against the
        plant's Xi: ``exact``, ``missing``, ``spurious`` and ``max_rel_error``. Rows with ``method ==
        "contribution"`` use the new rule (no gamma; the table column then names the
        table whose layout is compared).
    """
    if excitations is None:
        excitations = {"weak": WEAK_EXCITATION, "estimation": ESTIMATION_EXCITATION}
    for m in methods:
        check("methods", m, choices=("single", "stls"))
    sds = check_list("noise_stds", noise_stds, low=0, high=10)
    wins = check_list("savgol_windows", savgol_windows, low=5, high=501, odd=True)
    seed = C.SEED.check(seed)
    if ledger is None:
        ledger = load_ledger()
    rows, entries = [], []
    jobs = [(e, sd) for e in excitations for sd in sds]
    for exc_name, sd in tqdm(jobs, desc="decomposition", disable=not progress):
        if records and exc_name in records:
            run = records[exc_name]
            truth = get_system("single_stage").true_model(PVParams())
            st = ESTIMATION_DEFAULTS["single_stage"].with_(ident_noise_std=sd,
                                                            excitation=tuple(excitations[exc_name]))
            x = st.add_noise(run.x, seed)
        else:
            x, run, truth, st = variant_record("paper_single_stage", seed, ident_noise_std=sd,
                                               excitation=tuple(excitations[exc_name]))
        if unit_noise is not None:
            x = run.x + sd * np.asarray(unit_noise)[: len(run.x)]
        vcd_std = float(np.std(run.u[:, 0]))
        for w in wins:
            base = st.with_(library="linear+rational", savgol_window=w)
            fits = [(m, table, gamma, base.algorithm1(gamma, refit=m == "stls"))
                    for m in methods for table, gamma in (("table1", 8.0), ("table2", 15.0))]
            fits += [("contribution", table, np.nan, base.contribution()) for table in ("table1", "table2")]
            for m, table, gamma, setting in fits:
                fit, flagged = _flagged_fit(setting, x, run, truth)
                ps_ = paper_summary(fit, ledger, table, reference=truth)
                setup = dict(excitation=exc_name, method=m, ident_noise_std=sd, savgol_window=w)
                rows.append(dict(setup, vcd_std=vcd_std, gamma=gamma, table=table, flagged=flagged,
                                 agree=ps_["agree"], entries=ps_["entries"],
                                 paper_spurious=ps_["spurious"], **_score(fit.model, truth)))
                c = compare_with_paper(fit, ledger, table)
                entries += [dict(setup, id=i, agree=bool(a)) for i, a in zip(c.id, c.agree)]
    return Decomposition(pd.DataFrame(rows), pd.DataFrame(entries))
