"""One style for every figure of the book.

Use :func:`style` as a context (or :func:`apply_style` once per notebook) and the colour
roles in :data:`COLORS` so that truth, estimates and measurements look the same in every
chapter. Axis labels carry units from ``System.units`` (:func:`axis_label`).
"""
from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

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
}

#: colours for several runs of the same kind (after the roles above)
CYCLE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
         "#17becf")


RC = {
    "figure.figsize": (8.0, 4.5),
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "legend.frameon": False,
    "lines.linewidth": 1.3,
    "axes.prop_cycle": None,  # filled in below (needs matplotlib's cycler)
}


def _rc():
    from cycler import cycler

    rc = dict(RC)
    rc["axes.prop_cycle"] = cycler(color=list(CYCLE))
    return rc


@contextmanager
def style():
    """Context manager applying the book's matplotlib style."""
    import matplotlib.pyplot as plt

    with plt.rc_context(_rc()):
        yield


def apply_style():
    """Apply the book's style for the rest of the session (e.g. once per notebook): the
    figure style, tables that never cut a cell short with "...", and the figure audit
    when the build asks for it (:mod:`pvdse_helpers.figure_audit`)."""
    import matplotlib.pyplot as plt
    import pandas as pd

    from .. import figure_audit

    plt.rcParams.update(_rc())
    pd.set_option("display.max_colwidth", None)
    pd.set_option("display.max_columns", None)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_rows", 500)          # long tables in full, no "..." row
    pd.set_option("styler.render.max_rows", 500)
    figure_audit.install_alt_text()
    figure_audit.install()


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
    """``"Vdc [V]"`` from a variable name and a units mapping (``System.units``)."""
    unit = (units or {}).get(name, "")
    return f"{name} [{unit}]" if unit and unit != "1" else name
