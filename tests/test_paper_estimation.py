"""Chapter 04's claim rules (:mod:`pvdse_helpers.paper.estimation`) on hand-made tables:
the evidence of ``ukf.tracks_single_stage`` and its words, the stream the verdict is
judged on and its alternatives, and the records of ``sim.*`` and ``ukf.*`` in full."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import estimate as est
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import estimation as rules
from pvdse_helpers.systems import PVParams, get_system

PAPER = ("pmu_interpolated", "sensor")
EVERY = ("every_step", "sensor")
HOLD = ("pmu_hold", "sensor+stream")


def _tables(variant, worst, states=None, inside=0.95, mean_nees=7.5, seeds=None):
    """One variant's stream rows (a seed each) and its consistency row."""
    states = states or ["I1q"] * len(worst)
    seeds = seeds if seeds is not None else list(range(len(worst)))
    streams = pd.DataFrame([{"system": "single_stage", "filter": "data-driven", "seed": k,
                             "stream": variant[0], "R_model": variant[1], "worst rmse / range": w,
                             "worst state": s} for k, w, s in zip(seeds, worst, states)])
    row = {"system": "single_stage", "filter": "data-driven", "stream": variant[0], "R_model": variant[1]}
    if inside is not None:
        row["NEES inside 95 % bounds"] = inside
    if mean_nees is not None:
        row["mean NEES"] = mean_nees
    return streams, pd.DataFrame([row])


def _joined(*pairs):
    return (pd.concat([p[0] for p in pairs], ignore_index=True),
            pd.concat([p[1] for p in pairs], ignore_index=True))


def test_tracking_evidence_reads_only_its_variant_system_and_filter():
    own = _tables(PAPER, [0.02, 0.04], ["I1q", "Vdc"], inside=0.95, mean_nees=7.5)
    # the same variant for the physics filter and the two-stage plant, another variant:
    # none of them enters the evidence
    phys = _tables(PAPER, [0.9], inside=0.1, mean_nees=99.0)
    phys[0]["filter"] = phys[1]["filter"] = "physics"
    two = _tables(PAPER, [0.8], inside=0.2, mean_nees=98.0)
    two[0]["system"] = two[1]["system"] = "two_stage"
    other = _tables(EVERY, [0.7], inside=0.3, mean_nees=97.0)
    ev = rules.tracking_evidence(*_joined(phys, own, two, other), PAPER)
    assert ev["samples"] == [0.02, 0.04] and ev["seeds"] == [0, 1]
    assert ev["mean"] == pytest.approx(0.03)
    assert ev["std"] == pytest.approx(0.01 * np.sqrt(2))        # the seeds' sample deviation
    assert ev["largest"] == 0.04 and ev["largest state"] == "Vdc"
    assert ev["nees_inside"] == 0.95 and ev["mean_nees"] == 7.5
    assert ev["close"] is True and ev["consistent"] is True and ev["tracks"] is True


def test_tracking_evidence_of_one_seed_has_no_spread():
    ev = rules.tracking_evidence(*_tables(PAPER, [0.03], ["Vod"]), PAPER)
    assert ev["std"] == 0.0 and ev["mean"] == 0.03 and ev["largest state"] == "Vod"


def test_tracking_evidence_without_the_nees_columns_is_not_consistent():
    ev = rules.tracking_evidence(*_tables(PAPER, [0.01, 0.02], inside=None, mean_nees=None), PAPER)
    assert np.isnan(ev["nees_inside"]) and np.isnan(ev["mean_nees"])
    assert ev["close"] is True and ev["consistent"] is False and ev["tracks"] is False
    # the mean NEES alone missing leaves the fraction's verdict
    ev = rules.tracking_evidence(*_tables(PAPER, [0.01], inside=0.9, mean_nees=None), PAPER)
    assert np.isnan(ev["mean_nees"]) and ev["nees_inside"] == 0.9 and ev["tracks"] is True


def test_tracking_evidence_names_the_table_without_the_variant():
    streams, cons = _tables(PAPER, [0.01])
    with pytest.raises(ValueError, match=r"^the consistency table has no runs of single_stage, "
                                         r"data-driven on \('pmu_interpolated', 'sensor'\)$"):
        rules.tracking_evidence(streams, cons[cons.stream != "pmu_interpolated"], PAPER)
    with pytest.raises(ValueError, match=r"^the stream table has no runs of single_stage, physics on "):
        rules.tracking_evidence(streams, cons, PAPER, label="physics")


def test_evidence_text_in_both_verdicts():
    good = rules.tracking_evidence(*_tables(PAPER, [0.02, 0.04], ["I1q", "Vdc"], 0.95, 7.5), PAPER)
    assert rules._evidence_text(good) == (
        "worst state's RMSE/range 0.03 over the seeds (std 0.014, largest 0.04 on Vdc; below 5 %), "
        "NEES inside its bounds at 95 % of the steps (mean NEES 7.5; at least 90 %)")
    bad = rules.tracking_evidence(*_tables(PAPER, [0.05, 0.07], ["Vod", "Vod"], 0.25, 31.0), PAPER)
    assert rules._evidence_text(bad) == (
        "worst state's RMSE/range 0.06 over the seeds (std 0.014, largest 0.07 on Vod; not below 5 %), "
        "NEES inside its bounds at 25 % of the steps (mean NEES 31; below 90 %)")


def test_tracking_words_give_each_part_the_verdict_and_the_flips():
    good = rules.tracking_evidence(*_tables(PAPER, [0.02, 0.04], ["I1q", "Vdc"], 0.95, 7.5), PAPER)
    assert rules.tracking_words(good) == (
        "keeps the worst single-stage state's RMSE at 3 % of its range (below the criterion's 5 %) and its "
        "NEES is inside its 95 % bounds at 95 % of the steps (at least the criterion's 90 %), so it meets "
        "the book's tracking criterion")
    close_only = rules.tracking_evidence(*_tables(PAPER, [0.02, 0.04], ["I1q", "Vdc"], 0.25, 31.0), PAPER)
    text = rules.tracking_words(close_only, {"every step": {"value": True, "status": "reproduced"},
                                             "PMU, last sample held": {"value": False, "status": "differs"}})
    assert text == (
        "keeps the worst single-stage state's RMSE at 3 % of its range (below the criterion's 5 %) and its "
        "NEES is inside its 95 % bounds at 25 % of the steps (below the criterion's 90 %), so it does not "
        "meet the book's tracking criterion (it does with \u201cevery step\u201d)")
    assert rules.tracking_words(good, {"every step": False}).endswith("(it does not with \u201cevery step\u201d)")


@pytest.mark.parametrize("stream,period", [("pmu_interpolated", 0.01), ("pmu_interpolated", 0.02)])
def test_pmu_period_on_the_paper_stream_is_judged_by_the_ledger(stream, period):
    r = rules.record_pmu_period(Recorder("04_ukf"), SimpleNamespace(stream=stream, pmu_period=period))
    assert r["value"] == period
    assert r["status"] == ("reproduced" if period == 0.01 else "differs")
    assert r["note"].startswith(
        "the headline runs take PMU samples interpolated to dt, as the paper (non-causal: "
        f"{1e3 * period:g} ms of look-ahead); every other stream is compared in the chapter's stream table")


def test_pmu_period_on_another_stream_differs_whatever_the_period():
    r = rules.record_pmu_period(Recorder("04_ukf"), SimpleNamespace(stream="pmu_hold", pmu_period=0.01))
    assert r["value"] == 0.01 and r["status"] == "differs"
    assert r["note"] == ("this run's headline filters take the stream 'PMU, last sample held', not the "
                         "paper's interpolated PMU samples; the chapter's stream table shows both")


MODEL = get_system("single_stage").true_model(PVParams())


def _truths():
    """A record away from equilibrium (the model's derivative is far from zero on it)."""
    rng = np.random.default_rng(4)
    x = np.array([10.0, 2.0, 9.0, 1.0, 300.0, 20.0, 700.0]) * (1 + 0.3 * rng.standard_normal((120, 7)))
    u = np.array([310.0, 15.0, 311.0, 0.0, 2 * np.pi * 60, 20.0]) * (1 + 0.1 * rng.standard_normal((120, 6)))
    return {"single_stage": SimpleNamespace(x=x, u=u)}


VARIANTS = pd.DataFrame([{"system": "single_stage", "filter": "data-driven",
                          "max |x_julier - x_paper| / range": 0.0099,
                          "mean NEES (julier)": 10.0, "mean NEES (paper)": 12.25, "other column": 1.0}])


def _claims(cfg, streams, cons, kappa=0.5):
    settings = est.UKFSettings(dt=1e-4, R=1e-2, Q=1e-4, kappa=kappa)
    recs = rules.record_estimation_claims(Recorder("04_ukf"), cfg, {"single_stage": SimpleNamespace(model=MODEL)},
                                          _truths(), {}, cons, settings, 10, streams, VARIANTS)
    return {r["id"]: r for r in recs}


def _cfg(**kw):
    return SimpleNamespace(**{**dict(dt=1e-4, R_var=1e-2, pmu_period=0.01, stream="pmu_interpolated",
                                     burn_in=0.01, variant="julier"), **kw})


def _three_variants():
    """The paper's variant second in the tables (the verdict is judged on it wherever it is)."""
    return _joined(_tables(EVERY, [0.01, 0.01], ["Iod", "Iod"], 0.97, 7.0),
                   _tables(PAPER, [0.02, 0.05, 0.01], ["I1q", "Vdc", "Vod"], 0.95, 7.5, seeds=[3, 4, 5]),
                   _tables(HOLD, [0.08, 0.06], ["Vod", "Voq"], 0.5, 20.0))


EVERY_TEXT = ("every step; R of the sensor: tracks (worst state's RMSE/range 0.01 over the seeds (std 0, "
              "largest 0.01 on Iod; below 5 %), NEES inside its bounds at 97 % of the steps (mean NEES 7; "
              "at least 90 %))")
HOLD_TEXT = ("PMU, last sample held; R of the sensor and the stream's error: does not track (worst state's "
             "RMSE/range 0.07 over the seeds (std 0.014, largest 0.08 on Vod; not below 5 %), NEES inside "
             "its bounds at 50 % of the steps (mean NEES 20; below 90 %))")


def test_records_of_the_settings_in_full():
    out = _claims(_cfg(), *_three_variants())
    assert out["sim.dt"]["value"] == 1e-4 and out["sim.dt"]["status"] == "reproduced"
    assert out["sim.dt"]["note"] == "truth (RK4) and filter (Euler) step"
    assert out["sim.pmu_period"]["status"] == "reproduced"
    assert out["ukf.R"]["value"] == 1e-2 and out["ukf.R"]["status"] == "reproduced"
    assert out["ukf.R"]["note"] == "R = R_var times the 3 x 3 identity, in the filter and in the measurement noise"
    # the stream's own error added to R is said so (a configuration without R_model is the sensor's)
    for cfg, added in ((_cfg(R_model="sensor"), False), (_cfg(R_model="sensor+stream"), True)):
        note = _claims(cfg, *_three_variants())["ukf.R"]["note"]
        assert note == ("R = R_var times the 3 x 3 identity, in the filter and in the measurement noise"
                        + ("; this run's headline filters add the stream's own error variance to it (R_model)"
                           if added else ""))
    e = out["ukf.euler"]
    assert e["value"] is True and e["status"] == "reproduced"
    assert e["note"] == "fx(x, dt, u) equals x + dt * identified rhs(x, u)"


def test_sigma_points_with_the_papers_weights_and_either_spread():
    sp = _claims(_cfg(), *_three_variants())["ukf.sigma_points"]
    assert sp["value"] is True and sp["status"] == "reproduced"
    tail = ("the spread is sqrt(7.5 P), the paper's sqrt(7 P) in its literal formulas (variant 'paper'): the "
            "other variant changes the single-stage data-driven estimate by at most 0.99 % of a state's range "
            "after the burn-in; mean NEES on the headline stream 10 (julier), 12.2 (paper)")
    assert sp["note"] == ("15 points of weight 1/15 each (filterpy JulierSigmaPoints(7, kappa=0.5)); " + tail)
    assert sp["quantity"] == "largest |x_julier - x_paper| / range, single-stage data-driven filter: 0.0099"
    sp = _claims(_cfg(variant="paper"), *_three_variants())["ukf.sigma_points"]
    assert "; the spread is sqrt(7 P), the paper's (variant 'paper'): the other variant " in sp["note"]


def test_sigma_points_of_another_kappa_differ():
    # kappa = 1: the centre point weighs 1/8, the others 1/16 (still 15 points)
    sp = _claims(_cfg(), *_three_variants(), kappa=1.0)["ukf.sigma_points"]
    assert sp["value"] is False and sp["status"] == "differs"
    assert sp["note"].startswith("15 points, weights 0.0625 to 0.125 (filterpy JulierSigmaPoints(7, kappa=1.0)); "
                                 "the spread is sqrt(8 P), the paper's sqrt(7 P) in its literal formulas")
    # the rule gives the verdict itself: the note is its own, without the ledger's criterion
    assert sp["note"].endswith("mean NEES on the headline stream 10 (julier), 12.2 (paper)")


def test_euler_claim_fails_for_a_step_off_by_a_part_in_a_billion(monkeypatch):
    """The check is to rounding: a transition a relative 1e-9 away from Euler's step is not it."""
    make = est.make_filterpy_ukf

    def off(*args, **kw):
        ukf = make(*args, **kw)
        fx = ukf.fx
        ukf.fx = lambda x, dt, u: fx(x, dt, u) * (1 + 1e-9)
        return ukf

    monkeypatch.setattr(rules.est, "make_filterpy_ukf", off)
    e = _claims(_cfg(), *_three_variants())["ukf.euler"]
    assert e["value"] is False and e["status"] == "differs"


def test_tracks_judged_on_the_paper_stream_with_the_others_as_alternatives():
    tr = _claims(_cfg(), *_three_variants())["ukf.tracks_single_stage"]
    assert tr["value"] is True and tr["status"] == "reproduced"
    assert tr["samples"] == [0.02, 0.05, 0.01]
    assert tr["alternatives"] == {"every step; R of the sensor": {"value": True, "status": "reproduced"},
                                  "PMU, last sample held; R of the sensor and the stream's error":
                                      {"value": False, "status": "differs"}}
    head = ("worst state's RMSE/range 0.0267 over the seeds (std 0.021, largest 0.05 on Vdc; below 5 %), "
            "NEES inside its bounds at 95 % of the steps (mean NEES 7.5; at least 90 %)")
    assert tr["quantity"] == "PMU, interpolated (non-causal); R of the sensor: " + head
    # the seed exactly at the limit is named among those above it
    assert tr["note"] == (
        "criterion chosen here: the worst state's RMSE after 0.01 s, averaged over 3 seeds, below 5 % of "
        "its range, and the NEES averaged over the consistency runs inside its 95 % bounds at 90 % of the "
        "steps or more, both on the paper's set-up (PMU, interpolated (non-causal); R of the sensor): "
        + head + "; seeds above 5 %: 4; on the other streams: " + EVERY_TEXT + "; " + HOLD_TEXT)


def test_tracks_without_a_seed_above_nor_another_stream():
    streams, cons = _tables(PAPER, [0.02, 0.049], ["I1q", "Vdc"], 0.95, 7.5)
    tr = _claims(_cfg(), streams, cons)["ukf.tracks_single_stage"]
    assert tr["alternatives"] is None                  # the recorder keeps no empty mapping
    assert tr["note"].endswith("(PMU, interpolated (non-causal); R of the sensor): worst state's RMSE/range "
                               "0.0345 over the seeds (std 0.021, largest 0.049 on Vdc; below 5 %), NEES "
                               "inside its bounds at 95 % of the steps (mean NEES 7.5; at least 90 %)")


def test_tracks_on_the_first_variant_when_the_papers_is_not_run():
    streams, cons = _joined(_tables(HOLD, [0.08, 0.06], ["Vod", "Voq"], 0.5, 20.0),
                            _tables(EVERY, [0.01, 0.01], ["Iod", "Iod"], 0.97, 7.0))
    tr = _claims(_cfg(stream="pmu_hold"), streams, cons)["ukf.tracks_single_stage"]
    assert tr["value"] is False and tr["samples"] == [0.08, 0.06]
    assert tr["alternatives"] == {"every step; R of the sensor": {"value": True, "status": "reproduced"}}
    assert tr["quantity"].startswith("PMU, last sample held; R of the sensor and the stream's error: ")
    # (a verdict that differs gets the ledger's criterion appended in brackets)
    assert tr["status"] == "differs"
    assert "; seeds above 5 %: 0, 1; on the other streams: " + EVERY_TEXT + " (" in tr["note"]
