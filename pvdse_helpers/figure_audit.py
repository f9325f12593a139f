"""Check every figure a chapter draws, as it is drawn: each visible Axes needs an x and a
y label with a unit in brackets (``"time [s]"``, ``"relative error [1]"``) and a title
that is words, not an identifier.

The build sets ``PVDSE_FIGURE_AUDIT`` to a folder and ``PVDSE_NOTEBOOK`` to the chapter's
name for every chapter's kernel; :func:`install` (called by the book's figure style,
:func:`pvdse_helpers.plots.apply_style`) then wraps matplotlib's
``FigureCanvasBase.print_figure``, the one call every backend makes to render a figure
(the notebook's inline display and ``savefig`` alike), and appends one JSON line per Axes
to ``<folder>/<notebook>.jsonl``; the build keeps that file beside the cached chapter as
``build/executed/<nb>.figures.jsonl``. The tests read those lines after the fast build.
matplotlib has no hook of its own for "a figure is about to be rendered", hence the
wrapper. :func:`legends_over_axes` and :func:`overlapping_tick_labels` are the figure
tests' checks of a drawn figure's layout.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

ENV = "PVDSE_FIGURE_AUDIT"
NOTEBOOK_ENV = "PVDSE_NOTEBOOK"        # the audit file's name (the build sets the chapter's)
UNIT = re.compile(r"\[[^\]]+\]")
IDENTIFIER = re.compile(r"\b[a-z]+_[a-z_]+\b")      # single_stage, mean_relative_norm


_TICK_LABELS = {"x": ("labelbottom", "labeltop"), "y": ("labelleft", "labelright")}


def _labelled_by_a_sibling(ax, axis) -> bool:
    """True when ``ax`` shows no tick labels on ``axis`` and shares that axis with an
    Axes whose label carries a unit (the panels of a column above the one labelled
    ``"t [s]"``): the reader reads the quantity there."""
    params = getattr(ax, f"{axis}axis").get_tick_params(which="major")
    if any(params.get(k, False) for k in _TICK_LABELS[axis]):
        return False
    group = getattr(ax, f"get_shared_{axis}_axes")().get_siblings(ax)
    return any(o is not ax and o.get_visible() and o.axison
               and UNIT.search(getattr(o, f"get_{axis}label")()) for o in group)


def axes_problems(ax) -> list:
    """What an Axes lacks: ``["x label", "y unit", ...]`` (empty when it is fine).

    An axis without a label passes only when it shows no tick labels and shares its
    scale with an Axes whose label has a unit (:func:`_labelled_by_a_sibling`). A colorbar
    has one scale: only its long axis needs a label with a unit."""
    if not ax.get_visible() or not ax.axison:
        return []
    out = []
    colorbar = getattr(ax, "_colorbar", None)     # set by matplotlib on a colorbar's Axes
    for axis in ("x", "y"):
        if colorbar is not None and axis != ("y" if colorbar.orientation == "vertical" else "x"):
            continue
        label = getattr(ax, f"get_{axis}label")()
        if not label.strip():
            if not _labelled_by_a_sibling(ax, axis):
                out.append(f"{axis} label")
        elif not UNIT.search(label):
            out.append(f"{axis} unit in [brackets] ({label!r})")
    title = ax.get_title()
    if IDENTIFIER.search(title):
        out.append(f"a title in words ({title!r})")
    return out


def legends_over_axes(fig) -> list:
    """``(legend text, axes title)`` for every legend of ``fig`` (the figure's and the
    Axes') whose drawn box intersects a visible Axes' data area; draws the figure."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    out = []
    for leg in legends:
        box = leg.get_window_extent(renderer)
        first = leg.get_texts()[0].get_text() if leg.get_texts() else ""
        for ax in fig.axes:
            if ax.get_visible() and ax.axison and box.overlaps(ax.get_window_extent(renderer)):
                out.append((first, ax.get_title()))
    return out


def overlapping_tick_labels(ax, axis="x") -> list:
    """Pairs of visible tick labels of ``ax``'s ``axis`` whose drawn boxes intersect
    (``[("0.2", "0.25"), ...]``); draws the figure."""
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    labels = [t for t in getattr(ax, f"get_{axis}ticklabels")() if t.get_visible() and t.get_text()]
    lo, hi = ax.get_xlim() if axis == "x" else ax.get_ylim()
    lo, hi = min(lo, hi), max(lo, hi)
    shown = [t for t in labels
             if lo <= (t.get_position()[0] if axis == "x" else t.get_position()[1]) <= hi]
    boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in shown]
    return [(a, b) for i, (a, ba) in enumerate(boxes) for b, bb in boxes[i + 1:]
            if ba.overlaps(bb)]


#: the width a figure is shown at in the book's column [CSS px] (sphinx-book-theme's
#: article column at a 1280 px window) and the least height of its text there [px]
COLUMN_PX = 688
MIN_TEXT_PX = 9.0


def smallest_font_pt(fig) -> float:
    """The smallest font size [pt] of the figure's visible, non-empty texts (titles,
    labels, tick labels, legends, annotations); NaN when it has none."""
    # matplotlib takes 0.23 s (python -X importtime), which --help needs not
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties
    from matplotlib.text import Text

    sizes = [t.get_fontsize() for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip()]
    # tick labels get their text only when drawn, after this audit: their size is the
    # axis' tick parameter (or the rc default) wherever labels are shown
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        for axis in ("x", "y"):
            params = getattr(ax, f"{axis}axis").get_tick_params(which="major")
            if any(params.get(k, False) for k in _TICK_LABELS[axis]):
                size = params.get("labelsize", mpl.rcParams[f"{axis}tick.labelsize"])
                sizes.append(FontProperties(size=size).get_size_in_points())
    return float(min(sizes)) if sizes else float("nan")


def displayed_text_px(width_in, font_pt, column_px=COLUMN_PX) -> float:
    """The height [px] that text of ``font_pt`` points has on a figure ``width_in``
    inches wide shown in a column of ``column_px`` (a figure wider than the column is
    shrunk to it, a narrower one shown as drawn at 100 dpi, the inline backend's)."""
    natural_px = width_in * 100.0
    return font_pt * 100.0 / 72.0 * min(1.0, column_px / natural_px)


def audit_figure(fig) -> list:
    """One record per Axes of ``fig``: its title, labels and problems, and the figure's
    width [in] and smallest font [pt] (for the text height it is shown at)."""
    sup = fig._suptitle.get_text() if getattr(fig, "_suptitle", None) else ""
    width = float(fig.get_size_inches()[0])
    font = smallest_font_pt(fig)
    return [{"figure": sup, "axes": ax.get_title(), "xlabel": ax.get_xlabel(),
             "ylabel": ax.get_ylabel(), "problems": axes_problems(ax), "width_in": width,
             "min_font_pt": font} for ax in fig.axes]


def describe(fig) -> str:
    """A figure in words, for its alternative text: its title, then each panel's title and
    axes (``"Bus voltages. Panel 'PV1': time [s] against Vod [V]"``)."""
    sup = fig._suptitle.get_text() if getattr(fig, "_suptitle", None) else ""
    parts = [sup] if sup else []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        xl, yl, title = ax.get_xlabel(), ax.get_ylabel(), ax.get_title()
        axes = f"{yl} against {xl}" if xl and yl else (yl or xl)
        parts.append((f"panel '{title}': " if title else "panel: ") + (axes or "no axis labels"))
    return ". ".join(parts) or "figure"


def install_alt_text() -> bool:
    """Give every inline figure's PNG output its description (:func:`describe`) as
    ``metadata['image/png']['alt']``; the build turns it into the page's alternative text.

    matplotlib-inline builds that metadata in ``_fetch_figure_metadata`` and has no hook
    for more keys, hence the wrapper. Returns whether the inline backend was found."""
    try:
        # matplotlib_inline takes 0.92 s (python -X importtime), which --help needs not
        from matplotlib_inline import backend_inline
    except ImportError:
        return False
    original = backend_inline._fetch_figure_metadata
    if getattr(original, "_pvdse_alt", False):
        return True

    def fetch(fig):
        meta = original(fig) or {}
        meta = dict(meta)
        meta["image/png"] = dict(meta.get("image/png", {}), alt=describe(fig))
        return meta

    fetch._pvdse_alt = True
    backend_inline._fetch_figure_metadata = fetch
    return True


def install(folder=None, notebook=None) -> bool:
    """Audit every rendered figure into ``folder`` (default: ``$PVDSE_FIGURE_AUDIT``);
    returns whether the audit is on. Installing twice wraps once."""
    folder = folder or os.environ.get(ENV)
    if not folder:
        return False
    # matplotlib takes 0.23 s (python -X importtime), which --help needs not
    from matplotlib.backend_bases import FigureCanvasBase

    if getattr(FigureCanvasBase.print_figure, "_pvdse_audit", False):
        return True
    out = Path(folder) / f"{notebook or os.environ.get(NOTEBOOK_ENV, os.getpid())}.jsonl"
    out.parent.mkdir(parents=True, exist_ok=True)
    original = FigureCanvasBase.print_figure

    def print_figure(self, *args, **kwargs):
        with out.open("a") as fh:
            for rec in audit_figure(self.figure):
                fh.write(json.dumps(rec) + "\n")
        return original(self, *args, **kwargs)

    print_figure._pvdse_audit = True
    FigureCanvasBase.print_figure = print_figure
    return True


def read(folder) -> list:
    """Every audit record under ``folder``, each with its ``notebook``."""
    recs = []
    for path in sorted(Path(folder).glob("*.jsonl")):
        for line in path.read_text().splitlines():
            if line.strip():
                recs.append(dict(json.loads(line), notebook=path.stem))
    return recs
