"""Chapter 10's figures (unknown noise statistics and bad measurements)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from ..metrics import chi2_bounds
from .style import (FIGURE_WIDTH, CYCLE, _decimal, color, legend_outside, log_axis, plain_ticks, styled,
                    system_title)


FILTER_NAMES = {"fixed": "Q, R fixed", "sage_husa": "Sage-Husa", "matching": "covariance matching",
                "true Q, R": "true Q and R", "true R": "true R"}

#: the measurement updates of the robust study in words (``"none"``: the plain update)
UPDATE_NAMES = {"none": "plain", "huber": "Huber-type", "gate": "chi-square gate"}

#: the robust study's columns on the page
ROBUST_COLUMN_WORDS = {"error measured [V]": "RMS error, measured states [V]",
                  "error unmeasured [A]": "RMS error, unmeasured states [A]",
                  "NEES / n": "NEES / n [1]", "down-weighted": "updates down-weighted or gated [%]",
                  "longest gap [s]": "longest gap [s]", "scenario": "bad measurements",
                  "update": "measurement update"}


def robust_table(table, caption=None):
    """The robust study's means per (scenario, update) for the page: the updates and
    the columns in words, the share of down-weighted updates in percent. A pandas
    Styler; ``table`` is left alone."""
    t = table.copy()
    if "update" in t.index.names:            # plain first, then the robust updates
        order = {u: i for i, u in enumerate(UPDATE_NAMES)}
        lv = t.index.names.index("update")
        t = t.iloc[sorted(range(len(t)), key=lambda i: (t.index[i][:lv], order.get(t.index[i][lv], len(order))))]
    if "down-weighted" in t:
        t["down-weighted"] = 100 * t["down-weighted"]
    fmt = {ROBUST_COLUMN_WORDS["error measured [V]"]: "{:.3g}", ROBUST_COLUMN_WORDS["error unmeasured [A]"]: "{:.3g}",
           ROBUST_COLUMN_WORDS["NEES / n"]: "{:.3g}", ROBUST_COLUMN_WORDS["down-weighted"]: "{:.2f}",
           ROBUST_COLUMN_WORDS["longest gap [s]"]: "{:.3f}"}
    out = styled(t, {k: v for k, v in fmt.items() if k in {ROBUST_COLUMN_WORDS.get(c, c) for c in t.columns}},
                 {**UPDATE_NAMES, **ROBUST_COLUMN_WORDS})
    return out.set_caption(caption) if caption else out


#: The size of the numbers in :func:`ratio_grids`' cells [pt]: the book's tick labels'
CELL_FONT_PT = 9


def ratio_grids(grids: dict):
    """The error ratio to the bound on the grid of Q and R factors, one panel per filter.

    ``grids``: ``{filter: DataFrame}`` (Q factors as rows, R factors as columns). The
    panels share the Q axis (its label and ticks on the left panel only) and one
    logarithmic colour scale.
    """
    fig, axes = plt.subplots(1, len(grids), figsize=(FIGURE_WIDTH, 2.9), squeeze=False, sharey=True,
                             layout="constrained")
    values = np.concatenate([g.to_numpy(dtype=float).ravel() for g in grids.values()])
    values = values[np.isfinite(values) & (values > 0)]
    norm = LogNorm(vmin=float(values.min()), vmax=float(values.max()))
    cmap = plt.get_cmap("viridis")
    for ax, (filt, g) in zip(axes[0], grids.items()):
        im = ax.imshow(g.to_numpy(dtype=float), origin="lower", cmap=cmap, norm=norm)
        ax.grid(False)
        ax.set_xticks(range(g.shape[1]), [f"{v:g}" for v in g.columns])
        ax.set_yticks(range(g.shape[0]), [f"{v:g}" for v in g.index])
        for i in range(g.shape[0]):
            for j in range(g.shape[1]):
                v = g.iat[i, j]
                r, gr, b, _ = cmap(norm(v))
                ink = "k" if 0.299 * r + 0.587 * gr + 0.114 * b > 0.5 else "w"   # legible on the cell
                ax.text(j, i, f"{v:.2f}" if g.shape[1] <= 3 else f"{v:.1f}", ha="center", va="center",
                        color=ink, fontsize=CELL_FONT_PT)
        ax.set(xlabel="R factor [1]", title=FILTER_NAMES.get(filt, filt))
    axes[0, 0].set_ylabel("Q factor [1]")
    bar = fig.colorbar(im, ax=axes[0].tolist(), label="error ratio to the bound [1]")
    _decimal_ticks(bar.ax.yaxis)
    return fig


def _decimal_ticks(axis):
    """A log colour bar's ticks as plain decimals at 1, 2, 3 and 5 of each decade."""
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(_decimal))
    axis.set_minor_formatter(NullFormatter())


def adapted_noise(t, examples, q_true, r_true, system):
    """The adapted Q and R (their mean variances) against time, each method started
    from Q too large and R too small, with the true values; one legend beside the
    panels, off the data."""
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.4), layout="constrained")
    values = [[], []]
    for k, (filt, res) in enumerate(examples.items()):
        for ax, v, d in ((axes[0], values[0], res.Q_diag), (axes[1], values[1], res.R_diag)):
            m = np.asarray(d).mean(axis=1)
            v.append(m)
            ax.plot(t[1:], m, color=CYCLE[k], label=FILTER_NAMES.get(filt, filt))
    for ax, true in ((axes[0], np.mean(q_true)), (axes[1], r_true)):
        ax.axhline(true, color=color("truth"), ls="--", label="true value")
    name = system_title(system)
    axes[0].set(xlabel="t [s]", ylabel="mean of Q's diagonal\n[A\u00b2 or V\u00b2 per step]",
                title=f"Adapted Q, {name}")
    axes[1].set(xlabel="t [s]", ylabel="mean of R's diagonal [V\u00b2]",
                title=f"Adapted R, {name}")
    for ax, v, true in ((axes[0], values[0], np.mean(q_true)), (axes[1], values[1], r_true)):
        log_axis(ax, "y", np.concatenate(v + [np.atleast_1d(true)]))
    legend_outside(fig, loc="outside lower center", ncols=3)
    return fig


def consistency(t, examples, n, m, n_runs=1):
    """NEES and NIS against time of the filters in ``examples``, with the 95 % bands of
    one run (:func:`pvdse_helpers.metrics.chi2_bounds`): one panel per filter and
    quantity, so no trace hides another, and one legend beside them."""
    names = list(examples)
    fig, axes = plt.subplots(2, len(names), figsize=(FIGURE_WIDTH, 4.6),
                             sharex=True, sharey="row", layout="constrained", squeeze=False)
    for row, (what, dof) in enumerate((("NEES", n), ("NIS", m))):
        lo, hi = chi2_bounds(dof, n_runs)
        for k, filt in enumerate(names):
            res = examples[filt]
            ax = axes[row, k]
            y, tt = (res.nees, t) if what == "NEES" else (res.nis, t[1:])
            ax.axhspan(lo, hi, color=color("reference"), alpha=0.25,
                       label="95 % band of a consistent filter" if row == k == 0 else None)
            ax.plot(tt, y, lw=0.4, color=CYCLE[k % len(CYCLE)])
            log_axis(ax, "y")
            if row == 0:
                ax.set_title(FILTER_NAMES.get(filt, filt), fontsize=9)
            if k == 0:
                ax.set_ylabel(f"{what} [1]")
            if row == 1:
                ax.set_xlabel("t [s]")
    # one y range per row over every filter (the shared axis takes the first panel's)
    for row, (attr, dof) in enumerate((("nees", n), ("nis", m))):
        v = np.concatenate([np.asarray(getattr(examples[f], attr), float) for f in names]
                           + [np.asarray(chi2_bounds(dof, n_runs), float)])
        v = v[np.isfinite(v) & (v > 0)]
        if v.size:
            axes[row, 0].set_ylim(10 ** (np.log10(v.min()) - 0.15), 10 ** (np.log10(v.max()) + 0.15))
    legend_outside(fig, loc="outside lower center")
    return fig


def robust_errors(table):
    """Error of the plain, Huber-type and gated updates under dropouts and outlier bursts.

    ``table``: rows (scenario, update), columns the measured and unmeasured errors.
    """
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.2), layout="constrained")
    for ax, col, unit in ((axes[0], "error measured [V]", "V"), (axes[1], "error unmeasured [A]", "A")):
        scen = list(dict.fromkeys(table.index.get_level_values(0)))
        ups = list(dict.fromkeys(table.index.get_level_values(1)))
        w = 0.8 / len(ups)
        for j, up in enumerate(ups):
            vals = [table.loc[(s, up), col] for s in scen]
            ax.bar(np.arange(len(scen)) + j * w, vals, w, color=CYCLE[j],
                   label=UPDATE_NAMES.get(up, up))
        ax.set_xticks(np.arange(len(scen)) + 0.4 - w / 2, scen)
        ax.set(ylabel=f"RMS error [{unit}]", xlabel="bad measurements [-]",
               title="Measured states" if unit == "V" else "Unmeasured states")
    legend_outside(fig, *axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=3)
    return fig


def long_gap(res, run, max_gap_s):
    """A filter through a gap longer than the health verdict's limit: the estimate of
    Vdc with the truth, and its variance."""
    j = list(res.state_names).index("Vdc")
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.2), layout="constrained")
    axes[0].plot(run.t, run.x[:, j], color=color("truth"), lw=0.8, label="truth")
    axes[0].plot(res.t, res.x[:, j], color=color("estimate"), lw=0.8, label="data-driven UKF")
    axes[1].plot(res.t, res.P_diag[:, j], color=color("estimate"))
    for ax in axes:
        for a, b in res.health.gaps:
            ax.axvspan(a, b, color=color("event"), alpha=0.15,
                       label=f"gap longer than the health limit of {max_gap_s:g} s"
                       if ax is axes[0] else None)
    axes[0].set(xlabel="t [s]", ylabel="Vdc [V]", title="Estimate through the gap")
    axes[1].set(xlabel="t [s]", ylabel="variance of Vdc [V\u00b2]", title="Its variance")
    log_axis(axes[1], "y", res.P_diag[:, j])
    legend_outside(fig, loc="outside lower center", ncols=3)
    return fig


def microgrid_ratios(table):
    """Each unit's error ratio to the true-R filter: R fixed at the wrong value and adapted."""
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 3.2), layout="constrained")
    units = list(dict.fromkeys(table.unit))
    filts = [f for f in dict.fromkeys(table["filter"]) if f != "true R"]
    w = 0.8 / len(filts)
    for j, f in enumerate(filts):
        d = table[table["filter"] == f].set_index("unit").loc[units]
        ax.bar(np.arange(len(units)) + j * w, d["ratio"], w, color=CYCLE[j], label=FILTER_NAMES.get(f, f))
    ax.axhline(1.0, color=color("truth"), ls="--", label="true R (the bound)")
    ax.set_xticks(np.arange(len(units)) + 0.4 - w / 2, units)
    ax.set(xlabel="unit [-]", ylabel="error ratio to the bound [1]",
           title="Each unit's local filter with R mis-specified")
    log_axis(ax, "y", np.concatenate([table["ratio"].to_numpy(float), [1.0]]))
    legend_outside(fig, loc="outside lower center", ncols=3)
    return fig


#: the rows of :func:`method_table`: summary column -> (row label, format)
_SUMMARY_ROWS = {
    "error ratio (geometric mean)": ("error / error with the true Q, R (geometric mean)", "{:.2f}"),
    "|log10 NEES/n|": ("mean |log10(NEES / n)| (0: consistent)", "{:.2f}"),
    "Q converged [s] (median)": ("Q settled within a factor {factor:g} after [s] (median over the runs "
                                 "started from a wrong Q; never settled counts as never)", "{:.3f}"),
    "Q never converged": ("share of those runs whose Q never settled", "{:.0%}"),
    "R converged [s] (median)": ("R settled within a factor {factor:g} after [s] (median over the runs "
                                 "started from a wrong R; never settled counts as never)", "{:.3f}"),
    "R never converged": ("share of those runs whose R never settled", "{:.0%}"),
    "Q end / true (median)": ("final Q / true Q (median)", "{:.2f}"),
    "R end / true (median)": ("final R / true R (median)", "{:.2f}"),
}


def _fmt_time(fmt):
    def f(v):
        return "never" if np.isinf(v) else fmt.format(v)
    return f


def method_table(summary, settle_factor, caption=None):
    """:func:`pvdse_helpers.studies.noise_statistics.method_summary` for the page: one
    column per filter (named in words), one row per measure (with its unit), a dash
    where a filter has nothing to report (the fixed filter adapts neither Q nor R), and
    "never" for a median settling time that is infinite (half or more of the runs never
    settled). ``settle_factor``: the factor of the convergence times
    (:data:`pvdse_helpers.studies.noise_statistics.CONVERGED_FACTOR`)."""
    rows = [c for c in _SUMMARY_ROWS if c in summary.columns]
    labels = {c: _SUMMARY_ROWS[c][0].format(factor=settle_factor) for c in rows}
    view = summary[rows].copy().T
    view.columns = [FILTER_NAMES.get(c, c) for c in view.columns]
    view.index = [labels[c] for c in rows]
    styler = view.style
    for c in rows:
        fmt = _SUMMARY_ROWS[c][1]
        styler = styler.format(_fmt_time(fmt) if "converged [s]" in c else fmt,
                               subset=([labels[c]], view.columns), na_rep="—")
    if caption:
        styler = styler.set_caption(caption)
    return styler


def start_words(big, small):
    """``"Q 100 times too large, R 100 times too small"``: the corner a figure starts from."""
    def one(name, f):
        if f > 1:
            return f"{name} {f:g} times too large"
        return f"{name} {1 / f:g} times too small" if f < 1 else f"{name} true"
    return f"{one('Q', big)}, {one('R', small)}"


#: :func:`..studies.noise_statistics.stream_summary`'s columns on the page
STREAM_COLUMNS = {"adaptive": "error / bound's, adaptive [1]", "fixed": "error / bound's, Q, R fixed [1]",
                  "adaptive / fixed": "adaptive / fixed [1] (below 0.99: adapting paid)",
                  "NEES distance, adaptive": "mean |log10(NEES / n)|, adaptive [1]",
                  "NEES distance, fixed": "mean |log10(NEES / n)|, Q, R fixed [1]"}


def stream_table(summary, caption=None):
    """The adaptive-vs-fixed comparison on every measurement stream (rows, in words)."""
    out = styled(summary, "{:.3g}", STREAM_COLUMNS)
    return out.set_caption(caption) if caption else out


def memory_grid(grid, method):
    """The adaptive filter's geometric-mean error ratio over the fixed filter's (below 1:
    adapting paid) on the grid of record lengths (rows) and memories (columns), one
    colour scale centred on 1, the value written in each cell.

    ``grid``: :func:`..studies.noise_statistics.memory_grid`; ``method``: its name in words.
    """
    g = grid.pivot_table(index="record [s]", columns="memory", values="adaptive / fixed")
    v = g.to_numpy(dtype=float)
    span = max(float(np.nanmax(np.abs(v - 1.0))), 0.01)
    norm = Normalize(vmin=1.0 - span, vmax=1.0 + span)
    cmap = plt.get_cmap("coolwarm")
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 0.6 * g.shape[0] + 1.6), layout="constrained")
    im = ax.imshow(v, origin="lower", cmap=cmap, norm=norm, aspect="auto")
    ax.grid(False)
    ax.set_xticks(range(g.shape[1]), [f"{m:g}" for m in g.columns])
    ax.set_yticks(range(g.shape[0]), [f"{T:g}" for T in g.index])
    for i in range(g.shape[0]):
        for j in range(g.shape[1]):
            ax.text(j, i, f"{v[i, j]:.3f}", ha="center", va="center", color="k", fontsize=9)
    ax.set(xlabel="adaptation memory [updates]", ylabel="record length [s]",
           title=f"{method} over Q, R fixed (geometric-mean error ratio)")
    bar = fig.colorbar(im, ax=ax, label="adaptive / fixed [1]")
    plain_ticks(bar.ax, "y")
    return fig
