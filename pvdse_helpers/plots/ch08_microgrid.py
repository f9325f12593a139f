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

from ..metrics import chi2_bounds
from .style import axis_label, color, legend_outside, plain_ticks, quantity_title, window_title
from ..systems import get_system
from ..timeseries import window_mask

if TYPE_CHECKING:                 # annotations only: no run-time dependency on the science
    from .feeder import Feeder
    from .result import MicrogridRun


__all__ = ["plot_feeder", "plot_estimates", "plot_bus_voltages", "plot_nees", "window_title"]


def plot_feeder(feeder: Feeder, ax=None):
    """Draw the feeder (grid, buses, branches with their R in \u03a9 and L in mH, units)
    with matplotlib; returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(11, 5.0))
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
            ux = x1 + 0.28 * (j - (len(here) - 1) / 2)
            uy = y1 + 0.45
            ax.plot([x1, ux], [y1, uy], color="0.7", lw=1, zorder=1)
            single = u.kind == "single_stage"
            ax.plot([ux], [uy], marker="^" if single else "D", ms=14,
                    color="tab:orange" if single else "tab:blue", zorder=3)
            ax.annotate(u.name, (ux, uy), xytext=(0, 10), textcoords="offset points",
                        ha="center", fontsize=11)
    ax.plot([], [], "^", color="tab:orange", ms=11, label="single-stage unit")
    ax.plot([], [], "D", color="tab:blue", ms=10, label="two-stage unit")
    ax.legend(loc="lower right", fontsize=11, frameon=False)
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
        _, axes = plt.subplots(len(units), len(states), figsize=(3.3 * len(states), 2.4 * len(units) + 0.8),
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
            ax.set_title(quantity_title(s, unit_of, prefix=name), fontsize=9)
            ax.set_ylabel(axis_label(s, unit_of))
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
        _, ax = plt.subplots(figsize=(9, 3.4), layout="constrained")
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
        _, ax = plt.subplots(figsize=(11, 4.2), layout="constrained")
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
