"""Tests of the chapter claim rules of pvdse_helpers.paper (identification, estimation):
each rule records the status its criterion gives, on made-up or exact inputs."""
import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.paper import Recorder, load_ledger
from pvdse_helpers.paper import identification as ident_rules
from pvdse_helpers.paper import tables as paper_tables
from pvdse_helpers.systems import PVParams, get_system


@pytest.fixture(scope="module")
def exact():
    S = get_system("single_stage")
    return S, S.true_model(PVParams())


def test_threshold_removals_and_rule_on_the_exact_model(exact):
    S, model = exact
    removed8 = ident_rules.threshold_removals(model, 8)
    assert removed8 and all(" in d" in r for r in removed8)
    assert ident_rules.threshold_removals(model, 15) == []
    assert ident_rules.threshold_removals(model, 1e6) == []
    assert len(ident_rules.threshold_removals(model, 1.0001)) > len(removed8)
    # the printed max(Xi(:, j)) takes +38.17 in dI1q/dt and dIoq/dt: gamma 8 keeps their 1/L terms
    printed8 = ident_rules.threshold_removals(model, 8, absolute=False)
    assert set(printed8) < set(removed8)
    assert set(removed8) - set(printed8) == {"Vcq in dI1q/dt", "Vgq in dIoq/dt", "Voq in dI1q/dt",
                                             "Voq in dIoq/dt"}


def test_threshold_rule_is_a_corrected_typo_checked_on_the_papers_own_columns(exact):
    """Algorithm 1 prints mu_j = max(Xi(:, j)); on the paper's printed columns that keeps
    grey cells of dI1q/dt, dIoq/dt (Table 1) and dVdc/dt (Table 2), while the largest
    absolute value gives every mark: the record is 'corrected', the printed reading shown
    as the alternative that flips it."""
    S, model = exact
    ledger = load_ledger()
    assert ident_rules.rule_on_printed_tables(ledger) == []
    wrong = ident_rules.rule_on_printed_tables(ledger, absolute=False)
    assert {w[0] for w in wrong} == {"table1.x6.dx2", "table1.u2.dx2", "table1.x2.dx4", "table1.x6.dx4",
                                     "table1.u4.dx4", "table2.x2.dx4", "table2.x7.dx7"}
    assert all(not kept for _, _, kept, _ in wrong)          # every one a grey cell the printed rule keeps
    by = {w[0]: w for w in wrong}
    assert by["table2.x7.dx7"][3] == pytest.approx(166.66)    # the signed max of dVdc/dt
    assert by["table1.x6.dx2"][3] == pytest.approx(38.17)
    r = ident_rules.record_threshold_rule(Recorder("02_identification"), model, ledger, S.inputs)
    assert r["status"] == "corrected" and r["value"] is True
    assert r["alternatives"]["max(Xi(:, j)) as printed"] == {"value": False, "status": "differs"}
    assert r["robustness"].startswith("fragile")
    assert "contradicts 0 of 58" in r["note"] and "contradicts 7 of them" in r["note"]
    assert "table2.x7.dx7 15.31 kept with max 166.66" in r["note"]


def test_threshold_readings_give_the_tables_and_facts_of_both_readings(exact):
    _, model = exact
    ledger = load_ledger()
    r = ident_rules.threshold_readings(model, ledger)
    assert r["removed"] == {g: ident_rules.threshold_removals(model, g) for g in (8, 15)}
    assert r["removed_printed"][8] == ident_rules.threshold_removals(model, 8, absolute=False)
    assert r["printed_wrong"] == ident_rules.rule_on_printed_tables(ledger, absolute=False)
    f = r["facts"]
    assert f["printed_kept_exact"] == "Vcq in dI1q/dt, Vgq in dIoq/dt, Voq in dI1q/dt, Voq in dIoq/dt"
    assert (f["printed_wrong_n"], f["abs_wrong_n"], f["printed_cells"]) == (7, 0, 58)
    eqs = f["printed_wrong_eqs"].split(", ")
    assert sorted(eqs) == ["dI1q/dt of Table 1", "dIoq/dt of Table 1", "dIoq/dt of Table 2", "dVdc/dt of Table 2"]
    # at a gamma where both readings remove the same terms, the printed one keeps nothing more
    same = ident_rules.threshold_readings(model, ledger, gammas=(8, 1e6))
    assert same["removed"][1e6] == [] and same["facts"]["printed_kept_exact"] == f["printed_kept_exact"]


def test_unprinted_spurious_terms_are_neither_printed_nor_the_plants(exact):
    from types import SimpleNamespace

    S, model = exact
    xi = model.xi.copy()
    i, j = model.features.names.index("Ipv"), S.states.index("I1d")     # no Ipv term in dI1d/dt
    assert model.xi[i, j] == 0
    xi[i, j] = 12.345678
    fit = SimpleNamespace(features=model.features, model=type(model)(model.features, xi))
    printed = pd.DataFrame({"feature": ["I1d"], "state": ["I1d"]})
    assert ident_rules.unprinted_spurious(fit, printed, model) == ["Ipv in dI1d/dt = 12.35"]
    printed = pd.DataFrame({"feature": ["Ipv"], "state": ["I1d"]})      # printed: not counted
    assert ident_rules.unprinted_spurious(fit, printed, model) == []


def test_draw_facts_and_noise_sweep_words():
    from pvdse_helpers.config import configure
    from pvdse_helpers.paper import draw_spread

    counts = pd.DataFrame([dict(table=t, method=m, excitation_seed=k // 2, noise_seed=1 + k % 2, agree=a,
                                entries=29)
                           for t in ("table1", "table2") for m, per in (("single", [16, 25, 20, 18]),
                                                                        ("stls", [29, 28, 29, 27]))
                           for k, a in enumerate(per)])
    own = pd.DataFrame({"agree": [16, 21]}, index=["table1", "table2"])
    cfg = configure("02_identification", {"n_excitation_draws": 2, "n_noise_draws": 2})
    f = ident_rules.draw_facts(cfg, draw_spread(counts), own)
    assert (f["n_draws"], f["n_exc_draws"], f["n_noise_draws"]) == (4, 2, 2)
    assert (f["t1_single_low"], f["t1_single_high"], f["t2_stls_low"], f["t2_stls_high"]) == (16, 25, 27, 29)
    assert (f["t1_entries"], f["t1_own"], f["t2_own"]) == (29, 16, 21)
    assert (f["t1_single_span"], f["t2_stls_span"]) == ("16 to 25", "27 to 29")
    one = counts.assign(agree=29)                          # every draw agrees alike: one number
    assert ident_rules.draw_facts(cfg, draw_spread(one), own)["t1_single_span"] == "29"
    agree = pd.DataFrame({0.0: [True, True], 0.1: [True, False]})
    text = ident_rules.noise_sweep_words(agree, [0.0, 0.1], 0.1)
    assert text.splitlines() == ["every printed entry of both tables agrees at noise std: 0",
                                 "at this chapter's noise std 0.1: 1 of 2 agree"]
    none = pd.DataFrame({0.0: [True, False], 0.1: [False, False]})
    assert ident_rules.noise_sweep_words(none, [0.0, 0.1], 0.0).splitlines() == [
        "every printed entry of both tables agrees at noise std: none of the levels",
        "at this chapter's noise std 0: 1 of 2 agree"]


def test_record_library_follows_the_recovery_table():
    cond = pd.DataFrame({"library": ["paper"], "cond_raw": [1e20]})
    none = pd.DataFrame({"data": ["a", "a", "b"], "recovers": [False, False, False]})
    r = ident_rules.record_library(Recorder("02_identification"), none, cond, 0.1, "linear+rational")
    assert r["status"] == "differs" and "no variant recovers" in r["note"] and "1.0e+20" in r["note"]
    some = none.assign(recovers=[False, True, False])
    r = ident_rules.record_library(Recorder("02_identification"), some, cond, 0.1, "linear+rational")
    assert r["status"] == "reproduced" and "recovered on: a" in r["note"]
    assert ident_rules.library_words(some).splitlines() == [
        "paper library, a: a variant recovers the table",
        "paper library, b: no variant (raw or conditioned, single or STLS) recovers Table 1 or Table 2"]


def _cmp(final8, final15):
    c1 = pd.DataFrame({"id": ["table1.x1.dx2", "table1.x2.dx1"], "feature": ["I1d", "I1q"],
                       "state": ["I1q", "I1d"], "paper": [1.0, 2.0], "paper_kept": [False, False],
                       "lstsq": [0.5, 0.6], "value": final8, "kept": [v != 0 for v in final8],
                       "agree": [v == 0 for v in final8]})
    c2 = c1.assign(id=c1.id.str.replace("table1", "table2"), value=final15)
    return {"table1": c1, "table2": c2}


def test_spurious_cells_and_their_rule(exact):
    _, model = exact
    # a reference with no term at either cell: both count as spurious
    empty = type(model)(model.features, np.zeros_like(model.xi))
    cmp = _cmp([0.0, 0.0], [0.0, 0.0])
    tab = ident_rules.spurious_cells(cmp, empty)
    assert list(tab.id) == ["table1.x1.dx2", "table1.x2.dx1"]
    tab = ident_rules.spurious_cells(_cmp([0.0, 0.3], [0.0, 0.0]), empty)
    assert list(tab["final gamma 8"]) == [0.0, 0.3] and list(tab["final gamma 15"]) == [0.0, 0.0]
    # the exact plant has a term at the cell (I1q in dI1d/dt = w0): not spurious
    assert "table1.x2.dx1" not in set(ident_rules.spurious_cells(cmp, model).id)


def test_record_identification_setup():
    t = np.arange(5001) * 1e-4
    out = ident_rules.record_identification_setup(Recorder("02_identification"), t, 1e-4, 51, 3)
    by = {r["id"]: r for r in out}
    assert by["ident.window"]["value"] == pytest.approx(0.5)
    assert by["ident.smoothing"]["status"] == "reproduced"


def _physics(stls_ok, single_ok):
    """Made-up draw_physics rows: per draw and method, 25 entries within 2 % when it meets
    the criterion, else 20 and 2 spurious."""
    rows = []
    for m, flags in (("single", single_ok), ("stls", stls_ok)):
        for k, ok in enumerate(flags):
            rows.append(dict(excitation_seed=k // 2, noise_seed=1 + k % 2, method=m, support=25,
                             match=25 if ok else 20, off=0 if ok else 5, missing=0, spurious=0 if ok else 2,
                             max_rel_error=0.01 if ok else 0.1))
    return pd.DataFrame(rows)


def test_matches_physics_is_judged_on_the_refit_over_the_draws():
    """The paper's Section III-3 describes the re-fit: it decides, over the draws (more than
    half), with the single pass as the alternative; the old rule judged one single-pass fit."""
    r = ident_rules.record_matches_physics(Recorder("02_identification"),
                                           _physics([True, True, True, False], [False] * 4), "linear+rational", 0.1)
    assert r["status"] == "reproduced" and r["samples"] == [True, True, True, False]
    assert "(entries within 2 % per draw: 25, 25, 25, 20)" in r["quantity"]
    assert r["alternatives"]["single pass"]["status"] == "differs" and r["robustness"].startswith("fragile")
    assert "criterion met in 3" in r["note"] and "single pass: criterion met in 0 of 4" in r["note"]
    r = ident_rules.record_matches_physics(Recorder("02_identification"),
                                           _physics([True, False, True, False], [True] * 4), "linear+rational", 0.1)
    assert r["status"] == "differs"                       # half is not more than half
    table = ident_rules.physics_over_draws(_physics([True, True, True, False], [False] * 4))
    assert table.loc["stls", "meets"] == 3 and table.loc["single", "match_high"] == 20


def _long(entries):
    """A made-up draw_comparison: ``{(id, method): [(value, kept, agree), ...]}`` over draws
    (excitation seed k // 2, noise seed 1 + k % 2); the paper's value -133.58, kept unless the
    id is a grey cell (x1.dx3)."""
    rows = []
    for (cid, m), per in entries.items():
        grey = cid.endswith("x1.dx3")
        for k, (v, kept, agree) in enumerate(per):
            rows.append(dict(id=cid, feature="I1d", state="I1d", paper=2.31 if grey else -133.58,
                             paper_kept=not grey, lstsq=v if kept else 1.0, value=v, kept=kept, agree=agree,
                             excitation_seed=k // 2, noise_seed=1 + k % 2, method=m,
                             table=cid.split(".")[0]))
    return pd.DataFrame(rows)


def test_table_entries_are_judged_over_the_draws_and_fragile_where_they_disagree():
    ok, off, gone = (-133.0, True, True), (-120.0, True, False), (0.0, False, False)
    long = _long({("table1.x1.dx1", "single"): [ok, ok, off, gone], ("table1.x1.dx1", "stls"): [off] * 4,
                  ("table1.x1.dx3", "single"): [(0.0, False, True)] * 4,
                  ("table1.x1.dx3", "stls"): [(0.0, False, True)] * 4})
    recs = {r["id"]: r for r in ident_rules.record_table_entries(
        Recorder("02_identification"), long, [("table1", 8)], "linear+rational", "single", 0.1)}
    r = recs["table1.x1.dx1"]
    assert r["samples"] == [-133.0, -133.0, -120.0, 0.0]
    assert r["value"] == pytest.approx(np.median(r["samples"]))     # -126.5: 5.3 % off, differs
    assert r["status"] == "differs"
    assert "agrees in 2 of 4 draws" in r["note"] and "removed in 1 of them" in r["note"]
    assert "with the re-fit (STLS): agrees in 0 of 4" in r["note"]
    assert "consistent with neither mode on these draws" in r["note"]
    assert r["alternatives"]["excitation seed 0, noise seed 1"]["status"] == "reproduced"
    assert r["robustness"].startswith("fragile") and "flips under excitation seed 0, noise seed 1" in r["robustness"]
    # most draws off on both sides, the median within the tolerance: not reproduced
    long = _long({("table1.x1.dx1", "single"): [(-133.0, True, True), (-120.0, True, False), (-134.0, True, True),
                                                (-150.0, True, False), (-110.0, True, False)]})
    r5 = ident_rules.record_table_entries(Recorder("02_identification"), long, [("table1", 8)], "linear+rational",
                                          "single", 0.1)[0]
    assert r5["value"] == pytest.approx(-133.0) and r5["status"] == "differs" and "agrees in 2 of 5" in r5["note"]
    g = recs["table1.x1.dx3"]
    assert g["status"] == "reproduced" and g["robustness"] == "robust" and "agrees in 4 of 4" in g["note"]
    assert "consistent with the single pass and the re-fit (STLS)" in g["note"]
    assert paper_tables.entry_label(r) == "differs, 2 of 4 draws, fragile"
    assert paper_tables.entry_label(g) == "reproduced, 4 of 4 draws"


def test_agreement_counts_over_the_draws():
    counts = pd.DataFrame([dict(table=t, method=m, excitation_seed=k // 2, noise_seed=1 + k % 2,
                                agree=a, entries=29)
                           for t in ("table1", "table2") for m, per in (("single", [16, 25, 20, 18]),
                                                                        ("stls", [29, 29, 29, 29]))
                           for k, a in enumerate(per)])
    out = {r["id"]: r for r in ident_rules.record_agreement_counts(Recorder("02_identification"), counts, "single")}
    r = out["ident.table1_agreement"]
    assert r["value"] == 19.0 and r["samples"] == [16, 25, 20, 18] and r["status"] == "differs"
    assert r["alternatives"]["re-fit (STLS), median over the draws"]["status"] == "reproduced"
    assert r["robustness"].startswith("fragile") and "16 to 25 of 29" in r["note"]
    assert "the printed table is consistent with the re-fit (STLS)" in r["note"]


def test_spurious_removed_over_the_draws():
    removed, kept = (0.0, False, True), (3.0, True, False)
    ids = ["table1.x1.dx3", "table2.x1.dx3"]
    entries = {(i, m): [removed, removed, removed, kept] for i in ids for m in ("single", "stls")}
    long = _long(entries)
    tab = pd.DataFrame({"id": ["table1.x1.dx3"], "paper": [2.31]})
    r = ident_rules.record_spurious_removed(Recorder("02_identification"), tab, long, "single")
    assert r["status"] == "reproduced" and r["samples"] == [True, True, True, False]
    assert "(cells removed per draw: 2, 2, 2, 0)" in r["quantity"]
    assert "in 3 of 4 draws" in r["note"] and "the re-fit (STLS) in 3;" in r["note"]
    entries = {(i, m): [removed, kept, removed, kept] for i in ids for m in ("single", "stls")}
    r = ident_rules.record_spurious_removed(Recorder("02_identification"), tab, _long(entries), "single")
    assert r["status"] == "differs"


def test_noise_rules_carry_the_seeds_and_the_other_error_definitions():
    """Chapter 06's verdicts carry their evidence: each seed's own verdict and the
    verdict under every other named error definition (the paper defines none)."""
    from pvdse_helpers import metrics, studies
    from pvdse_helpers.metrics import error_label
    from pvdse_helpers.paper import record_noise_claims

    bound = {c["id"]: c for c in load_ledger()}["noise.max_error"]["paper_value"]
    used = studies.ERROR_USED
    other = next(nm for nm in metrics.NORMALISED_ERRORS if nm != used)
    # at the worst sigma the seeds give 0.5, 0.6 and 1.2 times the bound: the mean is
    # below it, one seed above; the third seed's error falls from the first sigma
    worst = {0: 0.5, 1: 0.6, 2: 1.2}
    rows = []
    for seed, w in worst.items():
        for sigma, e in ((0.01, 0.2 if seed < 2 else 1.5), (1.0, w)):
            rows.append({"system": "single_stage", "sigma": sigma, "seed": seed,
                         **{nm: e * bound * (3.0 if nm == other else 1.0)
                            for nm in metrics.NORMALISED_ERRORS}})
    out = {r["id"]: r for r in record_noise_claims(Recorder("06_noise_sweep"),
                                                    studies.StudySweep(pd.DataFrame(rows)),
                                                    [0.01, 1.0])}
    top = out["noise.max_error"]
    assert top["status"] == "reproduced" and top["spread"]["n"] == 3
    assert top["spread"]["std"] == pytest.approx(np.std([0.5, 0.6, 1.2], ddof=1) * bound)
    assert top["samples_flip"] == 1 and "1 of 3 seeds flips" in top["robustness"]
    assert top["alternatives"][error_label(other)]["status"] == "differs"
    assert f"flips under {error_label(other)}" in top["robustness"]
    grows = out["noise.error_grows"]
    assert grows["value"] is True and grows["samples_flip"] == 1
    assert set(grows["alternatives"]) == {error_label(nm) for nm in metrics.NORMALISED_ERRORS
                                          if nm != used}


# ------------------------------------------------------------ chapter 01 (model.*)
def test_model_rules_read_the_plant_and_fail_on_a_wrong_one():
    from pvdse_helpers.paper import models as model_rules
    from pvdse_helpers.studies import models as ch01

    checks = ch01.model_checks(PVParams())
    assert model_rules.ac_signs_ok(checks) and model_rules.b_columns_ok(checks)
    assert model_rules.dc_link_ok(checks) and model_rules.idc_ok(checks)
    # the printed A (+w0 in both capacitor rows), a 5-column B, the printed Vgd term and
    # the printed Voq*Voq each fail their rule
    A = checks["A"].copy()
    A[5, 4] = +checks["w0"]
    assert not model_rules.ac_signs_ok({**checks, "A": A})
    assert not model_rules.b_columns_ok({**checks, "B": checks["B"][:, :5]})
    assert not model_rules.dc_link_ok({**checks, "dc_d": 0.0})
    assert not model_rules.idc_ok({**checks, "two_VoqVoq": checks["two_q"]})
    assert checks["q_share"] < 1e-6          # Ioq = 0 at the operating point


def test_table1_entries_are_a_consistency_check_that_a_misprint_fails():
    from pvdse_helpers.paper import models as model_rules

    ledger = load_ledger()
    good = model_rules.table_entries(ledger, get_system("single_stage").true_model(PVParams()))
    assert len(good) > model_rules.N_RATIOS and model_rules.table1_consistent(good)
    wrong = model_rules.table_entries(ledger, get_system("single_stage").true_model(PVParams(Cf=300e-6)))
    assert not model_rules.table1_consistent(wrong)
    rec = Recorder("01_models")
    r = model_rules.record_model_claims(rec, _checks(), good, _q_study(with_=[4, 7, 0], without=[3, 9, 4]))
    t1 = {x["id"]: x for x in r}["model.table1_parameters"]
    assert t1["status"] == "reproduced" and "consistency check" in t1["note"]
    assert "not an independent reproduction" in t1["note"] and len(t1["samples"]) == len(good)


def _checks():
    from pvdse_helpers.studies import models as ch01

    return ch01.model_checks(PVParams())


def _q_study(with_, without, stls=(0, 1, 0), stls_without=(2, 2, 2)):
    rows = []
    for method, w, wo in (("single", with_, without), ("stls", stls, stls_without)):
        for k, (a, b) in enumerate(zip(w, wo)):
            rows.append(dict(method=method, library="with Ioq*Voq/Vdc", seed=k, spurious=a, missing=0,
                             wrong=a, spurious_q=min(a, 3), spurious_terms=""))
            rows.append(dict(method=method, library="without Ioq*Voq/Vdc", seed=k, spurious=b - 1,
                             missing=1, wrong=b, spurious_q=0, spurious_terms=""))
    return pd.DataFrame(rows)


def test_dc_link_claim_is_the_table1_correction_and_the_q_term_its_own():
    """model.dc_link_term is corrected for Vgd -> Vod only (what Table 1 backs); the q-axis
    term is recorded as ext.model.q_power_term, judged by the wrong entries with and
    without the feature, with the other Algorithm 1 variant as its alternative."""
    from pvdse_helpers.paper import models as model_rules

    good = model_rules.table_entries(load_ledger(), get_system("single_stage").true_model(PVParams()))
    out = {r["id"]: r for r in model_rules.record_model_claims(
        Recorder("01_models"), _checks(), good, _q_study(with_=[4, 7, 0], without=[3, 9, 4]))}
    dc = out["model.dc_link_term"]
    assert dc["status"] == "corrected" and "not part of this correction" in dc["note"]
    assert "converter's ac power" not in dc["note"] and "grid-side power" in dc["note"]
    q = out["ext.model.q_power_term"]
    assert q["value"] == pytest.approx(11 / 16) and q["status"] == "reproduced"
    # each record's own ratio: 4/3 worse with the feature, 7/9 and 0/4 better: the mean
    # ratio passes, one record flips it, and the margin is within one spread
    assert q["samples"] == pytest.approx([4 / 3, 7 / 9, 0.0])
    assert q["robustness"].startswith("fragile") and "1 of 3 seeds flips" in q["robustness"]
    assert "with minus without): +1, -2, -4" in q["note"]
    assert "6 of the 11 spurious entries are the feature itself" in q["note"]
    # the feature making things worse on average: the ext claim differs
    worse = {r["id"]: r for r in model_rules.record_model_claims(
        Recorder("01_models"), _checks(), good, _q_study(with_=[5, 9, 4], without=[3, 2, 1]))}
    assert worse["ext.model.q_power_term"]["status"] == "differs"
    assert worse["ext.model.q_power_term"]["robustness"].startswith("fragile")


# ------------------------------------------------------------ chapter 03 (obs.*)
def test_observability_rules_mark_the_ac_claim_fragile_under_another_grid_resistance():
    from pvdse_helpers import observability as obs
    from pvdse_helpers.paper import observability as obs_rules
    from pvdse_helpers.systems import single_stage
    from pvdse_helpers.systems.control import steady_state

    P = PVParams()
    C_ac = obs.selection_matrix(single_stage.STATES[:6], ("Vod", "Voq"))
    ac = obs.rank_test(single_stage.linear_ac(P)[0], C_ac)
    rg = {2.9: obs.rank_test(single_stage.linear_ac(P.with_(Rg=2.9))[0], C_ac)}
    meas = {"single_stage": ("Vod", "Voq", "Vdc"), "two_stage": ("Vod", "Voq", "Vdc")}
    tests = {n: obs.subsystem_tests(get_system(n).true_model(P), steady_state(n, P).x, steady_state(n, P).u,
                                    meas[n]) for n in meas}
    out = {r["id"]: r for r in obs_rules.record_observability_claims(Recorder("03_observability"), ac, rg,
                                                                     tests, {}, meas, 1e-9)}
    a = out["obs.ac_full_rank"]
    assert a["value"] is False and a["status"] == "differs"
    assert a["robustness"] == "fragile: flips under Rg = 2.9 ohm"
    # without the trajectory tests the identified-model half of the criterion is unmet
    assert out["obs.single_stage_needs_vdc"]["value"] is False
    assert obs_rules.needs_vdc(tests["single_stage"], {}, meas["single_stage"]) is True
    assert out["obs.single_stage_y567"]["value"] is True and out["obs.two_stage_y567"]["value"] is True
    assert out["obs.two_stage_dc_one_of_two"]["value"] is True


def test_needs_vdc_on_the_identified_model_must_hold_on_every_seed():
    from types import SimpleNamespace

    from pvdse_helpers import observability as obs
    from pvdse_helpers.paper import observability as obs_rules
    from pvdse_helpers.systems import single_stage
    from pvdse_helpers.systems.control import steady_state

    P = PVParams()
    C_ac = obs.selection_matrix(single_stage.STATES[:6], ("Vod", "Voq"))
    ac = obs.rank_test(single_stage.linear_ac(P)[0], C_ac)
    meas = {"single_stage": ("Vod", "Voq", "Vdc"), "two_stage": ("Vod", "Voq", "Vdc")}
    tests = {n: obs.subsystem_tests(get_system(n).true_model(P), steady_state(n, P).x, steady_state(n, P).u,
                                    meas[n]) for n in meas}
    full, deficient = (SimpleNamespace(fraction_full_rank=f, smallest=np.array([s]))
                       for f, s in ((1.0, 1e-3), (0.0, 1e-19)))
    traj = {("single_stage", m, ms): (full if ms == meas["single_stage"] else deficient)
            for m in ("physics", "identified") for ms in (meas["single_stage"], ("Vod", "Voq"))}

    def needs(more):
        out = obs_rules.record_observability_claims(Recorder("03_observability"), ac, {}, tests, traj, meas,
                                                    1e-9, seed=0, more_seeds=more)
        return {r["id"]: r for r in out}["obs.single_stage_needs_vdc"]

    good = needs({1: dict(full=True, ac_only=False, sv_ac_only=1e-19)})
    assert good["value"] is True and good["samples"] == [1.0, 1.0] and good["robustness"] == "robust"
    bad = needs({1: dict(full=True, ac_only=True, sv_ac_only=1e-8)})       # seed 1 formally observable
    assert bad["value"] is False and bad["samples"] == [1.0, 0.0] and "records 1 of 2" in bad["note"]
    assert bad["robustness"].startswith("fragile")       # the linearisation alone still says yes


@pytest.mark.parametrize("stream, period, status", [
    ("pmu_interpolated", 0.01, "reproduced"),      # the paper's set-up
    ("pmu_interpolated", 0.02, "differs"),         # the paper's stream at another rate
    ("every_step", 0.01, "differs"),               # no PMU samples reach the filter
    ("pmu_causal", 0.01, "differs"),
])
def test_the_pmu_claim_needs_the_papers_stream_and_rate(stream, period, status):
    from types import SimpleNamespace

    from pvdse_helpers.paper.estimation import record_pmu_period

    rec = Recorder("04_ukf")
    r = record_pmu_period(rec, SimpleNamespace(stream=stream, pmu_period=period))
    assert r["status"] == status, r
