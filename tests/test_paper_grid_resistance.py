"""Chapter 07's claim rules (:mod:`pvdse_helpers.paper.grid_resistance`) on a hand-made
grid-resistance case: the readings beside the paper's values, the per-stream summary and
its verdict at the factor, the stream nearest the paper's ratio, and the ``rg.*`` records'
notes and quantities in full. The paper's values are the ledger's."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import metrics
from pvdse_helpers.paper import Recorder, ledger_index
from pvdse_helpers.paper import grid_resistance as rules
from pvdse_helpers.studies import ERROR_USED, FILTERS, RgCase
from pvdse_helpers.systems import PVParams
from pvdse_helpers.validation import ParameterError

STALE, KNOWN, DD = FILTERS
NAMES = list(metrics.NORMALISED_ERRORS)
LAB = metrics.ERROR_LABELS
LED = ledger_index()
PAPER = (LED["rg.physics_error"]["paper_value"], LED["rg.datadriven_error"]["paper_value"])
WINDOWS = {"before the step": (1.0, 1.4), "collection window": (1.4, 1.6),
           "after re-identification": (1.6, None), "after the step": (1.4, None)}
W = list(WINDOWS)
LG = PVParams().Lg


# ------------------------------------------------------------------ near_paper, _and
@pytest.mark.parametrize("stale,dd,words", [
    (1.0, 1.0, "both"), (0.5, 2.0, "both"), (0.5, 2.01, "stale only"), (0.49, 1.0, "data-driven only"),
    (3.0, 0.1, "neither"),
])
def test_near_paper_within_the_default_factor_at_its_edges(stale, dd, words):
    assert rules.PAPER_SCALE_FACTOR == 2.0
    assert rules.near_paper(stale, dd) == words


def test_near_paper_with_another_factor():
    assert rules.near_paper(2.5, 1 / 3, factor=3.0) == "both"
    assert rules.near_paper(3.5, 1.0, factor=3.0) == "data-driven only"


def test_and_joins_the_last_item_with_and():
    assert rules._and(["a"]) == "a"
    assert rules._and(iter(["a", "b"])) == "a and b"
    assert rules._and(["a", "b", "c"]) == "a, b and c"


# ------------------------------------------------------------------ the hand-made case
def _errors(values):
    """The case's errors: ``values[(filter, window)]`` is ``{definition: error}`` (the
    definitions not given: 1e-3)."""
    rows = [dict(filter=f, window=w, **{nm: values.get((f, w), {}).get(nm, 1e-3) for nm in NAMES})
            for f in FILTERS for w in W]
    return pd.DataFrame(rows).set_index(["filter", "window"])


#: the case's own errors under the used definition, per filter and window
OWN = {STALE: (0.01, 0.05, 0.08, 0.07), KNOWN: (0.01, 0.01, 0.02, 0.015), DD: (0.01, 0.04, 0.015, 0.03)}


def _own(near=True, others=None):
    """The case's errors: the used definition from :data:`OWN`; after the step, two other
    definitions near both of the paper's values and one near the stale value only."""
    v = {(f, w): {ERROR_USED: e} for f, es in OWN.items() for w, e in zip(W, es)}
    others = others if others is not None else (
        {"rmse_over_range": (20.0, 0.2), "mean_abs_over_nominal": (15.0, 0.1),
         "rmse_over_nominal": (30.0, 1.0)} if near else {})
    for nm, (st, dd) in others.items():
        v[(STALE, "after the step")][nm] = st
        v[(DD, "after the step")][nm] = dd
    # after re-identification: the stale filter more than twice the data-driven one under
    # frobenius_ratio, not under rmse_over_range
    v[(STALE, "after re-identification")].update(frobenius_ratio=0.3, rmse_over_range=0.2)
    v[(DD, "after re-identification")].update(frobenius_ratio=0.1, rmse_over_range=0.1)
    return _errors(v)


def _estimates(scale=1.0):
    """Estimates 4e-4 (stale) and 2e-4 (data-driven) off a truth of norm 5: every reading
    of them is far from the paper's values."""
    x = np.tile([3.0, 4.0], (10, 1))
    return x, {STALE: x + [0.0, 4e-4 * scale], KNOWN: x.copy(), DD: x + [0.0, 2e-4 * scale]}


def _case(errors=None, rg_after=(2.0, LG), **kw):
    x, est = _estimates()
    return RgCase(system="single_stage", t=1.0 + np.arange(10) * 0.1, x=x, estimates=est,
                  errors=_own() if errors is None else errors, model_before=None, model_after=None,
                  rg_before=(3.5, LG), rg_after=rg_after, windows=WINDOWS,
                  params=dict(Rg_before=3.5, Rg_after=2.0, t_step=1.4, ident_window=0.2, seed=7), **kw)


# ------------------------------------------------------------------ paper_scale_table
def test_paper_scale_table_sets_each_definition_and_reading_beside_the_paper():
    tab = rules.paper_scale_table(_case())
    assert list(tab.index) == NAMES + list(rules.PAPER_SCALE_READINGS)
    assert tab.loc["rmse_over_range", "stale"] == 20.0 and tab.loc["rmse_over_range", "data-driven"] == 0.2
    assert tab.loc["rmse_over_range", "ratio"] == pytest.approx(100.0)
    assert tab.loc["rmse_over_range", "stale / paper"] == pytest.approx(20.0 / PAPER[0])
    assert tab.loc["rmse_over_range", "data-driven / paper"] == pytest.approx(0.2 / PAPER[1])
    assert (tab["paper stale"] == PAPER[0]).all() and (tab["paper data-driven"] == PAPER[1]).all()
    assert (tab["paper ratio"] == PAPER[0] / PAPER[1]).all()
    assert tab.unit.to_dict() == {**{nm: "1" for nm in NAMES},
                                  **{k: u for k, (_, u) in rules.PAPER_SCALE_READINGS.items()}}
    # the readings are those of the estimates over the window (1.4 s to the end: 6 samples)
    x, est = _estimates()
    for f, col in ((STALE, "stale"), (DD, "data-driven")):
        r = rules.error_readings(x[4:], est[f][4:], 0.1)        # the record's step, 0.1 s
        assert tab.loc[list(r), col].tolist() == pytest.approx(list(r.values()))
    assert tab.loc["integral of ||e||", "stale"] == pytest.approx(6 * 4e-4 * 0.1)
    assert tab.near_both.tolist() == [nm in ("rmse_over_range", "mean_abs_over_nominal") for nm in tab.index]


def test_paper_scale_table_near_both_at_the_factors_edges():
    # exactly a quarter and four times the paper's values (exact in floating point): near at a factor 4
    exact = {"rmse_over_range": (PAPER[0] / 4, PAPER[1] * 4), "frobenius_ratio": (PAPER[0] * 4, PAPER[1] / 4)}
    tab = rules.paper_scale_table(_case(_own(others=exact)), factor=4.0)
    assert tab.loc["rmse_over_range", "stale / paper"] == 0.25 and tab.loc["rmse_over_range", "data-driven / paper"] == 4
    assert tab.loc["rmse_over_range", "near_both"] and tab.loc["frobenius_ratio", "near_both"]
    edge = {"rmse_over_range": (PAPER[0] * 3.0, PAPER[1] / 3.0), "frobenius_ratio": (PAPER[0] * 3.0, PAPER[1] / 3.5)}
    tab = rules.paper_scale_table(_case(_own(others=edge)), factor=3.0)
    assert tab.loc["rmse_over_range", "near_both"] and not tab.loc["frobenius_ratio", "near_both"]
    tab = rules.paper_scale_table(_case(_own(others={"rmse_over_range": (PAPER[0] / 3.5, PAPER[1])})), factor=3.0)
    assert not tab.loc["rmse_over_range", "near_both"]
    # the default factor is PAPER_SCALE_FACTOR (2)
    tab = rules.paper_scale_table(_case(_own(others={"rmse_over_range": (PAPER[0] * 2.5, PAPER[1])})))
    assert not tab.loc["rmse_over_range", "near_both"]
    with pytest.raises(ParameterError, match="^parameter 'factor' must be "):
        rules.paper_scale_table(_case(), factor=0.9)
    # any factor from 1 on
    assert not rules.paper_scale_table(_case(), factor=1.0).near_both.any()
    assert rules.paper_scale_table(_case(), factor=1.4).near_both.sum() == 1          # RMSE/range alone


def test_paper_scale_table_of_another_window():
    tab = rules.paper_scale_table(_case(), window="after re-identification")
    assert tab.loc["frobenius_ratio", "stale"] == 0.3 and tab.loc["frobenius_ratio", "data-driven"] == 0.1
    assert tab.loc["integral of ||e||", "stale"] == pytest.approx(4 * 4e-4 * 0.1)     # from 1.6 s: 4 samples
    # a window with an end: 1.4 s to 1.6 s, 2 samples
    tab = rules.paper_scale_table(_case(), window="collection window")
    assert tab.loc["integral of ||e||", "stale"] == pytest.approx(2 * 4e-4 * 0.1)
    with pytest.raises(ParameterError, match="^parameter 'window' must be one of "):
        rules.paper_scale_table(_case(), window="later")


def test_paper_scale_table_of_another_stream_the_case_ran():
    x, est = _estimates(scale=10.0)
    errs = _own(others={"rmse_over_range": (1.0, 2.0)})
    stream_errors = pd.concat({"every_step": errs, "pmu_interpolated": _own()}, names=["stream"])
    case = _case(stream_estimates={"every_step": est, "pmu_interpolated": _estimates()[1]},
                 stream_errors=stream_errors)
    tab = rules.paper_scale_table(case, stream="every_step")
    assert tab.loc["rmse_over_range", "stale"] == 1.0 and tab.loc["rmse_over_range", "data-driven"] == 2.0
    assert tab.loc["integral of ||e||", "stale"] == pytest.approx(6 * 4e-3 * 0.1)
    # the case's own stream reads its own errors and estimates
    own = rules.paper_scale_table(case, stream="pmu_interpolated")
    assert own.loc["rmse_over_range", "stale"] == 20.0
    assert own.loc["integral of ||e||", "stale"] == pytest.approx(6 * 4e-4 * 0.1)
    with pytest.raises(ParameterError, match=r"^parameter 'stream': the case ran no filters on 'pmu_hold'$"):
        rules.paper_scale_table(case, stream="pmu_hold")
    with pytest.raises(ParameterError, match="no filters on 'every_step'"):
        rules.paper_scale_table(_case(), stream="every_step")
    with pytest.raises(ParameterError, match="no filters on 'every_step'"):
        rules.paper_scale_table(_case(stream_estimates={}), stream="every_step")


def test_error_readings_name_dt():
    x = np.ones((3, 2))
    with pytest.raises(ParameterError, match="^parameter 'dt' must be "):
        rules.error_readings(x, x, 0.0)


def test_words_of_a_stream_without_words_is_its_name():
    assert rules._words("every_step") == "every step" and rules._words("custom") == "custom"


# ------------------------------------------------------------------ the per-stream summary
def _seeds(values):
    """A stream_seed_errors frame: ``values[(seed, stream)][filter]`` is its errors in the
    four windows."""
    rows = [{"seed": seed, "stream": stream, "filter": f, **dict(zip(W, es))}
            for (seed, stream), by_filter in values.items() for f, es in by_filter.items()]
    return pd.DataFrame(rows).set_index(["seed", "stream", "filter"])


def _trio(stale, known, dd):
    return {STALE: stale, KNOWN: known, DD: dd}


#: the paper's stream: stale 5 after re-identification against 1.5 (seeds 4/1 and 6/2)
HEAD = {(0, "pmu_interpolated"): _trio((1, 1, 4, 3), (1, 1, 1, 1), (1, 1, 1, 1.5)),
        (1, "pmu_interpolated"): _trio((1, 1, 6, 5), (1, 1, 1.5, 1), (1, 1, 2, 2.5))}
#: every step: stale exactly twice the data-driven: does not lose track
EVERY = {(s, "every_step"): _trio((1, 1, 2, 2), (1, 1, 1, 1), (1, 1, 1, 1)) for s in (0, 1)}
#: the last sample held: loses track; its data-driven filter 2.5 times its error before the step
HOLD = {(s, "pmu_hold"): _trio((1, 1, 30, 20), (1, 1, 1, 1), (0.4, 1, 1, 2)) for s in (0, 1)}


def test_rg_stream_summary_by_hand():
    s = rules.rg_stream_summary(_case(), _seeds({**EVERY, **HEAD, **HOLD}))
    assert list(s.index) == ["every_step", "pmu_interpolated", "pmu_hold"]
    h = s.loc["pmu_interpolated"]
    assert h["seeds"] == 2
    assert h[f"{STALE} | after re-identification"] == 5.0 and h[f"{STALE} | after the step"] == 4.0
    assert h[f"{KNOWN} | after re-identification"] == 1.25 and h[f"{KNOWN} | after the step"] == 1.0
    assert h[f"{DD} | after re-identification"] == 1.5 and h[f"{DD} | after the step"] == 2.0
    assert h["stale / data-driven, after re-identification"] == 3.5
    assert h["stale / data-driven, after re-identification (std)"] == pytest.approx(np.sqrt(0.5))
    assert h["stale / data-driven, after the step"] == 2.0
    assert h["stale / data-driven, after the step (std)"] == 0.0
    assert h["data-driven after re-identification / before the step"] == 1.5
    assert h["data-driven / Rg known, after re-identification"] == pytest.approx((1 + 2 / 1.5) / 2)
    assert h["contrast"] == pytest.approx(5.0 / 1.5) and h["loses track"]
    assert not s.loc["every_step", "loses track"] and s.loc["pmu_hold", "loses track"]
    # by default more than twice: 2.5 times loses track
    half = {(0, "pmu_hold"): _trio((1, 1, 2.5, 1), (1, 1, 1, 1), (1, 1, 1, 1))}
    assert rules.rg_stream_summary(_case(), _seeds(half)).loc["pmu_hold", "loses track"]
    # the factor is the rule's: at 4 the paper's stream no longer loses track
    assert not rules.rg_stream_summary(_case(), _seeds(HEAD), factor=4.0).loc["pmu_interpolated", "loses track"]
    # one seed: no spread
    one = rules.rg_stream_summary(_case(), _seeds({(0, "pmu_interpolated"): HEAD[(0, "pmu_interpolated")]}))
    assert one.loc["pmu_interpolated", "seeds"] == 1
    assert np.isnan(one.loc["pmu_interpolated", "stale / data-driven, after re-identification (std)"])


def test_rg_stream_summary_of_the_case_alone_reads_its_error():
    s = rules.rg_stream_summary(_case())
    assert list(s.index) == ["pmu_interpolated"] and s.loc["pmu_interpolated", "seeds"] == 1
    assert s.loc["pmu_interpolated", f"{STALE} | after re-identification"] == 0.08
    assert s.loc["pmu_interpolated", "contrast"] == pytest.approx(0.08 / 0.015)
    other = rules.rg_stream_summary(_case(), error="frobenius_ratio")
    assert other.loc["pmu_interpolated", "contrast"] == pytest.approx(3.0)
    s = rules.rg_stream_summary(_case(stream="every_step"))
    assert list(s.index) == ["every_step"]


def test_nearest_stream_by_the_ratios_logarithm():
    assert rules._nearest_stream({"a": 50.0, "b": 400.0}, 100.0) == ("a", True)     # 1/2 is nearer than 4
    assert rules._nearest_stream({"a": 50.0, "b": 190.0}, 100.0) == ("b", True)     # 1.9 is nearer than 1/2
    assert rules._nearest_stream({"a": 40.0, "b": 260.0}, 100.0) == ("a", False)    # 0.4 beats 2.6, outside
    assert rules._nearest_stream({"a": 200.0}, 100.0) == ("a", True)
    assert rules._nearest_stream({"a": 49.0}, 100.0) == ("a", False)


# ------------------------------------------------------------------ the records
def _records(case=None, seeds=None, **kw):
    return {r["id"]: r for r in rules.record_rg_claims(Recorder("07_parameter_change"), case or _case(),
                                                       seed_errors=seeds, **kw)}


def _all_defs(f):
    e = _own()
    return ", ".join(f"{LAB[nm]} {e.loc[(f, 'after the step'), nm]:.3g}" for nm in NAMES)


PR = f"{PAPER[0] / PAPER[1]:.3g}"
WHY = ("the paper does not define its normalised error; of 12 readings over [t_step, t_end] (the named "
       "definitions, percentages, un-normalised sums and integrals) on PMU, interpolated (non-causal) only "
       "RMSE/range and mean|e|/mean|x| land within a factor 2 of both of the paper's values; only one of the "
       "two filters' values (stale, data-driven) lands near the paper's under RMSE/mean|x| (30, 1); ")


def test_the_records_of_the_scenario():
    out = _records()
    assert out["rg.step"]["value"] == [3.5, 2.0, 1.4] and out["rg.step"]["status"] == "differs"
    assert out["rg.window"]["value"] == [1.4, pytest.approx(1.6)] and out["rg.window"]["status"] == "differs"


def test_the_records_on_three_streams_in_full():
    out = _records(seeds=_seeds({**EVERY, **HEAD, **HOLD}))
    ratios = (f"the ratio stale / data-driven after the step under mean ‖e‖/‖x‖, mean over 2 seeds, is every step: "
              f"2; PMU, interpolated (non-causal): 2; PMU, last sample held: 10; no stream gives the paper's ratio "
              f"{PR} after the step within a factor 2; the nearest is PMU, last sample held (10); no stream gives "
              f"the paper's ratio {PR} after re-identification within a factor 2; the nearest is PMU, last sample "
              f"held (30); ")
    ph = out["rg.physics_error"]
    assert ph["value"] == 4.0 and ph["status"] == "differs" and ph["samples"] == [3.0, 5.0]
    assert ph["note"].startswith(WHY + ratios + (
        "mean ‖e‖/‖x‖ of the stale physics filter over [t_step, t_end] on the single-stage system, mean over 2 "
        "seeds on PMU, interpolated (non-causal); other streams: every step 2, PMU, last sample held 20, "
        + ", ".join(f"{LAB[nm]} {_own().loc[(STALE, 'after the step'), nm]:.3g}" for nm in NAMES[1:])
        + f"; all definitions (seed 7): {_all_defs(STALE)}"))
    assert {k: a["value"] for k, a in ph["alternatives"].items()} == {
        "every step": 2.0, "PMU, last sample held": 20.0,
        **{LAB[nm]: _own().loc[(STALE, "after the step"), nm] for nm in NAMES[1:]}}
    assert ph["quantity"] == "mean ‖e‖/‖x‖ of the stale physics filter after the step, mean over 2 seeds: 4"
    dd = out["rg.datadriven_error"]
    assert dd["value"] == 2.0 and dd["samples"] == [1.5, 2.5]
    assert dd["note"].startswith(WHY + ratios + "mean ‖e‖/‖x‖ of the re-identified data-driven filter over "
                                 "[t_step, t_end] on the single-stage system, mean over 2 seeds on PMU, "
                                 "interpolated (non-causal); other streams: every step 1, PMU, last sample held 2, ")
    assert f"; all definitions (seed 7): {_all_defs(DD)}" in dd["note"]
    assert dd["quantity"] == ("mean ‖e‖/‖x‖ of the re-identified data-driven filter after the step, mean over 2 "
                              "seeds: 2")
    tr = out["rg.physics_fails_to_track"]
    assert tr["value"] is True and tr["status"] == "reproduced" and tr["samples"] == [4.0, 3.0]
    assert tr["alternatives"] == {
        "every step": {"value": False, "status": "differs"},
        "PMU, last sample held": {"value": True, "status": "reproduced"},
        # the case's own errors: 0.3 > 2 x 0.1 under ‖E‖F/‖X‖F, 0.2 = 2 x 0.1 under RMSE/range
        LAB["frobenius_ratio"]: {"value": True, "status": "reproduced"},
        LAB["rmse_over_range"]: {"value": False, "status": "differs"},
        LAB["rmse_over_nominal"]: {"value": False, "status": "differs"},
        LAB["mean_abs_over_nominal"]: {"value": False, "status": "differs"}}
    assert tr["note"] == (
        "after re-identification, mean over 2 seeds, on PMU, interpolated (non-causal): stale physics 5, "
        "data-driven 1.5, Rg known 1.25 (mean ‖e‖/‖x‖; criterion: stale more than 2 times the data-driven); the "
        "ratio on every stream: every step 2, PMU, interpolated (non-causal) 3.33, PMU, last sample held 30; the "
        "verdict flips under every step; the measured cause: on PMU, interpolated (non-causal) the filter told "
        "of the new Rg, which has no model error, already errs 1.25, 0.625 times the stale filter's error with a "
        "measurement at every step (2): the stream's own error hides the stale Rg; no stream gives the paper's "
        f"ratio {PR} after re-identification within a factor 2; the nearest is PMU, last sample held (30)")
    assert tr["quantity"] == ("stale / data-driven error after re-identification, mean over 2 seeds, on PMU, "
                              "interpolated (non-causal): 3.33 (criterion: more than 2)")   # 5 / 1.5: the means' ratio
    ok = out["rg.datadriven_tracks"]
    assert ok["value"] is True and ok["status"] == "reproduced" and ok["samples"] == [1.0, 2.0]
    assert ok["alternatives"] == {"every step": {"value": True, "status": "reproduced"},
                                  "PMU, last sample held": {"value": False, "status": "differs"}}
    assert ok["note"] == (
        "data-driven mean ‖e‖/‖x‖ after re-identification over before the step, mean over 2 seeds: every step 1, "
        "PMU, interpolated (non-causal) 1.5, PMU, last sample held 2.5 (criterion: at most 2; on PMU, "
        "interpolated (non-causal), seed 7: 0.01 before, 1.5 after); re-identified from the measured states (the "
        "same on every stream) Rg = 2 Ω (off by 0 %), Lg = 26.2 mH (off by 0 %)")
    assert ok["quantity"] == ("data-driven error after re-identification over before the step, mean over 2 seeds, "
                              "on PMU, interpolated (non-causal): 1.5; Rg off by 0 %, Lg by 0 %")


def test_the_model_tolerance_at_its_edge():
    # Rg re-identified 25 % off, the data-driven filter twice its error before the step
    seeds = _seeds({(0, "pmu_interpolated"): _trio((1, 1, 4, 3), (1, 1, 1, 1), (1, 1, 2, 1))})
    off = _case(rg_after=(2.5, LG))
    assert _records(off, seeds, rg_tol=0.25)["rg.datadriven_tracks"]["value"] is True
    assert _records(off, seeds, rg_tol=0.2499)["rg.datadriven_tracks"]["value"] is False
    r = _records(off, seeds)["rg.datadriven_tracks"]                               # 5 % by default
    assert r["value"] is False and r["quantity"].endswith("; Rg off by 25 %, Lg by 0 %")
    assert "Rg = 2.5 Ω (off by 25 %)" in r["note"]
    # Lg twice the plant's: off by 100 %
    case = _case(rg_after=(2.0, 2 * LG))
    assert _records(case, seeds, rg_tol=1.0)["rg.datadriven_tracks"]["value"] is True
    r = _records(case, seeds, rg_tol=0.9999)["rg.datadriven_tracks"]
    assert r["value"] is False and r["quantity"].endswith("; Rg off by 0 %, Lg by 100 %")
    assert f"Rg = 2 Ω (off by 0 %), Lg = {2e3 * LG:.3g} mH (off by 100 %) (" in r["note"]
    # the back ratio exactly at the factor tracks, above it does not
    at = _seeds({(0, "pmu_interpolated"): _trio((1, 1, 4, 3), (1, 1, 1, 1), (1, 1, 3, 1))})
    assert _records(case, at, rg_tol=1.0, factor=3.0)["rg.datadriven_tracks"]["value"] is True
    assert _records(case, at, rg_tol=1.0, factor=2.99)["rg.datadriven_tracks"]["value"] is False


def test_the_case_alone_its_words_and_another_error():
    """Without seed errors the verdicts read the case's own seed and stream: one seed, no
    other stream, no cause measured."""
    out = _records()
    ph = out["rg.physics_error"]
    assert ph["value"] == 0.07 and ph["samples"] == [0.07]
    assert {k: a["value"] for k, a in ph["alternatives"].items()} == {
        LAB[nm]: _own().loc[(STALE, "after the step"), nm] for nm in NAMES[1:]}
    # 20 is within the ledger's 10 % of the paper's value
    assert ph["alternatives"][LAB["rmse_over_range"]]["status"] == "reproduced"
    assert "mean over 1 seed on PMU, interpolated (non-causal); other streams: ‖E‖F/‖X‖F 0.001, RMSE/range 20, " \
           in ph["note"]
    assert ph["quantity"] == "mean ‖e‖/‖x‖ of the stale physics filter after the step, mean over 1 seed: 0.07"
    tr = out["rg.physics_fails_to_track"]
    assert tr["value"] is True
    assert ("the ratio on every stream: PMU, interpolated (non-causal) 5.33; no stream flips the verdict; no "
            "stream gives the paper's ratio") in tr["note"]
    # another error: the stale filter is 3 times the data-driven one under ‖E‖F/‖X‖F
    other = _records(error="frobenius_ratio")
    assert other["rg.physics_fails_to_track"]["quantity"].endswith(": 3 (criterion: more than 2)")
    assert LAB[ERROR_USED] in other["rg.physics_fails_to_track"]["alternatives"]
    assert other["rg.physics_error"]["note"].startswith(WHY + "the ratio stale / data-driven after the step under "
                                                        "‖E‖F/‖X‖F, mean over 1 seed, is PMU, interpolated")


def test_the_readings_none_near_and_the_paper_ratio_met():
    case = _case(_own(near=False))
    hold = {(s, "pmu_hold"): _trio((1, 1, 100, 100), (1, 1, 1, 1), (1, 1, 1, 1)) for s in (0, 1)}
    ph = _records(case, _seeds({**HEAD, **hold}))["rg.physics_error"]
    assert ph["note"].startswith(
        "the paper does not define its normalised error; of 12 readings over [t_step, t_end] (the named "
        "definitions, percentages, un-normalised sums and integrals) on PMU, interpolated (non-causal) none "
        "lands within a factor 2 of both of the paper's values; the ratio stale / data-driven after the step "
        "under mean ‖e‖/‖x‖, mean over 2 seeds, is PMU, interpolated (non-causal): 2; PMU, last sample held: "
        f"100; the paper's ratio {PR} is consistent with the PMU, last sample held stream after the step "
        f"(within a factor 2: 100); the paper's ratio {PR} is consistent with the PMU, last sample held stream "
        "after re-identification (within a factor 2: 100); ")


def test_the_cause_only_beside_an_every_step_stream():
    """Judged on every step itself, or without it, the note measures no cause; another
    stream judged beside every step does."""
    assert "the measured cause" not in _records(seeds=_seeds({**HEAD, **HOLD}))["rg.physics_fails_to_track"]["note"]
    every_case = _case(stream="every_step")
    tr = _records(every_case, _seeds({**EVERY, **HEAD}))["rg.physics_fails_to_track"]
    assert tr["value"] is False and "the measured cause" not in tr["note"]
    assert "; the verdict flips under PMU, interpolated (non-causal); no stream gives" in tr["note"]
    hold_case = _case(stream="pmu_hold")
    tr = _records(hold_case, _seeds({**EVERY, **HOLD}))["rg.physics_fails_to_track"]
    assert ("; the measured cause: on PMU, last sample held the filter told of the new Rg, which has no model "
            "error, already errs 1, 0.5 times the stale filter's error with a measurement at every step (2)") in tr["note"]


def test_seed_errors_without_the_cases_stream_are_refused():
    with pytest.raises(ParameterError, match=r"^parameter 'seed_errors' holds no errors on the case's stream "
                                             r"'pmu_interpolated'$"):
        _records(seeds=_seeds(EVERY))


def test_the_factor_of_the_records():
    """``factor`` is the verdicts' (the paper's stream: 5 against 1.5, 3.3 times) and the
    notes'; the paper's stream then no longer loses track, and the held samples' 30 still do."""
    out = _records(seeds=_seeds({**EVERY, **HEAD, **HOLD}), factor=4.0)
    tr = out["rg.physics_fails_to_track"]
    assert tr["value"] is False and tr["alternatives"]["PMU, last sample held"]["value"] is True
    assert "(mean ‖e‖/‖x‖; criterion: stale more than 4 times the data-driven)" in tr["note"]
    assert "; the verdict flips under PMU, last sample held; the measured cause" in tr["note"]
    assert tr["quantity"].endswith(": 3.33 (criterion: more than 4)")
    # the held samples' data-driven filter, 2.5 times its error before the step, tracks at 4
    ok = out["rg.datadriven_tracks"]
    assert ok["alternatives"]["PMU, last sample held"]["value"] is True
    assert "(criterion: at most 4; on PMU" in ok["note"]


def test_the_verdict_flipped_by_two_streams():
    causal = {(s, "pmu_causal"): _trio((1, 1, 2, 2), (1, 1, 1, 1), (1, 1, 1, 1)) for s in (0, 1)}
    tr = _records(seeds=_seeds({**HEAD, **EVERY, **causal}))["rg.physics_fails_to_track"]
    assert "; the verdict flips under every step, PMU, update at PMU instants; the measured cause" in tr["note"]


def test_one_filter_near_the_paper_at_the_edges_of_the_factor():
    """A definition whose one value lies exactly at half or twice the paper's (the other
    far from it) counts as one filter's value near the paper's."""
    edges = {"frobenius_ratio": (PAPER[0] / 2, 1e-3), "rmse_over_range": (PAPER[0] * 2, 1e-3),
             "rmse_over_nominal": (1e-3, PAPER[1] / 2), "mean_abs_over_nominal": (1e-3, PAPER[1] * 2)}
    ph = _records(_case(_own(others=edges)))["rg.physics_error"]
    assert (f"on PMU, interpolated (non-causal) none lands within a factor 2 of both of the paper's values; only "
            f"one of the two filters' values (stale, data-driven) lands near the paper's under ‖E‖F/‖X‖F "
            f"({PAPER[0] / 2:.3g}, 0.001), RMSE/range ({PAPER[0] * 2:.3g}, 0.001), RMSE/mean|x| (0.001, "
            f"{PAPER[1] / 2:.3g}) and mean|e|/mean|x| (0.001, {PAPER[1] * 2:.3g}); the ratio ") in ph["note"]
