"""Chapter 06's figures (the noise sweep)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def error_against_sigma(runs, summary, error, n_seeds):
    """Every seed's error (grey dots) and the mean and std over seeds against sigma.

    Parameters
    ----------
    runs : pandas.DataFrame
        One row per (sigma, seed) with column ``error``.
    summary : pandas.DataFrame
        Indexed by sigma, with ``mean`` and ``std``.
    error : str
        The error column drawn.
    n_seeds : int
    """
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for s, grp in runs.groupby("sigma"):
        ax.plot(np.full(len(grp), s), grp[error], ".", color="grey", alpha=0.5)
    ax.errorbar(summary.index, summary["mean"], yerr=summary["std"].fillna(0), fmt="o-", capsize=4,
                label=f"mean and std over {n_seeds} seeds")
    ax.set(xscale="log", yscale="log", xlabel="sigma (Q = sigma I) [A^2, V^2 per step]",
           ylabel="mean ||x - x_hat|| / ||x||", title="Data-driven DSE error against process noise")
    ax.legend()
    fig.tight_layout()
    return fig


def example_estimate(t, x, x_hat, names, sigma, states=("I1d", "Vdc")):
    """Truth and data-driven estimate of two states at one sigma."""
    fig, axes = plt.subplots(1, len(states), figsize=(11, 3.6))
    for ax, nm in zip(axes, states):
        j = list(names).index(nm)
        ax.plot(t, x[:, j], lw=0.8, label="truth")
        ax.plot(t, x_hat[:, j], lw=0.8, label="data-driven UKF")
        ax.set(xlabel="t [s]", ylabel=f"{nm} [{'A' if nm.startswith('I') else 'V'}]",
               title=f"sigma = {sigma:g}")
    axes[0].legend()
    fig.tight_layout()
    return fig
