"""Check every figure a chapter draws, as it is drawn: each visible Axes needs an x and a
y label with a unit in brackets (``"time [s]"``, ``"relative error [1]"``) and a title
that is words, not an identifier; and the figure, drawn (matplotlib's own text extents),
must read: no text on another (:func:`overlapping_texts`), tick labels apart
(:func:`crowded_tick_labels`), no legend on a data marker or on data where another place
is free (:func:`legends_on_data`), all of it :func:`layout_problems`; and the records
keep the width of the image written (:func:`image_width_in`: the inline display's tight
box, not ``figsize``) and the smallest font, from which the text's height in the column
follows (:func:`displayed_text_px`).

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
import math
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


def legends_over_axes(fig, renderer=None) -> list:
    """``(legend text, axes title)`` for every legend of ``fig`` (the figure's and the
    Axes') whose drawn box intersects a visible Axes' data area; draws the figure unless
    given the ``renderer`` of a drawing of it (:func:`layout_problems` takes the same)."""
    renderer = renderer or _renderer(fig)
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
    return crowded_tick_labels(ax, axis, gap_em=0.0)


#: the width a figure is shown at in the book's column [CSS px] (sphinx-book-theme's
#: article column at a 1280 px window) and the least height of its text there [px]: a
#: font size (an em) of 11 px, whose digits are about 8 px high, the least a reader of
#: the pages reads without effort; 8 pt text on a figure shown at its drawn size
COLUMN_PX = 688
MIN_TEXT_PX = 11.0

#: two texts whose drawn boxes come closer than this in both directions run together
#: [px]; negative, a gap (two unit names side by side, "PV1PV2", touch without overlapping)
OVERLAP_PX = -1.0
#: the least gap between two tick labels of one axis, a fraction of their font size (a
#: quarter of an em, about a space): closer, a reader takes two numbers for one
TICK_GAP_EM = 0.25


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
    shrunk to it, a narrower one shown as drawn at 100 dpi, the inline backend's).
    ``width_in`` is the width of the image, which for the notebook's inline display
    (``bbox_inches="tight"``) is the drawn content's, not ``figsize``: a title or legend
    that sticks out widens the image, and the column shrinks all of it."""
    natural_px = width_in * 100.0
    return font_pt * 100.0 / 72.0 * min(1.0, column_px / natural_px)


def _renderer(fig):
    """The figure drawn without rasterizing (text extents and the constrained layout
    known), and its renderer."""
    fig.draw_without_rendering()
    # the canvas' own renderer for Agg (the inline backend's); any other canvas is
    # switched to Agg by matplotlib for the same answer
    get = getattr(fig.canvas, "get_renderer", None)
    return get() if get is not None else fig._get_renderer()


def image_width_in(fig, bbox_inches=None, renderer=None) -> float:
    """The width [in] of the image ``savefig``/the inline display writes: ``figsize``, or
    with ``bbox_inches="tight"`` the drawn content's width plus ``savefig.pad_inches``
    on either side."""
    # matplotlib takes 0.23 s (python -X importtime), which --help needs not
    import matplotlib as mpl

    if bbox_inches != "tight":
        return float(fig.get_size_inches()[0])
    renderer = renderer or _renderer(fig)
    return float(fig.get_tightbbox(renderer).width + 2 * mpl.rcParams["savefig.pad_inches"])


def _in_view(ax, axis, label) -> bool:
    lo, hi = ax.get_xlim() if axis == "x" else ax.get_ylim()
    pos = label.get_position()[0 if axis == "x" else 1]
    return min(lo, hi) <= pos <= max(lo, hi)


def _tick_labels(ax, axis):
    """The visible, non-empty tick labels (major and minor) of ``ax``'s ``axis`` whose
    ticks lie in view (matplotlib keeps labels beyond the limits, undrawn)."""
    if not getattr(ax, f"{axis}axis").get_visible():
        return []
    return [t for t in getattr(ax, f"get_{axis}ticklabels")(which="both")
            if t.get_visible() and t.get_text().strip() and _in_view(ax, axis, t)]


def _short(text, n=30) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[:n - 3] + "..."


def _text_items(fig, renderer) -> list:
    """``(name, group, bbox)`` of every drawn text of ``fig``: the figure's titles, texts
    and legends, and per Axes its titles, axis labels, legend, texts and annotations and
    tick labels. The tick labels of one axis form one group; every other text is its
    own."""
    # matplotlib takes 0.23 s (python -X importtime), which --help needs not
    from matplotlib.text import Text

    items, seen = [], set()

    def add(name, group, artist):
        if artist is None or not artist.get_visible() or id(artist) in seen:
            return               # (the suptitle is one of the figure's texts too)
        seen.add(id(artist))
        if isinstance(artist, Text) and not artist.get_text().strip():
            return
        box = artist.get_window_extent(renderer)
        if box.width > 0 and box.height > 0 and all(map(math.isfinite, box.extents)):
            items.append((name, group, box))

    for attr, what in (("_suptitle", "suptitle"), ("_supxlabel", "figure x label"),
                       ("_supylabel", "figure y label")):
        art = getattr(fig, attr, None)
        if art is not None:
            add(f"{what} {_short(art.get_text())!r}", id(art), art)
    for t in fig.texts:
        add(f"figure text {_short(t.get_text())!r}", id(t), t)
    for leg in fig.legends:
        first = leg.get_texts()[0].get_text() if leg.get_texts() else ""
        add(f"figure legend {_short(first)!r}", id(leg), leg)
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        panel = f"panel {_short(ax.get_title()) or i + 1!r}"
        for t in (ax.title, ax._left_title, ax._right_title):
            add(f"{panel} title", id(t), t)
        if ax.axison:
            for axis in ("x", "y"):
                label = getattr(ax, f"{axis}axis").label
                if getattr(ax, f"{axis}axis").get_visible():
                    add(f"{panel} {axis} label {_short(label.get_text())!r}", id(label), label)
                for t in _tick_labels(ax, axis):
                    add(f"{panel} {axis} tick label {t.get_text()!r}", (id(ax), axis), t)
        leg = ax.get_legend()
        if leg is not None:
            first = leg.get_texts()[0].get_text() if leg.get_texts() else ""
            add(f"{panel} legend {_short(first)!r}", id(leg), leg)
        for t in ax.texts:
            add(f"{panel} text {_short(t.get_text())!r}", id(t), t)
    return items


def _overlaps(a, b, margin=OVERLAP_PX) -> bool:
    """Whether boxes ``a`` and ``b`` share more than ``margin`` px in both directions (a
    negative ``margin``: come closer than its size)."""
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > margin
            and min(a.y1, b.y1) - max(a.y0, b.y0) > margin)


def overlapping_texts(fig, renderer=None) -> list:
    """Pairs of drawn texts of ``fig`` whose boxes overlap (``[("panel 'PV1' title",
    "figure legend 'truth'"), ...]``): titles, the suptitle, axis labels, legends, texts
    and annotations against each other, and tick labels against all of them and against
    other axes' tick labels (the tick labels of one axis against each other are
    :func:`crowded_tick_labels`'). Draws the figure."""
    renderer = renderer or _renderer(fig)
    items = _text_items(fig, renderer)
    return [(na, nb) for i, (na, ga, ba) in enumerate(items) for nb, gb, bb in items[i + 1:]
            if ga != gb and _overlaps(ba, bb)]


def crowded_tick_labels(ax, axis="x", renderer=None, gap_em=TICK_GAP_EM) -> list:
    """Pairs of neighbouring tick labels of ``ax``'s ``axis`` closer than ``gap_em`` of
    their font size (``[("0.2", "0.25"), ...]``; overlapping ones too). Draws the figure
    unless given its ``renderer``."""
    renderer = renderer or _renderer(ax.figure)
    labels = _tick_labels(ax, axis)
    out = []
    for i, a in enumerate(labels):
        gap = gap_em * a.get_fontsize() * ax.figure.dpi / 72.0
        ba = a.get_window_extent(renderer)
        ba = type(ba).from_extents(ba.x0 - gap, ba.y0 - gap, ba.x1 + gap, ba.y1 + gap)
        for b in labels[i + 1:]:
            if _overlaps(ba, b.get_window_extent(renderer), margin=0.0):
                out.append((a.get_text(), b.get_text()))
    return out


def _legend_fontsize_px(leg, dpi) -> float:
    texts = leg.get_texts()
    size = texts[0].get_fontsize() if texts else 10.0
    return size * dpi / 72.0


def _data_marks(ax):
    """What matplotlib's ``loc="best"`` keeps a legend off, in display coordinates: the
    paths of lines, patches and line or polygon collections, the points of scatters; and
    the markers alone (of lines drawn with a marker, and of scatters)."""
    # matplotlib takes 0.23 s (python -X importtime), which --help needs not
    from matplotlib.collections import PathCollection

    paths, points, markers = [], [], []
    for line in ax.lines:
        if line.get_visible():
            path = line.get_transform().transform_path(line.get_path())
            paths.append(path)
            if line.get_marker() not in (None, "", " ", "None", "none"):
                markers.append(path.vertices)
    for patch in ax.patches:
        if patch.get_visible():
            paths.append(patch.get_transform().transform_path(patch.get_path()))
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        if isinstance(coll, PathCollection):          # a scatter: its points are its data
            if len(coll.get_offsets()):
                pts = coll.get_offset_transform().transform(coll.get_offsets())
                points.append(pts)
                markers.append(pts)
        else:                          # fill_between, error bars: their paths in place
            paths.extend(coll.get_transform().transform_path(p) for p in coll.get_paths())
    return paths, points, markers


def _covered(box, paths, points) -> int:
    """How much of the data ``box`` covers, matplotlib's "best" measure: vertices and
    points inside and paths crossing it."""
    n = sum(box.count_contains(p.vertices) for p in paths)
    n += sum(box.count_contains(p) for p in points)
    n += sum(bool(p.intersects_bbox(box, filled=False)) for p in paths)
    return int(n)


def legends_on_data(fig, renderer=None) -> list:
    """``(legend text, axes title, covered, best, hidden)`` for each legend drawn inside
    its Axes that hides a data marker (``hidden``: markers of lines and scatters inside
    its box; a point under a legend is a value lost) or covers data (``covered``, counted
    as matplotlib's ``loc="best"`` counts: vertices and points inside the box and lines
    crossing it) where one of matplotlib's nine placements inside the Axes would cover
    less (``best``). Draws the figure."""
    # matplotlib takes 0.23 s (python -X importtime), which --help needs not
    from matplotlib.transforms import Bbox

    renderer = renderer or _renderer(fig)
    out = []
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None or not leg.get_visible() or not ax.get_visible():
            continue
        box = leg.get_window_extent(renderer)
        area = ax.get_window_extent(renderer)
        if not _overlaps(box, area, margin=0.0):
            continue
        paths, points, markers = _data_marks(ax)
        covered = _covered(box, paths, points)
        if covered == 0:
            continue
        hidden = sum(box.count_contains(m) for m in markers)
        pad = leg.borderaxespad * _legend_fontsize_px(leg, fig.dpi)
        w, h = box.width, box.height
        xs = (area.x0 + pad, area.x0 + 0.5 * (area.width - w), area.x1 - pad - w)
        ys = (area.y0 + pad, area.y0 + 0.5 * (area.height - h), area.y1 - pad - h)
        best = min(_covered(Bbox.from_bounds(x, y, w, h), paths, points) for x in xs for y in ys)
        if hidden or best < covered:
            first = leg.get_texts()[0].get_text() if leg.get_texts() else ""
            out.append((first, ax.get_title(), covered, best, int(hidden)))
    return out


def layout_problems(fig, renderer=None) -> list:
    """What a reader of ``fig`` cannot read, in words: texts that overlap
    (:func:`overlapping_texts`), tick labels of one axis run together
    (:func:`crowded_tick_labels`), a legend on a data marker or on data where another
    place inside its Axes is free (:func:`legends_on_data`). Draws the figure once."""
    renderer = renderer or _renderer(fig)
    out = [f"{a} overlaps {b}" for a, b in overlapping_texts(fig, renderer)]
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        for axis in ("x", "y"):
            pairs = crowded_tick_labels(ax, axis, renderer)
            if pairs:
                out.append(f"panel {_short(ax.get_title()) or i + 1!r}: {len(pairs)} {axis} tick "
                           f"labels closer than {TICK_GAP_EM:g} em ({pairs[0][0]!r}, {pairs[0][1]!r})")
    for first, title, covered, best, hidden in legends_on_data(fig, renderer):
        if hidden:
            out.append(f"legend {_short(first)!r} hides {hidden} data markers of panel "
                       f"{_short(title)!r}")
        if best < covered:
            out.append(f"legend {_short(first)!r} covers {covered} data marks of panel "
                       f"{_short(title)!r} where {best} would be covered elsewhere inside it")
    return out


def audit_figure(fig, bbox_inches=None, laid_out=False) -> list:
    """One record per Axes of ``fig``: its title, labels and problems, and the width [in]
    of the image written (:func:`image_width_in`, ``bbox_inches`` as passed to
    ``print_figure``) and the smallest font [pt] (for the text height it is shown at).
    The figure's layout problems (:func:`layout_problems`) go with its first record.

    ``laid_out``: the figure was just drawn (the audit of a written image runs after it),
    so its layout engine has placed every Axes, legend and title; the audit's own drawing
    then keeps those places instead of running the engine again, which was three
    quarters of the audit's time on a figure with constrained layout (profiled)."""
    engine = fig.get_layout_engine() if laid_out else None
    if engine is not None:
        fig.set_layout_engine("none")
    try:
        return _audit(fig, bbox_inches)
    finally:
        if engine is not None:
            fig.set_layout_engine(engine)


def _audit(fig, bbox_inches):
    sup = fig._suptitle.get_text() if getattr(fig, "_suptitle", None) else ""
    renderer = _renderer(fig)
    width = image_width_in(fig, bbox_inches, renderer)
    font = smallest_font_pt(fig)
    layout = layout_problems(fig, renderer)
    recs = [{"figure": sup, "axes": ax.get_title(), "xlabel": ax.get_xlabel(),
             "ylabel": ax.get_ylabel(), "problems": axes_problems(ax), "width_in": width,
             "figure_width_in": float(fig.get_size_inches()[0]), "min_font_pt": font}
            for ax in fig.axes]
    if recs:
        recs[0]["problems"] = recs[0]["problems"] + layout
    return recs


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
        bbox = kwargs.get("bbox_inches")
        if bbox is None:
            # matplotlib takes 0.23 s (python -X importtime), which --help needs not
            import matplotlib as mpl
            bbox = mpl.rcParams["savefig.bbox"]
        written = original(self, *args, **kwargs)
        with out.open("a") as fh:
            for rec in audit_figure(self.figure, bbox, laid_out=True):
                fh.write(json.dumps(rec) + "\n")
        return written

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
