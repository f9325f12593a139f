"""The coupled microgrid: every unit's closed loop on one network, integrated in one loop.

Here: :class:`Microgrid`, whose :meth:`Microgrid.simulate` returns a
:class:`~pvdse_helpers.microgrid.result.MicrogridRun`. Its compiled kernels are in
:mod:`.kernels`, the scenario's :class:`~.events.Events` in :mod:`.events`, the excitation
(:class:`~.excitation.FeederExcitation`) in :mod:`.excitation`.
"""
from __future__ import annotations

import time

import numpy as np
from tqdm.auto import tqdm

from ..knobs import catalogue as C
from ..systems import control
from ..validation import check
from .events import Events
from .excitation import FeederExcitation
from .feeder import load_feeder, per_unit_params
from .kernels import NU, NZ, _coupled_rhs, _log_sample, _rk4_chunk
from .network import Network
from .result import MicrogridRun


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
            Step [s], in the range of the knob ``dt``; the paper's 1e-4 s.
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
        dt = C.DT.check(dt)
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
