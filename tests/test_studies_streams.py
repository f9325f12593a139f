"""Tests of the stream studies of chapters 04 and 06 (every measurement stream side by
side, the R of a stream, the claim rules judged on the paper's stream with the others as
alternatives)."""
from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from pvdse_helpers import metrics, studies
from pvdse_helpers.paper import Recorder
from pvdse_helpers.paper import estimation as est_rules
from pvdse_helpers.paper import noise as noise_rules
from pvdse_helpers.streams import STREAMS
from pvdse_helpers.studies import noise
from pvdse_helpers.systems import PVParams, get_system
from pvdse_helpers.validation import ParameterError

TINY = studies.CaseSettings(t_estimate=0.05, ident_window=0.3, settle=0.1)
VARIANTS = noise.stream_variants("sensor", extra=(("pmu_interpolated", "sensor+stream"),))


# ------------------------------------------------------------ helpers of the sweep
def test_stream_variants_every_stream_once_and_checked():
    assert [s for s, m in VARIANTS if m == "sensor"] == list(STREAMS)
    assert VARIANTS[-1] == ("pmu_interpolated", "sensor+stream") and len(VARIANTS) == len(STREAMS) + 1
    # an extra pair already among them is not repeated
    assert noise.stream_variants("sensor", extra=(("every_step", "sensor"),)) == [(s, "sensor") for s in STREAMS]
    with pytest.raises(ParameterError, match="R_model"):
        noise.stream_variants("white")


def test_error_shares_sum_to_one_and_name_the_group():
    names = get_system("single_stage").states
    x = np.zeros((4, 7))
    xh = x.copy()
    xh[:, names.index("Vod")] = 3.0
    xh[:, names.index("I1d")] = 1.0
    sh = noise.error_shares(x, xh, names)
    assert sh["share Vod, Voq"] == pytest.approx(0.9) and sh["share currents"] == pytest.approx(0.1)
    assert sum(sh.values()) == pytest.approx(1.0) and sh["share Vdc"] == 0.0


def test_stream_error_stats_zero_where_the_filter_sees_the_samples():
    t = np.arange(2001) * 1e-4
    y = np.sin(2 * np.pi * 30 * t)[:, None]          # 30 Hz between 10 ms frames
    for stream in ("every_step", "pmu_causal"):
        var, lag1 = noise.stream_error_stats(t, y, stream, 0.01)
        assert var[0] == 0.0 and np.isnan(lag1[0])
    var, lag1 = noise.stream_error_stats(t, y, "pmu_interpolated", 0.01)
    assert 0.02 < var[0] < 0.5 and lag1[0] > 0.95     # a smooth miss, a share of the sine's 0.5
    var_h, _ = noise.stream_error_stats(t, y, "pmu_hold", 0.01)
    assert var_h[0] > var[0]


def test_noise_stream_sweep_validates_before_running():
    with pytest.raises(ParameterError, match="stream"):
        noise.noise_stream_sweep([0.1], n_seeds=1, settings=TINY, variants=[("pmu_fast", "sensor")],
                                 progress=False)
    with pytest.raises(ParameterError, match="R_model"):
        noise.noise_stream_sweep([0.1], n_seeds=1, settings=TINY, variants=[("every_step", "exact")],
                                 progress=False)
    with pytest.raises(ParameterError, match="variants"):
        noise.noise_stream_sweep([0.1], n_seeds=1, settings=TINY, variants=[], progress=False)
    with pytest.raises(ParameterError, match="n_seeds"):
        noise.noise_stream_sweep([0.1], n_seeds=0, settings=TINY, progress=False)


@pytest.fixture(scope="module")
def sweep():
    return noise.noise_stream_sweep([0.001, 1.0], n_seeds=2, settings=TINY, variants=VARIANTS,
                                    progress=False)


def test_noise_stream_sweep_runs_every_variant_on_the_same_truth(sweep):
    r = sweep.runs
    assert len(r) == 2 * 2 * len(VARIANTS) and not r.diverged.any()
    assert set(zip(r.stream, r.R_model)) == set(VARIANTS)
    # one truth and noise draw per (sigma, seed): the PMU stream misses the same on both R models
    g = r[r.stream == "pmu_interpolated"].groupby(["sigma", "seed"])["stream error std Vod"]
    assert (g.nunique() == 1).all() and (g.first() > 0).all()
    assert (r.loc[r.stream == "every_step", "stream error std Vod"] == 0).all()
    # every step beats the interpolated stream at the largest sigma, on every seed
    top = r[r.sigma == 1.0].pivot_table(index="seed", columns="stream", values=studies.ERROR_USED,
                                        aggfunc="first")
    assert (top["every_step"] < top["pmu_interpolated"]).all()
    shares = r[[c for c in r.columns if c.startswith("share ")]].sum(axis=1)
    np.testing.assert_allclose(shares, 1.0)
    # the batched filters equal one filter run alone (same model, record and settings)
    seed, sigma = 0, 1.0
    model = sweep.models[("single_stage", seed)]
    run, y = studies.estimation_record("single_stage", seed, replace(TINY, stream="pmu_interpolated"),
                                       process_noise=sigma * np.eye(7))
    alone = studies.run_filter(model, run, y, TINY, Q=sigma)
    row = r[(r.seed == seed) & (r.sigma == sigma) & (r.stream == "pmu_interpolated") & (r.R_model == "sensor")]
    assert row[studies.ERROR_USED].iloc[0] == pytest.approx(
        studies.error_row(run.x, alone.x)[studies.ERROR_USED], rel=1e-9)


def test_stream_table_and_facts_need_every_stream(sweep):
    table = noise.stream_facts(sweep.runs, studies.ERROR_USED, noise_rules.PAPER_VARIANT, bound=0.004)
    assert table["f_err_every"] < table["f_err_paper"] and table["f_sigma_max"] == 1.0
    assert table["f_ratio_paper"] == pytest.approx(table["f_err_paper"] / 0.004)
    lost = sweep.runs[sweep.runs.stream != "pmu_causal"]
    with pytest.raises(ValueError, match="pmu_causal"):
        noise.stream_facts(lost, studies.ERROR_USED, noise_rules.PAPER_VARIANT, bound=0.004)
    from pvdse_helpers import plots

    t = plots.ch06_noise.stream_table(sweep.runs, studies.ERROR_USED)
    assert len(t) == 2 * len(VARIANTS)
    assert len(plots.ch06_noise.stream_table(lost, studies.ERROR_USED)) == 2 * (len(VARIANTS) - 1)
    fig = plots.ch06_noise.error_against_sigma_by_stream(sweep.runs, studies.ERROR_USED)
    assert fig.get_size_inches()[0] <= 7.2
    labels = fig.legends[0].get_texts()
    assert len(labels) == len(VARIANTS) + 1                              # + the paper's line
    import matplotlib.pyplot as plt
    plt.close(fig)


# ------------------------------------------------------------ chapter 06's rules
def _runs(means):
    """A stand-in sweep: {(stream, R model): {sigma: [per-seed errors]}}."""
    rows = []
    for (stream, r_model), by_sigma in means.items():
        for s, vals in by_sigma.items():
            for seed, v in enumerate(vals):
                rows.append(dict(system="single_stage", sigma=s, seed=seed, stream=stream, R_model=r_model,
                                 variant=noise.variant_words(stream, r_model),
                                 **{k: v for k in metrics.NORMALISED_ERRORS}))
    return SimpleNamespace(runs=pd.DataFrame(rows))


def test_noise_rules_judge_the_paper_stream_and_mark_alternatives():
    res = _runs({("pmu_interpolated", "sensor"): {0.1: [0.01, 0.012], 1.0: [0.02, 0.03]},
                 ("every_step", "sensor"): {0.1: [0.002, 0.002], 1.0: [0.0039, 0.0039]},
                 ("pmu_hold", "sensor"): {0.1: [0.05, 0.05], 1.0: [0.04, 0.04]}})
    out = {r["id"]: r for r in noise_rules.record_noise_claims(Recorder("06_noise_sweep"), res, [0.1, 1.0])}
    mx = out["noise.max_error"]
    assert mx["value"] == pytest.approx(0.025) and mx["status"] == "differs"
    assert sorted(mx["samples"]) == [0.02, 0.03]
    assert mx["alternatives"]["every step; R of the sensor"]["status"] == "reproduced"
    assert mx["robustness"].startswith("fragile: flips under every step")
    assert "nearest to it is every step" in mx["note"]
    grows = out["noise.error_grows"]
    assert grows["value"] is True and grows["samples"] == [True, True]
    assert grows["alternatives"]["PMU, last sample held; R of the sensor"]["value"] is False
    assert "fragile" in grows["robustness"]
    # at the bound: reproduced (at most), and robust when every stream is within it
    at = _runs({("pmu_interpolated", "sensor"): {0.1: [0.001], 1.0: [0.004]},
                ("every_step", "sensor"): {0.1: [0.0001], 1.0: [0.0002]}})
    mx = {r["id"]: r for r in noise_rules.record_noise_claims(Recorder("06_noise_sweep"), at, [0.1, 1.0])}["noise.max_error"]
    assert mx["status"] == "reproduced" and mx["robustness"] == "robust"
    with pytest.raises(ValueError, match="pmu_interpolated"):
        noise_rules.record_noise_claims(Recorder("06_noise_sweep"),
                                        _runs({("every_step", "sensor"): {1.0: [0.001]}}), [1.0])


# ------------------------------------------------------------ chapter 04
def _cfg04(**kw):
    base = dict(dt=1e-4, R_var=1e-2, pmu_period=0.01, init_error=0.05, pv_step_time=0.01,
                pv_step_factor=0.75, excite=False, seed=0, n_seeds=2, t_end=0.03, q_truth=0.0,
                q_filter=1e-4, consistency_horizon=0.03, engine="numba", stream="pmu_interpolated",
                R_model="sensor")
    base.update(kw)
    return SimpleNamespace(**base)


@pytest.fixture(scope="module")
def ch04():
    from pvdse_helpers import estimate as est
    from pvdse_helpers.features import FeatureModel
    from pvdse_helpers.studies import estimation as study

    P, S = PVParams(), get_system("single_stage")
    true = S.true_model(P)
    fits = {"single_stage": SimpleNamespace(model=FeatureModel(true.features, 1.01 * true.xi))}
    cfg = _cfg04()
    settings = est.UKFSettings(dt=1e-4, R=1e-2, Q=1e-4)
    variants = study.default_variants(cfg)
    streams = study.stream_comparison(cfg, P, fits, settings, 10, variants)
    cons, t, table, diverged = study.consistency_runs(cfg, P, fits, settings, variants)
    return SimpleNamespace(cfg=cfg, P=P, fits=fits, settings=settings, variants=variants,
                           streams=streams, cons=cons, table=table, diverged=diverged, study=study)


def test_default_variants_headline_first_and_both_R_models():
    from pvdse_helpers.studies import estimation as study

    v = study.default_variants(_cfg04(stream="pmu_hold", R_model="sensor+stream"))
    assert v[0] == ("pmu_hold", "sensor+stream") and len(v) == len(set(v)) == len(STREAMS) + 2
    assert {("pmu_interpolated", "sensor"), ("pmu_hold", "sensor"), ("every_step", "sensor+stream")} <= set(v)


def test_stream_comparison_every_seed_variant_and_filter(ch04):
    s = ch04.streams
    assert len(s) == 2 * len(ch04.variants) * 2 and not s.diverged.any()
    assert set(zip(s.stream, s.R_model)) == set(ch04.variants) and set(s.seed) == {0, 1}
    summ = ch04.study.stream_summary(s)
    assert len(summ) == 2 * len(ch04.variants)
    # a variant lost from the table fails the claim rule that needs it
    lost = s[s.stream != "pmu_interpolated"]
    with pytest.raises(ValueError, match="pmu_interpolated"):
        est_rules.tracking_evidence(lost, ch04.table, est_rules.PAPER_VARIANT)
    # the R with the stream's error is larger than the sensor's only on the PMU streams
    tr = ch04.study.truth_run(ch04.cfg, ch04.P, "single_stage", 0.03, 0.0, 0)
    R_s = ch04.study.stream_settings(ch04.cfg, ch04.settings, tr, "pmu_interpolated", "sensor+stream").R
    R_e = ch04.study.stream_settings(ch04.cfg, ch04.settings, tr, "every_step", "sensor+stream").R
    assert np.all(np.diag(R_s) >= 1e-2) and np.allclose(R_e, 1e-2 * np.eye(3))


def test_consistency_runs_on_every_variant(ch04):
    tab = ch04.table
    assert ch04.diverged == [] and len(tab) == 2 * len(ch04.variants)
    assert (tab.runs == 2).all()
    assert set(zip(tab.stream, tab.R_model)) == set(ch04.variants)
    # the first variant's runs are the ones kept for the figure
    row = tab[(tab["filter"] == "data-driven") & (tab.stream == ch04.variants[0][0])
              & (tab.R_model == ch04.variants[0][1])]
    assert row["mean NEES"].iloc[0] == pytest.approx(np.mean(np.mean(ch04.cons[("single_stage", "data-driven")]["nees"], axis=0)))


def test_interpolation_error_bands_sum_to_all(ch04):
    tr = ch04.study.truth_run(ch04.cfg, ch04.P, "single_stage", 0.05, 1.0, 0)
    tab = ch04.study.interpolation_error(ch04.cfg, tr)
    bands = tab.iloc[:, 3:6].sum(axis=1)
    np.testing.assert_allclose(bands, 100.0)
    assert tab.attrs["bands"] == (10.0, 50.0)
    assert (tab["RMS [V]"] > 0).all()


def _evidence_tables(worst, frac, variant=("pmu_interpolated", "sensor")):
    streams = pd.DataFrame([{"system": "single_stage", "filter": "data-driven", "seed": k, "stream": variant[0],
                             "R_model": variant[1], "worst rmse / range": w, "worst state": "I1q"}
                            for k, w in enumerate(worst)])
    cons = pd.DataFrame([{"system": "single_stage", "filter": "data-driven", "stream": variant[0],
                          "R_model": variant[1], "NEES inside 95 % bounds": frac, "mean NEES": 7.0}])
    return streams, cons


@pytest.mark.parametrize("worst,frac,close,consistent", [
    ([0.049, 0.049], 0.9, True, True),          # both at their limits: tracks
    ([0.047, 0.053], 0.95, False, True),        # the mean over seeds at 0.05: not below
    ([0.01, 0.01], 0.899, True, False),         # the NEES just short
])
def test_tracking_evidence_at_its_limits(worst, frac, close, consistent):
    ev = est_rules.tracking_evidence(*_evidence_tables(worst, frac), ("pmu_interpolated", "sensor"))
    assert ev["close"] is close and ev["consistent"] is consistent and ev["tracks"] is (close and consistent)
    assert ev["samples"] == worst and ev["largest"] == max(worst)


def test_record_estimation_claims_judged_on_the_paper_stream_with_alternatives():
    """``ukf.tracks_single_stage`` reads the paper's stream (both parts), records the per-seed
    samples and each other stream as an alternative (fragile when one flips it);
    ``ukf.sigma_points`` follows its criterion (2n+1 equal weights) and states the measured
    effect of the paper's literal spread."""
    from pvdse_helpers import estimate as est
    from pvdse_helpers.studies import estimation as study

    P, S = PVParams(), get_system("single_stage")
    cfg = _cfg04(burn_in=0.01, variant="julier")
    fits = {"single_stage": SimpleNamespace(model=S.true_model(P))}
    truths = {"single_stage": study.truth_run(cfg, P, "single_stage", 0.02, 0.0, 0)}
    settings = est.UKFSettings(dt=1e-4, R=1e-2, Q=1e-4)
    s_paper, c_paper = _evidence_tables([0.045, 0.047], 0.2, ("pmu_interpolated", "sensor"))
    s_every, c_every = _evidence_tables([0.002, 0.003], 0.95, ("every_step", "sensor"))
    streams, cons = pd.concat([s_paper, s_every]), pd.concat([c_paper, c_every])
    variants = pd.DataFrame([{"system": "single_stage", "filter": "data-driven",
                              "max |x_julier - x_paper| / range": 0.0027,
                              "mean NEES (julier)": 10.0, "mean NEES (paper)": 12.0}])
    out = {r["id"]: r for r in est_rules.record_estimation_claims(
        Recorder("04_ukf"), cfg, fits, truths, {}, cons, settings, 10, streams, variants)}
    tr = out["ukf.tracks_single_stage"]
    assert tr["value"] is False and tr["status"] == "differs"          # the NEES part fails
    assert tr["samples"] == [0.045, 0.047]
    assert tr["alternatives"] == {"every step; R of the sensor": {"value": True, "status": "reproduced"}}
    assert tr["robustness"] == "fragile: flips under every step; R of the sensor"
    sp = out["ukf.sigma_points"]
    assert sp["value"] is True and sp["status"] == "reproduced" and "0.27 %" in sp["note"]
    # both parts met on the paper's stream: reproduced, and robust when no alternative flips
    s_ok, c_ok = _evidence_tables([0.01, 0.02], 0.93, ("pmu_interpolated", "sensor"))
    out = {r["id"]: r for r in est_rules.record_estimation_claims(
        Recorder("04_ukf"), cfg, fits, truths, {}, pd.concat([c_ok, c_every]),
        settings, 10, pd.concat([s_ok, s_every]), variants)}
    assert out["ukf.tracks_single_stage"]["status"] == "reproduced"
    assert out["ukf.tracks_single_stage"]["robustness"] == "robust"
