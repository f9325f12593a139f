"""Chapter 10's study code: the convergence time, the bad-measurement generators, the
mis-specification study on a tiny set-up, the choice of the method, the schema's rules."""
import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.config import configure
from pvdse_helpers.studies import noise_statistics as ns
from pvdse_helpers.systems import PVParams, get_system
from pvdse_helpers.validation import ParameterError


def test_convergence_time_is_the_start_of_the_last_stay_inside_the_band():
    t = np.arange(10) * 0.1
    est_ = np.array([10, 5, 3, 1.5, 2.5, 1.2, 1.0, 0.9, 1.1, 1.0])[:, None]
    assert ns.convergence_time(t, est_, np.array([1.0])) == pytest.approx(0.5)   # 2.5 at 0.4 s is out
    assert ns.convergence_time(t, np.ones((10, 1)), np.array([1.0])) == 0.0
    assert np.isnan(ns.convergence_time(t, np.full((10, 1), 3.0), np.array([1.0])))


def test_dropouts_lose_whole_frames_and_one_gap():
    t = np.arange(5000) * 1e-4
    y = np.zeros((5000, 3))
    out = ns.with_dropouts(y, t, np.random.default_rng(0), period=0.01, frame_loss=0.2, gap_s=0.05)
    lost = np.isnan(out).all(axis=1)
    assert np.isnan(out).any(axis=1).sum() == lost.sum()          # whole rows
    frames = lost.reshape(50, 100)
    # every frame outside the gap is lost whole or kept whole
    partial = [f for f in frames if 0 < f.sum() < 100]
    assert len(partial) <= 2                                       # the gap's two ends
    assert lost.sum() >= 500                                       # the 0.05 s gap at least
    assert not np.isnan(ns.with_dropouts(y, t, np.random.default_rng(0), 0.01, 0.0, 0.0)).any()


def test_outlier_bursts_hit_their_share_of_samples_by_10_to_50_sigma():
    y = np.zeros((10000, 3))
    out = ns.with_outliers(y, np.random.default_rng(1), share=0.05, sigma_range=(10, 50), std=0.1)
    hit = np.abs(out) > 0
    assert hit.any(axis=1).mean() == pytest.approx(0.05, abs=1e-3)
    assert np.all((np.abs(out[hit]) >= 1.0 - 1e-12) & (np.abs(out[hit]) <= 5.0 + 1e-12))


@pytest.fixture(scope="module")
def tiny():
    cfg = configure("10_noise_statistics", {"fast": True, "systems": ["single_stage"],
                                            "factors": [0.01, 1.0, 100.0], "t_estimate": 0.08,
                                            "burn_in": 0.02, "adapt_window": 50, "adapt_forgetting": 0.98})
    m = get_system("single_stage").true_model(PVParams())
    models = {("single_stage", "data-driven"): m, ("single_stage", "physics"): m}
    return cfg, models, ns.misspecification_study(cfg, models)


def test_misspecification_study_runs_every_filter_against_its_bound(tiny):
    cfg, models, (runs, examples, t) = tiny
    assert len(runs) == 2 * (1 + len(cfg.methods)) * len(cfg.factors) ** 2 * cfg.n_seeds
    bound = runs[(runs["filter"] == "fixed") & (runs["Q factor"] == 1) & (runs["R factor"] == 1)]
    np.testing.assert_allclose(bound["ratio"], 1.0)
    # Q and R wrong in opposite directions: the fixed filter is worse than the bound
    assert ns.ratio_at(runs, "fixed", 0.01, 100.0) > 1.2
    adapted = runs[runs["filter"] != "fixed"]
    assert adapted["R converged [s]"].notna().any()
    assert ("single_stage", "physics", "true Q, R") in examples
    assert examples[("single_stage", "physics", "matching")].R_diag is not None
    assert len(t) == len(examples[("single_stage", "physics", "fixed")].t)


def test_one_step_Q_of_the_exact_plant_holds_the_truths_process_noise(tiny):
    cfg, models, _ = tiny
    runs, _ = ns.truth_records(cfg, "single_stage", 0.08, [3])
    q = ns.one_step_Q(models[("single_stage", "physics")], runs[0])
    # at least the truth's noise q_truth per step on each state (plus the Euler step's error)
    assert np.all(np.diag(q) > 0.8 * cfg.q_truth)


def test_the_method_with_the_smaller_error_ratio_is_chosen():
    s = pd.DataFrame({"error ratio (geometric mean)": [2.0, 1.3, 1.2],
                      "|log10 NEES/n|": [1.0, 0.2, 0.9]}, index=["fixed", "sage_husa", "matching"])
    assert ns.choose_method(s, ["sage_husa", "matching"]) == "matching"
    s.loc["matching", "error ratio (geometric mean)"] = 1.295      # a tie within 1 %: the NEES decides
    assert ns.choose_method(s, ["sage_husa", "matching"]) == "sage_husa"


def test_the_method_table_names_filters_and_dashes_what_was_not_adapted(tiny):
    from pvdse_helpers.plots.ch10_noise_statistics import method_table

    cfg, models, (runs, examples, t) = tiny
    summary = ns.method_summary(runs)
    html = method_table(summary, ns.CONVERGED_FACTOR, "caption").to_html()
    view = method_table(summary, ns.CONVERGED_FACTOR).data
    # filters as columns, in words; measures as rows
    assert list(view.columns[:1]) == ["Q, R fixed"] and "covariance matching" in view.columns
    assert f"within a factor {ns.CONVERGED_FACTOR:g}" in " ".join(view.index)
    # the fixed filter has no adapted Q or R: shown as a dash, never as NaN
    assert view["Q, R fixed"].isna().any() and "—" in html and "nan" not in html.lower()
    assert f"{summary.loc['fixed', 'error ratio (geometric mean)']:.2f}" in html


@pytest.mark.parametrize("kw, name", [(dict(factors=[0.1, 10.0]), "factors"), (dict(long_gap=0.5), "long_gap"),
                                      (dict(max_gap=2.0), "max_gap"), (dict(burn_in=0.5), "burn_in"),
                                      (dict(adapt_forgetting=1.0), "adapt_forgetting")])
def test_the_schema_refuses_bad_values(kw, name):
    with pytest.raises(ParameterError, match=f"'{name}'"):
        configure("10_noise_statistics", kw)


def _settle_rows(filt, r_factors, times):
    return pd.DataFrame({"filter": filt, "Q factor": 1.0, "R factor": r_factors, "seed": 0,
                         "R converged [s]": times})


def test_settling_is_the_median_over_every_filter_started_from_a_wrong_R_never_counting_as_never():
    # 7 filters started from a wrong R, 3 settled and 4 never: half or more never settle,
    # so the median is infinite; the 2 started at the true R (factor 1), which settle at
    # once, are no test of R's convergence and are left out (the old rule took the median
    # over the 5 settled runs, 0.02 s, counting those two)
    d = _settle_rows("matching", [0.01] * 4 + [100.0] * 3 + [1.0] * 2,
                     [0.02, 0.03, np.nan, np.nan, 0.05, np.nan, np.nan, 1e-4, 1e-4])
    med, never = ns.settling(d, "matching", "R")
    assert med == np.inf and never == pytest.approx(4 / 7)
    # 4 of 7 settled: the median is the 4th time, the never-settled counted above all
    d.loc[2, "R converged [s]"] = 0.04
    med, never = ns.settling(d, "matching", "R")
    assert med == pytest.approx(0.05) and never == pytest.approx(3 / 7)
    assert len(ns.mis_specified(d, "R")) == 7 and len(ns.mis_specified(d)) == 7


def test_the_R_claim_records_what_its_statement_says(tiny):
    from pvdse_helpers.paper import Recorder, load_ledger
    from pvdse_helpers.paper import noise_statistics as rules

    cfg, models, (runs, examples, t) = tiny
    statement = {c["id"]: c["statement"] for c in load_ledger()}["ext.adaptive.R_converges"]
    assert "every filter started from a wrong R" in statement and "counting as never" in statement
    recs = {r["id"]: r for r in rules.record_adaptive_claims(Recorder("10_noise_statistics"), runs,
                                                              "matching", cfg.factors)}
    med, _ = ns.settling(runs, "matching", "R")
    value = recs["ext.adaptive.R_converges"]["value"]
    assert (value == "inf") if np.isinf(med) else value == pytest.approx(med)
    wrong = runs[(runs["filter"] == "matching") & (runs["R factor"] != 1)]
    assert f"the {len(wrong)} filters started from a wrong R" in recs["ext.adaptive.R_converges"]["note"]


def test_the_nees_claim_needs_consistency_not_only_being_nearer():
    from pvdse_helpers.paper import noise_statistics as rules

    def rows(filt, nees):
        return pd.DataFrame({"filter": filt, "Q factor": [0.01, 100.0], "R factor": 1.0, "seed": 0,
                             "NEES / n": nees, "ratio": 1.0})

    # both 10-30 times off consistency, the adaptive nearer: the old rule said reproduced
    far = pd.concat([rows("fixed", [30.0, 1 / 30]), rows("matching", [10.0, 0.1])])
    ok, a, f = rules.nees_consistent_and_closer(far, "matching")
    assert not ok and a == pytest.approx(10.0) and f == pytest.approx(30.0)
    near = pd.concat([rows("fixed", [30.0, 1 / 30]), rows("matching", [1.5, 1 / 1.5])])
    assert rules.nees_consistent_and_closer(near, "matching")[0]


def test_beating_the_fixed_filter_needs_more_than_a_tie():
    from pvdse_helpers.paper import noise_statistics as rules

    def rows(filt, r):
        return pd.DataFrame({"filter": filt, "Q factor": [0.01, 100.0], "R factor": 1.0, "seed": 0,
                             "ratio": r})

    tie = pd.concat([rows("fixed", [2.0, 2.0]), rows("matching", [1.995, 1.995])])
    assert rules.beats(tie, "matching") == (False, pytest.approx(0.9975))
    won = pd.concat([rows("fixed", [2.0, 2.0]), rows("matching", [1.5, 1.5])])
    assert rules.beats(won, "matching")[0]


def test_streams_and_memories_run_batched_and_feed_the_claims_alternatives(tiny):
    from pvdse_helpers.paper import Recorder
    from pvdse_helpers.paper import noise_statistics as rules
    from pvdse_helpers.streams import STREAMS, STREAM_WORDS

    cfg, models, (runs, examples, t) = tiny
    streams = ns.stream_study(cfg, models, "matching", headline=runs)
    assert list(dict.fromkeys(streams["stream"])) == list(STREAMS)
    assert set(streams["filter"]) == {"fixed", "matching"}
    per = streams.groupby("stream").size()
    assert per.nunique() == 1                                # every stream: the same filters
    # the PMU streams see other measurements: their filters differ from every step's
    e = streams.set_index(["stream", "system", "model", "filter", "Q factor", "R factor", "seed"])["ratio"]
    assert not np.allclose(e.loc["every_step"].to_numpy(), e.loc["pmu_causal"].to_numpy())
    summary = ns.stream_summary(streams, "matching")
    assert list(summary.index) == [STREAM_WORDS[s] for s in STREAMS]

    cfg2 = configure("10_noise_statistics", {"n_seeds": 1, "systems": ["single_stage"], "factors": [0.01, 1.0, 100.0],
                                             "t_estimate": 0.08, "burn_in": 0.02, "memories": [20, 60],
                                             "memory_records": [0.05, 0.1]})
    mem = ns.memory_study(cfg2, models, "matching")
    grid = ns.memory_grid(mem, "matching")
    assert sorted(zip(grid["record [s]"].round(4), grid["memory"])) == [
        (0.05, 20), (0.05, 60), (0.1, 20), (0.1, 60)]
    assert mem.groupby(["record [s]", "filter"]).size().loc[(mem["record [s]"].max(), "matching")] == 2 * 2 * 9
    assert ns.forgetting_of(200) == pytest.approx(0.995)

    inn = ns.statistic_study(cfg, models, "matching", headline=runs)
    assert set(inn.loc[inn["filter"] == "matching", "R statistic"]) == {"innovation"}
    recs = {r["id"]: r for r in rules.record_adaptive_claims(Recorder("10_noise_statistics"), runs, "matching",
                                                              cfg.factors, streams=streams, memory=mem,
                                                              statistic=inn)}
    for cid in ("ext.adaptive.beats_fixed", "ext.adaptive.corner_ratio", "ext.adaptive.R_converges"):
        assert "covariance matching, R from the innovation" in recs[cid]["alternatives"]
    alt = recs["ext.adaptive.beats_fixed"]["alternatives"]
    assert {STREAM_WORDS[s] for s in STREAMS if s != "every_step"} <= set(alt)
    assert sum(k.startswith("memory ") for k in alt) == 4
    assert recs["ext.adaptive.beats_fixed"]["robustness"].startswith(("robust", "fragile"))
    assert "samples" in recs["ext.adaptive.beats_fixed"] and "quantity" in recs["ext.adaptive.nees_closer"]


@pytest.mark.parametrize("kw, name", [(dict(memories=[200.5]), "memories"),
                                      (dict(memory_records=[0.01]), "memory_records")])
def test_the_memory_study_refuses_bad_values(kw, name):
    with pytest.raises(ParameterError, match=f"'{name}'"):
        configure("10_noise_statistics", kw)


def test_adapting_Q_and_R_together_matches_the_innovations_but_not_always_the_truth():
    """On a linear system with known noise: covariance matching started at the true Q and
    R stays there (within a factor 1.25 on every entry, median of 3 seeds, a memory of
    1000 updates); started from Q x 100 and R x 0.01 both methods end with innovations
    consistent with their own S (NIS / m within 5 % of 1) and Q still far off: the
    innovations' variance alone does not tell Q from R."""
    d = ns.linear_check(["sage_husa", "matching"], seeds=(0, 1, 2)).set_index(["method", "Q factor"])
    assert d.loc[("matching", 1.0), "Q off [factor]"] < 1.25 and d.loc[("matching", 1.0), "R off [factor]"] < 1.25
    assert np.all(np.abs(d["NIS / m"] - 1) < 0.05)
    for method in ("sage_husa", "matching"):
        assert d.loc[(method, 100.0), "Q off [factor]"] > 3
    # an R started 100 times too small stays locked by covariance matching's residual statistic
    assert d.loc[("matching", 100.0), "R off [factor]"] > 50


def test_the_microgrid_claim_judges_each_alternative_by_its_rule():
    from pvdse_helpers.paper import Recorder
    from pvdse_helpers.paper import noise_statistics as rules

    def table(adapted, fixed):
        return pd.DataFrame({"unit": ["PV1", "PV2"] * 3, "filter": ["fixed"] * 2 + ["matching"] * 2 + ["true R"] * 2,
                             "ratio": [fixed, fixed, adapted, adapted, 1.0, 1.0]})

    r = rules.record_microgrid_claim(Recorder("10_noise_statistics"), table(1.2, 2.0), "matching",
                                     alternatives={"PMU, last sample held": table(1.1, 1.0),
                                                   "memory 200 updates": table(1.0, 2.0)})
    assert r["value"] is True and r["status"] == "reproduced"
    assert r["robustness"] == "fragile: flips under PMU, last sample held"
    assert r["samples"] == pytest.approx([0.6, 0.6])


# ------------------------------------------------------------------ the facts the page states
def test_misspecification_and_lock_facts_read_the_study(tiny):
    from pvdse_helpers import metrics
    from pvdse_helpers.paper import noise_statistics as rules

    cfg, models, (runs, examples, t) = tiny
    summary = ns.method_summary(runs)
    f = rules.misspecification_facts(runs, summary, "matching", cfg.methods, cfg.factors)
    beat, quotient = rules.beats(runs, "matching")
    assert f["best_method_name"] == "covariance matching" and f["quotient_best"] == quotient
    assert f["best_vs_fixed"] == ("a smaller error than" if beat else "about the same error as"
                                  if quotient < 1.01 else "a larger error than")
    assert (f["big"], f["small"], f["n_filters"], f["tie"]) == (100.0, 0.01, len(runs), 1.0)
    assert f["chi2_level"] == 100 * metrics.CHI2_LEVEL and f["nees_factor"] == rules.NEES_FACTOR
    for filt in ("fixed", "sage_husa", "matching"):
        assert f[f"ratio_{filt}"] == summary.loc[filt, "error ratio (geometric mean)"]
        assert f[f"corner_{filt}"] == ns.ratio_at(runs, filt, 100.0, 0.01)
    assert (f["q_true_start_sage_husa"], f["r_true_start_sage_husa"]) == ns.at_true_start(runs, "sage_husa")
    assert f["r_never_matching"] == 100 * ns.settling(runs, "matching", "R")[1]
    assert "qend_fixed" not in f                              # the fixed filter adapts nothing
    ex = {m: examples[("single_stage", "physics", m)] for m in cfg.methods}
    _, ys = ns.truth_records(cfg, "single_stage", cfg.t_estimate, [cfg.seed])
    lock = ns.lock_facts(ex, ys[0], cfg)
    assert lock["lock_r_end"] == pytest.approx(np.mean(ex["matching"].R_diag[-1]) / cfg.R_var)
    assert lock["lock_matching"] == ns.residual_statistic(ex["matching"], ys[0], cfg.burn_in)
    assert all(np.isnan(v) for v in ns.lock_facts({"sage_husa": ex["sage_husa"]}, ys[0], cfg).values())


def _runs(filt, ratios, r_end=1.0, converged=0.1):
    """Made-up study rows of one filter on the factor pairs (1, 1), (100, 0.01), (0.01, 100)."""
    return pd.DataFrame({"filter": filt, "Q factor": [1.0, 100.0, 0.01], "R factor": [1.0, 0.01, 100.0],
                         "seed": 0, "ratio": ratios, "R end / true": r_end, "R converged [s]": converged})


def test_linear_statistic_stream_robust_and_gap_facts():
    from types import SimpleNamespace

    from pvdse_helpers.estimate import UKFSettings
    from pvdse_helpers.estimate.health import MAX_GAP_S
    from pvdse_helpers.streams import STREAM_WORDS

    lin = pd.DataFrame({"method": ["matching", "matching"], "Q factor": [1.0, 100.0], "R factor": [1.0, 0.01],
                        "Q off [factor]": [1.1, 40.0], "R off [factor]": [1.2, 90.0], "NIS / m": [0.99, 1.03]})
    assert ns.linear_facts(lin) == {"lin_q_matching_true": 1.1, "lin_r_matching_true": 1.2,
                                    "lin_q_matching_wrong": 40.0, "lin_r_matching_wrong": 90.0,
                                    "lin_nis_min": 0.99, "lin_nis_max": 1.03}
    floor = UKFSettings().adapt_floor * 0.01
    inn = pd.concat([_runs("fixed", [1.0, 4.0, 4.0]), _runs("matching", [1.0, 2.0, 8.0], r_end=floor,
                                                                   converged=[0.1, np.nan, 0.2])])
    head = pd.concat([_runs("fixed", [1.0, 4.0, 4.0]), _runs("matching", [1.0, 3.0, 3.0])])
    f = ns.statistic_facts(inn, head, "matching", 100.0, 0.01)
    assert f["inn_ratio"] == pytest.approx(4.0) and f["inn_corner"] == pytest.approx(2.0)
    assert f["corner_best"] == pytest.approx(3.0) and f["inn_never"] == pytest.approx(50.0)
    assert f["inn_floor_words"].startswith(", on its floor")
    inn.loc[inn["filter"] == "matching", "R end / true"] = 0.5
    assert ns.statistic_facts(inn, head, "matching", 100.0, 0.01)["inn_floor_words"] == ""
    summary = pd.DataFrame({"adaptive / fixed": [0.5 + i for i in range(len(STREAM_WORDS))]},
                           index=list(STREAM_WORDS.values()))
    assert ns.stream_facts(summary)["stream_q_pmu_causal"] == 0.5 + list(STREAM_WORDS).index("pmu_causal")
    robust = pd.DataFrame([dict(scenario=sc, update=u, system="single_stage", seed=0, **{
        "error measured [V]": e, "error unmeasured [A]": e, "NEES / n": 1.0, "down-weighted": 0.0,
        "longest gap [s]": 0.0}) for sc in ("outliers", "dropouts") for u, e in (("none", 2.0), ("huber", 1.0),
                                                                              ("gate", 0.5))])
    assert ns.robust_facts(robust) == {"gain_huber_outliers": 0.5, "gain_huber_dropouts": 0.5,
                                       "gain_gate_outliers": 0.25, "gain_gate_dropouts": 0.25}
    assert list(ns.robust_means(robust).columns) == ns.ROBUST_COLUMNS and len(ns.robust_means(robust)) == 6
    bad = SimpleNamespace(health=SimpleNamespace(ok=False, longest_gap_s=1.2, gaps=[(0.2, 1.4)]))
    g = ns.gap_facts(bad)
    assert (g["gap_ok"], g["gap_len"], g["max_gap_s"]) == ("fails", 1.2, MAX_GAP_S)
    assert g["gap_finding"] == f"it finds the measurements missing for longer than {MAX_GAP_S:g} s from 0.20 s to 1.40 s"
    good = SimpleNamespace(health=SimpleNamespace(ok=True, longest_gap_s=0.1, gaps=[]))
    assert ns.gap_facts(good)["gap_finding"] == f"it finds no gap longer than {MAX_GAP_S:g} s"


def test_memory_and_microgrid_facts():
    from pvdse_helpers.paper import noise_statistics as rules

    grid = pd.DataFrame({"record [s]": [0.3, 0.3, 1.5], "memory": [200, 1000, 200],
                         "adaptive / fixed": [1.2, 0.995, 0.5]})
    f = rules.memory_facts(grid)
    assert (f["mem_best"], f["mem_best_memory"], f["mem_best_record"]) == (0.5, 200, 1.5)
    assert (f["mem_worst"], f["mem_worst_memory"], f["mem_worst_record"]) == (1.2, 200, 0.3)
    assert (f["mem_n_beat"], f["mem_n_cells"]) == (1, 3)            # 0.995 is a tie

    def table(adapted, fixed):
        return pd.DataFrame({"unit": ["PV1", "PV2"] * 3, "filter": ["fixed"] * 2 + ["matching"] * 2 + ["true R"] * 2,
                             "ratio": [fixed, fixed, adapted, adapted, 1.0, 1.0]})

    f = rules.microgrid_facts(table(1.2, 2.0), {"memory 200 updates": table(1.1, 1.0)}, "matching")
    assert (f["mg_fixed"], f["mg_adapted"]) == (2.0, 1.2)
    assert f["mg_alt_words"] == "memory 200 updates: 1.100 adapted, 1.000 fixed"


def test_the_microgrid_alternatives_are_the_other_streams_and_memories(monkeypatch):
    from pvdse_helpers.streams import STREAM_WORDS

    calls = []
    monkeypatch.setattr(ns, "microgrid_case", lambda cfg, method, stream="every_step", memory=None, run=None:
                        calls.append((method, stream, memory, run)) or len(calls))
    cfg = configure("10_noise_statistics", {"memories": [200.0, 1000.0, 3000.0], "adapt_window": 1000})
    alt = ns.microgrid_alternatives(cfg, "matching", "the run")
    assert list(alt) == [STREAM_WORDS[s] for s in STREAM_WORDS if s != "every_step"] + [
        "memory 200 updates", "memory 3000 updates"]
    assert all(run == "the run" and m == "matching" for m, _, _, run in calls)
    assert [c[2] for c in calls][-2:] == [200.0, 3000.0]
