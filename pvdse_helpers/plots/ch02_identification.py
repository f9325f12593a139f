"""Chapter 02's figures (identification: Algorithm 1, Tables 1 and 2)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import pandas as pd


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
    fig, axes = plt.subplots(4, 4, figsize=(13, 8), sharex=True)
    tt = (res.t - res.t[0]) * 1e3
    series = [(n, res.x[:, i], x_noisy[:, i]) for i, n in enumerate(res.state_names)] + \
             [(n, res.u[:, j], None) for j, n in enumerate(res.input_names)]
    for ax, (name, clean, noisy) in zip(axes.flat, series):
        if noisy is not None:
            ax.plot(tt, noisy, lw=0.4, color="0.7", label="measured")
        ax.plot(tt, clean, lw=0.8, label="true")
        ax.set_title(f"{name} [{units[name]}]", fontsize=9)
    for ax in axes.flat[len(series):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("t [ms]")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Identification data: states (true and measured) and inputs")
    fig.tight_layout()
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
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for table, grp in noise_counts.groupby("table"):
        ax.plot(grp.ident_noise_std, grp.agree / grp.entries, "o-",
                label=f"{table} (gamma {grp.gamma.iloc[0]:g})")
    ax.axvline(ident_noise_std, color="0.5", ls=":", lw=1, label=f"this chapter: noise std {ident_noise_std:g}")
    ax.set_xscale("symlog", linthresh=min([v for v in levels if v > 0] or [1e-3]))
    ax.set_xlabel("noise std on every state [A or V]")
    ax.set_ylabel("fraction of printed entries agreeing")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8)
    fig.tight_layout()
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
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.2))
    for data, grp in sweep.groupby("data", sort=False):
        ax[0].plot(grp.gamma, grp.support, "o-", label=data)
        ax[1].semilogy(grp.gamma, grp.max_rel_error_kept.clip(lower=1e-6), "o-", label=data)
    ax[0].axhline(plant_support, color="k", ls="--", lw=0.8, label="plant")
    ax[0].set_xlabel("gamma")
    ax[0].set_ylabel("nonzero entries of Xi")
    ax[0].legend(fontsize=8)
    ax[1].set_xlabel("gamma")
    ax[1].set_ylabel("largest relative error, kept physical entries")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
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
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.4))
    for g, mk in gammas:
        r = ok[ok.gamma == g].groupby("excitation", sort=False).recovered.mean()
        ax[0].plot(range(len(r)), r.values, mk + "-", label=f"gamma = {g}")
    ax[0].set_xticks(range(len(excitations)), list(excitations), rotation=20, ha="right", fontsize=8)
    ax[0].set_ylabel("fraction of records recovered")
    ax[0].set_ylim(-0.05, 1.05)
    ax[0].legend()
    ax[0].set_title(f"{library}, noise std {ident_noise_std:g}")
    g0 = gammas[0][0]
    rows_bad = {lab: pd.Series([s for b in grp.bad_rows for s in b.split(", ") if s]).value_counts()
                for lab, grp in ok[ok.gamma == g0].groupby("excitation", sort=False)}
    bad = pd.DataFrame(rows_bad).reindex(list(states)).fillna(0).T.reindex(list(excitations)).fillna(0)
    bad.plot.bar(ax=ax[1], stacked=True, width=0.7)
    ax[1].set_xticks(range(len(excitations)), list(excitations), rotation=20, ha="right", fontsize=8)
    ax[1].set_ylabel("records with a wrong entry")
    ax[1].set_title(f"which equation is wrong (gamma = {g0:g})")
    ax[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig
