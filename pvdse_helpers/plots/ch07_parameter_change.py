"""Chapter 07's figures (the grid-resistance change and the re-identification)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..metrics import relative_error_series


def _unit(name):
    return "A" if name.startswith("I") else "V"


def states_around_step(case, names, t_step, window, Rg_before, Rg_after,
                       show=("Iod", "Ioq", "I1d", "Vdc"), before=0.5):
    """Truth and the three filters' estimates of four states from ``before`` s ahead of
    the step, the data-collection window shaded.

    Parameters
    ----------
    case : pvdse_helpers.studies.RgCase
    names : sequence of str
        The system's state names.
    t_step, window : float
        Step time and collection window [s].
    Rg_before, Rg_after : float
        For the title [ohm].
    """
    names = list(names)
    sel = case.t >= max(0.0, t_step - before)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for ax, nm in zip(axes.flat, show):
        j = names.index(nm)
        ax.plot(case.t[sel], case.x[sel, j], color="k", lw=1.6, label="truth")
        for (label, xh), st in zip(case.estimates.items(), ("-", ":", "--")):
            ax.plot(case.t[sel], xh[sel, j], st, lw=1.1, label=label)
        ax.axvspan(t_step, t_step + window, color="orange", alpha=0.15)
        ax.set(ylabel=f"{nm} [{_unit(nm)}]")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{case.system}: Rg {Rg_before:g} -> {Rg_after:g} ohm at {t_step:g} s "
                 "(shaded: data collection)")
    fig.tight_layout()
    return fig


def error_series(cases, t_step, window, every=20):
    """``||x - x_hat|| / ||x||`` of every filter over time, one panel per system
    (every ``every``-th sample drawn)."""
    systems = list(cases)
    fig, axes = plt.subplots(1, len(systems), figsize=(5.5 * len(systems), 3.8), sharey=True,
                             squeeze=False)
    for ax, system in zip(axes[0], systems):
        c = cases[system]
        k = slice(None, None, every)
        for label, xh in c.estimates.items():
            ax.plot(c.t[k], relative_error_series(c.x, xh)[k], lw=0.8, label=label)
        ax.axvline(t_step, color="grey", ls=":")
        ax.axvline(t_step + window, color="grey", ls="--")
        ax.set(yscale="log", xlabel="t [s]", title=system)
    axes[0, 0].set_ylabel("||x - x_hat|| / ||x||")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def reidentification(study, system):
    """The re-identified Rg's error and the filter's error against the excitation factor.

    Parameters
    ----------
    study : pandas.DataFrame
        From :func:`pvdse_helpers.studies.reidentification_study`.
    system : str
        For the title.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for source, grp in study.groupby("source"):
        axes[0].plot(grp.level, grp.Rg_rel_error * 100, "o-", label=source)
        lost = grp[grp.Rg.isna()]
        axes[0].plot(lost.level, np.full(len(lost), 100.0), "x", color="red", ms=9)
        axes[1].plot(grp.level, grp.filter_error, "o-", label=f"re-identified from the {source}")
    axes[1].axhline(study.stale_filter_error.iloc[0], color="k", ls=":", label="stale physics")
    axes[0].set(xlabel="excitation factor", ylabel="|Rg error| [%]", yscale="log",
                title=f"Re-identified Rg ({system}); x: no Rg term")
    axes[1].set(xlabel="excitation factor in the window", ylabel="mean ||x - x_hat|| / ||x||",
                yscale="log", title="UKF with that model, excited check record")
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    return fig
