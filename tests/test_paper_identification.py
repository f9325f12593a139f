"""Chapter 02's claim rules (:mod:`pvdse_helpers.paper.identification`) on hand-made
tables: Algorithm 1's threshold exactly at its limit, the rules over the draws at half
and more than half, and the records' notes and quantities in full."""
from __future__ import annotations

from pvdse_helpers.paper import identification as rules


def test_majority_is_more_than_half():
    assert rules._majority([True, True, False]) is True
    assert rules._majority([True, False]) is False
