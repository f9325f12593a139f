"""Chapter 06's figures (the noise sweep)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..streams import STREAM_WORDS
from .style import (FIGURE_WIDTH, axis_label, legend_outside, log_axis, paper_line, plain_ticks,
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
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 4.0), layout="constrained")
    for k, (s, grp) in enumerate(runs.groupby("sigma")):
        ax.plot(np.full(len(grp), s), grp[error], ".", color="grey", alpha=0.5,
                label="one seed" if k == 0 else None)
    std = summary["std"].fillna(0)
    ax.errorbar(summary.index, summary["mean"], yerr=std, fmt="o-", capsize=4,
                label=f"mean and std over {n_seeds} seeds")
    lines = paper_line(ax, "noise.max_error", "error at most")
    ax.set(xlabel="σ (Q = σ I) [A², V² per step]",
           ylabel=r"mean $\|x - \hat{x}\| \,/\, \|x\|$ [1]", title="Data-driven filter: error against process noise")
    log_axis(ax, "x", summary.index.to_numpy(), margin=0.25, at_values=True)
    log_axis(ax, "y", np.concatenate([runs[error].to_numpy(), (summary["mean"] + std).to_numpy(),
                                      (summary["mean"] - std).to_numpy(),
                                      [ln.get_ydata()[0] for ln in lines]]))
    legend_outside(fig, loc="outside lower center", ncol=3)
    return fig


def example_estimate(t, x, x_hat, names, sigma, states=("I1d", "Vdc")):
    """Truth and data-driven estimate of two states at one sigma."""
    fig, axes = plt.subplots(1, len(states), figsize=(FIGURE_WIDTH, 3.4), squeeze=False, layout="constrained")
    for ax, nm in zip(axes[0], states):
        j = list(names).index(nm)
        ax.plot(t, x[:, j], lw=1.0, color="k", alpha=0.45, label="truth")   # noisy: thin
        ax.plot(t, x_hat[:, j], lw=0.8, color="C1", label="data-driven UKF")
        ax.set(xlabel="t [s]", ylabel=axis_label(nm, {nm: unit_of(nm)}), title=quantity_title(nm))
        plain_ticks(ax, "y")
    fig.suptitle(f"Process noise \u03c3 = {sigma:g}: truth and data-driven estimate")
    legend_outside(fig, axes[0, 0].get_lines(), [ln.get_label() for ln in axes[0, 0].get_lines()],
                   loc="outside lower center", ncol=2)
    return fig


#: How each stream's line is drawn (the paper's stream solid and thick)
STREAM_MARKERS = {"every_step": "s", "pmu_interpolated": "o", "pmu_causal": "^", "pmu_hold": "v"}


def error_against_sigma_by_stream(runs, error, headline=("pmu_interpolated", "sensor")):
    """The Monte-Carlo mean error against sigma, one line per (stream, R model) of a
    :func:`pvdse_helpers.studies.noise.noise_stream_sweep`, with the standard deviation
    over the seeds as error bars and the paper's bound (from the ledger) as a line; the
    paper's set-up (``headline``) drawn thick, the R model with the stream's error dashed.

    Parameters
    ----------
    runs : pandas.DataFrame
        The sweep's runs (columns sigma, stream, R_model, variant and ``error``).
    error : str
        The error column drawn.
    headline : (str, str)
        The (stream, R model) drawn thick.
    """
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 4.2), layout="constrained")
    values = [runs[error].to_numpy()]
    for k, ((stream, r_model), grp) in enumerate(runs.groupby(["stream", "R_model"], sort=False)):
        g = grp.groupby("sigma")[error]
        mean, std = g.mean(), g.std().fillna(0)
        head = (stream, r_model) == tuple(headline)
        ax.errorbar(mean.index, mean, yerr=std, marker=STREAM_MARKERS.get(stream, "o"),
                    ls="-" if r_model == "sensor" else "--", lw=2.2 if head else 1.1, capsize=3,
                    ms=6 if head else 4, zorder=4 if head else 3,
                    label=STREAM_WORDS[stream] + ("" if r_model == "sensor" else ", R with its error")
                    + (": the paper's set-up" if head else ""))
        values.append((mean + std).to_numpy())
    lines = paper_line(ax, "noise.max_error", "error at most")
    values.append([ln.get_ydata()[0] for ln in lines])
    ax.set(xlabel="σ (Q = σ I) [A², V² per step]",
           ylabel=r"mean $\|x - \hat{x}\| \,/\, \|x\|$ [1]",
           title="Data-driven filter: error against process noise, by stream")
    sig = np.sort(runs["sigma"].unique())
    log_axis(ax, "x", sig[sig > 0], margin=0.25, at_values=True)
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in values])
    log_axis(ax, "y", v[np.isfinite(v) & (v > 0)])
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize="small")
    return fig


def stream_table(runs, error, groups=("currents", "Vod, Voq", "Vdc")):
    """Per σ and (stream, R model), in words with units: the Monte-Carlo mean and standard
    deviation of ``error``, the share of each state group in the squared error, the mean
    NIS (3 measurements), the NIS's autocorrelation time, the filters the NIS health
    verdict passes, and the stream's own error (RMS on the noise-free record)."""
    channels = [c.replace("stream error std ", "") for c in runs.columns if c.startswith("stream error std ")]
    g = runs.groupby(["sigma", "variant"], sort=False)
    out = pd.DataFrame({
        "mean error [1]": g[error].mean(), "std over the seeds [1]": g[error].std(),
        **{f"share of {grp} in ‖e‖² [%]": 100 * g[f"share {grp}"].mean() for grp in groups},
        "mean NIS [1]": g["mean NIS"].mean(),
        "NIS autocorrelation time [steps]": g["NIS tau"].mean(),
        "healthy (NIS) [seeds]": g["healthy"].sum().astype(int).astype(str) + " of " + g["healthy"].size().astype(str),
        **{f"stream's own error on {c}, RMS [V]": g[f"stream error std {c}"].mean() for c in channels},
    })
    return out.rename_axis(["σ [A², V² per step]", "measurement stream; R"])
