"""Closed-loop truth runs of the PV systems: scenarios, excitation, noise, PMU sampling.

The plant (:mod:`pvdse_helpers.systems`) and its controllers
(:mod:`pvdse_helpers.systems.control`) are integrated together by the classical
fixed-step fourth-order Runge-Kutta method at ``dt = 1e-4`` s (the paper's sample
time). The paper's Euler discretisation is what the filter uses, not the truth. The
step loop is compiled with numba (``cache=True``): a 25 s run (250 000 steps) takes
about 0.5 s, or 1-2 s with excitation and process noise, once compiled
(``benchmarks/bench_simulate.py``). A hand-written fixed-step RK4
is used instead of ``scipy.integrate.solve_ivp`` because the paper's data are samples
on a fixed grid with process noise added at every step, which an adaptive solver
cannot do, and a Python-level right-hand side would take minutes for 25 s.

* Excitation (:class:`Excitation`): smooth multisines on ``Vcd, Vcq`` (added to the
  controller outputs), on both grid-voltage axes, on the PV current (single-stage
  input, two-stage boost reference), on ``Vpv`` and ``d`` (two-stage), plus smooth
  (raised-cosine) PV-current steps. Every signal is continuous in time, because
  piecewise-constant inputs misalign the Savitzky-Golay derivative (chapter 02
  compares the input alignments).
* Scenario events (:class:`Event`): parameter changes (``Rg`` 3.5 -> 2.9 at 20 s),
  grid-voltage sags, PV-current and PV-voltage steps, reference changes, and the
  disconnection of the PV array. An event at time ``t_e`` takes effect at step
  ``k_e = round(t_e / dt)``: the step from ``t_{k_e}`` on uses the new values.
* Process noise ``w_k ~ N(0, Q)`` is added to the plant states after every step, as
  in the paper's discrete model ``x_{k+1} = F(x_k, u_k) + w_k`` (so ``Q`` is a
  per-step covariance, in the states' units squared).
* Measurement noise ``v ~ N(0, R)`` (:func:`measure`) and PMU-rate sampling with
  linear interpolation back to ``dt`` (:func:`pmu_resample`).

Examples
--------
>>> res = simulate("single_stage", t_end=0.01, progress=False)
>>> res.x.shape, res.u.shape
((101, 7), (101, 6))
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np
from tqdm.auto import tqdm

from . import seeding
from .knobs import catalogue as C
from .systems import get_system
from .systems import control as _ctl
from .systems.control import Controller, OperatingPoint
from .systems.parameters import PVParams
from .timeseries import named_series, window_mask
from .validation import ParameterError, check

EVENT_KINDS = ("param", "grid_voltage", "pv_current", "pv_voltage", "disconnect", "reference")
REFERENCE_NAMES = ("Vdc_ref", "Ioq_ref")


# --- excitation ------------------------------------------------------------------
@dataclass(frozen=True)
class Excitation:
    """Smooth input excitation for identification data.

    Each excited channel is a multisine of ``n_tones`` sines with frequencies drawn
    log-uniformly in ``[f_min, f_max]`` and random phases (one draw per channel, from
    ``seed``, so channels are uncorrelated); a channel's RMS is the value given below.
    Everything is switched on smoothly from ``start`` over ``ramp`` seconds. Chosen
    here, because the paper only says the inputs are "excited": the values make every
    input except ``w0`` vary by a few percent, enough for a 0.5 s identification window,
    while the states stay near the operating point. The band stops at 50 Hz and the
    steps rise over 20 ms because the identification differentiates Savitzky-Golay
    smoothed states: a cubic 51-sample (5.1 ms) filter differentiates a 50 Hz sine to
    0.08 %, a 200 Hz sine only to 15 %, and faster content would bias the fit.

    Attributes
    ----------
    vc_dither : float
        RMS dither added to each of the controller outputs ``Vcd`` and ``Vcq`` [V].
    grid : float
        RMS perturbation of each grid-voltage axis ``Vgd``, ``Vgq``, relative to the
        operating point's ``Vgd`` [1].
    pv_current : float
        RMS multisine on the PV current (single-stage input; two-stage boost current
        reference), relative to the operating point's ``Ipv`` [1].
    pv_steps : float
        Size of the smooth PV-current steps, relative to ``Ipv`` [1]; the current
        toggles between nominal and nominal times ``1 + pv_steps`` every
        ``step_interval`` seconds (0 disables them).
    step_interval : float
        Mean time between PV-current steps [s] (jittered by +-25 %).
    step_rise : float
        Rise time of each raised-cosine step [s].
    pv_voltage : float
        RMS multisine on ``Vpv`` relative to the operating point's ``Vpv`` (two-stage) [1].
    duty : float
        RMS dither added to the duty cycle ``d`` (two-stage) [1].
    f_min, f_max : float
        Frequency band of the multisines [Hz].
    n_tones : int
        Sines per channel.
    start : float
        Time the excitation starts [s].
    ramp : float
        Duration of the smooth switch-on [s].
    seed : int
        Seed of the frequencies, phases and step jitter.
    """

    vc_dither: float = 10.0
    grid: float = 0.01
    pv_current: float = 0.05
    pv_steps: float = 0.1
    step_interval: float = 0.1
    step_rise: float = 0.02
    pv_voltage: float = 0.01
    duty: float = 2e-3
    f_min: float = 2.0
    f_max: float = 50.0
    n_tones: int = 6
    start: float = 0.0
    ramp: float = 0.02
    seed: int = 0

    def __post_init__(self):
        for name in ("vc_dither", "grid", "pv_current", "pv_steps", "pv_voltage", "duty",
                     "start", "ramp"):
            check(f"Excitation.{name}", getattr(self, name), low=0)
        check("Excitation.grid", self.grid, low=0, high=0.5)
        check("Excitation.duty", self.duty, low=0, high=0.1)
        check("Excitation.step_interval", self.step_interval, low=0, low_open=True)
        check("Excitation.step_rise", self.step_rise, low=0, low_open=True)
        check("Excitation.f_min", self.f_min, low=0, low_open=True)
        check("Excitation.f_max", self.f_max, low=self.f_min)
        check("Excitation.n_tones", self.n_tones, low=1, high=100, integer=True)
        check("Excitation.seed", self.seed, low=0, integer=True)

    @classmethod
    def changed(cls, pairs, seed) -> "Excitation":
        """The default excitation with the fields named in ``pairs`` changed (``(field,
        value)`` pairs, as ``IdentificationSettings.excitation`` stores them), drawn from
        ``seed``; a name that is not one of the fields it may change (``seed`` is set
        apart) raises ParameterError naming it.

        >>> Excitation.changed((("grid", 0.03),), seed=4).grid
        0.03
        """
        changes = dict(pairs)
        known = [f.name for f in fields(cls) if f.name != "seed"]
        for name in changes:
            if name not in known:
                raise ParameterError(f"parameter 'excitation' names {name!r}, not a field of Excitation "
                                     f"it may change: {known}")
        return cls(**changes, seed=seed)

    def arrays(self, system: str, op: OperatingPoint, t_end: float):
        """The packed ``(tones, steps, shape)`` arrays of the compiled loop."""
        sid = _ctl._system_id(system)
        rng = np.random.default_rng(self.seed)
        C = len(_ctl.EXC_CHANNELS)
        rms = {"Vcd": self.vc_dither, "Vcq": self.vc_dither,
               "Vgd": self.grid * op.Vgd, "Vgq": self.grid * op.Vgd,
               "Ipv": self.pv_current * op.Ipv,
               "Vpv": self.pv_voltage * op.Vpv if sid == 1 else 0.0,
               "d": self.duty if sid == 1 else 0.0}
        K = int(self.n_tones)
        tones = np.zeros((C, K, 3))
        for c, name in enumerate(_ctl.EXC_CHANNELS):
            f = np.exp(rng.uniform(np.log(self.f_min), np.log(self.f_max), K))
            tones[c, :, 0] = 2 * np.pi * f
            tones[c, :, 1] = rms[name] * np.sqrt(2.0 / K)
            tones[c, :, 2] = rng.uniform(0, 2 * np.pi, K)
        times = []
        if self.pv_steps > 0:
            tt = self.start + self.ramp
            while tt < t_end:
                times.append(tt)
                tt += self.step_interval * rng.uniform(0.75, 1.25)
        J = max(len(times), 1)
        steps = np.zeros((C, J, 3))
        steps[:, :, 0] = np.inf
        for j, tt in enumerate(times):
            steps[4, j, :2] = tt, (1 if j % 2 == 0 else -1) * self.pv_steps * op.Ipv
        steps[:, :, 2] = np.cumsum(steps[:, :, 1], axis=1)
        shape = np.array([self.start, self.ramp, self.step_rise])
        return tones, steps, shape


# --- scenario --------------------------------------------------------------------
@dataclass(frozen=True)
class Event:
    """Something that happens at time ``t`` [s] of a run.

    Attributes
    ----------
    t : float
        Time [s]; applied from step ``round(t / dt)`` on.
    kind : str
        ``"param"`` (plant parameter ``name`` of :class:`PVParams` set to ``value``,
        e.g. ``Rg`` 2.9 ohm); ``"grid_voltage"`` (grid voltage set to ``value`` times
        the operating point's ``Vgd, Vgq``, e.g. 0.8 for the paper's 800 -> 640 V sag);
        ``"pv_current"`` (PV current, or two-stage boost current reference, set to
        ``value`` A); ``"pv_voltage"`` (two-stage ``Vpv`` set to ``value`` V);
        ``"disconnect"`` (the PV array is disconnected from the DC link: its current
        goes to zero; the inverter stays on the grid and holds the DC link);
        ``"reference"`` (controller reference ``name`` in ``Vdc_ref``, ``Ioq_ref`` set
        to ``value``).
    name : str
        Parameter or reference name (``"param"``, ``"reference"``).
    value : float
        New value (SI units; a factor for ``"grid_voltage"``).
    """

    t: float
    kind: str
    name: str = ""
    value: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A list of :class:`Event` (applied in time order)."""

    events: tuple = ()

    def __post_init__(self):
        ev = tuple(self.events)
        for e in ev:
            if not isinstance(e, Event):
                raise ParameterError(f"Scenario.events must hold Event objects, got {e!r}")
        object.__setattr__(self, "events", tuple(sorted(ev, key=lambda e: e.t)))

    def validate(self, system: str, t_end: float, params: PVParams):
        sid = _ctl._system_id(system)
        pnames = [f.name for f in fields(PVParams)]
        for e in self.events:
            check("Event.t", e.t, low=0, high=t_end, low_open=True, high_open=True)
            if e.kind not in EVENT_KINDS:
                raise ParameterError(f"Event.kind must be one of {list(EVENT_KINDS)}, got {e.kind!r}")
            if e.kind == "param":
                if e.name not in pnames:
                    raise ParameterError(f"Event.name for kind 'param' must be one of {pnames}, "
                                         f"got {e.name!r}")
                check(f"Event.value ({e.name})", e.value, low=0, low_open=True)
            elif e.kind == "grid_voltage":
                check("Event.value (grid_voltage factor)", e.value, low=0, high=2, low_open=True)
            elif e.kind == "pv_current":
                check("Event.value (pv_current, A)", e.value, low=0, high=1e4)
            elif e.kind == "pv_voltage":
                if sid == 0:
                    raise ParameterError("Event kind 'pv_voltage' needs the two_stage system")
                check("Event.value (pv_voltage, V)", e.value, low=0, high=1e4, low_open=True)
            elif e.kind == "reference":
                if e.name not in REFERENCE_NAMES:
                    raise ParameterError(f"Event.name for kind 'reference' must be one of "
                                         f"{list(REFERENCE_NAMES)}, got {e.name!r}")
                check(f"Event.value ({e.name})", e.value, low=-1e4, high=1e4)


# --- the compiled loop -----------------------------------------------------------
# The RK4 kernel lives in systems/control.py next to the closed loop it integrates:
# numba's on-disk cache is invalidated by the source file of the compiled function
# only, so a kernel in this file would keep a stale copy of an edited closed loop.
_rk4_segment = _ctl.rk4_segment
_inputs_at = _ctl.inputs_at


# --- results ---------------------------------------------------------------------
@dataclass(frozen=True)
class SimResult:
    """A closed-loop run.

    Attributes
    ----------
    system : str
    t : ndarray, shape (N,)
        Sample times [s], ``k * dt``.
    x : ndarray, shape (N, n)
        Plant states [A, V] (with process noise, if any).
    u : ndarray, shape (N, d)
        Plant inputs as applied at the samples: ``Vcd, Vcq`` from the controllers plus
        dither, the grid voltage, ``w0``, and ``Ipv`` (single-stage) or ``Vpv, d``.
    xdot : ndarray, shape (N, n)
        The exact noise-free ``f(x_k, u_k)`` with the parameters in force at ``t_k``.
    c : ndarray, shape (N, n_c)
        Controller integrator states.
    state_names, input_names, controller_states : tuple of str
    dt : float
    params : PVParams
        Parameters at the start; see :meth:`params_at`.
    operating_point : OperatingPoint
        The operating point (references and exogenous inputs at the start).
    controller : Controller
    excitation : Excitation or None
    scenario : Scenario
    process_noise : ndarray or None
        The per-step covariance ``Q`` (n x n) that was used.
    segments : tuple of (int, PVParams)
        First step index and parameters of each stretch between events.
    """

    system: str
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    c: np.ndarray
    state_names: tuple
    input_names: tuple
    controller_states: tuple
    dt: float
    params: PVParams
    operating_point: OperatingPoint
    controller: Controller
    excitation: Excitation | None
    scenario: "Scenario"
    process_noise: np.ndarray | None
    segments: tuple = field(default=())

    def params_at(self, t) -> PVParams:
        """The plant parameters in force at time ``t`` [s]."""
        k = int(round(float(t) / self.dt))
        current = self.params
        for k0, p in self.segments:
            if k0 <= k:
                current = p
        return current

    def state(self, name) -> np.ndarray:
        """The time series of state or input ``name``."""
        return named_series(name, self.x, self.u, self.state_names, self.input_names)

    def window(self, t0, t1=None) -> "SimResult":
        """The samples in ``[t0, t1)`` (``t1=None``: to the end), absolute times kept;
        the window of :func:`pvdse_helpers.timeseries.window_mask`."""
        sel = window_mask(self.t, t0, t1)
        return replace(self, t=self.t[sel], x=self.x[sel], u=self.u[sel],
                       xdot=self.xdot[sel], c=self.c[sel])

    def __len__(self):
        return len(self.t)


# --- noise -----------------------------------------------------------------------
def _rng(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"parameter 'seed' must be an int >= 0 or a numpy Generator, got {seed!r}")
    return np.random.default_rng(int(seed))


def covariance(name, C, m) -> np.ndarray:
    """A covariance given as a scalar (times identity), a diagonal vector or an m x m
    matrix, checked symmetric positive semi-definite."""
    C = np.asarray(C, dtype=float)
    if C.ndim == 0:
        C = float(C) * np.eye(m)
    elif C.ndim == 1:
        if C.shape != (m,):
            raise ParameterError(f"parameter {name!r} as a vector must have {m} entries, got {C.shape}")
        C = np.diag(C)
    if C.shape != (m, m):
        raise ParameterError(f"parameter {name!r} must be a scalar, a length-{m} vector or "
                             f"a {m}x{m} matrix, got shape {C.shape}")
    if not np.all(np.isfinite(C)) or not np.allclose(C, C.T):
        raise ParameterError(f"parameter {name!r} must be a finite symmetric matrix")
    if np.linalg.eigvalsh(C).min() < -1e-12 * max(1.0, np.abs(C).max()):
        raise ParameterError(f"parameter {name!r} must be positive semi-definite")
    return C


def _sqrtm_psd(C) -> np.ndarray:
    """A square root ``L`` with ``L L^T = C`` for a PSD matrix (eigendecomposition,
    since Cholesky fails on singular covariances)."""
    w, V = np.linalg.eigh(C)
    return V * np.sqrt(np.clip(w, 0, None))


# --- the public entry point ------------------------------------------------------
def simulate(system, t_end=0.5, dt=1e-4, params=None, operating_point=None, controller=None,
             excitation=None, scenario=None, process_noise=None, seed=0, progress=True,
             z0=None) -> SimResult:
    """Simulate the closed loop from its steady state.

    Parameters
    ----------
    system : {"single_stage", "two_stage"}
    t_end : float
        Duration [s], in (0, 1e4]; rounded to a whole number of steps.
    dt : float
        Fixed RK4 step and sample time [s], in the range of the knob ``dt``.
    params : PVParams, optional
        Plant parameters at the start (default: Table 1's).
    operating_point : OperatingPoint, optional
        Default :meth:`OperatingPoint.default` of the system.
    controller : Controller, optional
        Default gains (see :mod:`pvdse_helpers.systems.control`).
    excitation : Excitation or None
        Input excitation; ``None`` for none.
    scenario : Scenario, optional
        Events during the run.
    process_noise : float, array or None
        Per-step covariance ``Q`` of the noise added to the plant states: a variance
        (times identity), a diagonal vector or an n x n matrix [state units^2].
    seed : int or numpy.random.Generator
        Seed of the process noise.
    progress : bool
        Show a tqdm bar.
    z0 : array_like, optional
        Initial plant-plus-controller state; default the closed-loop steady state.

    Returns
    -------
    SimResult
    """
    name = getattr(system, "name", system)
    if name not in _ctl.SYSTEM_IDS:
        raise ParameterError(f"parameter 'system' must be one of {sorted(_ctl.SYSTEM_IDS)}, "
                             f"got {system!r}")
    sid = _ctl.SYSTEM_IDS[name]
    dt = C.DT.check(dt)
    t_end = check("t_end", t_end, low=0, high=1e4, low_open=True)
    nsteps = int(round(t_end / dt))
    if nsteps < 1:
        raise ParameterError(f"parameter 't_end' must be at least one step dt = {dt:g}, got {t_end!r}")
    params = PVParams() if params is None else params
    if not isinstance(params, PVParams):
        raise ParameterError(f"parameter 'params' must be a PVParams, got {params!r}")
    op = OperatingPoint.default(name) if operating_point is None else operating_point
    ctrl = Controller.default(name) if controller is None else controller
    scenario = Scenario() if scenario is None else scenario
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"parameter 'scenario' must be a Scenario, got {scenario!r}")
    scenario.validate(name, t_end, params)
    if excitation is not None and not isinstance(excitation, Excitation):
        raise ParameterError(f"parameter 'excitation' must be an Excitation or None, got {excitation!r}")
    sys_ = get_system(name)
    n = sys_.n
    Q = None if process_noise is None else covariance("process_noise", process_noise, n)
    rng = _rng(seed)

    if z0 is None:
        z0 = _ctl.steady_state(name, params, op, ctrl).z
    z0 = np.asarray(z0, dtype=float)
    m = n + len(_ctl.CONTROLLER_STATES[name])
    if z0.shape != (m,):
        raise ParameterError(f"parameter 'z0' must have shape ({m},), got {z0.shape}")

    tones, steps, shape = (_ctl.no_excitation() if excitation is None
                           else excitation.arrays(name, op, nsteps * dt))
    N = nsteps + 1
    Z = np.empty((N, m))
    Z[0] = z0
    U = np.empty((N, sys_.d))
    if Q is not None:
        Lq = _sqrtm_psd(Q)
        noise = rng.standard_normal((nsteps, n))
    else:
        Lq = np.zeros((n, n))
        noise = np.zeros((0, n))

    # segments between events: (first step, params, references)
    p_cur, r_cur = params, op.packed()
    segs = [(0, p_cur, r_cur.copy())]
    base_vg = (op.Vgd, op.Vgq)
    for e in scenario.events:
        k_e = int(round(e.t / dt))
        r_cur = r_cur.copy()
        if e.kind == "param":
            p_cur = p_cur.with_(**{e.name: float(e.value)})
        elif e.kind == "grid_voltage":
            r_cur[0], r_cur[1] = e.value * base_vg[0], e.value * base_vg[1]
        elif e.kind == "pv_current":
            r_cur[2] = e.value
        elif e.kind == "pv_voltage":
            r_cur[3] = e.value
        elif e.kind == "disconnect":
            r_cur[2] = 0.0
        elif e.kind == "reference":
            r_cur[_ctl.REF_ORDER.index(e.name)] = e.value
        if segs[-1][0] == k_e:
            segs[-1] = (k_e, p_cur, r_cur)
        else:
            segs.append((k_e, p_cur, r_cur))

    g = ctrl.packed()
    bar = None
    if progress:
        bar = tqdm(total=nsteps, desc=f"simulate {name}", unit="step", unit_scale=True)
    chunk = 20000
    for i, (k0, p_s, r_s) in enumerate(segs):
        k_stop = segs[i + 1][0] if i + 1 < len(segs) else nsteps
        pp = _ctl.pack_params(p_s)
        for a in range(k0, k_stop, chunk):
            b = min(a + chunk, k_stop)
            _rk4_segment(sid, Z, U, a, b, dt, pp, r_s, g, tones, steps, shape, Lq, noise)
            if bar is not None:
                bar.update(b - a)
        if not np.all(np.isfinite(Z[k_stop])):
            raise FloatingPointError(f"simulation of {name} diverged before t = {k_stop * dt:g} s")
    if bar is not None:
        bar.close()
    _inputs_at(sid, Z, U, nsteps, dt, _ctl.pack_params(segs[-1][1]), segs[-1][2], g,
               tones, steps, shape)

    X = Z[:, :n].copy()
    xdot = np.empty_like(X)
    for i, (k0, p_s, _) in enumerate(segs):
        k_stop = segs[i + 1][0] if i + 1 < len(segs) else N
        xdot[k0:k_stop] = sys_.rhs(X[k0:k_stop], U[k0:k_stop], p_s)
    return SimResult(
        system=name, t=np.arange(N) * dt, x=X, u=U, xdot=xdot, c=Z[:, n:].copy(),
        state_names=sys_.states, input_names=sys_.inputs,
        controller_states=_ctl.CONTROLLER_STATES[name], dt=dt, params=params,
        operating_point=op, controller=ctrl, excitation=excitation, scenario=scenario,
        process_noise=Q, segments=tuple((k0, p_s) for k0, p_s, _ in segs))


def identification_run(system, params=None, window=0.5, settle=0.2, seed=0, dt=1e-4,
                       excitation=None, operating_point=None, controller=None,
                       process_noise=None, progress=False) -> SimResult:
    """An excited run, returned as the ``window`` seconds after ``settle`` seconds.

    The loop starts at its steady state; the default :class:`Excitation` switches on at
    0 and the first ``settle`` seconds are dropped, so the window holds the excited,
    settled loop. An int ``seed`` seeds the excitation (when ``excitation`` is None) and
    the process noise, as the streams ``ident_excitation`` and ``ident_process_noise`` of
    :mod:`pvdse_helpers.seeding`; a Generator draws the process noise.

    Parameters
    ----------
    window : float
        Length of the returned data [s], in (0, 100] (the paper's identification window:
        0.5 s). Not the knob ``ident_window``: a benchmark takes records of up to 100 s
        (``benchmarks/bench_selection.py``, ``benchmarks/bench_record.py``).
    settle : float
        Excited time dropped before the window [s], in the range of the knob ``settle``.
    """
    window = check("window", window, low=0, high=100, low_open=True)
    settle = C.SETTLE.check(settle)
    if excitation is None:
        excitation = Excitation(seed=seeding.derive(int(seed), "ident_excitation")
                                if not isinstance(seed, np.random.Generator) else 0)
    res = simulate(system, t_end=settle + window, dt=dt, params=params,
                   operating_point=operating_point, controller=controller,
                   excitation=excitation, process_noise=process_noise,
                   seed=seed if isinstance(seed, np.random.Generator) else seeding.rng(int(seed), "ident_process_noise"),
                   progress=progress)
    return res.window(settle)


# --- measurements ----------------------------------------------------------------
def measure(res: SimResult, names=("Vod", "Voq", "Vdc"), R=1e-2, seed=1) -> np.ndarray:
    """Noisy measurements ``y = x[names] + v``, ``v ~ N(0, R)``, at every sample.

    Parameters
    ----------
    res : SimResult
    names : sequence of str
        Measured states (the paper: ``Vod, Voq, Vdc``).
    R : float, array
        Measurement covariance: a variance (times identity), a diagonal vector or an
        m x m matrix [V^2]; the paper uses ``1e-2 I``.
    seed : int or numpy.random.Generator

    Returns
    -------
    ndarray, shape (N, m)
    """
    names = tuple(names)
    for nm in names:
        if nm not in res.state_names:
            raise ParameterError(f"parameter 'names' must hold states of {res.system} "
                                 f"{list(res.state_names)}, got {nm!r}")
    idx = [res.state_names.index(nm) for nm in names]
    Rm = covariance("R", R, len(idx))
    rng = _rng(seed)
    v = rng.standard_normal((len(res.t), len(idx))) @ _sqrtm_psd(Rm).T
    return res.x[:, idx] + v


def pmu_resample(t, y, period=0.01, method="linear"):
    """Keep ``y`` only at PMU instants (every ``period`` s) and fill the samples between.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Uniform sample times [s].
    y : ndarray, shape (N,) or (N, m)
    period : float
        PMU reporting period [s] (the paper: 0.01), at least the sample step.
    method : {"linear", "hold"}
        ``"linear"``: linear interpolation between PMU samples (``np.interp``; the
        paper's choice; uses the next PMU sample, so it is not causal), holding the
        last value after the last PMU instant; ``"hold"``: the last PMU value (causal).

    Returns
    -------
    ndarray, same shape as ``y``
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or len(t) < 2 or y.shape[0] != len(t):
        raise ParameterError("parameters 't' and 'y' must have the same length N >= 2 along axis 0")
    dt = float(t[1] - t[0])
    period = check("period", period, low=dt * (1 - 1e-9), high=float(t[-1] - t[0]) + dt)
    check("method", method, choices=("linear", "hold"))
    t_pmu = np.arange(t[0], t[-1] + 0.5 * dt, period)
    idx = np.clip(np.round((t_pmu - t[0]) / dt).astype(int), 0, len(t) - 1)
    y2 = y.reshape(len(t), -1)
    out = np.empty_like(y2)
    if method == "linear":
        for j in range(y2.shape[1]):
            out[:, j] = np.interp(t, t[idx], y2[idx, j])
    else:
        pos = np.searchsorted(t[idx], t + 1e-12 * max(1.0, abs(t[-1])), side="right") - 1
        out = y2[idx[np.clip(pos, 0, None)]]
    return out.reshape(y.shape)


__all__ = ["simulate", "identification_run", "Scenario", "Event", "Excitation", "SimResult",
           "measure", "pmu_resample", "covariance", "EVENT_KINDS"]
