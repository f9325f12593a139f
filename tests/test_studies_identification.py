"""The identification studies: their tables, at small sizes."""
import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.studies import identification_choices as si
from pvdse_helpers.identify import ESTIMATION_EXCITATION
from pvdse_helpers.validation import ParameterError


def test_variant_record_noise_and_truth():
    x, run, truth, st = si.variant_record("single_50hz", seed=3, ident_noise_std=0.5, ident_window=0.05)
    assert x.shape == run.x.shape == (501, 7)
    assert np.std(x - run.x) == pytest.approx(0.5, rel=0.05)
    assert truth.coefficient("I1q", "I1d") == pytest.approx(2 * np.pi * 50)


def test_selection_study_table_on_the_stiff_plant():
    """Over seeds 0-2 (one of them, seed 0, a record the contribution rule misses:
    tests/test_selection.py), the rule is exact on most draws and Algorithm 1 at gamma 15
    deletes true terms on every one."""
    df = si.selection_study(variants=["single_stiff_ac"], seeds=(0, 1, 2),
                            rules=("contribution", "stls_gamma15"), progress=False)
    assert sorted(set(df.rule)) == ["contribution", "stls_gamma15"] and len(df) == 6
    c, g = df[df.rule == "contribution"], df[df.rule == "stls_gamma15"]
    assert (c.exact & (c.max_rel_error < 0.05)).sum() >= 2
    assert (~g.exact & (g.missing > 0)).all()


def test_derivative_study_savgol_rows():
    df = si.derivative_study(noise_stds=(0.01, 1.0), methods=("savgol",), ident_window=0.2,
                             progress=False)
    assert list(df.ident_noise_std) == [0.01, 1.0]
    assert (df.seconds > 0).all()
    # at noise 0.01 the exact support; a hundred times more noise is worse
    assert df.exact.iloc[0] and df.max_rel_error.iloc[0] < 0.05
    assert df.max_rel_error.iloc[1] > df.max_rel_error.iloc[0]


def test_decomposition_single_pass_against_refit_on_the_estimation_excitation():
    dec = si.decomposition_study(excitations={"estimation": ESTIMATION_EXCITATION},
                                 methods=("single", "stls"), noise_stds=(0.1,),
                                 savgol_windows=(51,), progress=False)
    df = dec.summary
    t2 = df[df.table == "table2"].set_index("method")
    assert t2.loc["stls", "agree"] == t2.loc["stls", "entries"] == 29
    assert t2.loc["single", "agree"] < t2.loc["stls", "agree"]
    assert t2.loc["contribution", "exact"]
    assert (df.vcd_std > 15).all()          # the estimation excitation: Vcd std about 18 V
    # the per-entry table holds every printed entry of each fit, and its counts are the summary's
    e = dec.entries
    per_fit = e.groupby(["method", e.id.str.split(".").str[0]])["agree"].sum()
    for r in df.itertuples():
        assert per_fit.loc[(r.method, r.table)] == r.agree


@pytest.mark.parametrize("call, name", [
    (lambda: si.selection_study(variants=["nope"]), "variants"),
    (lambda: si.selection_study(rules=("aic",)), "rules"),
    (lambda: si.selection_study(ident_noise_std=-1), "ident_noise_std"),
    (lambda: si.derivative_study(methods=("fft",)), "methods"),
    (lambda: si.derivative_study(noise_stds=(20.0,)), "noise_stds"),
    (lambda: si.decomposition_study(savgol_windows=(20,)), "savgol_windows"),
    (lambda: si.variant_record("single_50hz", seed=-1), "seed"),
])
def test_bad_parameters_are_named_before_any_simulation(call, name):
    with pytest.raises(ParameterError, match=name):
        call()


@pytest.fixture(scope="module")
def short_chapter():
    """Chapter 02's configuration on a short record (two noise draws of one excitation),
    its record and its fits."""
    from pvdse_helpers.config import configure
    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems import PVParams

    cfg = configure("02_identification", {"ident_window": 0.06, "settle": 0.02, "n_excitation_draws": 1,
                                          "n_noise_draws": 2})
    res, unit_noise, x_noisy = study.identification_record(cfg, PVParams())
    fits = study.table_fits(cfg, res, x_noisy, [8, 15])
    return cfg, res, unit_noise, fits


def test_table_draws_reuse_the_chapters_fits_and_draw_new_noise(short_chapter):
    from pvdse_helpers.seeding import PURPOSES
    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems import PVParams

    cfg, res, unit_noise, fits = short_chapter
    assert study.draws(cfg) == [(cfg.seed, cfg.noise_seed), (cfg.seed, cfg.noise_seed + 1)]
    out = study.table_draws(cfg, PVParams(), res, unit_noise, fits)
    assert set(out) == {(0, n, m, g) for n in (1, 2) for m in ("single", "stls") for g in (8, 15)}
    assert out[0, 1, "single", 8] is fits[8] and out[0, 1, "single", 15] is fits[15]   # not fitted again
    # the second noise seed is another draw: other least squares
    assert not np.allclose(out[0, 2, "single", 8].xi_lstsq, fits[8].xi_lstsq)
    again = study.chapter_settings(cfg, 8, method="single").identify(
        res.x + cfg.ident_noise_std * np.random.default_rng(
            np.random.SeedSequence(2, spawn_key=(PURPOSES["ident_noise"],))).standard_normal(res.x.shape),
        res.u, cfg.dt,
        fits[8].model.state_names, fits[8].model.input_names, compute_cond=False)
    assert np.allclose(out[0, 2, "single", 8].xi_lstsq, again.xi_lstsq)


def test_decomposition_on_the_chapters_own_draw(short_chapter):
    """Given the chapter's record and noise draw, the decomposition's set-up at the chapter's
    settings is the chapter's own fit (the old study drew its own noise: 26/24 against 23/22)."""
    from pvdse_helpers.paper import load_ledger, paper_summary
    from pvdse_helpers.studies import identification as study

    cfg, res, unit_noise, fits = short_chapter
    exc = study.chapter_settings(cfg, 8).excitation
    dec = si.decomposition_study(excitations={"this chapter's": exc}, methods=("single",),
                                 noise_stds=(cfg.ident_noise_std,), savgol_windows=(cfg.savgol_window,),
                                 seed=cfg.seed, records={"this chapter's": res}, unit_noise=unit_noise,
                                 progress=False)
    ledger = load_ledger()
    got = dec.summary[dec.summary.method == "single"].set_index("table").agree
    for table, g in (("table1", 8), ("table2", 15)):
        assert got[table] == paper_summary(fits[g], ledger, table)["agree"]


def test_two_stage_study_gives_the_facts_the_chapter_states():
    """The two-stage study (moved out of chapter 02's page): one record per excitation and
    library at gamma 15 and 30, and the facts the prose reads computed from its rows."""
    import pandas as pd

    from pvdse_helpers.studies import identification as study

    from pvdse_helpers.config import configure

    cfg = configure("02_identification", {"n_seeds": 1})
    gamma_table = pd.DataFrame({"data": [f"noise std {cfg.ident_noise_std:g}"] * 2, "gamma": [15, 30],
                                "spurious": [2, 3]})
    out = study.two_stage_study(cfg, gamma_table, {"single": "single pass", "stls": "re-fit"})
    res, facts = out["results"], out["facts"]
    assert list(out["excitations"]) == ["this chapter's", "duty dither x5", "Vpv x3", "Vcd/Vcq x3, grid x3",
                                        "estimation set-up"]
    own = res[res.library == cfg.two_stage_library]
    assert facts["n_fits_two"] == len(own) == 5 * 2
    assert facts["n_rec_lib"] == int(own.recovered.sum())
    assert facts["rec_verdict"].startswith("every excitation") == (facts["n_rec_lib"] == facts["n_fits_two"])
    assert facts["gamma_single_stage"].endswith("γ = 30 keeps 3 spurious terms and γ = 15 keeps 2")
    assert facts["d_std_own"] == pytest.approx(own[own.excitation == "this chapter's"].d_std.mean())
    assert {"Vod_std_est", "est_vs_tables", "spur15_lib", "spur30_lin_d", "err_ac", "vod_std_vpv",
            "gamma_verdict"} <= set(facts)


@pytest.fixture(scope="module")
def support_table():
    """Chapter 02's coefficient-support table on a shorter record (0.15 s) of the
    estimation set-up, 20 resamples, and the fit it describes."""
    from pvdse_helpers.config import configure
    from pvdse_helpers.identify import ESTIMATION_DEFAULTS, identify_system
    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems import PVParams

    cfg = configure("02_identification", {})
    s = ESTIMATION_DEFAULTS["single_stage"].with_(ident_window=0.15, settle=0.05)
    table = study.coefficient_support(cfg, PVParams(), settings=s, n_models=20)
    fit, _ = identify_system("single_stage", settings=s, seed=cfg.seed)
    return table, fit


def test_coefficient_support_lists_the_kept_terms_and_flags_the_weak(support_table):
    from pvdse_helpers.studies.identification import SUPPORT_MIN_INCLUSION

    table, fit = support_table
    assert list(table.columns) == ["state", "feature", "value", "low", "high", "inclusion", "weak"]
    assert len(table) == int(fit.support.sum())
    for r in table.itertuples():
        assert r.value == fit.model.coefficient(r.feature, r.state) != 0
        assert r.low <= r.high and 0 < r.inclusion <= 1
    assert (table.weak == (table.inclusion < SUPPORT_MIN_INCLUSION)).all()
    # the rows follow the states' order, equation by equation
    order = [fit.model.state_names.index(s) for s in table.state]
    assert order == sorted(order)


@pytest.mark.parametrize("kwargs, name", [(dict(min_inclusion=1.5), "min_inclusion"),
                                          (dict(n_models=3), "n_models")])
def test_coefficient_support_names_a_bad_parameter_before_simulating(kwargs, name):
    from pvdse_helpers.config import configure
    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems import PVParams

    with pytest.raises(ParameterError, match=name):
        study.coefficient_support(configure("02_identification", {}), PVParams(), **kwargs)


def test_setup_facts_state_the_set_up_and_the_threshold_arithmetic():
    from pvdse_helpers.config import configure
    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems import PVParams

    P = PVParams()
    facts = study.setup_facts(configure("02_identification", {}), P)
    assert facts["ident_noise_std"] == "0.1" and facts["method"] == "single pass (as printed)"
    assert facts["sweep_levels"] == "0, 0.003, 0.01, 0.03, 0.1, 0.3"          # 0.1 among them
    assert (2 * np.pi * facts["f_lc"]) ** 2 * P.Lc * P.Cf == pytest.approx(1.0)
    assert facts["w0_over_8"] * 8 == pytest.approx(P.w0) and facts["inv_cf_over_8"] * 8 * P.Cf == pytest.approx(1.0)
    # the gammas at which w0 falls below 1/Cf / gamma and 1/L below w0 / gamma
    assert facts["gamma_w0"] == pytest.approx((1 / P.Cf) / P.w0) and facts["gamma_inv_l"] == pytest.approx(P.w0 / (1 / P.Lc))
    other = study.setup_facts(configure("02_identification", {"ident_noise_std": 0.05, "method": "stls"}), P)
    assert other["sweep_levels"].endswith("0.3 (plus the chapter's 0.05)") and other["method"] == "re-fitted (STLS)"



def test_record_facts_and_moments_read_the_record(short_chapter):
    from pvdse_helpers.studies import identification as study

    _, res, _, _ = short_chapter
    facts = study.record_facts(res)
    assert facts == {"Vdc_mean": pytest.approx(res.x[:, 6].mean()), "Vod_mean": pytest.approx(res.x[:, 4].mean())}
    moments = study.record_moments(res)
    assert list(moments.index) == ["mean", "std"]
    assert list(moments.columns) == list(res.state_names) + list(res.input_names)
    assert moments.loc["std", "Vdc"] == pytest.approx(round(res.x[:, 6].std(), 3))



def test_library_and_break_facts():
    import pandas as pd

    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems import PVParams

    cond = pd.DataFrame({"library": ["linear", "paper"], "features": [13, 471]})
    facts = study.library_facts(cond)
    # 7 states and 6 inputs, w0 constant: 12 variables, C(15, 3) - 1 monomials up to degree 3
    assert facts == {"n_paper_features": 471, "n_monomials": 454, "n_varying": 12}
    P2 = PVParams(**study.BREAK_PARAMS)
    facts = study.break_facts(P2)
    assert facts["p2_L_mH"] == pytest.approx(15) and facts["p2_Cf_uF"] == pytest.approx(150)
    assert facts["p2_15w0"] == pytest.approx(15 * P2.w0) and facts["p2_ratio"] == pytest.approx(P2.w0 * 15e-3)
    assert study.break_words(P2).startswith("this parameter set, exact: 1/Cf = 6666.7, ")



@pytest.mark.parametrize("fast", [False, True])
def test_the_chapters_decomposition_takes_its_record_noise_and_settings(monkeypatch, short_chapter, fast):
    from pvdse_helpers.config import configure
    from pvdse_helpers.studies import identification as study

    _, res, unit_noise, _ = short_chapter
    monkeypatch.setattr(study, "decomposition_study", lambda **kw: kw)     # the arguments it is given
    cfg = configure("02_identification", {"fast": fast, "ident_noise_std": 0.2, "savgol_window": 31})
    kw = study.chapter_decomposition(cfg, res, unit_noise, ledger="the ledger")
    assert kw["excitations"] == {"weak": si.WEAK_EXCITATION,
                                 "this chapter's": study.chapter_settings(cfg, 8).excitation}
    assert kw["noise_stds"] == ((0.2,) if fast else [0.01, 0.2])
    assert kw["savgol_windows"] == ((31,) if fast else [21, 31])
    assert kw["records"]["this chapter's"] is res and kw["unit_noise"] is unit_noise
    assert kw["ledger"] == "the ledger" and kw["seed"] == cfg.seed



def test_exact_support_and_selection_facts():
    import pandas as pd

    from pvdse_helpers.studies import identification as study
    from pvdse_helpers.systems.variants import VARIANTS

    sel = pd.DataFrame({"variant": ["a", "b", "c"] * 2, "rule": ["contribution"] * 3 + ["stls_gamma15"] * 3,
                        "exact": [True, True, False, False, True, False]})
    exact = study.exact_support(sel)
    assert exact.loc["contribution"].tolist() == [2, 3] and exact.loc["stls_gamma15"].tolist() == [1, 3]
    facts = study.selection_facts(sel)
    assert facts["n_plants"] == 3 and facts["n_exact_contribution"] == 2 and facts["n_exact_stls15"] == 1
    assert facts["f_variant"] * 2 * np.pi == pytest.approx(VARIANTS["single_50hz"].params.w0)



def test_support_facts_count_the_flagged_terms():
    import pandas as pd
    from pvdse_helpers.studies import identification as study

    support = pd.DataFrame({"inclusion": [1.0, 0.85, 0.95], "weak": [False, True, False]})
    facts = study.support_facts(support)
    assert facts["n_support_terms"] == 3 and facts["n_weak_terms"] == 1
    assert facts["lowest_inclusion"] == 0.85
    assert (facts["support_low_pct"], facts["support_high_pct"]) == tuple(100 * q for q in study.SUPPORT_QUANTILES)


def test_a_decomposition_fit_counts_its_support_warnings_and_passes_the_others():
    """The selection's warnings on a decomposition fit go into its row (and the table),
    not onto the chapter's stderr; any other warning still reaches the caller."""
    import warnings
    from types import SimpleNamespace

    from pvdse_helpers import identify as idf
    from pvdse_helpers.studies import identification_choices as ic
    from pvdse_helpers.tables.identification import decomposition_table

    class Setting:
        def identify(self, *a, **k):
            warnings.warn("equation dx/dt: unsupported", idf.UnsupportedModelWarning)
            warnings.warn("equation dy/dt: support", idf.SupportWarning)
            warnings.warn("something else", UserWarning)
            return "fit"

    run = SimpleNamespace(u=None, dt=1.0)
    truth = SimpleNamespace(state_names=[], input_names=[])
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        assert ic._flagged_fit(Setting(), None, run, truth) == ("fit", 2)
    assert [str(w.message) for w in seen] == ["something else"]
    rows = pd.DataFrame([dict(excitation="e", ident_noise_std=0.1, savgol_window=5, method="single",
                              table=t, agree=a, entries=29, flagged=f)
                         for t, a, f in (("table1", 20, 2), ("table2", 10, 1))])
    view = decomposition_table(rows).data
    assert view["equations flagged as unsupported"].tolist() == [3]
