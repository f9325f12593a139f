"""Chapter 11's figures: the filter's estimates of the unmeasured states against the record."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import FIGURE_WIDTH, axis_label, color, legend_outside, quantity_title


def unmeasured(t, x_record, x_estimate, states, measured, units, max_points=4000):
    """One row per unmeasured state: the record's values and the filter's estimate (left)
    and the estimate's error against the record (right), drawn for the book's column
    (7 in wide)."""
    names = [s for s in states if s not in measured]
    n = len(names)
    fig, axes = plt.subplots(n, 2, figsize=(FIGURE_WIDTH, 1.6 * n + 0.6), sharex=True, squeeze=False,
                             layout="constrained")
    step = max(1, int(np.ceil(len(t) / max_points)))
    sl = slice(None, None, step)
    for i, s in enumerate(names):
        j = states.index(s)
        ax, ae = axes[i]
        ax.plot(t[sl], x_record[sl, j], color=color("truth"), lw=0.8, label="record")
        ax.plot(t[sl], x_estimate[sl, j], color=color("estimate"), lw=0.9, label="estimate")
        ax.set_title(quantity_title(s, units), fontsize=9)
        ax.set_ylabel(axis_label(s, units))
        ae.plot(t[sl], (x_estimate - x_record)[sl, j], color=color("estimate"), lw=0.7)
        ae.axhline(0.0, color="0.5", lw=0.6)
        ae.set_title(f"estimate − record [{units.get(s, '')}]", fontsize=9)
        ae.set_ylabel(f"error [{units.get(s, '')}]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    legend_outside(fig, *axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=2)
    fig.suptitle("Unmeasured states: the record and the filter's estimate", fontsize=10)
    return fig
