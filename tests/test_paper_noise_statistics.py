"""Chapter 10's claim rules (:mod:`pvdse_helpers.paper.noise_statistics`) on hand-made
study tables: the ``ext.adaptive.*`` records with and without their alternatives (other
streams, memories, the innovation's statistic), the tie and the consistency rules exactly
at their limits, the robust updates, the microgrid case, the facts the page states, and
the records' notes and quantities in full.

The hand-made study has two seeds and four factor pairs (Q, R): (1, 1), (10, 0.1),
(0.1, 10), (1, 0.1); the last three are mis-specified, the corner is (10, 0.1). The fixed
filter's error ratios on them are 4, 2, 1 on seed 0 and 4, 4, 4 on seed 1 (geometric means
2 and 4, over both 2 ** 1.5 = 2.83), the adaptive filter's 1, 1, 1 and 2, 4, 1 (1 and 2,
over both sqrt 2): the quotient is 0.5 on each seed and over both."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import metrics
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import noise_statistics as rules

PAIRS = [(1.0, 1.0), (10.0, 0.1), (0.1, 10.0), (1.0, 0.1)]
FACTORS = (0.1, 1.0, 10.0)
NAN = np.nan


def _per(v, seed, k):
    """``v``: a scalar, or ``[[seed 0's value per pair], [seed 1's]]``."""
    return v[seed][k] if isinstance(v, list) else v


def _rows(filt, ratio, nees=1.0, r_conv=NAN, q_conv=NAN, **cols):
    """One filter's rows: per seed (0, 1) and pair of :data:`PAIRS`."""
    return pd.DataFrame([{"filter": filt, "Q factor": q, "R factor": r, "seed": seed, "system": "single_stage",
                          "model": "physics", "ratio": _per(ratio, seed, k), "NEES / n": _per(nees, seed, k),
                          "R converged [s]": _per(r_conv, seed, k), "Q converged [s]": _per(q_conv, seed, k),
                          **{c: _per(v, seed, k) for c, v in cols.items()}}
                         for seed in (0, 1) for k, (q, r) in enumerate(PAIRS)])


FIXED = _rows("fixed", [[1.0, 4.0, 2.0, 1.0], [1.0, 4.0, 4.0, 4.0]], nees=[[1.0, 10.0, 0.1, 10.0]] * 2)
MATCHING = _rows("matching", [[1.0, 1.0, 1.0, 1.0], [1.0, 2.0, 4.0, 1.0]],
                 nees=[[1.0, 2.0, 0.5, 1.0], [1.0, 1.0, 1.0, 1.0]],
                 r_conv=[[0.001, 0.02, 0.04, NAN], [0.001, 0.06, 0.08, NAN]],
                 q_conv=[[0.001, 0.01, NAN, 0.001], [0.001, NAN, NAN, 0.001]],
                 **{"Q end / true": [[1.1, 2.0, 0.5, 1.0], [1.3, 4.0, 0.5, 1.0]],
                    "R end / true": [[0.9, 1.0, 1.0, 1.0], [0.7, 1.0, 1.0, 1.0]]})
HEAD = pd.concat([FIXED, MATCHING], ignore_index=True).assign(stream="every_step")

#: R: 6 filters started from a wrong R, 2 never settled (33 %); Q: 4, 3 never (75 %)
SETTLE = ("; 33 % of the filters started from a wrong R and 75 % of those started from a wrong Q never settled "
          "within a factor 2 of the truth inside the record")


def _adaptive(**kw):
    out = rules.record_adaptive_claims(Recorder("10_noise_statistics"), HEAD, "matching", FACTORS, **kw)
    return {r["id"].removeprefix("ext.adaptive."): r for r in out}


def test_method_words_and_labels():
    assert rules.method_words("sage_husa") == "Sage-Husa"
    assert rules.method_words("matching") == "covariance matching"
    assert rules.method_words("fixed") == "Q, R fixed"
    assert rules.method_words("other") == "other"
    assert rules._memory_label(0.5, 200) == "memory 200 updates, 0.5 s records"


def test_beating_needs_a_quotient_below_one_minus_the_tie():
    fixed = _rows("fixed", 1.0)
    assert rules.beats(pd.concat([fixed, _rows("matching", 0.99)]), "matching") == (False, 0.99)   # at the limit
    assert rules.beats(pd.concat([fixed, _rows("matching", 0.98)]), "matching") == (True, 0.98)
    # the pair (1, 1) is no mis-specification: its ratio does not count
    matching = _rows("matching", [[5.0, 0.5, 0.5, 0.5]] * 2)
    assert rules.beats(pd.concat([fixed, matching]), "matching") == (True, 0.5)


def test_nees_consistency_is_at_most_the_factor_and_below_fixed():
    fixed = _rows("fixed", 1.0, nees=4.0)
    # 10 ** mean |log10(NEES / n)| of 2 and 0.5 is 2: at the limit, consistent
    at_limit = _rows("matching", 1.0, nees=[[1.0, 2.0, 0.5, 2.0]] * 2)
    assert rules.nees_consistent_and_closer(pd.concat([fixed, at_limit]), "matching") == (True, 2.0, 4.0)
    # 2.5 is off by more than the factor
    assert rules.nees_consistent_and_closer(pd.concat([fixed, _rows("matching", 1.0, nees=2.5)]),
                                            "matching") == (False, pytest.approx(2.5), 4.0)
    # as far off as the fixed filter is not closer
    assert rules.nees_consistent_and_closer(pd.concat([_rows("fixed", 1.0, nees=0.5),
                                                       _rows("matching", 1.0, nees=2.0)]),
                                            "matching") == (False, 2.0, 2.0)


def test_adaptive_claims_without_alternatives_in_full():
    r = _adaptive()
    corner = r["corner_ratio"]
    assert corner["value"] == pytest.approx(2 ** 0.5) and corner["status"] == "reproduced"
    assert corner["note"] == ("covariance matching, started from Q 10 times and R 0.1 times the true ones, "
                              "measurements at every step; the fixed filter there: 4" + SETTLE)
    assert corner["samples"] == pytest.approx([1.0, 2.0]) and corner["alternatives"] is None
    assert corner["quantity"] == "geometric-mean error ratio to the true-Q/R filter at Q x 10, R x 0.1"
    beat = r["beats_fixed"]
    assert beat["value"] is True and beat["status"] == "reproduced"
    assert beat["note"] == ("geometric mean of the error ratio: covariance matching 1.41, fixed 2.83 (quotient 0.5; "
                            "below 0.99 counts as beating, within 1 % a tie); no alternative flips it" + SETTLE)
    assert beat["samples"] == pytest.approx([0.5, 0.5])
    assert beat["quantity"] == ("geometric-mean error ratio, covariance matching over fixed: 0.5 (below 0.99: "
                                "adapting paid)")
    nees = r["nees_closer"]
    assert nees["value"] is True
    assert nees["note"] == ("typical factor off consistency, 10 ** mean |log10(NEES / n)|: covariance matching 1.26, "
                            "fixed 10 (consistent: at most 2)")
    assert nees["samples"] == pytest.approx([2 ** (2 / 3), 1.0])
    assert nees["quantity"] == "NEES / n typically a factor 1.26 off 1 (covariance matching), 10 (fixed)"
    settle = r["R_converges"]
    assert settle["value"] == pytest.approx(0.07) and settle["status"] == "reproduced"
    assert settle["note"] == ("covariance matching, measurements at every step; median over the 6 filters started "
                              "from a wrong R, 33 % of which never settled within a factor 2 inside the record "
                              "(counted as never)")
    assert settle["samples"] == pytest.approx([0.04, 0.08])
    assert settle["quantity"] == "median settling time of R: 0.07 s, 33 % never settled"
    assert [r[k]["alternatives"] for k in ("beats_fixed", "nees_closer", "R_converges")] == [None] * 3


def _alternatives():
    """The other streams (the last sample held: every ratio 3, quotient 3 / 2.83 = 1.061; the
    PMU instants: every ratio 1, quotient 0.3536, NEES 3 times off), the memories (200
    updates: every ratio 1; 1000: every ratio 3) and R from the innovation (every ratio 1.2,
    quotient 0.4243)."""
    streams = pd.concat([HEAD, pd.concat([FIXED, MATCHING.assign(ratio=3.0)]).assign(stream="pmu_hold"),
                         pd.concat([FIXED, _rows("matching", 1.0, nees=3.0)]).assign(stream="pmu_causal")])
    memory = pd.concat([FIXED.assign(memory=NAN), _rows("matching", 3.0, r_conv=0.2).assign(memory=1000),
                        _rows("matching", 1.0, r_conv=0.03).assign(memory=200)]).assign(**{"record [s]": 0.5})
    statistic = pd.concat([FIXED, _rows("matching", 1.2, r_conv=0.09)])
    return dict(streams=streams, memory=memory, statistic=statistic)


def test_adaptive_claims_with_their_alternatives_in_full():
    r = _adaptive(**_alternatives())
    inn, m200, m1000 = ("covariance matching, R from the innovation", "memory 200 updates, 0.5 s records",
                        "memory 1000 updates, 0.5 s records")
    hold, causal = "PMU, last sample held", "PMU, update at PMU instants"
    corner = r["corner_ratio"]
    assert corner["note"] == ("covariance matching, started from Q 10 times and R 0.1 times the true ones, "
                              "measurements at every step; the fixed filter there: 4" + SETTLE + f"; {inn}: 1.2; on "
                              "the PMU streams the filter given the sensor's R is no bound (the stream's own error "
                              "is not that R), so they are no alternative of this ratio")
    assert {k: v["value"] for k, v in corner["alternatives"].items()} == {inn: pytest.approx(1.2)}
    beat = r["beats_fixed"]
    assert {k: v["value"] for k, v in beat["alternatives"].items()} == {
        hold: False, causal: True, m200: True, m1000: False, inn: True}
    assert list(beat["alternatives"]) == [hold, causal, m200, m1000, inn]
    assert beat["note"] == ("geometric mean of the error ratio: covariance matching 1.41, fixed 2.83 (quotient 0.5; "
                            f"below 0.99 counts as beating, within 1 % a tie); on the other streams the quotient is "
                            f"{hold} 1.061, {causal} 0.3536; {inn}: 0.4243; the memory-by-record study (Q and R off "
                            f"by the extreme factors only) {m200}: 0.3536, {m1000}: 1.061; it flips under {hold}, "
                            f"{m1000}" + SETTLE)
    nees = r["nees_closer"]
    assert {k: v["value"] for k, v in nees["alternatives"].items()} == {hold: True, causal: False}
    assert nees["note"] == ("typical factor off consistency, 10 ** mean |log10(NEES / n)|: covariance matching 1.26, "
                            f"fixed 10 (consistent: at most 2); {hold}: 1.26 and 10; {causal}: 3 and 10")
    settle = r["R_converges"]
    assert {k: v["value"] for k, v in settle["alternatives"].items()} == {
        inn: pytest.approx(0.09), m200: pytest.approx(0.03), m1000: pytest.approx(0.2)}
    assert settle["note"].endswith(f"(counted as never); alternatives: {inn}: 0.09 s, {m200}: 0.03 s, "
                                   f"{m1000}: 0.2 s")


def test_adaptive_claims_read_the_every_step_stream_only():
    """Rows of another stream in ``runs`` are not the headline's."""
    other = pd.concat([FIXED, _rows("matching", 8.0, nees=9.0, r_conv=NAN, q_conv=NAN)]).assign(stream="pmu_hold")
    out = rules.record_adaptive_claims(Recorder("10_noise_statistics"), pd.concat([HEAD, other]), "matching",
                                       list(FACTORS))
    assert [r["value"] for r in out] == [pytest.approx(2 ** 0.5), True, True, pytest.approx(0.07)]


# ------------------------------------------------------------ bad measurements, the microgrid
def test_robust_claims_and_the_long_gap():
    # the errors (measured, unmeasured) per seed; the dropouts' robust updates are 3 times worse
    errors = {0: {"none": (1.0, 1.0), "huber": (0.5, 0.5), "gate": (0.2, 0.3)},
              1: {"none": (3.0, 1.0), "huber": (2.0, 1.0), "gate": (0.5, 0.5)}}
    runs = pd.DataFrame([dict(scenario=sc, update=u, system="single_stage", seed=seed,
                              **{"error measured [V]": m * (k if u != "none" else 1.0),
                                 "error unmeasured [A]": n * (k if u != "none" else 1.0)})
                         for sc, k in (("outliers", 1.0), ("dropouts", 3.0))
                         for seed, per in errors.items() for u, (m, n) in per.items()])
    out = {r["id"]: r for r in rules.record_robust_claims(Recorder("10_noise_statistics"), runs,
                                                         SimpleNamespace(ok=False, longest_gap_s=1.234))}
    # the outliers: huber (1 / 2 + 3 / 4) / 2, gate (0.5 / 2 + 1 / 4) / 2
    assert out["ext.robust.huber_beats_plain"]["value"] == pytest.approx(0.625)
    assert out["ext.robust.gate_beats_plain"]["value"] == pytest.approx(0.25)
    assert out["ext.robust.huber_beats_plain"]["note"] == ("mean over systems and seeds of the error over the plain "
                                                           "update's")
    gap = out["ext.health.long_gap_flagged"]
    assert gap["value"] is True and gap["status"] == "reproduced" and gap["note"] == "longest gap 1.23 s"
    missed = rules.record_robust_claims(Recorder("10_noise_statistics"), runs,
                                        SimpleNamespace(ok=True, longest_gap_s=0.1))[-1]
    assert missed["value"] is False and missed["status"] == "differs"


def _unit_table(adapted, fixed):
    return pd.DataFrame({"unit": ["PV1", "PV2"] * 3, "filter": ["fixed"] * 2 + ["matching"] * 2 + ["true R"] * 2,
                         "ratio": [*fixed, *adapted, 1.0, 1.0]})


def test_microgrid_claim_in_full_and_a_tie_is_no_win():
    alternatives = {"PMU, last sample held": _unit_table((1.1, 1.3), (1.0, 1.0)),
                    "memory 200 updates": _unit_table((0.5, 0.7), (0.9, 0.9))}
    r = rules.record_microgrid_claim(Recorder("10_noise_statistics"), _unit_table((1.0, 1.4), (2.0, 2.0)),
                                     "matching", alternatives=alternatives)
    assert r["value"] is True and r["status"] == "reproduced"
    assert r["note"] == ("mean error ratio to the true-R filters: R adapted (covariance matching) 1.200, R fixed "
                         "2.000, measurements at every step; PMU, last sample held: 1.200 and 1.000; memory 200 "
                         "updates: 0.600 and 0.900")
    assert r["samples"] == pytest.approx([0.5, 0.7])
    assert r["alternatives"] == {"PMU, last sample held": {"value": False, "status": "differs"},
                                 "memory 200 updates": {"value": True, "status": "reproduced"}}
    assert r["quantity"] == "mean error ratio to the true-R filters, adapted over fixed: 0.6"
    alone = rules.record_microgrid_claim(Recorder("10_noise_statistics"), _unit_table((1.0, 1.0), (1.0, 1.0)),
                                         "matching")
    assert alone["value"] is False and alone["alternatives"] is None


# ------------------------------------------------------------ the facts the page states
SUMMARY = pd.DataFrame({"error ratio (geometric mean)": [2.0, 1.5, 1.4], "|log10 NEES/n|": [1.0, 0.5, 0.1],
                        "Q end / true (median)": [NAN, 1.4, 1.05], "R end / true (median)": [NAN, 1.6, 0.95]},
                       index=["fixed", "sage_husa", "matching"])


def test_misspecification_facts_in_full():
    sage = _rows("sage_husa", 1.5, r_conv=0.05, **{"Q end / true": [[0.8, 3.0, 1.0, 1.5]] * 2,
                                                    "R end / true": [[1.2, 1.0, 1.0, 1.0]] * 2})
    runs = pd.concat([HEAD, sage], ignore_index=True)
    f = rules.misspecification_facts(runs, SUMMARY, "matching", ("sage_husa", "matching"), FACTORS)
    assert f == pytest.approx({
        "best_method_name": "covariance matching", "ratio_best": 1.4, "best_vs_fixed": "a smaller error than",
        "quotient_best": 0.5, "tie": 1.0, "n_filters": 24,
        "ratio_fixed": 2.0, "neesx_fixed": 10.0, "corner_fixed": 4.0,
        "ratio_sage_husa": 1.5, "neesx_sage_husa": 10 ** 0.5, "corner_sage_husa": 1.5,
        "ratio_matching": 1.4, "neesx_matching": 10 ** 0.1, "corner_matching": 2 ** 0.5,
        # at the pair (1, 1): the medians of 0.8, 0.8 / 1.2, 1.2 and of 1.1, 1.3 / 0.9, 0.7
        "qend_sage_husa": 1.4, "rend_sage_husa": 1.6, "q_true_start_sage_husa": 0.8, "r_true_start_sage_husa": 1.2,
        # per seed and R factor the largest over the smallest final Q: R 0.1 holds Q 3 and 1.5 (or 2 and 1,
        # 4 and 1), the others one Q each
        "start_spread_sage_husa": 1.0, "r_never_sage_husa": 0.0,
        "qend_matching": 1.05, "rend_matching": 0.95, "q_true_start_matching": 1.2, "r_true_start_matching": 0.8,
        "start_spread_matching": 1.0, "r_never_matching": 100 / 3,
        "nees_factor": 2.0, "big": 10.0, "small": 0.1, "chi2_level": 100 * metrics.CHI2_LEVEL})


@pytest.mark.parametrize("adaptive, words", [(0.98, "a smaller error than"), (0.99, "about the same error as"),
                                             (1.0, "about the same error as"), (1.01, "a larger error than")])
def test_misspecification_facts_say_whether_adapting_paid(adaptive, words):
    runs = pd.concat([_rows("fixed", 1.0), _rows("matching", adaptive)])
    f = rules.misspecification_facts(runs, SUMMARY, "matching", (), FACTORS)
    assert f["best_vs_fixed"] == words and f["quotient_best"] == adaptive


def test_memory_facts_count_the_cells_below_the_tie():
    grid = pd.DataFrame({"record [s]": [0.3, 0.3, 1.5, 1.5], "memory": [200, 1000, 200, 1000],
                         "adaptive / fixed": [0.99, 0.98, 1.3, 0.7]})
    assert rules.memory_facts(grid) == {"mem_best": 0.7, "mem_best_memory": 1000, "mem_best_record": 1.5,
                                        "mem_worst": 1.3, "mem_worst_memory": 200, "mem_worst_record": 1.5,
                                        "mem_n_beat": 2, "mem_n_cells": 4}


def test_microgrid_facts_of_every_alternative():
    f = rules.microgrid_facts(_unit_table((1.0, 1.4), (2.0, 2.0)),
                              {"memory 200 updates": _unit_table((1.1, 1.1), (1.0, 1.0)),
                               "PMU, last sample held": _unit_table((0.5, 1.5), (3.0, 1.0))}, "matching")
    assert f == {"mg_fixed": 2.0, "mg_adapted": pytest.approx(1.2),
                 "mg_alt_words": "memory 200 updates: 1.100 adapted, 1.000 fixed; PMU, last sample held: 1.000 "
                                 "adapted, 2.000 fixed"}
