"""Chapter 04's figures (the unscented Kalman filter on the identified model)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from scipy.ndimage import uniform_filter1d

from ..metrics import chi2_bounds, relative_error_series
from ..streams import STREAM_WORDS
from .states import plot_states
from .style import (FIGURE_WIDTH, axis_label, color, legend_outside, log_axis, plain_ticks,
                    system_title, window_title)

#: The zoom around an event: from ``ZOOM[0]`` before to ``ZOOM[1]`` after it [s]
#: (chosen here: the PV-current step's transient settles within about 0.1 s, chapter 01).
ZOOM = (0.01, 0.1)

#: Points drawn per line of a long run (every k-th sample beyond): a line of 10^5
#: samples on a 4-inch panel is ink, not information.
MAX_POINTS = 3000

#: How truth and the two estimates are drawn: the truth thick and underneath, the
#: estimates thin on top of it, the physics one dashed.
#: How the states are drawn: the two filters' estimates often coincide, so (as for the
#: errors below) the physics one is a wide pale band underneath and the data-driven one a
#: thin line on top, instead of two thin lines that blend into one colour.
LINES = {"truth": dict(color=color("truth"), lw=2.0, alpha=0.45, zorder=2, label="truth"),
         "estimate": dict(color=color("estimate"), lw=0.8, zorder=3, label="data-driven UKF"),
         "physics": dict(color=color("physics"), lw=3.5, alpha=0.35, zorder=1,
                         label="physics UKF")}


#: How the two filters' errors are drawn: the two often coincide, so the physics one is a
#: wide pale band underneath and the data-driven one a thin line on top of it (where
#: they agree the red line runs inside the green band; where they differ both show).
ERROR_LINES = {"data-driven": dict(color=color("estimate"), lw=0.6, zorder=3,
                                   label="data-driven UKF"),
               "physics": dict(color=color("physics"), lw=3.5, alpha=0.5, zorder=2,
                               solid_capstyle="butt", label="physics UKF")}


def _as_run(t, X, names):
    return {"t": t, **{s: X[:, i] for i, s in enumerate(names)}}


def _every(n, max_points=MAX_POINTS):
    """The slice keeping at most about ``max_points`` of ``n`` samples."""
    return slice(None, None, max(1, int(np.ceil(n / max_points))))


def states(system, truth, x_data_driven, x_physics, t_range=None, events=(), stream="every_step"):
    """True states and the two filters' estimates, one row per state (the paper's Fig. 4).

    Without ``t_range`` and with ``events``, each row shows the whole run (left, thinned
    to :data:`MAX_POINTS` points per line) and a zoom of each event beside it (from
    :data:`ZOOM` before to after); with ``t_range``, that window alone.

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
    stream : str
        The measurement stream (:data:`pvdse_helpers.streams.STREAMS`, for the title).
    """
    # the stream on a line of its own: one line would be wider than the column, and the
    # page would shrink the whole figure to fit it
    measured = f"measurements: {STREAM_WORDS[stream]}"
    t = np.asarray(truth.t)
    series = {"truth": truth.x, "estimate": x_data_driven, "physics": x_physics}
    if t_range is not None or not len(events):
        runs = {role: _as_run(t, X, system.states) for role, X in series.items()}
        fig = plot_states(runs, names=system.states, units=system.units, t_range=t_range,
                          styles={r: {k: v for k, v in kw.items() if k != "label"}
                                  for r, kw in LINES.items()}, events=events)
        fig.legends[0].remove()
        legend_outside(fig, fig.axes[0].get_lines()[:3], [kw["label"] for kw in LINES.values()],
                       loc="outside lower center", ncol=3)
        fig.suptitle(window_title(f"{system_title(system.name)}: true and estimated states",
                                  t_range) + f"\n{measured}")
        return fig
    windows = [(None, "whole run")] + [
        ((max(t[0], te - ZOOM[0]), min(t[-1], te + ZOOM[1])), "around the event")
        for te in events]
    n = len(system.states)
    fig, axes = plt.subplots(n, len(windows), figsize=(FIGURE_WIDTH, 1.45 * n + 1.0),
                             sharex="col", squeeze=False, layout="constrained",
                             gridspec_kw={"width_ratios": [1.6] + [1] * len(events)})
    for c, (win, label) in enumerate(windows):
        keep = slice(None) if win is None else (t >= win[0]) & (t <= win[1])
        tt = t[keep]
        step = _every(len(tt)) if win is None else slice(None)
        for r, name in enumerate(system.states):
            ax = axes[r, c]
            for role, X in series.items():
                ax.plot(tt[step], np.asarray(X)[keep][step, r], **LINES[role])
            for te in events:
                ax.axvline(te, color=color("event"), ls=":", lw=1)
            ax.set_ylabel(axis_label(name, system.units))
            plain_ticks(ax, "y")
            if win is not None:
                ax.set_xlim(*win)
        axes[0, c].set_title(label if win is None else window_title(label, win))
        axes[-1, c].set_xlabel("t [s]")
    legend_outside(fig, axes[0, 0].get_lines()[:3], [kw["label"] for kw in LINES.values()],
                   loc="outside lower center", ncol=3)
    fig.suptitle(f"{system_title(system.name)}: true and estimated states\n{measured}")
    return fig


def _ratio_line(t, e_data, e_physics, burn_in):
    """A second title line: the data-driven error over the physics one after the burn-in
    (median and the 5 to 95 % range), which says how far the two lines differ where they
    lie on top of each other; empty when nothing is left to compare. One line of about
    90 characters: it needs a panel as wide as the column."""
    keep = (np.asarray(t) >= burn_in) & (np.asarray(e_physics) > 0)
    if not keep.any():
        return ""
    r = np.asarray(e_data)[keep] / np.asarray(e_physics)[keep]
    lo, med, hi = np.percentile(r, [5, 50, 95])
    return (f"\ndata-driven / physics error after the burn-in: median {med:.3f}, "
            f"90 % within {lo:.3f} to {hi:.3f}")


def error_series(truths, runs, burn_in, smooth=5e-3):
    """``||x - x_hat|| / ||x||`` of both filters over time, one panel per system, one
    above the other (each title's second line, the ratio of the two errors, needs the
    column's width).

    Parameters
    ----------
    truths : dict
        ``{system name: SimResult}``.
    runs : dict
        ``{(system name, "data-driven" | "physics"): UKFResult}``.
    burn_in : float
        Marked [s].
    smooth : float
        Width of the moving mean drawn [s].
    """
    fig, axes = plt.subplots(len(truths), 1, figsize=(FIGURE_WIDTH, 2.3 * len(truths) + 0.9),
                             sharex=True, sharey=True, squeeze=False, layout="constrained")
    axes = axes[:, 0]
    values = []
    for ax, (name, tr) in zip(axes, truths.items()):
        step = _every(len(tr.t))
        e = {}
        # the per-step error is noise-dominated: drawn as a moving mean over ``smooth``
        # seconds (scipy's uniform filter), the ratio in the title from the raw series
        width = max(1, int(round(smooth / (tr.t[1] - tr.t[0])))) if len(tr.t) > 1 else 1
        for label, kw in ERROR_LINES.items():
            e[label] = relative_error_series(tr.x, runs[(name, label)].x)
            shown = uniform_filter1d(e[label], width, mode="nearest")
            values.append(shown)
            ax.plot(tr.t[step], shown[step], **kw)
        ax.axvline(burn_in, color=color("reference"), ls=":", lw=1, label="end of the burn-in")
        ax.set_title(system_title(name) + _ratio_line(tr.t, e["data-driven"], e["physics"], burn_in),
                     fontsize=10)
        ax.set_ylabel(r"$\|x - \hat{x}\| / \|x\|$ [1]")
    axes[-1].set_xlabel("t [s]")
    log_axis(axes[0], "y", np.concatenate(values))
    fig.suptitle(f"Normalised error of both filters ({1e3 * smooth:g} ms moving mean)", fontsize=11)
    legend_outside(fig, loc="outside lower center", ncol=3)
    return fig


def consistency(cons, n_states, t, stream="every_step"):
    """NEES and NIS averaged over runs against their 95 % chi-square bounds, one panel per
    filter (columns) and per system and quantity (rows), so that two filters whose curves
    coincide are still told apart.

    Parameters
    ----------
    cons : dict
        ``{(system name, filter label): {"nees": [array], "nis": [array]}}``.
    n_states : dict
        ``{system name: n}``, the NEES degrees of freedom (the NIS has 3).
    t : ndarray
        Time of the consistency runs [s].
    stream : str
        The measurement stream of the runs (for the title).
    """
    labels = (("data-driven", "estimate"), ("physics", "physics"))
    rows = [(name, key, dof) for name in n_states for key, dof in (("nees", n_states[name]), ("nis", 3))]
    fig, axes = plt.subplots(len(rows), len(labels), figsize=(FIGURE_WIDTH, 1.9 * len(rows) + 0.8), sharex=True,
                             squeeze=False, layout="constrained")
    for i, (name, key, dof) in enumerate(rows):
        values = []
        for j, (label, role) in enumerate(labels):
            ax = axes[i, j]
            d = cons[(name, label)][key]
            if d:
                tt = t if key == "nees" else t[1:]
                m = np.nanmean(d, axis=0)
                fin = np.isfinite(m)
                values.append(m[fin])
                ax.plot(tt[fin], m[fin], color=color(role), lw=0.7, label=f"{label} UKF")
            lo, hi = chi2_bounds(dof, max(1, len(d)))
            for k, b in enumerate((lo, hi)):
                ax.axhline(b, color=color("reference"), ls="--", lw=1,
                           label="95 % chi-square bounds" if k == 0 else None)
            values.append([lo, hi])
            # padded: the log axis' top label (at the limit) reaches above the panel
            ax.set_title(f"{system_title(name)}, {label}: {key.upper()} ({dof} dof)", fontsize=10,
                         pad=9)
            ax.set_ylabel(f"{key.upper()} [1]")
        for j in range(len(labels)):
            log_axis(axes[i, j], "y", np.concatenate(values))
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    handles = [axes[0, j].get_lines()[0] for j in range(len(labels)) if axes[0, j].get_lines()]
    handles.append(axes[0, 0].get_lines()[-2] if len(axes[0, 0].get_lines()) > 1 else axes[0, 0].get_lines()[0])
    legend_outside(fig, handles, [h.get_label() for h in handles], loc="outside lower center", ncol=3)
    fig.suptitle(f"NEES and NIS averaged over the consistency runs\n(measurements: {STREAM_WORDS[stream]})")
    return fig


def state_errors(system, truth, estimates, k0=0, stream="every_step"):
    """Each filter's error against the truth, ``x_hat - x``, one row per state and one
    column per filter (rows share their axis), so that estimates which lie on top of each
    other in :func:`states` are told apart; each panel's title gives the RMSE after
    sample ``k0``.

    Parameters
    ----------
    system : pvdse_helpers.systems.System
    truth : pvdse_helpers.simulate.SimResult
    estimates : dict
        ``{filter label: ndarray (N, n)}`` [A, V].
    k0 : int
        First sample of the RMSE in the titles (after the burn-in).
    stream : str
        The measurement stream (for the title).
    """
    t = np.asarray(truth.t)
    n = len(system.states)
    step = _every(len(t))
    roles = {"data-driven": "estimate", "physics": "physics"}
    fig, axes = plt.subplots(n, len(estimates), figsize=(FIGURE_WIDTH, 1.2 * n + 1.0), sharex=True,
                             sharey="row", squeeze=False, layout="constrained")
    for j, (label, X) in enumerate(estimates.items()):
        e = np.asarray(X) - truth.x
        for r, name in enumerate(system.states):
            ax = axes[r, j]
            ax.plot(t[step], e[step, r], color=color(roles.get(label, "estimate")), lw=0.6)
            ax.axhline(0.0, color=color("reference"), lw=0.6)
            rmse = float(np.sqrt(np.mean(e[k0:, r] ** 2)))
            ax.set_title(f"{label}: RMSE {rmse:.3g} {system.units.get(name, '')}", fontsize=9)
            ax.set_ylabel("error " + axis_label(name, system.units), fontsize=9)
            plain_ticks(ax, "y")
        axes[-1, j].set_xlabel("t [s]")
    fig.suptitle(f"{system_title(system.name)}: estimate minus truth per filter\n"
                 f"(measurements: {STREAM_WORDS[stream]})")
    return fig
