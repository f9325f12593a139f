"""One style for every figure of the book.

Use :func:`style` as a context (or :func:`apply_style` once per notebook) and the colour
roles in :data:`COLORS` so that truth, estimates and measurements look the same in every
chapter. Axis labels carry units from ``System.units`` (:func:`axis_label`).
"""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import numpy as np
from cycler import cycler

from .. import figure_audit
from ..claimdata.ledger import ledger_index
from ..claimdata.recorder import CLAIMS_TABLE_ATTR, claims_table_html
from ..numtext import MISSING, table_number
from ..tables.reader import (ROUND_OFF, SYSTEM_WORDS, round_off, styled, table_cell, unit_labels,
                             words)

#: colour of each role; chapters add roles here rather than picking colours locally
COLORS = {
    "truth": "#222222",
    "estimate": "#d62728",       # the data-driven (sparse regression) estimate
    "physics": "#2ca02c",        # the physics-based estimate
    "measurement": "#1f77b4",
    "reference": "#7f7f7f",
    "open_loop": "#ff7f0e",
    "closed_loop": "#1f77b4",
    "event": "#9467bd",
    "paper": "#8c564b",          # the paper's reference values (paper_line)
}

#: colours for several runs of the same kind (after the roles above)
CYCLE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
         "#17becf")


#: the width of the book's text column, 688 px at ``figure.dpi`` 100 [in]
COLUMN_WIDTH = 6.88
#: the width every figure is drawn at [in]: the column less the inline display's padding
#: (``savefig.pad_inches``, 0.1 in on either side of the tight box), so that the image is
#: at most 688 px wide and shown at its own size, its text as large as the rc sets it (a
#: wider image is shrunk to the column, its text with it; :mod:`pvdse_helpers.figure_audit`
#: measures the image)
FIGURE_WIDTH = 6.68

RC = {
    "figure.figsize": (6.68, 4.0),     # drawn for the book's column (FIGURE_WIDTH)
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    # 8 pt above the panel, not matplotlib's 6: a y axis' top tick label, at the limit,
    # reaches half its height above the panel and ran into the title
    "axes.titlepad": 8.0,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "legend.frameon": False,
    "lines.linewidth": 1.3,
    "axes.prop_cycle": None,  # filled in below (needs matplotlib's cycler)
}


def _rc():
    rc = dict(RC)
    rc["axes.prop_cycle"] = cycler(color=list(CYCLE))
    return rc


@contextmanager
def style():
    """Context manager applying the book's matplotlib style."""
    # pyplot takes 1.15 s (python -X importtime), which importing the plots (tested) needs not
    import matplotlib.pyplot as plt

    with plt.rc_context(_rc()):
        yield


def apply_style():
    """Apply the book's style for the rest of the session (e.g. once per notebook): the
    figure style, tables that never cut a cell short with "...", and the figure audit
    when the build asks for it (:mod:`pvdse_helpers.figure_audit`)."""
    # pyplot takes 1.15 s (python -X importtime), which importing the plots (tested) needs not
    import matplotlib.pyplot as plt
    # pandas takes about 0.5 s (python -X importtime); importing the plots loads it not
    import pandas as pd

    plt.rcParams.update(_rc())
    pd.set_option("display.max_colwidth", None)
    pd.set_option("display.max_columns", None)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_rows", 500)          # long tables in full, no "..." row
    pd.set_option("styler.render.max_rows", 500)
    # numbers in tables to four significant digits (0.2, not 0.200000; 12301, not
    # 12300.517444), the tables' own formats (a Styler's format) still taking precedence
    pd.set_option("display.float_format", table_number)
    pd.set_option("styler.format.formatter", table_cell)
    figure_audit.install_alt_text()
    figure_audit.install()
    plain_numpy_scalars()
    tables_with_dashes()


def plain_numpy_scalars(shell=None) -> bool:
    """Show numpy scalars as plain numbers in the notebook (``62.19``, not
    ``np.float64(62.19)``), in outputs and in glued values, whose formats
    (``{glue:text}`name:.3g```) parse the plain text as a number. IPython's own type
    printers do it; returns False outside IPython."""
    if shell is None:
        try:
            # IPython takes 0.40 s (python -X importtime), which importing the plots needs not
            from IPython import get_ipython
        except ImportError:                       # pragma: no cover - IPython is a dependency
            return False
        shell = get_ipython()
    if shell is None:
        return False
    plain = shell.display_formatter.formatters["text/plain"]
    # each concrete type: IPython uses a base class's printer only for classes without a
    # __repr__ of their own, and every numpy scalar type has one
    for kind, types in ((float, (np.float16, np.float32, np.float64, np.longdouble)),
                        (int, (np.int8, np.int16, np.int32, np.int64,
                               np.uint8, np.uint16, np.uint32, np.uint64)),
                        (bool, (np.bool_,))):
        for t in types:
            plain.for_type(t, lambda v, p, cycle, kind=kind: p.text(repr(kind(v))))
    return True


def table_html(df) -> str:
    """A DataFrame as the notebook shows it (pandas' own HTML, with the display options:
    rows, columns, float format), but with :data:`MISSING` for a missing value (pandas
    writes "NaN" there and has no option to change it) and without pandas' default row
    numbers 0, 1, 2, ... (an unnamed ``RangeIndex``), which say nothing about a row, and
    with the units in one spelling (:func:`unit_symbols`). A table of claim records
    (:meth:`pvdse_helpers.paper.Recorder.table`) is shown by :func:`claims_table_html`."""
    # pandas takes about 0.5 s (python -X importtime); importing the plots loads it not
    import pandas as pd

    if df.attrs.get(CLAIMS_TABLE_ATTR) and "id" in df:      # a chapter's claims, for its column
        return claims_table_html(df)
    df = unit_labels(df)
    idx = df.index
    numbers_only = (isinstance(idx, pd.RangeIndex) and idx.start == 0 and idx.step == 1
                    and idx.name is None)
    html = df.to_html(notebook=True, na_rep=MISSING, index=not numbers_only,
                      max_rows=pd.get_option("display.max_rows"),
                      max_cols=pd.get_option("display.max_columns"),
                      show_dimensions=pd.get_option("display.show_dimensions"))
    return html


def tables_with_dashes(shell=None) -> bool:
    """Show every DataFrame in the notebook through :func:`table_html` (an IPython HTML
    printer for the type, which IPython prefers to the frame's own ``_repr_html_``);
    returns False outside IPython."""
    # pandas takes about 0.5 s (python -X importtime); importing the plots loads it not
    import pandas as pd

    if shell is None:
        # IPython takes 0.40 s (python -X importtime), which importing the plots needs not
        from IPython import get_ipython

        shell = get_ipython()
    if shell is None:
        return False
    shell.display_formatter.formatters["text/html"].for_type(pd.DataFrame, table_html)
    return True


def matplotlibrc_text() -> str:
    """The book's style (:data:`RC` and :data:`CYCLE`) as the text of a ``matplotlibrc``
    file, so that a kernel started with ``MATPLOTLIBRC`` pointing to it draws every
    figure in the book's style, whether or not the chapter calls :func:`apply_style`."""
    lines = ["# pvdse: the book's matplotlib style (written from pvdse_helpers.plots.RC)"]
    for key, value in RC.items():
        if key == "axes.prop_cycle":
            value = "cycler('color', [" + ", ".join(f"'{c.lstrip('#')}'" for c in CYCLE) + "])"
        elif isinstance(value, tuple):
            value = ", ".join(str(v) for v in value)
        lines.append(f"{key}: {value}")
    return "\n".join(lines) + "\n"


def write_matplotlibrc(path) -> Path:
    """Write :func:`matplotlibrc_text` to ``path`` (a file) and return it."""
    path = Path(path)
    path.write_text(matplotlibrc_text(), encoding="utf-8")
    return path


def color(role: str) -> str:
    """The colour of a role (``"truth"``, ``"estimate"``, ...), or a cycle colour."""
    if role in COLORS:
        return COLORS[role]
    raise ValueError(f"role must be one of {sorted(COLORS)}, got {role!r}")


def axis_label(name: str, units: dict | None = None) -> str:
    """``"Vdc [V]"`` from a variable name and a units mapping (``System.units``); a
    dimensionless variable (unit ``"1"``) reads ``"d [1]"``."""
    unit = (units or {}).get(name, "")
    return f"{name} [{unit}]" if unit else name


def system_title(name: str) -> str:
    """A system's name in words: ``"single_stage"`` -> ``"Single-stage system"``; any
    other name with its underscores as spaces."""
    titles = {"single_stage": "Single-stage system", "two_stage": "Two-stage system"}
    return titles.get(name, name.replace("_", " "))


#: Each PV variable in words, for panel titles (``"output current, d axis"``).
QUANTITIES = {
    "I1d": "converter current, d axis", "I1q": "converter current, q axis",
    "Iod": "output current, d axis", "Ioq": "output current, q axis",
    "Vod": "output voltage, d axis", "Voq": "output voltage, q axis",
    "Vdc": "DC-link voltage", "Ipv": "PV current", "Vpv": "PV voltage", "d": "duty cycle",
    "Vcd": "converter voltage, d axis", "Vcq": "converter voltage, q axis",
    "Vgd": "grid voltage, d axis", "Vgq": "grid voltage, q axis", "w0": "grid frequency",
}


def quantity_title(name: str, units: dict | None = None, prefix: str = "") -> str:
    """A panel title naming a variable in words with its unit: ``"PV1 output current,
    d axis [A]"`` (``prefix`` ``"PV1"``)."""
    unit = (units or {}).get(name) or unit_of(name)
    text = QUANTITIES.get(name, name)
    return f"{prefix} {text} [{unit}]".strip()


def column_title(name: str) -> str:
    """A variable in words for the title of a narrow panel: the words of
    :data:`QUANTITIES` broken after the comma (``"output current,\nd axis"``), the name
    itself for a variable without words."""
    return QUANTITIES.get(name, name).replace(", ", ",\n")


def unit_of(name: str) -> str:
    """The unit of a PV state by its name: currents (``I...``) in A, voltages in V."""
    return "A" if name.startswith("I") else "V"


def window_title(text, t_range=None, digits=2) -> str:
    """``text`` with the time window ``(t0 to t1 s)`` rounded to ``digits`` decimals
    (``"Around the sag (7.95 to 8.27 s)"``, never ``8.2734567``)."""
    if t_range is None:
        return text
    t0, t1 = t_range
    return f"{text} ({t0:.{digits}f} to {t1:.{digits}f} s)"


def label_lowest_panels(axes, n_used, xlabel):
    """In a grid ``axes`` (2-D) whose first ``n_used`` panels are drawn, row by row, give
    the lowest drawn panel of each column the x label and its tick labels (the panels
    below it are empty, so the shared time axis would otherwise show nowhere)."""
    nrows, ncols = axes.shape
    for col in range(ncols):
        rows = [r for r in range(nrows) if r * ncols + col < n_used]
        if rows:
            ax = axes[rows[-1], col]
            ax.set_xlabel(xlabel)
            ax.xaxis.set_tick_params(labelbottom=True)


def plain_ticks(ax, axis="y", rel_span=1e-6, zero=1e-9):
    """Tick labels without an offset or a scientific multiplier (``1500``, not
    ``+1.5e3``) on the linear axes among ``axis`` (``"x"``, ``"y"`` or ``"both"``).

    Call it after drawing: data that are constant but for rounding (a span below
    ``rel_span`` of their size, or all below ``zero`` in size, e.g. a steady state) get
    limits of 2 % around their value (0.05 around zero), so that the ticks are round
    numbers rather than ``66.235277126850``."""
    for a in ("x", "y") if axis == "both" else (axis,):
        if getattr(ax, f"get_{a}scale")() != "linear":
            continue
        lo, hi = ax.dataLim.intervaly if a == "y" else ax.dataLim.intervalx
        if np.isfinite(lo) and np.isfinite(hi) and hi >= lo:
            size = max(abs(lo), abs(hi))
            if size < zero or hi - lo < rel_span * size:
                mid = 0.5 * (lo + hi)
                pad = 0.02 * abs(mid) if abs(mid) >= zero else 0.05
                getattr(ax, f"set_{a}lim")(mid - pad, mid + pad)
        ax.ticklabel_format(axis=a, useOffset=False, style="plain")


def _decimal(value, _pos=None) -> str:
    """A log axis's tick label: a plain decimal from 0.0001 to 10^5 (``0.002``, ``20``),
    a power of ten beyond (``10^-6`` in mathtext)."""
    if value <= 0:
        return ""
    if 1e-4 <= value < 1e5:
        return f"{value:g}"
    mantissa, exponent = f"{value:.0e}".split("e")
    power = f"10^{{{int(exponent)}}}"
    return f"${power}$" if mantissa == "1" else f"${mantissa}\\times {power}$"


def log_axis(ax, axis="y", values=None, margin=0.15, at_values=False):
    """Make ``axis`` of ``ax`` logarithmic with readable ticks: labels as plain decimals
    at the decades (and at 2 and 5 within them when the data span less than three
    decades, also at 3 below about one), no minor-tick labels, and, when ``values``
    are given, limits that show every positive value with ``margin`` decades to spare
    (matplotlib's own limits can cut the last marker of an error bar in half). With
    ``at_values``, the ticks are the values themselves (a few swept levels)."""
    # matplotlib.ticker takes 0.16 s (python -X importtime), which importing the plots needs not
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    getattr(ax, f"set_{axis}scale")("log")
    target = ax.xaxis if axis == "x" else ax.yaxis
    subs = (1.0,)
    if values is not None:
        v = np.asarray(values, dtype=float).ravel()
        v = v[np.isfinite(v) & (v > 0)]
        if v.size:
            lo, hi = np.log10(v.min()) - margin, np.log10(v.max()) + margin
            getattr(ax, f"set_{axis}lim")(10 ** lo, 10 ** hi)
            if hi - lo < 3:
                subs = (1.0, 2.0, 5.0)
            if hi - lo < 1.3:
                subs = (1.0, 2.0, 3.0, 5.0)
            if at_values:
                target.set_major_locator(FixedLocator(np.unique(v)))
                target.set_major_formatter(FuncFormatter(_decimal))
                target.set_minor_formatter(NullFormatter())
                return
    target.set_major_locator(LogLocator(base=10, subs=subs, numticks=12))
    target.set_major_formatter(FuncFormatter(_decimal))
    target.set_minor_formatter(NullFormatter())


def legend_outside(fig, handles=None, labels=None, loc="outside right upper", **kw):
    """One legend for the whole figure, outside the data (the figure must be made with
    ``layout="constrained"``, which makes room for it); by default the handles of every
    Axes, each label once."""
    if handles is None:
        seen = {}
        for ax in fig.axes:
            for h, lab in zip(*ax.get_legend_handles_labels()):
                if not lab.startswith("_"):
                    seen.setdefault(lab, h)
        labels, handles = list(seen), list(seen.values())
    return fig.legend(handles, labels, loc=loc, **kw)


def paper_value(claim: str):
    """The paper's value of a claim, read from the ledger (``data/paper_claims.yaml``)."""
    return ledger_index()[claim]["paper_value"]


def paper_line(ax, claim: str, what: str, axis="y", marks=False, **kw):
    """Draw the paper's value of ``claim`` (from the ledger) on ``ax``, labelled once
    ``"paper: <what> <value>"`` (``"paper: error at most 0.004"``, ``"paper: best gamma
    8 or 10"``); returns the lines.

    A line across (``axis="y"``) or along (``"x"``) the axes per value of a list; with
    ``marks``, one marker per value on the axes' edge instead (``"v"`` on top for
    ``axis="x"``, ``">"`` on the left for ``"y"``), for values among other lines."""
    values = paper_value(claim)
    values = [float(v) for v in (values if isinstance(values, (list, tuple)) else [values])]
    label = f"paper: {what} " + " or ".join(f"{v:g}" for v in values)
    if marks:
        style_kw = dict(color=COLORS["paper"], ls="none", ms=9, clip_on=False, zorder=5)
        style_kw.update(kw)
        if axis == "x":
            return ax.plot(values, [1.0] * len(values), "v", label=label,
                           transform=ax.get_xaxis_transform(), **style_kw)
        return ax.plot([0.0] * len(values), values, ">", label=label,
                       transform=ax.get_yaxis_transform(), **style_kw)
    style_kw = dict(color=COLORS["paper"], ls="-.", lw=1.2)
    style_kw.update(kw)
    draw = ax.axhline if axis == "y" else ax.axvline
    return [draw(v, label=label if i == 0 else "_" + label, **style_kw)
            for i, v in enumerate(values)]
