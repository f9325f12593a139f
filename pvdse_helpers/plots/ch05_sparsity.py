"""Chapter 05's figures (the sparsity sweep)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..studies.common import ERROR_USED
from ..systems import get_system
from .style import (FIGURE_WIDTH, axis_label, legend_outside, log_axis, paper_line, plain_ticks,
                    system_title)

#: Reference lines: below gamma = 377 / 38.17 (omega_0 over 1/L) the threshold removes the
#: 1/L input terms of the inductor equations (dotted); below 4000 / 377 (1/C_f over
#: omega_0) the omega_0 coupling of the capacitor equations (dashed).
GAMMA_MARKS = ((377 / 38.17, ":", "below: 1/L input terms removed"),
               (4000 / 377, "--", r"below: $\omega_0$ coupling of the capacitors removed"))


#: the sweep table's columns in words (:func:`pvdse_helpers.plots.words`); every
#: value is a mean over the seeds but the spread and the count of diverged runs
SWEEP_COLUMNS = {
    "terms": "terms kept",
    "missing": "physical terms missing",
    "spurious": "spurious terms",
    "error_mean": "mean \u2016e\u2016/\u2016x\u2016",
    "error_std": "its std over the seeds",
    "diverged": "diverged runs",
    "gamma": "\u03b3",
}


def log_spread(mean, std):
    """The centre and the factor of a spread that reads on a log axis, from an arithmetic
    ``mean`` and ``std`` of positive values: the log-normal with that mean and std has
    log-variance ``s2 = ln(1 + (std / mean)^2)``; the centre is its geometric mean
    ``mean / sqrt(1 + (std / mean)^2)`` and the factor its geometric std ``exp(sqrt(s2))``
    (a std of zero or NaN gives the factor 1). The bars run from centre / factor to
    centre * factor, never below zero."""
    mean = np.asarray(mean, dtype=float)
    cv2 = (np.nan_to_num(np.asarray(std, dtype=float), nan=0.0) / mean) ** 2
    s2 = np.log1p(cv2)
    return mean * np.exp(-0.5 * s2), np.exp(np.sqrt(s2))


def geometric_spread(values):
    """Geometric mean and geometric-std factor of positive ``values`` (one seed each);
    one value gives the factor 1."""
    logs = np.log(np.asarray(values, dtype=float))
    sd = logs.std(ddof=1) if logs.size > 1 else 0.0
    return float(np.exp(logs.mean())), float(np.exp(sd))


def support_and_error(table, systems, n_seeds, reference=None, runs=None, error=None):
    """Nonzero terms of Xi and the filter's error over seeds against gamma, with the
    paper's best gamma (8 or 10, from the ledger) marked.

    The error is positive and drawn on a log axis, so its spread is multiplicative: the
    geometric mean over seeds with bars from it divided by to it multiplied by the
    geometric std (one std of the log error each way), which never run below zero as
    mean - std does. With ``runs`` (one row per seed) both come from the seeds; without,
    from ``error_mean`` and ``error_std`` of ``table`` through the log-normal with that
    mean and std (:func:`log_spread`). The title says which.

    Parameters
    ----------
    table : pandas.DataFrame
        Indexed by (system, gamma) with columns ``terms``, ``error_mean``, ``error_std``.
    systems : sequence of str
    n_seeds : int
        For the title.
    reference : pandas.DataFrame, optional
        Indexed by system with ``terms`` and ``error_mean``: a rule without gamma (the
        contribution rule), drawn as a horizontal line in each system's colour (at the
        geometric mean of its ``error_std`` spread, as the points).
    runs : pandas.DataFrame, optional
        One row per (system, gamma, seed) with the error column ``error``.
    error : str, optional
        The error column of ``runs`` (default the studies' ``ERROR_USED``).
    """
    if runs is not None and error is None:
        error = ERROR_USED
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 4.4), layout="constrained")
    errors = []
    for system in systems:
        t = table.loc[system]
        line, = axes[0].plot(t.index, t.terms, "o-", label=system_title(system))
        if runs is not None:
            by = runs[runs.system == system].groupby("gamma")[error]
            spread = np.array([geometric_spread(by.get_group(g)) for g in t.index])
            centre, factor = spread[:, 0], spread[:, 1]
        else:
            centre, factor = log_spread(t.error_mean, t.error_std)
        lo, hi = centre / factor, centre * factor
        axes[1].errorbar(t.index, centre, yerr=[centre - lo, hi - centre], fmt="o-",
                         capsize=3, label=system_title(system), color=line.get_color())
        errors.append(np.concatenate([lo, hi, centre]))
        if reference is not None and system in reference.index:
            r = reference.loc[system]
            r_error = log_spread(r.error_mean, r.get("error_std", np.nan))[0]
            errors.append(np.atleast_1d(r_error))
            for ax, v in ((axes[0], r.terms), (axes[1], r_error)):
                ax.axhline(float(v), color=line.get_color(), ls="-.", lw=1.2,
                           label=f"{system_title(system)}, contribution rule (no γ)")
    how = f"normalised error over {n_seeds} seeds: geometric\nmean, bars \u00d7/\u00f7 geometric std"
    if runs is None:
        how += "\n(log-normal of the seeds' mean and std)"
    axes[0].set(xlabel="sparsity factor γ [1]", ylabel=r"nonzero terms of $\Xi$ [count]",
                title="Support of the identified model")
    axes[1].set(xlabel="sparsity factor γ [1]",
                ylabel=r"time mean of $\|x - \hat{x}\| / \|x\|$ [1]")
    axes[1].set_title(how, fontsize=9)
    log_axis(axes[1], "y", np.concatenate(errors))
    for ax in axes:
        for g, ls, what in GAMMA_MARKS:
            ax.axvline(g, color="grey", ls=ls, lw=1, label=f"γ = {g:.1f}, {what}")
        paper_line(ax, "gamma.best", "best gamma", axis="x", marks=True)
    axes[0].yaxis.set_major_locator(plt.MaxNLocator(integer=True))
    # short handles and columns close together: the two columns' long entries fit the
    # figure's width (wider, the page would shrink the figure)
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8, handlelength=1.5,
                   columnspacing=1.0)
    return fig


def example_estimates(sweep, system, names, gammas, state="I1d"):
    """Truth and data-driven estimate of one state, one panel per gamma.

    Parameters
    ----------
    sweep : pvdse_helpers.studies.StudySweep
        Its ``examples[(system, gamma)] = (t, x, x_hat)``.
    system : str
    names : sequence of str
        The system's state names.
    gammas : sequence of float
        One panel each.
    state : str
    """
    fig, axes = plt.subplots(1, len(gammas), figsize=(FIGURE_WIDTH, 3.4), sharey=True, squeeze=False,
                             layout="constrained")
    axes = axes[0]
    j = list(names).index(state)
    for ax, g in zip(axes, gammas):
        ax.set(xlabel="t [s]")
        if (system, g) not in sweep.examples:
            ax.set_title(f"γ = {g:g}: filter diverged or not swept")
            continue
        t, x, xh = sweep.examples[(system, g)]
        ax.plot(t, x[:, j], label="truth", lw=2.0, color="k", alpha=0.45)
        ax.plot(t, xh[:, j], "--", label="data-driven UKF", lw=0.9, color="C1")
        ax.set(title=f"{system_title(system)}, γ = {g:g}")
    axes[0].set_ylabel(axis_label(state, get_system(system).units))
    plain_ticks(axes[0], "y")
    legend_outside(fig, loc="outside lower center", ncol=2)
    return fig
