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
