"""Chapter 08's claim rules (:mod:`pvdse_helpers.paper.microgrid`) on hand-made error
tables: the ratios and the rule at the factor, the consistency words at n, the stream the
verdicts are judged on and its alternatives, and the records' notes and quantities in full."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import microgrid as rules
from pvdse_helpers.streams import STREAM_WORDS
from pvdse_helpers.validation import ParameterError

COLS = pd.MultiIndex.from_tuples([("", "kind"), ("before", "all states"), ("before", "currents"),
                                  ("after", "all states"), ("after", "currents"), ("transient", "currents, peak")])


def _err(rows):
    """An error table from ``{unit: (before all, before currents, after all, after currents, peak)}``."""
    return pd.DataFrame([["two-stage", *v] for v in rows.values()], index=pd.Index(list(rows), name="unit"),
                        columns=COLS)


def test_error_ratios_per_unit_of_either_state_group():
    err = _err({"PV1": (1.0, 2.0, 5.0, 8.0, 0.1), "PV2": (2.0, 4.0, 3.0, 2.0, 0.1)})
    assert rules.error_ratios(err, ["PV2", "PV1"], "all states").to_dict() == {"PV2": 1.5, "PV1": 5.0}
    assert rules.error_ratios(err, ("PV2",), "currents").to_dict() == {"PV2": 0.5}
    with pytest.raises(ParameterError, match="^parameter 'states' must be one of "):
        rules.error_ratios(err, ["PV1"], "voltages")
    with pytest.raises(ParameterError, match=r"^parameter 'units': \['PV9', 'PV7'\] not in the error table$"):
        rules.error_ratios(err, ["PV9", "PV1", "PV7"], "all states")


@pytest.mark.parametrize("ratios,factor,ok", [
    ([2.0, 1.0], 2.0, True), ([2.0001], 2.0, False), ([np.inf], 2.0, False), ([np.nan, 1.0], 2.0, False),
    ([], 2.0, False), ([2.9, 3.0], 3.0, True), ([3.01], 3.0, False), (pd.Series([1, 2]), 2.0, True),
])
def test_tracks_every_ratio_finite_and_at_most_the_factor(ratios, factor, ok):
    assert rules.tracks(ratios, factor) is ok


def test_a_unit_without_a_ratio_does_not_track():
    assert rules.tracks([1.0, None]) is False


def test_tracks_by_default_at_the_tracking_factor():
    assert rules.TRACKING_FACTOR == 2.0
    assert rules.tracks([2.0]) is True and rules.tracks([2.01]) is False


@pytest.mark.parametrize("levels,words", [
    ([1.5, 3], "overconfident (their NEES above n)"), ([1.0, 3], "neither: some NEES above n, some below"),
    ([0.5, 0.9], "conservative (their NEES below n)"), ([0.5, 1.0], "neither: some NEES above n, some below"),
    ([0.5, 3], "neither: some NEES above n, some below"), ([1], "neither: some NEES above n, some below"),
])
def test_consistency_words_at_n(levels, words):
    assert rules.consistency_words(levels) == words


# ------------------------------------------------------------------ the records
UNITS = ("PV1", "PV2", "PV6")


def _fail(pv2, pv6):
    return _err({"PV1": (1.0, 1.0, 50.0, 50.0, 9.0), "PV2": (0.01, 1.0, 0.01 * pv2, 1.0, 0.5),
                 "PV6": (0.02, 1.0, 0.02 * pv6, 1.0, 0.5)})


def _sag(pv1, pv6, peaks=(0.012, 0.5, 0.034)):
    return _err({"PV1": (1.0, 0.1, 1.0, 0.1 * pv1, peaks[0]), "PV2": (1.0, 1.0, 1.0, 7.0, peaks[1]),
                 "PV6": (1.0, 0.2, 1.0, 0.2 * pv6, peaks[2])})


def _records(fail, sag, stream="pmu_interpolated", shown=("PV1", "PV6"), **kw):
    out = rules.record_microgrid_claims(Recorder("08_microgrid"), fail, sag, stream, "PV1", list(shown), 0.27, **kw)
    return {r["id"]: r for r in out}


def test_records_on_the_chapters_stream_alone_in_full():
    out = _records({"pmu_interpolated": _fail(2.0, 1.5)}, {"pmu_interpolated": _sag(1.25, 2.0)})
    f = out["mg.failure_tracking"]
    assert f["value"] is True and f["status"] == "reproduced" and f["samples"] == pytest.approx([2.0, 1.5])
    assert f["alternatives"] is None
    assert f["note"] == ("error after/before the failure of PV1 (all states, mean ‖e‖/‖x‖, from the settling time "
                         "on), on PMU, interpolated (non-causal): PV2 2.00, PV6 1.50 (criterion: every one at most "
                         "2); worst on each other stream: none run; no stream flips the verdict; largest error after "
                         "3.0e-02 (from 0.27 s after it)")
    assert f["quantity"] == ("largest error after/before the failure of PV1 on PMU, interpolated (non-causal): 2.00 "
                             "(PV2); criterion at most 2")
    s = out["mg.sag_tracking"]
    assert s["value"] is True and s["samples"] == pytest.approx([1.25, 2.0])
    assert s["note"] == ("current error after/before the sag (currents, mean ‖e‖/‖x‖, from the settling time on), "
                         "on PMU, interpolated (non-causal): PV1 1.25, PV6 2.00 (criterion: every one at most 2); "
                         "worst on each other stream: none run; no stream flips the verdict; peak per-step error in "
                         "the transient PV1 1.2e-02, PV6 3.4e-02")
    assert s["quantity"] == ("largest current error after/before the sag on PMU, interpolated (non-causal): 2.00 "
                             "(PV6); criterion at most 2")


def test_every_other_stream_judged_alike():
    fail = {"every_step": _fail(2.5, 1.0), "pmu_interpolated": _fail(2.0, 1.5), "pmu_hold": _fail(1.0, 1.75)}
    sag = {"pmu_interpolated": _sag(1.0, 3.0), "pmu_causal": _sag(1.5, 1.0)}
    out = _records(fail, sag)
    f = out["mg.failure_tracking"]
    assert f["alternatives"] == {"every step": {"value": False, "status": "differs"},
                                 "PMU, last sample held": {"value": True, "status": "reproduced"}}
    assert ("(criterion: every one at most 2); worst on each other stream: every step 2.50 (PV2), PMU, last sample "
            "held 1.75 (PV6); the verdict flips under every step; largest error after ") in f["note"]
    s = out["mg.sag_tracking"]
    assert s["value"] is False and s["status"] == "differs"
    assert s["alternatives"] == {"PMU, update at PMU instants": {"value": True, "status": "reproduced"}}
    assert ("worst on each other stream: PMU, update at PMU instants 1.50 (PV1); the verdict flips under PMU, "
            "update at PMU instants; peak per-step error") in s["note"]
    # two streams that flip it
    two = {**fail, "pmu_causal": _fail(3.0, 1.0)}
    assert "; the verdict flips under every step, PMU, update at PMU instants; largest" in \
        _records(two, sag)["mg.failure_tracking"]["note"]
    # judged on another stream, the chapter's tables must hold it
    out = _records(fail, {**sag, "every_step": _sag(1.0, 1.0)}, stream="every_step")
    assert out["mg.failure_tracking"]["value"] is False
    assert out["mg.failure_tracking"]["quantity"].startswith("largest error after/before the failure of PV1 on "
                                                             "every step: 2.50 (PV2)")
    assert set(out["mg.sag_tracking"]["alternatives"]) == {"PMU, interpolated (non-causal)",
                                                           "PMU, update at PMU instants"}


def test_a_diverged_unit_fails_and_the_worst_is_named():
    """A unit whose filter diverged (its ratio NaN) fails the rule and is an infinite
    sample, out of the spread; with every one diverged the first unit stands for the worst."""
    fail = _fail(np.nan, np.nan)
    f = _records({"pmu_interpolated": fail}, {"pmu_interpolated": _sag(1.0, 1.0)})["mg.failure_tracking"]
    assert f["value"] is False and f["status"] == "differs"
    assert f["spread"]["n"] == 0 and f["spread"]["non_finite"] == 2
    assert "on PMU, interpolated (non-causal): PV2 nan, PV6 nan (criterion" in f["note"]
    assert f["quantity"] == ("largest error after/before the failure of PV1 on PMU, interpolated (non-causal): nan "
                             "(PV2); criterion at most 2")
    one = _fail(np.nan, 3.0)
    f = _records({"pmu_interpolated": one}, {"pmu_interpolated": _sag(1.0, 1.0)})["mg.failure_tracking"]
    assert f["value"] is False and f["spread"]["n"] == 1 and f["spread"]["non_finite"] == 1
    assert f["spread"]["max"] == pytest.approx(3.0)
    assert f["quantity"].endswith(": 3.00 (PV6); criterion at most 2")     # the largest number


def test_another_factor_and_its_range():
    out = _records({"pmu_interpolated": _fail(2.5, 1.0)}, {"pmu_interpolated": _sag(2.5, 1.0)}, factor=3.0)
    assert out["mg.failure_tracking"]["value"] is True and out["mg.sag_tracking"]["value"] is True
    assert "(criterion: every one at most 3)" in out["mg.sag_tracking"]["note"]
    assert out["mg.sag_tracking"]["quantity"].endswith("; criterion at most 3")
    with pytest.raises(ParameterError, match="^parameter 'factor' must be "):
        _records({"pmu_interpolated": _fail(1, 1)}, {"pmu_interpolated": _sag(1, 1)}, factor=0.99)
    # any factor from 1 on: at 1.5 the failure's 2 no longer tracks
    out = _records({"pmu_interpolated": _fail(2.0, 1.0)}, {"pmu_interpolated": _sag(1.0, 1.0)}, factor=1.5)
    assert out["mg.failure_tracking"]["value"] is False and out["mg.sag_tracking"]["value"] is True


def test_the_chapters_stream_must_be_in_both_tables():
    with pytest.raises(ParameterError, match=r"^parameter 'failure_tables': no error table of the chapter's "
                                             r"stream 'pmu_interpolated'$"):
        _records({"every_step": _fail(1, 1)}, {"pmu_interpolated": _sag(1, 1)})
    with pytest.raises(ParameterError, match=r"^parameter 'sag_tables': no error table of the chapter's stream "
                                             r"'pmu_interpolated'$"):
        _records({"pmu_interpolated": _fail(1, 1)}, {"every_step": _sag(1, 1)})


def test_claim_refuses_a_stream_without_its_table():
    with pytest.raises(ParameterError, match=r"^parameter 'stream': no error table of the stream 'pmu_hold'$"):
        rules._claim(Recorder("08_microgrid"), "mg.sag_tracking", {"every_step": _sag(1, 1)}, "pmu_hold",
                     ["PV1"], "currents", "x", 2.0)


# ---------------------------------------------------------------- the pages' wording
def _ratios(**by_stream):
    return {st: pd.Series(v) for st, v in by_stream.items()}


def test_tracking_words_on_every_stream_only_when_every_stream_tracks():
    ok = _ratios(pmu_interpolated={"PV1": 1.0, "PV6": 1.1}, every_step={"PV1": 1.2, "PV6": 1.9})
    assert rules.tracking_words(ok, "pmu_interpolated", "the sag") == \
        "keeps its error through the sag on every measurement stream"
    flip = _ratios(pmu_interpolated={"PV1": 1.0, "PV6": 1.1}, every_step={"PV1": 1.2, "PV6": 2.46},
                   pmu_causal={"PV1": 1.1, "PV6": 20.9})
    text = rules.tracking_words(flip, "pmu_interpolated", "the sag", "current error")
    assert text == (f"keeps its current error through the sag on {STREAM_WORDS['pmu_interpolated']}, but not "
                    f"on {STREAM_WORDS['every_step']} and {STREAM_WORDS['pmu_causal']} (PV6's current error "
                    f"after it is 20.9 times its current error before on {STREAM_WORDS['pmu_causal']})")


def test_tracking_words_when_the_chapters_stream_itself_fails():
    r = _ratios(pmu_interpolated={"PV1": 3.0}, every_step={"PV1": float("nan")}, pmu_causal={"PV1": 1.0})
    text = rules.tracking_words(r, "pmu_interpolated", "the failure")
    assert text.startswith(f"does not keep its error through the failure on {STREAM_WORDS['pmu_interpolated']} "
                           f"and {STREAM_WORDS['every_step']} (PV1's filter diverges on {STREAM_WORDS['every_step']})")
    assert text.endswith(f"; it does on {STREAM_WORDS['pmu_causal']}")
    with pytest.raises(ParameterError, match="head"):
        rules.tracking_words(r, "pmu_hold", "the failure")


def test_nees_level_words_name_the_units_beyond_the_factor():
    small = pd.Series({"PV1": 0.12, "PV2": 2.5})
    assert rules.nees_level_words(small) == "stays within a small factor of n (mean NEES / n at most 2.5)"
    big = pd.Series({"PV1": 0.12, "PV5": 0.2, "PV6": 13.6})
    assert rules.nees_level_words(big, pd.Series({"PV1": 0.0, "PV5": 0.0, "PV6": 0.99})) == (
        "stays within a factor 3 of n on 2 of the 3 units but not on PV6 (mean NEES / n 13.6 for PV6, "
        "99 % of its steps above the bound)")


def test_page_words_read_every_stream_of_both_cases():
    idx = pd.MultiIndex.from_product([["pmu_interpolated", "every_step", "pmu_causal"], ["PV1", "PV2"]],
                                     names=["stream", "unit"])
    summary = pd.DataFrame({"NEES/n before": [3.0, 2.5, 0.3, 0.4, 0.2, 0.1],
                            "NEES/n after": [2.0, 4.0, 0.3, 1.5, 0.2, 13.6],
                            "above bound after": [0.4, 0.5, 0.0, 0.1, 0.0, 0.99]}, index=idx)
    ok = _err({"PV1": (1, 1, 1, 1, 0), "PV2": (1, 1, 1.2, 1.2, 0)})
    grows = _err({"PV1": (1, 1, 1, 1, 0), "PV2": (1, 1, 1, 3, 0)})
    words = rules.page_words({"pmu_interpolated": ok, "every_step": ok, "pmu_causal": ok},
                             {"pmu_interpolated": ok, "every_step": grows, "pmu_causal": ok},
                             summary, "pmu_interpolated", "PV1", ["PV2"])
    assert words["failure_words"] == "keeps its error through the unit failure on every measurement stream"
    assert words["sag_words"].endswith(f"but not on {STREAM_WORDS['every_step']} (PV2's current error after it "
                                       f"is 3 times its current error before on {STREAM_WORDS['every_step']})")
    assert words["causal_nees_words"].startswith("stays within a factor 3 of n on 1 of the 2 units but not on PV2")
    assert words["sag_nees_verdict_before"].startswith("overconfident")
    assert words["every_verdict_before"].startswith("conservative")
    assert words["every_verdict_after"].startswith("neither")
