"""The paper's case studies (Section V-B to V-D): the science of chapters 05, 06 and 07.

* :func:`sparsity_sweep` (chapter 05): identify each system at every sparsity
  parameter gamma, count the nonzero terms of Xi, run the data-driven UKF with each
  model on one estimation record per seed, and report the normalised errors.
* :func:`noise_sweep` (chapter 06): process noise ``Q = sigma I`` in the truth and in
  the filter, Monte Carlo over seeds, the error per sigma.
* :func:`grid_resistance_case` (chapter 07): ``Rg`` steps at ``t_step``; a physics UKF
  that keeps the stale ``Rg``, a physics UKF told of the change (the paper's augmented
  input ``[u, Rg]``, Assumption 1), and the data-driven UKF that collects data in
  ``[t_step, t_step + window]``, re-identifies, and continues with the new model.
  :func:`reidentification_study` shows what the re-identification needs.

The pieces are the project's modules: :mod:`.simulate` (closed-loop truth),
:mod:`.identify` (Algorithm 1 on pysindy), :mod:`.estimate` (the UKF, compiled engine),
:mod:`.metrics` (the named error definitions); the functions here only arrange the
runs, reuse each simulated record across filter runs, and tabulate.

The paper never defines its "normalised error": every table here carries each
definition of :data:`pvdse_helpers.metrics.NORMALISED_ERRORS`, and the book's claims
use :data:`ERROR_USED` (``mean_relative_norm``, the time mean of
``||x - x_hat|| / ||x||``), the one that reproduces the noise sweep's scale
(DESIGN.md).

Examples
--------
>>> cfg = CaseSettings(t_estimate=0.05)
>>> df = sparsity_sweep("single_stage", [15], n_seeds=1, settings=cfg,
...                     progress=False).runs                         # doctest: +SKIP
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from . import estimate as est
from . import identify as idf
from . import metrics
from . import simulate as sim
from .systems import PVParams, get_system
from .validation import ParameterError, check, check_bool, check_list

__all__ = [
    "ERROR_USED", "DEFAULT_LIBRARY", "CaseSettings", "identifiability_study", "SweepResult", "RgCase",
    "training_data", "estimation_record", "identify_record", "run_filter", "error_row",
    "sparsity_sweep", "noise_sweep", "summarise", "grid_resistance_case",
    "reidentify", "rg_from_model", "reidentification_study", "relative_error_series",
    "window_errors", "window_mask", "missing_true_terms", "below_threshold", "record_sparsity_claims",
    "record_noise_claims", "record_rg_claims", "PAPER_SCALE_READINGS", "PAPER_SCALE_FACTOR",
    "error_readings", "paper_scale_table",
]

#: The error definition the book's claims use (see the module docstring).
ERROR_USED = "mean_relative_norm"

#: The identification library of each system, from the estimation chapters' set-up
#: :data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS` (its reasons are there).
DEFAULT_LIBRARY = {name: st.library for name, st in idf.ESTIMATION_DEFAULTS.items()}

SYSTEMS = ("single_stage", "two_stage")


# --------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class CaseSettings:
    """Settings shared by the three case studies (SI units), each with its source.

    The identification settings (``gamma``, ``method``, ``train_noise``, the
    Savitzky-Golay filter, the excitation) default to ``None``: each system then uses
    its entry of :data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`, the set-up every
    estimation chapter shares (:meth:`ident` merges the two). A value given here
    overrides it for both systems.

    Attributes
    ----------
    t_train : float
        Length of the identification window [s]. 0.5 s: the paper, Section III-4.
    settle : float
        Excited time dropped before the identification window [s]. 0.2 s chosen here,
        because the excitation is switched on at t = 0 and its transient has died by then.
    t_estimate : float
        Length of each estimation record [s]. The paper does not state the horizon of
        its sweeps; 2 s chosen here (20 000 filter steps), long enough for many
        periods of the slowest excitation tone (2 Hz).
    dt : float
        Sample time of the truth and the filter [s]. 1e-4 s: the paper, Section V-A.
    train_noise : float or None
        Variance of the measurement noise on every state in the identification data
        [A^2, V^2], in [0, 10]. None: ``noise_std ** 2`` of the estimation defaults
        (1e-2, the paper's measurement covariance).
    R : float
        Measurement-noise variance of ``y = [Vod, Voq, Vdc]`` [V^2], in the truth and the
        filter. 1e-2: the paper, Section V-A.
    Q_filter : float
        The filter's process-noise variance per step when the truth has none
        [state units^2]. 1e-6 chosen here (the estimation chapter's default; the paper
        gives no filter Q).
    P0 : float
        Initial covariance of the filter (times I) [state units^2]. 1.0 chosen here: the
        filter starts at the true operating point, known to 1 A / 1 V.
    gamma : float or None
        Sparsity parameter where a chapter needs one model [1], in [1, 1e6]. None: the
        estimation default (15).
    method : str or None
        ``"single"`` (Algorithm 1 as printed) or ``"stls"`` (re-fitted). None: the
        estimation default (``"stls"``).
    savgol_window, savgol_order : int or None
        Savitzky-Golay smoothing of the identification data [samples, 1]. None: the
        estimation defaults (51 and 3).
    excitation : tuple of (str, float) or None
        Fields of :class:`pvdse_helpers.simulate.Excitation` of the identification
        records (see :class:`pvdse_helpers.identify.IdentificationSettings`). None: the
        estimation default.
    engine : str
        The UKF engine: ``"numba"`` (compiled) or ``"filterpy"`` (reference).
    """

    t_train: float = 0.5
    settle: float = 0.2
    t_estimate: float = 2.0
    dt: float = 1e-4
    train_noise: float | None = None
    R: float = 1e-2
    Q_filter: float = 1e-6
    P0: float = 1.0
    gamma: float | None = None
    method: str | None = None
    savgol_window: int | None = None
    savgol_order: int | None = None
    excitation: tuple | None = None
    engine: str = "numba"

    SOURCES = {
        "t_train": "the paper, Section III-4 (0.5 s)",
        "settle": "chosen here: the excitation's switch-on transient has died",
        "t_estimate": "chosen here: the paper gives no horizon for its sweeps",
        "dt": "the paper, Section V-A",
        "R": "the paper, Section V-A",
        "Q_filter": "chosen here: the paper gives no filter Q",
        "P0": "chosen here: the filter starts at the known operating point",
        "engine": "compiled engine, equal to filterpy to 1e-9 (chapter 04)",
    }
    #: the identification settings that default to identify.ESTIMATION_DEFAULTS
    IDENT_FIELDS = ("train_noise", "gamma", "method", "savgol_window", "savgol_order", "excitation")

    def __post_init__(self):
        check("t_train", self.t_train, low=0.01, high=10)
        check("settle", self.settle, low=0, high=10)
        check("t_estimate", self.t_estimate, low=0.001, high=100)
        check("dt", self.dt, low=1e-6, high=1e-3)
        if self.train_noise is not None:
            check("train_noise", self.train_noise, low=0, high=10)
        check("R", self.R, low=0, low_open=True, high=10)
        check("Q_filter", self.Q_filter, low=0, high=10)
        check("P0", self.P0, low=0, low_open=True, high=1e6)
        if self.gamma is not None:
            check("gamma", self.gamma, low=1, high=1e6)
        if self.method is not None:
            check("method", self.method, choices=("single", "stls"))
        if self.savgol_window is not None:
            check("savgol_window", self.savgol_window, low=3, high=1001, odd=True)
        if self.savgol_order is not None:
            high = (self.savgol_window or idf.ESTIMATION_DEFAULTS["single_stage"].savgol_window) - 1
            check("savgol_order", self.savgol_order, low=1, high=high, integer=True)
        check("engine", self.engine, choices=est.ENGINES)
        for system in SYSTEMS:
            self.ident(system)          # the merged identification settings validate too

    def with_(self, **changes) -> "CaseSettings":
        """A copy with some values changed (validated again)."""
        return replace(self, **changes)

    def ident(self, system) -> "idf.IdentificationSettings":
        """The identification settings of ``system``: its estimation defaults
        (:data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`) with this object's
        non-None identification values, ``t_train`` and ``settle`` applied."""
        check("system", system, choices=SYSTEMS)
        noise = None if self.train_noise is None else float(np.sqrt(self.train_noise))
        return idf.estimation_settings(system, gamma=self.gamma, method=self.method,
                                       savgol_window=self.savgol_window,
                                       savgol_order=self.savgol_order, noise_std=noise,
                                       excitation=self.excitation, window=self.t_train,
                                       settle=self.settle)

    def as_rows(self):
        """(setting, value, source) rows for a chapter's settings table; the
        identification settings are given per system where they differ."""
        rows = [(k, getattr(self, k), v) for k, v in self.SOURCES.items()]
        ids = {s: self.ident(s) for s in SYSTEMS}
        for k in ("library", "gamma", "method", "savgol_window", "savgol_order", "noise_std",
                  "excitation"):
            vals = {s: i.value_text(k) for s, i in ids.items()}
            why = {s: i.reason(k) for s, i in ids.items()}
            val = (next(iter(vals.values())) if len(set(vals.values())) == 1
                   else "; ".join(f"{s}: {v}" for s, v in vals.items()))
            src = (next(iter(why.values())) if len(set(why.values())) == 1
                   else " | ".join(f"{s}: {v}" for s, v in why.items()))
            rows.append((k, val, src + " (identify.ESTIMATION_DEFAULTS)"))
        return rows


def check_systems(name, systems):
    """A list of system names, each ``"single_stage"`` or ``"two_stage"``."""
    if isinstance(systems, str):
        systems = [systems]
    out = check_list(name, systems, choices=SYSTEMS)
    if len(set(out)) != len(out):
        raise ParameterError(f"parameter {name!r} names a system twice: {out!r}")
    return out


def _seed_list(n_seeds, first_seed=0):
    n = check("n_seeds", n_seeds, low=1, high=10000, integer=True)
    s0 = check("first_seed", first_seed, low=0, high=10 ** 6, integer=True)
    return list(range(s0, s0 + n))


# --------------------------------------------------------------------------- data
def training_data(system, seed, settings: CaseSettings = CaseSettings(), params=None,
                  process_noise=None):
    """An excited identification record, with sensor noise on every state.

    The excitation and the noise are the system's identification settings
    (:meth:`CaseSettings.ident`).

    Returns
    -------
    run : SimResult
        The true record (``settings.t_train`` seconds after ``settings.settle``).
    x_meas : ndarray, shape (N, n)
        ``run.x`` plus white noise of std ``noise_std`` (seeded by ``seed``).
    """
    ident = settings.ident(system)
    run = sim.identification_run(system, params=params, window=ident.window,
                                 settle=ident.settle, seed=seed, dt=settings.dt,
                                 excitation=ident.excitation_for(seed),
                                 process_noise=process_noise, progress=False)
    return run, ident.add_noise(run.x, seed)


def estimation_record(system, seed, settings: CaseSettings = CaseSettings(), t_end=None,
                      scenario=None, process_noise=None, excitation="default", params=None,
                      progress=False):
    """A truth record for the filters and its noisy measurements ``y = [Vod, Voq, Vdc]``.

    The record has its own excitation (seeded ``10_000 + seed``, so it differs from
    every identification record) unless ``excitation`` is given (``None`` for none).

    Returns
    -------
    run : SimResult
    y : ndarray, shape (N, 3)
    """
    if isinstance(excitation, str) and excitation == "default":
        excitation = sim.Excitation(seed=10_000 + int(seed))
    t_end = settings.t_estimate if t_end is None else t_end
    run = sim.simulate(system, t_end=t_end, dt=settings.dt, params=params,
                       excitation=excitation, scenario=scenario, process_noise=process_noise,
                       seed=int(seed) + 20_000, progress=progress)
    y = sim.measure(run, names=get_system(system).measured, R=settings.R, seed=int(seed) + 30_000)
    return run, y


def identify_record(run, x_meas, gamma=None, settings: CaseSettings = CaseSettings(),
                    library=None, t0=None, t1=None):
    """Algorithm 1 on a record (optionally its window ``[t0, t1]``).

    Parameters
    ----------
    run : SimResult
        Supplies the inputs, the time step and the names.
    x_meas : ndarray, shape (N, n)
        The measured states of ``run`` (or estimates of them).
    gamma : float, optional
        Sparsity parameter (default: the system's, :meth:`CaseSettings.ident`).
    library : str, optional
        Default: the system's (:data:`DEFAULT_LIBRARY`; for the two-stage plant
        ``linear+rational+d*dc``, the duty cycle only in ``d*Vdc`` and ``d*Ipv``).
    t0, t1 : float, optional
        Window [s] of the record to use (default: all of it).
    """
    S = get_system(run.system)
    ident = settings.ident(run.system)
    sel = np.ones(len(run.t), dtype=bool)
    if t0 is not None:
        sel &= run.t >= t0 - 0.5 * run.dt
    if t1 is not None:
        sel &= run.t <= t1 + 0.5 * run.dt
    if sel.sum() < 3 * ident.savgol_window:
        raise ParameterError(f"identification window [{t0}, {t1}] s holds {int(sel.sum())} "
                             f"samples; at least {3 * ident.savgol_window} are needed")
    x, u = np.asarray(x_meas, dtype=float)[sel], run.u[sel]
    kw = dict(compute_cond=False)
    if gamma is not None:
        kw["gamma"] = gamma
    if library is not None:
        kw["library"] = library
    return ident.identify(x, u, run.dt, S.states, S.inputs, **kw)


def run_filter(model, run, y, settings: CaseSettings = CaseSettings(), Q=None, u=None,
               progress=False):
    """The UKF with ``model`` (a FeatureModel or a ModelSchedule) on a record.

    The filter starts at the record's true initial state with covariance
    ``settings.P0 I``; ``Q`` defaults to ``settings.Q_filter``. ``u`` overrides the
    inputs (the augmented input ``[u, d]``).
    """
    S = get_system(run.system)
    ukf = est.UKFSettings(dt=settings.dt, measured=S.measured, R=settings.R,
                          Q=settings.Q_filter if Q is None else Q)
    with warnings.catch_warnings():
        # the case studies run wrong models on purpose; their verdicts stay on the
        # result (res.health) and in the sweeps' "healthy" column
        warnings.simplefilter("ignore", est.FilterHealthWarning)
        return est.run_ukf(model, run.t, run.u if u is None else u, y, run.x[0],
                           settings.P0, ukf, engine=settings.engine, progress=progress)


def error_row(x, x_hat, start=0) -> dict:
    """Every named normalised error of :mod:`.metrics` (dimensionless)."""
    return metrics.normalised_errors(x, x_hat, start=start)


def below_threshold(system, gamma, params=None):
    """The physical terms that Algorithm 1's threshold removes from the exact Xi.

    In every equation of ``system.true_model(params)``, the coefficients with
    ``|xi| < max|xi| / gamma``: what the first threshold pass removes from an exact
    least-squares solution.

    Returns
    -------
    pandas.DataFrame
        feature, state, coefficient, threshold (``max|xi| / gamma`` of the equation).
    """
    import pandas as pd

    gamma = check("gamma", gamma, low=0, low_open=True)
    m = get_system(system).true_model(PVParams() if params is None else params)
    mu = np.abs(m.xi).max(axis=0)
    rows = []
    for i, j in zip(*np.nonzero((m.xi != 0) & (np.abs(m.xi) < mu / gamma))):
        rows.append(dict(feature=m.features.names[i], state=m.state_names[j],
                         coefficient=float(m.xi[i, j]), threshold=float(mu[j] / gamma)))
    return pd.DataFrame(rows, columns=["feature", "state", "coefficient", "threshold"])


def missing_true_terms(model, reference):
    """``(feature, state)`` pairs of ``reference`` that ``model`` lacks."""
    cmp = idf.compare_models(model, reference)
    miss = cmp[cmp.status == "missing"]
    return list(zip(miss.feature, miss.state))


# --------------------------------------------------------------------------- results
@dataclass
class SweepResult:
    """What a sweep returns.

    Attributes
    ----------
    runs : pandas.DataFrame
        One row per (system, swept value, seed): the run's settings, the number of
        nonzero terms, whether the filter diverged, and every named error.
    models : dict
        Identified models keyed by ``(system, value, seed)`` (sparsity sweep) or
        ``(system, seed)`` (noise sweep).
    examples : dict
        One truth record and estimate per (system, value) for the figures:
        ``{key: (t, x_true, x_hat)}`` from the first seed.
    settings : CaseSettings
    """

    runs: object
    models: dict = field(default_factory=dict)
    examples: dict = field(default_factory=dict)
    settings: CaseSettings = field(default_factory=CaseSettings)


def summarise(runs, by, value=ERROR_USED):
    """Mean, standard deviation, standard error of the mean, min, max and count of
    ``value`` per group.

    ``sem`` is ``std / sqrt(count)``: how far the Monte-Carlo mean may move with more
    seeds. Diverged runs (``NaN`` errors) are counted in ``n_diverged`` and left out of
    the statistics.
    """
    g = runs.groupby(by, sort=True)[value]
    out = g.agg(["mean", "std", "min", "max", "count"])
    out.insert(2, "sem", out["std"] / np.sqrt(out["count"]))
    out["n_diverged"] = g.apply(lambda s: int(s.isna().sum()))
    return out


# --------------------------------------------------------------------------- 05: gamma
def sparsity_sweep(systems, gammas, n_seeds=3, settings: CaseSettings = CaseSettings(),
                   first_seed=0, progress=True) -> SweepResult:
    """The sparsity sweep: Xi's support and the DSE error at every gamma, over seeds.

    For each system and seed, one identification record and one estimation record are
    simulated; every gamma is identified on the same data and filtered on the same
    measurements, so that differences between gammas are the models' alone.

    Parameters
    ----------
    systems : str or list of str
        ``"single_stage"`` and/or ``"two_stage"``.
    gammas : list of float
        Sparsity parameters, each >= 1 (Algorithm 1 keeps everything below 1).
    n_seeds : int
        Seeds (excitation, sensor noise, measurement noise), >= 1.
    settings : CaseSettings
    first_seed : int
    progress : bool
        A tqdm bar over the runs.

    Returns
    -------
    SweepResult
        ``runs`` columns: system, gamma, seed, n_terms, n_missing, n_spurious,
        diverged, healthy (the filter's NIS health
        verdict, :mod:`pvdse_helpers.estimate.health`), and one column per named error.
    """
    import pandas as pd
    from tqdm.auto import tqdm

    systems = check_systems("systems", systems)
    gammas = check_list("gammas", gammas, low=1, high=1e6)
    seeds = _seed_list(n_seeds, first_seed)
    rows, models, examples = [], {}, {}
    bar = tqdm(total=len(systems) * len(seeds) * len(gammas), desc="sparsity sweep",
               unit="run", disable=not progress)
    for system in systems:
        truth = get_system(system).true_model()
        for seed in seeds:
            train, x_meas = training_data(system, seed, settings)
            run, y = estimation_record(system, seed, settings)
            seed_rows = []
            for g in gammas:
                fit = identify_record(train, x_meas, g, settings)
                models[(system, g, seed)] = fit.model
                status = idf.compare_models(fit.model, truth).status
                seed_rows.append(dict(system=system, gamma=g, seed=seed,
                                      n_terms=int(fit.support.sum()),
                                      n_missing=int((status == "missing").sum()),
                                      n_spurious=int((status == "spurious").sum())))
            # every gamma's filter on the same record, in one batched call
            errs = _filter_errors_many([models[(system, g, seed)] for g in gammas],
                                       [run] * len(gammas), [y] * len(gammas), settings)
            for g, row, err in zip(gammas, seed_rows, errs):
                row.update(err)
                if seed == seeds[0] and row["diverged"] is False:
                    examples[(system, g)] = (run.t, run.x, row.pop("_x_hat"))
                row.pop("_x_hat", None)
                rows.append(row)
                bar.update(1)
    bar.close()
    return SweepResult(pd.DataFrame(rows), models, examples, settings)


def _filter_errors(model, run, y, settings, Q=None):
    """Errors of one filter run; a diverged filter gives NaN errors and its message."""
    try:
        res = run_filter(model, run, y, settings, Q=Q)
    except est.FilterDivergedError as err:
        return dict(diverged=True, note=str(err), healthy=False, _x_hat=None,
                    **{k: float("nan") for k in metrics.NORMALISED_ERRORS})
    return dict(diverged=False, note="", healthy=res.health.ok, _x_hat=res.x, **error_row(run.x, res.x))


def _filter_errors_many(models, runs, ys, settings, Qs=None):
    """:func:`_filter_errors` of many filters on records of one time grid, run together by
    :func:`pvdse_helpers.estimate.run_ukf_batch` (engine "numba"); the filterpy engine, or
    a batch in which some filter diverges, falls back to one run per filter."""
    Qs = [None] * len(models) if Qs is None else list(Qs)
    if settings.engine == "numba" and len(models) > 1:
        S = get_system(runs[0].system)
        ukfs = [est.UKFSettings(dt=settings.dt, measured=S.measured, R=settings.R,
                                Q=settings.Q_filter if q is None else q) for q in Qs]
        try:
            with warnings.catch_warnings():      # verdicts kept in the "healthy" column
                warnings.simplefilter("ignore", est.FilterHealthWarning)
                res = est.run_ukf_batch(list(models), runs[0].t, np.stack([r.u for r in runs]),
                                        np.stack(ys), np.stack([r.x[0] for r in runs]), settings.P0,
                                        ukfs, progress=False)
        except est.FilterDivergedError:
            res = None
        if res is not None:
            return [dict(diverged=False, note="", healthy=r.health.ok, _x_hat=r.x, **error_row(run.x, r.x))
                    for r, run in zip(res, runs)]
    return [_filter_errors(m, r, y, settings, Q=q) for m, r, y, q in zip(models, runs, ys, Qs)]


# --------------------------------------------------------------------------- 06: noise
def noise_sweep(sigmas, n_seeds=10, system="single_stage", settings: CaseSettings = CaseSettings(),
                first_seed=0, gamma=None, progress=True) -> SweepResult:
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
    SweepResult
        ``runs`` columns: system, sigma, seed, diverged, healthy (the filter's NIS health
        verdict) and one column per named error.
    """
    import pandas as pd
    from tqdm.auto import tqdm

    system = check_systems("system", system)
    if len(system) != 1:
        raise ParameterError("parameter 'system' must name one system")
    system = system[0]
    sigmas = check_list("sigmas", sigmas, low=0, high=10)
    seeds = _seed_list(n_seeds, first_seed)
    gamma = settings.ident(system).gamma if gamma is None else check("gamma", gamma, low=1, high=1e6)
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
    return SweepResult(pd.DataFrame(rows), models, examples, settings)


# --------------------------------------------------------------------------- 07: Rg
def relative_error_series(x, x_hat):
    """``||x_k - x_hat_k|| / ||x_k||`` at every step (dimensionless), shape (N,)."""
    x = np.asarray(x, dtype=float)
    x_hat = np.asarray(x_hat, dtype=float)
    return np.linalg.norm(x - x_hat, axis=1) / np.linalg.norm(x, axis=1)


def window_mask(t, t0, t1):
    """Samples of ``t`` in the half-open window ``[t0, t1)``, the last sample included
    when ``t1`` is the end of the record."""
    t = np.asarray(t, dtype=float)
    return (t >= t0 - 1e-12) & ((t < t1 - 1e-12) | (t1 >= t[-1] - 1e-12))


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
        ``{window name: (t0, t1)}``, half-open ``[t0, t1)`` (the last sample included
        when ``t1`` is the end of the record).

    Returns
    -------
    pandas.DataFrame
        One row per (filter, window), one column per named error.
    """
    import pandas as pd

    t = np.asarray(t, dtype=float)
    rows = []
    for fname, xh in estimates.items():
        for wname, (t0, t1) in windows.items():
            sel = window_mask(t, t0, t1)
            if sel.sum() < 2:
                raise ParameterError(f"window {wname!r} = [{t0}, {t1}) holds fewer than two samples")
            rows.append(dict(filter=fname, window=wname,
                             **metrics.normalised_errors(x[sel], np.asarray(xh)[sel])))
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


#: Readings of an error on other scales than the named normalised definitions, to set
#: beside the paper's undefined 20.47 and 0.15: ``{name: (description, unit)}``.
#: The sums and integrals grow with the length of the window.
PAPER_SCALE_READINGS = {
    "mean_relative_norm, percent": ("100 mean_k ||e_k|| / ||x_k||", "%"),
    "peak relative norm, percent": ("100 max_k ||e_k|| / ||x_k||", "%"),
    "sum of per-state rmse / mean|x|, percent": ("100 sum_i RMSE_i / mean_k |x_ik|", "%"),
    "sum over steps of ||e|| / ||x||": ("sum_k ||e_k|| / ||x_k|| (not averaged)", "1"),
    "rms of ||e||": ("sqrt(mean_k ||e_k||^2), amperes and volts together", "A, V"),
    "integral of ||e||": ("sum_k ||e_k|| dt, amperes and volts together", "A s, V s"),
    "sum over steps and states of |e|": ("sum_k sum_i |e_ik|", "A, V"),
}

#: How close a reading must come to count as "on the paper's scale" in
#: :func:`paper_scale_table`: within this factor of the paper's value (2, chosen here).
PAPER_SCALE_FACTOR = 2.0


def error_readings(x, x_hat, dt) -> dict:
    """Every reading of :data:`PAPER_SCALE_READINGS` for one estimate.

    Parameters
    ----------
    x, x_hat : ndarray, shape (N, n)
        Truth and estimate over the window [A, V].
    dt : float
        Sample time [s] (for the integral).
    """
    x = np.asarray(x, dtype=float)
    e = x - np.asarray(x_hat, dtype=float)
    dt = check("dt", dt, low=0, low_open=True)
    en = np.linalg.norm(e, axis=1)
    rel = relative_error_series(x, x_hat)
    per_state = np.sqrt(np.mean(e ** 2, axis=0)) / np.mean(np.abs(x), axis=0)
    values = (100 * rel.mean(), 100 * rel.max(), 100 * per_state.sum(), rel.sum(),
              np.sqrt(np.mean(en ** 2)), en.sum() * dt, np.abs(e).sum())
    return {k: float(v) for k, v in zip(PAPER_SCALE_READINGS, values)}


def paper_scale_table(case: "RgCase", window="after the step", factor=None):
    """The stale physics and the re-identified data-driven filters' errors under every
    named definition and every reading of :data:`PAPER_SCALE_READINGS`, beside the
    paper's 20.47 and 0.15 (from the ledger).

    Returns
    -------
    pandas.DataFrame
        One row per definition or reading: ``stale`` and ``data-driven`` values, their
        ``ratio``, the paper's values and ratio, how far each value is from the paper's
        (``stale / paper``, ``data-driven / paper``) and ``near_both`` (both within
        ``factor`` of the paper's, default :data:`PAPER_SCALE_FACTOR`).
    """
    import pandas as pd

    from .claims import ledger_index

    factor = PAPER_SCALE_FACTOR if factor is None else check("factor", factor, low=1)
    check("window", window, choices=tuple(case.windows))
    led = ledger_index()
    paper = (led["rg.physics_error"]["paper_value"], led["rg.datadriven_error"]["paper_value"])
    t0, t1 = case.windows[window]
    sel = window_mask(case.t, t0, t1)
    dt = float(case.t[1] - case.t[0])
    vals = {}
    for f in (FILTERS[0], FILTERS[2]):
        v = dict(case.errors.loc[(f, window)])
        v.update(error_readings(case.x[sel], case.estimates[f][sel], dt))
        vals[f] = v
    units = {nm: "1" for nm in metrics.NORMALISED_ERRORS}
    units.update({k: u for k, (_, u) in PAPER_SCALE_READINGS.items()})
    rows = []
    for nm in vals[FILTERS[0]]:
        st, dd = vals[FILTERS[0]][nm], vals[FILTERS[2]][nm]
        rs, rd = st / paper[0], dd / paper[1]
        rows.append({"definition": nm, "unit": units[nm], "stale": st, "data-driven": dd,
                     "ratio": st / dd, "paper stale": paper[0], "paper data-driven": paper[1],
                     "paper ratio": paper[0] / paper[1], "stale / paper": rs,
                     "data-driven / paper": rd,
                     "near_both": bool(1 / factor <= rs <= factor and 1 / factor <= rd <= factor)})
    return pd.DataFrame(rows).set_index("definition")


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
    params : dict
        The scenario's values (Rg before and after, times).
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


FILTERS = ("physics, stale Rg", "physics, Rg known", "data-driven, re-identified")


def grid_resistance_case(system, t_step=20.0, t_end=25.0, Rg_before=3.5, Rg_after=2.90,
                         window=0.5, gamma=None, seed=0, excitation="default",
                         settings: CaseSettings = CaseSettings(), progress=True) -> RgCase:
    """The grid-resistance step and the three filters, on one truth record.

    The truth is simulated once (``Rg_before`` until ``t_step``, then ``Rg_after``) with
    the identification excitation running throughout, and its measurements are
    filtered three times:

    * the physics UKF with the stale ``Rg_before`` (no recalibration);
    * the physics UKF with the augmented input ``u_a = [u, Rg]``, ``Rg`` known from
      ``t_step`` on (the paper's Section IV-C.4 and Assumption 1);
    * the data-driven UKF: its first model is identified from the record's window
      ``[settle, settle + t_train]``; from ``t_step`` it collects the measured states
      for ``window`` seconds, re-identifies, and runs the new model from
      ``t_step + window`` on.

    Parameters
    ----------
    system : str
    t_step : float
        Time of the step [s] (paper: 20).
    t_end : float
        End of the record [s] (paper's figure: 25); ``t_step + window < t_end``.
    Rg_before, Rg_after : float
        Grid resistance before and after [ohm] (paper: 3.5 and 2.90).
    window : float
        Data-collection window after the step [s] (paper: 0.5).
    gamma : float, optional
        Sparsity parameter (default: the system's, :meth:`CaseSettings.ident`).
    seed : int
    excitation : Excitation, None or "default"
        The excitation of the record: "default" is the system's identification
        excitation (:meth:`CaseSettings.ident`), which the re-identification window
        needs; ``None``: none, the case where re-identification lacks data.
    settings : CaseSettings
    progress : bool
        tqdm bars over the simulation and the filters.
    """
    from tqdm.auto import tqdm

    check_systems("system", system)
    t_end = check("t_end", t_end, low=0.01, high=1000)
    t_step = check("t_step", t_step, low=settings.settle + settings.t_train, high=t_end,
                   high_open=True)
    window = check("window", window, low=0.01, high=t_end - t_step, high_open=True)
    Rg_before = check("Rg_before", Rg_before, low=0, low_open=True, high=100)
    Rg_after = check("Rg_after", Rg_after, low=0, low_open=True, high=100)
    ident = settings.ident(system)
    gamma = ident.gamma if gamma is None else check("gamma", gamma, low=1, high=1e6)
    if isinstance(excitation, str) and excitation == "default":
        excitation = ident.excitation_for(seed)
    p0 = PVParams().with_(Rg=Rg_before)
    scenario = sim.Scenario((sim.Event(t=t_step, kind="param", name="Rg", value=Rg_after),))
    bar = tqdm(total=5, desc=f"Rg step ({system})", unit="stage", disable=not progress)
    run, y = estimation_record(system, seed, settings, t_end=t_end, scenario=scenario,
                               excitation=excitation, params=p0)
    x_meas = ident.add_noise(run.x, seed)
    bar.update(1)
    S = get_system(system)

    # 1. the physics filter keeps the stale Rg
    stale = run_filter(S.true_model(p0), run, y, settings)
    bar.update(1)
    # 2. the physics filter with the augmented input [u, Rg], Rg known at t_step
    aug_model = est.augmented_physics_model(system, p0, d_names=("Rg",))
    u_aug = est.augment_inputs(run.t, run.u, {"Rg": Rg_before}, (t_step,), ({"Rg": Rg_after},))
    known = run_filter(aug_model, run, y, settings, u=u_aug)
    bar.update(1)
    # 3. data-driven: identified before, re-identified from [t_step, t_step + window]
    t_id0 = settings.settle
    before = identify_record(run, x_meas, gamma, settings, t0=t_id0, t1=t_id0 + settings.t_train)
    after = reidentify(run, x_meas, t_step, t_step + window, gamma, settings)
    bar.update(1)
    schedule = est.ModelSchedule((0.0, t_step + window), (before.model, after.model))
    dd = run_filter(schedule, run, y, settings)
    bar.update(1)
    bar.close()

    estimates = {FILTERS[0]: stale.x, FILTERS[1]: known.x, FILTERS[2]: dd.x}
    windows = {"before the step": (0.0, t_step),
               "collection window": (t_step, t_step + window),
               "after re-identification": (t_step + window, t_end),
               "after the step": (t_step, t_end)}
    errors = window_errors(run.t, run.x, estimates, windows)
    return RgCase(system, run.t, run.x, estimates, errors, before.model, after.model,
                  rg_from_model(before.model), rg_from_model(after.model), windows,
                  dict(t_step=t_step, t_end=t_end, Rg_before=Rg_before, Rg_after=Rg_after,
                       window=window, gamma=gamma, seed=seed))


def reidentification_study(system="single_stage", levels=(0.0, 0.1, 0.3, 1.0), t_step=0.8,
                           window=0.5, Rg_before=3.5, Rg_after=2.90, gamma=None, seed=0,
                           check_length=0.5, error=ERROR_USED, settings: CaseSettings = CaseSettings(),
                           progress=True):
    """What the re-identification needs: excitation in the window, and measured states.

    For each excitation level (a factor on every channel of the system's identification
    excitation, :meth:`CaseSettings.ident`; 0 is no excitation at all), a record
    with the ``Rg`` step is simulated and the window ``[t_step, t_step + window]`` is
    re-identified twice: from the measured states (every state instrumented) and from
    the stale physics filter's estimates (only ``y = [Vod, Voq, Vdc]`` measured). The
    ``Rg`` and ``Lg`` read from the model (:func:`rg_from_model`) are compared with the
    truth, and each re-identified model drives the data-driven UKF on an independent
    excited record of the new plant (seed ``seed + 1``): what a failed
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
    import pandas as pd
    from tqdm.auto import tqdm

    levels = check_list("levels", levels, low=0, high=10)
    check_systems("system", system)
    ident = settings.ident(system)
    gamma = ident.gamma if gamma is None else check("gamma", gamma, low=1, high=1e6)
    t_step = check("t_step", t_step, low=0.01, high=100)
    window = check("window", window, low=0.01, high=10)
    check_length = check("check_length", check_length, low=0.05, high=100)
    check("error", error, choices=tuple(metrics.NORMALISED_ERRORS))
    S = get_system(system)
    p0 = PVParams().with_(Rg=Rg_before)
    p1 = p0.with_(Rg=Rg_after)
    truth_after = S.true_model(p1)
    scenario = sim.Scenario((sim.Event(t=t_step, kind="param", name="Rg", value=Rg_after),))
    base = ident.excitation_for(seed)
    # an independent excited record of the new plant, to try each re-identified model on
    check_run, check_y = estimation_record(system, seed + 1, settings, t_end=check_length,
                                           excitation=ident.excitation_for(seed + 1), params=p1)
    stale_check = metrics.normalised_error(
        error, check_run.x, run_filter(S.true_model(p0), check_run, check_y, settings).x)
    rows = []
    for lev in tqdm(levels, desc="re-identification", unit="level", disable=not progress):
        exc = None if lev == 0 else replace(
            base, vc_dither=base.vc_dither * lev, grid=base.grid * lev,
            pv_current=base.pv_current * lev, pv_steps=base.pv_steps * lev,
            pv_voltage=base.pv_voltage * lev, duty=base.duty * lev)
        t1 = t_step + window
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


# --------------------------------------------------------------------------- 02: identifiability
def identifiability_study(system, excitations, seeds=(0, 1, 2), gammas=None, libraries=None,
                          noise_std=None, settings: CaseSettings = CaseSettings(),
                          progress=True):
    """Support recovery and coefficient errors of the identification, over seeds.

    For every excitation and seed one identification record is simulated and its
    states get white sensor noise; every (library, gamma) is identified on the same
    noisy record, so that the rows of one seed differ by the setting alone.

    Parameters
    ----------
    system : {"single_stage", "two_stage"}
    excitations : dict
        ``{label: overrides}``, the overrides a tuple of ``(field, value)`` of
        :class:`pvdse_helpers.simulate.Excitation` (``()``: its defaults).
    seeds : sequence of int
        Seeds of the excitation tones and of the sensor noise, each >= 0.
    gammas, libraries : sequence, optional
        Default: the system's estimation settings (:meth:`CaseSettings.ident`).
    noise_std : float, optional
        Sensor-noise std [A or V], in [0, 10]; default the system's (0.1).
    settings : CaseSettings
        Method, Savitzky-Golay filter, window.
    progress : bool
        A tqdm bar over the records.

    Returns
    -------
    pandas.DataFrame
        One row per (excitation, library, gamma, seed): ``d_std`` (RMS motion of the
        duty cycle, two-stage) and ``Vod_std`` [V] of the record, the counts of entries
        that ``match`` (within 2 %), are ``off``, ``missing`` or ``spurious`` against the
        plant's exact Xi, ``max_rel_error`` of the kept physical entries, ``recovered``
        (every entry within 2 %, none missing or spurious) and ``bad_rows`` (the
        equations with any entry that is not a match).
    """
    import pandas as pd
    from tqdm.auto import tqdm

    (system,) = check_systems("system", system)
    ident = settings.ident(system)
    if noise_std is not None:
        ident = ident.with_(noise_std=check("noise_std", noise_std, low=0, high=10))
    if not isinstance(excitations, dict) or not excitations:
        raise ParameterError("parameter 'excitations' must be a non-empty dict "
                             "{label: ((field, value), ...)}")
    exc = {str(k): ident.with_(excitation=tuple(v)) for k, v in excitations.items()}  # validates
    seeds = [check(f"seeds[{i}]", s_, low=0, integer=True) for i, s_ in enumerate(seeds)]
    gammas = [ident.gamma] if gammas is None else check_list("gammas", gammas, low=1, high=1e6)
    libraries = ([ident.library] if libraries is None else
                 check_list("libraries", libraries, choices=tuple(idf.LIBRARIES)))
    S = get_system(system)
    truth = S.true_model()
    rows = []
    bar = tqdm(total=len(exc) * len(seeds), desc=f"identifiability ({system})", unit="record",
               disable=not progress)
    for label, st in exc.items():
        for seed in seeds:
            run = sim.identification_run(system, window=st.window, settle=st.settle, seed=seed,
                                         dt=settings.dt, excitation=st.excitation_for(seed))
            x = st.add_noise(run.x, seed)
            rec = dict(excitation=label, seed=seed,
                       d_std=float(run.u[:, S.inputs.index("d")].std()) if "d" in S.inputs else np.nan,
                       Vod_std=float(run.x[:, S.states.index("Vod")].std()))
            for lib in libraries:
                for g in gammas:
                    fit = st.identify(x, run.u, run.dt, S.states, S.inputs, library=lib, gamma=g,
                                      compute_cond=False)
                    cmp = idf.compare_models(fit.model, truth)
                    kept = cmp[cmp.status.isin(["match", "off"])]
                    counts = cmp.status.value_counts()
                    bad = [s_ for s_ in S.states if (cmp[cmp.state == s_].status != "match").any()]
                    rows.append(dict(rec, library=lib, gamma=g,
                                     **{k: int(counts.get(k, 0)) for k in ("match", "off", "missing", "spurious")},
                                     max_rel_error=float(kept.rel_error.max()) if len(kept) else np.nan,
                                     recovered=not bad, bad_rows=", ".join(bad)))
            bar.update(1)
    bar.close()
    cols = ["excitation", "library", "gamma", "seed", "d_std", "Vod_std", "match", "off",
            "missing", "spurious", "max_rel_error", "recovered", "bad_rows"]
    return pd.DataFrame(rows)[cols]


# --------------------------------------------------------------------------- claims
def record_sparsity_claims(rec, result: SweepResult, gammas, system="two_stage",
                           error=ERROR_USED, plateau_tol=0.1):
    """Record the ``gamma.*`` claims from a sparsity sweep; returns the records.

    ``gamma.best`` is the gamma with the lowest mean error over seeds; its note lists
    the gammas whose mean error is within ``plateau_tol`` (10 %, chosen here) of it, and
    what the threshold removes at gamma = 8 and 10. ``gamma.five_removes_terms`` holds
    when the gamma = 5 models miss physical terms and their mean error exceeds the best
    one's by more than the two seed standard deviations together.
    """
    runs = result.runs[result.runs.system == system]
    if runs.empty:
        raise ParameterError(f"the sweep has no runs of system {system!r}")
    out = [rec.record("gamma.set", [float(g) for g in gammas],
                      note="swept here: the paper's set plus the 5 and 10 its text cites"),
           rec.record("gamma.system", system)]
    terms = runs.groupby("gamma")["n_terms"].mean().sort_index()
    grows = bool(np.all(np.diff(terms.values) >= 0) and terms.values[-1] > terms.values[0])
    out.append(rec.record("gamma.support_grows", grows,
                          note="mean nonzero terms of Xi per gamma: "
                               + ", ".join(f"{g:g}: {v:.1f}" for g, v in terms.items())))
    summ = summarise(runs, "gamma", error)
    finite = summ[summ["count"] > 0]
    best = float(finite["mean"].idxmin())
    mb, sb = finite.loc[best, "mean"], np.nan_to_num(finite.loc[best, "std"])
    plateau = [float(g) for g, r in finite.iterrows() if r["mean"] <= (1 + plateau_tol) * mb]
    note = (f"lowest mean {error} over seeds at gamma = {best:g} ({mb:.3g}); within "
            f"{100 * plateau_tol:g} % of it: gamma = {', '.join(f'{g:g}' for g in plateau)}. ")
    for g in (8.0, 10.0):
        if g in summ.index:
            below = below_threshold(system, g)
            note += (f"gamma = {g:g} (mean {summ.loc[g, 'mean']:.3g}): the threshold removes "
                     + ", ".join(f"{r.feature} in d{r.state}/dt ({abs(r.coefficient):.4g} < "
                                 f"{r.threshold:.4g})" for r in below.itertuples())
                     + " from the exact model, and the identified models lack "
                     f"{runs[runs.gamma == g]['n_missing'].mean():.1f} physical terms on average. ")
    status = "reproduced" if best in (8.0, 10.0) else "differs"
    out.append(rec.record("gamma.best", best, status=status, note=note))
    if 5.0 in summ.index:
        miss5 = runs[runs.gamma == 5.0]["n_missing"].mean()
        m5, s5 = summ.loc[5.0, "mean"], summ.loc[5.0, "std"]
        spread = np.nan_to_num(s5) + sb
        worse = bool(np.isnan(m5) or m5 > mb + spread) if best != 5.0 else False
        ok = bool(miss5 > 0 and worse)
        vs8 = ""
        if 8.0 in summ.index:
            miss8 = runs[runs.gamma == 8.0]["n_missing"].mean()
            vs8 = (f"; gamma = 8 (the paper's best): {miss8:.1f} missing, mean "
                   f"{summ.loc[8.0, 'mean']:.3g}, so the paper's contrast of 5 against 8 "
                   + ("does not appear here" if abs(summ.loc[8.0, "mean"] - m5) <= spread
                      else "appears here too"))
        out.append(rec.record("gamma.five_removes_terms", ok,
                              note=f"gamma = 5: {miss5:.1f} physical terms missing on average, "
                                   f"mean {error} {m5:.3g} vs {mb:.3g} at the best gamma "
                                   f"(seed spread {spread:.2g})" + vs8))
    return out


def record_noise_claims(rec, result: SweepResult, sigmas, error=ERROR_USED):
    """Record the ``noise.*`` claims from a noise sweep; returns the records."""
    out = [rec.record("noise.sigma_set", [float(s) for s in sigmas])]
    means = {nm: summarise(result.runs, "sigma", nm)["mean"] for nm in metrics.NORMALISED_ERRORS}
    m = means[error]
    others = "; ".join(f"{nm}: " + ", ".join(f"{v:.3g}" for v in s.values)
                       for nm, s in means.items() if nm != error)
    grows = bool(np.all(np.diff(m.values) > 0))
    out.append(rec.record("noise.error_grows", grows,
                          note=f"mean {error} per sigma " + ", ".join(
                              f"{s:g}: {v:.3g}" for s, v in m.items())
                               + f" (other definitions: {others})"))
    summ = summarise(result.runs, "sigma", error)
    worst = m.idxmax()
    out.append(rec.record("noise.max_error", float(m.max()),
                          note=f"largest Monte-Carlo mean of {error} over sigma (sigma = {worst:g}, "
                               f"{int(summ.loc[worst, 'count'])} seeds, standard error of the mean "
                               f"{summ.loc[worst, 'sem']:.2g}); "
                               f"other definitions: " + ", ".join(
                                   f"{nm} {s.max():.3g}" for nm, s in means.items() if nm != error)))
    return out


def record_rg_claims(rec, case: RgCase, error=ERROR_USED, factor=2.0, rg_tol=0.05):
    """Record the ``rg.*`` claims from a grid-resistance case; returns the records.

    ``rg.step`` and ``rg.window`` are the scenario's values as run (the fast build keeps
    the paper's event times and only ends the record sooner, so they hold in both
    builds). ``rg.physics_error`` and ``rg.datadriven_error`` are the errors after the
    step (``[t_step, t_end]``) under ``error``; their notes give every named definition
    and the readings of :func:`paper_scale_table`. ``factor`` is how much larger the
    stale filter's error after re-identification must be to count as "fails to track"
    (2, chosen here), and ``rg_tol`` the relative accuracy of the re-identified Rg and
    Lg (5 %, chosen here: "a few percent").
    """
    p = case.params
    e = case.errors
    out = [rec.record("rg.step", [p["Rg_before"], p["Rg_after"], p["t_step"]]),
           rec.record("rg.window", [p["t_step"], p["t_step"] + p["window"]])]
    all_defs = lambda f: ", ".join(f"{nm} {e.loc[(f, 'after the step'), nm]:.3g}"
                                   for nm in metrics.NORMALISED_ERRORS)
    scales = paper_scale_table(case)
    near = scales[scales.near_both].index.tolist()
    lo, hi = 1 / PAPER_SCALE_FACTOR, PAPER_SCALE_FACTOR
    one = [f"{nm} ({scales.loc[nm, 'stale']:.3g} and {scales.loc[nm, 'data-driven']:.3g})"
           for nm in scales.index if nm not in near
           and (lo <= scales.loc[nm, "stale / paper"] <= hi
                or lo <= scales.loc[nm, "data-driven / paper"] <= hi)]
    paper_ratio = scales["paper ratio"].iloc[0]
    stale_all = e.loc[(FILTERS[0], "after the step"), error]
    dd_all = e.loc[(FILTERS[2], "after the step"), error]
    why = (f"the paper does not define its normalised error; under {len(scales)} readings "
           f"(the named definitions, percentages, un-normalised sums and integrals over "
           f"[t_step, t_end]) "
           + (f"only {', '.join(near)} land within a factor {PAPER_SCALE_FACTOR:g} of both "
              "of the paper's values; " if near else
              f"none lands within a factor {PAPER_SCALE_FACTOR:g} of both of the paper's "
              "values; ")
           + (f"only one of the two lands near the paper's under {'; '.join(one)}; " if one else "")
           + f"the ratio stale / data-driven is {stale_all / dd_all:.3g} here under {error} "
             f"(paper: {paper_ratio:.3g}); ")
    out.append(rec.record("rg.physics_error", float(stale_all),
                          note=why + f"{error} of the stale physics filter over [t_step, t_end] "
                               f"on the {case.system} system; all definitions: {all_defs(FILTERS[0])}"))
    out.append(rec.record("rg.datadriven_error", float(dd_all),
                          note=why + f"{error} of the re-identified data-driven filter over "
                               f"[t_step, t_end]; all definitions: {all_defs(FILTERS[2])}"))
    stale_after = e.loc[(FILTERS[0], "after re-identification"), error]
    dd_after = e.loc[(FILTERS[2], "after re-identification"), error]
    out.append(rec.record("rg.physics_fails_to_track", bool(stale_after > factor * dd_after),
                          note=f"after re-identification: stale physics {stale_after:.3g}, "
                               f"data-driven {dd_after:.3g} ({error}; criterion: ratio > {factor:g})"))
    dd_before = e.loc[(FILTERS[2], "before the step"), error]
    Rg, Lg = case.rg_after
    p1 = PVParams().with_(Rg=p["Rg_after"])
    rg_err, lg_err = abs(Rg - p1.Rg) / p1.Rg, abs(Lg - p1.Lg) / p1.Lg
    ok = bool(dd_after <= factor * dd_before and rg_err <= rg_tol and lg_err <= rg_tol)
    out.append(rec.record("rg.datadriven_tracks", ok,
                          note=f"data-driven {error}: {dd_before:.3g} before the step, "
                               f"{dd_after:.3g} after re-identification; re-identified "
                               f"Rg = {Rg:.4g} ohm ({100 * rg_err:.2g} %), Lg = {1e3 * Lg:.4g} mH "
                               f"({100 * lg_err:.2g} %)"))
    return out
