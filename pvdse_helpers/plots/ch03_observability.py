"""Chapter 03's figures (observability)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import color, legend_outside, system_title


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
    fig, ax = plt.subplots(figsize=(9, 3.6), layout="constrained")
    for label, r in cases.items():
        sv = np.maximum(r.singular_values[:r.n], 1e-20)
        ax.semilogy(np.arange(1, len(sv) + 1), sv, "o-", label=f"{label}: rank {r.rank}/{r.n}")
    ax.axhline(rtol, color=color("reference"), ls="--", lw=1, label=f"rtol = {rtol:g}")
    ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    ax.set_xlabel("singular value, largest first [index]")
    ax.set_ylabel("singular value / largest [1]")
    ax.set_title("Singular values of the normalised observability matrices")
    legend_outside(fig, loc="outside right upper", fontsize=7)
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
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6), sharey=True, layout="constrained")
    for ax, name in zip(axes, systems):
        for (nm, label, ms), r in traj_res.items():
            if nm != name:
                continue
            ls = "-" if label == "identified" else "--"
            ax.semilogy(r.t, np.maximum(r.smallest, 1e-20), ls, marker=".",
                        label=f"{label}, [{', '.join(ms)}]")
        ax.axhline(rtol, color=color("reference"), ls=":", lw=1, label=f"rtol = {rtol:g}")
        ax.set_title(system_title(name))
        ax.set_xlabel("window start t [s]")
    axes[0].set_ylabel("smallest / largest singular value [1]")
    fig.suptitle("Local observability of the Euler model along an excited trajectory")
    legend_outside(fig, loc="outside lower center", ncol=3, fontsize=7)
    return fig
