"""A logged inverter record (a hardware log, or an export from a circuit simulator) read
into one typed :class:`Record`, checked before any long computation.

The format is CSV: a header row, then one row per sample; a time column and one column
per signal, each header naming its unit in brackets, e.g.::

    t [s],Vod [V],Voq [V],Vdc [V],Iod [A],...,w0 [rad/s],d [1]

A mapping names the user's own columns (``columns={"Vod": "v_pcc_d"}``: the signal
``Vod`` is in the column whose header is ``v_pcc_d [V]``), and the caller says which
signals are states, which are inputs and which of the states are measured.

Every problem of a file is one line that names the file, the column and the line of the
file (the header is line 1), raised as :class:`RecordError` (a
:class:`~pvdse_helpers.validation.ParameterError`) before anything is fitted:

* a missing or duplicated column, a header without its unit;
* a unit that does not match the signal's (``kV`` where ``V`` is expected is converted,
  and the record's ``notes`` say so; ``A`` where ``V`` is expected is refused);
* time that does not increase, repeats, or is not evenly spaced beyond ``dt_rtol``
  (``resample=True`` interpolates onto an even grid instead, and says so);
* empty, non-numeric, NaN or infinite cells (where, and how many);
* a record too short for the derivative window (``min_samples``);
* states that never vary or signals that are linearly dependent in the record
  (:func:`pvdse_helpers.identify.check_degenerate_data`); an input that never varies is
  allowed (``w0`` usually does not) and named in ``notes``.

Examples
--------
>>> import numpy as np, tempfile, os
>>> t = np.arange(5) * 1e-4
>>> path = os.path.join(tempfile.mkdtemp(), "r.csv")
>>> write_record(path, t, {"x": np.sin(t * 1e4), "u": np.cos(t * 1e4)}, {"x": "V", "u": "V"})
>>> rec = read_record(path, states=["x"], inputs=["u"], units={"x": "V", "u": "V"}, min_samples=3)
>>> rec.x.shape, rec.dt
((5, 1), 0.0001)
"""
from __future__ import annotations

import csv
import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .numtext import listed
from .validation import ParameterError, check

#: The units of the PV systems' signals (both plants' states and inputs), SI.
SIGNAL_UNITS = {
    "I1d": "A", "I1q": "A", "Iod": "A", "Ioq": "A", "Ipv": "A",
    "Vod": "V", "Voq": "V", "Vdc": "V", "Vcd": "V", "Vcq": "V", "Vgd": "V", "Vgq": "V",
    "Vpv": "V", "w0": "rad/s", "d": "1", "t": "s",
}

#: Unambiguous conversions to the SI unit a signal is expected in: (given, expected) ->
#: factor. A unit not listed here, or of another quantity, is refused.
CONVERSIONS = {
    ("kV", "V"): 1e3, ("mV", "V"): 1e-3, ("kA", "A"): 1e3, ("mA", "A"): 1e-3,
    ("ms", "s"): 1e-3, ("us", "s"): 1e-6, ("µs", "s"): 1e-6,
    ("Hz", "rad/s"): 2 * math.pi, ("%", "1"): 1e-2, ("-", "1"): 1.0, ("pu", "1"): 1.0,
}

_HEADER = re.compile(r"^\s*(?P<name>.*?)\s*\[(?P<unit>[^\]]*)\]\s*$")


class RecordError(ParameterError):
    """A record file that cannot be read as asked: the message names the file, the column
    and the line."""


@dataclass(frozen=True, eq=False)
class Record:
    """One record: its samples, names, units and where it came from.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time [s], evenly spaced by ``dt``.
    x : ndarray, shape (N, n)
        States, SI units, columns in ``states`` order.
    u : ndarray, shape (N, d)
        Inputs, SI units, columns in ``inputs`` order.
    states, inputs, measured : tuple of str
        Signal names; ``measured`` is a subset of ``states``.
    dt : float
        Sample interval [s].
    units : dict
        The SI unit of every signal.
    source : str
        The file read.
    sha256 : str
        The file's SHA-256 (what the record was made from).
    notes : tuple of str
        What the reader did to the data (unit conversions, resampling, constant inputs).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    states: tuple
    inputs: tuple
    measured: tuple
    dt: float
    units: dict
    source: str
    sha256: str
    notes: tuple = field(default=())

    @property
    def y(self) -> np.ndarray:
        """The measured states, shape (N, m)."""
        return self.x[:, [self.states.index(s) for s in self.measured]]

    def __len__(self) -> int:
        return len(self.t)

    def split(self, fraction):
        """``(fit, held_out)``: the first ``fraction`` of the samples and the rest (held-out
        validation never sees the fit's samples)."""
        check("fraction", fraction, low=0, high=1, low_open=True, high_open=True)
        k = int(round(fraction * len(self.t)))
        part = lambda sl: Record(self.t[sl], self.x[sl], self.u[sl], self.states, self.inputs,
                                 self.measured, self.dt, self.units, self.source, self.sha256,
                                 self.notes)
        return part(slice(0, k)), part(slice(k, None))


def write_record(path, t, signals: dict, units: dict, time_name="t"):
    """Write ``signals`` (``{name: array (N,)}``) and time ``t`` [s] as a record CSV with the
    units in the header (``name [unit]``); the inverse of :func:`read_record`."""
    t = np.asarray(t, dtype=float)
    cols = [t] + [np.asarray(v, dtype=float) for v in signals.values()]
    for name, c in zip(signals, cols[1:]):
        if c.shape != t.shape:
            raise ParameterError(f"signal {name!r} has shape {c.shape}, time has {t.shape}")
    header = ",".join([f"{time_name} [s]"] + [f"{n} [{units[n]}]" for n in signals])
    np.savetxt(path, np.column_stack(cols), delimiter=",", header=header, comments="",
               fmt="%.17g")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _header(path: Path):
    with open(path, newline="", encoding="utf-8") as fh:
        try:
            row = next(csv.reader(fh))
        except StopIteration:
            raise RecordError(f"{path}: the file is empty (a header row and samples expected)") from None
    out = []
    for j, cell in enumerate(row):
        m = _HEADER.match(cell)
        if not m or not m["name"]:
            raise RecordError(f"{path}, column {j + 1} ({cell.strip()!r}), line 1: the header names "
                              "no unit; write it as 'name [unit]', e.g. 'Vod [V]' or 'd [1]'")
        out.append((m["name"], m["unit"].strip()))
    names = [n for n, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        cols = [j + 1 for j, n in enumerate(names) if n == dup[0]]
        raise RecordError(f"{path}, column {dup[0]!r}: it appears {len(cols)} times (columns {cols}), "
                          "line 1; every column must be named once")
    return out


def _numbers(path: Path, header, usecols):
    """The chosen columns as floats, every bad cell located (line numbers of the file)."""
    # the fast path: every cell a number (pandas' C parser, about 1 s for 10^6 rows of 14
    # columns); anything else is read again as text to name the bad cells
    try:
        fast = pd.read_csv(path, header=0, usecols=usecols, dtype=float, engine="c")
        arr = fast.to_numpy()
        if np.all(np.isfinite(arr)):
            return {j: arr[:, k] for k, j in enumerate(sorted(usecols))}
    except ValueError:
        pass
    frame = pd.read_csv(path, header=0, usecols=usecols, dtype=str, keep_default_na=False,
                        engine="c")
    out = {}
    for j in usecols:
        name, unit = header[j]
        text = frame.iloc[:, usecols.index(j)]
        vals = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(vals)
        if bad.any():
            rows = np.flatnonzero(bad)
            kinds = {"empty": int((text.iloc[rows].str.strip() == "").sum())}
            kinds["NaN or infinite"] = int(np.sum(np.isin(text.iloc[rows].str.strip().str.lower(),
                                                          ["nan", "inf", "-inf", "+inf", "infinity",
                                                           "-infinity"])))
            kinds["non-numeric"] = len(rows) - kinds["empty"] - kinds["NaN or infinite"]
            what = ", ".join(f"{v} {k}" for k, v in kinds.items() if v)
            raise RecordError(f"{path}, column '{name} [{unit}]': {len(rows)} bad cell(s) ({what}), "
                              f"the first at line {rows[0] + 2} ({text.iloc[rows[0]]!r})")
        out[j] = vals
    return out


def _convert(path, signal, column, given, expected, notes):
    if given == expected:
        return 1.0
    factor = CONVERSIONS.get((given, expected))
    if factor is None:
        raise RecordError(f"{path}, column '{column} [{given}]': signal {signal!r} is expected in "
                          f"{expected!r}, got {given!r}, line 1 (convertible: "
                          f"{sorted(g for g, e in CONVERSIONS if e == expected) or 'none'})")
    notes.append(f"{signal}: converted from {given} to {expected} (x {factor:g})")
    return factor


def read_record(path, states, inputs, measured=None, *, columns=None, units=None,
                time_column="t", resample=False, dt_rtol=1e-6, min_samples=100,
                check_data=True) -> Record:
    """Read a record CSV into a :class:`Record`, checking everything first.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    states, inputs : sequence of str
        The signals that are states and inputs, in the order the model uses.
    measured : sequence of str, optional
        The states the filter measures (default: all states).
    columns : dict, optional
        ``{signal: header name}`` for signals whose column has another name (the name
        without its unit); the time column's name is ``time_column``.
    units : dict, optional
        The SI unit of signals this package does not know (:data:`SIGNAL_UNITS` gives the
        PV systems' ones).
    time_column : str
        The header name of the time column (its unit [s], or ms, us).
    resample : bool
        Interpolate (linearly) onto an even grid of the median step when the time column
        is not evenly spaced, instead of refusing the file.
    dt_rtol : float
        Largest deviation of a step from the median step, relative to it, in [0, 0.5).
    min_samples : int
        The least number of samples (at least the derivative window plus the library's
        features; identification checks its own needs again).
    check_data : bool
        Refuse constant states and linearly dependent signals
        (:func:`pvdse_helpers.identify.check_degenerate_data`).
    """
    path = Path(path)
    if not path.is_file():
        raise RecordError(f"{path}: no such file")
    states, inputs = tuple(states), tuple(inputs)
    measured = states if measured is None else tuple(measured)
    if not states:
        raise ParameterError("parameter 'states' must name at least one signal")
    for s in measured:
        if s not in states:
            raise ParameterError(f"parameter 'measured': {s!r} is not a state; states: {list(states)}")
    both = [s for s in states if s in inputs]
    if both:
        raise ParameterError(f"parameters 'states' and 'inputs' share {both}")
    check("dt_rtol", dt_rtol, low=0, high=0.5, high_open=True)
    check("min_samples", min_samples, low=3, integer=True)
    columns = dict(columns or {})
    known = {**SIGNAL_UNITS, **dict(units or {})}
    signals = (time_column,) + states + inputs
    for s in signals:
        if s not in known:
            raise ParameterError(f"parameter 'units': the unit of signal {s!r} is unknown; give it, "
                                 f"e.g. units={{{s!r}: 'V'}}")
    header = _header(path)
    names = [n for n, _ in header]
    where = {}
    for s in signals:
        col = columns.get(s, s) if s != time_column else time_column
        if col not in names:
            hint = f" (mapped from {s!r})" if col != s else ""
            raise RecordError(f"{path}, column {col!r}{hint}: missing, line 1; the file has "
                              f"{names}; map a signal to its column with columns={{{s!r}: 'name'}}")
        where[s] = names.index(col)
    if len(set(where.values())) != len(where):
        same = [s for s in signals if list(where.values()).count(where[s]) > 1]
        raise RecordError(f"{path}: signals {same} are mapped to the same column "
                          f"{names[where[same[0]]]!r}, line 1")
    notes = []
    factors = {s: _convert(path, s, header[where[s]][0], header[where[s]][1], known[s], notes)
               for s in signals}
    data = _numbers(path, header, sorted(set(where.values())))
    n = len(data[where[time_column]])
    if n < min_samples:
        raise RecordError(f"{path}: {n} samples, at least {min_samples} needed (the derivative "
                          "window and the library's features), lines 2 to "
                          f"{n + 1}")
    t = data[where[time_column]] * factors[time_column]
    steps = np.diff(t)
    tcol = f"'{header[where[time_column]][0]} [{header[where[time_column]][1]}]'"
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        word = "repeats" if steps[k] == 0 else "decreases"
        raise RecordError(f"{path}, column {tcol}: time {word} at line {k + 3} "
                          f"({t[k + 1]:.9g} s after {t[k]:.9g} s); time must increase")
    dt = float(np.median(steps))
    dev = np.abs(steps - dt) / dt
    x = np.column_stack([data[where[s]] * factors[s] for s in states])
    u = (np.column_stack([data[where[s]] * factors[s] for s in inputs]) if inputs
         else np.empty((n, 0)))
    if dev.max() > dt_rtol:
        k = int(np.argmax(dev))
        if not resample:
            raise RecordError(f"{path}, column {tcol}: not evenly spaced, the step at line {k + 3} is "
                              f"{steps[k]:.6g} s against the median {dt:.6g} s ({100 * dev[k]:.3g} % off, "
                              f"tolerance {100 * dt_rtol:g} %); pass resample=True to interpolate "
                              "onto an even grid")
        grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
        x = np.column_stack([np.interp(grid, t, c) for c in x.T])
        u = np.column_stack([np.interp(grid, t, c) for c in u.T]) if inputs else np.empty((len(grid), 0))
        notes.append(f"resampled onto an even grid of {dt:.6g} s (largest step deviation "
                     f"{100 * dev.max():.3g} %), linear interpolation")
        t = grid
    else:
        t = t[0] + dt * np.arange(n)          # the even grid the samples lie on
    const = [s for j, s in enumerate(inputs)
             if np.ptp(u[:, j]) <= 1e-12 * max(np.max(np.abs(u[:, j])), np.finfo(float).tiny)]
    if const:
        notes.append(f"the input {const[0]} never varies: it enters the model only as a constant" if len(const) == 1
                     else f"the inputs {listed(const)} never vary: they enter the model only as constants")
    if check_data:
        # identify imports pysindy and scikit-learn (1.7 s, python -X importtime), for this check only
        from .identify import check_degenerate_data

        try:
            check_degenerate_data(x, u, states, inputs)
        except ParameterError as err:
            raise RecordError(f"{path}: {err}") from None
    return Record(t, x, u, states, inputs, measured, dt, {s: known[s] for s in signals},
                  str(path), _sha256(path), tuple(notes))


__all__ = ["Record", "RecordError", "read_record", "write_record", "SIGNAL_UNITS", "CONVERSIONS"]
