"""One style for every figure of the book, and the plot helpers the chapters share.

Everything here draws only when called; nothing runs at import. Use :func:`style` as a
context (or :func:`apply_style` once per notebook) and the colour roles in
:data:`COLORS` so that truth, estimates and measurements look the same in every
chapter. Axis labels carry units from ``System.units`` (:func:`axis_label`).

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> from pvdse_helpers.simulate import simulate
>>> res = simulate("single_stage", t_end=0.01, progress=False)
>>> fig = plot_states({"truth": res}, names=("Vdc",))
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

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
    """Apply the book's style for the rest of the session (e.g. once per notebook)."""
    import matplotlib.pyplot as plt

    plt.rcParams.update(_rc())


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


def write_matplotlibrc(path) -> "Path":
    """Write :func:`matplotlibrc_text` to ``path`` (a file) and return it."""
    from pathlib import Path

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


def _series(run, name):
    """(t, values) of ``name`` in a run: a SimResult, or a dict with ``t`` and names."""
    if hasattr(run, "state") and hasattr(run, "t"):
        return run.t, run.state(name)
    if isinstance(run, dict):
        return np.asarray(run["t"]), np.asarray(run[name])
    raise TypeError("a run must be a SimResult or a dict with 't' and the variable names")


def _units_of(runs):
    from .systems import get_system

    for run in runs.values():
        system = getattr(run, "system", None)
        if system is not None:
            return get_system(system).units
    return {}


def plot_states(runs: dict, names=None, units=None, ncols=2, t_range=None, styles=None,
                events=(), sharex=True, height=1.9):
    """Time series of several variables for several runs, one panel per variable.

    Parameters
    ----------
    runs : dict
        ``{label: run}``; a run is a :class:`~pvdse_helpers.simulate.SimResult` or a dict
        with ``t`` and arrays by variable name. A label that is a colour role (``truth``,
        ``estimate``, ...) takes that role's colour.
    names : sequence of str, optional
        States or inputs to draw (default: the first run's states).
    units : dict, optional
        Units by name (default: the system's).
    ncols : int
        Panels per row.
    t_range : (float, float), optional
        Time window [s].
    styles : dict, optional
        ``{label: matplotlib keyword dict}`` per run.
    events : sequence of float
        Times [s] marked by vertical dotted lines.
    height : float
        Height of one panel row [inch].

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    first = next(iter(runs.values()))
    if names is None:
        names = first.state_names if hasattr(first, "state_names") else [
            k for k in first if k != "t"]
    names = list(names)
    units = _units_of(runs) if units is None else units
    styles = styles or {}
    nrows = int(np.ceil(len(names) / ncols))
    with style():
        fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, height * nrows + 0.6),
                                 sharex=sharex, squeeze=False)
        for k, name in enumerate(names):
            ax = axes.flat[k]
            for i, (label, run) in enumerate(runs.items()):
                t, v = _series(run, name)
                kw = {"color": COLORS.get(label, CYCLE[i % len(CYCLE)]), "label": label}
                kw.update(styles.get(label, {}))
                ax.plot(t, v, **kw)
            for te in events:
                ax.axvline(te, color=COLORS["event"], ls=":", lw=1)
            ax.set_ylabel(axis_label(name, units))
            if t_range is not None:
                ax.set_xlim(*t_range)
        for ax in axes.flat[len(names):]:
            ax.set_visible(False)
        # the lowest visible panel of each column carries the time axis
        for col in range(ncols):
            visible = [r for r in range(nrows) if r * ncols + col < len(names)]
            if visible:
                ax = axes[visible[-1], col]
                ax.set_xlabel("t [s]")
                ax.xaxis.set_tick_params(labelbottom=True)
        if len(runs) > 1:
            axes.flat[0].legend(loc="best")
        fig.tight_layout()
    return fig


def plot_eigenvalues(sets: dict, ax=None, title=None, markers=None, xlim=None,
                     annotate=None):
    """Eigenvalues in the complex plane, one marker set per label.

    Parameters
    ----------
    sets : dict
        ``{label: array of complex eigenvalues [1/s]}``; labels ``open_loop`` /
        ``closed_loop`` (or any colour role) take their role's colour.
    ax : matplotlib Axes, optional
    title : str, optional
    markers : dict, optional
        ``{label: marker}``.
    xlim : (float, float), optional
    annotate : dict, optional
        ``{text: complex point}`` labels placed next to chosen eigenvalues.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    markers = markers or {}
    default_markers = ("x", "o", "s", "^", "d")
    with style():
        if ax is None:
            fig, ax = plt.subplots(figsize=(7.0, 4.5))
        else:
            fig = ax.figure
        for i, (label, ev) in enumerate(sets.items()):
            ev = np.asarray(ev)
            mk = markers.get(label, default_markers[i % len(default_markers)])
            kw = dict(marker=mk, ls="none", ms=7, label=label.replace("_", " "),
                      color=COLORS.get(label, CYCLE[i % len(CYCLE)]))
            if mk not in ("x", "+"):
                kw.update(mfc="none")
            ax.plot(ev.real, ev.imag, **kw)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5, alpha=0.5)
        for text, pt in (annotate or {}).items():
            ax.annotate(text, (pt.real, pt.imag), textcoords="offset points", xytext=(6, 8),
                        fontsize=9)
        ax.set_xlabel("Re(λ) [1/s]")
        ax.set_ylabel("Im(λ) [rad/s]")
        if xlim is not None:
            ax.set_xlim(*xlim)
        if title:
            ax.set_title(title)
        ax.legend(loc="best")
        fig.tight_layout()
    return fig


__all__ = ["COLORS", "CYCLE", "style", "apply_style", "matplotlibrc_text",
           "write_matplotlibrc", "color", "axis_label", "plot_states",
           "plot_eigenvalues"]
