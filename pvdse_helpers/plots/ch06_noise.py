"""Chapter 06's figures (the noise sweep)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import (axis_label, legend_outside, log_axis, paper_line, plain_ticks,
                    quantity_title, unit_of)


#: :func:`pvdse_helpers.studies.summarise`'s columns as the chapter's table names them
SUMMARY_COLUMNS = {"mean": "mean error [1]", "std": "std over the seeds [1]",
                   "sem": "standard error of the mean [1]", "min": "smallest [1]",
                   "max": "largest [1]", "count": "seeds", "n_diverged": "diverged"}


def summary_table(summary):
    """The noise sweep's summary per sigma (:func:`pvdse_helpers.studies.summarise`) for
    the page: its columns and its index in words, with units."""
    out = summary.rename(columns=SUMMARY_COLUMNS)
    return out.rename_axis("σ (Q = σ I) [A², V² per step]")


def error_against_sigma(runs, summary, error, n_seeds):
    """Every seed's error (grey dots) and the mean and std over seeds against sigma, with
    the paper's worst-case error (at most 0.004, from the ledger) as a line.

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
    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    for k, (s, grp) in enumerate(runs.groupby("sigma")):
        ax.plot(np.full(len(grp), s), grp[error], ".", color="grey", alpha=0.5,
                label="one seed" if k == 0 else None)
    std = summary["std"].fillna(0)
    ax.errorbar(summary.index, summary["mean"], yerr=std, fmt="o-", capsize=4,
                label=f"mean and std over {n_seeds} seeds")
    lines = paper_line(ax, "noise.max_error", "error at most")
    ax.set(xlabel="σ (Q = σ I) [A², V² per step]",
           ylabel=r"mean $\|x - \hat{x}\| \,/\, \|x\|$ [1]", title="Data-driven DSE error against process noise")
    log_axis(ax, "x", summary.index.to_numpy(), margin=0.25, at_values=True)
    log_axis(ax, "y", np.concatenate([runs[error].to_numpy(), (summary["mean"] + std).to_numpy(),
                                      (summary["mean"] - std).to_numpy(),
                                      [ln.get_ydata()[0] for ln in lines]]))
    legend_outside(fig, loc="outside right upper")
    return fig


def example_estimate(t, x, x_hat, names, sigma, states=("I1d", "Vdc")):
    """Truth and data-driven estimate of two states at one sigma."""
    fig, axes = plt.subplots(1, len(states), figsize=(12, 3.6), squeeze=False, layout="constrained")
    for ax, nm in zip(axes[0], states):
        j = list(names).index(nm)
        ax.plot(t, x[:, j], lw=1.0, color="k", alpha=0.45, label="truth")   # noisy: thin
        ax.plot(t, x_hat[:, j], lw=0.8, color="C1", label="data-driven UKF")
        ax.set(xlabel="t [s]", ylabel=axis_label(nm, {nm: unit_of(nm)}), title=quantity_title(nm))
        plain_ticks(ax, "y")
    fig.suptitle(f"Process noise \u03c3 = {sigma:g}: truth and data-driven estimate")
    legend_outside(fig, axes[0, 0].get_lines(), [ln.get_label() for ln in axes[0, 0].get_lines()],
                   loc="outside right upper")
    return fig
