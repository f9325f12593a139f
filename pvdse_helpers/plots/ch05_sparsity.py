"""Chapter 05's figures (the sparsity sweep)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .style import axis_label, legend_outside, log_axis, paper_line, plain_ticks, system_title

#: Reference lines: below gamma = 377 / 38.17 (omega_0 over 1/L) the threshold removes the
#: 1/L input terms of the inductor equations (dotted); below 4000 / 377 (1/C_f over
#: omega_0) the omega_0 coupling of the capacitor equations (dashed).
GAMMA_MARKS = ((377 / 38.17, ":", "below: 1/L input terms removed"),
               (4000 / 377, "--", "below: omega0 coupling of the capacitors removed"))


def support_and_error(table, systems, n_seeds, reference=None):
    """Nonzero terms of Xi and the filter's error (mean and std over seeds) against gamma,
    with the paper's best gamma (8 or 10, from the ledger) marked.

    Parameters
    ----------
    table : pandas.DataFrame
        Indexed by (system, gamma) with columns ``terms``, ``error_mean``, ``error_std``.
    systems : sequence of str
    n_seeds : int
        For the title.
    reference : pandas.DataFrame, optional
        Indexed by system with ``terms`` and ``error_mean``: a rule without gamma (the
        contribution rule), drawn as a horizontal line in each system's colour.
    """
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), layout="constrained")
    errors = []
    for system in systems:
        t = table.loc[system]
        line, = axes[0].plot(t.index, t.terms, "o-", label=system_title(system))
        std = t.error_std.fillna(0)
        axes[1].errorbar(t.index, t.error_mean, yerr=std, fmt="o-", capsize=3,
                         label=system_title(system), color=line.get_color())
        errors.append(np.concatenate([t.error_mean + std, t.error_mean]))
        if reference is not None and system in reference.index:
            r = reference.loc[system]
            errors.append(np.atleast_1d(r.error_mean))
            for ax, v in ((axes[0], r.terms), (axes[1], r.error_mean)):
                ax.axhline(v, color=line.get_color(), ls="-.", lw=1.2,
                           label=f"{system_title(system)}, contribution rule (no gamma)")
    axes[0].set(xlabel="sparsity factor gamma [1]", ylabel="nonzero terms of Xi [count]",
                title="Support of the identified model")
    axes[1].set(xlabel="sparsity factor gamma [1]", ylabel="mean ||x - x_hat|| / ||x|| [1]",
                title=f"DSE error (mean and std over {n_seeds} seeds)")
    log_axis(axes[1], "y", np.concatenate(errors))
    for ax in axes:
        for g, ls, what in GAMMA_MARKS:
            ax.axvline(g, color="grey", ls=ls, lw=1, label=f"gamma = {g:.1f}, {what}")
        paper_line(ax, "gamma.best", "best gamma", axis="x", marks=True)
    axes[0].yaxis.set_major_locator(plt.MaxNLocator(integer=True))
    legend_outside(fig, loc="outside lower center", ncol=3)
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
    from ..systems import get_system

    fig, axes = plt.subplots(1, len(gammas), figsize=(12, 3.6), sharey=True, squeeze=False,
                             layout="constrained")
    axes = axes[0]
    j = list(names).index(state)
    for ax, g in zip(axes, gammas):
        ax.set(xlabel="t [s]")
        if (system, g) not in sweep.examples:
            ax.set_title(f"gamma = {g:g}: filter diverged or not swept")
            continue
        t, x, xh = sweep.examples[(system, g)]
        ax.plot(t, x[:, j], label="truth", lw=2.0, color="k", alpha=0.45)
        ax.plot(t, xh[:, j], "--", label="data-driven UKF", lw=0.9, color="C1")
        ax.set(title=f"{system_title(system)}, gamma = {g:g}")
    axes[0].set_ylabel(axis_label(state, get_system(system).units))
    plain_ticks(axes[0], "y")
    legend_outside(fig, loc="outside right upper")
    return fig
