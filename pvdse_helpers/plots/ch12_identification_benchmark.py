"""Chapter 12's figures: the success frontiers of the support rules over noise and sample
interval, the book's plants and pysindy's systems side by side."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..numtext import counted
from .style import FIGURE_WIDTH, CYCLE, legend_outside

#: x-axis label of each (axis, family); the plants' interval in ms (base 1e-4 s)
_XLABEL = {("noise", "pv"): "noise std [A or V]",
           ("noise", "ode"): "noise std / state std [1]",
           ("interval", "pv"): "sample interval [ms]",
           ("interval", "ode"): "sample interval / base interval [1]",
           ("length", "pv"): "record length [s]",
           ("length", "ode"): "record length / base length [1]"}
_TITLE = {"pv": "The book's plants", "ode": "pysindy's standard systems"}
#: vertical offset between the lines of successive methods, so that equal rates stay visible
OFFSET = 0.012
_MARKERS = "osD^vP*Xh"


def _ticks(axis, family, levels):
    if axis == "interval" and family == "pv":
        return [f"{0.1 * k:g}" for k in levels]
    if axis == "length" and family == "pv":
        return [f"{0.5 * f:g}" for f in levels]
    return [f"{v:g}" for v in levels]


def frontier(heads, axis, names):
    """Success rate against one axis, one line per method, one panel per family.

    Parameters
    ----------
    heads : dict
        ``{family: headline}`` (:func:`pvdse_helpers.studies.benchmark.headline`), family
        ``"pv"`` and/or ``"ode"``.
    axis : {"noise", "interval", "length"}
    names : dict
        Method name -> words for the legend (``benchmark.BENCHMARK_METHOD_WORDS``).

    Returns
    -------
    matplotlib.figure.Figure
        The book's column wide (:data:`~pvdse_helpers.plots.style.FIGURE_WIDTH`). The levels
        sit at even positions (noise 0 included), labelled with their values; successive
        methods' lines are offset by :data:`OFFSET` so that equal rates stay visible.
    """
    fams = [f for f in ("pv", "ode") if f in heads]
    fig, axes = plt.subplots(1, len(fams), figsize=(FIGURE_WIDTH, 3.6), sharey=True, squeeze=False,
                             layout="constrained")
    methods = [m for m in names if any(m in heads[f]["rates"] for f in fams)]
    for ax, fam in zip(axes[0], fams):
        h = heads[fam]
        pos = np.arange(len(h["levels"]))
        for i, m in enumerate(methods):
            if m not in h["rates"]:
                continue
            book = m in ("contribution", "algorithm1")
            shift = OFFSET * (i - (len(methods) - 1) / 2)
            ax.plot(pos, np.asarray(h["rates"][m]) + shift, marker=_MARKERS[i % len(_MARKERS)], ms=4 if book else 3,
                    lw=2.0 if book else 1.0, color=CYCLE[i % len(CYCLE)], label=names.get(m, m),
                    zorder=3 if book else 2)
        ax.set_xticks(pos, _ticks(axis, fam, h["levels"]))
        ax.set_xlabel(_XLABEL[(axis, fam)])
        ax.set_ylim(-0.08, 1.08)
        ax.set_title(f"{_TITLE[fam]}\n{counted(h['systems'], 'system')}, {counted(h['records'][0], 'record')} per level",
                     fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("success rate [1]")
    legend_outside(fig, loc="outside lower center", ncol=3, fontsize=8)
    what = {"noise": "noise", "interval": "sample interval", "length": "record length"}[axis]
    fig.suptitle(f"Exact support within 5 %: share of records against the {what}", fontsize=10)
    return fig
