"""Tests of pvdse_helpers.studies.microgrid (chapter 08's computations) and of its claim
rules, pvdse_helpers.paper.microgrid, at their limits."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import paper
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import microgrid as rules
from pvdse_helpers.streams import STREAM_WORDS, STREAMS
from pvdse_helpers.studies import microgrid as study
from pvdse_helpers.validation import ParameterError


def test_case_horizons_and_the_settling_check():
    assert study.case_horizons(12.0, 4.0, 8.0) == {"failure": 12.0, "sag": 12.0}
    assert study.case_horizons(12.0, 4.0, 8.0, t_after=1.0) == {"failure": 5.0, "sag": 9.0}
    assert study.case_horizons(12.0, 4.0, 11.5, t_after=1.0)["sag"] == 12.0     # at most t_end
    with pytest.raises(ParameterError, match="t_sag"):
        study.case_horizons(12.0, 4.0, 12.0)
    h = {"failure": 5.0, "sag": 9.0}
    study.check_settling(h, {"failure": 4.0, "sag": 8.0}, 0.99)
    with pytest.raises(ParameterError, match="'t_sag'.*settling time"):
        study.check_settling({"failure": 6.0, "sag": 9.0}, {"failure": 4.0, "sag": 8.0}, 1.0)   # ends as it settles


def test_the_chapter_configuration_shortens_the_cases_in_fast_mode():
    from pvdse_helpers.config import configure

    assert configure("08_microgrid", {"fast": True}).t_after == 1.0
    assert configure("08_microgrid", {}).t_after is None
    assert configure("08_microgrid", {"fast": True, "t_after": 0.5}).t_after == 0.5


def _variants(base, every, exact, q):
    idx = pd.MultiIndex.from_tuples([("pmu_interpolated", "identified", "identified \u00d7 1"),
                                     ("every_step", "identified", "identified \u00d7 1"),
                                     ("pmu_interpolated", "exact plant", "identified \u00d7 1"),
                                     ("every_step", "exact plant", "identified \u00d7 1"),
                                     ("pmu_interpolated", "identified", "identified \u00d7 100")],
                                    names=["stream", "model", "Q"])
    return pd.DataFrame({"NEES/n in the transient, median": [base, every, exact, 1.0, q]}, index=idx)


def test_single_changes_by_hand():
    ch = study.single_changes(_variants(1000.0, 1.0, 1000.0, 200.0), "pmu_interpolated")
    assert ch == {f"{STREAM_WORDS['every_step']} instead of {STREAM_WORDS['pmu_interpolated']}": 1000.0,
                  "the exact plant model": 1.0, "Q = identified \u00d7 100": 5.0}
    with pytest.raises(ParameterError, match="variants"):
        study.single_changes(_variants(1, 1, 1, 1), "pmu_causal")
    assert study.deciding_change(ch) == (f"{STREAM_WORDS['every_step']} instead of "
                                         f"{STREAM_WORDS['pmu_interpolated']}", 1000.0)
    assert study.deciding_change({"a": 2.0, "b": 0.25}) == ("b", 0.25)    # a rise counts as much as a fall
    with pytest.raises(ParameterError, match="changes"):
        study.deciding_change({})


def test_timed_stores_the_wall_time():
    t = {}
    with study.timed(t, "a"):
        sum(range(1000))
    assert set(t) == {"a"} and t["a"] >= 0.0


def _err(after_all, after_cur, units=("PV1", "PV2", "PV6")):
    cols = pd.MultiIndex.from_tuples([("", "kind"), ("before", "all states"), ("before", "currents"),
                                      ("after", "all states"), ("after", "currents"),
                                      ("transient", "currents, peak")])
    rows = [["two-stage", 1.0, 1.0, a, c, 0.5] for a, c in zip(after_all, after_cur)]
    return pd.DataFrame(rows, index=pd.Index(list(units), name="unit"), columns=cols)


def test_tracking_rule_at_its_limit():
    assert rules.tracks([2.0, 1.0]) is True
    assert rules.tracks([2.0001]) is False
    assert rules.tracks([np.nan, 1.0]) is False and rules.tracks([]) is False
    r = rules.error_ratios(_err([3.0, 2.0, 1.0], [1, 1, 1]), ["PV2", "PV6"], "all states")
    assert list(r) == [2.0, 1.0]
    with pytest.raises(ParameterError, match="units"):
        rules.error_ratios(_err([1, 1, 1], [1, 1, 1]), ["PV9"], "all states")
    assert rules.consistency_words([1.5, 3]) .startswith("overconfident")
    assert rules.consistency_words([0.5, 0.9]).startswith("conservative")
    assert rules.consistency_words([0.5, 3]).startswith("neither")


def test_microgrid_claims_judged_on_the_stream_with_the_others_as_alternatives():
    rec = Recorder("08_microgrid")
    fail = {st: _err([5.0, 2.0, 1.5], [1, 1, 1]) for st in STREAMS}       # PV1 failed: PV2, PV6 at most 2
    fail["every_step"] = _err([5.0, 2.01, 1.5], [1, 1, 1])                # flips on one stream
    sag = {st: _err([1, 1, 1], [1.0, 1.0, 2.0]) for st in STREAMS}
    out = {r["id"]: r for r in rules.record_microgrid_claims(rec, fail, sag, "pmu_interpolated", "PV1",
                                                             ["PV1", "PV6"], 0.27)}
    f = out["mg.failure_tracking"]
    assert f["value"] is True and f["status"] == "reproduced"
    assert f["samples"] == [2.0, 1.5]
    assert set(f["alternatives"]) == {STREAM_WORDS[s] for s in STREAMS if s != "pmu_interpolated"}
    assert f["robustness"] == f"fragile: flips under {STREAM_WORDS['every_step']}"
    s = out["mg.sag_tracking"]
    assert s["value"] is True and s["robustness"] == "robust" and "PV6 2.00" in s["note"]
    with pytest.raises(ParameterError, match="stream"):
        rules.record_microgrid_claims(rec, {"every_step": fail["every_step"]}, sag, "pmu_interpolated", "PV1",
                                      ["PV1"], 0.27)
    assert paper.microgrid is rules


def test_filter_streams_keeps_the_chapter_stream_and_every_stream_table():
    import microgrid_cases as cases
    from pvdse_helpers import microgrid as mg

    run = cases.grid().simulate(0.4, events=mg.only(mg.Events(t_sag=0.2), "sag"), progress=False)
    filt = mg.LocalFilter(stream="pmu_interpolated")
    out = study.filter_streams(run, cases.local(), filt, 0.2, 0.05, streams=["every_step"], burn=0.05)
    assert list(out.errors) == ["pmu_interpolated", "every_step"]           # the chapter's stream added
    assert list(dict.fromkeys(out.summary.index.get_level_values("stream"))) == ["pmu_interpolated", "every_step"]
    alone = mg.estimate_units(run, cases.local(), filt, progress=False)
    for name, r in out.estimates.items():
        np.testing.assert_allclose(r.x, alone[name].x, rtol=0, atol=1e-9)
    full = study.filter_streams(run, cases.local(), filt, 0.2, 0.05, burn=0.05)
    assert list(full.errors) == list(STREAMS)
    v = study.nees_variants(run, cases.local(), cases.grid(), filt, 0.2, 0.05, streams=["pmu_interpolated", "every_step"],
                            summary=full.summary, burn=0.05)
    base = v.loc[("pmu_interpolated", "identified", "identified \u00d7 1"), "NEES/n after, median"]
    assert base == pytest.approx(full.summary.xs("pmu_interpolated", level="stream")["NEES/n after"].median())
    assert ("pmu_interpolated", "exact plant", "identified \u00d7 1") in v.index
    assert ("pmu_interpolated", "identified", "identified \u00d7 100") in v.index


def test_draw_summary_reads_the_draws_table():
    draws = pd.DataFrame({"draws": [4, 4, 4], "complete": [4, 3, 2], "exact": [4, 2, 2]},
                         index=pd.Index(["PV1", "PV2", "PV3"], name="unit"))
    draws.attrs["all units complete"] = 1
    out = study.draw_summary(draws, first_seed=5)
    assert out == {"n_ident_draws": 4, "ident_first_seed": 5, "ident_last_seed": 8,
                   "n_draws_all_complete": 1, "worst_complete": 2, "n_units_always_complete": 1}
    assert all(type(v) is int for v in out.values())      # glue takes plain numbers
