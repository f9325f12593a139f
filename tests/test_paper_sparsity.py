"""Chapter 05's claim rules (:mod:`pvdse_helpers.paper.sparsity`) on hand-made sweep tables:
the best gamma and each seed's, the support's growth at its edges, gamma = 5 against the
measured best seed by seed, the alternatives each rule is judged under, and the records'
notes and quantities in full."""
from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import studies
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import sparsity as rules
from pvdse_helpers.validation import ParameterError

E = studies.ERROR_USED
MISS = {5.0: 14, 8.0: 10, 10.0: 2, 15.0: 0}
TERMS = {5.0: 15, 8.0: 20, 10.0: 27, 15.0: 29}


def _runs(errors, system="two_stage", missing=None, terms=None, **cols):
    """``errors``: ``{gamma: [error per seed]}``; the terms and missing terms per gamma."""
    missing, terms = missing or MISS, terms or TERMS
    return pd.DataFrame([dict(system=system, gamma=g, seed=k, n_terms=terms[g], n_missing=missing[g],
                              **{E: e}, **cols)
                         for g, es in errors.items() for k, e in enumerate(es)])


def _records(sweep, gammas=(5, 8, 10, 15), **kw):
    return {r["id"]: r for r in rules.record_sparsity_claims(Recorder("05_sparsity_sweep"), sweep, list(gammas), **kw)}


# ------------------------------------------------------------------ best_gamma
def test_best_gamma_by_the_mean_without_the_diverged_runs():
    # gamma 8's mean over its finite runs (0.3) is the lowest, though one of its runs diverged;
    # seed 2 has only diverged runs and no best of its own
    runs = _runs({5.0: [0.5, 0.6, np.nan], 8.0: [0.3, np.nan, np.nan], 15.0: [0.2, 0.7, np.nan]})
    best, mean, per_seed = rules.best_gamma(runs)
    assert best == 8.0 and mean == pytest.approx(0.3)
    assert per_seed == [15.0, 5.0]
    # another error column is read when named
    runs["other"] = [3.0, 1.0, 1.0, 1.0, 5.0, 1.0, 0.5, 0.5, 0.5]
    assert rules.best_gamma(runs, "other")[0] == 15.0


def test_another_streams_best_gamma_said_once_when_it_is_the_same():
    assert rules.other_best_words((15.0, 3.63e-5), 15.0, 3.63e-5) == "it is 15 too (mean error 3.63e-05)"
    assert rules.other_best_words((20.0, 2e-5), 15.0, 3.63e-5) == (
        "it is 20 (mean error 2e-05, and 3.63e-05 at γ = 15)")


def test_best_gamma_of_a_sweep_that_all_diverged_is_undefined():
    best, mean, per_seed = rules.best_gamma(_runs({5.0: [np.nan], 8.0: [np.nan]}))
    assert np.isnan(best) and np.isnan(mean) and per_seed == []


# --------------------------------------------------------------- support_grows
@pytest.mark.parametrize("terms,grows", [
    ([15, 15, 20, 29], True),      # flat steps, then growth: never decreases, grows over the set
    ([15, 15, 15, 20], True),      # growth at the last gamma only
    ([15, 20, 20, 20], True),      # growth at the second gamma only
    ([15, 20, 19, 29], False),     # one step down
    ([20, 20, 20, 20], False),     # never decreases, but does not grow
    ([29, 20, 15, 10], False),
])
def test_support_grows_never_down_and_up_over_the_set(terms, grows):
    t = dict(zip((5.0, 8.0, 10.0, 15.0), terms))
    # the rows in another order than the gammas': the rule sorts them
    runs = _runs({15.0: [0.1], 5.0: [0.1], 10.0: [0.1], 8.0: [0.1]}, terms=t)
    assert rules.support_grows(runs) is grows


def test_support_grows_on_the_mean_over_seeds():
    runs = _runs({5.0: [0.1, 0.1], 8.0: [0.1, 0.1]})
    runs["n_terms"] = [15, 25, 19, 20]          # means 20 and 19.5: down
    assert rules.support_grows(runs) is False


# ------------------------------------------------------------ five_against_best
def test_five_against_best_without_gamma_five():
    assert rules.five_against_best(_runs({8.0: [0.1], 15.0: [0.2]})) == {"ok": None}


def test_five_against_best_when_every_other_gamma_diverged_or_none_was_swept():
    assert rules.five_against_best(_runs({5.0: [0.1], 8.0: [np.nan]})) == {"ok": None}
    assert rules.five_against_best(_runs({5.0: [0.1, 0.2]})) == {"ok": None}


def test_five_against_best_seed_by_seed():
    runs = _runs({5.0: [0.4, 0.9], 8.0: [0.2, 0.3], 15.0: [0.1, 0.6]})
    five = rules.five_against_best(runs)
    # best without gamma 5: 8 (mean 0.25 < 0.35); ratios 0.4/0.2 and 0.9/0.3
    assert five["ok"] is True and five["best"] == 8.0 and five["mean_best"] == pytest.approx(0.25)
    assert five["ratios"] == pytest.approx([2.0, 3.0]) and five["gmean"] == pytest.approx(np.sqrt(6.0))
    assert five["mean5"] == pytest.approx(0.65) and five["missing"] == 14.0 and five["missing_best"] == 10.0
    assert five["n_seeds"] == 2


def test_five_equal_to_the_best_on_a_seed_is_not_worse():
    five = rules.five_against_best(_runs({5.0: [0.2, 0.9], 8.0: [0.2, 0.3]}))
    assert five["ratios"] == [1.0, pytest.approx(3.0)] and five["ok"] is False


def test_five_that_diverged_counts_as_worse_and_leaves_the_geometric_mean():
    five = rules.five_against_best(_runs({5.0: [np.nan, 0.8], 8.0: [0.2, 0.2]}))
    assert np.isnan(five["ratios"][0]) and five["ratios"][1] == pytest.approx(4.0)
    assert five["ok"] is True and five["gmean"] == pytest.approx(4.0)
    # every gamma = 5 filter diverged: worse on every seed, no geometric mean (and no warning
    # of an empty mean)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        five = rules.five_against_best(_runs({5.0: [np.nan, np.nan], 8.0: [0.2, 0.2]}))
    assert five["ok"] is True and np.isnan(five["gmean"])


def test_a_zero_error_on_either_side_is_left_out_of_the_geometric_mean():
    # the best's error 0 on seed 0 (an infinite ratio, worse), gamma 5's 0 on seed 1 (ratio 0)
    five = rules.five_against_best(_runs({5.0: [0.4, 0.0, 0.9], 8.0: [0.0, 0.2, 0.1]}))
    assert five["ratios"] == [np.inf, 0.0, pytest.approx(9.0)]
    assert five["gmean"] == pytest.approx(9.0) and five["ok"] is False


def test_a_diverged_gamma_five_filter_is_an_infinite_sample_of_the_record():
    runs = _runs({5.0: [np.nan, 0.9], 8.0: [0.2, 0.3]})
    f = _records(studies.StudySweep(runs), gammas=(5, 8))["gamma.five_removes_terms"]
    assert f["value"] is True and f["status"] == "reproduced"
    assert f["spread"]["n"] == 1 and f["spread"]["non_finite"] == 1 and f["spread"]["max"] == pytest.approx(3.0)
    assert "γ = 5 over γ = 8 per seed: nan, 3 (geometric mean 3). " in f["note"]


def test_five_that_keeps_every_physical_term_fails_whatever_its_errors():
    five = rules.five_against_best(_runs({5.0: [0.9], 8.0: [0.1]}, missing={5.0: 0, 8.0: 0}))
    assert five["ok"] is False and five["missing"] == 0.0
    # a fraction of a term on average is missing terms
    runs = _runs({5.0: [0.9, 0.9], 8.0: [0.1, 0.1]}, missing={5.0: 0, 8.0: 0})
    runs.loc[1, "n_missing"] = 1
    assert rules.five_against_best(runs)["ok"] is True


# -------------------------------------------------------- record_sparsity_claims
def test_the_sweep_without_the_system_is_refused():
    with pytest.raises(ParameterError, match=r"^the sweep has no runs of system 'two_stage'$"):
        _records(studies.StudySweep(_runs({5.0: [0.1]}, system="single_stage")))


HEAD = _runs({5.0: [0.9, 0.8], 8.0: [0.7, 0.45], 10.0: [0.5, 0.5], 15.0: [0.55, 0.55]})
OTHER = _runs({5.0: [9.0], 8.0: [1.0], 10.0: [2.0], 15.0: [3.0]}, system="single_stage")
TEN = "Vod in dVoq/dt (377 < 400), Voq in dVod/dt (377 < 400)"     # max|xi| / 10 of each equation


def test_records_of_a_plain_sweep_in_full():
    out = _records(studies.StudySweep(pd.concat([OTHER, HEAD], ignore_index=True)), gammas=(5, 10, 15))
    assert out["gamma.set"]["value"] == [5.0, 10.0, 15.0] and out["gamma.set"]["status"] == "differs"
    assert out["gamma.set"]["note"].startswith("swept here: the paper's set plus the 5 and 10 its text cites")
    assert out["gamma.system"]["value"] == "two_stage" and out["gamma.system"]["status"] == "reproduced"
    g = out["gamma.support_grows"]
    assert g["value"] is True and g["status"] == "reproduced" and g["samples"] == [1.0, 1.0]
    assert g["alternatives"] is None
    assert g["note"] == "mean nonzero terms of Xi per gamma: 5: 15.0, 8: 20.0, 10: 27.0, 15: 29.0"
    assert g["quantity"] == ("mean number of nonzero terms of Xi over 2 seeds, per gamma: "
                             "5: 15.0, 8: 20.0, 10: 27.0, 15: 29.0")
    b = out["gamma.best"]
    assert b["value"] == 10.0 and b["status"] == "reproduced" and b["samples"] == [10.0, 8.0]
    assert b["alternatives"] is None
    # gamma 15's mean 0.55 is exactly 10 % above the best's 0.5: on the plateau
    assert b["note"] == (
        "judged on the stream 'PMU, interpolated (non-causal)' over 2 seeds: lowest mean ‖e‖/‖x‖ averaged "
        "over the seeds at γ = 10 (0.5); within 10 % of it: γ = 10, 15; each seed's best γ: 10, 8. "
        "γ = 8 (mean 0.575): the threshold removes "
        + ", ".join(f"{r.feature} in d{r.state}/dt ({abs(r.coefficient):.4g} < {r.threshold:.4g})"
                    for r in studies.below_threshold("two_stage", 8.0).itertuples())
        + " from the exact model, and the identified models lack 10.0 physical terms on average. "
        f"γ = 10 (mean 0.5): the threshold removes {TEN} from the exact model, and the identified models "
        "lack 2.0 physical terms on average. ")
    assert b["quantity"] == ("γ with the lowest mean ‖e‖/‖x‖ averaged over 2 seeds (stream 'PMU, interpolated "
                             "(non-causal)'): 10 (0.5)")
    f = out["gamma.five_removes_terms"]
    assert f["value"] is True and f["status"] == "reproduced" and f["samples"] == pytest.approx([1.8, 1.6])
    assert f["alternatives"] is None
    assert f["note"] == (
        "judged on the stream 'PMU, interpolated (non-causal)' over 2 seeds, against the measured best γ = 10 "
        "(lowest mean error with γ = 5 left out): γ = 5 misses 14.0 physical terms on average (γ = 10: 2.0); "
        "mean ‖e‖/‖x‖ 0.85 against 0.5 on average, γ = 5 over γ = 10 per seed: 1.8, 1.6 (geometric mean 1.7). "
        "The paper contrasts γ = 5 with 8: γ = 8 misses 10.0 terms, mean 0.575, γ = 5 over γ = 8 per seed: "
        "1.29, 1.78. ")
    assert f["quantity"] == ("per-seed ratio of the mean ‖e‖/‖x‖ at γ = 5 to that at the best γ = 10 (geometric "
                             "mean 1.7), and γ = 5's missing physical terms (14.0)")


def test_best_outside_the_papers_and_a_narrower_plateau():
    runs = _runs({5.0: [0.9], 8.0: [0.6], 10.0: [0.7], 15.0: [0.5]})
    b = _records(studies.StudySweep(runs), plateau_tol=0.2)["gamma.best"]
    assert b["value"] == 15.0 and b["status"] == "differs"
    assert "; within 20 % of it: γ = 8, 15; each seed's best γ: 15. " in b["note"]
    # without gamma 8 and 10 swept, the note says nothing of their thresholds nor of the contrast with 8
    runs = _runs({5.0: [0.9, 0.9], 15.0: [0.5, 0.4]})
    out = _records(studies.StudySweep(runs), gammas=(5, 15))
    assert out["gamma.best"]["note"].endswith("each seed's best γ: 15, 15. ")
    assert out["gamma.five_removes_terms"]["note"].endswith("(geometric mean 2.01). ")


def test_five_that_fails_says_why():
    worse_not = _runs({5.0: [0.9, 0.4], 8.0: [0.6, 0.5], 10.0: [0.5, 0.5]})
    f = _records(studies.StudySweep(worse_not))["gamma.five_removes_terms"]
    assert f["value"] is False and f["status"] == "differs"
    assert f["note"].endswith("γ = 5 over γ = 8 per seed: 1.5, 0.8. γ = 5 is not worse than γ = 10 on every seed. ")
    keeps = _runs({5.0: [0.9], 8.0: [0.6], 10.0: [0.5]}, missing={5.0: 0, 8.0: 0, 10.0: 0})
    f = _records(studies.StudySweep(keeps))["gamma.five_removes_terms"]
    assert f["value"] is False and f["note"].endswith(". γ = 5 keeps every physical term. ")
    # one term missing on average (not none) and not worse on every seed: says the latter
    one = _runs({5.0: [0.9, 0.4], 8.0: [0.6, 0.5], 10.0: [0.5, 0.5]}, missing={5.0: 1, 8.0: 0, 10.0: 0})
    f = _records(studies.StudySweep(one))["gamma.five_removes_terms"]
    assert f["note"].endswith(". γ = 5 is not worse than γ = 10 on every seed. ")
    # no gamma 5 in the sweep: no record of the claim
    assert "gamma.five_removes_terms" not in _records(studies.StudySweep(_runs({8.0: [0.6], 10.0: [0.5]})))


def test_every_rule_under_the_other_streams_and_variant():
    """Each stream of the sweep's other streams (of this system) and the other Algorithm 1
    variant are judged by the same rules; the support's only alternative is the variant."""
    every = _runs({5.0: [0.3, 0.3], 8.0: [0.4, 0.4], 10.0: [0.2, 0.2], 15.0: [0.1, 0.1]}, stream="every_step")
    hold = _runs({5.0: [0.9, 0.9], 8.0: [0.1, 0.1], 10.0: [0.2, 0.2], 15.0: [0.3, 0.3]}, stream="pmu_hold")
    stranger = _runs({5.0: [1.0], 8.0: [1.0], 10.0: [1.0], 15.0: [1.0]}, system="single_stage",
                     stream="pmu_causal")
    variant_runs = pd.concat([_runs({5.0: [0.9], 8.0: [0.7], 10.0: [0.8], 15.0: [0.95]},
                                    terms={5.0: 29, 8.0: 20, 10.0: 27, 15.0: 29}), OTHER], ignore_index=True)
    sweep = studies.StudySweep(HEAD, streams=pd.concat([every, stranger, hold], ignore_index=True))
    out = _records(sweep, single_pass=studies.StudySweep(variant_runs), single_pass_words="one pass")
    g = out["gamma.support_grows"]
    assert g["alternatives"] == {"one pass": {"value": False, "status": "differs"}}
    assert g["note"] == ("mean nonzero terms of Xi per gamma: 5: 15.0, 8: 20.0, 10: 27.0, 15: 29.0; the other "
                         "Algorithm 1 variant: 5: 29.0, 8: 20.0, 10: 27.0, 15: 29.0")
    b = out["gamma.best"]
    assert b["alternatives"] == {"the stream 'every step'": {"value": False, "status": "differs"},
                                 "the stream 'PMU, last sample held'": {"value": True, "status": "reproduced"},
                                 "one pass": {"value": True, "status": "reproduced"}}
    assert b["note"].startswith("judged on the stream 'PMU, interpolated (non-causal)' over 2 seeds: ")
    assert b["note"].endswith("Under the alternatives the chapter runs, the best γ is 15 (0.1) with the stream "
                              "'every step'; 8 (0.1) with the stream 'PMU, last sample held'; 8 (0.7) with one "
                              "pass. ")
    f = out["gamma.five_removes_terms"]
    assert f["alternatives"] == {"the stream 'every step'": {"value": True, "status": "reproduced"},
                                 "the stream 'PMU, last sample held'": {"value": True, "status": "reproduced"},
                                 "one pass": {"value": True, "status": "reproduced"}}
    assert f["note"].startswith("judged on the stream 'PMU, interpolated (non-causal)' over 2 seeds, against ")
    assert f["note"].endswith("The same rule under the alternatives: the stream 'every step': holds (best γ 15, "
                              "geometric-mean ratio 3); the stream 'PMU, last sample held': holds (best γ 8, "
                              "geometric-mean ratio 9); one pass: holds (best γ 8, geometric-mean ratio 1.29).")


def test_an_alternative_without_gamma_five_is_left_out_of_its_rule():
    every = _runs({8.0: [0.4], 10.0: [0.2]}, stream="every_step")
    failing = _runs({5.0: [0.1], 8.0: [0.4], 10.0: [0.2]}, stream="pmu_hold")
    f = _records(studies.StudySweep(HEAD, streams=pd.concat([every, failing])))["gamma.five_removes_terms"]
    assert f["alternatives"] == {"the stream 'PMU, last sample held'": {"value": False, "status": "differs"}}
    assert f["note"].endswith("The same rule under the alternatives: the stream 'PMU, last sample held': fails "
                              "(best γ 10, geometric-mean ratio 0.5).")


def test_the_other_variant_has_its_default_name():
    variant = studies.StudySweep(_runs({5.0: [0.9], 8.0: [0.7], 10.0: [0.8], 15.0: [0.95]}))
    out = _records(studies.StudySweep(HEAD), single_pass=variant)
    assert set(out["gamma.best"]["alternatives"]) == {"the other Algorithm 1 variant"}
    assert out["gamma.support_grows"]["alternatives"] == {
        "the other Algorithm 1 variant": {"value": True, "status": "reproduced"}}


def test_a_variant_of_another_system_only_is_no_alternative():
    out = _records(studies.StudySweep(HEAD), single_pass=studies.StudySweep(OTHER))
    assert out["gamma.support_grows"]["alternatives"] is None
    assert out["gamma.support_grows"]["note"] == "mean nonzero terms of Xi per gamma: 5: 15.0, 8: 20.0, 10: 27.0, 15: 29.0"
    assert out["gamma.best"]["alternatives"] is None


def test_the_contribution_rule_beside_the_sweep():
    ref = pd.DataFrame([dict(system="two_stage", seed=k, n_terms=t, n_missing=m, n_spurious=s, **{E: e})
                        for k, (t, m, s, e) in enumerate([(20, 1, 2, 0.3), (22, 2, 3, 0.5)])]
                       + [dict(system="single_stage", seed=0, n_terms=9, n_missing=9, n_spurious=9, **{E: 9.0})])
    b = _records(studies.StudySweep(HEAD, reference=ref))["gamma.best"]
    assert b["note"].startswith("judged on the stream 'PMU, interpolated (non-causal)' over 2 seeds: ")
    assert b["note"].endswith("Beside the sweep, the contribution rule (no γ) on the same records: mean ‖e‖/‖x‖ "
                              "0.4 on average, 21.0 terms, 1.5 missing, 2.5 spurious on average. ")
    # a reference of the other system only is not described
    b = _records(studies.StudySweep(HEAD, reference=ref[ref.system == "single_stage"]))["gamma.best"]
    assert "contribution rule" not in b["note"]


def test_the_chapters_stream_and_another_error():
    """Every part of the rules reads the error it is given (here ranked otherwise than the
    default one: best 15, then 8, 10 and 5)."""
    settings = studies.CaseSettings(stream="every_step")
    other = {5.0: [4.0, 4.0], 8.0: [2.0, 2.0], 10.0: [3.0, 3.0], 15.0: [1.0, 1.0]}
    pick = lambda df: [other[g][k] for g, k in zip(df.gamma, df.seed)]     # noqa: E731
    runs = HEAD.assign(other=pick(HEAD))
    every = _runs({5.0: [0.1, 0.1], 8.0: [0.2, 0.2], 10.0: [0.3, 0.3], 15.0: [0.4, 0.4]}, stream="every_step")
    every["other"] = pick(every)
    ref = pd.DataFrame([dict(system="two_stage", seed=0, n_terms=20, n_missing=1, n_spurious=2, other=7.0,
                             **{E: 0.3})])
    out = _records(studies.StudySweep(runs, settings=settings, streams=every, reference=ref), error="other")
    b = out["gamma.best"]
    assert b["value"] == 15.0 and b["samples"] == [15.0, 15.0]
    assert b["note"].startswith("judged on the stream 'every step' over 2 seeds: lowest other averaged over "
                                "the seeds at γ = 15 (1); within 10 % of it: γ = 15; each seed's best γ: 15, 15. "
                                "γ = 8 (mean 2): ")
    assert "γ = 10 (mean 3): the threshold removes " in b["note"]
    assert b["note"].endswith("Under the alternatives the chapter runs, the best γ is 15 (1) with the stream "
                              "'every step'. Beside the sweep, the contribution rule (no γ) on the same records: "
                              "other 7 on average, 20.0 terms, 1.0 missing, 2.0 spurious on average. ")
    f = out["gamma.five_removes_terms"]
    assert f["value"] is True and f["samples"] == [4.0, 4.0]
    assert f["note"] == (
        "judged on the stream 'every step' over 2 seeds, against the measured best γ = 15 (lowest mean error "
        "with γ = 5 left out): γ = 5 misses 14.0 physical terms on average (γ = 15: 0.0); other 4 against 1 on "
        "average, γ = 5 over γ = 15 per seed: 4, 4 (geometric mean 4). The paper contrasts γ = 5 with 8: γ = 8 "
        "misses 10.0 terms, mean 2, γ = 5 over γ = 8 per seed: 2, 2. The same rule under the alternatives: the "
        "stream 'every step': holds (best γ 15, geometric-mean ratio 4).")
