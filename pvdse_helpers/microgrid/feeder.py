"""The feeder of the seven-unit microgrid, as data: buses, branches, units.

The paper's topology figure is missing from its source, so the feeder is data
(``data/microgrid_feeder.yaml``, read by :func:`load_feeder`): a radial low-voltage
feeder, R-L branches between buses, the grid behind its own R-L impedance at 800 V.
:class:`Feeder` validates the topology (radial, every bus reaching the grid, every unit
on a known bus) and gives the matrices that :mod:`pvdse_helpers.microgrid.network`
solves.

Examples
--------
>>> feeder = load_feeder()
>>> [u.name for u in feeder.units][:3], len(feeder.buses)
(['PV1', 'PV2', 'PV3'], 5)
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from ..knobs.catalogue import SYSTEM_NAMES
from ..systems import PVParams

FEEDER_FILE = Path(__file__).resolve().parents[2] / "data" / "microgrid_feeder.yaml"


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
            if u.kind not in SYSTEM_NAMES:
                raise ValueError(f"feeder unit {u.name!r}: kind must be one of {list(SYSTEM_NAMES)}, "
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


def per_unit_params(params, n_units) -> tuple:
    """One :class:`~pvdse_helpers.systems.PVParams` per unit.

    Parameters
    ----------
    params : None, PVParams or sequence of PVParams
        ``None``: the paper's parameters for every unit; one ``PVParams``: shared by all.
    n_units : int
    """
    if params is None:
        params = PVParams()
    if isinstance(params, PVParams):
        return (params,) * n_units
    params = tuple(params)
    if len(params) != n_units or not all(isinstance(p, PVParams) for p in params):
        raise ValueError(f"params must be one PVParams or one per unit ({n_units})")
    return params
