"""One knob: what it accepts, what it refuses (naming itself and its range), and the
text it writes for a parameters cell and a table, case by case."""
from __future__ import annotations

import pytest

from pvdse_helpers.knobs import Knob
from pvdse_helpers.knobs.knob import KINDS, _fmt
from pvdse_helpers.validation import ParameterError


def test_a_kind_outside_the_kinds_is_refused_naming_the_knob_and_the_kinds():
    with pytest.raises(ValueError, match=r"knob 'x': kind must be one of \('float', 'int'"):
        Knob("x", "complex", 1.0)
    for kind, default in zip(KINDS, (1.0, 1, True, "a", [1.0], ["a"])):
        assert Knob("x", kind, default).kind == kind


def test_the_default_is_checked_unless_it_is_an_allowed_none():
    assert Knob("x", "float", None, optional=True).default is None
    with pytest.raises(ParameterError, match=r"parameter 'x' must be a number, got None"):
        Knob("x", "float", None)
    with pytest.raises(ParameterError, match=r"parameter 'x' must be in \[0, 1\], got 2\.0"):
        Knob("x", "float", 2.0, low=0, high=1, optional=True)


@pytest.mark.parametrize("low_open,high_open,accepted,refused", [
    (False, False, (0.0, 1.0), (-0.1, 1.1)),
    (True, False, (1.0,), (0.0,)),
    (False, True, (0.0,), (1.0,)),
])
def test_a_number_knob_passes_its_bounds_and_openness_on(low_open, high_open, accepted, refused):
    k = Knob("r", "float", 0.5, low=0, high=1, low_open=low_open, high_open=high_open)
    for v in accepted:
        assert k.check(v) == v
    for v in refused:
        with pytest.raises(ParameterError, match=r"parameter 'r' must be in"):
            k.check(v)


def test_an_int_knob_wants_a_whole_number_and_an_odd_one_an_odd_number():
    n = Knob("n", "int", 3, low=1)
    assert n.check(4) == 4 and type(n.check(4.0)) is int
    with pytest.raises(ParameterError, match=r"parameter 'n' must be a whole number, got 2\.5"):
        n.check(2.5)
    w = Knob("window", "int", 5, low=3, odd=True)
    assert w.check(7) == 7
    with pytest.raises(ParameterError, match=r"parameter 'window' must be an odd whole number"):
        w.check(6)
    f = Knob("f", "float", 2.5)                      # a float knob takes a fraction
    assert f.check(2.5) == 2.5 and type(f.check(2)) is float


def test_choices_replace_the_range():
    k = Knob("system", "str", "a", choices=("a", "b"), low=5)
    assert k.check("b") == "b"
    with pytest.raises(ParameterError, match=r"parameter 'system' must be one of \['a', 'b'\], got 'c'"):
        k.check("c")


def test_none_is_a_value_only_of_an_optional_knob():
    opt = Knob("gamma", "float", 1.0, low=0, optional=True, none_means="the rule's choice")
    assert opt.check(None) is None
    for k in (Knob("gamma", "float", 1.0, low=0), Knob("b", "bool", True),
              Knob("s", "str", "a"), Knob("l", "floats", [1.0])):
        with pytest.raises(ParameterError, match=rf"parameter '{k.name}'"):
            k.check(None)


def test_a_bool_knob_takes_true_and_false_only():
    k = Knob("fast", "bool", False)
    assert k.check(True) is True and k.check(False) is False
    for bad in (1, 0, "True"):
        with pytest.raises(ParameterError, match=r"parameter 'fast' must be True or False"):
            k.check(bad)


def test_a_text_knob_without_choices_takes_any_text_and_only_text():
    k = Knob("label", "str", "run")
    assert k.check("anything") == "anything"
    with pytest.raises(ParameterError, match=r"parameter 'label' must be text, got 3"):
        k.check(3)


def test_a_list_of_numbers_checks_each_element_and_its_length():
    k = Knob("sigmas", "floats", [0.1, 1.0], low=0, high=10, min_len=2)
    assert k.check([0, 0.5]) == [0.0, 0.5] and all(type(v) is float for v in k.check([0, 1]))
    assert k.check((1.0, 2.0)) == [1.0, 2.0]
    with pytest.raises(ParameterError, match=r"parameter 'sigmas\[1\]' must be in \[0, 10\], got 20\.0"):
        k.check([0.1, 20.0])
    with pytest.raises(ParameterError, match=r"parameter 'sigmas' must have at least 2 element"):
        k.check([0.1])
    with pytest.raises(ParameterError, match=r"parameter 'sigmas' must be a list"):
        k.check(0.1)
    assert Knob("s1", "floats", [1.0]).check([3]) == [3.0]          # one element by default
    with pytest.raises(ParameterError, match=r"at least 1 element"):
        Knob("s1", "floats", [1.0]).check([])


def test_a_list_of_names_takes_one_name_as_a_list_and_refuses_what_is_not_a_name():
    free = Knob("tags", "strs", ["a"])
    assert free.check("a") == ["a"]
    assert free.check(("a", "b")) == ["a", "b"]
    for bad in (3, b"ab"):
        with pytest.raises(ParameterError, match=r"parameter 'tags' must be a list of names"):
            free.check(bad)
    with pytest.raises(ParameterError, match=r"parameter 'tags' must be a list of names, got \['a', 2\]"):
        free.check(["a", 2])
    with pytest.raises(ParameterError, match=r"parameter 'tags' must have at least 1 element\(s\), got \[\]"):
        free.check([])
    two = Knob("tags2", "strs", ["a", "b"], min_len=2)
    with pytest.raises(ParameterError, match=r"parameter 'tags2' must have at least 2 element\(s\), got \['a'\]"):
        two.check(["a"])
    chosen = Knob("systems", "strs", ["a"], choices=("a", "b"))
    assert chosen.check("b") == ["b"] and chosen.check(["a", "b"]) == ["a", "b"]
    with pytest.raises(ParameterError, match=r"parameter 'systems\[1\]' must be one of \['a', 'b'\]"):
        chosen.check(["a", "c"])
    numbers = Knob("codes", "strs", ["a"], choices=("a", 1))
    with pytest.raises(ParameterError, match=r"parameter 'codes' must be a list of names, got \[1\]"):
        numbers.check([1])


def test_require_refuses_none_with_the_range_and_relabels_the_field():
    k = Knob("R_var", "float", 1e-4, low=0, low_open=True, optional=True)
    assert k.require(2e-4) == 2e-4
    with pytest.raises(ParameterError, match=r"^parameter 'R_var' must be set \(in \(0, inf\)\), got None$"):
        k.require(None)
    with pytest.raises(ParameterError, match=r"^parameter 'Q_var' must be set \(in \(0, inf\)\), got None$"):
        k.require(None, name="Q_var")
    assert k.require(3e-4, name="Q_var") == 3e-4
    with pytest.raises(ParameterError) as err:
        k.require(-1.0, name="Q_var")
    assert str(err.value) == "parameter 'Q_var' must be in (0, inf), got -1.0"
    assert err.value.__cause__ is None and err.value.__suppress_context__
    with pytest.raises(ParameterError, match=r"^parameter 'R_var' must be in"):
        k.require(-1.0)


@pytest.mark.parametrize("knob,words", [
    (Knob("b", "bool", True), "True or False"),
    (Knob("s", "str", "a", choices=("a", "b")), "one of 'a', 'b'"),
    (Knob("s", "strs", ["a"], choices=("a", "b")), "each one of 'a', 'b'"),
    (Knob("x", "floats", [0.5], choices=(0.5, 1.0)), "each one of 0.5, 1.0"),
    (Knob("s", "str", "a"), "text"),
    (Knob("s", "strs", ["a"]), "a list of names"),
    (Knob("x", "float", 0.5, low=0, high=1, low_open=True), "in (0, 1]"),
    (Knob("x", "float", 0.5, low=0, high=1, high_open=True), "in [0, 1)"),
    (Knob("x", "float", 0.5), "in (-inf, inf)"),
    (Knob("n", "int", 3, low=1), "whole number in [1, inf)"),
    (Knob("w", "int", 5, low=3, odd=True), "odd whole number in [3, inf)"),
    (Knob("v", "floats", [1.0], low=0), "each in [0, inf)"),
])
def test_range_text_in_words(knob, words):
    assert knob.range_text() == words


def test_type_name():
    assert Knob("x", "float", 1.0).type_name == "float"
    assert Knob("x", "floats", [1.0]).type_name == "list of float"
    assert Knob("x", "strs", ["a"]).type_name == "list of str"
    assert Knob("x", "int", None, optional=True).type_name == "int or None"


def test_comment_holds_meaning_unit_range_paper_and_what_none_means():
    k = Knob("dt", "float", 1e-4, unit="s", low=1e-6, high=1e-3, paper=1e-4,
             meaning="integration step")
    assert k.comment() == "integration step [s], in [1e-06, 0.001]; the paper: 0.0001"
    bare = Knob("n", "int", 3, low=1, meaning="seeds")
    assert bare.comment() == "seeds, whole number in [1, inf)"
    assert Knob("m", "str", "a", choices=("a", "b"), paper="a", meaning="method").comment() == \
        "method, one of 'a', 'b'; the paper: a"
    assert Knob("f", "float", 5.0, paper=5.0, meaning="f").comment() == \
        "f, in (-inf, inf); the paper: 5.0"
    opt = Knob("gamma", "float", None, optional=True, low=0, none_means="the rule's choice",
               meaning="threshold")
    assert opt.comment() == "threshold, in [0, inf); None: the rule's choice"


def test_assignment_is_python_source_that_reads_back_the_default():
    cases = [Knob("dt", "float", 1e-4), Knob("g", "float", 5.0), Knob("n", "int", 3),
             Knob("fast", "bool", False), Knob("name", "str", "it's"),
             Knob("s", "floats", [0.1, 2.0]), Knob("t", "strs", ["a", "b"]),
             Knob("o", "float", None, optional=True)]
    for k in cases:
        scope = {}
        exec(k.assignment(), scope)
        assert scope[k.name] == k.default and type(scope[k.name]) is type(k.default)
    assert Knob("g", "float", 5.0).assignment() == "g = 5.0"
    assert Knob("dt", "float", 1e-4).assignment() == "dt = 0.0001"
    assert Knob("name", "str", "x").assignment() == "name = 'x'"


def test_fmt_keeps_a_float_a_float_in_source():
    assert _fmt(5.0) == "5.0"
    assert _fmt(1e-4) == "0.0001"
    assert _fmt(1e-7) == "1e-07"
    assert _fmt(float("inf")) == "inf" and _fmt(float("nan")) == "nan"
    assert _fmt(1e20) == "1e+20"
    assert _fmt(True) == "True" and _fmt(None) == "None"
    assert _fmt(3) == "3" and _fmt("a") == "'a'"
    assert _fmt((1.0, "a", [2])) == "[1.0, 'a', [2]]"


def test_python_type():
    assert [Knob("x", kind, d).python_type() for kind, d in
            zip(KINDS, (1.0, 1, True, "a", [1.0], ["a"]))] == [float, int, bool, str, list, list]


def test_a_relabelled_error_keeps_the_value_as_given():
    """Only the knob's name is replaced by the field's: a value that happens to spell the
    name is still reported as it was given."""
    k = Knob("mode", "str", "x", choices=("x", "y"))
    with pytest.raises(ParameterError) as err:
        k.require("mode", name="engine_mode")
    assert str(err.value) == "parameter 'engine_mode' must be one of ['x', 'y'], got 'mode'"
    free = Knob("mode", "str", "x")
    with pytest.raises(ParameterError) as err:
        free.require(["mode", "mode"], name="engine_mode")
    assert str(err.value) == "parameter 'engine_mode' must be text, got ['mode', 'mode']"


def test_a_list_or_a_float_is_written_as_the_cell_and_the_comment_write_it():
    """Defaults and paper values are written by one rule: a list literal for a list
    (declared as a tuple too), a float in %g (six significant digits, as the paper prints
    them) and with a point, text quoted."""
    k = Knob("gammas", "floats", (5.0, 8.0), paper=(5.0, 8.0), meaning="thresholds")
    assert k.assignment() == "gammas = [5.0, 8.0]"
    assert k.comment() == "thresholds, each in (-inf, inf); the paper: [5.0, 8.0]"
    big = Knob("n_samples", "float", 1e6, paper=2.0 / 3.0, meaning="samples")
    assert big.assignment() == "n_samples = 1e+06"
    assert big.comment().endswith("; the paper: 0.666667")
