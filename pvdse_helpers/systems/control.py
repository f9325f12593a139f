"""The controllers of a grid-following PV inverter, the closed loop, its steady state
and its eigenvalues.

The plants of :mod:`.single_stage` and :mod:`.two_stage` are the paper's equations
with ``Vcd, Vcq`` (and the boost duty cycle ``d``) as free inputs. With those inputs
held constant the DC link is unstable (eigenvalue ``+Ipv/(Cdc Vdc)``), and so is the
boost stage, so a simulation needs the controllers a real inverter has. They are
separate named components, and they only *compute* the plant's inputs, which the
simulator logs as applied; the plant equations stay exactly the paper's.

Components (each a frozen dataclass with its gains and their sources):

* :class:`DCVoltagePI` -- DC-link voltage loop:
  ``I1d_ref = kp (Vdc - Vdc_ref) + c_v - w0_hat Cf_hat Voq``,
  ``dc_v/dt = ki (Vdc - Vdc_ref)``. More voltage than wanted means more power to the grid.
* :class:`CurrentPI` -- dq converter-current loops with the ``w0 L`` decoupling:
  ``Vcd = kp (I1d_ref - I1d) + c_d - w0_hat L_hat I1q``,
  ``Vcq = kp (I1q_ref - I1q) + c_q + w0_hat L_hat I1d``. No voltage feed-forward: the
  Lg-Cf resonance (``1/sqrt(Lg Cf)`` = 62 Hz, next to the grid's 60 Hz, i.e. near
  2 Hz in the dq frame) makes a naive PCC or grid-voltage feed-forward unstable; the
  integrators carry the ~800 V instead.
* :class:`ReactiveCurrentPI` -- grid-side q-current (power-factor) loop with
  capacitor-current compensation: ``I1q_ref = kp (Ioq_ref - Ioq) + c_r + w0_hat Cf_hat Vod``,
  ``dc_r/dt = ki (Ioq_ref - Ioq)``; it supplies the filter capacitor's large reactive
  current wherever the grid voltage is (the ``w0_hat Cf_hat`` terms use the measured
  PCC voltage in the current *references*, not as a voltage feed-forward).
* :class:`BoostCurrentPI` (two-stage only) -- PV (boost inductor) current loop through
  the duty cycle: ``d = kp (Ipv_ref - Ipv) + c_b``, ``dc_b/dt = ki (Ipv_ref - Ipv)``;
  the inverter's DC-voltage loop holds ``Vdc``.

The controllers are continuous: their integrator states are integrated with the plant.
Inputs held over a step (a discrete controller) put the smoothed derivative half a step
out of line with the input samples and spoil the identification (chapter 02 compares the
input alignments, :func:`pvdse_helpers.identify.identify`'s ``input_alignment``).

The closed loop is written once, as scalar code compiled by numba (:func:`closed_loop_rhs`);
the simulator integrates it, and :func:`closed_loop_jacobian` differentiates the same
code by the complex step (numba compiles a complex version of it; exact to rounding,
because the loop has no ``abs`` or saturation).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np
from numba import njit

from .parameters import PVParams

SYSTEM_IDS = {"single_stage": 0, "two_stage": 1}

# --- packed layouts used by the compiled loop ------------------------------------
#: order of the plant parameters in the packed vector ``p``
PARAM_ORDER = ("Rc", "Lc", "Rg", "Lg", "Cf", "Cdc", "w0", "Lb")
#: order of the references / exogenous inputs in the packed vector ``r``
REF_ORDER = ("Vgd", "Vgq", "Ipv", "Vpv", "Vdc_ref", "Ioq_ref")
#: order of the controller gains in the packed vector ``g``
GAIN_ORDER = ("kp_v", "ki_v", "kp_i", "ki_i", "L_hat", "w0_hat", "kp_b", "ki_b", "kp_r", "ki_r",
              "w0Cf_hat")
#: excitation channels: rows of ``tones`` (C, K, 3) = [omega rad/s, amplitude, phase rad]
#: and of ``steps`` (C, J, 3) = [time s, size, cumulative size] (sorted by time);
#: ``shape = [start s, ramp s, rise s]``
EXC_CHANNELS = ("Vcd", "Vcq", "Vgd", "Vgq", "Ipv", "Vpv", "d")

CONTROLLER_STATES = {
    "single_stage": ("c_v", "c_d", "c_q", "c_r"),
    "two_stage": ("c_v", "c_d", "c_q", "c_b", "c_r"),
}


# --- operating point -------------------------------------------------------------
@dataclass(frozen=True)
class OperatingPoint:
    """References and exogenous inputs that fix the operating point.

    Attributes
    ----------
    Vgd : float
        Grid voltage, d axis [V] (peak phase voltage, dq frame aligned to the grid).
        The paper's Section V-E: 800 V, sagging to 640 V.
    Vgq : float
        Grid voltage, q axis [V]. 0: the dq frame is aligned to the grid voltage.
    Vdc_ref : float
        DC-link voltage reference [V]. The paper gives none: 1500 V chosen here, because
        it leaves modulation headroom above the ~900 V peak converter voltage.
    Ipv : float
        PV current [A]: the input of the single-stage system (20 A, 30 kW at 1500 V) or
        the boost current reference of the two-stage system (40 A, 30 kW at 750 V).
        Chosen here, because the paper gives no power rating; 30 kW is a usual
        commercial string-inverter size and keeps the grid-side drop moderate.
    Vpv : float
        PV array voltage of the two-stage system [V] (an input of its model). 750 V
        chosen here: a typical maximum-power voltage of a 1000 V-class string, giving a
        duty cycle near 0.5.
    Ioq_ref : float
        Grid-side q-axis current reference [A] of the reactive-current loop. 0 chosen
        here: unity power factor at the grid connection, the usual setting of a PV
        inverter without a reactive-power order.
    """

    Vgd: float = 800.0
    Vgq: float = 0.0
    Vdc_ref: float = 1500.0
    Ipv: float = 20.0
    Vpv: float = 750.0
    Ioq_ref: float = 0.0

    SOURCES = {
        "Vgd": "paper, Section V-E (800 V grid voltage, sag to 640 V)",
        "Vgq": "chosen here: dq frame aligned to the grid voltage",
        "Vdc_ref": "chosen here: 1500 V leaves headroom above the ~900 V converter voltage",
        "Ipv": "chosen here: 30 kW (20 A at 1500 V single-stage; 40 A at 750 V two-stage)",
        "Vpv": "chosen here: typical MPP voltage of a 1000 V string, duty cycle near 0.5",
        "Ioq_ref": "chosen here: unity power factor at the grid connection (Ioq = 0)",
    }
    UNITS = {"Vgd": "V", "Vgq": "V", "Vdc_ref": "V", "Ipv": "A", "Vpv": "V", "Ioq_ref": "A"}

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v)):
                raise ValueError(f"OperatingPoint.{f.name} must be a finite number, got {v!r}")
        for name in ("Vgd", "Vdc_ref", "Vpv"):
            if getattr(self, name) <= 0:
                raise ValueError(f"OperatingPoint.{name} must be > 0, got {getattr(self, name)!r}")
        if self.Ipv < 0:
            raise ValueError(f"OperatingPoint.Ipv must be >= 0, got {self.Ipv!r}")

    @classmethod
    def default(cls, system: str) -> "OperatingPoint":
        """The default operating point of ``system`` (30 kW in both)."""
        _system_id(system)
        return cls(Ipv=40.0) if system == "two_stage" else cls()

    def with_(self, **changes) -> "OperatingPoint":
        return replace(self, **changes)

    def as_rows(self):
        """(name, value, unit, source) rows for the book."""
        return [(f.name, getattr(self, f.name), self.UNITS[f.name], self.SOURCES[f.name])
                for f in fields(self)]

    def power(self, system: str) -> float:
        """PV power at the operating point [W]: ``Vdc_ref Ipv`` or ``Vpv Ipv``."""
        return self.Vdc_ref * self.Ipv if _system_id(system) == 0 else self.Vpv * self.Ipv

    def packed(self) -> np.ndarray:
        return np.array([getattr(self, k) for k in REF_ORDER], dtype=float)


def _grid_current(p: PVParams, op: OperatingPoint, P: float) -> float:
    """Positive root ``Iod`` of ``1.5 (Vgd + Rg Iod) Iod = P`` [A]."""
    a, b = 1.5 * p.Rg, 1.5 * op.Vgd
    return float((-b + np.sqrt(b * b + 4 * a * P)) / (2 * a))


# --- controller components -------------------------------------------------------
@dataclass(frozen=True)
class DCVoltagePI:
    """DC-link voltage PI giving the d-axis converter current reference.

    Attributes
    ----------
    kp : float
        Proportional gain [A/V].
    ki : float
        Integral gain [A/(V s)].

    Chosen here, because the paper gives no controller: near the operating point
    ``dVdc/dt ~ -(3 Vgd / (2 Cdc Vdc)) dI1d`` (about 133 V/(A s)), but the LCL filter
    resonating at 62 Hz couples the axes strongly, so the gains come from a scan of the
    closed-loop eigenvalues at 800 V and 640 V for both systems: ``kp = 0.2``,
    ``ki = 10`` put the slowest pole near -15 1/s with every mode damped at least 0.3,
    well below the current loop, and overcome the open-loop pole ``+Ipv/(Cdc Vdc)``.
    """

    kp: float = 0.2
    ki: float = 10.0
    source: str = ("chosen here, from a scan of closed-loop eigenvalues: slowest pole near "
                   "-15 1/s, every mode damped >= 0.3, far below the current loop")


@dataclass(frozen=True)
class CurrentPI:
    """dq converter-current PIs with the ``w0 L`` cross-coupling decoupling.

    Attributes
    ----------
    kp : float
        Proportional gain [V/A] (= ohm).
    ki : float
        Integral gain [V/(A s)].
    L_hat : float
        Controller's value of the converter inductance for decoupling [H].
    w0_hat : float
        Controller's value of the grid angular frequency for decoupling [rad/s].

    Chosen here, because the paper gives no controller: ``kp = L_hat wc``,
    ``ki = R_hat wc`` with ``wc = 2 pi 100 Hz`` cancels the ``Rc/Lc`` pole (internal-model
    tuning), a bandwidth ten times below a typical 10 kHz switching frequency and still
    resolved by dt = 1e-4 s. ``L_hat`` and ``w0_hat`` are the nominal values (Table 1):
    the controller keeps them when the plant changes.
    """

    kp: float = 26.2e-3 * 2 * np.pi * 100.0
    ki: float = 3.5 * 2 * np.pi * 100.0
    L_hat: float = 26.2e-3
    w0_hat: float = 377.0
    source: str = "chosen here: internal-model tuning, 100 Hz bandwidth, nominal L and w0"


@dataclass(frozen=True)
class ReactiveCurrentPI:
    """Grid-side q-current (power factor) loop giving the q converter-current reference.

    ``I1q_ref = kp (Ioq_ref - Ioq) + c_r + w0_hat Cf_hat Vod``,
    ``dc_r/dt = ki (Ioq_ref - Ioq)``; the same capacitor-current term
    ``- w0_hat Cf_hat Voq`` is added to the d reference of the DC-voltage loop. In
    steady state the capacitor equation gives ``I1 - Io = j w0 Cf Vo``, so with this
    compensation the converter-current references act as grid-side current references.

    Attributes
    ----------
    kp : float
        Proportional gain [1].
    ki : float
        Integral gain [1/s].
    Cf_hat : float
        Controller's value of the filter capacitance [F] (nominal, Table 1).

    Chosen here, because the paper gives no controller and because a fixed ``I1q_ref``
    does not work with Table 1's filter: ``Lg`` and ``Cf`` resonate at 62 Hz, next to
    the grid frequency, so the filter capacitor's reactive current (``Cf w0 Vod``, about
    83 A, nearly four times the 23 A active current) must be supplied by the converter, and it moves
    with the grid voltage: after a 20 % sag a fixed ``I1q_ref`` leaves no equilibrium
    that delivers the PV power. Near that resonance a converter-current change moves
    mostly the *other* axis of the grid current, so a plain Ioq loop on ``I1q`` is
    unstable (eigenvalue scan); the capacitor-current compensation undoes the
    cross-coupling in steady state, and the slow integral loop removes what remains.
    Gains from a scan of the closed-loop eigenvalues (chapter 01).
    """

    kp: float = 0.0
    ki: float = 20.0
    Cf_hat: float = 250e-6
    source: str = ("chosen here: capacitor-current compensation with the nominal Cf and an "
                   "integral loop Ioq -> Ioq_ref, gains from an eigenvalue scan")


@dataclass(frozen=True)
class BoostCurrentPI:
    """PV (boost inductor) current PI acting on the duty cycle (two-stage system).

    Attributes
    ----------
    kp : float
        Proportional gain [1/A].
    ki : float
        Integral gain [1/(A s)].

    Chosen here, because the paper gives no controller: the duty cycle acts on the
    inductor current with gain ``Vdc/Lb`` (3e5 A/s); ``kp = 2e-3`` gives a current-loop
    bandwidth near 100 Hz, and ``ki = 0.4`` a PI zero a decade below it.
    """

    kp: float = 2e-3
    ki: float = 0.4
    source: str = "chosen here: boost current loop near 100 Hz, PI zero a decade lower"


@dataclass(frozen=True)
class Controller:
    """The inverter's controllers, one named component each.

    ``boost`` is used by the two-stage system only.
    """

    dc_voltage: DCVoltagePI = field(default_factory=DCVoltagePI)
    current: CurrentPI = field(default_factory=CurrentPI)
    reactive: ReactiveCurrentPI = field(default_factory=ReactiveCurrentPI)
    boost: BoostCurrentPI = field(default_factory=BoostCurrentPI)

    def __post_init__(self):
        for comp in (self.dc_voltage, self.current, self.reactive, self.boost):
            for f in fields(comp):
                if f.name == "source":
                    continue
                v = getattr(comp, f.name)
                if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v)):
                    raise ValueError(f"{type(comp).__name__}.{f.name} must be a finite number, "
                                     f"got {v!r}")

    @classmethod
    def default(cls, system: str = "single_stage") -> "Controller":
        _system_id(system)
        return cls()

    def packed(self) -> np.ndarray:
        c = self.current
        return np.array([self.dc_voltage.kp, self.dc_voltage.ki, c.kp, c.ki, c.L_hat,
                         c.w0_hat, self.boost.kp, self.boost.ki, self.reactive.kp,
                         self.reactive.ki, self.reactive.Cf_hat * c.w0_hat], dtype=float)

    def as_rows(self, system: str = "single_stage"):
        """(component, gain, value, unit, source) rows for the book."""
        rows = [("DC-voltage PI", "kp", self.dc_voltage.kp, "A/V", self.dc_voltage.source),
                ("DC-voltage PI", "ki", self.dc_voltage.ki, "A/(V s)", self.dc_voltage.source),
                ("current PI (d, q)", "kp", self.current.kp, "V/A", self.current.source),
                ("current PI (d, q)", "ki", self.current.ki, "V/(A s)", self.current.source),
                ("current PI (d, q)", "L_hat", self.current.L_hat, "H", self.current.source),
                ("current PI (d, q)", "w0_hat", self.current.w0_hat, "rad/s", self.current.source),
                ("reactive-current PI", "kp", self.reactive.kp, "1", self.reactive.source),
                ("reactive-current PI", "ki", self.reactive.ki, "1/s", self.reactive.source)]
        if system == "two_stage":
            rows += [("boost current PI", "kp", self.boost.kp, "1/A", self.boost.source),
                     ("boost current PI", "ki", self.boost.ki, "1/(A s)", self.boost.source)]
        return rows


def _system_id(system) -> int:
    name = getattr(system, "name", system)
    try:
        return SYSTEM_IDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"system must be one of {sorted(SYSTEM_IDS)}, got {system!r}") from None


def pack_params(p: PVParams) -> np.ndarray:
    return np.array([getattr(p, k) for k in PARAM_ORDER], dtype=float)


def no_excitation():
    """Excitation arrays that add nothing: ``(tones, steps, shape)``."""
    C = len(EXC_CHANNELS)
    steps = np.zeros((C, 1, 3))
    steps[:, 0, 0] = np.inf
    return np.zeros((C, 1, 3)), steps, np.array([0.0, 0.0, 1e-3])


# --- the compiled closed loop ----------------------------------------------------
@njit(cache=True)
def _smooth01(s):
    """0 for s <= 0, 1 for s >= 1, (1 - cos(pi s))/2 between: a C1 ramp."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return 0.5 - 0.5 * np.cos(np.pi * s)


@njit(cache=True)
def _exc(ch, t, tones, steps, shape):
    """Excitation of channel ``ch`` at time ``t``: a multisine plus smooth steps, both
    switched on by a smooth envelope from ``shape[0]`` over ``shape[1]`` seconds."""
    if t <= shape[0]:
        return 0.0
    s = 0.0
    for k in range(tones.shape[1]):
        a = tones[ch, k, 1]
        if a != 0.0:
            s += a * np.sin(tones[ch, k, 0] * t + tones[ch, k, 2])
    env = 1.0 if shape[1] <= 0.0 else _smooth01((t - shape[0]) / shape[1])
    s *= env
    # steps are sorted by time; column 2 holds the cumulative size, so only the steps
    # still rising are evaluated (O(log J) instead of O(J) per call)
    j = np.searchsorted(steps[ch, :, 0], t) - 1
    while j >= 0 and steps[ch, j, 0] > t - shape[2]:
        s += steps[ch, j, 1] * _smooth01((t - steps[ch, j, 0]) / shape[2])
        j -= 1
    if j >= 0:
        s += steps[ch, j, 2]
    return s


#: excitation channels each system reads (single-stage: Vcd .. Ipv; two-stage: all)
_N_EXC = (5, 7)


@njit(cache=True)
def excitation_at(sid, t, tones, steps, shape, e):
    """``e[ch]`` = the excitation of every channel system ``sid`` reads, at time ``t``.

    The channel is a loop variable here: called with a constant channel, numba compiles
    :func:`_exc` once per constant (seven times, about 0.6 s each)."""
    for ch in range(_N_EXC[sid]):
        e[ch] = _exc(ch, t, tones, steps, shape)


@njit(cache=True)
def _inputs(sid, z, p, r, g, e, u):
    """:func:`closed_loop_inputs` from the excitation ``e`` (:func:`excitation_at`)."""
    n = 7 if sid == 0 else 8
    I1d = z[0]
    I1q = z[1]
    Vdc = z[6]
    kp_i = g[2]
    wL = g[5] * g[4]
    id_ref = g[0] * (Vdc - r[4]) + z[n] - g[10] * z[5]
    u[0] = kp_i * (id_ref - I1d) + z[n + 1] - wL * I1q + e[0]
    nr = z.shape[0] - 1
    iq_ref = g[8] * (r[5] - z[3]) + z[nr] + g[10] * z[4]
    u[1] = kp_i * (iq_ref - I1q) + z[n + 2] + wL * I1d + e[1]
    u[2] = r[0] + e[2]
    u[3] = r[1] + e[3]
    u[4] = p[6]
    if sid == 0:
        u[5] = r[2] + e[4]
    else:
        ipv_ref = r[2] + e[4]
        u[5] = r[3] + e[5]
        u[6] = g[6] * (ipv_ref - z[7]) + z[n + 3] + e[6]


@njit(cache=True)
def _rhs(sid, z, p, r, g, e, u, out):
    """:func:`closed_loop_rhs` from the excitation ``e`` (:func:`excitation_at`)."""
    n = 7 if sid == 0 else 8
    _inputs(sid, z, p, r, g, e, u)
    plant_rhs(sid, z, u, p, out)
    id_ref = g[0] * (z[6] - r[4]) + z[n] - g[10] * z[5]
    out[n] = g[1] * (z[6] - r[4])
    out[n + 1] = g[3] * (id_ref - z[0])
    nr = z.shape[0] - 1
    iq_ref = g[8] * (r[5] - z[3]) + z[nr] + g[10] * z[4]
    out[n + 2] = g[3] * (iq_ref - z[1])
    out[nr] = g[9] * (r[5] - z[3])
    if sid == 1:
        ipv_ref = r[2] + e[4]
        out[n + 3] = g[7] * (ipv_ref - z[7])


@njit(cache=True)
def closed_loop_inputs(sid, z, t, p, r, g, tones, steps, shape, u):
    """Write the plant inputs the controllers apply at ``(z, t)`` into ``u``.

    ``sid`` is 0 (single-stage, ``u = [Vcd, Vcq, Vgd, Vgq, w0, Ipv]``) or 1
    (two-stage, ``u = [Vcd, Vcq, Vgd, Vgq, w0, Vpv, d]``); ``z`` is the plant state
    followed by the controller integrators ``[c_v, c_d, c_q(, c_b), c_r]``
    (:data:`CONTROLLER_STATES`).
    """
    e = np.empty(7)
    excitation_at(sid, t, tones, steps, shape, e)
    _inputs(sid, z, p, r, g, e, u)


@njit(cache=True)
def plant_rhs(sid, x, u, p, out):
    """The paper's plant (corrected), scalar code; equals ``systems.<name>.rhs``."""
    Rc, Lc, Rg, Lg, Cf, Cdc, Lb = p[0], p[1], p[2], p[3], p[4], p[5], p[7]
    I1d, I1q, Iod, Ioq, Vod, Voq, Vdc = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
    Vcd, Vcq, Vgd, Vgq, w0 = u[0], u[1], u[2], u[3], u[4]
    out[0] = (-Rc * I1d - Vod + Vcd) / Lc + w0 * I1q
    out[1] = (-Rc * I1q - Voq + Vcq) / Lc - w0 * I1d
    out[2] = (-Rg * Iod + Vod - Vgd) / Lg + w0 * Ioq
    out[3] = (-Rg * Ioq + Voq - Vgq) / Lg - w0 * Iod
    out[4] = (I1d - Iod) / Cf + w0 * Voq
    out[5] = (I1q - Ioq) / Cf - w0 * Vod
    pdc = -1.5 * (Vod * Iod + Voq * Ioq) / (Cdc * Vdc)
    if sid == 0:
        out[6] = pdc + u[5] / Cdc
    else:
        Ipv = x[7]
        d = u[6]
        out[6] = (1.0 - d) * Ipv / Cdc + pdc
        out[7] = (u[5] - (1.0 - d) * Vdc) / Lb


@njit(cache=True)
def closed_loop_rhs(sid, z, t, p, r, g, tones, steps, shape, u, out):
    """``dz/dt`` of plant plus controller integrators; ``u`` receives the inputs."""
    e = np.empty(7)
    excitation_at(sid, t, tones, steps, shape, e)
    _rhs(sid, z, p, r, g, e, u, out)


# --- the fixed-step integrator (used by pvdse_helpers.simulate) ----------------
@njit(cache=True)
def rk4_segment(sid, Z, U, k0, k1, dt, p, r, g, tones, steps, shape, Lq, noise):
    """RK4 from step ``k0`` to ``k1`` (exclusive) in place; ``U[k]`` gets the inputs
    applied at ``(Z[k], t_k)``; ``Z[k+1] = RK4(Z[k]) + Lq @ noise[k]`` on the plant.

    The excitation is evaluated once per distinct time: the two middle stages share
    ``t + dt/2``, and a step's last stage gives the next step's first when the two
    times are the same float (``k dt + dt == (k + 1) dt``, true for most steps), so
    the result is bit for bit that of evaluating it in every stage, at about half the
    cost of the multisines' sines."""
    m = Z.shape[1]
    n = 7 if sid == 0 else 8
    k1_ = np.empty(m)
    k2_ = np.empty(m)
    k3_ = np.empty(m)
    k4_ = np.empty(m)
    zt = np.empty(m)
    u = np.empty(U.shape[1])
    e1 = np.empty(7)
    eh = np.empty(7)
    e4 = np.empty(7)
    t4 = np.nan
    use_noise = noise.shape[0] > 0
    for k in range(k0, k1):
        t = k * dt
        z = Z[k]
        if t == t4:
            for i in range(7):
                e1[i] = e4[i]
        else:
            excitation_at(sid, t, tones, steps, shape, e1)
        _rhs(sid, z, p, r, g, e1, u, k1_)
        for i in range(U.shape[1]):
            U[k, i] = u[i]
        for i in range(m):
            zt[i] = z[i] + 0.5 * dt * k1_[i]
        excitation_at(sid, t + 0.5 * dt, tones, steps, shape, eh)
        _rhs(sid, zt, p, r, g, eh, u, k2_)
        for i in range(m):
            zt[i] = z[i] + 0.5 * dt * k2_[i]
        _rhs(sid, zt, p, r, g, eh, u, k3_)
        for i in range(m):
            zt[i] = z[i] + dt * k3_[i]
        t4 = t + dt
        excitation_at(sid, t4, tones, steps, shape, e4)
        _rhs(sid, zt, p, r, g, e4, u, k4_)
        for i in range(m):
            Z[k + 1, i] = z[i] + dt / 6.0 * (k1_[i] + 2.0 * k2_[i] + 2.0 * k3_[i] + k4_[i])
        if use_noise:
            for i in range(n):
                s = 0.0
                for j in range(n):
                    s += Lq[i, j] * noise[k, j]
                Z[k + 1, i] += s


@njit(cache=True)
def inputs_at(sid, Z, U, k, dt, p, r, g, tones, steps, shape):
    u = np.empty(U.shape[1])
    closed_loop_inputs(sid, Z[k], k * dt, p, r, g, tones, steps, shape, u)
    for i in range(U.shape[1]):
        U[k, i] = u[i]


# --- python-level helpers --------------------------------------------------------
def _dims(sid):
    n = 7 if sid == 0 else 8
    return n, n + (4 if sid == 0 else 5), 6 if sid == 0 else 7


def _packed(system, params, operating_point, controller):
    sid = _system_id(system)
    name = "single_stage" if sid == 0 else "two_stage"
    params = PVParams() if params is None else params
    op = OperatingPoint.default(name) if operating_point is None else operating_point
    ctrl = Controller.default(name) if controller is None else controller
    return sid, name, params, op, ctrl, pack_params(params), op.packed(), ctrl.packed()


def closed_loop_f(system, z, t=0.0, params=None, operating_point=None, controller=None,
                  excitation_arrays=None):
    """``dz/dt`` of the closed loop at one point (complex ``z`` allowed, for the complex step).

    Parameters
    ----------
    system : str
        ``"single_stage"`` or ``"two_stage"``.
    z : array_like, shape (n + n_c,)
        Plant states [SI] followed by the controller integrator states.
    t : float
        Time [s] (only the excitation depends on it).
    """
    sid, _, _, _, _, p, r, g = _packed(system, params, operating_point, controller)
    tones, steps, shape = no_excitation() if excitation_arrays is None else excitation_arrays
    z = np.asarray(z)
    dtype = np.result_type(z.dtype, float)
    out = np.zeros(z.shape[-1], dtype=dtype)
    u = np.zeros(_dims(sid)[2], dtype=dtype)
    # numba compiles a complex version on first use (for the complex-step Jacobian)
    closed_loop_rhs(sid, np.ascontiguousarray(z, dtype=dtype), float(t), p, r, g,
                    tones, steps, shape, u, out)
    return out


def closed_loop_u(system, z, t=0.0, params=None, operating_point=None, controller=None,
                  excitation_arrays=None):
    """The plant inputs the controllers apply at ``(z, t)`` (real ``z``)."""
    sid, _, _, _, _, p, r, g = _packed(system, params, operating_point, controller)
    tones, steps, shape = no_excitation() if excitation_arrays is None else excitation_arrays
    u = np.zeros(_dims(sid)[2])
    closed_loop_inputs(sid, np.ascontiguousarray(z, dtype=float), float(t), p, r, g,
                       tones, steps, shape, u)
    return u


def closed_loop_jacobian(system, z, params=None, operating_point=None, controller=None):
    """Jacobian ``d(dz/dt)/dz`` of the closed loop (no excitation), by the complex step.

    The complex step ``Im f(z + i h e_j) / h`` has no subtractive cancellation, so it
    is exact to rounding for any small ``h``; it applies because the closed loop is
    analytic (no ``abs``, no saturation). Checked against central differences in the tests.
    """
    z = np.asarray(z, dtype=float)
    m = z.size
    J = np.empty((m, m))
    h = 1e-30
    for j in range(m):
        zc = z.astype(complex)
        zc[j] += 1j * h
        J[:, j] = closed_loop_f(system, zc, 0.0, params, operating_point, controller).imag / h
    return J


def plant_jacobian(system, x, u, params=None):
    """Analytic ``(df/dx, df/du)`` of the plant at ``(x, u)`` (see the system modules)."""
    from . import single_stage, two_stage

    sid = _system_id(system)
    params = PVParams() if params is None else params
    mod = single_stage if sid == 0 else two_stage
    return mod.jacobian(x, u, params)


@dataclass(frozen=True)
class SteadyState:
    """The closed-loop equilibrium.

    Attributes
    ----------
    system : str
    z : ndarray
        Plant states followed by controller integrator states.
    x : ndarray
        Plant states [A, V].
    u : ndarray
        Plant inputs applied there [V, rad/s, A, 1].
    state_names, input_names, controller_states : tuple of str
    residual : float
        max |dz/dt| at ``z`` (should be ~1e-9 or less).
    """

    system: str
    z: np.ndarray
    x: np.ndarray
    u: np.ndarray
    state_names: tuple
    input_names: tuple
    controller_states: tuple
    residual: float

    def as_dict(self):
        return {**dict(zip(self.state_names, self.x)), **dict(zip(self.input_names, self.u))}


def _initial_guess(sid, p: PVParams, op: OperatingPoint, ctrl: Controller):
    """Equilibrium with ``Ioq = Ioq_ref = 0`` from the power balance (exact for
    ``Vgq = 0``, ``Ioq_ref = 0``; otherwise a starting point for the solver)."""
    P = op.power("single_stage" if sid == 0 else "two_stage")
    Iod = _grid_current(p, op, P)
    Ioq = op.Ioq_ref
    Vod = op.Vgd + p.Rg * Iod - p.w0 * p.Lg * Ioq
    Voq = op.Vgq + p.Rg * Ioq + p.w0 * p.Lg * Iod
    I1d = Iod - p.Cf * p.w0 * Voq
    I1q = Ioq + p.Cf * p.w0 * Vod
    Vcd = Vod + p.Rc * I1d - p.w0 * p.Lc * I1q
    Vcq = Voq + p.Rc * I1q + p.w0 * p.Lc * I1d
    # the integrators hold what the PI outputs must add to the decoupling terms
    wL = ctrl.current.w0_hat * ctrl.current.L_hat
    x = [I1d, I1q, Iod, Ioq, Vod, Voq, op.Vdc_ref]
    c = [I1d, Vcd + wL * I1q, Vcq - wL * I1d]
    if sid == 1:
        x.append(op.Ipv)
        c.append(1 - op.Vpv / op.Vdc_ref)
    c.append(I1q)
    return np.array(x + c, dtype=float)


def steady_state(system, params=None, operating_point=None, controller=None,
                 tol=1e-9) -> SteadyState:
    """The closed-loop equilibrium, by ``scipy.optimize.root`` with the exact Jacobian.

    Raises
    ------
    RuntimeError
        If the solver does not converge to ``max |dz/dt| < 1e-6``.
    """
    from scipy.optimize import root

    from . import get_system

    sid, name, params, op, ctrl, *_ = _packed(system, params, operating_point, controller)
    z0 = _initial_guess(sid, params, op, ctrl)
    n = _dims(sid)[0]
    sol = root(lambda z: closed_loop_f(name, z, 0.0, params, op, ctrl), z0,
               jac=lambda z: closed_loop_jacobian(name, z, params, op, ctrl),
               method="hybr", tol=tol)
    z = sol.x
    res = float(np.max(np.abs(closed_loop_f(name, z, 0.0, params, op, ctrl))))
    if not np.isfinite(res) or res > 1e-6:
        raise RuntimeError(f"steady state of {name} not found (max |dz/dt| = {res:.3g}); "
                           f"solver: {sol.message}")
    sys_ = get_system(name)
    return SteadyState(name, z, z[:n].copy(), closed_loop_u(name, z, 0.0, params, op, ctrl),
                       sys_.states, sys_.inputs, CONTROLLER_STATES[name], res)


def open_loop_eigenvalues(system, params=None, operating_point=None, controller=None,
                          ss: SteadyState | None = None) -> np.ndarray:
    """Eigenvalues [1/s] of the plant at the operating point with its inputs held fixed."""
    ss = steady_state(system, params, operating_point, controller) if ss is None else ss
    A, _ = plant_jacobian(system, ss.x, ss.u, params)
    return np.linalg.eigvals(A)


def closed_loop_eigenvalues(system, params=None, operating_point=None, controller=None,
                            ss: SteadyState | None = None) -> np.ndarray:
    """Eigenvalues [1/s] of plant plus controllers at the operating point."""
    ss = steady_state(system, params, operating_point, controller) if ss is None else ss
    return np.linalg.eigvals(closed_loop_jacobian(system, ss.z, params, operating_point,
                                                  controller))


def stability_margins(controller=None, systems=("single_stage", "two_stage"),
                      grid_factors=(1.0, 0.8), params=None):
    """Worst closed-loop stability figures of a controller over systems and grid voltages.

    Parameters
    ----------
    controller : Controller, optional
    systems : sequence of str
    grid_factors : sequence of float
        Grid voltages as fractions of the default operating point's ``Vgd`` (0.8: the
        paper's sag).
    params : PVParams, optional

    Returns
    -------
    dict
        ``max_real`` (largest real part [1/s]; negative means stable), ``min_damping``
        (smallest ``-Re/|lambda|``), and ``slowest`` (the eigenvalue with the largest
        real part).
    """
    worst_re, worst_z, slowest = -np.inf, np.inf, None
    for name in systems:
        for f in grid_factors:
            op = OperatingPoint.default(name)
            op = op.with_(Vgd=f * op.Vgd, Vgq=f * op.Vgq)
            try:
                ev = closed_loop_eigenvalues(name, params, op, controller)
            except RuntimeError:
                return {"max_real": np.inf, "min_damping": -np.inf, "slowest": None}
            if ev.real.max() > worst_re:
                worst_re, slowest = ev.real.max(), ev[np.argmax(ev.real)]
            worst_z = min(worst_z, float(np.min(-ev.real / np.abs(ev))))
    return {"max_real": float(worst_re), "min_damping": worst_z, "slowest": slowest}


def dc_link_eigenvalue(params=None, operating_point=None) -> float:
    """The analytic open-loop DC-link eigenvalue ``+Ipv/(Cdc Vdc)`` [1/s] (single-stage).

    With the ac inputs held, ``dVdc/dt = -P/(Cdc Vdc) + Ipv/Cdc`` with ``P`` fixed by the
    ac side, so ``d(dVdc/dt)/dVdc = P/(Cdc Vdc^2) = Ipv/(Cdc Vdc)`` at equilibrium.
    """
    params = PVParams() if params is None else params
    op = OperatingPoint() if operating_point is None else operating_point
    return op.Ipv / (params.Cdc * op.Vdc_ref)


__all__ = ["OperatingPoint", "DCVoltagePI", "CurrentPI", "ReactiveCurrentPI", "BoostCurrentPI",
           "Controller",
           "SteadyState", "steady_state", "closed_loop_f", "closed_loop_u",
           "closed_loop_jacobian", "plant_jacobian", "open_loop_eigenvalues",
           "closed_loop_eigenvalues", "dc_link_eigenvalue", "stability_margins", "closed_loop_rhs",
           "closed_loop_inputs", "plant_rhs", "rk4_segment", "CONTROLLER_STATES", "EXC_CHANNELS"]
