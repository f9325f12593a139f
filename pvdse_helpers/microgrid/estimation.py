"""Local estimation: every unit identifies its own model and runs its own filter.

Each unit sees only its own data: one excited run of the whole microgrid gives every
unit its states, applied inputs and terminal (bus) voltage; the unit then runs
Algorithm 1 (:func:`pvdse_helpers.identify.identify`) on its own window
(:func:`identify_units`, set up by :class:`LocalIdentification`) and the UKF of the
single-unit chapters (:func:`pvdse_helpers.estimate.run_ukf`) on its own measurements
``Vod, Voq, Vdc`` with its terminal voltage as input (:func:`estimate_units`, set up by
:class:`LocalFilter`).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from .. import seeding
from ..knobs import catalogue as C
from ..estimate import FilterHealthWarning, UKFSettings, health_of, run_ukf, run_ukf_batches
from ..identify import compare_models, estimation_settings, identify
from ..simulate import Excitation, measure
from ..streams import STREAMS, check_stream, measurement_stream
from ..systems import PVParams, get_system
from ..timeseries import window_mask
from ..validation import check
from .dynamics import Microgrid
from .events import NO_EVENTS
from .excitation import FeederExcitation
from .feeder import per_unit_params
from .result import MicrogridRun

#: the states every unit's local sensor measures (the paper's y = [x5, x6, x7])
MEASURED = ("Vod", "Voq", "Vdc")

#: the identification settings every unit shares: fields of
#: pvdse_helpers.identify.IdentificationSettings, of the same name here
SHARED_SETTINGS = ("ident_window", "settle", "ident_noise_std", "gamma", "method", "savgol_window",
                   "savgol_order", "excitation")


@dataclass(frozen=True)
class LocalIdentification:
    """How each unit identifies its own model from its own local data.

    Every field left at ``None`` takes its value from the project's one identification
    set-up, :data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS` (through
    :func:`pvdse_helpers.identify.estimation_settings`; the reason of each value is
    there and in chapter 02's settings table), so the microgrid's units identify the
    way the single-unit estimation chapters do. :meth:`from_settings` builds one from
    a pair of :class:`~pvdse_helpers.identify.IdentificationSettings`.

    Attributes
    ----------
    ident_window : float
        Length of the excited identification window [s] (the knob ``ident_window``).
    settle : float
        Excited time dropped before the window [s] (the knob ``settle``).
    ident_noise_std : float
        Standard deviation of the white sensor noise added to every state of the
        identification window [A, V] (the knob ``ident_noise_std``).
    gamma : float
        Sparsity factor of Algorithm 1 (chapter 08's knob ``gamma``). The default 15 (Table 2), not 8:
        at gamma = 8 the relative threshold removes the ``1/L`` input terms
        (38.17 < 377/8), which would make every unit's model blind to its bus voltage,
        the very input through which the microgrid's events act.
    method : {"single", "stls"}
        Algorithm 1 as printed, or re-fitted on its support (the knob ``method``).
    libraries : dict
        Library name per kind (pvdse_helpers.identify.LIBRARIES).
    savgol_window, savgol_order : int
        Savitzky-Golay smoothing (the paper's filter) [samples], [1] (the knobs
        ``savgol_window``, ``savgol_order``).
    excitation : tuple of (str, float)
        Fields of :class:`pvdse_helpers.simulate.Excitation` that differ from its
        defaults (as in ``IdentificationSettings.excitation``).
    seed : int
        Seed of the excitation and of the sensor noise (the knob ``seed``).

    Examples
    --------
    >>> from pvdse_helpers.identify import ESTIMATION_DEFAULTS
    >>> s = LocalIdentification()
    >>> (s.ident_noise_std, s.gamma, s.savgol_window) == (ESTIMATION_DEFAULTS["two_stage"].ident_noise_std,
    ...     ESTIMATION_DEFAULTS["two_stage"].gamma, ESTIMATION_DEFAULTS["two_stage"].savgol_window)
    True
    """

    ident_window: float = None
    settle: float = None
    ident_noise_std: float = None
    gamma: float = None
    method: str = None
    libraries: dict = None
    savgol_window: int = None
    savgol_order: int = None
    excitation: tuple = None
    seed: int = 0

    def __post_init__(self):
        base = {k: estimation_settings(k) for k in C.SYSTEM_NAMES}
        for name in SHARED_SETTINGS:
            if getattr(self, name) is None:
                object.__setattr__(self, name, _shared(base, name))
        if self.libraries is None:
            object.__setattr__(self, "libraries", {k: s.library for k, s in base.items()})
        # the knobs' own ranges (pvdse_helpers.knobs.catalogue), the one declaration of each
        C.IDENT_WINDOW.require(self.ident_window, name="ident_window")
        C.SETTLE.check(self.settle)
        C.IDENT_NOISE_STD.require(self.ident_noise_std, name="ident_noise_std")
        C.GAMMA.require(self.gamma)
        C.METHOD.require(self.method)
        C.check_savgol(self.savgol_window, self.savgol_order)
        C.SEED.check(self.seed)
        for k in C.SYSTEM_NAMES:
            if k not in self.libraries:
                raise ValueError(f"libraries must name a library for {k!r}")
        self.excitation_base()            # simulate.Excitation validates every value by name

    @classmethod
    def from_settings(cls, settings: dict, seed=0) -> "LocalIdentification":
        """The local set-up from one :class:`IdentificationSettings` per kind.

        Parameters
        ----------
        settings : dict
            ``{"single_stage": ..., "two_stage": ...}``, e.g. from
            :func:`pvdse_helpers.identify.estimation_settings`. The two may differ in
            their library only: every unit shares one identification run.
        seed : int
        """
        missing = [k for k in C.SYSTEM_NAMES if k not in settings]
        if missing:
            raise ValueError(f"settings must hold one IdentificationSettings per kind; missing {missing}")
        return cls(ident_window=_shared(settings, "ident_window"), settle=_shared(settings, "settle"),
                   ident_noise_std=_shared(settings, "ident_noise_std"), gamma=_shared(settings, "gamma"),
                   method=_shared(settings, "method"), savgol_window=_shared(settings, "savgol_window"),
                   savgol_order=_shared(settings, "savgol_order"),
                   excitation=_shared(settings, "excitation"),
                   libraries={k: settings[k].library for k in C.SYSTEM_NAMES}, seed=seed)

    def excitation_base(self):
        """The :class:`pvdse_helpers.simulate.Excitation` every unit's dither starts from."""
        return Excitation.changed(self.excitation, seed=int(self.seed))


def _shared(settings, field_):
    """The one value of ``field_`` that every kind's settings share (else a clear error)."""
    values = {k: getattr(s, field_) for k, s in settings.items()}
    if len(set(values.values())) != 1:
        raise ValueError(f"the microgrid's units share one identification setting {field_!r}, "
                         f"but the settings of the two kinds differ in it: {values}")
    return next(iter(values.values()))


@dataclass
class LocalModels:
    """Every unit's identified model and its one-step (Euler) prediction-error covariance."""

    names: tuple
    identified: dict
    Q: dict
    run: MicrogridRun
    settings: LocalIdentification

    def model(self, name):
        return self.identified[name].model

    def compare(self, params=None):
        """Each unit's identified Xi against its plant's exact Xi: counts of match/off/missing/spurious."""
        rows = []
        feeder = self.run.feeder
        for i, name in enumerate(self.names):
            kind = feeder.units[i].kind
            p = PVParams() if params is None else per_unit_params(params, len(self.names))[i]
            cmp = compare_models(self.model(name), get_system(kind).true_model(p))
            counts = cmp.status.value_counts()
            true_terms = cmp[cmp.status != "spurious"]
            rows.append((name, kind.replace("_", "-"), int(counts.get("match", 0)),
                         int(counts.get("off", 0)), int(counts.get("missing", 0)),
                         int(counts.get("spurious", 0)),
                         float(true_terms.rel_error.max()) if len(true_terms) else float("nan")))
        return pd.DataFrame(rows, columns=["unit", "kind", "match", "off", "missing",
                                           "spurious", "max rel. error"]).set_index("unit")


def euler_residual_cov(model, x, u, dt):
    """Covariance of the one-step errors ``x[k+1] - x[k] - dt f(x[k], u[k])`` [state units^2].

    The filter's process noise Q stands for everything its Euler model misses in one
    step; measured on the identification data it is a data-driven Q, as the filter's
    model itself is.
    """
    x = np.asarray(x, float)
    r = x[1:] - x[:-1] - dt * model.rhs(x[:-1], np.asarray(u, float)[:-1])
    return np.cov(r, rowvar=False)


def identify_window(settings: LocalIdentification, kind, x, u, dt, state_names,
                    input_names):
    """Run :func:`pvdse_helpers.identify.identify` on one unit's window with the local set-up.

    Parameters
    ----------
    settings : LocalIdentification
    kind : {"single_stage", "two_stage"}
        The unit's kind (it picks the library).
    x, u : ndarray, shapes (N, n), (N, d)
        The unit's states (noise already added) and applied inputs over the window.
    dt : float
        Sample time [s].
    state_names, input_names : tuple of str
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)    # w0 never varies: expected
        return identify(x, u, dt, state_names, input_names, library=settings.libraries[kind],
                        selection="gamma", gamma=settings.gamma, method=settings.method,
                        savgol_window=settings.savgol_window, savgol_order=settings.savgol_order)


def identify_units(microgrid: Microgrid, settings: LocalIdentification = None,
                   dt=1e-4, excitation_base=None, progress=True) -> LocalModels:
    """Identify every unit's model from its own excited window of local data.

    One excited run of the whole microgrid (every unit dithered, the grid source
    perturbed, no events) gives each unit its own states, applied inputs and terminal
    (bus) voltage; each unit then runs :func:`pvdse_helpers.identify.identify` on its own
    data only.

    Parameters
    ----------
    microgrid : Microgrid
    settings : LocalIdentification
        Default: the estimation set-up (:data:`pvdse_helpers.identify.ESTIMATION_DEFAULTS`).
    dt : float
        Sample time [s].
    excitation_base : simulate.Excitation, optional
        Overrides ``settings.excitation_base()``.
    progress : bool
    """
    settings = LocalIdentification() if settings is None else settings
    t_end = settings.settle + settings.ident_window
    base = settings.excitation_base() if excitation_base is None else excitation_base
    exc = FeederExcitation.identification(microgrid, t_end, base=base, seed=settings.seed)
    run = microgrid.simulate(t_end, dt=dt, events=NO_EVENTS, excitation=exc, progress=False)
    w = window_mask(run.t, settings.settle)          # to the end of the run
    rng = seeding.rng(settings.seed, "ident_noise")
    out, Q = {}, {}
    names = microgrid.feeder.unit_names
    for i in tqdm(range(len(names)), desc="identify units", disable=not progress):
        r = run.unit(i)
        xw = r.x[w] + (rng.normal(0.0, settings.ident_noise_std, r.x[w].shape)
              if settings.ident_noise_std > 0 else 0.0)
        im = identify_window(settings, r.system, xw, r.u[w], dt, r.state_names, r.input_names)
        out[names[i]] = im
        Q[names[i]] = euler_residual_cov(im.model, im.x, im.u, dt)
    return LocalModels(names, out, Q, run, settings)


@dataclass(frozen=True)
class LocalFilter:
    """Settings of every unit's local filter (the single-unit chapters' UKF).

    Attributes
    ----------
    R_var : float
        Measurement-noise variance of ``Vod, Voq, Vdc`` [V^2] (the knob ``R_var``); the
        paper's 1e-2.
    Q : str or float
        ``"identified"``: each unit's one-step prediction-error covariance of its
        identified Euler model, measured on its identification window (chosen here:
        the paper gives the filter's Q nowhere, and this one comes from the same local
        data as the model); or a number (``Q * I``).
    P0 : float
        Initial covariance ``P0 * I`` [A^2, V^2]; the initial estimate is drawn from
        ``N(x_true(0), P0 I)`` so that the NEES starts consistent. 1 chosen here.
    stream : str
        How the measurements reach each filter (:mod:`pvdse_helpers.streams`):
        ``"every_step"``, ``"pmu_interpolated"`` (PMU samples every ``pmu_period``
        linearly interpolated to the step, the paper's Section V-A; non-causal),
        ``"pmu_causal"`` or ``"pmu_hold"``.
    pmu_period : float
        PMU reporting period [s] (the knob ``pmu_period``); the paper's 0.01.
    seed : int
        Seed of the measurement noise and of the initial estimates (the knob ``seed``).
    engine : str
        ``"numba"`` or ``"filterpy"`` (pvdse_helpers.estimate).
    """

    R_var: float = 1e-2
    Q: object = "identified"
    P0: float = 1.0
    stream: str = "every_step"
    pmu_period: float = 0.01
    seed: int = 0
    engine: str = "numba"

    def __post_init__(self):
        C.R_VAR.check(self.R_var)
        if not (isinstance(self.Q, str) and self.Q == "identified"):
            check("Q", self.Q, low=0)
        check("P0", self.P0, low=0, low_open=True)
        check_stream(self.stream)
        C.PMU_PERIOD.check(self.pmu_period)
        C.SEED.check(self.seed)
        check("engine", self.engine, choices=C.ENGINES)


def _unit_inputs(run, models, settings, name):
    """One unit's record, its measurements (as ``settings.stream`` delivers them), its initial
    estimate and its filter's Q: what both filter loops start from."""
    i = run.feeder.unit_index(name)
    res = run.unit(i)
    y = measure(res, MEASURED, R=settings.R_var, seed=seeding.rng(settings.seed, "sensor_noise", i))
    y = measurement_stream(run.t, y, settings.stream, settings.pmu_period)
    rng = seeding.rng(settings.seed, "initial_error", i)
    x0 = res.x[0] + rng.normal(0.0, np.sqrt(settings.P0), res.x.shape[1])
    Q = models.Q[name] if isinstance(settings.Q, str) else float(settings.Q)
    return i, res, y, x0, Q


def estimate_units(run: MicrogridRun, models: LocalModels, settings: LocalFilter = LocalFilter(),
                   units=None, progress=True) -> dict:
    """Run every unit's own UKF on its own measurements, with its terminal voltage as input.

    Parameters
    ----------
    run : MicrogridRun
        The scenario (truth).
    models : LocalModels
        From :func:`identify_units`.
    settings : LocalFilter
    units : sequence of str, optional
        Units to filter (default all).

    Returns
    -------
    dict
        Unit name -> :class:`pvdse_helpers.estimate.UKFResult` (with the NEES).
    """
    names = list(run.feeder.unit_names) if units is None else list(units)
    dt = run.dt
    if settings.engine == "numba":
        with warnings.catch_warnings():    # the verdicts stay on the results (.health)
            warnings.simplefilter("ignore", FilterHealthWarning)
            return _estimate_units_batched(run, models, settings, names, dt)
    return _estimate_units_loop(run, models, settings, names, dt, settings.engine, progress)


def _estimate_units_loop(run, models, settings, names, dt, engine, progress=False):
    """:func:`estimate_units` one unit after the other with ``engine`` (run_ukf's)."""
    out = {}
    for j, name in enumerate(tqdm(names, desc="local filters", disable=not progress)):
        i, res, y, x0, Q = _unit_inputs(run, models, settings, name)
        x, u, sn = res.x, res.u, res.state_names
        ukf = UKFSettings(dt=dt, measured=MEASURED, R=settings.R_var, Q=Q)
        P0 = settings.P0 * np.eye(len(sn))
        trip = np.flatnonzero(~res.connected)
        if len(trip) == 0 or trip[0] == 0:
            out[name] = run_ukf(models.model(name), run.t, u, y, x0, P0, ukf,
                                engine=engine, x_true=x, progress=False)
            continue
        # The unit's own breaker opening is a known event (the paper's Assumption 1:
        # changes are discernible and measured). No continuous model predicts the jump of
        # the interrupted currents, so the filter restarts at the trip from its estimate
        # with those currents set to zero, the value an open breaker (and an open PV
        # switch) imposes, and keeps its covariance.
        k = int(trip[0])
        a = run_ukf(models.model(name), run.t[:k + 1], u[:k + 1], y[:k + 1], x0, P0, ukf,
                    engine=engine, x_true=x[:k + 1], progress=False)
        if k == len(run.t) - 1:           # the trip is the record's last sample: no step
            out[name] = a                 # is left to restart on
            continue
        xk = a.x[k].copy()
        xk[[sn.index(c) for c in _cut_states(sn)]] = 0.0
        Pk = np.diag(a.P_diag[k]).copy()
        b = run_ukf(models.model(name), run.t[k:], u[k:], y[k:], xk, Pk, ukf,
                    engine=engine, x_true=x[k:], progress=False)
        out[name] = _join(a, b, k)
    return out


def _estimate_units_batched(run, models, settings, names, dt):
    """:func:`estimate_units` with the compiled engine: the units of one kind in one
    batch, both kinds in one :func:`pvdse_helpers.estimate.run_ukf_batches` call (the
    threads shared over all seven units), the
    tripped units' restarts inside it (``restarts``); the same filters, inputs and restart
    rule as the one-unit-at-a-time loop (equal to it to rounding,
    ``tests/test_microgrid_estimation.py``)."""
    groups, calls = _unit_calls(run, models, settings, names, dt)
    out = {}
    # both kinds in one call, so their filters share the threads to the end
    for group, res in zip(groups, run_ukf_batches(calls, progress=False)):
        out.update(zip(group, res))
    return {name: out[name] for name in names}


def _unit_calls(run, models, settings, names, dt):
    """The :func:`pvdse_helpers.estimate.run_ukf_batches` calls of the units ``names``: one
    per kind of unit, with the unit names of each."""
    N = len(run.t)
    units = {}
    for name in names:
        i, res, y, x0, Q = _unit_inputs(run, models, settings, name)
        sn = res.state_names
        trip = np.flatnonzero(~res.connected)
        # no restart when the breaker never opens, is open from the start, or opens at
        # the record's last sample (no step is left to restart on), as in the loop
        k = int(trip[0]) if len(trip) and 0 < trip[0] < N - 1 else None
        units[name] = dict(x=res.x, u=res.u, y=y, x0=x0, sn=sn, model=models.model(name),
                           restart=None if k is None else (k, _cut_states(sn)),
                           ukf=UKFSettings(dt=dt, measured=MEASURED, R=settings.R_var, Q=Q))
    groups, calls = [], []
    for sn in dict.fromkeys(d["sn"] for d in units.values()):     # one batch per kind of unit
        group = [n for n in names if units[n]["sn"] == sn]
        g = [units[n] for n in group]
        groups.append(group)
        calls.append(dict(models=[d["model"] for d in g], t=run.t, u=np.stack([d["u"] for d in g]),
                          y=np.stack([d["y"] for d in g]), x0=np.stack([d["x0"] for d in g]),
                          P0=settings.P0 * np.eye(len(sn)), settings=[d["ukf"] for d in g],
                          x_true=np.stack([d["x"] for d in g]),
                          restarts=[d["restart"] for d in g]))
    return groups, calls


def estimate_units_streams(run: MicrogridRun, models: LocalModels, settings: LocalFilter = LocalFilter(),
                           streams=None, units=None) -> dict:
    """:func:`estimate_units` on several measurement streams of the same noise draw, every
    filter of every stream in one :func:`pvdse_helpers.estimate.run_ukf_batches` call
    (compiled engine).

    Parameters
    ----------
    streams : sequence of str, optional
        Default every stream (:data:`pvdse_helpers.streams.STREAMS`); ``settings.stream``
        is ignored.

    Returns
    -------
    dict
        ``{stream: {unit name: UKFResult}}``; each stream's entry equals
        :func:`estimate_units` with ``settings.stream`` set to it.
    """
    streams = list(STREAMS if streams is None else streams)
    for st in streams:
        check_stream(st)
    if len(set(streams)) != len(streams):
        raise ValueError(f"streams must not repeat a stream: {streams}")
    if settings.engine != "numba":
        return {st: estimate_units(run, models, replace(settings, stream=st), units, progress=False)
                for st in streams}
    names = list(run.feeder.unit_names) if units is None else list(units)
    plan, calls = [], []
    for st in streams:
        groups, c = _unit_calls(run, models, replace(settings, stream=st), names, run.dt)
        plan += [(st, g) for g in groups]
        calls += c
    out = {st: {} for st in streams}
    with warnings.catch_warnings():    # the verdicts stay on the results (.health)
        warnings.simplefilter("ignore", FilterHealthWarning)
        for (st, group), res in zip(plan, run_ukf_batches(calls, progress=False)):
            out[st].update(zip(group, res))
    return {st: {name: out[st][name] for name in names} for st in streams}


def _cut_states(sn):
    """The states an open breaker (and an open PV switch) sets to zero."""
    return ["Iod", "Ioq"] + (["Ipv"] if "Ipv" in sn else [])


def _join(a, b, k):
    """Two filter runs, the second starting at sample ``k`` of the first, as one result;
    its health verdict is the joined record's (each part warned on its own already)."""
    joined = replace(
        a, t=np.concatenate([a.t[:k], b.t]), x=np.concatenate([a.x[:k], b.x]),
        P_diag=np.concatenate([a.P_diag[:k], b.P_diag]),
        innovation=np.concatenate([a.innovation, b.innovation]),
        S=np.concatenate([a.S, b.S]), nis=np.concatenate([a.nis, b.nis]),
        nees=np.concatenate([a.nees[:k], b.nees]), P=None,
        weight=None if a.weight is None or b.weight is None else np.concatenate([a.weight, b.weight]),
        jitter_count=a.jitter_count + b.jitter_count,
        switch_steps=list(a.switch_steps) + [k + s for s in b.switch_steps],
        elapsed_s=a.elapsed_s + b.elapsed_s)
    joined.health = health_of(joined, warn=False)
    return joined
