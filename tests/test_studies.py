"""Tests of pvdse_helpers.studies (the case studies of chapters 02, 05-07) and fast runs of their notebooks."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pvdse_helpers import metrics, paper, studies
from pvdse_helpers.paper import Recorder
from pvdse_helpers.systems import PVParams, get_system
from pvdse_helpers.validation import ParameterError
from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES

ROOT = Path(__file__).resolve().parents[1]
# every-step measurements: these tests check the filters' mechanics, which the PMU-rate
# interpolation of the headline runs (CaseSettings' default) would blur
TINY = studies.CaseSettings(t_estimate=0.05, ident_window=0.3, settle=0.1, stream="every_step")


# ------------------------------------------------------------ parameters
@pytest.mark.parametrize("kw,name", [(dict(t_estimate=0.0), "t_estimate"),
                                     (dict(R_var=0.0), "R_var"),
                                     (dict(method="lasso"), "method"),
                                     (dict(savgol_window=20), "savgol_window"),
                                     (dict(engine="cuda"), "engine")])
def test_settings_reject_bad_values_by_name(kw, name):
    with pytest.raises(ParameterError, match=name):
        studies.CaseSettings(**kw)


def test_sweeps_validate_before_running():
    with pytest.raises(ParameterError, match=r"gammas\[1\]"):
        studies.sparsity_sweep("single_stage", [8, 0.5], n_seeds=1, settings=TINY, progress=False)
    with pytest.raises(ParameterError, match="systems"):
        studies.sparsity_sweep(["single_stage", "three_stage"], [8], settings=TINY, progress=False)
    with pytest.raises(ParameterError, match="n_seeds"):
        studies.noise_sweep([0.1], n_seeds=0, settings=TINY, progress=False)
    with pytest.raises(ParameterError, match=r"sigmas\[0\]"):
        studies.noise_sweep([-1.0], n_seeds=1, settings=TINY, progress=False)
    with pytest.raises(ParameterError, match="window"):
        studies.grid_resistance_case("single_stage", t_step=1.0, t_end=1.2, ident_window=0.5,
                                settings=TINY, progress=False)


def test_identification_settings_default_to_the_estimation_set_up():
    from pvdse_helpers import identify as idf

    cfg = studies.CaseSettings()
    for system in SYSTEM_NAMES:
        d, i = idf.ESTIMATION_DEFAULTS[system], cfg.ident(system)
        for k in ("library", "gamma", "method", "savgol_window", "savgol_order",
                  "ident_noise_std", "excitation"):
            assert getattr(i, k) == getattr(d, k), (system, k)
    # a value given here overrides both systems; ident_noise_std is a standard deviation
    cfg2 = studies.CaseSettings(gamma=30.0, ident_noise_std=0.2, ident_window=0.3)
    for system in SYSTEM_NAMES:
        i = cfg2.ident(system)
        assert (i.gamma, i.ident_window) == (30.0, 0.3)
        assert i.ident_noise_std == pytest.approx(0.2)
    assert studies.DEFAULT_LIBRARY["two_stage"] == "linear+rational+d*dc"
    rows = dict((k, v) for k, v, _ in cfg.as_rows())
    assert rows["gamma"] == "15" and "two-stage: linear+rational+d*dc" in rows["library"]
    table = cfg.frame(skip=("Q_filter",))                   # the settings in words, with units
    assert "time step [s]" in table.index and "_" not in "".join(table.index)
    assert not any("process-noise variance Q" in k for k in table.index)
    assert table.loc["\u03b3 of Algorithm 1 [1]", "value"] == "15"


def test_two_stage_record_uses_the_library_with_duty_products():
    """The two-stage fit runs on identify's own library ``linear+rational+d*dc``: the
    same model as the products d*Ipv and d*Vdc given as input columns (the earlier,
    hand-made way), to rounding on noise-free data."""
    from pvdse_helpers import identify as idf

    train, _ = studies.training_data("two_stage", 0, TINY)
    fit = studies.identify_record(train, train.x, 15.0, TINY)
    names = set(fit.features.names)
    assert {"Ipv*d", "Vdc*d"} <= names and "d" not in names
    S = get_system("two_stage")
    j = S.inputs.index("d")
    u = np.column_stack([np.delete(train.u, j, axis=1)]
                        + [train.x[:, S.states.index(v)] * train.u[:, j] for v in ("Ipv", "Vdc")])
    inputs = tuple(n for n in S.inputs if n != "d") + ("Ipv_d", "Vdc_d")
    ident = TINY.ident("two_stage")
    hand = ident.with_(library="linear+rational", gamma=15.0).identify(train.x, u, train.dt,
                                                                       S.states, inputs)
    rename = {"Ipv_d": "Ipv*d", "Vdc_d": "Vdc*d"}
    hand_xi = {(rename.get(f, f), s): hand.model.coefficient(f, s)
               for f in hand.features.names for s in S.states if hand.model.coefficient(f, s) != 0}
    new_xi = {(f, s): fit.model.coefficient(f, s)
              for f in fit.features.names for s in S.states if fit.model.coefficient(f, s) != 0}
    assert set(hand_xi) == set(new_xi)
    for k, v in hand_xi.items():
        assert new_xi[k] == pytest.approx(v, rel=1e-4), k
    assert set(idf.compare_models(fit.model, S.true_model()).status) == {"match"}


def test_identifiability_study_columns_and_validation():
    from pvdse_helpers import identify as idf

    df = studies.identifiability_study("two_stage", {"estimation": idf.ESTIMATION_EXCITATION},
                                  seeds=[0], gammas=[15, 30], progress=False)
    assert len(df) == 2 and set(df.gamma) == {15.0, 30.0}
    assert (df.match + df.off + df.missing <= len(get_system("two_stage").true_model().xi.nonzero()[0])).all()
    assert df.recovered.dtype == bool and (df.d_std > 0).all()
    assert bool(df.recovered.iloc[0]) == (df.bad_rows.iloc[0] == "")
    with pytest.raises(ParameterError, match="excitations"):
        studies.identifiability_study("two_stage", {}, progress=False)
    with pytest.raises(ParameterError, match="grid"):
        studies.identifiability_study("two_stage", {"bad": (("grid", 2.0),)}, progress=False)
    with pytest.raises(ParameterError, match="libraries"):
        studies.identifiability_study("two_stage", {"x": ()}, libraries=["cubic"], progress=False)


# ------------------------------------------------------------ threshold facts
def test_below_threshold_matches_table1_grey_cells():
    # gamma = 8 removes the ten 1/L and capacitor-coupling terms of Table 1, 10 only the
    # coupling, 15 nothing: computed from the parameters, not typed in
    p = PVParams()
    b8 = studies.below_threshold("single_stage", 8.0)
    assert len(b8) == 10
    assert set(np.round(np.abs(b8.coefficient), 6)) == {round(1 / p.Lg, 6), p.w0}
    b10 = studies.below_threshold("single_stage", 10.0)
    assert set(zip(b10.feature, b10.state)) == {("Vod", "Voq"), ("Voq", "Vod")}
    assert studies.below_threshold("two_stage", 15.0).empty


# ------------------------------------------------------------ sweep helpers
@pytest.fixture(scope="module")
def tiny_sweep():
    return studies.sparsity_sweep(list(SYSTEM_NAMES), [5, 15], n_seeds=1, settings=TINY,
                             progress=False)


def test_sparsity_sweep_shape_and_support(tiny_sweep):
    runs = tiny_sweep.runs
    assert len(runs) == 4
    assert set(runs.columns) >= {"system", "gamma", "seed", "n_terms", "n_missing", "diverged",
                                 studies.ERROR_USED, "frobenius_ratio"}
    for system in SYSTEM_NAMES:
        r = runs[runs.system == system].set_index("gamma")
        # gamma = 5 removes physical terms; gamma = 15 keeps every one of them
        assert r.loc[5.0, "n_missing"] > 0
        assert r.loc[15.0, "n_missing"] == 0
        assert r.loc[15.0, "n_terms"] > r.loc[5.0, "n_terms"]
        assert r.loc[15.0, studies.ERROR_USED] < r.loc[5.0, studies.ERROR_USED]
    # the contribution rule beside the sweep: one row per (system, seed), on the same
    # records, its own model, and the filter's error of that model
    ref = tiny_sweep.reference
    assert len(ref) == 2 and set(ref.rule) == {"contribution"} and ref.gamma.isna().all()
    assert set(ref.columns) >= set(runs.columns)
    for row in ref.itertuples():
        model = tiny_sweep.models[(row.system, "contribution", row.seed)]
        assert row.n_terms == int(model.support.sum())
        assert np.isfinite(getattr(row, studies.ERROR_USED))


def test_batched_filters_equal_one_run_each_and_fall_back_on_divergence(tiny_sweep):
    """_filter_errors_many (one run_ukf_batch call) gives the rows of one _filter_errors
    per filter, each filter with its own Q; a diverging filter in the batch sends every
    filter to its own run, so that only that one is marked diverged."""
    from pvdse_helpers.features import FeatureModel
    from pvdse_helpers.studies.common import _filter_errors, _filter_errors_many

    run, y = studies.estimation_record("single_stage", 0, TINY)
    m5, m15 = (tiny_sweep.models[("single_stage", g, 0)] for g in (5.0, 15.0))
    Qs = [TINY.Q_filter, 1.0, TINY.Q_filter]    # the sweep's Q, and another
    many = _filter_errors_many([m5, m15, m15], [run] * 3, [y] * 3, TINY, Qs=Qs)
    one = [_filter_errors(m, run, y, TINY, Q=q) for m, q in zip([m5, m15, m15], Qs)]
    for a, b in zip(many, one):
        assert (a["diverged"], a["healthy"]) == (b["diverged"], b["healthy"]) == (False, b["healthy"])
        np.testing.assert_allclose(a["_x_hat"], b["_x_hat"], rtol=1e-12, atol=0)
        for k in metrics.NORMALISED_ERRORS:
            assert a[k] == pytest.approx(b[k], rel=1e-12)
    assert many[1][studies.ERROR_USED] != many[2][studies.ERROR_USED]     # Q reached its filter
    rows = tiny_sweep.runs[tiny_sweep.runs.system == "single_stage"].set_index("gamma")
    assert rows.loc[15.0, studies.ERROR_USED] == pytest.approx(many[2][studies.ERROR_USED], rel=1e-12)
    assert rows["healthy"].tolist() == [many[0]["healthy"], many[2]["healthy"]]

    wild = FeatureModel(m15.features, 1e6 * m15.xi)          # diverges within the record
    good, bad = _filter_errors_many([m15, wild], [run] * 2, [y] * 2, TINY)
    assert good["diverged"] is False and good[studies.ERROR_USED] == pytest.approx(
        many[2][studies.ERROR_USED], rel=1e-12)
    assert bad["diverged"] is True and bad["healthy"] is False and bad["note"]
    assert all(np.isnan(bad[k]) for k in metrics.NORMALISED_ERRORS)


def test_summarise_counts_diverged_runs():
    import pandas as pd

    df = pd.DataFrame(dict(g=[1, 1, 2, 2], e=[0.1, 0.3, np.nan, 0.5]))
    s = studies.summarise(df, "g", "e")
    assert s.loc[1, "mean"] == pytest.approx(0.2)
    assert s.loc[1, "sem"] == pytest.approx(np.std([0.1, 0.3], ddof=1) / np.sqrt(2))
    assert s.loc[2, "count"] == 1 and s.loc[2, "n_diverged"] == 1


def test_sparsity_claims_follow_the_data(tiny_sweep, tmp_path):
    rec = Recorder("05_sparsity_sweep")
    out = {r["id"]: r for r in paper.record_sparsity_claims(rec, tiny_sweep, [5, 15], system="two_stage")}
    assert out["gamma.support_grows"]["value"] is True
    assert out["gamma.support_grows"]["samples"] == [1.0]          # the rule on the one seed
    assert out["gamma.best"]["value"] == 15.0 and out["gamma.best"]["status"] == "differs"
    assert out["gamma.five_removes_terms"]["value"] is True
    assert "gamma.set" in out and out["gamma.set"]["status"] == "differs"   # only two gammas swept


def _five_runs(errors, missing=None):
    """Runs of one system: ``errors`` is ``{gamma: [error per seed]}``."""
    import pandas as pd

    missing = missing or {5.0: 14, 8.0: 14, 15.0: 0}
    return pd.DataFrame([dict(system="two_stage", gamma=g, seed=k, n_terms=15 if missing.get(g) else 29,
                              n_missing=missing.get(g, 0), **{studies.ERROR_USED: e})
                         for g, es in errors.items() for k, e in enumerate(es)])


def _five_claim(runs, **kw):
    out = paper.record_sparsity_claims(Recorder("05_sparsity_sweep"), studies.StudySweep(runs),
                                       sorted(set(runs.gamma)), **kw)
    return {r["id"]: r for r in out}["gamma.five_removes_terms"]


def test_five_is_judged_against_the_measured_best_gamma_on_every_seed():
    """gamma.five_removes_terms compares gamma = 5 with the measured best gamma (here 15),
    seed by seed, not with the paper's best (8 or 10): gamma = 5 and 8 giving one model
    no longer makes it differ (the old rule said differs here)."""
    same58 = _five_claim(_five_runs({5.0: [0.01, 0.0101], 8.0: [0.01, 0.0101], 15.0: [1e-4, 2e-4]}))
    assert same58["value"] is True and same58["status"] == "reproduced"
    assert same58["samples"] == pytest.approx([100.0, 50.5])
    assert "measured best γ = 15" in same58["note"]
    # one seed on which gamma = 5 is not worse than the best: the claim differs
    mixed = _five_claim(_five_runs({5.0: [0.01, 1e-4], 8.0: [0.01, 0.01], 15.0: [1e-3, 2e-4]}))
    assert mixed["value"] is False and mixed["status"] == "differs"
    assert "not worse than γ = 15 on every seed" in mixed["note"]
    # gamma = 5 keeping every physical term: the claim differs whatever the errors
    keeps = _five_claim(_five_runs({5.0: [0.01, 0.01], 15.0: [1e-4, 1e-4]}, missing={5.0: 0}))
    assert keeps["value"] is False and "keeps every physical term" in keeps["note"]


def test_five_and_best_judge_each_alternative_by_the_same_rule():
    """An alternative stream under which gamma = 5 is not worse makes the record fragile,
    one under which it is makes it robust; gamma.best reads each stream's own best."""
    runs = _five_runs({5.0: [0.01, 0.01], 8.0: [0.01, 0.01], 15.0: [1e-4, 1e-4]})
    flips = _five_runs({5.0: [1e-4, 1e-4], 8.0: [2e-4, 2e-4], 15.0: [1e-3, 1e-3]}).assign(stream="every_step")
    sweep = studies.StudySweep(runs, streams=flips)
    out = {r["id"]: r for r in paper.record_sparsity_claims(Recorder("05_sparsity_sweep"), sweep, [5, 8, 15])}
    five, best = out["gamma.five_removes_terms"], out["gamma.best"]
    assert five["status"] == "reproduced" and five["robustness"].startswith("fragile: flips under")
    assert five["alternatives"] == {"the stream 'every step'": {"value": False, "status": "differs"}}
    assert best["value"] == 15.0 and best["samples"] == [15.0, 15.0]
    # best 5 there, not 8 or 10: the verdict stays the same
    assert best["alternatives"]["the stream 'every step'"]["value"] is False
    assert best["robustness"] == "robust" and "5 (0.0001) with the stream 'every step'" in best["note"]
    eight = _five_runs({5.0: [0.01, 0.01], 8.0: [1e-5, 1e-5], 15.0: [1e-4, 1e-4]}).assign(stream="every_step")
    out = {r["id"]: r for r in paper.record_sparsity_claims(
        Recorder("05_sparsity_sweep"), studies.StudySweep(runs, streams=eight), [5, 8, 15])}
    assert out["gamma.best"]["status"] == "differs"
    assert out["gamma.best"]["robustness"] == "fragile: flips under the stream 'every step'"
    same = studies.StudySweep(runs, streams=runs.assign(stream="every_step"))
    out = {r["id"]: r for r in paper.record_sparsity_claims(Recorder("05_sparsity_sweep"), same, [5, 8, 15])}
    assert out["gamma.five_removes_terms"]["robustness"] == "robust"


def test_sweep_streams_filter_the_same_records(tiny_sweep):
    """streams=: the same models on the same truth records under another stream, in the
    sweep's batched call; each row equals the sweep run with that stream as its own."""
    settings = replace(TINY, stream="pmu_interpolated")
    both = studies.sparsity_sweep(["single_stage"], [5, 15], n_seeds=1, settings=settings,
                                  contribution=False, streams=("every_step", "pmu_interpolated"),
                                  progress=False)
    alt = both.streams
    assert set(alt.stream) == {"every_step"} and len(alt) == 2      # the sweep's own stream once
    own = tiny_sweep.runs[tiny_sweep.runs.system == "single_stage"].set_index("gamma")
    for row in alt.itertuples():
        assert getattr(row, studies.ERROR_USED) == pytest.approx(own.loc[row.gamma, studies.ERROR_USED],
                                                                 rel=1e-9)
    assert not np.allclose(both.runs[studies.ERROR_USED], own[studies.ERROR_USED].values)
    table = studies.sparsity.stream_table(both)
    assert list(table.columns) == ["PMU, interpolated (non-causal)", "every step"]
    with pytest.raises(ParameterError, match="streams"):
        studies.sparsity_sweep(["single_stage"], [15], n_seeds=1, settings=TINY, streams=("hourly",),
                               progress=False)


def test_noise_sweep_error_grows_with_sigma():
    res = studies.noise_sweep([0.001, 1.0], n_seeds=1, settings=replace(TINY, t_estimate=0.2),
                         progress=False)
    e = res.runs.set_index("sigma")[studies.ERROR_USED]
    assert not res.runs.diverged.any()
    assert e.loc[1.0] > 3 * e.loc[0.001]
    rec = Recorder("06_noise_sweep")
    out = {r["id"]: r for r in paper.record_noise_claims(rec, res, [0.001, 1.0])}
    assert out["noise.error_grows"]["value"] is True
    assert out["noise.max_error"]["value"] == pytest.approx(e.max())


def test_window_errors_half_open_windows():
    t = np.arange(5) * 0.1
    x = np.ones((5, 2)) * [3.0, 4.0]
    xh = x.copy()
    xh[3:] += [0.0, 0.5]
    w = studies.window_errors(t, x, {"f": xh}, {"a": (0.0, 0.3), "b": (0.3, None),
                                                 "c": (0.2, 0.4)})
    assert w.loc[("f", "a"), "mean_relative_norm"] == 0.0            # 0.3 excluded
    assert w.loc[("f", "b"), "mean_relative_norm"] == pytest.approx(0.1)   # to the end
    assert w.loc[("f", "c"), "mean_relative_norm"] == pytest.approx(0.05)  # 0.2, 0.3
    with pytest.raises(ParameterError, match="two samples"):
        studies.window_errors(t, x, {"f": xh}, {"last": (0.3, 0.4)})       # 0.4 excluded
    with pytest.raises(ParameterError, match="window"):
        studies.window_errors(t, x, {"f": xh}, {"empty": (0.31, 0.32)})


# ------------------------------------------------------------ grid-resistance step
def test_rg_from_model_reads_the_plant():
    p = PVParams().with_(Rg=2.0, Lg=15e-3)
    Rg, Lg = studies.rg_from_model(get_system("single_stage").true_model(p))
    assert Rg == pytest.approx(2.0, rel=1e-12) and Lg == pytest.approx(15e-3, rel=1e-12)
    Rg, Lg = studies.rg_from_model(get_system("two_stage").true_model(p), state="Ioq")
    assert Rg == pytest.approx(2.0, rel=1e-12)


@pytest.fixture(scope="module")
def rg_case():
    return studies.grid_resistance_case("single_stage", t_step=1.0, t_end=2.0, ident_window=0.5,
                                   settings=studies.CaseSettings(stream="every_step"), progress=False)


def test_pmu_rate_measurements_are_interpolated():
    """CaseSettings' default is the paper's stream, PMU samples every 0.01 s interpolated:
    the records' measurements are linear between PMU instants, every-step ones are not."""
    assert studies.CaseSettings().pmu_period == 0.01
    assert studies.CaseSettings().stream == "pmu_interpolated"
    run, y = studies.estimation_record("single_stage", 0, replace(TINY, stream="pmu_interpolated", t_estimate=0.05))
    k = int(round(0.01 / run.dt))
    mid = y[k // 2]
    assert np.allclose(mid, 0.5 * (y[0] + y[k]), rtol=0, atol=1e-9)
    _, y_every = studies.estimation_record("single_stage", 0, TINY)
    assert not np.allclose(y_every[k // 2], 0.5 * (y_every[0] + y_every[k]), rtol=0, atol=1e-3)


def test_reidentification_recovers_new_rg_and_lg(rg_case):
    p1 = PVParams().with_(Rg=2.90)
    Rg, Lg = rg_case.rg_after
    assert Rg == pytest.approx(p1.Rg, rel=0.03)
    assert Lg == pytest.approx(p1.Lg, rel=0.03)
    # and the model before the step had the old value
    assert rg_case.rg_before[0] == pytest.approx(3.5, rel=0.03)


def test_stale_physics_error_exceeds_adaptive_after_the_step(rg_case):
    e = rg_case.errors[studies.ERROR_USED]
    stale = e.loc[("physics, stale Rg", "after re-identification")]
    dd = e.loc[("data-driven, re-identified", "after re-identification")]
    known = e.loc[("physics, Rg known", "after re-identification")]
    assert stale > 3 * dd
    assert stale > 3 * known
    # before the step all three filters agree to within a factor 2
    before = [e.loc[(f, "before the step")] for f in studies.FILTERS]
    assert max(before) < 2 * min(before)


def test_error_readings_by_hand():
    # ||x|| = 5 everywhere, ||e|| = 0.5 on the last two of four steps
    x = np.ones((4, 2)) * [3.0, 4.0]
    xh = x.copy()
    xh[2:] += [0.0, 0.5]
    r = paper.error_readings(x, xh, dt=0.1)
    assert set(r) == set(paper.PAPER_SCALE_READINGS)
    assert r["mean_relative_norm, percent"] == pytest.approx(5.0)
    assert r["peak relative norm, percent"] == pytest.approx(10.0)
    assert r["sum over steps of ||e|| / ||x||"] == pytest.approx(0.2)
    assert r["rms of ||e||"] == pytest.approx(np.sqrt(0.125))
    assert r["integral of ||e||"] == pytest.approx(0.1)
    assert r["sum over steps and states of |e|"] == pytest.approx(1.0)
    # per state: rmse 0 and sqrt(0.125), over mean |x| 3 and 4
    assert r["sum of per-state rmse / mean|x|, percent"] == pytest.approx(100 * np.sqrt(0.125) / 4)
    with pytest.raises(ParameterError, match="dt"):
        paper.error_readings(x, xh, dt=0.0)


def test_paper_scale_table_sets_every_reading_beside_the_paper(rg_case):
    from pvdse_helpers.paper import ledger_index

    led = ledger_index()
    tab = paper.paper_scale_table(rg_case)
    assert list(tab.index) == list(metrics.NORMALISED_ERRORS) + list(paper.PAPER_SCALE_READINGS)
    assert (tab["paper stale"] == led["rg.physics_error"]["paper_value"]).all()
    assert (tab["paper data-driven"] == led["rg.datadriven_error"]["paper_value"]).all()
    # the named definitions are the case's own errors; every reading has the stale filter worse
    e = rg_case.errors.loc[(studies.FILTERS[0], "after the step")]
    for nm in metrics.NORMALISED_ERRORS:
        assert tab.loc[nm, "stale"] == e[nm]
    # every reading but the peak has the stale filter worse; the peak falls in the
    # collection window, where the data-driven filter still runs its old model too
    peak = "peak relative norm, percent"
    assert (tab.drop(index=peak)["ratio"] > 1.3).all()
    assert tab.loc[peak, "ratio"] == pytest.approx(1.0, abs=0.3)
    f = paper.PAPER_SCALE_FACTOR
    inside = lambda v: (v >= 1 / f) & (v <= f)
    assert (tab.near_both == (inside(tab["stale / paper"]) & inside(tab["data-driven / paper"]))).all()
    after = paper.paper_scale_table(rg_case, window="after re-identification")
    assert after.loc[studies.ERROR_USED, "ratio"] > tab.loc[studies.ERROR_USED, "ratio"]
    with pytest.raises(ParameterError, match="window"):
        paper.paper_scale_table(rg_case, window="later")


def test_rg_claims_record_the_scenario_as_run(rg_case):
    rec = Recorder("07_parameter_change")
    out = {r["id"]: r for r in paper.record_rg_claims(rec, rg_case)}
    # the fixture steps at 1 s: a settings claim reports the run's own times, so it differs
    assert out["rg.step"]["value"] == [3.5, 2.9, 1.0] and out["rg.step"]["status"] == "differs"
    assert out["rg.window"]["value"] == [1.0, 1.5]
    assert "none lands" in out["rg.physics_error"]["note"] or "only" in out["rg.physics_error"]["note"]
    assert out["rg.physics_fails_to_track"]["value"] is True
    # every other named error definition is an alternative, judged by the same rule
    from pvdse_helpers.paper import compare, ledger_index

    others = {metrics.ERROR_LABELS[nm] for nm in metrics.NORMALISED_ERRORS if nm != studies.ERROR_USED}
    led = ledger_index()
    for cid in ("rg.physics_error", "rg.datadriven_error", "rg.physics_fails_to_track"):
        alts = out[cid]["alternatives"]
        assert set(alts) == others, cid
        if cid != "rg.physics_fails_to_track":
            assert all(a["status"] == compare(led[cid], a["value"])[0] for a in alts.values())
        flipped = [k for k, a in alts.items() if a["status"] != out[cid]["status"]]
        assert (out[cid]["robustness"] == "robust") == (not flipped), out[cid]["robustness"]


@pytest.fixture(scope="module")
def rg_streams_case():
    """The grid-resistance case with every measurement stream (the paper's interpolated
    one the case's own), on a short single-stage record."""
    from pvdse_helpers.streams import STREAMS

    return studies.grid_resistance_case("single_stage", t_step=1.0, t_end=1.7, ident_window=0.5,
                                        settings=studies.CaseSettings(), streams=STREAMS,
                                        progress=False)


def test_the_batched_filters_equal_the_one_filter_runs(rg_streams_case):
    """three_filters (all streams batched, the model switch as a second call) gives the
    filters of run_filter: the stale model and the re-identified schedule, to rounding."""
    from pvdse_helpers import estimate as est, simulate as sim

    c = rg_streams_case
    st = studies.CaseSettings(stream="pmu_causal")
    scenario = sim.Scenario((sim.Event(t=1.0, kind="param", name="Rg", value=2.9),))
    run, y = studies.estimation_record("single_stage", 0, st, t_end=1.7, scenario=scenario,
                                       excitation=st.ident("single_stage").excitation_for(0),
                                       params=PVParams().with_(Rg=3.5))
    schedule = est.ModelSchedule((0.0, 1.5), (c.model_before, c.model_after))
    dd = studies.run_filter(schedule, run, y, st)
    stale = studies.run_filter(get_system("single_stage").true_model(PVParams().with_(Rg=3.5)), run, y, st)
    got = c.stream_estimates["pmu_causal"]
    assert np.allclose(got[studies.FILTERS[2]], dd.x, rtol=1e-12, atol=1e-9)
    assert np.allclose(got[studies.FILTERS[0]], stale.x, rtol=1e-12, atol=1e-9)
    # the case's own estimates are its stream's
    assert c.stream == "pmu_interpolated"
    assert c.estimates is c.stream_estimates["pmu_interpolated"]


def test_every_stream_is_in_the_stream_tables(rg_streams_case):
    """A chapter's stream table that lost a stream fails here."""
    from pvdse_helpers.streams import STREAMS
    from pvdse_helpers.studies import grid_resistance as gr

    errs = gr.stream_seed_errors("single_stage", [0], first=rg_streams_case, progress=False)
    assert list(dict.fromkeys(errs.index.get_level_values("stream"))) == list(STREAMS)
    assert set(errs.index.get_level_values("filter")) == set(studies.FILTERS)
    assert set(errs.columns) == set(rg_streams_case.windows)
    summary = paper.rg_stream_summary(rg_streams_case, errs)
    assert list(summary.index) == list(STREAMS)
    # the measured states re-identify the same model whatever the stream: the stream
    # only changes what the filters see
    assert (errs.xs("before the step", axis=1) > 0).all()
    with pytest.raises(ParameterError, match="streams"):
        studies.grid_resistance_case("single_stage", t_step=1.0, t_end=1.7, streams=["every_step", "every_step"],
                                     progress=False)
    with pytest.raises(ParameterError, match="stream"):
        studies.grid_resistance_case("single_stage", t_step=1.0, t_end=1.7, streams=["pmu_sometimes"],
                                     progress=False)


def _errors_frame(values):
    """A stream_seed_errors frame from ``{(seed, stream): (stale, known, dd) after
    re-identification}``, every other window 1."""
    import pandas as pd

    rows = []
    for (seed, stream), trio in values.items():
        for f, v in zip(studies.FILTERS, trio):
            rows.append({"seed": seed, "stream": stream, "filter": f, "before the step": 1.0,
                         "collection window": 1.0, "after re-identification": v, "after the step": v})
    return pd.DataFrame(rows).set_index(["seed", "stream", "filter"])


def test_contrast_table_by_hand():
    from pvdse_helpers.studies import grid_resistance as gr

    errs = _errors_frame({(0, "every_step"): (4.0, 1.0, 2.0), (1, "every_step"): (6.0, 1.0, 2.0)})
    con = gr.contrast_table(errs)
    assert con.loc[(0, "every_step"), "stale / data-driven, after re-identification"] == 2.0
    assert con.loc[(1, "every_step"), "stale / data-driven, after re-identification"] == 3.0
    assert con.loc[(1, "every_step"), "data-driven / Rg known, after re-identification"] == 2.0
    assert con.loc[(0, "every_step"), "data-driven after re-identification / before the step"] == 2.0


def test_rg_tracking_verdict_at_the_rule_limit(rg_streams_case):
    """The stale filter loses track when its error after re-identification is more than
    twice the data-driven one's (the seeds' mean), on the case's stream; a stream that
    flips it makes the record fragile."""
    rec = Recorder("07_parameter_change")
    at = _errors_frame({(0, "pmu_interpolated"): (2.0, 1.0, 1.0), (1, "pmu_interpolated"): (2.0, 1.0, 1.0),
                        (0, "every_step"): (2.1, 1.0, 1.0), (1, "every_step"): (2.1, 1.0, 1.0)})
    out = {r["id"]: r for r in paper.record_rg_claims(rec, rg_streams_case, seed_errors=at)}
    r = out["rg.physics_fails_to_track"]
    assert r["value"] is False and r["status"] == "differs"        # exactly 2: not more than twice
    assert r["samples"] == [2.0, 2.0]
    assert r["alternatives"]["every step"]["value"] is True
    assert r["robustness"].startswith("fragile") and "every step" in r["robustness"]
    assert "2 seeds" in r["quantity"]
    above = _errors_frame({(0, "pmu_interpolated"): (2.01, 1.0, 1.0), (0, "every_step"): (2.5, 1.0, 1.0)})
    r = {x["id"]: x for x in paper.record_rg_claims(rec, rg_streams_case, seed_errors=above)}
    assert r["rg.physics_fails_to_track"]["value"] is True
    # no stream flips it (the other error definitions, also alternatives, come from the
    # case's own run, not from these made-up errors)
    assert "every step" not in r["rg.physics_fails_to_track"]["robustness"]
    # the data-driven filter tracks up to twice its error before the step, not beyond
    # (its re-identified Rg and Lg within 5 %, the same model on every stream)
    Rg, Lg = rg_streams_case.rg_after
    assert abs(Rg - 2.9) / 2.9 <= 0.05 and abs(Lg - PVParams().Lg) / PVParams().Lg <= 0.05
    lim = _errors_frame({(0, "pmu_interpolated"): (5.0, 1.0, 2.0), (0, "every_step"): (5.0, 1.0, 2.01)})
    tr = {x["id"]: x for x in paper.record_rg_claims(rec, rg_streams_case, seed_errors=lim)}["rg.datadriven_tracks"]
    assert tr["value"] is True and tr["status"] == "reproduced"
    assert tr["alternatives"]["every step"]["value"] is False
    assert tr["robustness"].startswith("fragile: flips under every step")
    with pytest.raises(ParameterError, match="seed_errors"):
        paper.record_rg_claims(rec, rg_streams_case, seed_errors=_errors_frame({(0, "every_step"): (1, 1, 1)}))


def test_reidentification_without_excitation_fails():
    study = studies.reidentification_study("single_stage", levels=(0.0, 1.0), t_step=0.5, ident_window=0.4,
                                           settings=studies.CaseSettings(stream="every_step"),
                                           progress=False)
    none = study[study.level == 0.0]
    full = study[(study.level == 1.0) & (study.source == "measured states")].iloc[0]
    assert (none.n_missing > 0).all() and none.cond.min() > 1e10
    assert full.Rg_rel_error < 0.03 and full.n_missing == 0
    stale = study[(study.level == 1.0) & (study.source != "measured states")].iloc[0]
    assert stale.Rg_rel_error > full.Rg_rel_error     # estimates carry the stale model
    # what the failure costs: on an excited record of the new plant, the model from the
    # quiet window estimates worse than even the stale physics, the excited one far better
    assert (none.filter_error > 3 * none.stale_filter_error).all()
    assert full.filter_error < full.stale_filter_error / 3


# ------------------------------------------------------------ notebooks, fast mode
@pytest.mark.parametrize("name", ["05_sparsity_sweep", "06_noise_sweep", "07_parameter_change"])
def test_fast_build_keeps_the_papers_settings(name, real_book):
    """Read from the session's one fast build of the book (the ``real_book`` fixture),
    not from a second run of the chapter: its claims are its own, fast mode shortens
    horizons and seeds but never the paper's settings (the settings claims hold in the
    fast build as in the full one), and it drew its figures."""
    import nbformat

    paths, res = real_book
    assert name not in {r.name for r in res.failed}
    records = json.loads((paths.executed / f"{name}.claims.json").read_text())
    prefix = {"05_sparsity_sweep": "gamma.", "06_noise_sweep": "noise.",
              "07_parameter_change": "rg."}[name]
    assert records and all(r["id"].startswith(prefix) for r in records)
    settings_ids = {"gamma.set", "gamma.system", "noise.sigma_set", "rg.step", "rg.window"}
    status = {r["id"]: r["status"] for r in records}
    assert settings_ids & set(status)
    assert {i: status[i] for i in settings_ids & set(status)} == {
        i: "reproduced" for i in settings_ids & set(status)}
    nb = nbformat.read(str(paths.executed / f"{name}.ipynb"), as_version=4)
    assert nb.metadata["papermill"]["parameters"].get("fast") is True
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
                 for o in c.get("outputs", []))
    assert images >= 2


# ------------------------------------------------------------ chapter 04's runs
def _cfg04(**kw):
    from types import SimpleNamespace

    base = dict(dt=1e-4, R_var=1e-2, pmu_period=0.01, init_error=0.05, pv_step_time=0.01,
                pv_step_factor=0.75, excite=False, seed=0)
    base.update(kw)
    return SimpleNamespace(**base)


def test_estimation_truth_measurements_and_initial_estimate():
    from pvdse_helpers.studies import estimation as study

    cfg, P = _cfg04(), PVParams()
    res = study.truth_run(cfg, P, "single_stage", 0.02, 0.0, seed=3)
    k = np.searchsorted(res.t, 0.01)
    Ipv = res.u[:, get_system("single_stage").inputs.index("Ipv")]
    assert Ipv[-1] < 0.9 * Ipv[0]                     # the PV step inside the horizon
    late = study.truth_run(_cfg04(pv_step_time=1.0), P, "single_stage", 0.02, 0.0, seed=3)
    assert np.allclose(late.u[k:, get_system("single_stage").inputs.index("Ipv")], Ipv[0])
    y = study.measurements(cfg, res, seed=3, stream="every_step")
    y2 = study.measurements(cfg, res, seed=3, stream="every_step")
    assert y.shape == (len(res.t), 3) and np.array_equal(y, y2)          # seeded
    noise = y - res.x[:, [4, 5, 6]]
    assert 0.05 < noise.std() < 0.2                                      # R_var = 1e-2: std 0.1
    yp = study.measurements(cfg, res, seed=3, stream="pmu_interpolated")
    assert yp.shape == y.shape and np.abs(np.diff(yp - res.x[:, [4, 5, 6]], axis=0)).max() < np.abs(
        np.diff(noise, axis=0)).max()                                   # interpolation smooths
    x0, P0 = study.initial_estimate(cfg, res)
    assert np.allclose(x0, 1.05 * res.x[0])
    assert np.allclose(np.diag(P0), (0.05 * np.abs(res.x[0])) ** 2 + 1.0)


def test_consistency_runs_batched_equal_filterpy_and_name_a_diverged_filter():
    """The consistency runs (one run_ukf_batch call per system on numba) give the NEES and
    NIS of one filterpy run per filter (engines equal to 1e-9, tests/test_estimate.py);
    with a diverging model the batch falls back to one run each, names every diverged
    run and keeps the others."""
    from types import SimpleNamespace

    from pvdse_helpers import estimate as est
    from pvdse_helpers.features import FeatureModel
    from pvdse_helpers.studies import estimation as study

    P, S = PVParams(), get_system("single_stage")
    true = S.true_model(P)
    settings = est.UKFSettings(dt=1e-4, R=1e-2, Q=1e-4)
    cfg = _cfg04(n_seeds=2, consistency_horizon=0.02, q_filter=1e-4, engine="numba")
    fits = {"single_stage": SimpleNamespace(model=FeatureModel(true.features, 1.01 * true.xi))}
    cons, t, table, diverged = study.consistency_runs(cfg, P, fits, settings)
    cons_fp, _, table_fp, _ = study.consistency_runs(_cfg04(**{**vars(cfg), "engine": "filterpy"}),
                                                     P, fits, settings)
    assert diverged == [] and len(t) == 201 and table.runs.tolist() == [2, 2]
    for key in cons:
        for q in ("nees", "nis"):
            np.testing.assert_allclose(cons[key][q], cons_fp[key][q], rtol=1e-9, atol=0)
    assert not np.allclose(cons[("single_stage", "data-driven")]["nees"],
                           cons[("single_stage", "physics")]["nees"])        # each its own model

    wild = {"single_stage": SimpleNamespace(model=FeatureModel(true.features, 1e6 * true.xi))}
    cons_w, _, table_w, diverged_w = study.consistency_runs(cfg, P, wild, settings)
    assert len(diverged_w) == 2 and all(d.startswith("single_stage, data-driven, seed ") for d in diverged_w)
    assert table_w.set_index("filter").runs.to_dict() == {"data-driven": 0, "physics": 2}
    np.testing.assert_allclose(cons_w[("single_stage", "physics")]["nees"],
                               cons[("single_stage", "physics")]["nees"], rtol=1e-12, atol=0)
