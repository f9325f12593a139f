"""Chapter 02's figures (identification: Algorithm 1, Tables 1 and 2).

The chapter's tables, and the words both use (:func:`table_label`, :data:`VALUE_NAMES`),
are :mod:`pvdse_helpers.tables.identification`.
"""
from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.lines import Line2D

from ..tables.identification import VALUE_NAMES, table_label
from .style import (FIGURE_WIDTH, CYCLE, axis_label, color, label_lowest_panels, legend_outside, log_axis,
                    paper_line, plain_ticks)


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
    fig, axes = plt.subplots(nrows, ncols, figsize=(FIGURE_WIDTH, 1.9 * nrows + 0.8), sharex=True,
                             layout="constrained")

    tt = (res.t - res.t[0]) * 1e3
    measured = dict(color=color("measurement"), alpha=0.55)
    true = dict(color=color("truth"))
    for ax, (name, clean, noisy) in zip(axes.flat, series):
        # the measurement first, wide and half transparent, the truth on top and thinner:
        # the noise shows as a band around the true trace
        if noisy is not None:
            ax.plot(tt, noisy, lw=1.6, zorder=2, **measured)
        ax.plot(tt, clean, lw=0.5, zorder=3, **true)
        ax.set_ylabel(axis_label(name, units))
        plain_ticks(ax, "y")
    for ax in axes.flat[len(series):]:
        ax.axis("off")
    label_lowest_panels(axes, len(series), "record time [ms]")
    fig.suptitle("Identification data: states (true and measured) and inputs")
    # legend lines wider than the traces, so that their colours read
    handles = [Line2D([], [], lw=2.5, **measured), Line2D([], [], lw=1.5, **true)]
    legend_outside(fig, handles, ["measured (true + sensor noise)", "true (states); as applied (inputs)"],
                   loc="outside lower center", ncol=2)
    return fig


def agreement_over_draws(counts, tables, own):
    """One dot per draw: the printed entries of each table that agree, with each of
    Algorithm 1's modes; the chapter's own draw ``own`` ringed, the paper's count (every
    printed entry) drawn from the ledger."""
    gammas = dict(tables)
    keys = list(dict.fromkeys(zip(counts.table, counts.method)))
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 0.45 * len(keys) + 1.3), layout="constrained")
    for k, (t, m) in enumerate(keys):
        d = counts[(counts.table == t) & (counts.method == m)]
        jitter = np.linspace(-0.15, 0.15, len(d)) if len(d) > 1 else np.zeros(1)
        ax.plot(d.agree, k + jitter, "o", color=CYCLE[0], alpha=0.7, ms=6,
                label="_draws" if k else "one draw")
        is_own = ((d.excitation_seed == own[0]) & (d.noise_seed == own[1])).to_numpy()
        ax.plot(d.agree[is_own], k + jitter[is_own], "o", mfc="none", mec="k", ms=11,
                label="_own" if k else "this chapter's draw")
    ax.set_yticks(range(len(keys)), [f"{table_label(t, gammas.get(t))}, {VALUE_NAMES.get(m, m)}"
                                     for t, m in keys])
    ax.set_ylim(len(keys) - 0.5, -0.5)
    paper_line(ax, "ident.table1_agreement", "every printed entry", axis="x")
    ax.set_xlabel("printed entries agreeing with the paper [count]")
    ax.set_ylabel("table, Algorithm 1 [mode]")
    ax.set_xlim(-0.5, float(counts.entries.max()) + 1)
    plain_ticks(ax, "x")
    legend_outside(fig, loc="outside lower center", ncol=3)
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
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 3.4), layout="constrained")
    for table, grp in noise_counts.groupby("table"):
        ax.plot(grp.ident_noise_std, grp.agree / grp.entries, "o-",
                label=table_label(table, grp.gamma.iloc[0]))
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
    fig, ax = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.4), layout="constrained")
    for data, grp in sweep.groupby("data", sort=False):
        ax[0].plot(grp.gamma, grp.support, "o-", label=data)
        ax[1].plot(grp.gamma, grp.max_rel_error_kept.clip(lower=1e-6), "o-", label=data)
    ax[0].axhline(plant_support, color="k", ls="--", lw=0.8, label="the plant's exact Ξ")
    ax[0].set(xlabel="γ [1]", ylabel="nonzero entries of Ξ [count]",
              title="Support of the model")
    log_axis(ax[1], "y", sweep.max_rel_error_kept.clip(lower=1e-6))
    ax[1].set(xlabel="γ [1]", ylabel="largest relative error [1]",
              title="Kept physical entries")
    # below the panels: at their right the legend would take the width the titles need
    legend_outside(fig, loc="outside lower center", ncol=3)
    return fig


#: How the excitations' names are written under their ticks: upright, each on lines of at
#: most :data:`TICK_WORDS_WIDTH` characters (``"Vcd/Vcq x3,\ngrid x3"``), so that five
#: of them stay apart under half a column (slanted, their boxes ran into each other)
TICK_WORDS = dict(rotation=90, ha="right", va="center", rotation_mode="anchor", fontsize=9)
TICK_WORDS_WIDTH = 12


def _tick_words(names):
    return [textwrap.fill(str(n), TICK_WORDS_WIDTH) for n in names]


def identifiability(ok, excitations, states, library, ident_noise_std, gammas=((15, "o"), (30, "s")),
                    empty_panel=True):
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
    empty_panel : bool
        When no record has a wrong entry at the first gamma: True draws the right panel
        with a sentence saying so; False draws the left panel alone, its title saying so.
    """
    g0 = gammas[0][0]
    rows_bad = {lab: pd.Series([s for b in grp.bad_rows for s in b.split(", ") if s]).value_counts()
                for lab, grp in ok[ok.gamma == g0].groupby("excitation", sort=False)}
    bad = pd.DataFrame(rows_bad).reindex(list(states)).fillna(0).T.reindex(list(excitations)).fillna(0)
    n_records = int((ok.gamma == g0).sum())
    any_bad = bad.to_numpy().sum() > 0
    if any_bad or empty_panel:
        fig, ax = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.8), layout="constrained")
    else:
        fig, ax0 = plt.subplots(figsize=(FIGURE_WIDTH, 3.8), layout="constrained")
        ax = [ax0]
    for i, (g, mk) in enumerate(gammas):
        r = ok[ok.gamma == g].groupby("excitation", sort=False).recovered.mean()
        # each gamma's line thinner and its markers smaller than the one before, drawn on
        # top: gammas that recover the same fraction stay visible, one inside the other
        ax[0].plot(range(len(r)), r.values, mk + "-", label=f"γ = {g:g}", zorder=2 + i,
                   lw=max(1.0, 4.0 - 2.0 * i), ms=max(4.0, 11.0 - 4.0 * i),
                   alpha=0.5 if i < len(gammas) - 1 else 1.0)
    ax[0].set_xticks(range(len(excitations)), _tick_words(excitations), **TICK_WORDS)
    ax[0].set_ylabel("records recovered [fraction]")
    ax[0].set_ylim(-0.05, 1.05)
    ax[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
    title = f"Library {library}, noise std {ident_noise_std:g}"
    if not any_bad and not empty_panel:
        title += f"\nno wrong entry in any of the {n_records} records at γ = {g0:g}"
    ax[0].set_title(title)
    if len(ax) > 1:
        if any_bad:
            met = [s for s in states if bad[s].sum() > 0]   # the legend lists the equations met
            bad[met].plot.bar(ax=ax[1], stacked=True, width=0.7, legend=False,   # a state's colour fixed
                              color=[CYCLE[list(states).index(s) % len(CYCLE)] for s in met])
            ax[1].legend(title="equation of", loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
        else:                # nothing to stack: say so rather than draw an empty legend
            ax[1].text(0.5, 0.5, f"none of the {n_records} records\nhas a wrong entry\n"
                       f"at γ = {g0:g}",               # three short lines: half a column's panel
                       transform=ax[1].transAxes, ha="center", va="center", fontsize=10,
                       color=color("reference"))
        ax[1].set_xlim(-0.5, len(excitations) - 0.5)
        ax[1].set_xticks(range(len(excitations)), _tick_words(excitations), **TICK_WORDS)
        ax[1].set_ylabel("records with a wrong entry [count]")
        ax[1].set_ylim(0, max(1.0, float(bad.sum(axis=1).max()) * 1.1))
        ax[1].yaxis.set_major_locator(plt.MaxNLocator(integer=True))
        ax[1].set_title(f"Which equation is wrong (γ = {g0:g})")
    for a in ax:
        a.set_xlabel("excitation of the identification record [kind]")
    return fig
