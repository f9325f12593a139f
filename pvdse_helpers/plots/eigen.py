"""Eigenvalues in the complex plane (:func:`plot_eigenvalues`)."""
from __future__ import annotations

import numpy as np

from .style import FIGURE_WIDTH, COLORS, CYCLE, style

def plot_eigenvalues(sets: dict, ax=None, title=None, markers=None, xlim=None,
                     annotate=None, legend=True):
    """Eigenvalues in the complex plane, one marker set per label.

    Parameters
    ----------
    sets : dict
        ``{label: array of complex eigenvalues [1/s]}``; labels ``open_loop`` /
        ``closed_loop`` (or any colour role) take their role's colour.
    ax : matplotlib Axes, optional
    title : str, optional
    markers : dict, optional
        ``{label: marker}``.
    xlim : (float, float), optional
    annotate : dict, optional
        ``{text: complex point}`` labels placed next to chosen eigenvalues.
    legend : bool
        A legend in the Axes (``loc="best"``); False leaves it to the caller (one
        legend for several panels, outside the data).

    Returns
    -------
    matplotlib.figure.Figure
    """
    # pyplot takes 1.15 s (python -X importtime), which importing the plots (tested) needs not
    import matplotlib.pyplot as plt

    markers = markers or {}
    default_markers = ("x", "o", "s", "^", "d")
    with style():
        if ax is None:
            fig, ax = plt.subplots(figsize=(FIGURE_WIDTH, 4.5))
        else:
            fig = ax.figure
        for i, (label, ev) in enumerate(sets.items()):
            ev = np.asarray(ev)
            mk = markers.get(label, default_markers[i % len(default_markers)])
            kw = dict(marker=mk, ls="none", ms=7, label=label.replace("_", " "),
                      color=COLORS.get(label, CYCLE[i % len(CYCLE)]))
            if mk not in ("x", "+"):
                kw.update(mfc="none")
            ax.plot(ev.real, ev.imag, **kw)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5, alpha=0.5)
        for text, pt in (annotate or {}).items():
            ax.annotate(text, (pt.real, pt.imag), textcoords="offset points", xytext=(6, 8),
                        fontsize=9)
        ax.set_xlabel("Re(λ) [1/s]")
        ax.set_ylabel("Im(λ) [rad/s]")
        if xlim is not None:
            ax.set_xlim(*xlim)
        if title:
            ax.set_title(title)
        if legend:
            ax.legend(loc="best")
        if fig.get_layout_engine() is None:
            fig.tight_layout()
    return fig
