"""The book's tables as a reader reads them: labels in words, numbers in one format.

* :mod:`.reader`: :func:`words` (code names among a table's labels replaced by words),
  :func:`styled` (also the values formatted, a pandas Styler), :func:`round_off`;
  the figures' package re-exports them (``plots.words``, ``plots.styled``);
* :mod:`.identification`: chapter 02's tables (Tables 1 and 2 against the paper, the
  draws, the noise sweep, the libraries, the selection rules).

Importing this package loads no chapter's module (``tables.identification`` loads
on ``from pvdse_helpers.tables import identification``) and neither pandas nor a plant.
"""
from .reader import ROUND_OFF, SYSTEM_WORDS, round_off, styled, words

__all__ = ["ROUND_OFF", "SYSTEM_WORDS", "round_off", "styled", "words"]
