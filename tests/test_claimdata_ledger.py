"""The claims ledger's rules one by one (pvdse_helpers.claimdata.ledger): every schema
rule with its full message, the compare kinds at their boundaries with their reasons,
values made plain, and the ledgers' loading; on hand-made claims (the ledger's content:
tests/test_paper.py)."""
from __future__ import annotations

import copy
import json
import math
import os

import numpy as np
import pytest
import yaml

from conftest import run_under_ascii_locale
from pvdse_helpers.claimdata import ledger as L
from pvdse_helpers.claimdata.ledger import LedgerError, compare, validate_ledger


def _claim(**over):
    c = {"id": "sim.dt", "where": "Section V-A", "statement": "the step", "paper_value": 1e-4,
         "compare": {"kind": "relative", "tol": 0.01}, "notebook": "04_ukf"}
    c.update(over)
    return c


def _refused(message, *claims):
    with pytest.raises(LedgerError) as err:
        validate_ledger(list(claims))
    assert str(err.value) == message


# ------------------------------------------------------------------ the schema
def test_a_sound_claim_passes_with_each_optional_key():
    c = _claim(unit="s", kept=True, gamma=8, ledger="paper")
    assert validate_ledger([c]) == [c]
    assert validate_ledger([_claim(id="table1.x1.dx1", kept=False)])[0]["kept"] is False
    for value in (True, "rk4", 3, [1, 2.5], [[1, 2], [3, 4]], ["a", True]):
        validate_ledger([_claim(paper_value=value, compare={"kind": "equal"})])


def test_the_ledger_must_be_a_non_empty_list():
    for bad in ([], {}, None, "claims"):
        with pytest.raises(LedgerError) as err:
            validate_ledger(bad)
        assert str(err.value) == "the ledger must hold a non-empty list under 'claims'"


def test_each_claim_is_a_mapping_with_the_required_keys_and_no_other():
    _refused("claim #1 must be a mapping, got ['sim.dt']", _claim(), ["sim.dt"])
    c = _claim()
    del c["where"], c["notebook"]
    _refused("claim 'sim.dt' lacks required key(s) ['where', 'notebook']", c)
    nameless = _claim()
    del nameless["id"]
    _refused("claim '#0' lacks required key(s) ['id']", nameless)
    _refused("claim 'sim.dt' has unknown key(s) ['colour', 'size']; allowed: "
             "['id', 'where', 'statement', 'paper_value', 'compare', 'notebook', 'unit', 'kept', "
             "'gamma', 'ledger']", _claim(size=1, colour="red"))


@pytest.mark.parametrize("cid", ["Sim.dt", "sim", "sim.", "sim.d t", "1sim.dt", "sim..dt", 3])
def test_an_id_outside_the_scheme_is_refused(cid):
    _refused(f"claim id {cid!r} does not follow the id scheme '<group>.<part>[.<part>]' "
             "(lower-case group)", _claim(id=cid))


@pytest.mark.parametrize("cid", ["sim.dt", "table1.x3x5/x7.dx1", "g_2.a.B_3", "ext.health.gap"])
def test_ids_in_the_scheme_pass(cid):
    validate_ledger([_claim(id=cid, kept=True)])


def test_a_repeated_id_is_named():
    _refused("claim id 'sim.dt' appears more than once", _claim(), _claim(statement="again"))


@pytest.mark.parametrize("key", ["where", "statement"])
def test_where_and_statement_are_texts(key):
    for bad in ("", "   ", 3):
        _refused(f"claim 'sim.dt': {key!r} must be a non-empty text", _claim(**{key: bad}))


def test_a_paper_value_is_a_plain_value():
    for bad in (None, {"a": 1}, [1, None], (1, 2)):
        _refused(f"claim 'sim.dt': paper_value must be a number, bool, string or list of those, "
                 f"got {bad!r}", _claim(paper_value=bad, compare={"kind": "equal"}))


def test_the_notebook_is_a_chapter():
    _refused(f"claim 'sim.dt': notebook must be one of {list(L.NOTEBOOKS)}, got '04_uk'",
             _claim(notebook="04_uk"))


def test_kept_ledger_and_unit_have_their_types():
    _refused("claim 'sim.dt': 'kept' must be true or false", _claim(kept="yes"))
    _refused("claim 'table2.x1.dx1': Table entries need 'kept: true|false'", _claim(id="table2.x1.dx1"))
    _refused("claim 'table1.x1.dx1': Table entries need 'kept: true|false'", _claim(id="table1.x1.dx1"))
    validate_ledger([_claim(id="table3.x1.dx1")])             # only Tables 1 and 2 have entries
    _refused("claim 'sim.dt': 'ledger' must be one of ['paper', 'extension'], got 'other'",
             _claim(ledger="other"))
    validate_ledger([_claim(ledger="extension")])
    _refused("claim 'sim.dt': 'unit' must be a text", _claim(unit=1))


def test_compare_is_a_mapping_with_a_known_kind():
    for bad in ("relative", {"tol": 0.1}):
        _refused("claim 'sim.dt': compare must be a mapping with a 'kind'", _claim(compare=bad))
    _refused(f"claim 'sim.dt': compare kind must be one of {list(L.COMPARE_KINDS)}, got 'fuzzy'",
             _claim(compare={"kind": "fuzzy"}))


@pytest.mark.parametrize("kind,allowed", [("relative", ["tol"]), ("absolute", ["tol"]),
                                          ("equal", ["expected"]), ("at_most", []),
                                          ("at_least", []), ("qualitative", ["criterion"])])
def test_each_kind_takes_only_its_own_arguments(kind, allowed):
    cmp = {"kind": kind, "tol": 0.1, "criterion": "c", "expected": 1, "zz": 0}
    extra = sorted(set(cmp) - {"kind"} - set(allowed))
    _refused(f"claim 'sim.dt': compare kind {kind!r} takes only {allowed}, got extra {extra}",
             _claim(compare=cmp))


@pytest.mark.parametrize("kind", ["relative", "absolute"])
def test_a_tolerance_is_a_number_at_least_zero(kind):
    for bad in (-0.1, True, "0.1", None, float("nan")):
        _refused(f"claim 'sim.dt': compare {kind!r} needs tol >= 0, got {bad!r}",
                 _claim(compare={"kind": kind, "tol": bad}))
    validate_ledger([_claim(compare={"kind": kind, "tol": 0})])
    validate_ledger([_claim(compare={"kind": kind, "tol": 1})])


@pytest.mark.parametrize("kind", ["relative", "absolute", "at_most", "at_least"])
def test_a_numeric_rule_needs_a_numeric_paper_value(kind):
    cmp = {"kind": kind, **({"tol": 0.1} if kind in ("relative", "absolute") else {})}
    for bad in ("1", True, [], [1, "a"], [1, False]):
        _refused(f"claim 'sim.dt': compare {kind!r} needs a numeric paper_value",
                 _claim(paper_value=bad, compare=cmp))
    validate_ledger([_claim(paper_value=[1, [2.5, -3]], compare=cmp)])


def test_a_qualitative_rule_needs_a_criterion_and_expected_a_plain_value():
    for bad in (None, "", "  ", 3):
        cmp = {"kind": "qualitative"} if bad is None else {"kind": "qualitative", "criterion": bad}
        _refused("claim 'sim.dt': a qualitative compare needs a 'criterion' text",
                 _claim(paper_value=True, compare=cmp))
    _refused("claim 'sim.dt': compare 'expected' must be a plain value",
             _claim(compare={"kind": "equal", "expected": {"a": 1}}))
    validate_ledger([_claim(compare={"kind": "equal", "expected": 0})])


# ------------------------------------------------------------------ reading the ledgers
def test_a_ledger_file_is_read_once_and_again_after_an_edit(tmp_path):
    path = tmp_path / "l.yaml"
    path.write_text(yaml.safe_dump({"claims": [_claim()]}), encoding="utf-8")
    first = L.load_ledger(path)
    first[0]["statement"] = "changed by the caller"
    assert L.load_ledger(path)[0]["statement"] == "the step"          # a fresh copy each time
    path.write_text(yaml.safe_dump({"claims": [_claim(statement="edited at last")]}), encoding="utf-8")
    assert L.load_ledger(path)[0]["statement"] == "edited at last"
    for doc in ({"items": []}, ["a"]):
        path.write_text(yaml.safe_dump(doc), encoding="utf-8")
        with pytest.raises(LedgerError) as err:
            L.load_ledger(path)
        assert str(err.value) == f"{path}: the ledger must be a mapping with a 'claims' list"


def test_the_two_ledgers_load_in_order_each_claim_naming_its_ledger(tmp_path, monkeypatch):
    paper, ext = tmp_path / "paper.yaml", tmp_path / "ext.yaml"
    paper.write_text(yaml.safe_dump({"claims": [_claim(), _claim(id="sim.t_end")]}), encoding="utf-8")
    ok_ext = yaml.safe_dump({"claims": [_claim(id="ext.a.b")]})
    ext.write_text(yaml.safe_dump({"claims": [_claim(id="ext.a.b")]}), encoding="utf-8")
    monkeypatch.setattr(L, "LEDGERS", {"paper": paper, "extension": ext})
    got = L.load_ledger()
    assert [(c["id"], c["ledger"]) for c in got] == [("sim.dt", "paper"), ("sim.t_end", "paper"),
                                                     ("ext.a.b", "extension")]
    ext.write_text(yaml.safe_dump({"claims": [_claim(id="sim.x")]}), encoding="utf-8")
    with pytest.raises(LedgerError) as err:
        L.load_ledger()
    assert str(err.value) == (f"claim 'sim.x' in ext.yaml: ids prefixed 'ext.' belong to "
                              f"{L.EXTENSION_PATH.name}, and only they")
    ext.write_text(ok_ext, encoding="utf-8")
    paper.write_text(yaml.safe_dump({"claims": [_claim(), "not a claim"]}), encoding="utf-8")
    with pytest.raises(LedgerError) as err:
        L.load_ledger()
    assert str(err.value) == "claim #1 must be a mapping, got 'not a claim'"
    # in the extension ledger too, a malformed entry is named for what it is (its place in
    # both ledgers), not for its missing prefix
    paper.write_text(yaml.safe_dump({"claims": [_claim()]}), encoding="utf-8")
    nameless = _claim(id="ext.a.b")
    del nameless["id"]
    for entries, message in (([nameless], "claim '#1' lacks required key(s) ['id']"),
                             (["not a claim"], "claim #1 must be a mapping, got 'not a claim'"),
                             ("ext.a.b", "claim #1 must be a mapping, got 'ext.a.b'"),
                             (5, "claim #1 must be a mapping, got 5")):
        ext.write_text(yaml.safe_dump({"claims": entries}), encoding="utf-8")
        with pytest.raises(LedgerError) as err:
            L.load_ledger()
        assert str(err.value) == message


def test_the_parsed_file_is_keyed_by_its_path_too(tmp_path):
    """Two ledgers of one size and modification time are two ledgers."""
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text(yaml.safe_dump({"claims": [_claim(statement="first")]}), encoding="utf-8")
    b.write_text(yaml.safe_dump({"claims": [_claim(statement="other")]}), encoding="utf-8")
    assert a.stat().st_size == b.stat().st_size
    os.utime(b, ns=(a.stat().st_atime_ns, a.stat().st_mtime_ns))
    assert [L.load_ledger(a)[0]["statement"], L.load_ledger(b)[0]["statement"]] == ["first", "other"]


def test_a_ledger_with_greek_letters_loads_whatever_the_machines_locale(tmp_path):
    path = tmp_path / "l.yaml"
    path.write_bytes(yaml.safe_dump({"claims": [_claim(statement="R_g = 2.9 \u03a9, \u03c3 = 0.1")]},
                                    allow_unicode=True).encode("utf-8"))
    code = ("import json, sys\nfrom pvdse_helpers.claimdata.ledger import load_ledger\n"
            "print(json.dumps(load_ledger(sys.argv[1])[0]['statement']))")
    proc = run_under_ascii_locale(code, path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout) == "R_g = 2.9 \u03a9, \u03c3 = 0.1"
    # and the same here (which also tells a mutation run that this test reads the ledger)
    assert L.load_ledger(path)[0]["statement"] == json.loads(proc.stdout)


def test_ledger_index_is_the_given_ledger_by_id_or_the_books():
    given = [_claim(id="sim.a"), _claim(id="sim.b")]
    assert L.ledger_index(given) == {"sim.a": given[0], "sim.b": given[1]}
    idx = L.ledger_index()
    assert set(idx) == {c["id"] for c in L.load_ledger()} and "sim.dt" in idx


def test_an_unknown_claim_says_its_message_as_given():
    assert str(L.UnknownClaimError("no claim 'ukf.x' in the ledger")) == "no claim 'ukf.x' in the ledger"
    assert str(L.UnknownClaimError()) == "unknown claim"


# ------------------------------------------------------------------ values made plain
def test_to_plain_makes_values_json_ready():
    assert L.to_plain(np.float32(0.5)) == 0.5 and type(L.to_plain(np.float32(0.5))) is float
    assert L.to_plain(np.int64(3)) == 3 and type(L.to_plain(np.int64(3))) is int
    assert L.to_plain(np.bool_(True)) is True
    assert L.to_plain(np.array(2.5)) == 2.5
    assert L.to_plain(np.array([[1, 2], [3, 4]])) == [[1, 2], [3, 4]]
    assert L.to_plain((1, np.nan, -np.inf, np.inf)) == [1, "nan", "-inf", "inf"]
    assert L.to_plain([True, "a", None]) == [True, "a", None]
    assert type(L.to_plain(5)) is int and type(L.to_plain(5.0)) is float
    with pytest.raises(TypeError) as err:
        L.to_plain({"R": 1})
    assert str(err.value) == "a claim value must be a number, bool, string or list, got dict"


# ------------------------------------------------------------------ compare rules
def test_relative_rule_on_its_boundary_and_its_reason():
    c = _claim(paper_value=-200.0, compare={"kind": "relative", "tol": 0.02})
    assert compare(c, -204.0) == ("reproduced", "")                  # 2 % exactly
    assert compare(c, -196.0) == ("reproduced", "")
    assert compare(c, -204.2) == ("differs", "relative deviation 2.1 % > tol 2 %")
    assert compare(c, 200.0) == ("differs", "relative deviation 200 % > tol 2 %")
    zero = _claim(paper_value=0, compare={"kind": "relative", "tol": 0.5})
    assert compare(zero, 0.0) == ("reproduced", "")
    assert compare(zero, 1e-9) == ("differs", "relative deviation inf % > tol 50 %")
    lists = _claim(paper_value=[10.0, 100.0], compare={"kind": "relative", "tol": 0.1})
    assert compare(lists, [10.5, 109.0]) == ("reproduced", "")
    assert compare(lists, [10.5, 111.0]) == ("differs", "relative deviation 11 % > tol 10 %")


def test_absolute_rule_on_its_boundary_and_its_reason():
    c = _claim(paper_value=[1.0, 2.0], compare={"kind": "absolute", "tol": 0.5})
    assert compare(c, [1.5, 1.5]) == ("reproduced", "")
    assert compare(c, [1.0, 2.75]) == ("differs", "deviation 0.75 > tol 0.5")
    assert compare(c, [0.0, 2.0]) == ("differs", "deviation 1 > tol 0.5")


def test_bounds_are_inclusive_and_say_whose_bound():
    most = _claim(paper_value=[1.0, 5.0], compare={"kind": "at_most"})
    assert compare(most, [1.0, 5.0]) == ("reproduced", "")
    assert compare(most, [1.0, 5.5]) == ("differs", "exceeds the paper's bound [1.0, 5.0]")
    least = _claim(paper_value=2, compare={"kind": "at_least"})
    assert compare(least, 2) == ("reproduced", "")
    assert compare(least, 1.99) == ("differs", "below the paper's bound 2")
    assert compare({**least, "ledger": "extension"}, 1) == ("differs", "below the target 2")
    assert compare({**least, "ledger": "paper"}, 1) == ("differs", "below the paper's bound 2")


def test_a_value_that_is_no_finite_number_differs():
    c = _claim(paper_value=1.0, compare={"kind": "at_most"})
    for bad in (float("nan"), "abc", None, True, [1.0]):
        assert compare(c, bad) in (("differs", "value is not a finite number"),
                                   ("differs", "shape differs from the paper's 1.0"))
    assert compare(c, float("nan")) == ("differs", "value is not a finite number")
    assert compare(c, "0.5") == ("reproduced", "")                     # a number written as text
    assert compare(c, [1.0]) == ("differs", "shape differs from the paper's 1.0")
    assert compare(c, float("-inf")) == ("reproduced", "")             # -inf is at most anything


def test_equal_rule_for_numbers_texts_bools_and_lists():
    eq = _claim(paper_value=0.1, compare={"kind": "equal"})
    assert compare(eq, 0.1 * (1 + 5e-10)) == ("reproduced", "")       # 1e-9 relative
    assert compare(eq, 0.1 * (1 + 2e-9)) == ("differs", "expected 0.1")
    zero = _claim(paper_value=0, compare={"kind": "equal"})
    assert compare(zero, 5e-13) == ("reproduced", "") and compare(zero, 2e-12)[0] == "differs"
    text = _claim(paper_value="Savitzky-Golay", compare={"kind": "equal"})
    assert compare(text, "  savitzky-GOLAY ") == ("reproduced", "")
    assert compare(text, "savitzky golay") == ("differs", "expected 'Savitzky-Golay'")
    assert compare(_claim(paper_value="5", compare={"kind": "equal"}), 5)[0] == "differs"
    assert compare(_claim(paper_value=5, compare={"kind": "equal"}), "5")[0] == "differs"
    flag = _claim(paper_value=True, compare={"kind": "equal"})
    assert compare(flag, True) == ("reproduced", "") and compare(flag, False) == ("differs", "expected True")
    assert compare(flag, "True")[0] == "differs"                          # a text is not a bool
    # a bool on either side compares as Python's ==, never through a float
    assert compare(flag, 1) == ("reproduced", "") and compare(flag, 2.0) == ("differs", "expected True")
    assert compare(_claim(paper_value=0, compare={"kind": "equal"}), False) == ("reproduced", "")
    assert compare(_claim(paper_value=1, compare={"kind": "equal"}), None)[0] == "differs"
    removed = _claim(paper_value=-42.0, compare={"kind": "equal", "expected": 0})
    assert compare(removed, 0.0) == ("reproduced", "")
    assert compare(removed, -42.0) == ("differs", "expected 0")
    nested = _claim(paper_value=[[1, 2], [3]], compare={"kind": "equal"})
    assert compare(nested, [[1, 2], [3]]) == ("reproduced", "")
    for other in ([[1, 2], 3], [[1, 2]], [[1, 2], [3, 4]], [1, 2, 3], 1):
        assert compare(nested, other) == ("differs", "shape differs from the paper's [[1, 2], [3]]")
    assert compare(_claim(paper_value=2.0, compare={"kind": "equal"}), [2.0]) == (
        "differs", "shape differs from the paper's 2.0")


def test_qualitative_rule_takes_a_bool_and_says_its_criterion():
    c = _claim(id="obs.ac", paper_value=True, compare={"kind": "qualitative", "criterion": "rank 6"})
    assert compare(c, True) == ("reproduced", "")
    assert compare(c, np.bool_(False)) == ("differs", "criterion not met: rank 6")
    with pytest.raises(ValueError) as err:
        compare(c, 6)
    assert str(err.value) == ("claim 'obs.ac' is qualitative (rank 6): record True/False or give "
                              "status= explicitly")


# ------------------------------------------------------------------ values as the tables show them
def test_values_as_the_claims_tables_show_them():
    assert L._fmt(True) == "yes" and L._fmt(False) == "no"
    assert L._fmt(0.000123456789) == "0.000123457" and L._fmt(3) == "3"
    assert L._fmt([1.5, "a", None]) == "[1.5, a, ]" and L._fmt(None) == ""
    assert L._fmt_measured(0.0267818234) == "0.02678"
    assert L._fmt_measured([0.0267818234, 2, True]) == "[0.02678, 2, yes]"
    assert L._fmt_measured("rk4") == "rk4" and L._fmt_measured(False) == "no"


def test_validation_leaves_the_claims_unchanged():
    cs = [_claim(unit="s"), _claim(id="sim.t_end", paper_value=[1, 2], compare={"kind": "equal"})]
    before = copy.deepcopy(cs)
    assert validate_ledger(cs) is cs and cs == before
    assert not math.isnan(cs[0]["paper_value"])
