"""Parameter checks: the message names the parameter and the allowed range."""
import math

import numpy as np
import pytest

from pvdse_helpers.validation import (ParameterError, check, check_bool, check_finite, check_list,
                                      number_text, range_text)


def test_in_range_values_come_back_typed():
    assert check("gamma", 8, low=0, low_open=True) == 8.0
    assert check("window", 21.0, odd=True) == 21 and isinstance(check("w", 3, integer=True), int)
    assert check("engine", "numba", choices=("numba", "filterpy")) == "numba"


@pytest.mark.parametrize("value, rules, fragment", [
    (0, dict(low=0, low_open=True), "'p' must be in (0, inf), got 0"),
    (2, dict(low=0, high=1), "'p' must be in [0, 1], got 2"),
    (1, dict(low=None, high=1, high_open=True), "(-inf, 1)"),
    (float("nan"), dict(low=0), "finite"),
    (math.inf, dict(high=5), "finite"),
    ("8", {}, "must be a number"),
    (True, {}, "must be a number"),
    (2.5, dict(integer=True), "whole number"),
    (20, dict(odd=True), "odd"),
    ("euler", dict(choices=("rk4",)), "one of ['rk4']"),
])
def test_errors_name_parameter_and_range(value, rules, fragment):
    with pytest.raises(ParameterError) as err:
        check("p", value, **rules)
    assert fragment in str(err.value) and "'p'" in str(err.value)


def test_lists_and_bools():
    assert check_list("gammas", [5, 8], low=0, low_open=True) == [5.0, 8.0]
    with pytest.raises(ParameterError, match=r"'gammas\[1\]'"):
        check_list("gammas", [5, -1], low=0, low_open=True)
    with pytest.raises(ParameterError, match="at least 1"):
        check_list("gammas", [])
    with pytest.raises(ParameterError, match="must be a list"):
        check_list("gammas", "5,8")
    assert check_bool("fast", False) is False
    with pytest.raises(ParameterError, match="True or False"):
        check_bool("fast", "yes")


# ---- each rule at its boundary, and the message's words (benchmarks/mutation_score.py)
def test_number_text_writes_whole_numbers_exactly_and_others_short():
    assert number_text(2147483647) == "2147483647"          # %g would write 2.14748e+09
    assert number_text(5.0) == "5" and number_text(-3) == "-3" and number_text(0) == "0"
    assert number_text(1e-4) == "0.0001" and number_text(0.1) == "0.1"
    assert number_text(1e15) == "1e+15" and number_text(-1e15) == "-1e+15"   # too large to write out
    assert number_text(999999999999999.0) == "999999999999999"
    assert number_text(math.inf) == "inf"


def test_range_text_brackets():
    assert range_text(0, 1) == "[0, 1]"
    assert range_text(0, 1, low_open=True) == "(0, 1]"
    assert range_text(0, 1, high_open=True) == "[0, 1)"
    assert range_text(0, 1, True, True) == "(0, 1)"
    assert range_text(None, 2) == "(-inf, 2]"
    assert range_text(2, None) == "[2, inf)"
    assert range_text(None, None) == "(-inf, inf)"


@pytest.mark.parametrize("rules,inside,outside", [
    (dict(low=0), (0, 0.5, 1e300), (-1e-12,)),
    (dict(low=0, low_open=True), (1e-300,), (0, -1)),
    (dict(high=1), (1, -1e300), (1 + 1e-12,)),
    (dict(high=1, high_open=True), (1 - 1e-12,), (1, 2)),
    (dict(low=-1, high=1), (-1, 0, 1), (-1.5, 1.5)),
])
def test_each_bound_at_its_edge(rules, inside, outside):
    for v in inside:
        assert check("p", v, **rules) == v
    for v in outside:
        with pytest.raises(ParameterError, match=r"^parameter 'p' must be in "):
            check("p", v, **rules)


def test_the_full_message_names_the_parameter_its_range_and_the_value():
    cases = [
        (dict(value=0, low=0, low_open=True), "parameter 'gamma' must be in (0, inf), got 0.0"),
        (dict(value=2, low=0, high=1), "parameter 'gamma' must be in [0, 1], got 2.0"),
        (dict(value=3, high=2, integer=True), "parameter 'gamma' must be in (-inf, 2], got 3"),
        (dict(value="8"), "parameter 'gamma' must be a number, got '8'"),
        (dict(value=None), "parameter 'gamma' must be a number, got None"),
        (dict(value=False), "parameter 'gamma' must be a number, got False"),
        (dict(value=2.5, integer=True), "parameter 'gamma' must be a whole number, got 2.5"),
        (dict(value=2.5, odd=True), "parameter 'gamma' must be a whole number, got 2.5"),
        (dict(value=4, odd=True), "parameter 'gamma' must be an odd whole number, got 4"),
        (dict(value=math.nan), "parameter 'gamma' must be finite, got nan"),
        (dict(value=-math.inf, low=0), "parameter 'gamma' must be finite, got -inf"),
        (dict(value="x", choices=("a", "b")), "parameter 'gamma' must be one of ['a', 'b'], got 'x'"),
    ]
    for kw, message in cases:
        value = kw.pop("value")
        with pytest.raises(ParameterError) as err:
            check("gamma", value, **kw)
        assert str(err.value) == message


def test_types_come_back_normalised():
    assert type(check("p", 3)) is float and check("p", 3) == 3.0
    assert type(check("p", 3.0, integer=True)) is int
    assert type(check("p", 7.0, odd=True)) is int and check("p", 7.0, odd=True) == 7
    assert check("p", 2 ** 53 + 1, integer=True) == 2 ** 53 + 1          # an int stays exact
    assert check("p", math.inf) == math.inf                              # no bound: inf is allowed
    assert check("p", -math.inf, high=None) == -math.inf
    with pytest.raises(ParameterError, match="finite"):
        check("p", math.inf, low=0)
    with pytest.raises(ParameterError, match="finite"):
        check("p", math.nan)
    assert check("p", "b", choices=("a", "b"), low=5) == "b"             # choices skip the rest
    assert check("p", 1, odd=True) == 1 and check("p", -3, odd=True) == -3


def test_check_list_names_each_element_and_its_length():
    assert check_list("sigmas", (0, 1), low=0) == [0.0, 1.0]
    assert check_list("n", [3.0], integer=True) == [3] and type(check_list("n", [3.0], integer=True)[0]) is int
    assert check_list("sigmas", [], min_len=0) == []
    assert check_list("sigmas", iter([1, 2]), min_len=2) == [1.0, 2.0]
    with pytest.raises(ParameterError) as err:
        check_list("sigmas", [0.1], min_len=2)
    assert str(err.value) == "parameter 'sigmas' must have at least 2 element(s), got [0.1]"
    with pytest.raises(ParameterError) as err:
        check_list("sigmas", [0.1, -1], low=0)
    assert str(err.value) == "parameter 'sigmas[1]' must be in [0, inf), got -1.0"
    for bad in ("0.1", b"0.1", 0.1, None):
        with pytest.raises(ParameterError) as err:
            check_list("sigmas", bad)
        assert str(err.value) == f"parameter 'sigmas' must be a list, got {bad!r}"


def test_check_bool_accepts_only_the_two_booleans():
    assert check_bool("fast", True) is True
    for bad in (1, 0, None, "False"):
        with pytest.raises(ParameterError) as err:
            check_bool("fast", bad)
        assert str(err.value) == f"parameter 'fast' must be True or False, got {bad!r}"


def test_check_finite_names_the_first_bad_entry_and_counts_them():
    a = np.zeros((3, 2))
    check_finite("u", a)
    a[1, 0], a[2, 1] = np.nan, np.inf
    with pytest.raises(ParameterError) as err:
        check_finite("u", a)
    assert str(err.value) == "parameter 'u' must be finite; u[1, 0] = nan (2 such entries)"
    with pytest.raises(ParameterError) as err:                 # a dropout is allowed, inf not
        check_finite("y", a, nan_ok=True)
    assert str(err.value) == "parameter 'y' must be finite or NaN (a dropout); y[2, 1] = inf (1 such entries)"
    a[2, 1] = 0.0
    check_finite("y", a, nan_ok=True)
    with pytest.raises(ParameterError, match=r"x\[3\] = -inf \(1 such entries\)"):
        check_finite("x", np.array([0.0, 1.0, 2.0, -np.inf]))
