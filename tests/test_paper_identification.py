"""Chapter 02's claim rules (:mod:`pvdse_helpers.paper.identification`) on hand-made
models and tables: Algorithm 1's threshold exactly at its limit and just past it, each
part of the threshold rule's verdict failing alone, the rules over the draws at half and
more than half, a single draw, and the records' notes and quantities in full.

The hand-made plant has the states a, b and the input u (the paper's labels x1, x2, u1).
Its equations: da/dt = -80 a + 9 b + 10 u, db/dt = 30 a - 45 b + 4 u. The largest absolute
coefficients are 80 and 45: at gamma 8 the limits are 10 and 5.625, so 9 b and 4 u fall
below them and 10 u (exactly at its limit) stays; at gamma 15 the limits are 5.33 and 3,
and all stay. The largest signed coefficients are 10 and 30 (limits 1.25 and 3.75 at
gamma 8): that reading removes nothing."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.features import FeatureModel
from pvdse_helpers.paper import Recorder, draw_spread, load_ledger
from pvdse_helpers.paper import identification as rules
from pvdse_helpers.systems import PVParams, get_system

LABEL = {"a": "x1", "b": "x2", "u": "u1"}


def _model(da, db):
    """The plant of ``da/dt`` and ``db/dt`` as ``{feature: coefficient}``."""
    return FeatureModel.from_terms(("a", "b"), ("u",), {"a": da, "b": db})


#: the module docstring's plant, and the same with every dominant element positive
PLANT = _model({"a": -80.0, "b": 9.0, "u": 10.0}, {"a": 30.0, "b": -45.0, "u": 4.0})
POSITIVE = _model({"a": 80.0, "b": 9.0, "u": 10.0}, {"a": 30.0, "b": 45.0, "u": 4.0})


def _ledger(model, grey=(("b", "a"), ("u", "b"))):
    """Tables 1 and 2 printing ``model``'s coefficients; Table 1 greys the cells ``grey``
    (feature, state), Table 2 keeps every one."""
    out = []
    for table in ("table1", "table2"):
        for j, s in enumerate(model.state_names):
            for f in ("a", "b", "u"):
                out.append({"id": f"{table}.{LABEL[f]}.dx{j + 1}", "paper_value": model.coefficient(f, s),
                            "kept": table == "table2" or (f, s) not in grey})
    return out


def _rec():
    return Recorder("02_identification")


# ------------------------------------------------------------ Algorithm 1's threshold
def test_threshold_removals_are_strictly_below_the_limit():
    assert rules.threshold_removals(PLANT, 8) == ["b in da/dt", "u in db/dt"]     # 10 u at its limit stays
    assert rules.threshold_removals(PLANT, 15) == []
    assert rules.threshold_removals(PLANT, 8, absolute=False) == []
    assert rules.threshold_removals(POSITIVE, 8, absolute=False) == ["b in da/dt", "u in db/dt"]


def test_printed_columns_are_judged_with_the_dominant_element_of_their_reading():
    # da/dt printed -80 kept, 9 kept, 10 kept: the largest absolute value (80) removes 9
    ledger = [{"id": "table1.x1.dx1", "paper_value": -80.0, "kept": True},
              {"id": "table1.x2.dx1", "paper_value": 9.0, "kept": True},
              {"id": "table1.u1.dx1", "paper_value": 10.0, "kept": True}]
    assert rules.rule_on_printed_tables(ledger, tables=(("table1", 8),)) == [("table1.x2.dx1", 9.0, True, 80.0)]
    # the signed max (10) keeps all three
    assert rules.rule_on_printed_tables(ledger, tables=(("table1", 8),), absolute=False) == []
    # at gamma 9 the limit is 8.9: 9 stays
    assert rules.rule_on_printed_tables(ledger, tables=(("table1", 9),)) == []


def _threshold_record(model, ledger):
    return rules.record_threshold_rule(_rec(), model, ledger, ("u",))


HEAD = ("dominant element the largest absolute coefficient of each equation, strict <: on the exact Xi of the "
        "book's plant gamma 8 removes exactly Table 1's grey physical terms and gamma 15 none; on the paper's own "
        "printed columns it contradicts 0 of 12 kept/grey marks. The printed max(Xi(:, j)) contradicts ")


def test_threshold_rule_corrected_when_only_the_absolute_reading_gives_the_marks():
    r = _threshold_record(PLANT, _ledger(PLANT))
    assert r["value"] is True and r["status"] == "corrected"
    assert r["alternatives"] == {"max(Xi(:, j)) as printed": {"value": False, "status": "differs"}}
    assert r["note"] == HEAD + ("2 of them (table1.x2.dx1 9 kept with max 10, table1.u1.dx2 4 kept with max 30) "
                                "and on the exact Xi at gamma 8 keeps b in da/dt, u in db/dt")
    assert r["quantity"] == ("kept/grey marks of the paper's printed tables the rule contradicts: 0 of 12 (largest "
                             "absolute value), 2 (signed max as printed)")


def test_threshold_rule_reproduced_when_both_readings_give_the_marks():
    r = _threshold_record(POSITIVE, _ledger(POSITIVE))
    assert r["value"] is True and r["status"] == "reproduced"
    assert r["alternatives"] == {"max(Xi(:, j)) as printed": {"value": True, "status": "reproduced"}}
    assert r["note"] == HEAD + "0 of them () and on the exact Xi at gamma 8 keeps nothing the paper greys"
    assert r["quantity"].endswith(": 0 of 12 (largest absolute value), 0 (signed max as printed)")


@pytest.mark.parametrize("da, db, grey", [
    # 6 u in db/dt is above its limit 5.625: gamma 8 keeps a term Table 1 greys
    ({"a": -80.0, "b": 9.0, "u": 10.0}, {"a": 30.0, "b": -45.0, "u": 6.0}, (("b", "a"), ("u", "b"))),
    # 5.2 b in da/dt is below 80 / 15 = 5.33 (and above 80 / 16 and the signed limit 10 / 15): gamma 15
    # removes a term
    ({"a": -80.0, "b": 5.2, "u": 10.0}, {"a": 30.0, "b": -45.0, "u": 4.0}, (("b", "a"), ("u", "b"))),
])
def test_threshold_rule_fails_on_the_exact_xi_alone(da, db, grey):
    """The printed columns are the module's plant (no mark contradicted): the exact Xi
    alone fails the rule."""
    r = _threshold_record(_model(da, db), _ledger(PLANT, grey))
    assert r["value"] is False and r["status"] == "differs"
    assert "contradicts 0 of 12 kept/grey marks" in r["note"]


def test_threshold_rule_fails_on_the_printed_marks_alone():
    # the exact Xi is the plant; Table 1 prints 10 u in da/dt grey (at its limit, the rule keeps it)
    r = _threshold_record(PLANT, _ledger(PLANT, grey=(("b", "a"), ("u", "b"), ("u", "a"))))
    assert r["value"] is False and r["status"] == "differs"
    assert "it contradicts 1 of 12 kept/grey marks" in r["note"]


def test_threshold_rule_fails_where_only_the_printed_reading_gives_the_marks():
    """Table 1 greys nothing and 5.2 b in da/dt is below 80 / 15: the absolute reading removes
    terms at gamma 8 and 15, the signed one (limits 10 / 8 and 10 / 15) none."""
    model = _model({"a": -80.0, "b": 5.2, "u": 10.0}, {"a": 30.0, "b": -45.0, "u": 4.0})
    r = _threshold_record(model, _ledger(PLANT, grey=()))
    assert r["value"] is False and r["status"] == "differs"
    assert r["alternatives"] == {"max(Xi(:, j)) as printed": {"value": True, "status": "reproduced"}}


def test_threshold_readings_of_both_readings_on_the_hand_made_plant():
    r = rules.threshold_readings(PLANT, _ledger(PLANT))
    assert r["removed"] == {8: ["b in da/dt", "u in db/dt"], 15: []}
    assert r["removed_printed"] == {8: [], 15: []}
    assert r["printed_wrong"] == [("table1.x2.dx1", 9.0, False, 10.0), ("table1.u1.dx2", 4.0, False, 30.0)]
    assert r["facts"] == {"printed_kept_exact": "b in da/dt, u in db/dt", "printed_wrong_n": 2, "abs_wrong_n": 0,
                          "printed_cells": 12, "printed_wrong_eqs": "da/dt of Table 1, db/dt of Table 1"}
    same = rules.threshold_readings(POSITIVE, _ledger(POSITIVE))
    assert same["removed_printed"] == same["removed"] == {8: ["b in da/dt", "u in db/dt"], 15: []}
    assert same["facts"] == {"printed_kept_exact": "nothing more", "printed_wrong_n": 0, "abs_wrong_n": 0,
                             "printed_cells": 12, "printed_wrong_eqs": ""}


def test_threshold_readings_read_only_the_tables_asked_for():
    S = get_system("single_stage")
    r = rules.threshold_readings(S.true_model(PVParams()), load_ledger(), tables=(("table1", 8),))
    # of the seven marks the printed reading contradicts, five are Table 1's
    assert {w[0] for w in r["printed_wrong"]} == {"table1.x6.dx2", "table1.u2.dx2", "table1.x2.dx4",
                                                   "table1.x6.dx4", "table1.u4.dx4"}
    assert (r["facts"]["printed_wrong_n"], r["facts"]["printed_cells"]) == (5, 29)
    assert r["facts"]["printed_wrong_eqs"] == "dI1q/dt of Table 1, dIoq/dt of Table 1"


# ------------------------------------------------------------ the tables over the draws
#: the ledger's entries used below: (paper value, kept)
PAPER = {"table1.x1.dx1": (-133.58, True), "table1.x1.dx2": (-377.0, True), "table1.x1.dx3": (2.31, False),
         "table1.x2.dx4": (8.52, False)}


def _long(entries):
    """A made-up draw_comparison: ``{(id, method): [(value, kept, agree, lstsq), ...]}`` over
    the draws k (excitation seed k // 2, noise seed 1 + k % 2)."""
    rows = []
    for (cid, m), per in entries.items():
        paper, kept_p = PAPER.get(cid.replace("table2", "table1"), (1.0, True))
        for k, (v, kept, agree, *lsq) in enumerate(per):
            rows.append(dict(id=cid, table=cid.split(".")[0], method=m, excitation_seed=k // 2, noise_seed=1 + k % 2,
                             paper=paper, paper_kept=kept_p, value=v, kept=kept, agree=agree,
                             lstsq=lsq[0] if lsq else v))
    return pd.DataFrame(rows)


P = -133.58
GONE, GONE_OK, STAY = (0.0, False, False), (0.0, False, True), (3.0, True, False)
SCOPE = ("median over 4 draws (2 excitation seeds x 2 noise seeds), library linear+rational, single pass, "
         "gamma 8, noise std 0.1: ")


def _entries(long):
    out = rules.record_table_entries(_rec(), long, [("table1", 8)], "linear+rational", "single", 0.1)
    return {r["id"]: r for r in out}


def test_table_entries_notes_for_each_kind_of_entry():
    # kept in the paper: 1 %, 2 % and 10 % off in three draws, removed in one
    kept = [(P * 1.01, True, True), GONE, (P * 0.98, True, True), (P * 1.10, True, False)]
    long = _long({("table1.x1.dx1", "single"): kept, ("table1.x1.dx1", "stls"): [(P, True, True)] * 3 + [GONE],
                  ("table1.x1.dx2", "single"): [GONE] * 4, ("table1.x1.dx2", "stls"): [GONE] * 4,
                  ("table1.x1.dx3", "single"): [GONE_OK, STAY, GONE_OK, GONE_OK],
                  ("table1.x1.dx3", "stls"): [GONE_OK] * 4,
                  ("table1.x2.dx4", "single"): [GONE_OK] * 4, ("table1.x2.dx4", "stls"): [GONE_OK] * 4})
    recs = _entries(long)
    assert list(recs) == ["table1.x1.dx1", "table1.x1.dx2", "table1.x1.dx3", "table1.x2.dx4"]
    r = recs["table1.x1.dx1"]
    assert r["note"] == (SCOPE + "agrees in 2 of 4 draws; removed in 1 of them; kept ones 1-10 % from the paper; "
                         "with the re-fit (STLS): agrees in 3 of 4; the paper's entry is consistent with the re-fit "
                         "(STLS)")
    assert r["status"] == "differs" and r["value"] == pytest.approx((P * 1.01 + P * 0.98) / 2)
    assert r["samples"] == pytest.approx([P * 1.01, 0.0, P * 0.98, P * 1.10])
    assert list(r["alternatives"]) == ["excitation seed 0, noise seed 1", "excitation seed 0, noise seed 2",
                                       "excitation seed 1, noise seed 1", "excitation seed 1, noise seed 2",
                                       "re-fit (STLS), median over the draws"]
    assert r["alternatives"]["re-fit (STLS), median over the draws"]["value"] == pytest.approx(P)
    assert r["quantity"] == "draws in agreement: 2 of 4"
    assert recs["table1.x1.dx2"]["note"] == (SCOPE + "agrees in 0 of 4 draws; removed in 4 of them; with the re-fit "
                                             "(STLS): agrees in 0 of 4; the paper's entry is consistent with neither "
                                             "mode on these draws")
    g = recs["table1.x1.dx3"]
    assert g["note"] == (SCOPE + "agrees in 3 of 4 draws; kept in 1 (least squares above max/gamma of its "
                         "equation); with the re-fit (STLS): agrees in 4 of 4; the paper's entry is consistent with "
                         "the single pass and the re-fit (STLS)")
    assert g["status"] == "reproduced" and g["value"] == 0.0
    assert recs["table1.x2.dx4"]["note"] == (SCOPE + "agrees in 4 of 4 draws; with the re-fit (STLS): agrees in 4 "
                                             "of 4; the paper's entry is consistent with the single pass and the "
                                             "re-fit (STLS)")


def test_table_entries_of_a_single_draw():
    r = _entries(_long({("table1.x1.dx3", "single"): [STAY]}))["table1.x1.dx3"]
    assert r["note"] == ("median over 1 draws (1 excitation seeds x 1 noise seeds), library linear+rational, "
                         "single pass, gamma 8, noise std 0.1: agrees in 0 of 1 draws; kept in 1 (least squares "
                         "above max/gamma of its equation); the paper's entry is consistent with neither mode on "
                         "these draws")
    assert r["status"] == "differs" and r["value"] == 3.0


def _counts(per, entries=29):
    """``{(table, method): [agree per draw]}`` as draw_counts' rows."""
    return pd.DataFrame([dict(table=t, method=m, excitation_seed=k // 2, noise_seed=1 + k % 2, agree=a,
                              entries=entries) for (t, m), agree in per.items() for k, a in enumerate(agree)])


def test_agreement_counts_per_table_in_full():
    counts = _counts({("table1", "single"): [16, 25, 20, 18], ("table1", "stls"): [29, 28, 29, 27],
                      ("table2", "single"): [29, 29, 29, 28], ("table2", "stls"): [29, 29, 29, 29]})
    out = {r["id"]: r for r in rules.record_agreement_counts(_rec(), counts, "single")}
    one, two = out["ident.table1_agreement"], out["ident.table2_agreement"]
    assert one["value"] == 19.0 and one["samples"] == [16, 25, 20, 18] and one["status"] == "differs"
    assert {k: v["value"] for k, v in one["alternatives"].items()} == {
        "excitation seed 0, noise seed 1": 16, "excitation seed 0, noise seed 2": 25,
        "excitation seed 1, noise seed 1": 20, "excitation seed 1, noise seed 2": 18,
        "re-fit (STLS), median over the draws": 28.5}
    assert one["note"].startswith("single pass: 16 to 25 of 29 printed entries agree over 4 draws; "
                                  "re-fit (STLS): 27 to 29; the printed table is consistent with neither mode at "
                                  "this noise level")
    assert one["quantity"] == "printed entries in agreement, median over 4 draws"
    assert two["value"] == 29.0 and two["status"] == "reproduced"
    assert two["note"] == ("single pass: 28 to 29 of 29 printed entries agree over 4 draws; re-fit (STLS): 29 to 29; "
                           "the printed table is consistent with the single pass and the re-fit (STLS)")


def test_agreement_counts_of_one_draw_and_one_method():
    counts = _counts({("table1", "stls"): [29], ("table2", "stls"): [20]})
    out = {r["id"]: r for r in rules.record_agreement_counts(_rec(), counts, "stls")}
    one = out["ident.table1_agreement"]
    assert one["note"] == ("re-fit (STLS): 29 to 29 of 29 printed entries agree over 1 draws; the printed table is "
                           "consistent with the re-fit (STLS)")
    assert {k: v["value"] for k, v in one["alternatives"].items()} == {"excitation seed 0, noise seed 1": 29}
    # a computed 'differs' carries the comparison's finding
    assert out["ident.table2_agreement"]["note"] == (
        "re-fit (STLS): 20 to 20 of 29 printed entries agree over 1 draws; the printed table is consistent with "
        "neither mode at this noise level (below the paper's bound 29)")


def test_draw_facts_of_a_single_draw_and_mode():
    counts = _counts({("table1", "stls"): [27]})
    cfg = SimpleNamespace(n_excitation_draws=1, n_noise_draws=1)
    own = pd.DataFrame({"agree": [26]}, index=["table1"])
    assert rules.draw_facts(cfg, draw_spread(counts), own) == {
        "n_draws": 1, "n_exc_draws": 1, "n_noise_draws": 1, "t1_stls_low": 27, "t1_stls_high": 27,
        "t1_stls_span": "27",                     # the fewest and the most agree: one number
        "t1_entries": 29, "t1_own": 26}


def test_noise_sweep_words_list_every_clean_level():
    agree = pd.DataFrame({0.0: [True, True], 0.05: [True, True], 0.1: [True, False]})
    assert rules.noise_sweep_words(agree, [0.0, 0.05, 0.1], 0.05).splitlines() == [
        "every printed entry of both tables agrees at noise std: 0, 0.05",
        "at this chapter's noise std 0.05: 2 of 2 agree"]


# ------------------------------------------------------------ the spurious cells
def test_spurious_cells_table_columns():
    reference = _model({"b": 1.0}, {})                     # the plant has b in da/dt only
    c1 = pd.DataFrame({"id": ["table1.x1.dx2", "table1.x2.dx1", "table1.x1.dx1"], "feature": ["a", "b", "a"],
                       "state": ["b", "a", "a"], "paper": [1.0, 2.0, 3.0], "paper_kept": [False, False, True],
                       "lstsq": [0.5, 0.6, 3.1], "value": [0.0, 0.1, 3.0]})
    c2 = c1.assign(id=c1.id.str.replace("table1", "table2"), value=[0.25, 0.0, 3.0])
    tab = rules.spurious_cells({"table1": c1, "table2": c2}, reference)
    assert tab.to_dict("list") == {"id": ["table1.x1.dx2"], "feature": ["a"], "state": ["b"], "paper": [1.0],
                                   "lstsq (gamma 8 fit)": [0.5], "final gamma 8": [0.0], "final gamma 15": [0.25]}


def test_spurious_removed_per_mode_in_the_order_of_the_cells():
    cells = ["table1.x2.dx4", "table1.x1.dx3"]                       # not in sorted order
    both = cells + [c.replace("table1", "table2") for c in cells]
    lsq = {"table1.x2.dx4": [7.0, 8.0, 9.0, 10.0], "table1.x1.dx3": [2.0, 2.2, 2.4, 2.6]}
    entries = {}
    for c in both:
        per = lsq.get(c, [100.0] * 4)
        # the single pass removes every cell but table1.x1.dx3 in the last draw
        entries[(c, "single")] = [(0.0, False, True, v) for v in per[:3]] + [
            (0.5, True, False, per[3]) if c == "table1.x1.dx3" else (0.0, False, True, per[3])]
        # the re-fit keeps table2.x2.dx4 in all but the first draw
        entries[(c, "stls")] = [(0.0, False, True, 50.0)] + [
            (0.5, True, False, 50.0) if c == "table2.x2.dx4" else (0.0, False, True, 50.0)] * 3
    entries[("table1.x1.dx1", "single")] = [(P, True, True, 99.0)] * 4       # not a spurious cell
    long = _long(entries)
    tab = pd.DataFrame({"id": cells, "paper": [8.52, 2.31]})
    r = rules.record_spurious_removed(_rec(), tab, long, "single")
    assert r["value"] is True and r["status"] == "reproduced" and r["samples"] == [True, True, True, False]
    assert r["alternatives"] == {"re-fit (STLS)": {"value": False, "status": "differs"}}
    assert r["note"] == ("single pass: all 2 cells removed at gamma 8 and 15 in 3 of 4 draws (4 draws (2 excitation "
                         "seeds x 2 noise seeds)), the re-fit (STLS) in 1; the median least squares at gamma 8 there "
                         "is 8.5, 2.3 (the paper prints 8.52, 2.31)")
    assert r["quantity"] == ("draws with all 2 cells removed at both gammas: 3 of 4 (cells removed per draw: "
                             "4, 4, 4, 3)")


# ------------------------------------------------------------ the plant over the draws
def _physics(rows):
    """``{method: [(match, off, missing, spurious, max_rel_error), ...]}`` per draw."""
    return pd.DataFrame([dict(method=m, excitation_seed=k, noise_seed=1, match=a, off=b, missing=c, spurious=d,
                              max_rel_error=e) for m, per in rows.items() for k, (a, b, c, d, e) in enumerate(per)])


def test_meets_physics_needs_no_missing_no_spurious_and_none_off():
    d = _physics({"stls": [(25, 0, 0, 0, 0.01), (24, 0, 1, 0, 0.01), (25, 0, 0, 1, 0.01), (24, 1, 0, 0, 0.03)]})
    assert list(rules.meets_physics(d)) == [True, False, False, False]


PHYSICS = {"stls": [(22, 2, 1, 1, 0.08), (25, 0, 0, 0, 0.01), (25, 0, 0, 0, 0.015)],
           "single": [(20, 5, 0, 2, 0.1), (21, 4, 0, 3, 0.12), (25, 0, 0, 0, 0.012)]}


def test_physics_over_draws_per_mode_in_the_order_of_the_rows():
    t = rules.physics_over_draws(_physics(PHYSICS))
    assert list(t.index) == ["stls", "single"]
    assert t.to_dict("index") == {
        "stls": dict(draws=3, meets=2, match_low=22, match_high=25, err_low=0.01, err_high=0.08, spurious_high=1),
        "single": dict(draws=3, meets=1, match_low=20, match_high=25, err_low=0.012, err_high=0.12,
                       spurious_high=3)}


def test_matches_physics_note_and_quantity_in_full():
    r = rules.record_matches_physics(_rec(), _physics(PHYSICS), "linear+rational", 0.1)
    assert r["value"] is True and r["status"] == "reproduced" and r["samples"] == [False, True, True]
    assert r["alternatives"] == {"single pass": {"value": False, "status": "differs"}}
    assert r["note"] == ("gamma 15, library linear+rational, re-fit (STLS) (the paper's Section III-3), noise std "
                         "0.1 (chosen here) over 3 draws: criterion met in 2; 22-25 of 25 plant entries within 2 %, "
                         "largest error of a kept plant entry 1-8 %, spurious 0-1; single pass: criterion met in 1 "
                         "of 3, 20-25 entries within 2 %, largest error 1.2-12 %, spurious 0-3")
    assert r["quantity"] == ("draws in which the support is the plant's and every entry within 2 %: 2 of 3 (entries "
                             "within 2 % per draw: 22, 25, 25)")


def test_matches_physics_of_a_single_draw_and_mode():
    r = rules.record_matches_physics(_rec(), _physics({"single": [(23, 1, 1, 0, 0.05)]}), "linear+rational", 0.1,
                                     method="single")
    assert r["value"] is False and r["status"] == "differs"
    assert r["note"].startswith("gamma 15, library linear+rational, single pass (the paper's Section III-3), noise "
                                "std 0.1 (chosen here) over 1 draws: criterion met in 0; 23-23 of 25 plant entries "
                                "within 2 %, largest error of a kept plant entry 5-5 %, spurious 0-0")


# ------------------------------------------------------------ set-up and library
def test_identification_setup_rounds_the_window_to_12_digits():
    t = np.array([1.0, 1.25, 1.5 + 4e-13])
    window, smoothing = rules.record_identification_setup(_rec(), t, 0.25, 51, 3)
    assert window["value"] == 0.5 and window["status"] == "reproduced"
    assert window["note"] == "3 samples (both ends included) at dt = 0.25 s"
    assert smoothing["value"] == "Savitzky-Golay" and smoothing["status"] == "reproduced"
    assert smoothing["note"] == "window 51, order 3"


LIB_HEAD = ("identified with the paper's library (471 features with the rational terms), raw and conditioned, single "
            "and STLS, gamma 8 and 15, on exact derivatives of noise-free data, on smoothed noise-free data and at "
            "noise std 0.1: ")
LIB_TAIL = "; cond(Theta) raw 1.0e+20. The chapter's tables use library linear+rational"


def test_library_per_data_set_in_the_tables_order():
    cond = pd.DataFrame({"library": ["raw", "paper"], "cond_raw": [1.0, 1e20]})
    full = pd.DataFrame({"data": ["smoothed", "smoothed", "exact", "exact", "noisy"],
                         "recovers": [False, False, False, True, True]})
    assert rules.recovered_by_data(full).to_dict() == {"smoothed": False, "exact": True, "noisy": True}
    assert list(rules.recovered_by_data(full).index) == ["smoothed", "exact", "noisy"]
    assert rules.library_words(full).splitlines() == [
        "paper library, smoothed: no variant (raw or conditioned, single or STLS) recovers Table 1 or Table 2",
        "paper library, exact: a variant recovers the table", "paper library, noisy: a variant recovers the table"]
    r = rules.record_library(_rec(), full, cond, 0.1, "linear+rational")
    assert r["value"] is True and r["status"] == "reproduced"
    assert r["note"] == LIB_HEAD + "recovered on: exact, noisy" + LIB_TAIL
    r = rules.record_library(_rec(), full.assign(recovers=False), cond, 0.1, "linear+rational")
    assert r["value"] is False and r["status"] == "differs"
    assert r["note"] == LIB_HEAD + "no variant recovers Table 1 or 2 on any of them" + LIB_TAIL


def test_majority_is_more_than_half():
    assert rules._majority([True, True, False]) is True
    assert rules._majority([True, False]) is False
    assert rules._majority([]) is False
