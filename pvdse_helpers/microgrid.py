"""The seven-unit PV microgrid of the paper's Section V-E: network, scenario, local DSE.

The paper's topology figure is missing from its source, so the feeder is data
(``data/microgrid_feeder.yaml``, read by :func:`load_feeder`): a radial low-voltage
feeder, R-L branches between buses, the grid behind its own R-L impedance at 800 V.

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
>>> feeder = load_feeder()
>>> [u.name for u in feeder.units][:3], len(feeder.buses)
(['PV1', 'PV2', 'PV3'], 5)
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .systems import PVParams

FEEDER_FILE = Path(__file__).resolve().parent.parent / "data" / "microgrid_feeder.yaml"
KINDS = ("single_stage", "two_stage")


# ----------------------------------------------------------------------------- topology
@dataclass(frozen=True)
class Bus:
    """One bus and the branch from it to its parent (a bus, or ``"grid"``).

    Attributes
    ----------
    name : str
    parent : str
        The upstream bus, or ``"grid"`` for the feeder head.
    R : float
        Branch resistance [ohm], >= 0.
    L : float
        Branch inductance [H], >= 0.
    """

    name: str
    parent: str
    R: float
    L: float


@dataclass(frozen=True)
class UnitSpec:
    """One PV unit: its name, kind (``single_stage`` or ``two_stage``) and bus."""

    name: str
    kind: str
    bus: str


@dataclass(frozen=True)
class Feeder:
    """A radial feeder: the grid source, the buses with their upstream branches, the units.

    Attributes
    ----------
    V_grid : float
        dq amplitude of the grid source [V] (the paper's 800 V).
    buses : tuple of Bus
    units : tuple of UnitSpec
    provenance : str
        Where the values come from.
    """

    V_grid: float
    buses: tuple
    units: tuple
    provenance: str = ""

    def __post_init__(self):
        object.__setattr__(self, "buses", tuple(self.buses))
        object.__setattr__(self, "units", tuple(self.units))
        if not (np.isfinite(self.V_grid) and self.V_grid > 0):
            raise ValueError(f"feeder grid V must be a finite voltage > 0 V, got {self.V_grid!r}")
        names = [b.name for b in self.buses]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"feeder buses must have unique names, got {names}")
        if "grid" in names:
            raise ValueError("feeder: 'grid' is reserved for the source, not a bus name")
        for b in self.buses:
            if b.parent != "grid" and b.parent not in names:
                raise ValueError(f"feeder bus {b.name!r}: parent {b.parent!r} is neither a bus "
                                 f"nor 'grid'; buses: {names}")
            for what, v in (("R", b.R), ("L", b.L)):
                if not (np.isfinite(v) and v >= 0):
                    raise ValueError(f"feeder bus {b.name!r}: branch {what} must be finite "
                                     f"and >= 0, got {v!r}")
        for b in self.buses:          # every bus must reach the grid without a cycle
            seen, cur = set(), b.name
            while cur != "grid":
                if cur in seen:
                    raise ValueError(f"feeder is not radial: bus {b.name!r} is on a cycle")
                seen.add(cur)
                cur = self.bus(cur).parent
        unames = [u.name for u in self.units]
        if len(set(unames)) != len(unames) or not unames:
            raise ValueError(f"feeder units must have unique names, got {unames}")
        for u in self.units:
            if u.kind not in KINDS:
                raise ValueError(f"feeder unit {u.name!r}: kind must be one of {list(KINDS)}, "
                                 f"got {u.kind!r}")
            if u.bus not in names:
                raise ValueError(f"feeder unit {u.name!r}: bus {u.bus!r} unknown; buses: {names}")

    # -- look-ups
    @property
    def bus_names(self) -> tuple:
        return tuple(b.name for b in self.buses)

    @property
    def unit_names(self) -> tuple:
        return tuple(u.name for u in self.units)

    def bus(self, name) -> Bus:
        for b in self.buses:
            if b.name == name:
                return b
        raise ValueError(f"unknown bus {name!r}; buses: {list(self.bus_names)}")

    def unit_index(self, name) -> int:
        try:
            return self.unit_names.index(name)
        except ValueError:
            raise ValueError(f"unknown unit {name!r}; units: {list(self.unit_names)}") from None

    def path_to_grid(self, name) -> list:
        """Bus names from ``name`` up to the feeder head (both included)."""
        out, cur = [], name
        while cur != "grid":
            out.append(cur)
            cur = self.bus(cur).parent
        return out

    # -- matrices
    def path_matrix(self) -> np.ndarray:
        """``P[k, m] = 1`` if the branch above bus ``m`` lies on bus ``k``'s path to the grid."""
        idx = {n: i for i, n in enumerate(self.bus_names)}
        P = np.zeros((len(self.buses), len(self.buses)))
        for k, b in enumerate(self.buses):
            for m in self.path_to_grid(b.name):
                P[k, idx[m]] = 1.0
        return P

    def incidence(self) -> np.ndarray:
        """``E[k, u] = 1`` if unit ``u`` is connected at bus ``k``."""
        idx = {n: i for i, n in enumerate(self.bus_names)}
        E = np.zeros((len(self.buses), len(self.units)))
        for j, u in enumerate(self.units):
            E[idx[u.bus], j] = 1.0
        return E

    def branch_R(self) -> np.ndarray:
        return np.array([b.R for b in self.buses], dtype=float)

    def branch_L(self) -> np.ndarray:
        return np.array([b.L for b in self.buses], dtype=float)

    def with_(self, **changes) -> "Feeder":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def table(self):
        """Buses and units as two pandas DataFrames (for the chapter)."""
        import pandas as pd

        buses = pd.DataFrame([(b.name, b.parent, b.R, b.L * 1e3,
                               ", ".join(u.name for u in self.units if u.bus == b.name))
                              for b in self.buses],
                             columns=["bus", "upstream", "R [ohm]", "L [mH]", "units"])
        units = pd.DataFrame([(u.name, u.kind.replace("_", "-"), u.bus) for u in self.units],
                             columns=["unit", "kind", "bus"])
        return buses, units


def load_feeder(path=None) -> Feeder:
    """Read a feeder from YAML (default: ``data/microgrid_feeder.yaml``).

    Parameters
    ----------
    path : str or Path, optional
        A YAML file with ``grid: {V}``, ``buses: [{name, parent, R, L}]`` and
        ``units: [{name, kind, bus}]``.
    """
    import yaml

    path = Path(path) if path is not None else FEEDER_FILE
    with open(path) as fh:
        doc = yaml.safe_load(fh)
    try:
        return Feeder(
            V_grid=float(doc["grid"]["V"]),
            buses=tuple(Bus(str(b["name"]), str(b["parent"]), float(b["R"]), float(b["L"]))
                        for b in doc["buses"]),
            units=tuple(UnitSpec(str(u["name"]), str(u["kind"]), str(u["bus"]))
                        for u in doc["units"]),
            provenance=str(doc.get("provenance", "")).strip())
    except (KeyError, TypeError) as exc:
        raise ValueError(f"feeder file {path}: missing or malformed entry ({exc}); expected "
                         "grid: {V}, buses: [{name, parent, R, L}], units: [{name, kind, bus}]") from None


# ----------------------------------------------------------------------------- network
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
        params = _per_unit(params, U)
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


def _per_unit(params, U):
    if params is None:
        params = PVParams()
    if isinstance(params, PVParams):
        return (params,) * U
    params = tuple(params)
    if len(params) != U or not all(isinstance(p, PVParams) for p in params):
        raise ValueError(f"params must be one PVParams or one per unit ({U})")
    return params


# ----------------------------------------------------------------------------- simulation
# The single-unit simulator integrates one unit against a fixed grid voltage. Here the
# units are coupled: every RK4 stage needs every unit's terminal voltage from the
# network map above before any unit's derivative can be taken. The loop below does just
# that coupling and calls the inverter's own compiled closed loop
# (systems.control.closed_loop_rhs: plant plus controllers) for each unit, so that the
# plant and controller equations are the ones every other chapter uses.
from numba import njit  # noqa: E402

from .systems import control  # noqa: E402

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
def _terminal(Z, t, vs0, st, ss, sh, hs, Hvo, Hio, vt):
    """Terminal voltages (U, 2) of all units at state ``Z`` and time ``t``."""
    vsd = vs0[0] + control._exc(0, t, st, ss, sh)
    vsq = vs0[1] + control._exc(1, t, st, ss, sh)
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
def _coupled_rhs(Z, t, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                 hs, Hvo, Hio, vt, Us, dZ):
    _terminal(Z, t, vs0, st, ss, sh, hs, Hvo, Hio, vt)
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
            control.closed_loop_rhs(sid[i], Z[i, :n], t, P[i], R[i], G[i], ET[i], ES[i],
                                    EH[i], Us[i], dZ[i, :n])


@njit(cache=MG_CACHE)
def _log_sample(Z, t, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                hs, Hvo, Hio, gs, Gvo, Gio, vt, Uout, Vbout, Vsout):
    vsd, vsq = _terminal(Z, t, vs0, st, ss, sh, hs, Hvo, Hio, vt)
    U = Z.shape[0]
    for i in range(U):
        R[i, 0] = vt[i, 0]
        R[i, 1] = vt[i, 1]
        if tripped[i]:
            _tripped_inputs(sid[i], Z[i], vt[i, 0], vt[i, 1], P[i], Uout[i])
        else:
            control.closed_loop_inputs(sid[i], Z[i, :nz[i]], t, P[i], R[i], G[i], ET[i],
                                       ES[i], EH[i], Uout[i])
    _network_map(Z, vsd, vsq, gs, Gvo, Gio, Vbout)
    Vsout[0] = vsd
    Vsout[1] = vsq


@njit(cache=MG_CACHE)
def _rk4_chunk(Z, k0, nsteps, dt, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
               hs, Hvo, Hio, gs, Gvo, Gio, W, Zlog, Ulog, Vblog, Vslog):
    """Advance ``Z`` by ``nsteps`` RK4 steps from sample ``k0``, logging each sample
    *before* its step (rows ``0..nsteps-1`` of the logs); ``W`` adds process noise
    to the plant states after each step (rows of zeros for none)."""
    U = Z.shape[0]
    vt = np.empty((U, 2))
    Us = np.zeros((U, NU))
    k1 = np.zeros_like(Z)
    k2 = np.zeros_like(Z)
    k3 = np.zeros_like(Z)
    k4 = np.zeros_like(Z)
    Zs = np.empty_like(Z)
    for s in range(nsteps):
        t = (k0 + s) * dt
        for i in range(U):
            for k in range(NZ):
                Zlog[s, i, k] = Z[i, k]
        _log_sample(Z, t, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                    hs, Hvo, Hio, gs, Gvo, Gio, vt, Ulog[s], Vblog[s], Vslog[s])
        _coupled_rhs(Z, t, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                     hs, Hvo, Hio, vt, Us, k1)
        Zs[:, :] = Z + 0.5 * dt * k1
        _coupled_rhs(Zs, t + 0.5 * dt, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss,
                     sh, hs, Hvo, Hio, vt, Us, k2)
        Zs[:, :] = Z + 0.5 * dt * k2
        _coupled_rhs(Zs, t + 0.5 * dt, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss,
                     sh, hs, Hvo, Hio, vt, Us, k3)
        Zs[:, :] = Z + dt * k3
        _coupled_rhs(Zs, t + dt, sid, nz, P, R, G, ET, ES, EH, tripped, vs0, st, ss, sh,
                     hs, Hvo, Hio, vt, Us, k4)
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
                raise ValueError(f"Events.{name} must be a time >= 0 s (inf for none), got {v!r}")
        if not (isinstance(self.V_sag, (int, float)) and np.isfinite(self.V_sag) and self.V_sag > 0):
            raise ValueError(f"Events.V_sag must be a voltage > 0 V, got {self.V_sag!r}")

    def as_rows(self):
        return [("t_fail", self.t_fail, "s", self.SOURCES["t_fail"]),
                ("failed_unit", self.failed_unit, "", self.SOURCES["failed_unit"]),
                ("t_sag", self.t_sag, "s", self.SOURCES["t_sag"]),
                ("V_sag", self.V_sag, "V", self.SOURCES["V_sag"])]


NO_EVENTS = Events(t_fail=float("inf"), t_sag=float("inf"))


@dataclass(frozen=True)
class Excitation:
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
    def none(cls, n_units) -> "Excitation":
        tones, steps, shape = control.no_excitation()
        return cls(tuple(control.no_excitation() for _ in range(n_units)),
                   (tones[:2].copy(), steps[:2].copy(), shape))

    @classmethod
    def identification(cls, microgrid: "Microgrid", t_end, base=None, seed=0) -> "Excitation":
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
        base : simulate.Excitation, optional
        seed : int
            Unit ``i`` uses ``seed + i``, the source ``seed + U``.
        """
        from . import simulate as _sim

        base = _sim.Excitation() if base is None else base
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


@dataclass(frozen=True)
class MicrogridRun:
    """A simulated scenario: every unit's states and applied inputs, bus voltages.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s] at the simulation step.
    x, u, c : tuple of ndarray
        Per unit: plant states ``(N, n)``, the inputs applied ``(N, d)`` (its ``Vgd,
        Vgq`` are its terminal voltage) and controller integrator states ``(N, n_c)``.
    v_bus : ndarray, shape (N, B, 2)
        Bus voltages (d, q) [V].
    v_source : ndarray, shape (N, 2)
        Grid source voltage [V].
    connected : ndarray of bool, shape (N, U)
        Breaker status.
    """

    feeder: Feeder
    events: Events
    t: np.ndarray
    x: tuple
    u: tuple
    c: tuple
    v_bus: np.ndarray
    v_source: np.ndarray
    connected: np.ndarray
    seconds: float = 0.0

    def unit(self, name):
        """``(x, u, state_names, input_names)`` of one unit (by name or 0-based index)."""
        from .systems import get_system

        i = name if isinstance(name, (int, np.integer)) else self.feeder.unit_index(name)
        s = get_system(self.feeder.units[i].kind)
        return self.x[i], self.u[i], s.states, s.inputs

    def injected_power(self) -> np.ndarray:
        """Active power [W] each unit injects into its bus, ``(N, U)``: 1.5 (Vgd Iod + Vgq Ioq)."""
        return np.stack([1.5 * (u[:, 2] * x[:, 2] + u[:, 3] * x[:, 3])
                         for x, u in zip(self.x, self.u)], axis=1)

    def window(self, t0, t1):
        """Boolean mask of the samples with ``t0 <= t < t1``."""
        return (self.t >= t0 - 1e-12) & (self.t < t1 - 1e-12)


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
        self.params = _per_unit(params, U)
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
        ET, ES, EH, st, ss, sh = (excitation or Excitation.none(U)).packed()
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
        excitation : Excitation, optional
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
        import time

        from tqdm.auto import tqdm

        if not (np.isfinite(t_end) and t_end > 0):
            raise ValueError(f"t_end must be a time > 0 s, got {t_end!r}")
        if not (np.isfinite(dt) and 0 < dt <= 1e-3):
            raise ValueError(f"dt must be in (0, 1e-3] s, got {dt!r}")
        if not (np.isfinite(process_noise) and process_noise >= 0):
            raise ValueError(f"process_noise must be a variance >= 0, got {process_noise!r}")
        fail = self.feeder.unit_index(events.failed_unit)
        U = len(self.units)
        N = int(round(t_end / dt)) + 1
        rng = np.random.default_rng(seed)
        ET, ES, EH, st, ss, sh = (excitation or Excitation.none(U)).packed()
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


# ----------------------------------------------------------------------------- local DSE
#: the identification settings every unit shares (fields of
#: pvdse_helpers.identify.IdentificationSettings, by this module's name for them)
SHARED_SETTINGS = {"window": "window", "settle": "settle", "noise": "noise_std",
                   "gamma": "gamma", "method": "method", "savgol_window": "savgol_window",
                   "savgol_order": "savgol_order", "excitation": "excitation"}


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
    window : float
        Length of the excited identification window [s], in [0.01, 10].
    settle : float
        Excited time dropped before the window [s], in [0, 10].
    noise : float
        Standard deviation of the white sensor noise added to every state of the
        identification window [A, V], in [0, 10].
    gamma : float
        Sparsity factor of Algorithm 1, in [1, 1000]. The default 15 (Table 2), not 8:
        at gamma = 8 the relative threshold removes the ``1/L`` input terms
        (38.17 < 377/8), which would make every unit's model blind to its bus voltage,
        the very input through which the microgrid's events act.
    method : {"single", "stls"}
        Algorithm 1 as printed, or re-fitted on its support.
    libraries : dict
        Library name per kind (pvdse_helpers.identify.LIBRARIES).
    savgol_window, savgol_order : int
        Savitzky-Golay smoothing (the paper's filter) [samples], [1].
    excitation : tuple of (str, float)
        Fields of :class:`pvdse_helpers.simulate.Excitation` that differ from its
        defaults (as in ``IdentificationSettings.excitation``).
    seed : int
        Seed of the excitation and of the sensor noise, >= 0.

    Examples
    --------
    >>> from pvdse_helpers.identify import ESTIMATION_DEFAULTS
    >>> s = LocalIdentification()
    >>> (s.noise, s.gamma, s.savgol_window) == (ESTIMATION_DEFAULTS["two_stage"].noise_std,
    ...     ESTIMATION_DEFAULTS["two_stage"].gamma, ESTIMATION_DEFAULTS["two_stage"].savgol_window)
    True
    """

    window: float = None
    settle: float = None
    noise: float = None
    gamma: float = None
    method: str = None
    libraries: dict = None
    savgol_window: int = None
    savgol_order: int = None
    excitation: tuple = None
    seed: int = 0

    def __post_init__(self):
        from .identify import estimation_settings
        from .validation import check

        base = {k: estimation_settings(k) for k in KINDS}
        for name, field_ in SHARED_SETTINGS.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, _shared(base, field_))
        if self.libraries is None:
            object.__setattr__(self, "libraries", {k: s.library for k, s in base.items()})
        check("window", self.window, low=0.01, high=10)
        check("settle", self.settle, low=0, high=10)
        check("noise", self.noise, low=0, high=10)
        check("gamma", self.gamma, low=1, high=1e3)
        check("method", self.method, choices=("single", "stls"))
        check("savgol_window", self.savgol_window, low=3, high=2001, odd=True)
        check("savgol_order", self.savgol_order, low=1, high=self.savgol_window - 1, integer=True)
        check("seed", self.seed, low=0, integer=True)
        for k in KINDS:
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
        missing = [k for k in KINDS if k not in settings]
        if missing:
            raise ValueError(f"settings must hold one IdentificationSettings per kind; missing {missing}")
        shared = {name: _shared(settings, f) for name, f in SHARED_SETTINGS.items()}
        return cls(**shared, libraries={k: settings[k].library for k in KINDS}, seed=seed)

    def excitation_base(self):
        """The :class:`pvdse_helpers.simulate.Excitation` every unit's dither starts from."""
        from .simulate import Excitation

        return Excitation(**dict(self.excitation), seed=int(self.seed))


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
        import pandas as pd

        from .identify import compare_models
        from .systems import get_system

        rows = []
        feeder = self.run.feeder
        for i, name in enumerate(self.names):
            kind = feeder.units[i].kind
            p = PVParams() if params is None else _per_unit(params, len(self.names))[i]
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


def identify_units(microgrid: "Microgrid", settings: LocalIdentification = None,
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
    import warnings

    from tqdm.auto import tqdm

    from .identify import identify

    settings = LocalIdentification() if settings is None else settings
    t_end = settings.settle + settings.window
    base = settings.excitation_base() if excitation_base is None else excitation_base
    exc = Excitation.identification(microgrid, t_end, base=base, seed=settings.seed)
    run = microgrid.simulate(t_end, dt=dt, events=NO_EVENTS, excitation=exc, progress=False)
    w = run.window(settings.settle, t_end + dt)
    rng = np.random.default_rng(settings.seed + 1000)
    out, Q = {}, {}
    names = microgrid.feeder.unit_names
    for i in tqdm(range(len(names)), desc="identify units", disable=not progress):
        x, u, sn, inn = run.unit(i)
        xw = x[w] + (rng.normal(0.0, settings.noise, x[w].shape) if settings.noise > 0 else 0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)    # w0 never varies: expected
            im = identify(xw, u[w], dt, sn, inn, library=settings.libraries[microgrid.units[i].kind],
                          gamma=settings.gamma, method=settings.method,
                          savgol_window=settings.savgol_window, savgol_order=settings.savgol_order)
        out[names[i]] = im
        Q[names[i]] = euler_residual_cov(im.model, im.x, im.u, dt)
    return LocalModels(names, out, Q, run, settings)


@dataclass(frozen=True)
class LocalFilter:
    """Settings of every unit's local filter (the single-unit chapters' UKF).

    Attributes
    ----------
    R : float
        Measurement-noise variance of ``Vod, Voq, Vdc`` [V^2]; the paper's 1e-2.
    Q : str or float
        ``"identified"``: each unit's one-step prediction-error covariance of its
        identified Euler model, measured on its identification window (chosen here:
        the paper gives the filter's Q nowhere, and this one comes from the same local
        data as the model); or a number (``Q * I``).
    P0 : float
        Initial covariance ``P0 * I`` [A^2, V^2]; the initial estimate is drawn from
        ``N(x_true(0), P0 I)`` so that the NEES starts consistent. 1 chosen here.
    pmu : bool
        Measurements at the PMU rate (0.01 s) linearly interpolated to the step (the
        paper's Section V-A), instead of every step.
    seed : int
        Seed of the measurement noise and of the initial estimates.
    engine : str
        ``"numba"`` or ``"filterpy"`` (pvdse_helpers.estimate).
    """

    R: float = 1e-2
    Q: object = "identified"
    P0: float = 1.0
    pmu: bool = False
    seed: int = 0
    engine: str = "numba"

    def __post_init__(self):
        from .validation import check, check_bool

        check("R", self.R, low=0, low_open=True)
        if not (isinstance(self.Q, str) and self.Q == "identified"):
            check("Q", self.Q, low=0)
        check("P0", self.P0, low=0, low_open=True)
        check_bool("pmu", self.pmu)
        check("seed", self.seed, low=0, integer=True)
        check("engine", self.engine, choices=("numba", "filterpy"))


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
    from types import SimpleNamespace

    from tqdm.auto import tqdm

    from .estimate import UKFSettings, run_ukf
    from .simulate import measure, pmu_resample

    names = list(run.feeder.unit_names) if units is None else list(units)
    dt = float(run.t[1] - run.t[0])
    if settings.engine == "numba":
        import warnings

        from .estimate import FilterHealthWarning

        with warnings.catch_warnings():    # the verdicts stay on the results (.health)
            warnings.simplefilter("ignore", FilterHealthWarning)
            return _estimate_units_batched(run, models, settings, names, dt)
    out = {}
    for j, name in enumerate(tqdm(names, desc="local filters", disable=not progress)):
        i = run.feeder.unit_index(name)
        x, u, sn, inn = run.unit(i)
        res = SimpleNamespace(t=run.t, x=x, state_names=sn, system=run.feeder.units[i].kind)
        y = measure(res, ("Vod", "Voq", "Vdc"), R=settings.R, seed=settings.seed + 7 * i + 1)
        if settings.pmu:
            y = pmu_resample(run.t, y, period=0.01)
        rng = np.random.default_rng(settings.seed + 7 * i + 2)
        x0 = x[0] + rng.normal(0.0, np.sqrt(settings.P0), x.shape[1])
        Q = models.Q[name] if isinstance(settings.Q, str) else float(settings.Q)
        ukf = UKFSettings(dt=dt, measured=("Vod", "Voq", "Vdc"), R=settings.R, Q=Q)
        P0 = settings.P0 * np.eye(len(sn))
        trip = np.flatnonzero(~run.connected[:, i])
        if len(trip) == 0 or trip[0] == 0:
            out[name] = run_ukf(models.model(name), run.t, u, y, x0, P0, ukf,
                                engine=settings.engine, x_true=x, progress=False)
            continue
        # The unit's own breaker opening is a known event (the paper's Assumption 1:
        # changes are discernible and measured). No continuous model predicts the jump of
        # the interrupted currents, so the filter restarts at the trip from its estimate
        # with those currents set to zero, the value an open breaker (and an open PV
        # switch) imposes, and keeps its covariance.
        k = int(trip[0])
        a = run_ukf(models.model(name), run.t[:k + 1], u[:k + 1], y[:k + 1], x0, P0, ukf,
                    engine=settings.engine, x_true=x[:k + 1], progress=False)
        xk = a.x[k].copy()
        cut = [sn.index("Iod"), sn.index("Ioq")] + ([sn.index("Ipv")] if "Ipv" in sn else [])
        xk[cut] = 0.0
        Pk = np.diag(a.P_diag[k]).copy()
        b = run_ukf(models.model(name), run.t[k:], u[k:], y[k:], xk, Pk, ukf,
                    engine=settings.engine, x_true=x[k:], progress=False)
        out[name] = _join(a, b, k)
    return out


def _estimate_units_batched(run, models, settings, names, dt):
    """:func:`estimate_units` with the compiled engine: the units of one kind in one
    :func:`pvdse_helpers.estimate.run_ukf_batch` call (parallel over the units), then the
    tripped units' restarts in a second call; the same filters, inputs and restart rule
    as the one-unit-at-a-time loop (equal to it to rounding)."""
    from types import SimpleNamespace

    from .estimate import UKFSettings, health_of, run_ukf_batch
    from .simulate import measure, pmu_resample

    N = len(run.t)
    units = {}
    for name in names:
        i = run.feeder.unit_index(name)
        x, u, sn, inn = run.unit(i)
        res = SimpleNamespace(t=run.t, x=x, state_names=sn, system=run.feeder.units[i].kind)
        y = measure(res, ("Vod", "Voq", "Vdc"), R=settings.R, seed=settings.seed + 7 * i + 1)
        if settings.pmu:
            y = pmu_resample(run.t, y, period=0.01)
        rng = np.random.default_rng(settings.seed + 7 * i + 2)
        x0 = x[0] + rng.normal(0.0, np.sqrt(settings.P0), x.shape[1])
        Q = models.Q[name] if isinstance(settings.Q, str) else float(settings.Q)
        trip = np.flatnonzero(~run.connected[:, i])
        k = int(trip[0]) if len(trip) and trip[0] > 0 else None
        units[name] = dict(x=x, u=u, y=y, x0=x0, sn=sn, k=k, model=models.model(name),
                           ukf=UKFSettings(dt=dt, measured=("Vod", "Voq", "Vdc"), R=settings.R, Q=Q))
    out = {}
    for sn in dict.fromkeys(d["sn"] for d in units.values()):     # one batch per kind of unit
        group = [n for n in names if units[n]["sn"] == sn]
        g = [units[n] for n in group]
        P0 = settings.P0 * np.eye(len(sn))
        first = run_ukf_batch([d["model"] for d in g], run.t, np.stack([d["u"] for d in g]),
                              np.stack([d["y"] for d in g]), np.stack([d["x0"] for d in g]), P0,
                              [d["ukf"] for d in g], x_true=np.stack([d["x"] for d in g]),
                              spans=[(0, N) if d["k"] is None else (0, d["k"] + 1) for d in g],
                              progress=False)
        tripped = [j for j, d in enumerate(g) if d["k"] is not None]
        for j, d in enumerate(g):
            if d["k"] is None:
                out[group[j]] = first[j]
        if not tripped:
            continue
        # the breaker's opening restarts the filter (see estimate_units): currents set to zero
        x0s, P0s = [], []
        for j in tripped:
            d, a = g[j], first[j]
            xk = a.x[d["k"]].copy()
            cut = [sn.index("Iod"), sn.index("Ioq")] + ([sn.index("Ipv")] if "Ipv" in sn else [])
            xk[cut] = 0.0
            x0s.append(xk)
            P0s.append(np.diag(a.P_diag[d["k"]]))
        second = run_ukf_batch([g[j]["model"] for j in tripped], run.t,
                               np.stack([g[j]["u"] for j in tripped]), np.stack([g[j]["y"] for j in tripped]),
                               np.stack(x0s), np.stack(P0s), [g[j]["ukf"] for j in tripped],
                               x_true=np.stack([g[j]["x"] for j in tripped]),
                               spans=[(g[j]["k"], N) for j in tripped], progress=False)
        for j, b in zip(tripped, second):
            out[group[j]] = _join(first[j], b, g[j]["k"])
            out[group[j]].health = health_of(out[group[j]])    # of the joined record
    return {name: out[name] for name in names}


def _join(a, b, k):
    """Two filter runs, the second starting at sample ``k`` of the first, as one result."""
    from dataclasses import replace as _replace

    return _replace(
        a, t=np.concatenate([a.t[:k], b.t]), x=np.concatenate([a.x[:k], b.x]),
        P_diag=np.concatenate([a.P_diag[:k], b.P_diag]),
        innovation=np.concatenate([a.innovation, b.innovation]),
        S=np.concatenate([a.S, b.S]), nis=np.concatenate([a.nis, b.nis]),
        nees=np.concatenate([a.nees[:k], b.nees]), P=None,
        jitter_count=a.jitter_count + b.jitter_count,
        switch_steps=list(a.switch_steps) + [k + s for s in b.switch_steps],
        elapsed_s=a.elapsed_s + b.elapsed_s)


# ----------------------------------------------------------------------------- analysis
CURRENTS = ("I1d", "I1q", "Iod", "Ioq", "Ipv")


def only(events: Events, which) -> Events:
    """The events with only ``"failure"`` or ``"sag"`` kept (the paper's two case studies)."""
    if which == "failure":
        return replace(events, t_sag=float("inf"))
    if which == "sag":
        return replace(events, t_fail=float("inf"))
    raise ValueError(f"which must be 'failure' or 'sag', got {which!r}")


def _current_idx(state_names):
    return [state_names.index(s) for s in CURRENTS if s in state_names]


def error_table(run: MicrogridRun, estimates: dict, t_event, burn=0.1, min_current=1.0, skip=0.0):
    """Every unit's normalised error before and after an event.

    Two named definitions (pvdse_helpers.metrics): ``mean_relative_norm`` of the whole
    state vector (dominated by the voltages, ~1500 V on the DC link) and of the current
    states alone (``currents``: I1d, I1q, Iod, Ioq and, two-stage, Ipv), which is what the
    paper's figures show. Windows: ``[burn, t_event)`` and ``[t_event, t_end]``. The
    current error is NaN (undefined) where the unit's mean current norm is below
    ``min_current`` [A], i.e. after its own trip. ``skip`` [s] leaves the first part of
    the after-window out (the transient right after the event, e.g.
    :func:`settling_time`); it is then shown on its own, as the largest per-step
    relative error of the currents over ``[t_event, t_event + skip)``, at the steps
    whose current norm is at least ``min_current`` (``("transient", "currents, peak")``).
    """
    import pandas as pd

    from .metrics import mean_relative_norm

    rows = []
    t_end = run.t[-1] + 1e-9
    for name, est in estimates.items():
        i = run.feeder.unit_index(name)
        x, _, sn, _ = run.unit(i)
        ci = _current_idx(sn)
        row = [name, run.feeder.units[i].kind.replace("_", "-")]
        for a, b in ((burn, t_event), (t_event + skip, t_end)):
            w = run.window(a, b)
            xc = x[w][:, ci]
            # a tripped unit carries no current: a relative current error is undefined
            carries = np.mean(np.linalg.norm(xc, axis=1)) >= min_current
            row += [mean_relative_norm(x[w], est.x[w]),
                    mean_relative_norm(xc, est.x[w][:, ci]) if carries else float("nan")]
        if skip > 0:
            w = run.window(t_event, t_event + skip)
            norm = np.linalg.norm(x[w][:, ci], axis=1)
            on = norm >= min_current          # steps where a relative error is defined
            rel = np.linalg.norm(x[w][:, ci] - est.x[w][:, ci], axis=1)[on] / norm[on]
            row.append(float(np.max(rel)) if len(rel) else float("nan"))
        rows.append(row)
    cols = [("", "kind")] + [(win, d) for win in ("before", "after") for d in ("all states", "currents")]
    cols = pd.MultiIndex.from_tuples(cols + ([("transient", "currents, peak")] if skip > 0 else []))
    df = pd.DataFrame([r[1:] for r in rows], index=[r[0] for r in rows], columns=cols)
    df.index.name = "unit"
    return df


def settling_time(microgrid: "Microgrid", V_grids=None, band=0.02) -> float:
    """Settling time [s] of the slowest closed-loop mode of any unit, ``-ln(band) / |Re lambda|``.

    The events are steps; the plant has settled, up to ``band`` of the step, once its
    slowest closed-loop mode (plant plus controllers, linearised at each unit's
    operating point) has decayed to ``band``. This is the time the filters are given
    to be consistent again after an event (chapter 08): until then the states carry
    the transient whose second derivatives the Euler transition misses.

    Parameters
    ----------
    microgrid : Microgrid
    V_grids : sequence of float, optional
        Grid voltages [V] to linearise at (default: the feeder's, i.e. before any sag);
        the worst is taken.
    band : float
        Fraction of the step left, in (0, 1); 0.02 (the usual 2 % settling time).
    """
    from .validation import check

    check("band", band, low=0, high=1, low_open=True, high_open=True)
    V_grids = (microgrid.feeder.V_grid,) if V_grids is None else tuple(V_grids)
    slowest = -np.inf
    for i, u in enumerate(microgrid.units):
        op = microgrid.operating_points[i]
        for V in V_grids:
            f = check("V_grids", V, low=0, low_open=True) / microgrid.feeder.V_grid
            ev = control.closed_loop_eigenvalues(u.kind, microgrid.params[i],
                                                 op.with_(Vgd=f * op.Vgd, Vgq=f * op.Vgq),
                                                 microgrid.controllers[i])
            slowest = max(slowest, float(ev.real.max()))
    if not slowest < 0:
        raise ValueError(f"a unit's closed loop is not stable (largest real part {slowest:.3g} 1/s): "
                         "no settling time")
    return float(-np.log(band) / -slowest)


def nees_summary(run: MicrogridRun, estimates: dict, t_event, burn=0.1, avg=0.01, level=0.95,
                 t_settle=None):
    """NEES consistency of every unit's filter before and after an event.

    For a consistent filter the NEES of each step is chi-square with ``n`` degrees of
    freedom. Reported per unit: the mean NEES before the event and after it, the
    fraction of steps above the upper ``level`` bound before and after, and the
    *recovery time*: how long after the event the NEES, averaged over ``avg`` seconds,
    stays above that upper bound for the last time (0 if it never leaves it). With
    ``t_settle`` [s] (e.g. :func:`settling_time`), a column ``recovered in time`` says
    whether the recovery time is at most ``t_settle``: the filter is consistent again
    once the plant's own transient has settled.
    """
    import pandas as pd

    from .metrics import chi2_bounds

    dt = float(run.t[1] - run.t[0])
    m = max(1, int(round(avg / dt)))
    rows = []
    for name, est in estimates.items():
        n = est.x.shape[1]
        lo, hi = chi2_bounds(n, level=level)
        wb, wa = run.window(burn, t_event), run.window(t_event, run.t[-1] + dt)
        ma = np.convolve(est.nees, np.ones(m) / m, mode="same")
        over = np.flatnonzero(wa & (ma > hi))
        rec = (run.t[over[-1]] - t_event) if len(over) else 0.0
        rows.append((name, n, hi, float(np.mean(est.nees[wb])), float(np.mean(est.nees[wa])),
                     float(np.mean(est.nees[wb] > hi)), float(np.mean(est.nees[wa] > hi)),
                     float(rec)))
    df = pd.DataFrame(rows, columns=["unit", "n", "upper bound", "mean NEES before",
                                     "mean NEES after", "above bound before",
                                     "above bound after", "recovery time [s]"]).set_index("unit")
    if t_settle is not None:
        df["recovered in time"] = df["recovery time [s]"] <= float(t_settle)
    return df


def sag_seen(run: MicrogridRun):
    """Source voltage before and after its step and the step's time, from the run itself."""
    vd = run.v_source[:, 0]
    k = int(np.flatnonzero(np.abs(np.diff(vd)) > 1e-6)[0]) + 1
    return float(vd[k - 1]), float(vd[k]), float(run.t[k])


def support_vs_noise(microgrid: "Microgrid", models: LocalModels, levels, units=None, seed=0):
    """Identification outcome against the sensor noise on the identification window.

    Re-identifies the chosen units from the stored identification run with Gaussian noise
    of each standard deviation in ``levels`` [A, V] added to their states.
    """
    import warnings

    import pandas as pd

    from .identify import compare_models, identify
    from .systems import get_system

    s = models.settings
    run = models.run
    w = run.window(s.settle, s.settle + s.window + 1e-4)
    rng = np.random.default_rng(seed)
    rows = []
    for name in (units or models.names):
        i = run.feeder.unit_index(name)
        kind = run.feeder.units[i].kind
        x, u, sn, inn = run.unit(i)
        for lv in levels:
            xw = x[w] + (rng.normal(0.0, lv, x[w].shape) if lv > 0 else 0.0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                im = identify(xw, u[w], float(run.t[1] - run.t[0]), sn, inn,
                              library=s.libraries[kind], gamma=s.gamma, method=s.method,
                              savgol_window=s.savgol_window, savgol_order=s.savgol_order)
            c = compare_models(im.model, get_system(kind).true_model(microgrid.params[i])).status
            rows.append((name, kind.replace("_", "-"), lv, int((c == "match").sum()),
                         int((c != "spurious").sum()), int((c == "spurious").sum())))
    return pd.DataFrame(rows, columns=["unit", "kind", "noise std", "terms matched (2 %)",
                                       "true terms", "spurious terms"])


def plot_feeder(feeder: Feeder, ax=None):
    """Draw the feeder (grid, buses, branches, units) with matplotlib; returns the axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.6))
    children = {b.name: [c.name for c in feeder.buses if c.parent == b.name] for b in feeder.buses}
    pos, next_row = {}, [0]

    def place(name, depth, row):
        pos[name] = (depth, row)
        for j, c in enumerate(children[name]):
            if j > 0:
                next_row[0] -= 1
            place(c, depth + 1, row if j == 0 else next_row[0])

    heads = [b.name for b in feeder.buses if b.parent == "grid"]
    for h in heads:
        place(h, 1, next_row[0])
        next_row[0] -= 1
    ax.plot([0], [0], marker="s", ms=14, color="0.3")
    ax.annotate(f"grid\n{feeder.V_grid:g} V", (0, 0), xytext=(0, -26), textcoords="offset points",
                ha="center", va="top", fontsize=8)
    for b in feeder.buses:
        x1, y1 = pos[b.name]
        x0, y0 = (0, 0) if b.parent == "grid" else pos[b.parent]
        ax.plot([x0, x0, x1], [y0, y1, y1], color="0.5", lw=2, zorder=1)
        ax.annotate(f"{b.R:g} ohm\n{b.L * 1e3:g} mH", ((x0 + x1) / 2, y1), xytext=(0, 4),
                    textcoords="offset points", ha="center", va="bottom", fontsize=7, color="0.35")
        ax.plot([x1], [y1], marker="o", ms=9, color="k", zorder=3)
        ax.annotate(b.name, (x1, y1), xytext=(6, -10), textcoords="offset points", fontsize=8)
        here = [u for u in feeder.units if u.bus == b.name]
        for j, u in enumerate(here):
            ux = x1 + 0.28 * (j - (len(here) - 1) / 2)
            uy = y1 + 0.45
            ax.plot([x1, ux], [y1, uy], color="0.7", lw=1, zorder=1)
            single = u.kind == "single_stage"
            ax.plot([ux], [uy], marker="^" if single else "D", ms=11,
                    color="tab:orange" if single else "tab:blue", zorder=3)
            ax.annotate(u.name, (ux, uy), xytext=(0, 8), textcoords="offset points",
                        ha="center", fontsize=8)
    ax.plot([], [], "^", color="tab:orange", label="single-stage")
    ax.plot([], [], "D", color="tab:blue", label="two-stage")
    ax.legend(loc="lower right", fontsize=8, frameon=False)
    ax.set_axis_off()
    ax.margins(0.12, 0.25)
    return ax


def plot_estimates(run: MicrogridRun, estimates: dict, units, states, t_event=None,
                   t_range=None, axes=None):
    """Truth and local estimates of some states of some units (one row per unit)."""
    import matplotlib.pyplot as plt

    from .plots import color

    units, states = list(units), list(states)
    if axes is None:
        _, axes = plt.subplots(len(units), len(states), figsize=(3.2 * len(states), 2.4 * len(units)),
                               sharex=True, squeeze=False)
    w = np.ones(len(run.t), bool) if t_range is None else run.window(*t_range)
    for r, name in enumerate(units):
        i = run.feeder.unit_index(name)
        x, _, sn, _ = run.unit(i)
        for c, s in enumerate(states):
            ax = axes[r][c]
            j = sn.index(s)
            ax.plot(run.t[w], x[w, j], color=color("truth"), lw=1.6, label="truth")
            ax.plot(run.t[w], estimates[name].x[w, j], color=color("estimate"), lw=1.0, ls="--",
                    label="local data-driven UKF")
            if t_event is not None:
                ax.axvline(t_event, color=color("event"), lw=0.8, ls=":")
            ax.set_title(f"{name}: {s}", fontsize=9)
            if r == len(units) - 1:
                ax.set_xlabel("t [s]")
    axes[0][0].legend(fontsize=8)
    return axes


def plot_nees(run: MicrogridRun, estimates: dict, t_event=None, avg=0.01, ax=None, level=0.95):
    """Every unit's NEES averaged over ``avg`` seconds, with the upper chi-square bound."""
    import matplotlib.pyplot as plt

    from .metrics import chi2_bounds

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.2))
    dt = float(run.t[1] - run.t[0])
    m = max(1, int(round(avg / dt)))
    for name, est in estimates.items():
        ax.semilogy(run.t, np.maximum(np.convolve(est.nees, np.ones(m) / m, mode="same"), 1e-3),
                    lw=0.9, label=name)
    for n in sorted({e.x.shape[1] for e in estimates.values()}):
        ax.axhline(chi2_bounds(n, level=level)[1], color="k", lw=0.8, ls="--")
        ax.annotate(f"upper {level:.0%} bound, n = {n}", (run.t[0], chi2_bounds(n, level=level)[1]),
                    xytext=(2, 2), textcoords="offset points", fontsize=7)
    if t_event is not None:
        ax.axvline(t_event, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"NEES ({avg * 1e3:g} ms mean)")
    ax.legend(ncol=7, fontsize=7, loc="upper center")
    return ax
