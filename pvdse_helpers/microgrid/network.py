"""The network algebra of a radial feeder: terminal and bus voltages as linear maps.

The network solution
--------------------
Each unit connects to its bus through its own grid-side filter (``Rg``, ``Lg``), whose
current ``Io`` is already one of the unit's states. The buses carry no capacitance and
the feeder is radial, so every branch current is a sum of unit currents: the branch
above bus ``m`` carries ``i_m = sum of Io over the units below m`` (``i = T Io``) and
adds no state. The bus voltages are then algebraic: along the path from bus ``k`` to the
grid source,

    v_k = v_s + sum_m P[k, m] (R_m i_m + L_m (di_m/dt + j w i_m)),

and each unit's current obeys its plant equation
``Lg (dIo/dt + j w Io) = Vo - v_bus - Rg Io``. Substituting ``di/dt = T dIo/dt``, the
rotation terms cancel and what is left is one linear system in the bus voltages with
constant real coefficients (the same for the d and q axes):

    (I + P Lb T Lg^-1 E^T) v = 1 v_s + P Rb T Io + P Lb T Lg^-1 (Vo - Rg Io),

with ``P`` the bus-to-root path matrix, ``E`` the bus-unit incidence and ``T = P^T E``.
The matrix is inverted once per connection status (it is ``I`` plus a product of two
positive semi-definite matrices, hence invertible), which gives every terminal voltage
as a constant linear map of ``(v_s, Vo, Io)``: :class:`Network`. This is exact for
inductive branches without bus capacitance; it needs neither small time steps nor
extra states.

A disconnected unit (its breaker open) carries ``Io = 0``; the voltage at its own
terminal is then ``Vo`` (no current through ``Lg``), which is what its local sensor
reads and what its plant equation needs to keep ``Io`` at zero.

Examples
--------
>>> import numpy as np
>>> from pvdse_helpers.microgrid.feeder import load_feeder
>>> net = Network.build(load_feeder())
>>> bool(np.all(net.gs > 0.5))
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .feeder import Feeder, per_unit_params


@dataclass(frozen=True)
class Network:
    """The solved network for one connection status: terminal and bus voltages as linear maps.

    ``Vt = hs * v_s + Hvo @ Vo + Hio @ Io`` and ``Vbus = gs * v_s + Gvo @ Vo + Gio @ Io``,
    applied to the d and q columns alike (arrays of shape ``(U, 2)``; ``v_s`` the grid
    source, shape ``(2,)``). Build it with :meth:`build`.

    Attributes
    ----------
    connected : ndarray of bool, shape (U,)
    Rg, Lg : ndarray, shape (U,)
        Each unit's connection resistance [ohm] and inductance [H].
    gs, Gvo, Gio : bus-voltage map, shapes (B,), (B, U), (B, U)
    hs, Hvo, Hio : terminal-voltage map, shapes (U,), (U, U), (U, U)
    T : ndarray, shape (B, U)
        Branch currents ``i = T @ Io`` (the branch above each bus, toward the grid).
    """

    feeder: Feeder
    connected: np.ndarray
    Rg: np.ndarray
    Lg: np.ndarray
    gs: np.ndarray
    Gvo: np.ndarray
    Gio: np.ndarray
    hs: np.ndarray
    Hvo: np.ndarray
    Hio: np.ndarray
    T: np.ndarray

    @classmethod
    def build(cls, feeder: Feeder, params=None, connected=None) -> "Network":
        """Solve the network once for a connection status.

        Parameters
        ----------
        feeder : Feeder
        params : PVParams or sequence of PVParams, optional
            Each unit's plant parameters (its ``Rg``, ``Lg`` are the connection).
        connected : sequence of bool, optional
            Breaker status of each unit (default: all closed).
        """
        U = len(feeder.units)
        params = per_unit_params(params, U)
        con = np.ones(U, bool) if connected is None else np.asarray(connected, bool).copy()
        if con.shape != (U,):
            raise ValueError(f"connected must have one entry per unit ({U}), got shape {con.shape}")
        Rg = np.array([p.Rg for p in params])
        Lg = np.array([p.Lg for p in params])
        P = feeder.path_matrix()
        E = feeder.incidence() * con[None, :]       # an open breaker removes the unit
        T = P.T @ E
        Rb, Lb = np.diag(feeder.branch_R()), np.diag(feeder.branch_L())
        Lgi = np.diag(1.0 / Lg)
        B = len(feeder.buses)
        K = np.eye(B) + P @ Lb @ T @ Lgi @ E.T
        Kinv = np.linalg.inv(K)
        gs = Kinv @ np.ones(B)
        Gvo = Kinv @ P @ Lb @ T @ Lgi
        Gio = Kinv @ (P @ Rb @ T - P @ Lb @ T @ Lgi @ np.diag(Rg))
        # terminal voltage: the bus voltage if connected, the unit's own Vo if not
        hs = E.T @ gs
        Hvo = E.T @ Gvo + np.diag((~con).astype(float))
        Hio = E.T @ Gio
        arrs = [con, Rg, Lg, gs, Gvo, Gio, hs, Hvo, Hio, T]
        for a in arrs:
            a.setflags(write=False)
        return cls(feeder, *arrs)

    def bus_voltages(self, vs, Vo, Io) -> np.ndarray:
        """Bus voltages ``(..., B, 2)`` from the source ``(..., 2)`` and unit ``Vo, Io`` ``(..., U, 2)``."""
        vs, Vo, Io = (np.asarray(a, float) for a in (vs, Vo, Io))
        return self.gs[:, None] * vs[..., None, :] + self.Gvo @ Vo + self.Gio @ Io

    def terminal_voltages(self, vs, Vo, Io) -> np.ndarray:
        """Each unit's terminal voltage, its plant input ``(Vgd, Vgq)``, shape ``(..., U, 2)``."""
        vs, Vo, Io = (np.asarray(a, float) for a in (vs, Vo, Io))
        return self.hs[:, None] * vs[..., None, :] + self.Hvo @ Vo + self.Hio @ Io

    def branch_currents(self, Io) -> np.ndarray:
        """Current of the branch above each bus, toward the grid, ``(..., B, 2)``."""
        return self.T @ (np.asarray(Io, float) * self.connected[:, None])

    def power_balance(self, vs, Vo, Io, w=377.0) -> dict:
        """Instantaneous power balance of the network [W] (3/2 factor of dq amplitudes).

        Returns the units' injection into their buses, the power delivered to the grid
        source, the resistive losses of the branches and the rate of change of the
        branches' magnetic energy. Tellegen's theorem makes
        ``injected = to_grid + losses + stored_rate`` hold for any currents, provided the
        bus voltages satisfy every branch equation and Kirchhoff's current law: it
        checks the network solution.
        """
        vs, Vo, Io = (np.asarray(a, float) for a in (vs, Vo, Io))
        Io = Io * self.connected[:, None]
        Vt = self.terminal_voltages(vs, Vo, Io)
        Vb = self.bus_voltages(vs, Vo, Io)
        ib = self.branch_currents(Io)
        # dIo/dt + j w Io from each unit's Lg equation; the branch derivative follows (i = T Io)
        dIo_rot = (Vo - Vt - self.Rg[:, None] * Io) / self.Lg[:, None] * self.connected[:, None]
        dib_rot = self.T @ dIo_rot
        R, L = self.feeder.branch_R(), self.feeder.branch_L()
        head = [k for k, b in enumerate(self.feeder.buses) if b.parent == "grid"]
        injected = 1.5 * np.sum(Vt * Io, axis=(-1, -2))
        to_grid = 1.5 * np.sum(vs[..., None, :] * ib[..., head, :], axis=(-1, -2))
        losses = 1.5 * np.sum(R[:, None] * ib ** 2, axis=(-1, -2))
        # d/dt of (3/4) L |i|^2; the rotation part of dib_rot is orthogonal to i and adds nothing
        stored = 1.5 * np.sum(L[:, None] * ib * dib_rot, axis=(-1, -2))
        return {"injected": injected, "to_grid": to_grid, "losses": losses,
                "stored_rate": stored, "bus_voltages": Vb}
