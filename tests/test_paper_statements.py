"""The ledger's texts and its compare rules held together: a statement that states a
bound names the rule's comparison and reference value, every generated criterion reads
back as its rule, a qualitative criterion names what is measured (no judgement words
without a threshold), and the thresholds the claim rules use appear in their criteria."""
import inspect
import re

import pytest

from pvdse_helpers.paper import criterion_text, load_ledger

LEDGER = load_ledger()
QUANTITATIVE = [c for c in LEDGER if c["compare"]["kind"] in ("at_most", "at_least")]
QUALITATIVE = [c for c in LEDGER if c["compare"]["kind"] == "qualitative"]

#: the words a statement uses for each bound (the rule's comparison)
PHRASES = {"at_most": ("at most", "within", "below", "fit in", "no more than", "less than", "≤"),
           "at_least": ("at least", "no less than", "above", "≥")}
OPPOSITE = {"at_most": "at_least", "at_least": "at_most"}
WORDS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight",
         9: "nine", 10: "ten"}

#: what a qualitative criterion may measure (a quantity the chapter computes)
MEASURED = ("error", "rmse", "nees", "nis", "rank", "coefficient", "xi", "support", "entries",
            "terms", "cells", "weights", "points", "columns", "ratio", "state transition",
            "power balance", "observab", "gamma", "library", "time", "settl")
#: judgement words that need a stated threshold instead
VAGUE = ("clearly", "comparable", "a few", "close to", "small", "markedly", "roughly")
#: rules another change is rewriting; their texts are reported, not fixed, here
PENDING: dict = {}      # {claim id: why its rule and text are not yet held together}


def _value_forms(v) -> list:
    forms = [f"{float(v):g}"]
    if float(v).is_integer() and int(v) in WORDS:
        forms.append(WORDS[int(v)])
    return forms


def _names_bound(text, kind, value) -> bool:
    """Whether ``text`` has one of ``kind``'s phrases followed, within four words, by the
    value."""
    forms = "|".join(re.escape(f) for f in _value_forms(value))
    for phrase in PHRASES[kind]:
        pattern = rf"{re.escape(phrase)}\s+(?:[^\s]+\s+){{0,4}}?(?:{forms})(?![\d.]*\d)"
        if re.search(pattern, text, flags=re.I):
            return True
    return False


@pytest.mark.parametrize("claim", QUANTITATIVE, ids=lambda c: c["id"])
def test_a_stated_bound_names_the_rules_comparison_and_value(claim):
    kind, value = claim["compare"]["kind"], claim["paper_value"]
    assert _names_bound(claim["statement"], kind, value), (
        f"{claim['id']}: the statement does not say '{PHRASES[kind][0]} {value:g}' "
        f"(its rule: {criterion_text(claim)})")
    assert not _names_bound(claim["statement"], OPPOSITE[kind], value), (
        f"{claim['id']}: the statement names the opposite bound of its rule ({criterion_text(claim)})")


def test_the_bound_check_can_fail():
    assert _names_bound("the error reaches at most 0.004", "at_most", 0.004)
    assert not _names_bound("the error reaches at most 0.0045", "at_most", 0.004)
    assert not _names_bound("the error reaches at least 0.004", "at_most", 0.004)
    assert _names_bound("at least the paper's own seven units", "at_least", 7)


_NUM = r"(−?[\d.]+(?:e[-+]?\d+)?)"


def _read_back(text):
    """(kind, reference, tol) read back from a generated criterion of a number."""
    text = text.removeprefix("each element: ")
    m = re.fullmatch(rf"value ([≤≥]) {_NUM}", text)
    if m:
        return ("at_most" if m[1] == "≤" else "at_least"), float(m[2].replace("−", "-")), None
    m = re.fullmatch(rf"\|value − \(?{_NUM}\)?\| ≤ {_NUM}(?:·{_NUM})?", text)
    if m:
        ref, tol = float(m[1].replace("−", "-")), float(m[2])
        if m[3] is not None:
            assert float(m[3]) == pytest.approx(abs(ref), rel=1e-5), text
            return "relative", ref, tol
        return "absolute", ref, tol
    m = re.fullmatch(rf"value = {_NUM}", text)
    return ("equal", float(m[1].replace("−", "-")), None) if m else (None, None, None)


@pytest.mark.parametrize("claim", [c for c in LEDGER if c["compare"]["kind"] != "qualitative"
                                   and isinstance(c["compare"].get("expected", c["paper_value"]),
                                                  (int, float))
                                   and not isinstance(c["paper_value"], bool)],
                         ids=lambda c: c["id"])
def test_each_generated_criterion_reads_back_as_its_rule(claim):
    cmp = claim["compare"]
    kind, ref, tol = _read_back(criterion_text(claim))
    assert kind == cmp["kind"], criterion_text(claim)
    assert ref == pytest.approx(float(cmp.get("expected", claim["paper_value"])), rel=1e-5)
    if kind in ("relative", "absolute"):
        assert tol == pytest.approx(float(cmp["tol"]))
    # a statement that states a tolerance states the rule's
    stated = re.search(r"within (\d+(?:\.\d+)?) %", claim["statement"])
    if stated and kind == "relative":
        assert float(stated[1]) == pytest.approx(100 * cmp["tol"]), claim["id"]


@pytest.mark.parametrize("claim", QUALITATIVE, ids=lambda c: c["id"])
def test_a_qualitative_criterion_names_a_measured_quantity(claim):
    text = claim["compare"]["criterion"].lower()
    assert any(word in text for word in MEASURED), (
        f"{claim['id']}: the criterion names no measured quantity: {text!r}")
    if claim["id"] in PENDING:
        pytest.skip(f"{claim['id']}: {PENDING[claim['id']]}")
    vague = [w for w in VAGUE if re.search(rf"\b{w}\b", text)]
    assert not vague, f"{claim['id']}: {vague} in the criterion; state the rule's threshold"


def test_the_claim_rules_thresholds_are_the_criteria_numbers():
    """The thresholds a claim rule applies, as named constants or defaults, appear in the
    criterion the ledger states for it."""
    from pvdse_helpers.paper import estimation, grid_resistance

    crit = {c["id"]: c["compare"]["criterion"] for c in QUALITATIVE}
    track = crit["ukf.tracks_single_stage"]
    assert f"{100 * estimation.TRACK_RANGE_FRACTION:g} % of its range" in track
    assert f"{100 * estimation.NEES_INSIDE_FRACTION:g} % of the steps" in track
    args = inspect.signature(grid_resistance.record_rg_claims).parameters
    factor, rg_tol = args["factor"].default, args["rg_tol"].default
    assert f"more than {factor:g} times" in crit["rg.physics_fails_to_track"]
    assert f"at most {factor:g} times" in crit["rg.datadriven_tracks"]
    assert f"within {100 * rg_tol:g} %" in crit["rg.datadriven_tracks"]
