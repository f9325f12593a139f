"""What the case-study chapters (02, 05, 06, 07) share: their settings, the simulated
records, identification and filter runs, and the tables of errors.

The paper never defines its "normalised error": every table carries each definition of
:data:`pvdse_helpers.metrics.NORMALISED_ERRORS`, and the book's claims use
:data:`ERROR_USED` (``mean_relative_norm``, the time mean of ``||x - x_hat|| / ||x||``),
the one that reproduces the noise sweep's scale (chapter 06 shows every definition).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import estimate as est
from .. import identify as idf
from .. import metrics
from .. import simulate as sim
from .. import seeding
from ..knobs import catalogue as C
from ..streams import STREAM_WORDS, measurement_stream
from ..systems import get_system
from ..validation import ParameterError, check, check_list


ERROR_USED = "mean_relative_norm"


#: The identification library of each system, from the estimation chapters' set-up
#: :data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS` (its reasons are there).
DEFAULT_LIBRARY = {name: st.library for name, st in idf.ESTIMATION_DEFAULTS.items()}


@dataclass(frozen=True)
class CaseSettings:
    """Settings shared by the three case studies (SI units), each with its source.

    The identification settings (``gamma``, ``method``, ``ident_noise_std``, the
    Savitzky-Golay filter, the excitation) default to ``None``: each system then uses
    its entry of :data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`, the set-up every
    estimation chapter shares (:meth:`ident` merges the two). A value given here
    overrides it for both systems.

    Attributes
    ----------
    ident_window : float
        Length of the identification window [s], the knob ``ident_window``. 0.5 s: the
        paper, Section III-4.
    settle : float
        Excited time dropped before the identification window [s]. 0.2 s chosen here,
        because the excitation is switched on at t = 0 and its transient has died by then.
    t_estimate : float
        Length of each estimation record [s]. The paper does not state the horizon of
        its sweeps; 2 s chosen here (20 000 filter steps), long enough for many
        periods of the slowest excitation tone (2 Hz).
    dt : float
        Sample time of the truth and the filter [s]. 1e-4 s: the paper, Section V-A.
    ident_noise_std : float or None
        Standard deviation of the sensor noise on every state of the identification
        data [A or V], in the range of the knob ``ident_noise_std``. None: the
        estimation default (0.1).
    R_var : float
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
        Sparsity parameter where a chapter needs one model [1] (the knob ``gamma``). None: the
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
    stream : str
        How the measurements reach the filters (:mod:`pvdse_helpers.streams`):
        ``"pmu_interpolated"`` (the paper, Section V-A; non-causal), ``"every_step"``,
        ``"pmu_causal"`` or ``"pmu_hold"``.
    pmu_period : float
        PMU reporting period [s] of the PMU streams (the paper, Section V-A: 0.01 s).
    """

    ident_window: float = 0.5
    settle: float = 0.2
    t_estimate: float = 2.0
    dt: float = 1e-4
    ident_noise_std: float | None = None
    R_var: float = 1e-2
    Q_filter: float = 1e-6
    P0: float = 1.0
    gamma: float | None = None
    method: str | None = None
    savgol_window: int | None = None
    savgol_order: int | None = None
    excitation: tuple | None = None
    engine: str = "numba"
    stream: str = "pmu_interpolated"
    pmu_period: float = 0.01

    SOURCES = {
        "ident_window": "the paper, Section III-4 (0.5 s)",
        "settle": "chosen here: the excitation's switch-on transient has died",
        "t_estimate": "chosen here: the paper gives no horizon for its sweeps",
        "dt": "the paper, Section V-A",
        "R_var": "the paper, Section V-A",
        "Q_filter": "chosen here: the paper gives no filter Q",
        "P0": "chosen here: the filter starts at the known operating point",
        "engine": "compiled engine, equal to filterpy to 1e-9 (chapter 04)",
        "stream": "the paper, Section V-A: PMU samples interpolated to dt",
        "pmu_period": "the paper, Section V-A: PMU reports every 0.01 s",
    }
    #: the identification settings that default to identify.ESTIMATION_DEFAULTS
    IDENT_FIELDS = ("ident_noise_std", "gamma", "method", "savgol_window", "savgol_order", "excitation")

    def __post_init__(self):
        # the knobs' own ranges (pvdse_helpers.knobs.catalogue), the one declaration of each
        C.IDENT_WINDOW.check(self.ident_window)
        C.SETTLE.check(self.settle)
        C.T_ESTIMATE.check(self.t_estimate)
        C.DT.check(self.dt)
        C.IDENT_NOISE_STD.check(self.ident_noise_std)
        C.R_VAR.check(self.R_var)
        check("Q_filter", self.Q_filter, low=0, high=10)
        check("P0", self.P0, low=0, low_open=True, high=1e6)
        C.GAMMA.check(self.gamma)
        C.METHOD.check(self.method)
        C.SAVGOL_WINDOW.check(self.savgol_window)
        if self.savgol_order is not None:
            C.check_savgol(self.savgol_window or idf.ESTIMATION_DEFAULTS["single_stage"].savgol_window,
                           self.savgol_order)
        C.STREAM.check(self.stream)
        C.check_pmu_period(self.pmu_period, self.dt)
        check("engine", self.engine, choices=est.ENGINES)
        for system in C.SYSTEM_NAMES:
            self.ident(system)          # the merged identification settings validate too

    def ident(self, system) -> "idf.IdentificationSettings":
        """The identification settings of ``system``: its estimation defaults
        (:data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`) with this object's
        non-None identification values, ``ident_window`` and ``settle`` applied."""
        check("system", system, choices=C.SYSTEM_NAMES)
        return idf.estimation_settings(system, gamma=self.gamma, method=self.method,
                                       savgol_window=self.savgol_window,
                                       savgol_order=self.savgol_order, ident_noise_std=self.ident_noise_std,
                                       excitation=self.excitation, ident_window=self.ident_window,
                                       settle=self.settle)

    def frame(self, skip=()):
        """The settings as a chapter's table shows them: one row per setting (in words,
        with its unit: :data:`SETTING_WORDS`), its value and its source; ``skip``: the
        settings (code names) left out."""
        rows = [(SETTING_WORDS.get(k, k), v, src) for k, v, src in self.as_rows() if k not in skip]
        return pd.DataFrame(rows, columns=["setting", "value", "source"]).set_index("setting")

    def as_rows(self):
        """(setting, value, source) rows for a chapter's settings table; the
        identification settings are given per system where they differ."""
        rows = [(k, STREAM_WORDS[self.stream] if k == "stream" else getattr(self, k), v)
                for k, v in self.SOURCES.items()]
        ids = {s: self.ident(s) for s in C.SYSTEM_NAMES}
        for k in ("library", "gamma", "method", "savgol_window", "savgol_order", "ident_noise_std",
                  "excitation"):
            vals = {s: i.value_text(k) for s, i in ids.items()}
            why = {s: i.reason(k) for s, i in ids.items()}
            # per system where they differ, the system in words ("single-stage: ...")
            val = (next(iter(vals.values())) if len(set(vals.values())) == 1
                   else "; ".join(f"{s.replace('_', '-')}: {v}" for s, v in vals.items()))
            src = (next(iter(why.values())) if len(set(why.values())) == 1
                   else " | ".join(f"{s.replace('_', '-')}: {v}" for s, v in why.items()))
            rows.append((k, val, src + " (identify.ESTIMATION_DEFAULTS)"))
        return rows


#: every setting of :class:`CaseSettings` in words, with its unit (the identification
#: settings as :data:`pvdse_helpers.identify.settings.FIELD_WORDS` names them)
SETTING_WORDS = {
    **idf.settings.FIELD_WORDS,
    "t_estimate": "estimation horizon [s]",
    "dt": "time step [s]",
    "R_var": "measurement-noise variance R, times I [V\u00b2]",
    "Q_filter": "the filter's process-noise variance Q, times I [A\u00b2 or V\u00b2 per step]",
    "P0": "initial covariance P\u2080, times I [A\u00b2 or V\u00b2]",
    "engine": "UKF engine",
    "stream": "measurement stream",
    "pmu_period": "PMU reporting period [s]",
}


def check_systems(name, systems):
    """A list of system names, each ``"single_stage"`` or ``"two_stage"``."""
    if isinstance(systems, str):
        systems = [systems]
    out = check_list(name, systems, choices=C.SYSTEM_NAMES)
    if len(set(out)) != len(out):
        raise ParameterError(f"parameter {name!r} names a system twice: {out!r}")
    return out


def _seed_list(n_seeds, first_seed=0):
    n = C.N_SEEDS.check(n_seeds)
    s0 = check("first_seed", first_seed, low=0, high=10 ** 6, integer=True)
    return list(range(s0, s0 + n))


def training_data(system, seed, settings: CaseSettings = CaseSettings(), params=None,
                  process_noise=None):
    """An excited identification record, with sensor noise on every state.

    The excitation and the noise are the system's identification settings
    (:meth:`CaseSettings.ident`).

    Returns
    -------
    run : SimResult
        The true record (``settings.ident_window`` seconds after ``settings.settle``).
    x_meas : ndarray, shape (N, n)
        ``run.x`` plus white noise of std ``ident_noise_std`` (seeded by ``seed``).
    """
    ident = settings.ident(system)
    run = sim.identification_run(system, params=params, window=ident.ident_window,
                                 settle=ident.settle, seed=seed, dt=settings.dt,
                                 excitation=ident.excitation_for(seed),
                                 process_noise=process_noise, progress=False)
    return run, ident.add_noise(run.x, seed)


def estimation_record(system, seed, settings: CaseSettings = CaseSettings(), t_end=None,
                      scenario=None, process_noise=None, excitation="default", params=None,
                      progress=False):
    """A truth record for the filters and its noisy measurements ``y = [Vod, Voq, Vdc]``,
    as ``settings.stream`` delivers them to the filter (:func:`pvdse_helpers.streams.measurement_stream`).

    The record has its own excitation (the stream ``(seed, "truth_excitation")``, so it
    differs from every identification record) unless ``excitation`` is given (``None``
    for none); its process and sensor noise are the streams ``process_noise`` and
    ``sensor_noise`` of ``seed`` (:mod:`pvdse_helpers.seeding`).

    Returns
    -------
    run : SimResult
    y : ndarray, shape (N, 3)
    """
    if isinstance(excitation, str) and excitation == "default":
        excitation = sim.Excitation(seed=seeding.derive(int(seed), "truth_excitation"))
    t_end = settings.t_estimate if t_end is None else t_end
    run = sim.simulate(system, t_end=t_end, dt=settings.dt, params=params,
                       excitation=excitation, scenario=scenario, process_noise=process_noise,
                       seed=seeding.rng(int(seed), "process_noise"), progress=progress)
    y = sim.measure(run, names=get_system(system).measured, R=settings.R_var,
                    seed=seeding.rng(int(seed), "sensor_noise"))
    return run, measurement_stream(run.t, y, settings.stream, settings.pmu_period)


def identify_record(run, x_meas, gamma=None, settings: CaseSettings = CaseSettings(),
                    library=None, t0=None, t1=None, ident=None):
    """Identify a record (optionally its window ``[t0, t1]``): by default Algorithm 1 with
    the system's settings (:meth:`CaseSettings.ident`).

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
    ident : IdentificationSettings, optional
        The identification settings to use instead of the system's (e.g.
        ``settings.ident(system).contribution()``); ``gamma`` and ``library`` must then
        be None.
    """
    S = get_system(run.system)
    if ident is None:
        ident = settings.ident(run.system)
        if gamma is not None:
            ident = ident.with_(gamma=gamma)
        if library is not None:
            ident = ident.with_(library=library)
    elif gamma is not None or library is not None:
        raise ParameterError("parameters 'gamma' and 'library' must be None when 'ident' is given "
                             "(the settings object holds them)")
    elif not isinstance(ident, idf.IdentificationSettings):
        raise ParameterError(f"parameter 'ident' must be an IdentificationSettings, got {type(ident).__name__}")
    sel = np.ones(len(run.t), dtype=bool)
    if t0 is not None:
        sel &= run.t >= t0 - 0.5 * run.dt
    if t1 is not None:
        sel &= run.t <= t1 + 0.5 * run.dt
    if sel.sum() < 3 * ident.savgol_window:
        raise ParameterError(f"identification window [{t0}, {t1}] s holds {int(sel.sum())} "
                             f"samples; at least {3 * ident.savgol_window} are needed")
    x, u = np.asarray(x_meas, dtype=float)[sel], run.u[sel]
    return ident.identify(x, u, run.dt, S.states, S.inputs, compute_cond=False)


def run_filter(model, run, y, settings: CaseSettings = CaseSettings(), Q=None, u=None,
               progress=False):
    """The UKF with ``model`` (a FeatureModel or a ModelSchedule) on a record.

    The filter starts at the record's true initial state with covariance
    ``settings.P0 I``; ``Q`` defaults to ``settings.Q_filter``. ``u`` overrides the
    inputs (the augmented input ``[u, d]``).
    """
    S = get_system(run.system)
    ukf = est.UKFSettings(dt=settings.dt, measured=S.measured, R=settings.R_var,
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


def missing_true_terms(model, reference):
    """``(feature, state)`` pairs of ``reference`` that ``model`` lacks."""
    cmp = idf.compare_models(model, reference)
    miss = cmp[cmp.status == "missing"]
    return list(zip(miss.feature, miss.state))


@dataclass
class StudySweep:
    """What a sweep returns.

    Attributes
    ----------
    runs : pandas.DataFrame
        One row per (system, swept value, seed): the run's settings, the number of
        nonzero terms, whether the filter diverged, its NIS health verdict (``healthy``),
        and every named error.
    models : dict
        Identified models keyed by ``(system, value, seed)`` (sparsity sweep) or
        ``(system, seed)`` (noise sweep).
    examples : dict
        One truth record and estimate per (system, value) for the figures:
        ``{key: (t, x_true, x_hat)}`` from the first seed.
    settings : CaseSettings
    reference : pandas.DataFrame or None
        Runs of a reference rule beside the swept values, with the columns of ``runs``
        (the sparsity sweep: the contribution rule, which needs no gamma).
    streams : pandas.DataFrame or None
        The same filters on the same records under other measurement streams
        (:mod:`pvdse_helpers.streams`): the columns of ``runs`` and ``stream``.
    """

    runs: object
    models: dict = field(default_factory=dict)
    examples: dict = field(default_factory=dict)
    settings: CaseSettings = field(default_factory=CaseSettings)
    reference: object = None
    streams: object = None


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


def _diverged_row(err):
    """The row of a diverged filter: NaN errors and its message."""
    return dict(diverged=True, note=str(err), healthy=False, _x_hat=None,
                **{k: float("nan") for k in metrics.NORMALISED_ERRORS})


def _filter_errors(model, run, y, settings, Q=None):
    """Errors of one filter run; a diverged filter gives NaN errors and its message."""
    try:
        res = run_filter(model, run, y, settings, Q=Q)
    except est.FilterDivergedError as err:
        return _diverged_row(err)
    return dict(diverged=False, note="", healthy=res.health.ok, _x_hat=res.x, **error_row(run.x, res.x))


def _filter_errors_many(models, runs, ys, settings, Qs=None):
    """:func:`_filter_errors` of many filters on records of one time grid, run together by
    :func:`pvdse_helpers.estimate.run_ukf_batch` (engine "numba"; a diverged filter stops
    and the others go on); the filterpy engine runs one filter at a time."""
    Qs = [None] * len(models) if Qs is None else list(Qs)
    if settings.engine == "numba" and len(models) > 1:
        S = get_system(runs[0].system)
        ukfs = [est.UKFSettings(dt=settings.dt, measured=S.measured, R=settings.R_var,
                                Q=settings.Q_filter if q is None else q) for q in Qs]
        with warnings.catch_warnings():      # verdicts kept in the "healthy" column
            warnings.simplefilter("ignore", est.FilterHealthWarning)
            res = est.run_ukf_batch(list(models), runs[0].t, np.stack([r.u for r in runs]),
                                    np.stack(ys), np.stack([r.x[0] for r in runs]), settings.P0,
                                    ukfs, progress=False, on_divergence="return")
        return [_diverged_row(r) if isinstance(r, est.FilterDivergedError) else
                dict(diverged=False, note="", healthy=r.health.ok, _x_hat=r.x, **error_row(run.x, r.x))
                for r, run in zip(res, runs)]
    return [_filter_errors(m, r, y, settings, Q=q) for m, r, y, q in zip(models, runs, ys, Qs)]
