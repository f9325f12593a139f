"""Chapter 05's figures (the sparsity sweep)."""
from __future__ import annotations

import matplotlib.pyplot as plt

#: Reference lines: below gamma = 377 / 38.17 (omega_0 over 1/L) the threshold removes the
#: 1/L input terms of the inductor equations (dotted); below 4000 / 377 (1/C_f over
#: omega_0) the omega_0 coupling of the capacitor equations (dashed).
GAMMA_MARKS = ((377 / 38.17, ":"), (4000 / 377, "--"))


def support_and_error(table, systems, n_seeds, reference=None):
    """Nonzero terms of Xi and the filter's error (mean and std over seeds) against gamma.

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
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for system in systems:
        t = table.loc[system]
        line, = axes[0].plot(t.index, t.terms, "o-", label=system)
        axes[1].errorbar(t.index, t.error_mean, yerr=t.error_std.fillna(0), fmt="o-", capsize=3,
                         label=system, color=line.get_color())
        if reference is not None and system in reference.index:
            r = reference.loc[system]
            for ax, v in ((axes[0], r.terms), (axes[1], r.error_mean)):
                ax.axhline(v, color=line.get_color(), ls="-.", lw=1.2,
                           label=f"{system}, contribution rule (no gamma)")
    axes[0].set(xlabel="sparsity factor gamma [1]", ylabel="nonzero terms of Xi [count]",
                title="Support of the identified model")
    axes[1].set(xlabel="sparsity factor gamma [1]", ylabel="mean ||x - x_hat|| / ||x|| [1]", yscale="log",
                title=f"DSE error (mean and std over {n_seeds} seeds)")
    for ax in axes:
        for g, ls in GAMMA_MARKS:
            ax.axvline(g, color="grey", ls=ls, lw=1)
        ax.legend()
    fig.tight_layout()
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
    fig, axes = plt.subplots(1, len(gammas), figsize=(11, 3.6), sharey=True)
    j = list(names).index(state)
    for ax, g in zip(axes, gammas):
        if (system, g) not in sweep.examples:
            ax.set_title(f"gamma = {g:g}: filter diverged or not swept")
            continue
        t, x, xh = sweep.examples[(system, g)]
        ax.plot(t, x[:, j], label="truth", lw=1.5)
        ax.plot(t, xh[:, j], "--", label="data-driven UKF", lw=1.2)
        ax.set(xlabel="t [s]", title=f"{system}, gamma = {g:g}")
    axes[0].set_ylabel(f"{state} [A]" if state.startswith("I") else f"{state} [V]")
    axes[0].legend()
    fig.tight_layout()
    return fig
