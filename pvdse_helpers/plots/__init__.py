"""The book's figures: one style, the shared plot helpers, and each chapter's figures.

* :mod:`.style`: colours by role, the matplotlib rc, :func:`apply_style`, :func:`axis_label`,
  and what makes a figure read: :func:`plain_ticks`, :func:`log_axis`,
  :func:`legend_outside`, :func:`window_title`, :func:`system_title`,
  :func:`quantity_title`, :func:`column_title`, and :func:`paper_line` (the paper's value, from the ledger);
* :mod:`.states`: :func:`plot_states`, time series one panel per variable;
* :mod:`.eigen`: :func:`plot_eigenvalues`;
* ``ch<NN>_<chapter>``: the figures of one chapter (01 to 12), each called from its page
  in one line.

Everything draws only when called; nothing runs at import. The chapter modules import
matplotlib's pyplot, so they load on first use (``plots.ch05_sparsity``), and importing
this package (the build does, for :func:`write_matplotlibrc`) stays light.
"""
import importlib as _importlib

from .eigen import plot_eigenvalues
from .states import plot_states
from .style import (COLORS, COLUMN_WIDTH, CYCLE, FIGURE_WIDTH, RC, apply_style, axis_label,
                    color, column_title, legend_outside, log_axis, matplotlibrc_text,
                    paper_line, plain_ticks, quantity_title, style, styled, system_title,
                    window_title, words, write_matplotlibrc)

__all__ = ["COLORS", "COLUMN_WIDTH", "CYCLE", "FIGURE_WIDTH", "RC", "style", "apply_style",
           "matplotlibrc_text", "write_matplotlibrc", "color", "axis_label", "plot_states",
           "plot_eigenvalues", "legend_outside", "log_axis", "paper_line", "plain_ticks",
           "quantity_title", "column_title", "styled", "system_title", "window_title", "words",
           "CHAPTER_MODULES"]

CHAPTER_MODULES = ("ch01_models", "ch02_identification", "ch03_observability", "ch04_ukf",
            "ch05_sparsity", "ch06_noise", "ch07_parameter_change", "ch08_microgrid",
            "ch09_methods", "ch10_noise_statistics", "ch11_own_record", "ch12_identification_benchmark")


def __getattr__(name):   # PEP 562: a chapter's figure module, imported when first used
    if name in CHAPTER_MODULES:
        return _importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
