"""The configuration layer: every chapter's parameters declared once.

- :mod:`~pvdse_helpers.config.knob`: :class:`Knob`, one setting (type, unit, range,
  default, the paper's value, meaning);
- :mod:`~pvdse_helpers.config.catalogue`: the knobs several chapters share, one name each;
- :mod:`~pvdse_helpers.config.chapter`: :class:`Chapter`, a chapter's schema and its one
  validation, :meth:`Chapter.configure`;
- :mod:`~pvdse_helpers.config.chapters`: the eight chapters' schemas.

A notebook's cell after its ``parameters`` cell is

>>> from pvdse_helpers.config import configure
>>> cfg = configure("06_noise_sweep", {"fast": True})
>>> cfg.n_seeds        # fast mode: 3 seeds
3
"""
from .catalogue import check_record_memory
from .chapter import Chapter, with_default
from .knob import Knob

__all__ = ["Knob", "Chapter", "CHAPTERS", "chapter", "configure", "with_default",
           "check_record_memory"]


def __getattr__(name):
    # The schemas load on first use (PEP 562): they read the identification libraries'
    # names, and the identification settings validate through the catalogue, so an
    # eager import here would be circular.
    if name == "CHAPTERS":
        from .chapters import CHAPTERS
        return CHAPTERS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def chapter(name: str) -> Chapter:
    """The schema of a chapter, by its notebook's stem (``"04_ukf"``)."""
    from .chapters import CHAPTERS

    try:
        return CHAPTERS[name]
    except KeyError:
        raise KeyError(f"no chapter {name!r}; chapters: {', '.join(CHAPTERS)}") from None


def configure(name: str, values=None, **given):
    """The validated, frozen settings of chapter ``name`` (see :meth:`Chapter.configure`)."""
    return chapter(name).configure(values, **given)
