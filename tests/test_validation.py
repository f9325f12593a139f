"""Parameter checks: the message names the parameter and the allowed range."""
import math

import pytest

from pvdse_helpers.validation import ParameterError, check, check_bool, check_list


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
