"""Chapter 01's figures (the plant models and their controllers)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .eigen import plot_eigenvalues
from .style import FIGURE_WIDTH, legend_outside, system_title


def eigenvalues(eig):
    """Open- and closed-loop eigenvalues of each system, one panel each, the rightmost
    open-loop eigenvalue annotated with its real part, one legend below the panels (in
    a panel it would hide an eigenvalue).

    Parameters
    ----------
    eig : dict
        ``{system: {"open_loop": eigenvalues, "closed_loop": eigenvalues}}`` [1/s].
    """
    fig, axes = plt.subplots(1, len(eig), figsize=(FIGURE_WIDTH, 4.0), layout="constrained")
    for ax, name in zip(np.atleast_1d(axes), eig):
        ol = eig[name]["open_loop"]
        top = ol[np.argmax(ol.real)]
        plot_eigenvalues(eig[name], ax=ax, title=system_title(name),
                         annotate={f"{top.real:+.2f} 1/s": top}, legend=False)
    legend_outside(fig, loc="outside lower center", ncol=len(next(iter(eig.values()))))
    return fig
