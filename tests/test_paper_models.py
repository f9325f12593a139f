"""Chapter 01's claim rules (:mod:`pvdse_helpers.paper.models`) on hand-made checks and
tables: each correction's rule broken one condition at a time, Table 1's entries read off
a model, the q-axis term's ratios at their zero cases, and the records' notes and
quantities in full."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import models as rules

W0 = 377.0


def _checks(**kw):
    """A plant with Table 1's signs and terms: Cdc = 6 mF, so -3/(2 Cdc) = -250 1/F."""
    A = np.zeros((6, 6))
    A[4, 5], A[5, 4] = W0, -W0
    B = np.zeros((6, 6))
    B[:, :4] = np.eye(6)[:, :4]
    return {"A": A, "w0": W0, "dVod_Voq": W0, "dVoq_Vod": -W0, "B": B, "Cdc": 6e-3, "dc_d": -250.0,
            "dc_q": -249.5, "two_q": -250.0, "two_VoqVoq": 0.0, "balance": 3e-12, **kw}


def test_corrected_or_differs():
    assert rules.corrected(True) == "corrected" and rules.corrected(False) == "differs"


def test_ac_signs_each_condition():
    assert rules.ac_signs_ok(_checks()) is True
    A = _checks()["A"]
    for i, j in ((4, 5), (5, 4)):
        wrong = A.copy()
        wrong[i, j] = -wrong[i, j]
        assert rules.ac_signs_ok(_checks(A=wrong)) is False
    assert rules.ac_signs_ok(_checks(dVod_Voq=-W0)) is False
    assert rules.ac_signs_ok(_checks(dVoq_Vod=W0)) is False
    # to rounding
    assert rules.ac_signs_ok(_checks(dVod_Voq=W0 * (1 + 1e-12))) is True


def test_b_columns_each_condition():
    assert rules.b_columns_ok(_checks()) is True
    B = _checks()["B"]
    assert rules.b_columns_ok(_checks(B=B[:, :5])) is False
    assert rules.b_columns_ok(_checks(B=np.vstack([B, np.zeros((1, 6))]))) is False
    for col in (4, 5):
        wrong = B.copy()
        wrong[2, col] = 1e-9
        assert rules.b_columns_ok(_checks(B=wrong)) is False


def test_dc_link_and_idc_rules():
    assert rules.dc_link_ok(_checks()) is True
    assert rules.dc_link_ok(_checks(dc_d=-250.0 * (1 + 1e-12))) is True
    assert rules.dc_link_ok(_checks(dc_d=250.0)) is False and rules.dc_link_ok(_checks(Cdc=3e-3)) is False
    assert rules.idc_ok(_checks()) is True
    assert rules.idc_ok(_checks(two_q=-200.0)) is False
    assert rules.idc_ok(_checks(two_VoqVoq=1e-15)) is False
    assert rules.idc_ok(_checks(balance=1e-9)) is False                      # below the tolerance only
    assert rules.idc_ok(_checks(balance=1e-9), tol=1.1e-9) is True
    assert rules.idc_ok(_checks(two_q=-500.0, Cdc=3e-3)) is True


class _Model:
    """A model whose coefficient of ``feature`` in ``dstate/dt`` is looked up by name."""

    def __init__(self, coef):
        self.coef = coef

    def coefficient(self, feature, state):
        return self.coef[(feature, state)]


LEDGER = [{"id": "table1.x6.dx5", "where": "Table 1", "paper_value": 377.0, "kept": True},
          {"id": "table1.x3x5/x7.dx7", "where": "Table 1", "paper_value": -250.0, "kept": True},
          {"id": "table1.u5.dx1", "where": "Table 1", "paper_value": 1.0, "kept": False},
          {"id": "table2.u1.dx2", "where": "Table 2", "paper_value": 40.0, "kept": True},
          {"id": "table2.u2.dx3", "where": "Table 2", "paper_value": 1.0},
          {"id": "model.b_columns", "where": "Section II", "paper_value": True, "kept": True}]
COEF = {("Voq", "Vod"): 377.0, ("Iod*Vod/Vdc", "Vdc"): -245.0, ("Vcd", "I1q"): 41.0}


def test_table_entries_of_the_kept_entries_of_both_tables():
    t = rules.table_entries(LEDGER, _Model(COEF))
    assert list(t.columns) == ["table", "entry", "feature", "equation", "paper", "exact model",
                               "relative difference [1]"]
    assert t.values[:, :6].tolist() == [["Table 1", "x6 in dx5", "Voq", "dVod/dt", 377.0, 377.0],
                                        ["Table 1", "x3x5/x7 in dx7", "Iod*Vod/Vdc", "dVdc/dt", -250.0, -245.0],
                                        ["Table 2", "u1 in dx2", "Vcd", "dI1q/dt", 40.0, 41.0]]
    assert t["relative difference [1]"].tolist() == pytest.approx([0.0, 0.02, 0.025])


def test_table1_consistent_below_the_tolerance():
    t = pd.DataFrame({"relative difference [1]": [0.0, 0.0199]})
    assert rules.table1_consistent(t) is True
    assert rules.table1_consistent(pd.DataFrame({"relative difference [1]": [0.0, 0.02]})) is False
    assert rules.table1_consistent(pd.DataFrame({"relative difference [1]": [0.0, 0.03]}), tol=0.031) is True
    assert rules.table1_consistent(pd.DataFrame({"relative difference [1]": []})) is False


def _study(single, stls, terms=None):
    """``{method: [(wrong with, wrong without), ...]}`` per seed; with the term, up to 3 of
    the spurious entries are the feature; without it one entry is missing."""
    rows = []
    for method, pairs in (("single", single), ("stls", stls)):
        for k, (a, b) in enumerate(pairs):
            rows.append(dict(method=method, library="with Ioq*Voq/Vdc", seed=k, spurious=a, missing=0,
                             wrong=a, spurious_q=min(a, 3), spurious_terms=""))
            rows.append(dict(method=method, library="without Ioq*Voq/Vdc", seed=k, spurious=max(b - 1, 0),
                             missing=min(b, 1), wrong=b, spurious_q=0,
                             spurious_terms=(terms or {}).get((method, k), "")))
    return pd.DataFrame(rows)


def test_q_term_ratio_and_its_zero_cases():
    s = _study([(4, 3), (7, 9), (0, 4)], [(0, 2), (1, 2)])
    r, d = rules.q_term_ratio(s, "single")
    assert r == pytest.approx(11 / 16) and d == [1.0, -2.0, -4.0]
    assert rules.q_term_ratio(s, "stls") == (pytest.approx(0.25), [-2.0, -1.0])
    assert rules.q_term_ratio(_study([(0, 0), (0, 0)], []), "single") == (0.0, [0.0, 0.0])
    assert rules.q_term_ratio(_study([(1, 0), (0, 0)], []), "single") == (np.inf, [1.0, 0.0])
    # fewer than one wrong entry on average without the term is still a ratio
    assert rules.q_term_ratio(_study([(1, 1), (1, 0)], []), "single") == (2.0, [0.0, 1.0])


def _reversed_without(s):
    """The rows without the term in the other seed order (the rules pair records by seed)."""
    without = s[s.library.str.startswith("without ")].iloc[::-1]
    return pd.concat([s[s.library.str.startswith("with ")], without], ignore_index=True)


def test_q_term_record_ratios_leave_out_records_without_a_wrong_entry():
    s = _study([(4, 2), (0, 0), (3, 0), (0, 5), (2, 1), (0, 0)], [])
    assert rules.q_term_record_ratios(s, "single") == [2.0, np.inf, 0.0, 2.0]
    assert rules.q_term_record_ratios(_reversed_without(s), "single") == [2.0, np.inf, 0.0, 2.0]


def test_q_term_ratio_pairs_by_seed_and_leaves_out_a_record_without_its_pair():
    s = _reversed_without(_study([(4, 3), (7, 9), (0, 4)], []))
    assert rules.q_term_ratio(s, "single")[1] == [1.0, -2.0, -4.0]
    extra = pd.DataFrame([dict(method="single", library="without Ioq*Voq/Vdc", seed=9, spurious=0, missing=0,
                               wrong=5, spurious_q=0, spurious_terms="")])
    r, d = rules.q_term_ratio(pd.concat([s, extra], ignore_index=True), "single")
    assert d == [1.0, -2.0, -4.0] and r == pytest.approx((11 / 3) / (21 / 4))


# ------------------------------------------------------------------ the records
ENTRIES = rules.table_entries(LEDGER[:2], _Model(COEF))           # 0 and 2 %: not below 2 %


def _records(checks=None, entries=ENTRIES, study=None, **kw):
    study = _study([(4, 3), (7, 9), (0, 4)], [(0, 2), (1, 2), (0, 2)]) if study is None else study
    out = rules.record_model_claims(Recorder("01_models"), checks or _checks(), entries, study, **kw)
    return {r["id"]: r for r in out}


def test_the_corrections_in_full():
    out = _records()
    a = out["model.ac_matrix_signs"]
    assert a["value"] is True and a["status"] == "corrected"
    assert a["note"] == "A[Vod, Voq] = +377, A[Voq, Vod] = -377 (Table 1: x6 -> dx5 = +377, x5 -> dx6 = -377)"
    assert a["quantity"] == "the capacitor coupling of the book's A: +377 and -377 rad/s"
    b = out["model.b_columns"]
    assert b["value"] is True and b["status"] == "corrected"
    assert b["note"] == "B has shape (6, 6): one column per input; w0 enters through A, Ipv only the DC link"
    assert b["quantity"] == "the shape of the book's B: (6, 6)"
    dc = out["model.dc_link_term"]
    assert dc["value"] is True and dc["status"] == "corrected"
    assert dc["note"] == (
        "dVdc/dt coefficient of Iod*Vod/Vdc = -250.00 1/F (Table 1: x3*x5/x7 -> dx7 = -250): the printed Vgd "
        "becomes Vod, the d-axis part of the grid-side power at the point of common coupling; that much Table 1 "
        "backs. The book's plant also has Ioq*Voq/Vdc (-249.50 1/F, the q-axis part), which neither eq. (4) nor "
        "Table 1 has: a modelling choice of the book, recorded on its own as ext.model.q_power_term, not part of "
        "this correction")
    assert dc["quantity"] == "the Iod*Vod/Vdc coefficient of the book's dVdc/dt: -250.00 1/F"
    i = out["model.idc_typo"]
    assert i["value"] is True and i["status"] == "corrected"
    assert i["note"] == "two-stage dVdc/dt uses Ioq*Voq/Vdc; Vdc*Idc = Vpv*Ipv at the operating point to 3.0e-12"
    assert i["quantity"] == "the power balance's relative mismatch at the operating point: 3.0e-12"


def test_a_correction_that_fails_differs():
    A = _checks()["A"].copy()
    A[5, 4] = W0
    out = _records(_checks(A=A, B=np.zeros((6, 5)), dc_d=0.0, balance=1.0))
    for cid in ("model.ac_matrix_signs", "model.b_columns", "model.dc_link_term", "model.idc_typo"):
        assert out[cid]["value"] is False and out[cid]["status"] == "differs", cid
    assert out["model.ac_matrix_signs"]["note"].startswith("A[Vod, Voq] = +377, A[Voq, Vod] = +377 ")
    assert out["model.b_columns"]["quantity"] == "the shape of the book's B: (6, 5)"


def test_table1_parameters_in_full():
    t = _records()["model.table1_parameters"]
    assert t["value"] is False and t["status"] == "differs" and t["samples"] == pytest.approx([0.0, 0.02])
    assert t["note"].startswith(
        "2 kept entries of Tables 1-2 from 5 ratios (R/L, 1/L, 1/Cf, 1/Cdc, w0), largest relative difference "
        "2.000 %. The book's parameters are read off these same entries, so this is a consistency check (one set "
        "of five values explains every kept entry; a misprint in any of them would fail it), not an independent "
        "reproduction of Table 1: the identification of chapter 02 is that")
    assert t["quantity"] == "largest relative difference between the exact Xi and the 2 kept entries: 2.000 %"
    ok = _records(entries=ENTRIES.iloc[:1])["model.table1_parameters"]
    assert ok["value"] is True and ok["status"] == "reproduced"
    assert ok["note"].startswith("1 kept entries of Tables 1-2 from 5 ratios (R/L, 1/L, 1/Cf, 1/Cdc, w0), largest "
                                 "relative difference 0.000 %. ")


def test_table1_parameters_without_entries():
    t = _records(entries=ENTRIES.iloc[:0])["model.table1_parameters"]
    assert t["value"] is False and "largest relative difference nan %" in t["note"]


def test_q_power_term_in_full():
    terms = {("single", 0): "Ioq in dI1q/dt, Vdc in dIoq/dt", ("single", 1): "Ioq in dI1q/dt",
             ("single", 2): "Ioq in dI1q/dt, Voq in dVoq/dt", ("stls", 0): "Vdc in dVdc/dt"}
    q = _records(study=_study([(4, 3), (7, 9), (0, 4)], [(0, 2), (1, 2), (0, 2)], terms),
                 method_words={"single": "one pass", "stls": "re-fitted"})["ext.model.q_power_term"]
    assert q["value"] == pytest.approx(11 / 16) and q["status"] == "reproduced"
    assert q["samples"] == pytest.approx([4 / 3, 7 / 9, 0.0])
    assert q["alternatives"] == {"re-fitted": {"value": pytest.approx(1 / 6), "status": "reproduced"}}
    assert q["note"] == (
        "chapter 02's Table 2 set-up (one pass, γ = 15, noise 0.1) on 3 records: wrong entries (spurious plus "
        "missing) 3.67 on average with Ioq*Voq/Vdc in the library, 5.33 without it (the plant keeps the term; "
        "the most frequent spurious entries without it, in how many records: Ioq in dI1q/dt (3 of 3), Vdc in "
        "dIoq/dt (1 of 3), Voq in dVoq/dt (1 of 3)). With it, 6 of the 11 spurious entries are the feature "
        "itself (per record: 3 of 4, 3 of 7, 0 of 0): on noisy data the term, nearly a multiple of Ioq since "
        "Voq/Vdc barely moves, lands in the current rows. Other variant: re-fitted: ratio 0.167. A plant "
        "without the term (eq. (4) with Vod for Vgd alone) is not simulated here; per-record differences (with "
        "minus without): +1, -2, -4")
    assert q["quantity"] == "mean wrong entries with the term over without it (one pass): 0.688"


def test_q_power_term_default_words_another_method_and_five_terms():
    terms = {("stls", k): "a, b, c, d, e" if k else "e" for k in range(3)}
    q = _records(study=_study([(4, 3), (7, 9), (0, 4)], [(0, 2), (1, 2), (0, 2)], terms),
                 method="stls")["ext.model.q_power_term"]
    assert q["value"] == pytest.approx(1 / 6)
    assert q["alternatives"] == {"single pass": {"value": pytest.approx(11 / 16), "status": "reproduced"}}
    assert q["note"].startswith("chapter 02's Table 2 set-up (re-fitted, γ = 15, noise 0.1) on 3 records: wrong "
                                "entries (spurious plus missing) 0.333 on average with Ioq*Voq/Vdc in the library, 2 "
                                "without it (the plant keeps the term; the most frequent spurious entries without "
                                "it, in how many records: e (3 of 3), a (2 of 3), b (2 of 3), c (2 of 3)). ")
    assert "Other variant: single pass: ratio 0.688. " in q["note"]
    assert q["quantity"] == "mean wrong entries with the term over without it (re-fitted): 0.167"
    # a variant the words do not name is named by its key
    q = _records(method_words={"stls": "re-fitted"})["ext.model.q_power_term"]
    assert "(single, γ = 15" in q["note"] and q["quantity"].endswith("(single): 0.688")
    q = _records(method_words={"single": "one pass"})["ext.model.q_power_term"]
    assert "Other variant: stls: ratio 0.167. " in q["note"] and set(q["alternatives"]) == {"stls"}


def test_q_power_term_with_two_other_variants():
    s = _study([(4, 3), (7, 9), (0, 4)], [(0, 2), (1, 2), (0, 2)])
    third = s[s.method == "stls"].assign(method="ensemble", wrong=lambda d: d.wrong * 2 + 1)
    q = _records(study=pd.concat([s, third], ignore_index=True))["ext.model.q_power_term"]
    assert "Other variant: re-fitted: ratio 0.167; ensemble: ratio 0.333. " in q["note"]


def test_q_power_term_without_spurious_entries_nor_finite_ratios():
    # every record wrong with the term only: infinite record ratios, no samples; no term moved
    q = _records(study=_study([(2, 0), (1, 0)], [(0, 0), (0, 0)]))["ext.model.q_power_term"]
    assert q["value"] == "inf" and q["samples_flip"] is None and q["spread"] is None     # the record writes inf
    assert "in how many records: none). " in q["note"]
    assert q["alternatives"] == {"re-fitted": {"value": 0.0, "status": "reproduced"}}
