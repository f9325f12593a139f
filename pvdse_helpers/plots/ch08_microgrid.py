"""The microgrid chapter's figures: the feeder, truth against local estimates, the NEES.

Each function draws on given axes (or new ones) and returns them; nothing runs at
import. Every axis carries its quantity and unit (``System.units`` through
:func:`pvdse_helpers.plots.axis_label`); voltage axes show plain values (no offset such
as "+1.5e3"), so that the DC link reads 1500 V.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import LogLocator

from ..metrics import chi2_bounds
from ..streams import STREAM_WORDS
from ..systems import get_system
from ..timeseries import window_mask
from .style import (FIGURE_WIDTH, axis_label, color, column_title, legend_outside, log_axis, plain_ticks,
                    styled, window_title)

if TYPE_CHECKING:                 # annotations only: no run-time dependency on the science
    from .feeder import Feeder
    from .result import MicrogridRun


__all__ = ["plot_feeder", "plot_estimates", "plot_bus_voltages", "plot_nees", "plot_nees_units",
           "nees_styled", "stream_styled", "window_title"]


#: How far apart the units of one bus are drawn [the distance between two buses]: their
#: names (11 pt, "PV1") need about half of it
UNIT_SPACING = 0.5


def plot_feeder(feeder: Feeder, ax=None):
    """Draw the feeder (grid, buses, branches with their R in \u03a9 and L in mH, units)
    with matplotlib; returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(FIGURE_WIDTH, 4.4), layout="constrained")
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
    ax.plot([0], [0], marker="s", ms=18, color="0.3")
    ax.annotate(f"grid\n{feeder.V_grid:g} V", (0, 0), xytext=(0, -30), textcoords="offset points",
                ha="center", va="top", fontsize=11)
    for b in feeder.buses:
        x1, y1 = pos[b.name]
        x0, y0 = (0, 0) if b.parent == "grid" else pos[b.parent]
        ax.plot([x0, x0, x1], [y0, y1, y1], color="0.5", lw=2.5, zorder=1)
        ax.annotate(f"{b.R:g} \u03a9\n{b.L * 1e3:g} mH", ((x0 + x1) / 2, y1), xytext=(0, 5),
                    textcoords="offset points", ha="center", va="bottom", fontsize=10, color="0.3")
        ax.plot([x1], [y1], marker="o", ms=12, color="k", zorder=3)
        ax.annotate(b.name, (x1, y1), xytext=(8, -14), textcoords="offset points", fontsize=11)
        here = [u for u in feeder.units if u.bus == b.name]
        for j, u in enumerate(here):
            # units of one bus :data:`UNIT_SPACING` apart, their names side by side
            ux = x1 + UNIT_SPACING * (j - (len(here) - 1) / 2)
            uy = y1 + 0.45
            ax.plot([x1, ux], [y1, uy], color="0.7", lw=1, zorder=1)
            single = u.kind == "single_stage"
            ax.plot([ux], [uy], marker="^" if single else "D", ms=14,
                    color="tab:orange" if single else "tab:blue", zorder=3)
            ax.annotate(u.name, (ux, uy), xytext=(0, 10), textcoords="offset points",
                        ha="center", fontsize=11)
    ax.plot([], [], "^", color="tab:orange", ms=11, label="single-stage unit")
    ax.plot([], [], "D", color="tab:blue", ms=10, label="two-stage unit")
    # below the drawing, where no bus or unit is
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=2, fontsize=11, frameon=False)
    ax.set_axis_off()
    ax.margins(0.12, 0.25)
    return ax


def plot_estimates(run: MicrogridRun, estimates: dict, units, states, t_event=None,
                   t_range=None, axes=None, title=None):
    """Truth and local estimates of some states of some units (one row per unit).

    Parameters
    ----------
    run : MicrogridRun
        The truth.
    estimates : dict
        Unit name -> filter result (``.x`` of shape ``(N, n)``).
    units, states : sequence of str
        Rows (unit names) and columns (state names).
    t_event : float, optional
        Time [s] of the event, drawn as a dotted line.
    t_range : (float, float), optional
        Zoom window ``[t0, t1)`` [s].
    axes : 2-D array of Axes, optional
    title : str, optional
        Figure title; with ``t_range`` the window is appended, rounded (:func:`window_title`).
    """
    units, states = list(units), list(states)
    created = axes is None
    if created:
        _, axes = plt.subplots(len(units), len(states), figsize=(FIGURE_WIDTH, 2.0 * len(units) + 0.8),
                               sharex=True, squeeze=False, layout="constrained")
    w = np.ones(len(run.t), bool) if t_range is None else window_mask(run.t, *t_range)
    for r, name in enumerate(units):
        rec = run.unit(name)
        unit_of = get_system(rec.system).units
        for c, s in enumerate(states):
            ax = axes[r][c]
            j = rec.state_names.index(s)
            ax.plot(run.t[w], rec.x[w, j], color=color("truth"), lw=2.0, alpha=0.45, label="truth")
            ax.plot(run.t[w], estimates[name].x[w, j], color=color("estimate"), lw=0.8, ls="--",
                    label="local data-driven UKF")
            if t_event is not None:
                ax.axvline(t_event, color=color("event"), lw=0.8, ls=":", label="event")
            # four panels in a row leave about 150 px each: the quantity in words over
            # the column (two lines), the unit's name in each row's y label
            if r == 0:
                ax.set_title(column_title(s), fontsize=9)
            ax.set_ylabel(f"{name} {axis_label(s, unit_of)}")
            plain_ticks(ax, "y")
            if r == len(units) - 1:
                ax.set_xlabel("t [s]")
    fig = axes[0][0].figure
    if created:
        legend_outside(fig, loc="outside lower center", ncol=3)
    else:
        axes[0][0].legend(fontsize=8)
    if title is not None:
        fig.suptitle(window_title(title, t_range))
    return axes


def plot_bus_voltages(run: MicrogridRun, ax=None, title=None):
    """Every bus's voltage magnitude and the grid source's, against time."""
    if ax is None:
        _, ax = plt.subplots(figsize=(FIGURE_WIDTH, 3.4), layout="constrained")
    vmag = np.hypot(run.v_bus[..., 0], run.v_bus[..., 1])
    for b, name in enumerate(run.feeder.bus_names):
        ax.plot(run.t, vmag[:, b], label=name)
    ax.plot(run.t, np.hypot(*run.v_source.T), color="k", ls="--", label="grid source")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|V| [V]")
    plain_ticks(ax, "y")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    if title is not None:
        ax.set_title(title)
    return ax


#: One colour per unit in :func:`plot_nees`: matplotlib's qualitative "tab10" without its
#: brown and grey (next to red and to the bounds they read as the same line) and its
#: olive, seven colours that stay apart as thin lines.
UNIT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#e377c2", "#17becf")


def plot_nees(run: MicrogridRun, estimates: dict, t_event=None, avg=0.01, ax=None, level=0.95,
              title=None):
    """Every unit's NEES averaged over ``avg`` seconds, with the upper chi-square bound;
    each unit in its own colour (:data:`UNIT_COLORS`, then matplotlib's cycle)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(FIGURE_WIDTH, 4.0), layout="constrained")
    m = max(1, int(round(avg / run.dt)))
    units = []
    for k, (name, est) in enumerate(estimates.items()):
        c = UNIT_COLORS[k] if k < len(UNIT_COLORS) else f"C{k % 10}"
        units += ax.semilogy(run.t, np.maximum(np.convolve(est.nees, np.ones(m) / m, mode="same"), 1e-3),
                             lw=0.9, color=c, alpha=0.9, label=name)
    # the bounds of 7 and 8 states lie close together: named in the legend, not on the
    # axes, where their labels would overlap
    for n, ls in zip(sorted({e.x.shape[1] for e in estimates.values()}), ("--", "-.", ":")):
        ax.axhline(chi2_bounds(n, level=level)[1], color="k", lw=1.2, ls=ls,
                   label=f"upper {level:.0%} bound, {n} states")
    if t_event is not None:
        ax.axvline(t_event, color="0.5", lw=1.0, ls=":", label="event")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"NEES, {avg * 1e3:g} ms mean [1]")
    leg = ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=10)
    for h in leg.get_lines()[:len(units)]:
        h.set_linewidth(3.0)          # the units' colours readable in the legend
        h.set_alpha(1.0)
    if title is not None:
        ax.set_title(title)
    return ax


#: The most decades labelled on a panel of :func:`plot_nees_units` (NEES from 1 to 10^7
#: in a panel 1.6 in high: every decade labelled runs the labels together)
NEES_DECADE_LABELS = 5


def plot_nees_units(run: MicrogridRun, estimates: dict, t_event=None, avg=0.01, level=0.95,
                    title=None, ncols=2):
    """Every unit's NEES averaged over ``avg`` seconds in a small panel of its own (one
    logarithmic axis shared by all), each with the upper chi-square bound of its
    ``n`` states and the event, so that each unit's trace can be read (drawn for the
    book's column, :data:`FIGURE_WIDTH` wide, and with at most :data:`NEES_DECADE_LABELS`
    labelled decades on a panel's axis); returns the figure."""
    names = list(estimates)
    nrows = int(np.ceil(len(names) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(FIGURE_WIDTH, 1.6 * nrows + 1.0), sharex=True, sharey=True,
                             squeeze=False, layout="constrained")
    m = max(1, int(round(avg / run.dt)))
    values = []
    for k, (ax, name) in enumerate(zip(axes.ravel(), names)):
        est = estimates[name]
        v = np.maximum(np.convolve(est.nees, np.ones(m) / m, mode="same"), 1e-3)
        values.append(v)
        ax.plot(run.t, v, lw=0.8, color=UNIT_COLORS[k % len(UNIT_COLORS)], label="NEES")
        n = est.x.shape[1]
        ax.axhline(chi2_bounds(n, level=level)[1], color="k", lw=1.0, ls="--",
                   label=f"upper {level:.0%} bound of n states")
        ax.axhline(n, color="0.4", lw=0.8, ls=":", label="n (a consistent filter's mean)")
        if t_event is not None:
            ax.axvline(t_event, color=color("event"), lw=0.8, ls=":", label="event")
        ax.set_title(f"{name} (n = {n})", fontsize=9, pad=2)
    for ax in axes.ravel()[len(names):]:
        ax.set_visible(False)
    log_axis(axes[0, 0], "y", np.concatenate(values))
    axes[0, 0].yaxis.set_major_locator(LogLocator(base=10, numticks=NEES_DECADE_LABELS))
    for ax in axes[:, 0]:
        ax.set_ylabel(f"NEES, {avg * 1e3:g} ms [1]", fontsize=9)
    for j in range(ncols):
        col = [a for a in axes[:, j] if a.get_visible()]
        if col:
            col[-1].set_xlabel("t [s]")
            col[-1].xaxis.set_tick_params(labelbottom=True)
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=9)
    if title is not None:
        fig.suptitle(title, fontsize=10)
    return fig


#: the NEES summary's columns on the page (:func:`nees_styled`)
NEES_WORDS = {"upper bound": "upper bound [1]", "mean NEES before": "mean NEES before [1]",
              "mean NEES after": "mean NEES after [1]", "above bound before": "steps above the bound before [%]",
              "above bound after": "steps above the bound after [%]",
              "recovery time [s]": "last above the bound [s after the event]"}


def nees_styled(summary, caption):
    """A NEES summary (:func:`pvdse_helpers.microgrid.nees_summary`) for the page: shares in
    percent, yes/no, the columns in words; a pandas Styler."""
    t = summary.copy()
    t[["above bound before", "above bound after"]] *= 100
    if "recovered in time" in t:
        t["recovered in time"] = t["recovered in time"].map({True: "yes", False: "no"})
    return styled(t, {"n": "{:d}", "upper bound [1]": "{:.2f}", "mean NEES before [1]": "{:.3g}",
                      "mean NEES after [1]": "{:.3g}", "steps above the bound before [%]": "{:.0f}",
                      "steps above the bound after [%]": "{:.0f}",
                      "last above the bound [s after the event]": "{:.3f}"},
                  NEES_WORDS).set_caption(caption)


#: the columns of :func:`stream_styled`: ``{summary column: column on the page}``
STREAM_COLUMNS = {"error before": "error before [1]", "error after": "error after [1]",
                  "current error before": "current error before [1]",
                  "current error after": "current error after [1]",
                  "NEES/n before": "mean NEES / n before [1]",
                  "NEES/n in the transient": "mean NEES / n in the transient [1]",
                  "NEES/n after": "mean NEES / n after [1]",
                  "above bound after": "steps above the bound after [%]"}


def stream_styled(summary, caption):
    """A stream summary (:func:`pvdse_helpers.microgrid.stream_summary`) for the page:
    the streams in words, the share above the bound in percent, the columns in words; a
    pandas Styler."""
    t = summary[list(STREAM_COLUMNS)].copy()
    t["above bound after"] *= 100
    t = t.rename(index=STREAM_WORDS, level="stream")
    t.index = t.index.set_names(["measurement stream", "unit"])
    fmt = {c: "{:.3g}" for c in STREAM_COLUMNS.values()}
    fmt["steps above the bound after [%]"] = "{:.0f}"
    return styled(t, fmt, STREAM_COLUMNS).set_caption(caption)


def variants_styled(table, caption):
    """:func:`pvdse_helpers.studies.microgrid.nees_variants` for the page: the streams in
    words, the columns with their unit; a pandas Styler."""
    t = table.rename(index=STREAM_WORDS, level="stream")
    t.index = t.index.set_names(["measurement stream", "filter's model", "filter's Q"])
    return styled(t, "{:.3g}", {c: c.replace("NEES/n", "mean NEES / n") + " [1]" for c in t.columns}).set_caption(caption)
