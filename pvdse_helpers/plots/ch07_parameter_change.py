"""Chapter 07's figures (the grid-resistance change and the re-identification)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..metrics import relative_error_series
from ..paper.grid_resistance import READING_LABELS, near_paper
from ..streams import STREAM_WORDS
from .style import (FIGURE_WIDTH, legend_outside, log_axis, paper_line, plain_ticks, styled, system_title,
                    unit_of, window_title)

#: Points drawn per line of the long run (every k-th sample beyond).
MAX_POINTS = 3000

#: The zoom beside the long run: from ``ZOOM[0]`` before the step to ``ZOOM[1]`` after
#: the end of the collection window [s] (chosen here: the step's transient and the
#: model switch at the window's end both show).
ZOOM = (0.05, 0.2)

#: Line styles of the three filters after the truth (drawn thick and underneath).
FILTER_STYLES = (dict(ls="-", lw=0.9), dict(ls=":", lw=1.1), dict(ls="--", lw=0.9))


def states_around_step(case, names, t_step, ident_window, Rg_before, Rg_after,
                       show=("Iod", "Ioq", "I1d", "Vdc"), before=0.5):
    """Truth and the three filters' estimates of four states from ``before`` s ahead of
    the step (left, thinned to :data:`MAX_POINTS` points a line) and a zoom of the step
    and the collection window (right, :data:`ZOOM`), the collection window shaded.

    Parameters
    ----------
    case : pvdse_helpers.studies.RgCase
    names : sequence of str
        The system's state names.
    t_step, ident_window : float
        Step time and collection window (the identification window, the knob
        ``ident_window``) [s].
    Rg_before, Rg_after : float
        For the title [\u03a9].
    """
    names = list(names)
    t = case.t
    long_run = t >= max(0.0, t_step - before)
    zoom = (max(t[0], t_step - ZOOM[0]), min(t[-1], t_step + ident_window + ZOOM[1]))
    in_zoom = (t >= zoom[0]) & (t <= zoom[1])
    step = slice(None, None, max(1, int(np.ceil(long_run.sum() / MAX_POINTS))))
    fig, axes = plt.subplots(len(show), 2, figsize=(FIGURE_WIDTH, 1.6 * len(show) + 1.3), sharex="col",
                             squeeze=False, layout="constrained", gridspec_kw={"width_ratios": [1.5, 1]})
    for r, nm in enumerate(show):
        j = names.index(nm)
        for c, (sel, every) in enumerate(((long_run, step), (in_zoom, slice(None)))):
            ax = axes[r, c]
            tt = t[sel][every]
            ax.plot(tt, case.x[sel, j][every], color="k", lw=2.0, alpha=0.45, label="truth")
            for (label, xh), st in zip(case.estimates.items(), FILTER_STYLES):
                ax.plot(tt, xh[sel, j][every], label=label, **st)
            ax.axvspan(t_step, t_step + ident_window, color="orange", alpha=0.15,
                       label="data collection and re-identification")
            ax.set(ylabel=f"{nm} [{unit_of(nm)}]")
            plain_ticks(ax, "y")
        axes[r, 1].set_xlim(*zoom)
    axes[0, 0].set_title("from before the step to the end")
    axes[0, 1].set_title(window_title("around the step", zoom))
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    legend_outside(fig, loc="outside lower center", ncol=3)
    fig.suptitle(f"{system_title(case.system)}: truth and the three filters' estimates, "
                 f"Rg {Rg_before:g} \u2192 {Rg_after:g} \u03a9 at {t_step:g} s")
    return fig


#: How :func:`error_series` draws each filter's error (after the paper's lines): the
#: stale filter wide and pale underneath, the others narrower on top, so that curves
#: lying on one another all stay visible.
ERROR_STYLES = (dict(ls="-", lw=3.2, alpha=0.45, zorder=2),
                dict(ls="--", lw=1.6, zorder=3),
                dict(ls=":", lw=1.9, zorder=4))


def running_mean(t, e, width):
    """The mean of ``e`` over the last ``width`` seconds at every sample (shorter at the
    start of the record): a trailing moving average, which does not smear a step
    backwards in time."""
    e = np.asarray(e, dtype=float)
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    m = max(1, int(round(width / dt)))
    c = np.concatenate(([0.0], np.cumsum(e)))
    k = np.arange(1, len(e) + 1)
    lo = np.maximum(0, k - m)
    return (c[k] - c[lo]) / (k - lo)


def error_series(cases, t_step, ident_window, every=20, smooth=0.05, reference=1):
    """``||x - x_hat|| / ||x||`` of every filter over time, one column per system.

    Top: its running mean over the last ``smooth`` seconds (0.05 s, chosen here),
    every ``every``-th sample drawn, each filter in its own colour and line style
    (:data:`ERROR_STYLES`), with the paper's errors of the stale physics and the
    re-identified data-driven filter (20.47 and 0.15, from the ledger, a normalised
    error the paper does not define; the book compares its time mean after the step).
    Bottom: each other filter's running mean over the ``reference``-th filter's (by
    default the physics filter told of the new Rg), on a linear axis, from ``2 ident_window``
    before the step to the end: the three filters' errors differ by a few percent,
    which the top's logarithmic axis, spanning the paper's values too, cannot show."""
    systems = list(cases)
    fig, axes = plt.subplots(2, len(systems), figsize=(FIGURE_WIDTH, 6.4), sharey="row",
                             squeeze=False, layout="constrained",
                             gridspec_kw={"height_ratios": [1.4, 1]})
    values = []
    for col, system in enumerate(systems):
        ax, bottom = axes[0, col], axes[1, col]
        c = cases[system]
        k = slice(None, None, every)
        labels = list(c.estimates)
        smoothed = {label: running_mean(c.t, relative_error_series(c.x, xh), smooth)
                    for label, xh in c.estimates.items()}
        ref = labels[reference]
        near = c.t >= max(c.t[0], t_step - 2 * ident_window)
        for n, (label, st) in enumerate(zip(labels, ERROR_STYLES)):
            e = smoothed[label][k]
            values.append(e)
            ax.plot(c.t[k], e, color=f"C{n}", label=label, **st)
            if label != ref:
                bottom.plot(c.t[near][k], (smoothed[label][near] / smoothed[ref][near])[k],
                            color=f"C{n}", **st)
        bottom.axhline(1.0, color=f"C{reference}", ls="--", lw=1.0)
        for a in (ax, bottom):
            a.axvline(t_step, color="grey", ls=":", label="Rg step")
            a.axvline(t_step + ident_window, color="grey", ls="--", label="end of the collection window")
        lines = paper_line(ax, "rg.physics_error", "stale physics filter's error", color="C0",
                           ls=(0, (6, 2, 1, 2)), lw=1.0)
        lines += paper_line(ax, "rg.datadriven_error", "re-identified filter's error", color="C2",
                            ls=(0, (6, 2, 1, 2)), lw=1.0)
        values.append([ln.get_ydata()[0] for ln in lines])
        ax.set(xlabel="t [s]", title=system_title(system))
        bottom.set(xlabel="t [s]", title=window_title("around the step", (c.t[near][0], c.t[-1])))
        plain_ticks(bottom, "y")
    log_axis(axes[0, 0], "y", np.concatenate(values))
    axes[0, 0].set_ylabel(r"$\|x - \hat{x}\| \,/\, \|x\|$" + f", {smooth * 1e3:g} ms mean [1]")
    axes[1, 0].set_ylabel(f"error over that of\n\u201c{labels[reference]}\u201d [1]")
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8)
    return fig


#: the re-identification study's columns as the chapter's table names them
REID_COLUMNS = {"Rg": "Rg [\u03a9]", "Lg": "Lg [mH]", "Rg_rel_error": "|Rg error| [%]",
                "Lg_rel_error": "|Lg error| [%]", "cond": "library condition number [1]",
                "n_missing": "physical terms missing", "filter_error": "UKF error [1]",
                "stale_filter_error": "stale physics UKF error [1]"}


def reidentification_table(study):
    """The re-identification study (:func:`pvdse_helpers.studies.reidentification_study`)
    for the page: one row per excitation factor and data source, the columns named in
    words with their units, Lg in mH and the relative errors in %. A resistance the model
    does not carry (no Rg term identified) stays missing, shown as a dash."""
    t = study.set_index(["level", "source"]).copy()
    t["Lg"] = 1e3 * t["Lg"]
    t[["Rg_rel_error", "Lg_rel_error"]] = 100 * t[["Rg_rel_error", "Lg_rel_error"]]
    t.index = t.index.set_names(["excitation factor [1]", "regressed on"])
    return t[list(REID_COLUMNS)].rename(columns=REID_COLUMNS)


#: the formats of :func:`reidentification_table`'s columns on the page: one format for
#: the condition numbers (from 1e3 to 1e22 on these data)
REID_FORMATS = {"Rg [\u03a9]": lambda v: f"{v + 0.0:.4g}", "Lg [mH]": "{:.4g}", "|Rg error| [%]": "{:.2f}",
                "|Lg error| [%]": "{:.2f}", "library condition number [1]": "{:.2e}",
                "physical terms missing": "{:.0f}", "UKF error [1]": "{:.3g}",
                "stale physics UKF error [1]": "{:.3g}"}


def reidentification_styled(study):
    """:func:`reidentification_table` as the page shows it (:data:`REID_FORMATS`, a
    dash for a missing value); a pandas Styler."""
    return styled(reidentification_table(study), REID_FORMATS)


#: the columns of :func:`pvdse_helpers.paper.paper_scale_table` on the page
SCALE_COLUMNS = {"stale": "stale physics filter", "data-driven": "re-identified data-driven filter",
                 "ratio": "ratio stale / data-driven",
                 "stale / paper": "stale filter / paper's",
                 "data-driven / paper": "data-driven filter / paper's"}


def readings_table(scales, factor):
    """The readings of the two filters' errors beside the paper's
    (:func:`pvdse_helpers.paper.paper_scale_table`, one or more windows stacked as the
    first index level) for the page: every definition and reading in words with its
    unit in brackets (:data:`pvdse_helpers.paper.grid_resistance.READING_LABELS`), the
    values to three significant digits, and for each row which of the two filters'
    values lies within ``factor`` of the paper's (``near_both`` is "both"). A pandas
    Styler; ``scales`` is left alone."""
    t = scales[list(SCALE_COLUMNS)].copy()
    t[f"within a factor {factor:g} of the paper's"] = [
        near_paper(r["stale / paper"], r["data-driven / paper"], factor) for _, r in scales.iterrows()]
    level = t.index.nlevels - 1
    t = t.rename(index=READING_LABELS, level=level if t.index.nlevels > 1 else None)
    t.index = t.index.set_names([{"definition": "definition or reading [unit]"}.get(n, n)
                                 for n in t.index.names])
    return styled(t, {c: "{:.3g}" for c in SCALE_COLUMNS.values()}, SCALE_COLUMNS)


def reidentification(study, system):
    """The re-identified Rg's error and the filter's error against the excitation factor.

    Parameters
    ----------
    study : pandas.DataFrame
        From :func:`pvdse_helpers.studies.reidentification_study`.
    system : str
        For the title.
    """
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 3.6), layout="constrained")
    for source, grp in study.groupby("source"):
        axes[0].plot(grp.level, grp.Rg_rel_error * 100, "o-", label=f"re-identified from the {source}")
        lost = grp[grp.Rg.isna()]
        axes[0].plot(lost.level, np.full(len(lost), 100.0), "x", color="red", ms=9)
        axes[1].plot(grp.level, grp.filter_error, "o-", label=f"re-identified from the {source}")
    axes[0].plot([], [], "x", color="red", ms=9, label="no Rg term identified (drawn at 100 %)")
    axes[1].axhline(study.stale_filter_error.iloc[0], color="k", ls=":", label="stale physics")
    axes[0].set(xlabel="excitation factor [1]", ylabel="|Rg error| [%]",
                title=f"Re-identified Rg ({system_title(system).lower()})")
    axes[1].set(xlabel="excitation factor in the window [1]", ylabel=r"mean $\|x - \hat{x}\| \,/\, \|x\|$ [1]",
                title="UKF with that model (check record)")
    log_axis(axes[0], "y", np.append(study.Rg_rel_error.to_numpy(dtype=float) * 100, 100.0))
    log_axis(axes[1], "y", np.append(study.filter_error.to_numpy(dtype=float),
                                     study.stale_filter_error.iloc[0]))
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8)
    return fig


def errors_by_stream(case, t_step, ident_window, smooth=0.02, every=10, before=0.3):
    """Each filter's error against the truth, ``||x - x_hat|| / ||x||`` (its running mean
    over the last ``smooth`` seconds, 20 ms chosen here: a few PMU periods), one panel per
    measurement stream the case ran (:attr:`RgCase.stream_estimates`), from ``before``
    seconds ahead of the step to the end, on one logarithmic axis shared by the panels:
    where the stream's own error dominates, the three filters lie on one line; where it
    does not, the stale filter's error stands above the others after the step.

    Parameters
    ----------
    case : pvdse_helpers.studies.RgCase
        Run with several ``streams``.
    t_step, ident_window : float
        Step time and collection window (the identification window, the knob
        ``ident_window``) [s].
    """
    if not case.stream_estimates:
        raise ValueError("the case ran one stream only: pass streams= to grid_resistance_case")
    streams = list(case.stream_estimates)
    ncol = 2 if len(streams) > 1 else 1
    nrow = int(np.ceil(len(streams) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(FIGURE_WIDTH, 2.1 * nrow + 1.1), sharex=True, sharey=True,
                             squeeze=False, layout="constrained")
    near = case.t >= max(case.t[0], t_step - before)
    k = slice(None, None, every)
    values = []
    for ax, st in zip(axes.ravel(), streams):
        for n, (label, xh) in enumerate(case.stream_estimates[st].items()):
            e = running_mean(case.t, relative_error_series(case.x, xh), smooth)[near][k]
            values.append(e)
            ax.plot(case.t[near][k], e, color=f"C{n}", label=label, **ERROR_STYLES[n])
        ax.axvline(t_step, color="grey", ls=":", lw=1.0, label="Rg step")
        ax.axvline(t_step + ident_window, color="grey", ls="--", lw=1.0, label="end of the collection window")
        ax.set_title(STREAM_WORDS[st] + (" (the case's)" if st == case.stream else ""), fontsize=10)
    for ax in axes.ravel()[len(streams):]:
        ax.set_visible(False)
    log_axis(axes[0, 0], "y", np.concatenate(values))
    for ax in axes[:, 0]:
        ax.set_ylabel(r"$\|x - \hat{x}\| / \|x\|$" + f", {smooth * 1e3:g} ms mean [1]", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    legend_outside(fig, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle(f"{system_title(case.system)}: each filter's error on each measurement stream",
                 fontsize=11)
    return fig


#: the columns of :func:`stream_table`: ``{summary column: column on the page}``
STREAM_COLUMNS = {
    "physics, stale Rg | after re-identification": "stale physics [1]",
    "physics, Rg known | after re-identification": "physics, Rg known [1]",
    "data-driven, re-identified | after re-identification": "data-driven, re-identified [1]",
    "contrast": "stale / data-driven [1]",
    "stale / data-driven, after re-identification (std)": "its std over the seeds [1]",
    "stale / data-driven, after the step": "stale / data-driven, after the step [1]",
    "loses track": "stale filter loses track",
}


def stream_table(summary):
    """:func:`pvdse_helpers.paper.rg_stream_summary` for the page: one row per stream in
    words, the three filters' mean errors after re-identification, the contrast and its
    spread over the seeds, and the verdict in words; a pandas Styler."""
    t = summary[list(STREAM_COLUMNS)].copy()
    t["loses track"] = t["loses track"].map({True: "yes", False: "no"})
    t.index = [STREAM_WORDS[s] for s in t.index]
    t.index.name = "measurement stream"
    return styled(t, "{:.3g}", STREAM_COLUMNS)
