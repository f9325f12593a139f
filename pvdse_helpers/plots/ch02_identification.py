"""Chapter 02's figures (identification: Algorithm 1, Tables 1 and 2)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .style import CYCLE, axis_label, color, label_lowest_panels, legend_outside, log_axis, plain_ticks


def _table_name(table: str) -> str:
    """``"table1"`` -> ``"Table 1"``."""
    return table.replace("table", "Table ").strip()


def identification_data(res, x_noisy, units):
    """The identification record: every state true and measured, every input.

    Parameters
    ----------
    res : pvdse_helpers.simulate.SimResult
    x_noisy : ndarray, shape (N, n)
        The measured states [A, V].
    units : dict
        Units by name (``System.units``).
    """
    series = [(n, res.x[:, i], x_noisy[:, i]) for i, n in enumerate(res.state_names)] + \
             [(n, res.u[:, j], None) for j, n in enumerate(res.input_names)]
    ncols = 4
    nrows = int(np.ceil(len(series) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(12, 1.9 * nrows + 0.8), sharex=True,
                             layout="constrained")
    tt = (res.t - res.t[0]) * 1e3
    for ax, (name, clean, noisy) in zip(axes.flat, series):
        if noisy is not None:
            ax.plot(tt, noisy, lw=0.4, color="0.7", label="measured")
        ax.plot(tt, clean, lw=0.8, color="C0", label="true")
        ax.set_ylabel(axis_label(name, units))
        plain_ticks(ax, "y")
    for ax in axes.flat[len(series):]:
        ax.axis("off")
    label_lowest_panels(axes, len(series), "time in the record [ms]")
    fig.suptitle("Identification data: states (true and measured) and inputs")
    legend_outside(fig, loc="outside lower center", ncol=2)
    return fig


def agreement_against_noise(noise_counts, ident_noise_std, levels):
    """Fraction of the printed entries of each table that agree, against the noise std.

    Parameters
    ----------
    noise_counts : pandas.DataFrame
        From :func:`pvdse_helpers.paper.paper_noise_sweep`.
    ident_noise_std : float
        The chapter's noise std, marked [A or V].
    levels : sequence of float
        The swept levels (the smallest positive one sets the linear part of the axis).
    """
    fig, ax = plt.subplots(figsize=(7.5, 3.4), layout="constrained")
    for table, grp in noise_counts.groupby("table"):
        ax.plot(grp.ident_noise_std, grp.agree / grp.entries, "o-",
                label=f"{_table_name(table)} (gamma {grp.gamma.iloc[0]:g})")
    ax.axvline(ident_noise_std, color="0.5", ls=":", lw=1,
               label=f"this chapter: noise std {ident_noise_std:g}")
    positive = [v for v in levels if v > 0] or [1e-3]
    linthresh = min(positive)
    ax.set_xscale("symlog", linthresh=linthresh, linscale=0.5)
    # ticks at zero and at every swept level, the widest level shown whole
    ticks = sorted(set([0.0] + [float(v) for v in levels]))
    ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
    ax.xaxis.set_minor_locator(plt.NullLocator())
    ax.set_xlim(-0.2 * linthresh, max(positive) * 1.6)
    ax.set_xlabel("noise std on every state [A or V]")
    ax.set_ylabel("printed entries agreeing [fraction]")
    ax.set_ylim(-0.05, 1.05)
    legend_outside(fig, loc="outside right upper")
    return fig


def gamma_sweep(sweep, plant_support):
    """Support size and the largest relative error of the kept physical entries against
    gamma, one line per data set.

    Parameters
    ----------
    sweep : pandas.DataFrame
        :func:`pvdse_helpers.identify.gamma_sweep` tables with a ``data`` column.
    plant_support : int
        Nonzero entries of the exact Xi (a reference line).
    """
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.4), layout="constrained")
    for data, grp in sweep.groupby("data", sort=False):
        ax[0].plot(grp.gamma, grp.support, "o-", label=data)
        ax[1].plot(grp.gamma, grp.max_rel_error_kept.clip(lower=1e-6), "o-", label=data)
    ax[0].axhline(plant_support, color="k", ls="--", lw=0.8, label="the plant's exact Xi")
    ax[0].set(xlabel="gamma [1]", ylabel="nonzero entries of Xi [count]",
              title="Support of the identified model")
    log_axis(ax[1], "y", sweep.max_rel_error_kept.clip(lower=1e-6))
    ax[1].set(xlabel="gamma [1]", ylabel="largest relative error [1]",
              title="Kept physical entries: largest relative error")
    legend_outside(fig, loc="outside right upper")
    return fig


def identifiability(ok, excitations, states, library, ident_noise_std, gammas=((15, "o"), (30, "s"))):
    """Fraction of records recovered per excitation, and which equation is wrong.

    Parameters
    ----------
    ok : pandas.DataFrame
        :func:`pvdse_helpers.studies.identifiability_study` rows of one library.
    excitations : dict
        The excitations by name, in the order drawn.
    states : sequence of str
        The two-stage plant's state names.
    library : str
        For the title.
    ident_noise_std : float
        For the title [A or V].
    gammas : sequence of (float, str)
        The gammas drawn and their markers; the first one's wrong equations are counted.
    """
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.8), layout="constrained")
    for i, (g, mk) in enumerate(gammas):
        r = ok[ok.gamma == g].groupby("excitation", sort=False).recovered.mean()
        # each gamma's line thinner and its markers smaller than the one before, drawn on
        # top: gammas that recover the same fraction stay visible, one inside the other
        ax[0].plot(range(len(r)), r.values, mk + "-", label=f"gamma = {g:g}", zorder=2 + i,
                   lw=max(1.0, 4.0 - 2.0 * i), ms=max(4.0, 11.0 - 4.0 * i),
                   alpha=0.5 if i < len(gammas) - 1 else 1.0)
    ax[0].set_xticks(range(len(excitations)), list(excitations), rotation=20, ha="right", fontsize=8)
    ax[0].set_ylabel("records recovered [fraction]")
    ax[0].set_ylim(-0.05, 1.05)
    ax[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax[0].set_title(f"Library {library}, noise std {ident_noise_std:g}")
    g0 = gammas[0][0]
    rows_bad = {lab: pd.Series([s for b in grp.bad_rows for s in b.split(", ") if s]).value_counts()
                for lab, grp in ok[ok.gamma == g0].groupby("excitation", sort=False)}
    bad = pd.DataFrame(rows_bad).reindex(list(states)).fillna(0).T.reindex(list(excitations)).fillna(0)
    n_records = int((ok.gamma == g0).sum())
    if bad.to_numpy().sum() > 0:
        met = [s for s in states if bad[s].sum() > 0]   # the legend lists the equations met
        bad[met].plot.bar(ax=ax[1], stacked=True, width=0.7, legend=False,   # a state's colour fixed
                          color=[CYCLE[list(states).index(s) % len(CYCLE)] for s in met])
        ax[1].legend(title="equation of", loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    else:                    # nothing to stack: say so rather than draw an empty legend
        ax[1].text(0.5, 0.5, f"none of the {n_records} records has a wrong entry\n"
                   f"at gamma = {g0:g}",
                   transform=ax[1].transAxes, ha="center", va="center", fontsize=10,
                   color=color("reference"))
    ax[1].set_xlim(-0.5, len(excitations) - 0.5)
    ax[1].set_xticks(range(len(excitations)), list(excitations), rotation=20, ha="right", fontsize=8)
    ax[1].set_ylabel("records with a wrong entry [count]")
    ax[1].set_ylim(0, max(1.0, float(bad.sum(axis=1).max()) * 1.1))
    ax[1].yaxis.set_major_locator(plt.MaxNLocator(integer=True))
    ax[1].set_title(f"Which equation is wrong (gamma = {g0:g})")
    for a in ax:
        a.set_xlabel("excitation of the identification record [kind]")
    return fig
