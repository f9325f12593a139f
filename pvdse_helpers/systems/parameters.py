"""Electrical parameters of the PV systems, SI units, each with its source.

The paper gives no parameter table; its Table 1 (identified Xi at gamma = 8) fixes the
ratios that the single-stage model needs: R/L = 133.58 1/s and 1/L = 38.17 1/H on both
sides of the LCL filter, 1/Cf = 4000 1/F, 1/Cdc = 166.66 1/F and 3/(2 Cdc) = 250,
w0 = 377 rad/s. The values below reproduce those ratios to 0.01 %.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

SOURCE_TABLE1 = "implied by Table 1 of the paper"


@dataclass(frozen=True)
class PVParams:
    """Plant parameters of the single- and two-stage PV systems.

    Attributes
    ----------
    Rc : float
        Converter-side filter resistance [ohm]. Table 1: Rc/Lc = 133.58 1/s.
    Lc : float
        Converter-side filter inductance [H]. Table 1: 1/Lc = 38.17 1/H.
    Rg : float
        Grid-side resistance [ohm]. Table 1: Rg/Lg = 133.58 1/s; Section V-D steps it to 2.90.
    Lg : float
        Grid-side inductance [H]. Table 1: 1/Lg = 38.17 1/H.
    Cf : float
        Filter capacitance [F]. Table 1: 1/Cf = 4000 1/F.
    Cdc : float
        DC-link capacitance [F]. Table 1: 1/Cdc = 166.66 1/F and 3/(2 Cdc) = 250.
    w0 : float
        Grid angular frequency [rad/s]. Table 1: 377 (60 Hz).
    Lb : float
        Boost inductance of the two-stage system [H]. The paper gives none: 5 mH chosen
        here, a usual value for a tens-of-kW boost stage switching at several kHz.
    """

    Rc: float = 3.5
    Lc: float = 26.2e-3
    Rg: float = 3.5
    Lg: float = 26.2e-3
    Cf: float = 250e-6
    Cdc: float = 6e-3
    w0: float = 377.0
    Lb: float = 5e-3

    SOURCES = {
        "Rc": SOURCE_TABLE1, "Lc": SOURCE_TABLE1, "Rg": SOURCE_TABLE1, "Lg": SOURCE_TABLE1,
        "Cf": SOURCE_TABLE1, "Cdc": SOURCE_TABLE1, "w0": SOURCE_TABLE1,
        "Lb": "chosen here (the paper gives no boost inductance): 5 mH, a usual value for a tens-of-kW boost",
    }
    UNITS = {"Rc": "ohm", "Lc": "H", "Rg": "ohm", "Lg": "H", "Cf": "F", "Cdc": "F",
             "w0": "rad/s", "Lb": "H"}

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and v > 0 and v == v and v != float("inf")):
                raise ValueError(f"PVParams.{f.name} must be a finite number > 0, got {v!r}")

    def with_(self, **changes) -> "PVParams":
        """A copy with some values changed (validated again)."""
        return replace(self, **changes)

    def as_rows(self):
        """(name, value, unit, source) for the parameter table of the book."""
        return [(f.name, getattr(self, f.name), self.UNITS[f.name], self.SOURCES[f.name])
                for f in fields(self)]
