"""Chapter 09's figures (the identification methods of Table I compared)."""
from __future__ import annotations

from html import escape

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..claimdata.recorder import anchor_rows, claims_text, fold_html as _fold
from ..streams import STREAM_WORDS
from ..systems import get_system
from .style import FIGURE_WIDTH, MISSING, SYSTEM_WORDS, legend_outside, log_axis, system_title, unit_of

#: the comparison's columns as the chapter's tables name them
COLUMN_NAMES = {
    "one_step": "one-step error [1]", "free_run": "free-run error [1]",
    "ukf_all": "UKF error, all states [1]", "ukf_currents": "UKF error, unmeasured currents [1]",
    "n_terms": "nonzero coefficients", "fit_seconds": "identification time [s]",
    "fit_ms": "identification time [ms]", "reid_ms": "re-identification wall time [ms]",
    "before": "before the event [1]", "after": "after, model kept [1]",
    "after_reid": "after, re-identified [1]", "before_currents": "currents, before [1]",
    "after_currents": "currents, after, model kept [1]",
    "after_reid_currents": "currents, after, re-identified [1]",
    "reid_seconds": "re-identification wall time [s]",
    "reid_cpu_seconds": "re-identification CPU time [s]",
    "reid_cpu_ms": "re-identification CPU time [ms]",
    "switch_ms": "switch delay after the window [ms]",
}
#: index and column-level names in words
LEVEL_NAMES = {"ident_noise_std": "identification noise std [A or V]"}

#: The panels of :func:`noise_degradation`: (column of ``Comparison.runs``, title, y label).
DEGRADATION_PANELS = (
    ("one_step", "one-step error", "one-step / mean step [1]"),
    ("free_run", "free-run error", r"$\|x - x_\mathrm{free}\| / \|x\|$ [1]"),
    ("ukf_currents", "UKF, unmeasured currents", r"$\|i - \hat{\imath}\| / \|i\|$ [1]"),
)



def noise_degradation(comparison, settings, label):
    """Each method's one-step, free-run and filter errors against the identification
    noise std, one row per system (a diverged free run or filter is left out).

    Parameters
    ----------
    comparison : pvdse_helpers.studies.methods.Comparison
        Its ``runs`` table.
    settings : pvdse_helpers.studies.methods.ComparisonSettings
        The systems and methods drawn.
    label : dict
        ``{method key: legend label}``.
    """
    runs = comparison.runs
    systems = list(settings.systems)
    fig, axes = plt.subplots(len(DEGRADATION_PANELS), len(systems),
                             figsize=(FIGURE_WIDTH, 2.3 * len(DEGRADATION_PANELS) + 1.0), squeeze=False,
                             layout="constrained", sharex=True)
    for col_axes, system in zip(axes.T, systems):
        r = runs[runs.system == system]
        for n, (ax, (col, title, ylabel)) in enumerate(zip(col_axes, DEGRADATION_PANELS)):
            values = []
            for key in settings.methods:
                g = r[r.method == key].sort_values("ident_noise_std")
                y = g[col].replace(np.inf, np.nan)
                values.append(y.to_numpy(dtype=float))
                ax.plot(g.ident_noise_std, y, "o-", label=label[key])
            log_axis(ax, "x", r.ident_noise_std.to_numpy(dtype=float), margin=0.2, at_values=True)
            log_axis(ax, "y", np.concatenate(values))
            # the system named once, over its column
            ax.set(ylabel=ylabel, title=f"{system_title(system)}: {title}" if n == 0 else title)
        col_axes[-1].set_xlabel("identification noise std [A, V]")
    stream = getattr(settings, "stream", None)
    if stream:
        fig.suptitle(f"UKF on the stream: {STREAM_WORDS[stream]}", fontsize=10)
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8)
    return fig


def event_errors(comparison, settings, label, state="Iod", avg=0.01):
    """The absolute error of one state (``avg``-second moving mean) of every method's
    filter through the ``Rg`` step of the last system: with the model kept (left) and
    re-identified after the collection window (right).

    Parameters
    ----------
    comparison : pvdse_helpers.studies.methods.Comparison
        Its ``examples[(system, "Rg")] = (t, x, {filter: x_hat})``.
    settings : pvdse_helpers.studies.methods.ComparisonSettings
    label : dict
        ``{method key: legend label}``.
    state : str
        A state of the system [A or V].
    avg : float
        Width of the moving mean [s].
    """
    system = settings.systems[-1]
    t, x, shown = comparison.examples[(system, "Rg")]
    j = get_system(system).states.index(state)
    win = max(1, int(round(avg / float(t[1] - t[0]))))
    kernel = np.ones(win) / win

    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH, 4.4), sharey=True, layout="constrained")
    values = []
    for ax, reid in zip(axes, (False, True)):
        for n, key in enumerate(settings.methods):
            name = key + (" (re-identified)" if reid else "")
            if name in shown:
                e = np.convolve(np.abs(x[:, j] - shown[name][:, j]), kernel, mode="same")
                values.append(e)
                ax.plot(t, e, lw=0.9, color=f"C{n}", label=label[key])
        ax.axvline(settings.t_event, color="grey", ls=":", label="Rg step")
        ax.axvline(settings.t_event + settings.ident_window, color="grey", ls="--",
                   label="end of the collection window")
        ax.set(xlabel="t [s]", title=("re-identified" if reid else "model kept"))
    if values:
        log_axis(axes[0], "y", np.concatenate(values))
    axes[0].set_ylabel(f"|{state} - estimate|, {avg * 1e3:g} ms mean [{unit_of(state)}]")
    fig.suptitle(f"{system_title(system)}: Rg step at {settings.t_event:g} s, window ends at "
                 f"{settings.t_event + settings.ident_window:g} s"
                 + (f"\n(stream: {STREAM_WORDS[settings.stream]})" if getattr(settings, "stream", None) else ""),
                 fontsize=10)
    legend_outside(fig, loc="outside lower center", ncol=2, fontsize=8)
    return fig


def table(df, formats):
    """A table of the comparison (:meth:`Comparison.main`, a pivot of its runs,
    :meth:`Comparison.event_means`) for the page: ``formats`` (one format, or one per
    column of ``df``) applied, then the columns (or the first column level), the systems
    and the level names in words (:data:`COLUMN_NAMES`), the noise stds as numbers and a
    missing value as a dash. Returns a pandas Styler."""
    out = df.rename(index=SYSTEM_WORDS)
    out.index = out.index.set_names([LEVEL_NAMES.get(n, n) for n in out.index.names])
    multi = out.columns.nlevels > 1
    out = out.rename(columns=COLUMN_NAMES, level=0 if multi else None)
    out.columns = out.columns.set_names([LEVEL_NAMES.get(n, n) for n in out.columns.names])
    if isinstance(formats, dict):
        formats = {COLUMN_NAMES.get(k, k): v for k, v in formats.items()}
    styled = out.style.format(formats, na_rep=MISSING)
    for axis, labels in ((0, out.index), (1, out.columns)):
        for level in range(labels.nlevels):
            if labels.get_level_values(level).dtype.kind == "f":
                styled = styled.format_index("{:g}", axis=axis, level=level)
    return styled


#: Table I's columns (:func:`pvdse_helpers.paper.methods.table_one`) in words, as
#: (column group, column) of a two-level header
TABLE_ONE_GROUPS = {"linearization_independent": "linearization-independent",
                    "adaptable": "adaptable for model variation"}


def table_one(df):
    """Table I beside the measured verdicts (:func:`pvdse_helpers.paper.methods.table_one`)
    for the page: a two-level header in words (each column of the paper's Table I over
    its "paper" and "measured" marks), a dash where the paper's row holds no claim, and
    room for the prior-knowledge judgement, the one column of sentences. A pandas
    Styler; ``df`` is left alone."""
    cols = []
    for c in df.columns:
        if ": " in c:
            group, what = c.split(": ", 1)
            cols.append((TABLE_ONE_GROUPS.get(group, group.replace("_", " ")), what))
        elif c == "prior knowledge (judged)":
            cols.append(("prior knowledge-independent", "judged"))
        else:
            cols.append((c, ""))
    out = df.replace({"-": MISSING})
    out.columns = pd.MultiIndex.from_tuples(cols)
    text = [c for c in out.columns if c[0] == "prior knowledge-independent"]
    marks = [c for c in out.columns if c[1] in ("paper", "measured")]
    return (out.style.set_properties(subset=text, **{"min-width": "12em", "text-align": "left"})
            .set_properties(subset=marks, **{"text-align": "center"}))


def claims_table(df):
    """The chapter's claim records (``Recorder.table()``) for the page's 688 px column: the
    long notes folded (their first clause shown, the rest on a click), the ids broken at
    their dots, the robustness of a verdict beside its status where the records carry
    it, each row with its claim's anchor. A pandas Styler's HTML; ``df`` is left alone."""
    out = df.copy()
    out["id"] = [escape(str(i)).replace(".", ".<wbr>").replace("_", "_<wbr>") for i in out["id"]]
    out = claims_text(out)
    out["note"] = [_fold(n) for n in out["note"]]
    out = out.drop(columns=[c for c in ("where",) if c in out])
    styles = [{"selector": "", "props": [("table-layout", "fixed"), ("width", "100%"),
                                        ("font-size", "0.85em")]},
              {"selector": "td, th", "props": [("overflow-wrap", "anywhere"), ("vertical-align", "top")]}]
    widths = {"id": "10em", "paper value": "5em", "this book's value": "5em", "unit": "3em",
              "status": "6em", "note": "auto"}
    styled = out.style.hide(axis="index").set_table_styles(styles)
    for col, w in widths.items():
        if col in out:
            styled = styled.set_properties(subset=[col], **{"width": w})
    return _AnchoredTable(styled, list(df["id"]))


class _AnchoredTable:
    """A Styler whose HTML gives each row its claim's anchor
    (:func:`pvdse_helpers.claimdata.recorder.anchor_rows`)."""

    def __init__(self, styler, ids):
        self.styler, self.ids = styler, ids

    def to_html(self) -> str:
        return anchor_rows(self.styler.to_html(), self.ids)

    def _repr_html_(self) -> str:
        return self.to_html()
