"""Every method on the same records: prediction, estimation, noise, events, time.

For each system:

1. one excited closed-loop identification record (``studies.training_data``, the
   estimation chapters' excitation) and, for the prediction errors, a held-out one of
   another seed (its true states);
2. at every identification noise std: each method identified on the same noisy record,
   its one-step and free-run errors on the held-out record
   (:mod:`.prediction`), and its UKF on one estimation record
   (``studies.estimation_record``), the error of all states and of the unmeasured
   currents on their own;
3. two event records, excited as the identification records: ``Rg`` steps at
   ``t_event`` (each method's filter keeps its model; then each method is re-identified on
   the ``ident_window`` seconds after the step and its filter switches to the new model,
   the physics model being told the new ``Rg``, the paper's Assumption 1), and the grid
   voltage sags at ``t_event`` (models kept: the operating point moves away from the one
   the model was identified at). The re-identified filter switches to its new model at
   the end of the window *plus the CPU time of the fit* (``time.thread_time`` around the
   fit, rounded up to the next step): the model is not there before it is computed;
4. beside the chapter's EDMDc, its variants (:data:`.edmdc.EDMD_VARIANTS`: SVD truncation,
   ridge, state x input products) on the same event records.

Measurement streams (:mod:`pvdse_helpers.streams`): the main comparison's UKF column is
run on every stream of ``settings.streams`` (table ``Comparison.streams``), the noise
degradation on ``settings.stream`` (default the paper's, ``pmu_interpolated``); every
event filter runs on every stream of ``settings.streams`` (column ``stream`` of
``Comparison.events``), so that a verdict judged on the paper's stream can say what the
others give. The fits do not depend on the stream (they read the noisy states). The
filters of one record run together (:func:`pvdse_helpers.estimate.run_ukf_batch`), the
re-identified ones (a model switch) one by one.

Errors are the book's ``mean_relative_norm`` (``pvdse_helpers/metrics.py``): the time
mean of ``||x - x_hat|| / ||x||`` over the states compared.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
from tqdm.auto import tqdm


from .. import seeding
from . import common as cs
from .. import estimate as est
from .. import streams as sm
from .. import metrics
from .. import simulate as sim
from ..identify.cache import disabled as cache_disabled
from ..knobs import catalogue as C
from ..systems import PVParams, get_system
from ..numtext import best_of, listed
from ..validation import ParameterError, check, check_list
from ..methods.edmdc import EDMD_VARIANTS
from ..methods.names import METHODS, resolve
from ..methods.prediction import free_run_error, one_step_error
from ..methods.registry import fit_method

__all__ = ["ComparisonSettings", "Comparison", "compare_methods", "check_dt", "current_columns",
           "variant_key", "switch_step", "chapter_settings", "setup_facts", "one_step_facts", "free_run_facts", "ukf_by_stream",
           "stream_span_facts"]


def variant_key(name) -> str:
    """The ``method`` of an EDMDc variant's rows in ``Comparison.events``: ``"edmdc/svd"``
    (the variant ``"plain"`` is the chapter's ``"edmdc"`` itself)."""
    return "edmdc" if name == "plain" else f"edmdc/{name}"


def switch_step(k_end, cpu_seconds, dt) -> int:
    """The first step at which a model fitted on a window ending at step ``k_end`` can run:
    ``k_end`` plus the fit's CPU time, rounded up to whole steps."""
    return int(k_end + int(np.ceil(max(float(cpu_seconds), 0.0) / dt - 1e-9)))


@dataclass(frozen=True)
class ComparisonSettings:
    """The study's settings (SI units); chapter 09's parameters fill it.

    Attributes
    ----------
    systems : tuple of str
    methods : tuple of str
        Keys of :data:`.registry.METHODS`.
    noise_levels : tuple of float
        Identification noise stds of the degradation study [A or V].
    ident_noise_std : float
        The noise std of the main comparison [A or V] (added to the levels).
    t_estimate : float
        Length of the estimation record [s].
    ident_window : float
        Identification window, before and after the ``Rg`` step [s].
    t_event : float
        Time of the ``Rg`` step and of the sag in the event records [s].
    t_after : float
        Record length after ``t_event + ident_window`` [s].
    Rg_after : float
        Grid resistance after the step [ohm] (the knob ``Rg_after``; before: the paper's 3.5).
    sag : float
        Grid voltage after the sag, a fraction of the nominal [1] (the knob ``sag``; not
        chapter 08's ``V_sag``, a voltage).
    edmd_degree : int
        Degree of the EDMD dictionary.
    burn_in : float
        Initial time left out of every error [s].
    n_event_seeds : int
        Event records per event (their own excitation and noise draws); the verdicts of
        :mod:`.verdicts` read each record's ratios and average them.
    seed : int
    stream : str
        The measurement stream of the main table, the noise degradation and the verdicts
        (default the paper's, :data:`pvdse_helpers.streams.PAPER_STREAM`).
    streams : tuple of str
        The streams the main comparison's UKF column and the event filters also run on
        (must hold ``stream``).
    pmu_period : float
        PMU reporting period [s].
    edmd_variants : tuple of str
        Keys of :data:`.edmdc.EDMD_VARIANTS` run on the event records beside the chapter's
        EDMDc (when ``"edmdc"`` is among the methods), on ``stream`` and ``"every_step"``.
    event_streams : tuple of str, optional
        The streams of the event filters (default: ``stream``, ``"every_step"`` and the
        causal ``"pmu_causal"``, those of ``streams``); each must be in ``streams``.
    """

    systems: tuple = C.SYSTEM_NAMES
    methods: tuple = tuple(METHODS)
    noise_levels: tuple = (0.01, 0.1, 1.0)
    ident_noise_std: float = 0.1
    t_estimate: float = 1.0
    ident_window: float = 0.5
    t_event: float = 0.5
    t_after: float = 0.5
    Rg_after: float = 2.9
    sag: float = 0.8
    edmd_degree: int = 2
    burn_in: float = 0.05
    n_event_seeds: int = 1
    seed: int = 0
    stream: str = sm.PAPER_STREAM
    streams: tuple = sm.STREAMS
    pmu_period: float = 0.01
    edmd_variants: tuple = tuple(k for k in EDMD_VARIANTS if k != "plain")
    event_streams: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "systems", tuple(cs.check_systems("systems", list(self.systems))))
        object.__setattr__(self, "methods", tuple(check_list("methods", list(self.methods),
                                                             choices=tuple(METHODS))))
        object.__setattr__(self, "noise_levels", tuple(check_list("noise_levels", list(self.noise_levels),
                                                                  low=0, high=10)))
        C.IDENT_NOISE_STD.require(self.ident_noise_std)
        C.T_ESTIMATE.check(self.t_estimate)
        C.IDENT_WINDOW.require(self.ident_window)
        check("t_after", self.t_after, low=0.01, high=100)
        C.RG_AFTER.check(self.Rg_after)
        C.SAG.check(self.sag)
        check("edmd_degree", self.edmd_degree, low=1, high=3, integer=True)
        check("burn_in", self.burn_in, low=0, high=self.t_estimate, high_open=True)
        check("t_event", self.t_event, low=self.burn_in, low_open=True, high=100)
        check("n_event_seeds", self.n_event_seeds, low=1, high=100, integer=True)
        C.SEED.check(self.seed)
        sm.check_stream(self.stream)
        object.__setattr__(self, "streams", tuple(check_list("streams", list(self.streams),
                                                             choices=sm.STREAMS)))
        if self.stream not in self.streams:
            raise ParameterError(f"parameter 'streams' must hold the stream {self.stream!r}, "
                                 f"got {list(self.streams)}")
        C.check_pmu_period(self.pmu_period, cs.CaseSettings.dt)
        object.__setattr__(self, "edmd_variants", tuple(check_list(
            "edmd_variants", list(self.edmd_variants), choices=tuple(EDMD_VARIANTS))))
        if self.event_streams is None:
            ev = tuple(dict.fromkeys(s for s in (self.stream, "every_step", "pmu_causal") if s in self.streams))
        else:
            ev = tuple(dict.fromkeys(check_list("event_streams", list(self.event_streams), choices=self.streams)))
        object.__setattr__(self, "event_streams", ev)

    @property
    def levels(self) -> list:
        return sorted(set(self.noise_levels) | {self.ident_noise_std})

    def case(self, ident_noise_std=None, stream=None) -> "cs.CaseSettings":
        return cs.CaseSettings(ident_window=self.ident_window, t_estimate=self.t_estimate,
                               ident_noise_std=self.ident_noise_std if ident_noise_std is None else ident_noise_std,
                               stream=self.stream if stream is None else stream,
                               pmu_period=self.pmu_period)

    @property
    def event_methods(self) -> tuple:
        """The ``method`` values of the event rows: the methods, then the EDMDc variants."""
        extra = tuple(variant_key(v) for v in self.edmd_variants if v != "plain") \
            if "edmdc" in self.methods else ()
        return tuple(self.methods) + extra


@dataclass
class Comparison:
    """What :func:`compare_methods` returns.

    Attributes
    ----------
    settings : ComparisonSettings
    runs : pandas.DataFrame
        One row per (system, method, ident_noise_std), filters on ``settings.stream``:
        ``fit_seconds``, ``n_terms``, ``one_step``, ``free_run``, ``ukf_all``,
        ``ukf_currents``, ``diverged``.
    events : pandas.DataFrame
        One row per (system, method, event, seed, stream): ``before``, ``after`` (model
        kept), ``after_reid`` (re-identified, ``Rg`` only), ``reid_seconds`` (wall time
        of the fit), ``reid_cpu_seconds`` (its CPU time), ``switch_delay`` (the time from
        the window's end to the switch [s]), ``after_reid_at_end`` (the filter switched at
        the window's end, as if the fit took no time; on ``settings.stream`` and
        ``"every_step"`` only) and the same for the currents (``*_currents``). ``method`` is also an EDMDc variant (:func:`variant_key`).
    fits : dict
        ``(system, method) -> MethodFit`` at the main noise std.
    records : dict
        ``system -> (SimResult, y)``: the estimation record, for the real-time figures.
    examples : dict
        ``(system, event) -> (t, x, {method: x_hat})`` of the first event record, on
        ``settings.stream``.
    streams : pandas.DataFrame
        One row per (system, method, stream) at the main noise std: ``ukf_all``,
        ``ukf_currents``.
    measurements : dict
        ``system -> {stream: y}``: the estimation record's measurements on every stream.
    """

    settings: ComparisonSettings
    runs: object
    events: object
    fits: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    examples: dict = field(default_factory=dict)
    streams: object = None
    measurements: dict = field(default_factory=dict)

    def main(self):
        """The rows at the main noise std, indexed by (system, method)."""
        r = self.runs[self.runs.ident_noise_std == self.settings.ident_noise_std]
        return r.set_index(["system", "method"]).drop(columns="ident_noise_std")

    def event_means(self, stream=None):
        """The event errors on ``stream`` (default ``settings.stream``) averaged over the
        event seeds, indexed by (system, event, method)."""
        ev = self.event_rows(stream)
        return ev.drop(columns=["seed", "stream"]).groupby(["system", "event", "method"], sort=False).mean()

    def event_rows(self, stream=None):
        """The event rows of one stream (default ``settings.stream``), every seed."""
        stream = self.settings.stream if stream is None else sm.check_stream(stream)
        ev = self.events
        if "stream" not in ev:                   # rows of one stream only: the settings'
            return ev.assign(stream=self.settings.stream) if stream == self.settings.stream else ev.iloc[:0]
        return ev[ev.stream == stream]


def current_columns(state_names) -> list:
    """Indices of the currents (the states the filter does not measure)."""
    return [j for j, s in enumerate(state_names) if s.startswith("I")]


def check_dt(fit, dt):
    """Refuse a discrete-time model used at another step than its data's."""
    if fit.discrete and not np.isclose(fit.dt, dt, rtol=1e-9):
        raise ParameterError(f"the {fit.method} model is a discrete map at dt = {fit.dt:g} s; "
                             f"the filter runs at dt = {dt:g} s")


def _errors(x, xh, start, stop=None):
    sl = slice(start, stop)
    cur = current_columns(get_system("two_stage").states[:x.shape[1]])
    return (metrics.mean_relative_norm(x[sl], xh[sl]),
            metrics.mean_relative_norm(x[sl][:, cur], xh[sl][:, cur]))


def _batch(fits, run, ys, case, x0=None, P0=None, spans=None, keep=None):
    """Filters ``(fit, stream)`` on one record, ``ys[stream]`` their measurements, in one
    :func:`pvdse_helpers.estimate.run_ukf_batch` call in which a diverged filter stops
    (its place holds its FilterDivergedError) and the others go on. They start at the
    record's true initial state with ``case.P0`` unless ``x0``, ``P0`` and ``spans`` say
    otherwise; ``keep`` as in run_ukf_batch."""
    for fit, _ in fits:
        check_dt(fit, run.dt)
    S = get_system(run.system)
    ukf = est.UKFSettings(dt=case.dt, measured=S.measured, R=case.R_var, Q=case.Q_filter)
    B = len(fits)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", est.FilterHealthWarning)
        return est.run_ukf_batch([f.model for f, _ in fits], run.t, run.u,
                                 np.stack([ys[st] for _, st in fits]),
                                 np.repeat(run.x[:1], B, axis=0) if x0 is None else x0,
                                 case.P0 if P0 is None else P0, ukf, spans=spans, keep=keep,
                                 progress=False, on_divergence="return")


def _estimate(r):
    """A filter's estimates, or None when it diverged."""
    return None if isinstance(r, est.FilterDivergedError) else r.x


def _filter_many(fits, run, ys, case):
    """Estimates (or None for a diverged filter) of filters ``(fit, stream)`` on one
    record (:func:`_batch`)."""
    return [_estimate(r) for r in _batch(fits, run, ys, case)]


def _switched(kept, switches, run, ys, case):
    """Estimates (or None) of the filters whose model switches: ``switches`` holds
    ``(job, (fit, stream), k)``, the filter ``kept[job]`` (a result of :func:`_batch`, which
    kept its state at sample ``k``) going on from ``t[k]`` with ``fit``'s model. That is the
    filter of a :class:`pvdse_helpers.estimate.ModelSchedule` switching at ``t[k]`` (equal
    to it exactly), with the first model's part taken from the filter already run; one
    batch for them all. A filter that diverged before ``k`` gives None."""
    go = [(job, fs, k) for job, fs, k in switches if k in (kept[job].kept or {})]
    out = {}
    if go:
        res = _batch([fs for _, fs, _ in go], run, ys, case,
                     x0=np.stack([kept[job].kept[k][0] for job, _, k in go]),
                     P0=np.stack([kept[job].kept[k][1] for job, _, k in go]),
                     spans=[(k, len(run.t)) for *_, k in go])
        for (job, _, k), r in zip(go, res):
            out[(job, k)] = None if isinstance(r, est.FilterDivergedError) else np.concatenate(
                [kept[job].x[:k + 1], r.x[1:]])
    return [out.get((job, k)) for job, _, k in switches]


def _streams_of(run, y, st):
    """``{stream: measurements}`` of a record's noisy measurements ``y`` (every step)."""
    return {name: sm.measurement_stream(run.t, y, name, st.pmu_period) for name in st.streams}


def _event_record(system, kind, st: ComparisonSettings, case, seed):
    """An event record and its noisy measurements at every step."""
    ident = case.ident(system)
    t_end = st.t_event + st.ident_window + st.t_after
    ev = (sim.Event(st.t_event, "param", "Rg", st.Rg_after) if kind == "Rg"
          else sim.Event(st.t_event, "grid_voltage", value=st.sag))
    run = sim.simulate(system, t_end=t_end, dt=case.dt, excitation=ident.excitation_for(seed),
                       scenario=sim.Scenario((ev,)), seed=seeding.rng(seed, "process_noise"), progress=False)
    y = sim.measure(run, names=get_system(system).measured, R=case.R_var, seed=seeding.rng(seed, "sensor_noise"))
    return run, y


def compare_methods(settings: ComparisonSettings = ComparisonSettings(), progress=True) -> Comparison:
    """Run the whole comparison (see the module docstring)."""
    st = settings
    rows, ev_rows, stream_rows, fits, records, examples, measurements = [], [], [], {}, {}, {}, {}
    keys = list(st.event_methods)                   # methods, then the EDMDc variants
    variant_options = {variant_key(v): EDMD_VARIANTS[v][0] for v in st.edmd_variants}
    n_total = len(st.systems) * (len(st.methods) * len(st.levels) + 2 * len(keys) * st.n_event_seeds
                                 * len(st.event_streams))
    bar = tqdm(total=n_total, desc="methods", disable=not progress)
    burn = int(round(st.burn_in / 1e-4))

    def fit_key(key, system, x, u, dt, ident, params=None):
        # every fit runs (the build's identification cache off): its time is a result, and
        # the re-identified filters switch after its CPU time
        S = get_system(system)
        with cache_disabled():
            if key in variant_options:
                return fit_method("edmdc", system, x, u, dt, S.states, S.inputs, ident, params=params,
                                  edmd_degree=st.edmd_degree, edmd=variant_options[key])
            return fit_method(key, system, x, u, dt, S.states, S.inputs, ident, params=params,
                              edmd_degree=st.edmd_degree)

    for system in st.systems:
        case = st.case()
        train, _ = cs.training_data(system, st.seed, case)
        held, _ = cs.training_data(system, seeding.derive(st.seed, "held_out_record"), case)
        run, y_every = cs.estimation_record(system, st.seed, replace(case, stream="every_step"))
        ys = _streams_of(run, y_every, st)
        records[system] = (run, ys[st.stream])
        measurements[system] = ys
        for level in st.levels:
            ident = case.ident(system).with_(ident_noise_std=level)
            x_meas = ident.add_noise(train.x, st.seed)
            level_fits = {}
            for key in st.methods:
                level_fits[key] = fit_key(key, system, x_meas, train.u, train.dt, ident)
                bar.update()
            main = level == st.ident_noise_std
            if main:
                fits.update({(system, k): f for k, f in level_fits.items()})
                for v in variant_options:
                    fits[(system, v)] = fit_key(v, system, x_meas, train.u, train.dt, ident)
            jobs = [(k, name) for k in st.methods for name in (st.streams if main else (st.stream,))]
            xs = _filter_many([(level_fits[k], name) for k, name in jobs], run, ys, case)
            for (key, name), xh in zip(jobs, xs):
                e_all, e_cur = _errors(run.x, xh, burn) if xh is not None else (np.inf, np.inf)
                if main:
                    stream_rows.append(dict(system=system, method=key, stream=name, ukf_all=e_all,
                                            ukf_currents=e_cur))
                if name != st.stream:
                    continue
                fit = level_fits[key]
                rows.append(dict(system=system, method=key, ident_noise_std=level, fit_seconds=fit.fit_seconds,
                                 n_terms=fit.n_terms,
                                 one_step=one_step_error(fit.model, held.x, held.u, held.dt),
                                 free_run=free_run_error(fit.model, held.x, held.u, held.dt),
                                 ukf_all=e_all, ukf_currents=e_cur, diverged=xh is None))
        ident = case.ident(system)
        for kind, i in [(k, i) for k in ("Rg", "sag") for i in range(st.n_event_seeds)]:
            eseed = seeding.derive(st.seed, "event_record", i)
            erun, ey = _event_record(system, kind, st, case, eseed)
            eys = _streams_of(erun, ey, st)
            k_ev = int(np.searchsorted(erun.t, st.t_event - 0.5 * erun.dt))
            k_re = int(np.searchsorted(erun.t, st.t_event + st.ident_window - 0.5 * erun.dt))
            k_after = k_re if kind == "Rg" else k_ev
            variant_streams = tuple(dict.fromkeys(n for n in (st.stream, "every_step") if n in st.event_streams))
            jobs = [(k, name) for k in keys
                    for name in (variant_streams if k in variant_options else st.event_streams)]
            new_fits, k_sw, at_end = {}, {}, set()
            if kind == "Rg":
                x_meas = ident.add_noise(erun.x, eseed)
                sel = slice(k_ev, k_re)
                params = PVParams().with_(Rg=st.Rg_after)
                for key in keys:
                    new_fits[key] = fit_key(key, system, x_meas[sel], erun.u[sel], erun.dt, ident, params=params)
                    k_sw[key] = min(switch_step(k_re, new_fits[key].cpu_seconds, erun.dt), len(erun.t) - 2)
                # the same filter switched at the window's end too, as if the fit took no
                # time (what the fit's CPU time costs), on two streams
                at_end = {(key, name) for key, name in jobs
                          if name in (st.stream, "every_step") and key not in variant_options}
            # the filters that keep their model, each keeping its state where the
            # re-identified one takes over; then those, in one batch
            res = _batch([(fits[(system, k)], name) for k, name in jobs], erun, eys, case,
                         keep=[(k_sw[k],) + ((k_re,) if (k, name) in at_end and k_sw[k] > k_re else ())
                               for k, name in jobs] if kind == "Rg" else None)
            kept = {job: _estimate(r) for job, r in zip(jobs, res)}
            switches = ([(job, (new_fits[job[0]], job[1]), k_sw[job[0]]) for job in jobs]
                        + [(job, (new_fits[job[0]], job[1]), k_re) for job in jobs
                           if job in at_end and k_sw[job[0]] > k_re]) if kind == "Rg" else []
            switched = dict(zip([(job, k) for job, _, k in switches],
                                _switched(dict(zip(jobs, res)), switches, erun, eys, case)))
            shown = {}
            for key, name in jobs:
                xh = kept[(key, name)]
                row = dict(system=system, method=key, event=kind, seed=eseed, stream=name)
                if xh is None:
                    row.update(before=np.inf, after=np.inf, before_currents=np.inf, after_currents=np.inf)
                else:
                    row["before"], row["before_currents"] = _errors(erun.x, xh, burn, k_ev)
                    row["after"], row["after_currents"] = _errors(erun.x, xh, k_after)
                    if name == st.stream and key in st.methods:
                        shown[key] = xh
                if kind == "Rg":
                    new = new_fits[key]
                    xr = switched[((key, name), k_sw[key])]
                    row.update(reid_seconds=new.fit_seconds, reid_cpu_seconds=new.cpu_seconds,
                               switch_delay=float(erun.t[k_sw[key]] - erun.t[k_re]))
                    if xr is None:
                        row.update(after_reid=np.inf, after_reid_currents=np.inf)
                    else:
                        row["after_reid"], row["after_reid_currents"] = _errors(erun.x, xr, k_re)
                        if name == st.stream and key in st.methods:
                            shown[key + " (re-identified)"] = xr
                    if (key, name) in at_end and k_sw[key] > k_re:
                        xe = switched[((key, name), k_re)]
                        row["after_reid_at_end"] = _errors(erun.x, xe, k_re)[0] if xe is not None else np.inf
                    elif (key, name) in at_end:
                        row["after_reid_at_end"] = row["after_reid"]
                ev_rows.append(row)
                bar.update()
            if i == 0:
                examples[(system, kind)] = (erun.t, erun.x, shown)
    bar.close()
    return Comparison(st, pd.DataFrame(rows), pd.DataFrame(ev_rows), fits, records, examples,
                      streams=pd.DataFrame(stream_rows), measurements=measurements)


def chapter_settings(cfg) -> ComparisonSettings:
    """The comparison of chapter 09 from its configuration ``cfg`` (``configure("09_methods",
    ...)``): its systems, the methods ``cfg.ident_method`` names (with the physics bound),
    noise levels, records, events, stream and seed."""
    return ComparisonSettings(
        systems=tuple(cfg.systems), methods=tuple(resolve(cfg.ident_method)), noise_levels=tuple(cfg.noise_levels),
        ident_noise_std=cfg.ident_noise_std, t_estimate=cfg.t_estimate, ident_window=cfg.ident_window,
        t_event=cfg.t_event, t_after=cfg.t_after, Rg_after=cfg.Rg_after, sag=cfg.sag,
        edmd_degree=cfg.edmd_degree, n_event_seeds=cfg.n_seeds, seed=cfg.seed,
        stream=cfg.stream, pmu_period=cfg.pmu_period)


def setup_facts(cfg) -> dict:
    """The set-up as chapter 09's prose states it, by glue name: the noise stds in words
    (``noise_std_text``: the degradation study's, and the main comparison's among or beside
    them), the stream in words and the look-ahead [ms] of the chapter's stream and of the
    causal one, and what each timing kept (``repeats_text``: "the best of 3 runs")."""
    text = f"at every noise std of {listed(f'{v:g}' for v in sorted(set(cfg.noise_levels)))} A or V"
    text += (f" (the main comparison at {cfg.ident_noise_std:g})" if cfg.ident_noise_std in cfg.noise_levels
             else f", and at {cfg.ident_noise_std:g} A or V (the main comparison)")
    return {"noise_std_text": text,
            "stream_words": sm.STREAM_WORDS[cfg.stream],
            "look_ahead_ms": 1e3 * sm.look_ahead(cfg.stream, cfg.pmu_period),
            "causal_look_ahead_ms": 1e3 * sm.look_ahead("pmu_causal", cfg.pmu_period),
            "repeats_text": best_of(cfg.repeats)}


def one_step_facts(main, settings: ComparisonSettings) -> dict:
    """``one_step_text``: on which system each discrete-time method (DMDc, EDMDc) run
    predicts one step better than the physics model, at the main noise std (``main``:
    :meth:`Comparison.main`)."""
    parts = []
    for key in [k for k in ("dmdc", "edmdc") if k in settings.methods]:
        better = [s.replace("_", "-") for s in settings.systems
                  if main.loc[(s, key), "one_step"] < main.loc[(s, "physics"), "one_step"]]
        where = ("on neither system" if not better else f"on the {listed(better)} system"
                 + ("s" if len(better) > 1 else ""))
        parts.append(f"for ({METHODS[key].letter}) {where}")
    return {"one_step_text": ("here, at the main noise std, the one-step error is below the physics model's "
                              + listed(parts)) if parts else "no discrete-time method ran here"}


def ukf_by_stream(comparison):
    """The UKF error (all states) of every method on every stream at the main noise std
    (:attr:`Comparison.streams`): one row per (system, method) in the settings' order, one
    column per stream."""
    st = comparison.settings
    by_stream = comparison.streams.pivot_table(index=["system", "method"], columns="stream", values="ukf_all")
    return by_stream[list(st.streams)].reindex(
        pd.MultiIndex.from_product([list(st.systems), list(st.methods)], names=["system", "method"]))


def stream_span_facts(by_stream, settings: ComparisonSettings) -> dict:
    """``stream_span_text``: on each stream, the largest over the smallest UKF error of the
    methods (:func:`ukf_by_stream`), the larger of the systems'."""
    spans = {s: float(by_stream[s].groupby(level="system").agg(lambda v: v.max() / v.min()).max())
             for s in settings.streams}
    return {"stream_span_text": (
        "The largest over the smallest error of the methods (the larger of the two systems): "
        + "; ".join(f"{sm.STREAM_WORDS[s]}: {spans[s]:.3g}" for s in settings.streams)
        + f". On the stream “{sm.STREAM_WORDS[settings.stream]}” the stream's own error sets every "
        "method's error when this ratio is near 1.")}


def free_run_facts(runs, ident_noise_std) -> dict:
    """``free_run_text``: how many free runs of :attr:`Comparison.runs` diverged (an
    infinite error), at which noise stds, and whether at the main one (``ident_noise_std``)."""
    inf_free = runs[np.isinf(runs.free_run)]
    if not len(inf_free):
        return {"free_run_text": (
            "No model's free run diverged here, at any noise std; a diverged one (the DC link is open-loop "
            "unstable under these inputs, so a small model error in its row can grow) would show as a free-run "
            "error of inf and be left out of the figure")}
    stds = listed([f"{v:g}" for v in sorted(set(inf_free.ident_noise_std))])
    at_main = bool((inf_free.ident_noise_std == ident_noise_std).any())
    return {"free_run_text": (
        f"{len(inf_free)} of the {len(runs)} free runs diverged here (at noise std {stds}; left out of the "
        "figure" + (", inf in the first table" if at_main else "") + "): the model alone left the held-out "
        "record, since the DC link is open-loop unstable under these inputs and a small model error in its "
        "row grows")}
