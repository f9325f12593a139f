"""Time series of states and inputs, one panel per variable (:func:`plot_states`).

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> from pvdse_helpers.simulate import simulate
>>> res = simulate("single_stage", t_end=0.01, progress=False)
>>> fig = plot_states({"truth": res}, names=("Vdc",))
"""
from __future__ import annotations

import numpy as np

from .style import (FIGURE_WIDTH, COLORS, CYCLE, axis_label, label_lowest_panels, legend_outside,
                    plain_ticks, style)

#: The widest figure [inch]: a grid of many columns gets narrower panels rather than a
#: figure the page shrinks until its tick labels cannot be read.
MAX_WIDTH = FIGURE_WIDTH   # drawn for the book's column (plots.style.FIGURE_WIDTH) [in]

def _series(run, name):
    """(t, values) of ``name`` in a run: a SimResult, or a dict with ``t`` and names."""
    if hasattr(run, "state") and hasattr(run, "t"):
        return run.t, run.state(name)
    if isinstance(run, dict):
        return np.asarray(run["t"]), np.asarray(run[name])
    raise TypeError("a run must be a SimResult or a dict with 't' and the variable names")


def _units_of(runs):
    # imported here so that importing the plots (the build does) loads no plant
    from ..systems import get_system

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

    With several runs, one legend below the panels (outside the data). Voltage axes
    read plainly (``1500``, no ``+1.5e3`` offset).

    Returns
    -------
    matplotlib.figure.Figure
    """
    # pyplot takes 1.15 s (python -X importtime), which importing the plots (tested) needs not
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
        width = MAX_WIDTH / ncols
        fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows + 0.6),
                                 sharex=sharex, squeeze=False, layout="constrained")
        for k, name in enumerate(names):
            ax = axes.flat[k]
            for i, (label, run) in enumerate(runs.items()):
                t, v = _series(run, name)
                if t_range is not None:      # only the window: the y axis then fits it
                    keep = (np.asarray(t) >= t_range[0]) & (np.asarray(t) <= t_range[1])
                    t, v = np.asarray(t)[keep], np.asarray(v)[keep]
                kw = {"color": COLORS.get(label, CYCLE[i % len(CYCLE)]), "label": label}
                kw.update(styles.get(label, {}))
                ax.plot(t, v, **kw)
            for te in events:
                ax.axvline(te, color=COLORS["event"], ls=":", lw=1)
            ax.set_ylabel(axis_label(name, units))
            plain_ticks(ax, "y")
            if t_range is not None:
                ax.set_xlim(*t_range)
        for ax in axes.flat[len(names):]:
            ax.set_visible(False)
        label_lowest_panels(axes, len(names), "t [s]")
        if len(runs) > 1:
            legend_outside(fig, loc="outside lower center", ncol=len(runs))
    return fig
