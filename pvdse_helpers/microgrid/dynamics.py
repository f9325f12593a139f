"""The coupled microgrid: every unit's closed loop on one network, integrated in one loop.

The single-unit simulator (:mod:`pvdse_helpers.simulate`) integrates one unit against a
fixed grid voltage. Here the units are coupled: every RK4 stage needs every unit's
terminal voltage from the network map (:class:`~pvdse_helpers.microgrid.network.Network`)
before any unit's derivative can be taken. The compiled loop below does just that
coupling and calls the inverter's own compiled closed loop
(``systems.control.closed_loop_rhs``: plant plus controllers) for each unit, so that the
plant and controller equations are the ones every other chapter uses.

Also here: the scenario's :class:`Events` (the equipment failure and the grid sag),
the excitation of every unit and of the grid source (:class:`FeederExcitation`), and
:class:`Microgrid`, whose :meth:`Microgrid.simulate` returns a
:class:`~pvdse_helpers.microgrid.result.MicrogridRun`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from numba import njit
from tqdm.auto import tqdm

from ..simulate import Excitation
from ..systems import control
from ..validation import ParameterError, check
from .feeder import load_feeder, per_unit_params
from .network import Network
from .result import MicrogridRun

# The single-unit simulator integrates one unit against a fixed grid voltage. Here the
# units are coupled: every RK4 stage needs every unit's terminal voltage from the
# network map above before any unit's derivative can be taken. The loop below does just
# that coupling and calls the inverter's own compiled closed loop
# (systems.control.closed_loop_rhs: plant plus controllers) for each unit, so that the
# plant and controller equations are the ones every other chapter uses.
#: padded length of a unit's closed-loop state (plant then controller integrators)
NZ = max(control._dims(sid)[1] for sid in control.SYSTEM_IDS.values())
NU = 7         # padded length of a unit's input vector
# numba's on-disk cache keys a function on its own file only, and these kernels inline
# the closed loop of systems/control.py; pvdse_helpers/__init__.py therefore keys the
# whole cache folder by the hash of the package's source, so that a cached copy cannot
# outlive a change there.
MG_CACHE = True


@njit(cache=MG_CACHE)
def _network_map(Z, vsd, vsq, h, Hvo, Hio, out):
    """``out = h v_s + Hvo Vo + Hio Io`` on the d and q axes (a :class:`Network` map)."""
    U = Z.shape[0]
    for i in range(h.shape[0]):
        d = h[i] * vsd
        q = h[i] * vsq
        for j in range(U):
            d += Hvo[i, j] * Z[j, 4] + Hio[i, j] * Z[j, 2]
            q += Hvo[i, j] * Z[j, 5] + Hio[i, j] * Z[j, 3]
        out[i, 0] = d
        out[i, 1] = q


@njit(cache=MG_CACHE)
def _excitations(t, sid, ET, ES, EH, st, ss, sh, E, vse):
    """Every unit's channel excitations ``E[i]`` and the grid source's ``vse`` (d, q)
    at time ``t`` (:func:`systems.control.excitation_at`)."""
    for i in range(sid.shape[0]):
        control.excitation_at(sid[i], t, ET[i], ES[i], EH[i], E[i])
    for ch in range(2):                  # a loop variable: one compiled _exc, not two
        vse[ch] = control._exc(ch, t, st, ss, sh)


@njit(cache=MG_CACHE)
def _terminal(Z, vs0, vse, hs, Hvo, Hio, vt):
    """Terminal voltages (U, 2) of all units at state ``Z``, the source at ``vs0 + vse``."""
    vsd = vs0[0] + vse[0]
    vsq = vs0[1] + vse[1]
    _network_map(Z, vsd, vsq, hs, Hvo, Hio, vt)
    return vsd, vsq


@njit(cache=MG_CACHE)
def _tripped_inputs(sid, z, vtd, vtq, p, u):
    """Inputs of a tripped unit: converter blocked (Vc = 0), PV switched off (Ipv = 0;
    two-stage: d = 0 and the boost inductor sees no voltage, Vpv = Vdc)."""
    u[0] = 0.0
    u[1] = 0.0
    u[2] = vtd
    u[3] = vtq
    u[4] = p[6]
    if sid == 0:
        u[5] = 0.0
    else:
        u[5] = z[6]
        u[6] = 0.0


@njit(cache=MG_CACHE)
def _coupled_rhs_e(Z, sid, nz, P, R, G, E, tripped, vs0, vse, hs, Hvo, Hio, vt, Us, dZ):
    """:func:`_coupled_rhs` from the excitations of :func:`_excitations`."""
    _terminal(Z, vs0, vse, hs, Hvo, Hio, vt)
    for i in range(Z.shape[0]):
        R[i, 0] = vt[i, 0]
        R[i, 1] = vt[i, 1]
        n = nz[i]
        if tripped[i]:
            _tripped_inputs(sid[i], Z[i], vt[i, 0], vt[i, 1], P[i], Us[i])
            control.plant_rhs(sid[i], Z[i], Us[i], P[i], dZ[i])
            nx = 7 if sid[i] == 0 else 8
            for k in range(nx, NZ):
                dZ[i, k] = 0.0
        else:
            control._rhs(sid[i], Z[i, :n], P[i], R[i], G[i], E[i], Us[i], dZ[i, :n])


@njit(cache=MG_CACHE)
def _coupled_rhs(Z, t, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                 hs, Hvo, Hio, vt, Us, dZ):
    """``dZ/dt`` of every unit (plant and controllers) on the network at time ``t``."""
    E = np.empty((Z.shape[0], 7))
    vse = np.empty(2)
    _excitations(t, sid, ET, ES, EH, st, ss, sh, E, vse)
    _coupled_rhs_e(Z, sid, nz, P, R, G, E, tripped, vs0, vse, hs, Hvo, Hio, vt, Us, dZ)


@njit(cache=MG_CACHE)
def _log_sample_e(Z, sid, nz, P, R, G, E, tripped, vs0, vse, hs, Hvo, Hio, gs, Gvo, Gio,
                  vt, Uout, Vbout, Vsout):
    """:func:`_log_sample` from the excitations of :func:`_excitations`."""
    vsd, vsq = _terminal(Z, vs0, vse, hs, Hvo, Hio, vt)
    U = Z.shape[0]
    for i in range(U):
        R[i, 0] = vt[i, 0]
        R[i, 1] = vt[i, 1]
        if tripped[i]:
            _tripped_inputs(sid[i], Z[i], vt[i, 0], vt[i, 1], P[i], Uout[i])
        else:
            control._inputs(sid[i], Z[i, :nz[i]], P[i], R[i], G[i], E[i], Uout[i])
    _network_map(Z, vsd, vsq, gs, Gvo, Gio, Vbout)
    Vsout[0] = vsd
    Vsout[1] = vsq


@njit(cache=MG_CACHE)
def _log_sample(Z, t, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                hs, Hvo, Hio, gs, Gvo, Gio, vt, Uout, Vbout, Vsout):
    """Log the inputs, bus voltages and source voltage of the sample at time ``t``."""
    E = np.empty((Z.shape[0], 7))
    vse = np.empty(2)
    _excitations(t, sid, ET, ES, EH, st, ss, sh, E, vse)
    _log_sample_e(Z, sid, nz, P, R, G, E, tripped, vs0, vse, hs, Hvo, Hio, gs, Gvo, Gio,
                  vt, Uout, Vbout, Vsout)


@njit(cache=MG_CACHE)
def _axpy(Z, a, K, out):
    """``out = Z + a K`` elementwise (2-D). Loops instead of numba's array expressions,
    whose shape checks and their error messages cost about 4 s of this module's compile."""
    for i in range(Z.shape[0]):
        for k in range(Z.shape[1]):
            out[i, k] = Z[i, k] + a * K[i, k]


@njit(cache=MG_CACHE)
def _copy(A, out):
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            out[i, k] = A[i, k]


@njit(cache=MG_CACHE)
def _rk4_chunk(Z, k0, nsteps, dt, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
               hs, Hvo, Hio, gs, Gvo, Gio, W, Zlog, Ulog, Vblog, Vslog):
    """Advance ``Z`` by ``nsteps`` RK4 steps from sample ``k0``, logging each sample
    *before* its step (rows ``0..nsteps-1`` of the logs); ``W`` adds process noise
    to the plant states after each step (rows of zeros for none).

    The excitations are evaluated once per distinct time, as in
    :func:`systems.control.rk4_segment` (bit for bit the same result)."""
    U = Z.shape[0]
    vt = np.empty((U, 2))
    Us = np.zeros((U, NU))
    k1 = np.zeros_like(Z)
    k2 = np.zeros_like(Z)
    k3 = np.zeros_like(Z)
    k4 = np.zeros_like(Z)
    Zs = np.empty_like(Z)
    E1 = np.empty((U, 7))
    Eh = np.empty((U, 7))
    E4 = np.empty((U, 7))
    v1 = np.empty(2)
    vh = np.empty(2)
    v4 = np.empty(2)
    t4 = np.nan
    for s in range(nsteps):
        t = (k0 + s) * dt
        if t == t4:
            _copy(E4, E1)
            v1[0], v1[1] = v4[0], v4[1]
        else:
            _excitations(t, sid, ET, ES, EH, st, ss, sh, E1, v1)
        for i in range(U):
            for k in range(NZ):
                Zlog[s, i, k] = Z[i, k]
        _log_sample_e(Z, sid, nz, P, R, G, E1, tripped, vs0, v1, hs, Hvo, Hio, gs, Gvo, Gio,
                      vt, Ulog[s], Vblog[s], Vslog[s])
        _coupled_rhs_e(Z, sid, nz, P, R, G, E1, tripped, vs0, v1, hs, Hvo, Hio, vt, Us, k1)
        _axpy(Z, 0.5 * dt, k1, Zs)
        _excitations(t + 0.5 * dt, sid, ET, ES, EH, st, ss, sh, Eh, vh)
        _coupled_rhs_e(Zs, sid, nz, P, R, G, Eh, tripped, vs0, vh, hs, Hvo, Hio, vt, Us, k2)
        _axpy(Z, 0.5 * dt, k2, Zs)
        _coupled_rhs_e(Zs, sid, nz, P, R, G, Eh, tripped, vs0, vh, hs, Hvo, Hio, vt, Us, k3)
        _axpy(Z, dt, k3, Zs)
        t4 = t + dt
        _excitations(t4, sid, ET, ES, EH, st, ss, sh, E4, v4)
        _coupled_rhs_e(Zs, sid, nz, P, R, G, E4, tripped, vs0, v4, hs, Hvo, Hio, vt, Us, k4)
        for i in range(U):
            nx = 7 if sid[i] == 0 else 8
            for k in range(nz[i]):
                Z[i, k] += dt / 6.0 * (k1[i, k] + 2.0 * k2[i, k] + 2.0 * k3[i, k] + k4[i, k])
            for k in range(nx):
                if tripped[i] and (k == 2 or k == 3):
                    continue            # an open breaker carries no current, noise or not
                Z[i, k] += W[s, i, k]


@dataclass(frozen=True)
class Events:
    """The scenario's events, the paper's values as defaults.

    Attributes
    ----------
    t_fail : float
        Time [s] of the equipment failure: the unit's breaker opens, its converter is
        blocked and its PV array switched off. The paper gives no time: 4 s chosen
        here, half-way to the sag, so that both events are seen apart. ``inf``: none.
    failed_unit : str
        The unit that fails; the paper's first PV system.
    t_sag : float
        Time [s] of the grid under-voltage; the paper's 8 s. ``inf``: none.
    V_sag : float
        Grid voltage after the sag [V] (dq amplitude); the paper's 640 V (20 % of 800 V).
    """

    t_fail: float = 4.0
    failed_unit: str = "PV1"
    t_sag: float = 8.0
    V_sag: float = 640.0

    SOURCES = {
        "t_fail": "chosen here (the paper gives none): half-way to the sag",
        "failed_unit": "paper, Section V-E-1: the first PV system",
        "t_sag": "paper, Section V-E-2: 8 s",
        "V_sag": "paper, Section V-E-2: 800 V -> 640 V (20 %)",
    }

    def __post_init__(self):
        for name in ("t_fail", "t_sag"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v == v and v >= 0):
                raise ParameterError(f"parameter 'Events.{name}' must be a time >= 0 s (inf for "
                                     f"none), got {v!r}")
        check("Events.V_sag", self.V_sag, low=0, low_open=True)

    def as_rows(self):
        return [("t_fail", self.t_fail, "s", self.SOURCES["t_fail"]),
                ("failed_unit", self.failed_unit, "", self.SOURCES["failed_unit"]),
                ("t_sag", self.t_sag, "s", self.SOURCES["t_sag"]),
                ("V_sag", self.V_sag, "V", self.SOURCES["V_sag"])]


NO_EVENTS = Events(t_fail=float("inf"), t_sag=float("inf"))


@dataclass(frozen=True)
class FeederExcitation:
    """Excitation of every unit's channels and of the grid source.

    ``unit[i]`` holds unit ``i``'s ``(tones, steps, shape)`` arrays in the format of
    :mod:`systems.control` (rows are :data:`systems.control.EXC_CHANNELS`; tones
    ``(C, K, 3)`` of angular frequency [rad/s], amplitude and phase [rad]; smooth
    steps ``(C, S, .)`` of time [s], amplitude (and what control's format adds);
    ``shape = [t_on, ramp, step_ramp]`` [s]). The ``Vgd``/``Vgq`` rows must stay zero: a unit's grid voltage comes out of the
    network. ``source`` holds the same three arrays for the grid source's d and q axes
    (two rows) [V].
    """

    unit: tuple
    source: tuple

    @classmethod
    def none(cls, n_units) -> "FeederExcitation":
        tones, steps, shape = control.no_excitation()
        return cls(tuple(control.no_excitation() for _ in range(n_units)),
                   (tones[:2].copy(), steps[:2].copy(), shape))

    @classmethod
    def identification(cls, microgrid: "Microgrid", t_end, base=None, seed=0) -> "FeederExcitation":
        """The single-unit chapters' identification excitation, unit by unit.

        Every unit gets :class:`pvdse_helpers.simulate.Excitation` (``base``, default
        its defaults) with its own seed, so the units' dithers are uncorrelated; its
        grid-voltage rows are moved to the grid source (drawn with one more seed),
        because a unit's terminal voltage comes out of the network: the source
        perturbation is what moves every unit's ``Vgd, Vgq`` independently of the
        units, as identification needs.

        Parameters
        ----------
        microgrid : Microgrid
        t_end : float
            Length of the run [s] (the PV-current steps are laid out up to it).
        base : pvdse_helpers.simulate.Excitation, optional
        seed : int
            Unit ``i`` uses ``seed + i``, the source ``seed + U``.
        """
        base = Excitation() if base is None else base
        units = []
        U = len(microgrid.units)
        for i, u in enumerate(microgrid.units):
            tones, steps, shape = replace(base, seed=int(seed) + i).arrays(
                u.kind, microgrid.operating_points[i], t_end)
            tones[2:4, :, 1] = 0.0
            steps[2:4, :, 1:] = 0.0
            units.append((tones, steps, shape))
        op = control.OperatingPoint(Vgd=microgrid.feeder.V_grid)
        tones, steps, shape = replace(base, seed=int(seed) + U).arrays("single_stage", op, t_end)
        source = (np.ascontiguousarray(tones[2:4]), control.no_excitation()[1][:2].copy(), shape)
        return cls(tuple(units), source)

    def packed(self):
        U = len(self.unit)
        C = len(control.EXC_CHANNELS)
        K = max(e[0].shape[1] for e in self.unit)
        S = max(e[1].shape[1] for e in self.unit)
        D = np.asarray(self.unit[0][1]).shape[2]
        ET, ES, EH = np.zeros((U, C, K, 3)), np.zeros((U, C, S, D)), np.zeros((U, 3))
        ES[..., 0] = np.inf            # padding: steps that never come (times stay sorted)
        for i, (tn, st, sh) in enumerate(self.unit):
            tn, st = np.asarray(tn, float), np.asarray(st, float)
            if np.any(tn[2:4, :, 1] != 0) or np.any(st[2:4, :, 1] != 0):
                raise ValueError(f"excitation of unit {i + 1}: the Vgd/Vgq rows must be zero "
                                 "(a unit's grid voltage comes out of the network; excite the source)")
            ET[i, :, :tn.shape[1]] = tn
            ES[i, :, :st.shape[1]] = st
            EH[i] = sh
        st, ss, sh = (np.ascontiguousarray(np.asarray(a, float)) for a in self.source)
        return ET, ES, EH, st, ss, sh


class Microgrid:
    """Seven PV units (or any feeder's units) with their controllers on one network.

    Parameters
    ----------
    feeder : Feeder, optional
        Default: :func:`load_feeder`.
    params : PVParams or sequence of PVParams, optional
        Each unit's plant parameters (default: the paper's, for all).
    operating_points : sequence of OperatingPoint, optional
        Each unit's references (default: ``OperatingPoint.default(kind)``; its grid
        voltage is replaced by the network's).
    controllers : sequence of Controller, optional
    """

    def __init__(self, feeder=None, params=None, operating_points=None, controllers=None):
        self.feeder = load_feeder() if feeder is None else feeder
        U = len(self.feeder.units)
        self.params = per_unit_params(params, U)
        kinds = [u.kind for u in self.feeder.units]
        self.operating_points = tuple(control.OperatingPoint.default(k) for k in kinds) \
            if operating_points is None else tuple(operating_points)
        self.controllers = tuple(control.Controller.default(k) for k in kinds) \
            if controllers is None else tuple(controllers)
        if len(self.operating_points) != U or len(self.controllers) != U:
            raise ValueError(f"operating_points and controllers need one entry per unit ({U})")
        self.sid = np.array([control.SYSTEM_IDS[k] for k in kinds], dtype=np.int64)
        self.nx = np.where(self.sid == 0, 7, 8)
        self.nz = np.array([len(control.CONTROLLER_STATES[k]) for k in kinds]) + self.nx
        self.nu = np.where(self.sid == 0, 6, 7)
        self._P = np.array([control.pack_params(p) for p in self.params])
        self._R = np.array([op.packed() for op in self.operating_points])
        self._G = np.array([c.packed() for c in self.controllers])

    @property
    def units(self):
        return self.feeder.units

    def network(self, connected=None) -> Network:
        return Network.build(self.feeder, self.params, connected)

    def steady_state(self, V_grid=None, connected=None, tol=1e-10, max_iter=50):
        """The coupled equilibrium: every unit's closed loop at its own terminal voltage.

        Each unit's equilibrium is :func:`systems.control.steady_state` at a given
        terminal voltage; the terminal voltages follow from the units' ``Vo, Io``
        through the network. The fixed point is found by iterating the two, which
        converges quickly because the feeder's impedances are small against the units'
        own ``Lg``.

        A unit whose breaker is open (``connected`` False) has no controller equilibrium
        (its terminal is its own capacitor, see ``_tripped_inputs``) and plays no part in
        the network, so it is left out of the iteration and its row stays zero; the
        connected units' rows and the bus voltages they give are the new steady state.

        Returns
        -------
        Z : ndarray, shape (U, NZ)
            Padded closed-loop states (plant then controller integrators) of every unit.
        """
        vs = np.array([self.feeder.V_grid if V_grid is None else V_grid, 0.0])
        net = self.network(connected)
        Vt = np.tile(vs, (len(self.units), 1))
        Z = np.zeros((len(self.units), NZ))
        on = net.connected
        for it in range(max_iter):
            for i, u in enumerate(self.units):
                if not on[i]:
                    continue
                op = self.operating_points[i].with_(Vgd=float(Vt[i, 0]), Vgq=float(Vt[i, 1]))
                ss = control.steady_state(u.kind, self.params[i], op, self.controllers[i])
                Z[i, :len(ss.z)] = ss.z
            Vt_new = net.terminal_voltages(vs, Z[:, 4:6], Z[:, 2:4])
            change = np.max(np.abs(Vt_new - Vt)[on])
            if change < tol:
                return Z
            Vt = Vt_new
        raise RuntimeError(f"microgrid steady state: the network iteration did not converge "
                           f"in {max_iter} iterations (last change {change:.3g} V)")

    def rhs(self, Z, t=0.0, V_grid=None, connected=None, tripped=None, excitation=None):
        """``dZ/dt`` of the coupled closed loop, ``(U, NZ)`` (for checks and tests)."""
        U = len(self.units)
        net = self.network(connected)
        ET, ES, EH, st, ss, sh = (excitation or FeederExcitation.none(U)).packed()
        trip = np.zeros(U, bool) if tripped is None else np.asarray(tripped, bool)
        dZ = np.zeros((U, NZ))
        vs0 = np.array([self.feeder.V_grid if V_grid is None else V_grid, 0.0])
        _coupled_rhs(np.ascontiguousarray(Z, float), float(t), self.sid, self.nz, self._P,
                     self._R.copy(), self._G, ET, ES, EH, trip, vs0, st, ss, sh,
                     net.hs, net.Hvo, net.Hio, np.empty((U, 2)), np.zeros((U, NU)), dZ)
        return dZ

    def simulate(self, t_end, dt=1e-4, events: Events = Events(), excitation=None, Z0=None,
                 process_noise=0.0, seed=0, progress=True, chunk=2000) -> MicrogridRun:
        """Integrate the coupled microgrid with fixed-step RK4 through the events.

        Parameters
        ----------
        t_end : float
            Horizon [s], > 0; samples at ``0, dt, ..., t_end``.
        dt : float
            Step [s]; the paper's 1e-4 s.
        events : Events
            Equipment failure and grid sag (``NO_EVENTS`` for none).
        excitation : FeederExcitation, optional
            Sines on the units' inputs and on the source (none by default).
        Z0 : ndarray (U, NZ), optional
            Initial closed-loop states; default the coupled steady state.
        process_noise : float
            Variance [A^2, V^2] per step of the Gaussian noise added to every plant
            state after each step (0: none).
        seed : int or numpy.random.Generator
            For the process noise.
        progress : bool
            Show a tqdm bar.
        """
        t_end = check("t_end", t_end, low=0, low_open=True)
        dt = check("dt", dt, low=0, high=1e-3, low_open=True)
        process_noise = check("process_noise", process_noise, low=0)
        fail = self.feeder.unit_index(events.failed_unit)
        U = len(self.units)
        N = int(round(t_end / dt)) + 1
        rng = np.random.default_rng(seed)
        ET, ES, EH, st, ss, sh = (excitation or FeederExcitation.none(U)).packed()
        Z = (self.steady_state() if Z0 is None else np.array(Z0, float)).copy()
        if Z.shape != (U, NZ):
            raise ValueError(f"Z0 must have shape {(U, NZ)}, got {Z.shape}")
        # event steps: the event acts on the state of that sample and on every step after it
        k_fail = int(round(events.t_fail / dt)) if np.isfinite(events.t_fail) else N + 1
        k_sag = int(round(events.t_sag / dt)) if np.isfinite(events.t_sag) else N + 1
        Zlog = np.empty((N, U, NZ))
        Ulog = np.zeros((N, U, NU))
        Vb = np.empty((N, len(self.feeder.buses), 2))
        Vs = np.empty((N, 2))
        con_log = np.ones((N, U), bool)
        R = self._R.copy()
        tic = time.perf_counter()
        bar = tqdm(total=N, desc="microgrid", unit="step", disable=not progress, mininterval=0.5)
        k = 0
        while k < N:
            tripped = np.zeros(U, bool)
            if k >= k_fail:
                tripped[fail] = True
            if k == k_fail:                 # the breaker interrupts the current; DC switch opens
                Z[fail, 2:4] = 0.0
                if self.sid[fail] == 1:
                    Z[fail, 7] = 0.0
            net = self.network(~tripped)
            vs0 = np.array([events.V_sag if k >= k_sag else self.feeder.V_grid, 0.0])
            nxt = min([N] + [e for e in (k_fail, k_sag) if e > k])
            while k < nxt:
                n = min(chunk, nxt - k)
                if process_noise > 0:
                    W = rng.normal(0.0, np.sqrt(process_noise), (n, U, NZ))
                    W[:, :, 8:] = 0.0
                    W[:, self.sid == 0, 7] = 0.0
                else:
                    W = np.zeros((n, U, NZ))
                last = k + n == N       # the last sample is logged but not stepped
                steps = n - 1 if last else n
                if steps:
                    _rk4_chunk(Z, k, steps, dt, self.sid, self.nz, self._P, R, self._G, ET, ES,
                               EH, tripped, vs0, st, ss, sh, net.hs, net.Hvo, net.Hio, net.gs,
                               net.Gvo, net.Gio, W, Zlog[k:k + steps], Ulog[k:k + steps],
                               Vb[k:k + steps], Vs[k:k + steps])
                if last:
                    Zlog[N - 1] = Z
                    _log_sample(Z, (N - 1) * dt, self.sid, self.nz, self._P, R, self._G, ET, ES,
                                EH, tripped, vs0, st, ss, sh, net.hs, net.Hvo, net.Hio, net.gs,
                                net.Gvo, net.Gio, np.empty((U, 2)), Ulog[N - 1], Vb[N - 1], Vs[N - 1])
                con_log[k:k + n] = ~tripped
                if not np.all(np.isfinite(Z)):
                    bad = int(np.argwhere(~np.isfinite(Z))[0, 0])
                    bar.close()
                    raise FloatingPointError(f"microgrid simulation diverged before t = "
                                             f"{(k + n) * dt:.4f} s (unit {self.units[bad].name})")
                k += n
                bar.update(n)
        bar.close()
        seconds = time.perf_counter() - tic
        t = np.arange(N) * dt
        xs = tuple(np.ascontiguousarray(Zlog[:, i, :self.nx[i]]) for i in range(U))
        cs = tuple(np.ascontiguousarray(Zlog[:, i, self.nx[i]:self.nz[i]]) for i in range(U))
        us = tuple(np.ascontiguousarray(Ulog[:, i, :self.nu[i]]) for i in range(U))
        return MicrogridRun(self.feeder, events, t, xs, us, cs, Vb, Vs, con_log, seconds)


def only(events: Events, which) -> Events:
    """The events with only ``"failure"`` or ``"sag"`` kept (the paper's two case studies)."""
    if which == "failure":
        return replace(events, t_sag=float("inf"))
    if which == "sag":
        return replace(events, t_fail=float("inf"))
    raise ValueError(f"which must be 'failure' or 'sag', got {which!r}")
