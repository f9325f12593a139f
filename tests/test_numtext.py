"""Numbers in the pages' sentences (pvdse_helpers/numtext.py): a count of one, a range of
one value and a boolean read as words."""
from __future__ import annotations

import numpy as np
import pytest

from pvdse_helpers.numtext import ROUND_OFF, best_of, counted, listed, share_words, span, yes_no


@pytest.mark.parametrize("n, text", [(0, "0 systems"), (1, "1 system"), (2, "2 systems")])
def test_counted_is_singular_for_one_only(n, text):
    assert counted(n, "system") == text


def test_best_of_one_run_is_not_a_best_of():
    assert best_of(1) == "its one timed run"
    assert best_of(5) == "the best of 5 runs"


@pytest.mark.parametrize("low, high, fmt, text", [(29, 29, "{:d}", "29"), (17, 20, "{:d}", "17 to 20"),
                                                  (1.001, 1.004, "{:.2f}", "1.00"),
                                                  (1.0, 1.2, "{:.2f}", "1.00 to 1.20")])
def test_span_of_one_printed_value_is_that_value(low, high, fmt, text):
    assert span(low, high, fmt) == text


def test_yes_no_takes_booleans_only():
    assert (yes_no(True), yes_no(np.bool_(False))) == ("yes", "no")
    with pytest.raises(TypeError, match="boolean"):
        yes_no(1)


def test_listed_reads_one_item_as_itself():
    assert listed(["w0"]) == "w0" and listed(["a", "b"]) == "a and b"


def test_share_words_never_print_rounding_noise():
    assert share_words(1.5e-31, "the d-axis power") == "is zero to rounding, against the d-axis power"
    assert share_words(ROUND_OFF * 10, "x") == "is 1e-11 times x"
    assert share_words(0.5, "x") == "is 0.5 times x"
