"""The configuration layer: every chapter's parameters declared once.

- :mod:`pvdse_helpers.knobs`: :class:`Knob`, one setting (type, unit, range, default, the
  paper's value, meaning), and the knobs several chapters share, one name each (a layer
  below the science, which checks its values against them);
- :mod:`~pvdse_helpers.config.chapter`: :class:`Chapter`, a chapter's schema and its one
  validation, :meth:`Chapter.configure`;
- :mod:`~pvdse_helpers.config.chapters`: the eight chapters' schemas.

A notebook's cell after its ``parameters`` cell is

>>> from pvdse_helpers.config import configure
>>> cfg = configure("06_noise_sweep", {"fast": True})
>>> cfg.n_seeds        # fast mode: 3 seeds
3
"""
from ..knobs import Knob, check_record_memory
from .chapter import Chapter, glue_values, with_default
from .chapters import CHAPTERS

__all__ = ["Knob", "Chapter", "CHAPTERS", "chapter", "configure", "glue_values", "with_default",
           "check_record_memory"]


def chapter(name: str) -> Chapter:
    """The schema of a chapter, by its notebook's stem (``"04_ukf"``)."""
    try:
        return CHAPTERS[name]
    except KeyError:
        raise KeyError(f"no chapter {name!r}; chapters: {', '.join(CHAPTERS)}") from None


def configure(name: str, values=None, **given):
    """The validated, frozen settings of chapter ``name`` (see :meth:`Chapter.configure`)."""
    return chapter(name).configure(values, **given)
