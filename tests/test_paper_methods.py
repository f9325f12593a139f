"""Table I's rules and records (pvdse_helpers.paper.methods) on a hand-made comparison of
two plants, three streams and an EDMDc variant: every ratio, mean, verdict, alternative
and sentence worked out from the event rows below (the methods' fits: tests/test_methods.py)."""
from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.claimdata.ledger import ledger_index
from pvdse_helpers.methods.edmdc import EDMD_VARIANTS
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import methods as vd
from pvdse_helpers.streams import STREAM_WORDS
from pvdse_helpers.studies import methods as mc
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES

SS, TS = SYSTEM_NAMES
PAPER, EVERY, CAUSAL = "pmu_interpolated", "every_step", "pmu_causal"
NAN = float("nan")

# (method, stream) -> {system: (before, sag "after" per seed, Rg "after_reid" per seed,
# Rg "after_reid_at_end" per seed, (reid wall s, reid CPU s, switch delay s))}. The errors
# are the ratios below times "before"; the physics model's ratios are those a method's
# are divided by, seed by seed (its rows are given seed 1 first).
_PHYS = (0.5, [1.2, 1.5], [1.5, 1.2], [1.5, 1.2], (0.001, 0.001, 0.0))
_FLAT = (1.0, [1.2, 1.2], [1.5, 1.5], [1.5, 1.5], (0.001, 0.001, 0.0))
SPEC = {
    ("physics", PAPER): {SS: _PHYS, TS: _PHYS},
    # ratios: sag 2, 3 (ss) and 1, 2 (ts); Rg 2, 2 and 1, 2; switched at the end 1, 1
    ("edmdc", PAPER): {SS: (2.0, [2.4, 4.5], [3.0, 2.4], [1.5, 1.2], (0.3, 0.1234, 0.25)),
                       TS: (2.0, [1.2, 3.0], [1.5, 2.4], [1.5, 1.2], (0.3, 0.1234, 0.25))},
    # the variant: sag 1, 1; Rg 4, 4; its "before" (5) outside the methods' span
    ("edmdc/svd", PAPER): {s: (5.0, [1.2, 1.5], [6.0, 4.8], [1.5, 1.2], (0.02, 0.01, 0.01))
                           for s in (SS, TS)},
    ("physics", EVERY): {SS: _FLAT, TS: _FLAT},
    # every step: sag 1, Rg 1, switched at the end 3 (4.5 / 1.5)
    ("edmdc", EVERY): {s: (1.0, [1.2, 1.2], [1.5, 1.5], [4.5, 4.5], (0.15, 0.1, 0.1))
                       for s in (SS, TS)},
    ("edmdc/svd", EVERY): {s: _FLAT for s in (SS, TS)},
    # the causal stream: sag 1.5, Rg 1, no switch at the window's end recorded
    ("physics", CAUSAL): {s: (1.0, [1.2, 1.2], [1.5, 1.5], [NAN, NAN], (0.001, 0.001, 0.0))
                          for s in (SS, TS)},
    ("edmdc", CAUSAL): {s: (1.0, [1.8, 1.8], [1.5, 1.5], [NAN, NAN], (0.3, 0.2, 0.25))
                        for s in (SS, TS)},
}


def _events(spec, seeds=(0, 1)):
    rows = []
    for (method, stream), per in spec.items():
        for system, (before, sag, reid, at_end, (wall, cpu, delay)) in per.items():
            order = seeds[::-1] if method == "physics" else seeds
            for seed in order:
                i = seeds.index(seed)
                rows.append(dict(system=system, method=method, event="sag", seed=seed, stream=stream,
                                 before=before, after=before * sag[i]))
                rows.append(dict(system=system, method=method, event="Rg", seed=seed, stream=stream,
                                 before=before, after=30.0, after_reid=before * reid[i],
                                 after_reid_at_end=before * at_end[i], reid_seconds=wall,
                                 reid_cpu_seconds=cpu, switch_delay=delay))
    return pd.DataFrame(rows)


def _comparison(spec=SPEC, seeds=(0, 1), **settings):
    kw = dict(systems=(SS, TS), methods=("edmdc", "physics"), streams=(PAPER, EVERY, CAUSAL),
              edmd_variants=("plain", "svd"))
    kw.update(settings)
    fits = {(SS, "edmdc"): SimpleNamespace(n_terms=12), (TS, "edmdc"): SimpleNamespace(n_terms=10),
            (SS, "edmdc/svd"): SimpleNamespace(n_terms=7)}
    return mc.Comparison(mc.ComparisonSettings(**kw), pd.DataFrame(), _events(spec, seeds), fits=fits)


C = _comparison()
REID_TEXT = "re-identified in 123 ms of CPU time (300 ms wall) of the 0.5 s window"
LIN_TEXT = "single-stage 2.50 (per record 2.00 to 3.00); two-stage 1.50 (per record 1.00 to 2.00)"
ADAPT_TEXT = (f"single-stage 2.00 (per record 2.00; {REID_TEXT}); "   # a range of one value reads as one
              f"two-stage 1.50 (per record 1.00 to 2.00; {REID_TEXT})")
SAG_WHAT = "(error after / before the sag) over the physics model's, models kept"
RG_WHAT = ("(error after the window / before the step), re-identified on the window and switched "
           "at its end plus the fit's CPU time, over the physics model's told the new Rg")
EDMDC = "(d) EDMD with control, polynomial dictionary"


# ------------------------------------------------------------------ ratios and verdicts
def test_seed_ratios_pair_each_record_with_the_physics_models_by_seed():
    got = vd.seed_ratios(C, "edmdc", "sag")
    assert list(got) == [SS, TS]
    np.testing.assert_allclose(got[SS], [2.0, 3.0])
    np.testing.assert_allclose(got[TS], [1.0, 2.0])
    rg = vd.seed_ratios(C, "edmdc", "Rg")
    np.testing.assert_allclose(rg[SS], [2.0, 2.0])
    np.testing.assert_allclose(rg[TS], [1.0, 2.0])
    end = vd.seed_ratios(C, "edmdc", "Rg", after="after_reid_at_end")
    np.testing.assert_allclose(end[SS], [1.0, 1.0])
    every = vd.seed_ratios(C, "edmdc", "sag", stream=EVERY)
    np.testing.assert_allclose(every[TS], [1.0, 1.0])


def test_a_record_without_a_finite_ratio_is_inf_and_silent():
    """The physics model's error unchanged at zero (its ratio 0): the method's ratio over
    it is infinite; both at zero (0 / 0) too."""
    spec = {("physics", PAPER): {SS: (1.0, [0.0, 0.0], [1.5, 1.5], [1.5, 1.5], (0.0, 0.0, 0.0))},
            ("edmdc", PAPER): {SS: (1.0, [1.2, 0.0], [1.5, 1.5], [1.5, 1.5], (0.1, 0.1, 0.0))}}
    c = _comparison(spec, systems=(SS,), streams=(PAPER,))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = vd.seed_ratios(c, "edmdc", "sag")
    assert r[SS].tolist() == [np.inf, np.inf]
    assert not vd.judge(c, "edmdc", "linearization_independent")["verdict"]


def test_judge_reads_every_system_and_the_largest_mean_decides():
    lin = vd.judge(C, "edmdc", "linearization_independent")
    assert lin["verdict"] is False and lin["means"] == {SS: 2.5, TS: 1.5}
    assert lin["decisive"] == SS and lin["text"] == LIN_TEXT
    adapt = vd.judge(C, "edmdc", "adaptable")
    assert adapt["verdict"] is True and adapt["means"] == {SS: 2.0, TS: pytest.approx(1.5)}
    assert adapt["decisive"] == SS and adapt["text"] == ADAPT_TEXT      # 2.0: the limit passes
    np.testing.assert_allclose(adapt["ratios"][TS], [1.0, 2.0])
    every = vd.judge(C, "edmdc", "adaptable", stream=EVERY)
    assert every["verdict"] is True and every["text"] == "; ".join(
        f"{w} 1.00 (per record 1.00; re-identified in 100 ms of CPU time (150 ms wall) "
        f"of the 0.5 s window)" for w in ("single-stage", "two-stage"))
    end = vd.judge(C, "edmdc", "adaptable", after="after_reid_at_end")
    assert end["means"] == {SS: 1.0, TS: 1.0}
    # every system must pass: the failing one fails the verdict in either order
    assert vd.judge(_comparison(systems=(TS, SS)), "edmdc", "linearization_independent")["verdict"] is False


def test_the_rules_bounds_and_the_windows_edge():
    """A mean of exactly 2 passes (at most FACTOR); a fit taking the whole window's CPU
    time fails (it must be shorter)."""
    spec = {("physics", PAPER): {SS: (1.0, [1.0], [1.0], [1.0], (0.0, 0.0, 0.0))},
            ("edmdc", PAPER): {SS: (1.0, [2.0], [2.0], [1.0], (0.5, 0.49, 0.0))}}
    c = _comparison(spec, seeds=(0,), systems=(SS,), streams=(PAPER,))
    assert vd.linearization_independent(c, "edmdc") == (True, "single-stage 2.00 (one record)")
    assert vd.adaptable(c, "edmdc")[0] is True
    c.events.loc[c.events.method == "edmdc", "reid_cpu_seconds"] = 0.5
    assert vd.adaptable(c, "edmdc") == (False, "single-stage 2.00 (one record; re-identified in "
                                               "500 ms of CPU time (500 ms wall) of the 0.5 s window)")
    c.events.loc[(c.events.method == "edmdc") & (c.events.event == "sag"), "after"] = 2.0 + 1e-9
    assert vd.linearization_independent(c, "edmdc")[0] is False


def test_a_system_without_records_has_an_infinite_mean():
    c = _comparison()
    c2 = mc.Comparison(c.settings, c.runs, c.events[~((c.events.system == TS) &
                                                      (c.events.method == "edmdc"))], fits=c.fits)
    lin = vd.judge(c2, "edmdc", "linearization_independent")
    assert lin["means"][TS] == np.inf and lin["verdict"] is False and lin["ratios"][TS].size == 0
    assert lin["text"].endswith("; two-stage inf (one record)")


def test_the_rule_functions_pass_their_stream_and_column_on():
    for stream in (None, PAPER, EVERY, CAUSAL):
        j = vd.judge(C, "edmdc", "linearization_independent", stream)
        assert vd.linearization_independent(C, "edmdc", stream) == (j["verdict"], j["text"])
        for after in (None, "after_reid", "after_reid_at_end"):
            j = vd.judge(C, "edmdc", "adaptable", stream, after)
            assert vd.adaptable(C, "edmdc", stream, after) == (j["verdict"], j["text"])
    assert vd.adaptable(C, "edmdc", EVERY, "after_reid_at_end")[0] is False      # 3 > 2
    assert vd.adaptable(C, "edmdc", after="after_reid_at_end")[0] is True
    assert vd.linearization_independent(C, "edmdc", EVERY)[0] is True
    assert vd.linearization_independent(C, "edmdc")[0] is False


# ------------------------------------------------------------------ what a record says
def test_the_paper_mark_of_each_row_and_of_an_alternative_method():
    idx = ledger_index()
    assert vd._paper_mark(idx, "edmdc", "linearization_independent") is True
    assert vd._paper_mark(idx, "edmdc", "adaptable") is False
    assert vd._paper_mark(idx, "dmdc", "adaptable") is False
    assert vd._paper_mark(idx, "linear_ls", "adaptable") is True       # the least-squares row's
    assert vd._paper_mark(idx, "physics", "adaptable") is None         # the bound: no row
    assert vd._paper_mark(idx, "edmdc", "prior knowledge") is None     # a column not measured
    assert vd._paper_mark({}, "edmdc", "adaptable") is None            # no claim in the ledger


def test_table_one_sets_the_papers_marks_beside_the_measured_ones():
    claims = [dict(c, paper_value=not c["paper_value"]) if c["id"].startswith("table_methods.koopman")
              else c for c in ledger_index().values()]
    flipped = vd.table_one(C, ledger=claims)                           # the marks of the ledger given
    assert flipped.iloc[0, 1:5].tolist() == ["✗", "✗", "✓", "✓"]
    t = vd.table_one(C)
    assert t.index.tolist() == [EDMDC, "(e) physics model (the bound)"]
    assert t.index.name == "method"
    assert t.columns.tolist() == ["paper's row", "linearization_independent: paper",
                                  "linearization_independent: measured", "adaptable: paper",
                                  "adaptable: measured", "prior knowledge (judged)"]
    assert t.iloc[0].tolist() == ["Koopman Theory", "✓", "✗", "✗", "✓", vd.PRIOR_KNOWLEDGE["edmdc"]]
    assert t.iloc[1].tolist() == ["(the bound)", "-", "✓", "-", "✓", vd.PRIOR_KNOWLEDGE["physics"]]


def test_the_alternatives_are_the_run_variants_and_streams():
    assert vd._alternative_methods(C, "edmdc") == {"edmdc/svd": EDMD_VARIANTS["svd"][1]}   # not "plain"
    assert vd._alternative_methods(C, "physics") == {}
    assert vd._alternative_methods(C, "physics_ls") == {}              # its linear_ls not run
    ls = mc.Comparison(C.settings, C.runs, C.events.replace({"method": {"edmdc/svd": "linear_ls"}}))
    assert vd._alternative_methods(ls, "physics_ls") == {"linear_ls": "the black-box linear model (c)"}
    empty = mc.Comparison(C.settings, C.runs, pd.DataFrame())
    assert vd._alternative_methods(empty, "edmdc") == {}
    assert vd._streams_run(C) == [PAPER, EVERY, CAUSAL]
    one = mc.Comparison(C.settings, C.runs, C.events[C.events.stream == PAPER].drop(columns="stream"))
    assert vd._streams_run(one) == [PAPER]
    assert vd._streams_run(mc.Comparison(C.settings, C.runs, C.events[C.events.stream != EVERY])) == \
        [PAPER, CAUSAL]


def test_before_span_covers_the_compared_methods_on_the_stream():
    assert vd._before_span(C, PAPER, "sag") == (0.5, 2.0)                # the variant's 5 left out
    assert vd._before_span(C, EVERY, "Rg") == (1.0, 1.0)
    blind = C.events.copy()
    blind.loc[blind.method == "edmdc", "before"] = np.inf
    blind.loc[blind.method == "physics", "before"] = np.nan
    span = vd._before_span(mc.Comparison(C.settings, C.runs, blind), PAPER, "sag")
    assert np.isnan(span[0]) and np.isnan(span[1])


def _note(verdict_text, what, span, alt_text, blind=""):
    return (f"measured with {EDMDC} of degree 2 (inputs linear, no regularisation) on the stream "
            f"{STREAM_WORDS[PAPER]}, 2 records per system: {what}: {verdict_text}; before the event "
            f"the methods' errors span {span} on this stream{blind}; the same rule elsewhere: {alt_text}")


def test_table_claim_of_the_adaptation_rule():
    tc = vd.table_claim(C, "edmdc", "adaptable")
    switched = "switched at the window's end (fit time ignored)"
    every_end = "every step, switched at the window's end"
    assert tc["verdict"] is True
    assert tc["alternatives"] == {STREAM_WORDS[EVERY]: True, STREAM_WORDS[CAUSAL]: True,
                                  EDMD_VARIANTS["svd"][1]: False, switched: True, every_end: False}
    assert list(tc["alternative_values"]) == list(tc["alternatives"])
    assert tc["alternative_values"][every_end]["means"] == {SS: 3.0, TS: 3.0}
    np.testing.assert_allclose(tc["samples"], [2.0, 2.0])               # the deciding system's
    alt = (f"{STREAM_WORDS[EVERY]} ✓ (1.00, 1.00); {STREAM_WORDS[CAUSAL]} ✓ (1.00, 1.00); "
           f"{EDMD_VARIANTS['svd'][1]} ✗ (4.00, 4.00); {switched} ✓ (1.00, 1.00); {every_end} ✗ (3.00, 3.00)")
    assert tc["note"] == _note(ADAPT_TEXT, RG_WHAT, "0.5 to 2", alt)
    assert tc["quantity"] == (f"mean over 2 records of {RG_WHAT}, per system: single-stage 2.00, "
                              f"two-stage 1.50 (at most 2); stream: {STREAM_WORDS[PAPER]}")


def test_table_claim_of_the_linearization_rule():
    tc = vd.table_claim(C, "edmdc", "linearization_independent")
    assert tc["verdict"] is False
    assert tc["alternatives"] == {STREAM_WORDS[EVERY]: True, STREAM_WORDS[CAUSAL]: True,
                                  EDMD_VARIANTS["svd"][1]: True}            # no switch for a sag
    alt = (f"{STREAM_WORDS[EVERY]} ✓ (1.00, 1.00); {STREAM_WORDS[CAUSAL]} ✓ (1.50, 1.50); "
           f"{EDMD_VARIANTS['svd'][1]} ✓ (1.00, 1.00)")
    assert tc["note"] == _note(LIN_TEXT, SAG_WHAT, "0.5 to 2", alt)
    assert tc["quantity"].startswith(f"mean over 2 records of {SAG_WHAT}, per system: single-stage 2.50")


_BLIND = " (within {} %: the stream's own error sets every filter's error, so on it the rule " \
         "cannot tell the methods apart)"


@pytest.mark.parametrize("hi,blind", [(vd.BLIND * 0.5, _BLIND.format(10)),       # on the edge
                                      (0.545, _BLIND.format(9)),
                                      (np.nextafter(vd.BLIND * 0.5, 1), "")])
def test_a_stream_on_which_the_methods_errors_barely_differ_says_so(hi, blind):
    """The methods' errors before the event span 0.5 (physics) to ``hi`` (EDMDc): within
    10 % of each other the note says the stream cannot tell them apart, and by how much."""
    ev = C.events.copy()
    ev.loc[(ev.method == "edmdc") & (ev.stream == PAPER), "before"] = hi
    tc = vd.table_claim(mc.Comparison(C.settings, C.runs, ev), "edmdc", "linearization_independent")
    assert f"span 0.5 to {hi:.3g} on this stream{blind}; the same rule elsewhere" in tc["note"]


def test_table_claim_without_alternatives_and_for_another_method():
    spec = {k: v for k, v in SPEC.items() if k[1] == PAPER and k[0] != "edmdc/svd"}
    c = _comparison(spec, streams=(PAPER,), methods=("dmdc", "physics"))
    c.events["method"] = c.events.method.replace({"edmdc": "dmdc"})
    tc = vd.table_claim(c, "dmdc", "adaptable")
    assert tc["alternatives"] == {"switched at the window's end (fit time ignored)": True}
    assert tc["note"].startswith("measured with (b) DMD with control (pydmd) on the stream ")
    lin = vd.table_claim(c, "dmdc", "linearization_independent")
    assert lin["alternatives"] == {} and "the same rule elsewhere" not in lin["note"]


def test_the_records_say_what_differs_and_which_alternatives_agree():
    out = {r["id"]: r for r in vd.record_table_claims(Recorder("09_methods"), C)}
    assert set(out) == {"table_methods.koopman.linearization_independent",
                        "table_methods.koopman.adaptable"}
    lin = out["table_methods.koopman.linearization_independent"]
    assert lin["value"] is False and lin["status"] == "differs"
    assert lin["note"] == (vd.table_claim(C, "edmdc", "linearization_independent")["note"]
                           + "; the paper's Table I marks it ✓, the measurement ✗; the paper's mark "
                             f"agrees with: {STREAM_WORDS[EVERY]}, {STREAM_WORDS[CAUSAL]}, "
                             f"{EDMD_VARIANTS['svd'][1]}")
    assert lin["spread"]["n"] == 2 and lin["robustness"].startswith("fragile")
    adapt = out["table_methods.koopman.adaptable"]
    assert adapt["value"] is True and adapt["status"] == "differs"
    assert adapt["note"].endswith("; the paper's Table I marks it ✗, the measurement ✓; the paper's "
                                  f"mark agrees with: {EDMD_VARIANTS['svd'][1]}, every step, switched at "
                                  "the window's end")
    assert adapt["quantity"] == vd.table_claim(C, "edmdc", "adaptable")["quantity"]
    assert set(adapt["alternatives"]) == set(vd.table_claim(C, "edmdc", "adaptable")["alternatives"])


def test_a_record_no_alternative_agrees_with_and_one_with_diverged_records():
    spec = {k: v for k, v in SPEC.items() if k[0] != "edmdc/svd"}
    ev = _events(spec)
    rg = (ev.method == "edmdc") & (ev.event == "Rg")
    ev.loc[rg & (ev.stream == PAPER) & (ev.seed == 1) & (ev.system == SS), "after_reid"] = np.inf
    st = mc.ComparisonSettings(systems=(SS, TS), methods=("edmdc", "physics"),
                               streams=(PAPER, EVERY), edmd_variants=("plain",))
    out = {r["id"]: r for r in vd.record_table_claims(Recorder("09_methods"),
                                                      mc.Comparison(st, pd.DataFrame(), ev))}
    adapt = out["table_methods.koopman.adaptable"]
    assert adapt["value"] is False and adapt["status"] == "reproduced"   # the paper's mark
    assert adapt["note"].startswith("measured with ")
    assert adapt["note"].endswith("; 1 of 2 records diverged (an infinite ratio)")
    assert "; the paper's mark agrees with: every step, switched at the window's end;" in adapt["note"]
    assert adapt["spread"]["n"] == 1                                     # the finite records only
    lin = out["table_methods.koopman.linearization_independent"]
    assert lin["note"].endswith("; the paper's Table I marks it ✓, the measurement ✗; the paper's "
                                "mark agrees with: every step")
    none_agree = ev.copy()
    none_agree.loc[(none_agree.method == "edmdc") & (none_agree.event == "sag"), "after"] = 3.0
    out = {r["id"]: r for r in vd.record_table_claims(Recorder("09_methods"),
                                                      mc.Comparison(st, pd.DataFrame(), none_agree))}
    lin = out["table_methods.koopman.linearization_independent"]
    assert lin["note"].endswith("; no alternative run here gives the paper's mark")


# ------------------------------------------------------------------ the EDMDc variants, the switch
def test_variant_table_sets_each_variants_means_beside_the_chapters_edmdc():
    t = vd.variant_table(C)
    lin, adapt = "growth over the sag / physics [1]", "after re-identification / physics [1]"
    p, e = STREAM_WORDS[PAPER], STREAM_WORDS[EVERY]
    assert t.columns.tolist() == [(lin, p), (lin, e), (adapt, p), (adapt, e),
                                  ("nonzero coefficients", "")]
    assert t.index.names == ["EDMDc variant", "system"]
    assert t.index.tolist() == [(EDMD_VARIANTS["plain"][1], "single-stage"), (EDMD_VARIANTS["plain"][1], "two-stage"),
                                (EDMD_VARIANTS["svd"][1], "single-stage"), (EDMD_VARIANTS["svd"][1], "two-stage")]
    np.testing.assert_allclose(t.to_numpy(float), [[2.5, 1.0, 2.0, 1.0, 12], [1.5, 1.0, 1.5, 1.0, 10],
                                                   [1.0, 1.0, 4.0, 1.0, 7], [1.0, 1.0, 4.0, 1.0, np.nan]])
    only = vd.variant_table(C, streams=[EVERY, "pmu_hold"])              # a stream not run is left out
    assert only.columns.tolist() == [(lin, e), (adapt, e), ("nonzero coefficients", "")]


def test_the_switch_summary_per_stream():
    got = vd.reid_switch_summary(C, "edmdc")
    assert list(got) == [PAPER, EVERY]
    assert got[PAPER] == pytest.approx({"delay": 0.25, "after_reid": (6.0 + 4.8 + 3.0 + 4.8) / 4,
                                        "after_reid_at_end": (3.0 + 2.4 + 3.0 + 2.4) / 4})
    assert got[EVERY] == pytest.approx({"delay": 0.1, "after_reid": 1.5, "after_reid_at_end": 4.5})
    assert vd.reid_switch_summary(C, "sparse") is None                  # not run
    sparse = mc.Comparison(C.settings, C.runs, C.events.replace({"method": {"edmdc": "sparse"}}))
    assert vd.reid_switch_summary(sparse) == got                         # sparse regression by default
    no_end = mc.Comparison(C.settings, C.runs, C.events.drop(columns="after_reid_at_end"))
    assert vd.reid_switch_summary(no_end, "edmdc") is None
    causal = _comparison(stream=CAUSAL)
    assert list(vd.reid_switch_summary(causal, "edmdc")) == [EVERY]      # none at the end on it
    assert vd.reid_switch_summary(_comparison(stream=EVERY), "edmdc").keys() == {EVERY}
    only_causal = mc.Comparison(causal.settings, causal.runs, causal.events[causal.events.stream == CAUSAL])
    assert vd.reid_switch_summary(only_causal, "edmdc") is None


# ------------------------------------------------------------------ the real-time records
BY_STREAM = {PAPER: {"look_ahead": 0.01, "one_unit": {"rtf": 21.23456},
                     "grid": {"rtf": 3.14159, "max_units": 21}},
             EVERY: {"look_ahead": 0.0, "one_unit": {"rtf": 25.4567},
                     "grid": {"rtf": 3.50049, "max_units": 24}}}
ONE = dict(rtf=21.23456, steps_per_s=212345.6, steps=3000, seconds=0.01413, wall_seconds=0.02)
GRID = dict(rtf=3.14159, units=7, single_stage=3, two_stage=4, sim_seconds=0.3, seconds=0.0956,
            wall_seconds=0.12, max_units=21)
REID = dict(seconds=0.012345, wall_seconds=0.02, samples=5001, ident_window=0.5, system="two_stage", repeats=3)
SAME = "on the same machine as rt.filter_one_unit"


def test_stream_line_says_each_streams_figure_and_look_ahead():
    assert vd._stream_line(BY_STREAM, PAPER, "one_unit") == (
        f"{STREAM_WORDS[PAPER]} 21.2 (an estimate at t waits for the sample at t + 10 ms); "
        f"{STREAM_WORDS[EVERY]} 25.5 (causal, no look-ahead)")


def test_the_realtime_records_with_every_stream_and_the_switch():
    switch = {PAPER: {"delay": 0.01234, "after_reid": 0.0456, "after_reid_at_end": 0.0401},
              EVERY: {"delay": 0.002, "after_reid": 0.03, "after_reid_at_end": 0.029}}
    on = f" on the stream {STREAM_WORDS[PAPER]}"
    one, grid, reid, units = vd.record_realtime_claims(Recorder("09_methods"), ONE, GRID, REID,
                                                       "Linux-x, CPU X", BY_STREAM, PAPER, switch)
    assert (one["id"], one["value"]) == ("rt.filter_one_unit", 21.235)
    assert one["note"] == (f"real-time factor per stream: {vd._stream_line(BY_STREAM, PAPER, 'one_unit')}; "
                           f"212,346 filter steps/s at dt = 1e-4 s{on} (3000 steps in 0.014 s of CPU "
                           "time, 0.020 s wall); Linux-x, CPU X")
    assert one["alternatives"] == {"every step": {"value": 25.457, "status": "reproduced"}}
    assert one["quantity"] == f"filter steps per second times dt, CPU time{on}: 21.2"
    assert (grid["id"], grid["value"]) == ("rt.filter_microgrid", 3.142)
    assert grid["note"] == (f"real-time factor per stream: {vd._stream_line(BY_STREAM, PAPER, 'grid')}; "
                            f"7 local filters (3 single-stage, 4 two-stage), 0.30 s of record in 0.096 s "
                            f"of CPU time (0.120 s wall){on}, {SAME}")
    assert grid["alternatives"] == {"every step": {"value": 3.5, "status": "reproduced"}}
    assert grid["quantity"] == f"simulated seconds per CPU second of the seven filters{on}: 3.14"
    assert (reid["id"], reid["value"]) == ("rt.reidentification", 0.0123)
    assert reid["note"] == (f"sparse regression of the two-stage model on 5001 samples (0.5 s): 0.012 s of "
                            "CPU time (0.020 s wall), the best of 3 fits after a warm-up fit, each fit "
                            "computed (none read from the build's identification cache), "
                            f"{SAME}; the ledger's reading compares the re-training alone with the window, "
                            "while the paper's sentence puts data collection, re-training and the update all "
                            "inside the 0.5 s after the change: the data fill the window, so the new model "
                            "is ready 0.012 s after it closes, i.e. 0.512 s after the change; chapter 09's re-identified filters switch "
                            "at the window's end plus the fit's CPU time: "
                            f"{STREAM_WORDS[PAPER]}: 12.3 ms later on average, error after the window "
                            "0.0456 against 0.0401 switched at the window's end; "
                            f"{STREAM_WORDS[EVERY]}: 2 ms later on average, error after the window "
                            "0.03 against 0.029 switched at the window's end")
    assert reid["quantity"] == "CPU time of the sparse regression on the 0.5 s window: 0.0123 s"
    # the paper's sentence read strictly: the model is ready 0.5 + 0.0123 s after the change,
    # past the 0.5 s the paper gives, so that reading flips the verdict
    assert reid["status"] == "reproduced"
    assert reid["alternatives"] == {vd.STRICT_REIDENTIFICATION: {"value": 0.5123, "status": "differs"}}
    assert reid["robustness"].startswith("fragile")
    assert (units["id"], units["value"]) == ("rt.units_per_core", 21)
    assert units["note"] == (f"7 units times the real-time factor 3.142 of their filters{on}, rounded "
                             f"down: the units of the microgrid's mix one core keeps in real time, {SAME}")
    assert units["alternatives"] == {"every step": {"value": 24, "status": "reproduced"}}
    assert units["quantity"] == f"units of the microgrid's mix one core keeps in real time{on}: 21"


def test_the_realtime_records_of_one_stream_only():
    one, grid, reid, units = vd.record_realtime_claims(Recorder("09_methods"), ONE, GRID, REID,
                                                       "Linux-x")
    assert one["note"] == ("212,346 filter steps/s at dt = 1e-4 s (3000 steps in 0.014 s of CPU time, "
                           "0.020 s wall); Linux-x")
    assert grid["note"].startswith("7 local filters") and grid["note"].endswith(f"(0.120 s wall), {SAME}")
    assert reid["note"].endswith("i.e. 0.512 s after the change")
    assert units["note"] == (f"7 units times the real-time factor 3.142 of their filters, rounded down: "
                             f"the units of the microgrid's mix one core keeps in real time, {SAME}")
    for r in (one, grid, units):            # one stream: no other stream to show
        assert r["alternatives"] is None
    assert list(reid["alternatives"]) == [vd.STRICT_REIDENTIFICATION]   # a reading, not a stream
    assert one["quantity"] == "filter steps per second times dt, CPU time: 21.2"
