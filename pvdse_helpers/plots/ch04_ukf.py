"""Chapter 04's figures (the unscented Kalman filter on the identified model)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..metrics import chi2_bounds, relative_error_series
from .states import plot_states
from .style import color


def _as_run(t, X, names):
    return {"t": t, **{s: X[:, i] for i, s in enumerate(names)}}


def states(system, truth, x_data_driven, x_physics, t_range=None, events=(), pmu=False):
    """True states and the two filters' estimates, one panel per state (the paper's Fig. 4).

    Parameters
    ----------
    system : pvdse_helpers.systems.System
    truth : pvdse_helpers.simulate.SimResult
    x_data_driven, x_physics : ndarray, shape (N, n)
        The estimates [A, V].
    t_range : (float, float), optional
        Time window [s].
    events : sequence of float
        Event times marked [s].
    pmu : bool
        Whether the measurements were PMU-rate (for the title).
    """
    runs = {"truth": _as_run(truth.t, truth.x, system.states),
            "estimate": _as_run(truth.t, x_data_driven, system.states),
            "physics": _as_run(truth.t, x_physics, system.states)}
    fig = plot_states(runs, names=system.states, units=system.units, t_range=t_range,
                      styles={"truth": {"lw": 2.2}, "estimate": {"lw": 1.0},
                              "physics": {"lw": 0.8, "ls": "--"}},
                      events=events)
    leg = fig.axes[0].get_legend()
    if leg is not None:
        leg.remove()
    fig.legend(fig.axes[0].get_lines()[:3], ["truth", "data-driven UKF", "physics UKF"],
               loc="upper center", ncol=3, bbox_to_anchor=(0.5, 1.0))
    fig.suptitle(f"{system.name}: true and estimated states "
                 f"({'PMU-rate' if pmu else 'every-step'} measurements)", y=1.04)
    return fig


def error_series(truths, runs, burn_in):
    """``||x - x_hat|| / ||x||`` of both filters over time, one panel per system.

    Parameters
    ----------
    truths : dict
        ``{system name: SimResult}``.
    runs : dict
        ``{(system name, "data-driven" | "physics"): UKFResult}``.
    burn_in : float
        Marked [s].
    """
    fig, axes = plt.subplots(1, len(truths), figsize=(11, 3.4), sharey=True)
    for ax, (name, tr) in zip(axes, truths.items()):
        for label, role in (("data-driven", "estimate"), ("physics", "physics")):
            ax.semilogy(tr.t, relative_error_series(tr.x, runs[(name, label)].x), color=color(role),
                        lw=0.8, label=label)
        ax.axvline(burn_in, color=color("reference"), ls=":", lw=1)
        ax.set_title(name)
        ax.set_xlabel("t [s]")
    axes[0].set_ylabel("||x - x_hat|| / ||x||")
    axes[0].legend()
    fig.tight_layout()
    return fig


def consistency(cons, n_states, t):
    """NEES and NIS averaged over runs against their 95 % chi-square bounds.

    Parameters
    ----------
    cons : dict
        ``{(system name, filter label): {"nees": [array], "nis": [array]}}``.
    n_states : dict
        ``{system name: n}``, the NEES degrees of freedom (the NIS has 3).
    t : ndarray
        Time of the consistency runs [s].
    """
    fig, axes = plt.subplots(2, 2, figsize=(11, 5.6), sharex=True)
    for j, name in enumerate(n_states):
        for i, (key, dof) in enumerate((("nees", n_states[name]), ("nis", 3))):
            ax = axes[i, j]
            for label, role in (("data-driven", "estimate"), ("physics", "physics")):
                d = cons[(name, label)][key]
                if d:
                    tt = t if key == "nees" else t[1:]
                    ax.semilogy(tt, np.mean(d, axis=0), color=color(role), lw=0.7, label=label)
            lo, hi = chi2_bounds(dof, max(1, len(cons[(name, "physics")][key])))
            for b in (lo, hi):
                ax.axhline(b, color=color("reference"), ls="--", lw=1)
            ax.set_title(f"{name}: {key.upper()} averaged over runs ({dof} dof)")
            if i == 1:
                ax.set_xlabel("t [s]")
    axes[0, 0].legend()
    fig.tight_layout()
    return fig
