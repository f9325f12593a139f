"""Chapter 03's figures (observability)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import FIGURE_WIDTH, CYCLE, color, legend_outside, system_title

#: How the local-observability lines are drawn: the identified model and the exact one
#: often give the same values, so the identified model's line is wide and pale
#: underneath and the other thin and dashed on top of it (both show where they agree);
#: a measurement set has one colour in both.
IDENTIFIED = dict(ls="-", lw=4.0, alpha=0.35, marker="o", ms=7, zorder=2)
OTHER = dict(ls="--", lw=1.1, marker=".", ms=5, zorder=3)

#: Singular values at or below this are drawn on it (a log axis has no zero).
FLOOR = 1e-20


def _words(label):
    """A case label with its system's name in words: ``"single_stage, [Vod]"`` ->
    ``"Single-stage system, [Vod]"``."""
    head, sep, tail = label.partition(",")
    words = {"ac": "ac subsystem", "single_stage": system_title("single_stage"),
             "two_stage": system_title("two_stage")}
    return words.get(head, head) + sep + tail


def singular_values(cases, rtol):
    """Singular values of the normalised observability matrices, one line per case.

    Parameters
    ----------
    cases : dict
        ``{label: rank test result}`` with ``singular_values``, ``n`` and ``rank``
        (:func:`pvdse_helpers.observability.rank_test`).
    rtol : float
        The rank tolerance, drawn as a reference line.
    """
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 4.2), layout="constrained")
    for i, (label, r) in enumerate(cases.items()):
        sv = np.maximum(r.singular_values[:r.n], FLOOR)
        # each case's markers smaller and its line thinner than the one before, drawn on
        # top of it: cases with the same values stay visible as rings
        ax.semilogy(np.arange(1, len(sv) + 1), sv, "o-", ms=max(3.0, 10.0 - 1.6 * i),
                    lw=max(0.8, 2.6 - 0.4 * i), zorder=2 + i,
                    label=f"{_words(label)}: rank {r.rank}/{r.n}")
    ax.axhline(rtol, color=color("reference"), ls="--", lw=1, label=f"rank tolerance {rtol:g}")
    ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    ax.set_xlabel("singular value, largest first [index]")
    ax.set_ylabel("singular value / largest [1]")
    ax.set_title("Singular values of the normalised observability matrices")
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8)
    return fig


def local_observability(traj_res, systems, rtol):
    """Smallest relative singular value of the local observability matrix along the
    trajectory, one panel per system, one line per (model, measurement).

    Parameters
    ----------
    traj_res : dict
        ``{(system, model label, measured names): result}`` with ``t`` and ``smallest``
        (:func:`pvdse_helpers.observability.trajectory_observability`).
    systems : sequence of str
    rtol : float
    """
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.8), sharey=True, layout="constrained")
    sets = list(dict.fromkeys(ms for (_, _, ms) in traj_res))      # one colour per measurement
    floored = False
    for ax, name in zip(axes, systems):
        for (nm, label, ms), r in traj_res.items():
            if nm != name:
                continue
            style = IDENTIFIED if label == "identified" else OTHER
            ax.semilogy(r.t, np.maximum(r.smallest, FLOOR), color=CYCLE[sets.index(ms) % len(CYCLE)],
                        label=f"{label}, [{', '.join(ms)}]", **style)
            floored |= bool(np.any(np.asarray(r.smallest) <= FLOOR))
        ax.axhline(rtol, color=color("reference"), ls=":", lw=1, label=f"rank tolerance {rtol:g}")
        ax.set_title(system_title(name))
        ax.set_xlabel("window start t [s]")
    axes[0].set_ylabel("smallest / largest singular value [1]")
    if floored:
        for ax in axes:
            ax.annotate("numerically zero (drawn at the floor)", (0.5, FLOOR),
                        xycoords=("axes fraction", "data"), xytext=(0, 8),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8,
                        color=color("reference"))
    fig.suptitle("Local observability of the Euler model along an excited trajectory")
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8)
    return fig
