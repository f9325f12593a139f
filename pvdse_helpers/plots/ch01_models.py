"""Chapter 01's figures (the plant models and their controllers)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .eigen import plot_eigenvalues
from .style import COLUMN_WIDTH, system_title


def eigenvalues(eig):
    """Open- and closed-loop eigenvalues of each system, one panel each, the rightmost
    open-loop eigenvalue annotated with its real part.

    Parameters
    ----------
    eig : dict
        ``{system: {"open_loop": eigenvalues, "closed_loop": eigenvalues}}`` [1/s].
    """
    fig, axes = plt.subplots(1, len(eig), figsize=(COLUMN_WIDTH, 3.8))
    for ax, name in zip(np.atleast_1d(axes), eig):
        ol = eig[name]["open_loop"]
        top = ol[np.argmax(ol.real)]
        plot_eigenvalues(eig[name], ax=ax, title=system_title(name),
                         annotate={f"{top.real:+.2f} 1/s": top})
    return fig
