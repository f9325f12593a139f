"""Tests of the chapter claim rules of pvdse_helpers.paper (identification, estimation):
each rule records the status its criterion gives, on made-up or exact inputs."""
import numpy as np
import pandas as pd
import pytest

from pvdse_helpers.paper import Recorder, load_ledger
from pvdse_helpers.paper import identification as ident_rules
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
    rec = Recorder("02_identification")
    assert ident_rules.record_threshold_rule(rec, model, load_ledger(), S.inputs)["status"] == "reproduced"


def test_record_library_follows_the_recovery_table():
    cond = pd.DataFrame({"library": ["paper"], "cond_raw": [1e20]})
    none = pd.DataFrame({"data": ["a", "a", "b"], "recovers": [False, False, False]})
    r = ident_rules.record_library(Recorder("02_identification"), none, cond, 0.1, "linear+rational")
    assert r["status"] == "differs" and "no variant recovers" in r["note"] and "1.0e+20" in r["note"]
    some = none.assign(recovers=[False, True, False])
    r = ident_rules.record_library(Recorder("02_identification"), some, cond, 0.1, "linear+rational")
    assert r["status"] == "reproduced" and "recovered on: a" in r["note"]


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
    agree = pd.DataFrame({0.0: [True, True], 0.1: [True, False]},
                         index=["table2.x1.dx2", "table2.x2.dx1"])
    r = ident_rules.record_spurious_removed(Recorder("02_identification"), tab, [0.0, 0.1], agree, 0.1)
    assert r["status"] == "reproduced" and "removed at noise std 0 (" in r["note"]
    tab = ident_rules.spurious_cells(_cmp([0.0, 0.3], [0.0, 0.0]), empty)
    r = ident_rules.record_spurious_removed(Recorder("02_identification"), tab, [0.0, 0.1], agree, 0.1)
    assert r["status"] == "differs" and "not all removed" in r["note"]
    # the exact plant has a term at the cell (I1q in dI1d/dt = w0): not spurious
    assert "table1.x2.dx1" not in set(ident_rules.spurious_cells(cmp, model).id)


def test_record_identification_setup():
    counts = pd.DataFrame({"ident_noise_std": [0.0, 0.1], "table": ["table2", "table2"],
                           "agree": [24, 20], "entries": [24, 24], "spurious": [0, 0]})
    good = dict(match=20, off=0, missing=0, spurious=0, max_rel_error=0.01)
    t = np.arange(5001) * 1e-4
    out = ident_rules.record_identification_setup(Recorder("02_identification"), good, counts, t,
                                                  1e-4, "linear+rational", "single", 0.1, 51, 3)
    by = {r["id"]: r for r in out}
    assert by["ident.matches_physics"]["status"] == "reproduced"
    assert "nothing spurious at noise std 0 (" in by["ident.matches_physics"]["note"]
    assert by["ident.window"]["value"] == pytest.approx(0.5)
    bad = dict(good, spurious=1)
    out = ident_rules.record_identification_setup(Recorder("02_identification"), bad, counts, t,
                                                  1e-4, "linear+rational", "single", 0.1, 51, 3)
    assert out[0]["status"] == "differs"


def _entries(agree):
    """Made-up decomposition entries of one claim over 2 excitations x 2 methods."""
    setups = [(e, m) for e in ("weak", "estimation") for m in ("single", "stls")]
    return pd.DataFrame([dict(excitation=e, method=m, ident_noise_std=0.1, savgol_window=51,
                              id="table2.x1.dx1", agree=a) for (e, m), a in zip(setups, agree)]
                        + [dict(excitation="weak", method="contribution", ident_noise_std=0.1,
                                savgol_window=51, id="table2.x1.dx1", agree=True)])


def test_decomposition_cause_names_the_deciding_factor():
    """The re-fit agrees at both excitations, the single pass at none: the method decides;
    agreement only with one combination is listed; none and all are said so; the
    contribution rule's rows are not read."""
    by_method = ident_rules.decomposition_cause(_entries([False, True, False, True]), "table2.x1.dx1")
    assert by_method.startswith("single pass or re-fit decides it")
    assert "agrees with the re-fit in every set-up, with the single pass in none" in by_method
    assert "4 set-ups (the excitation x single pass or re-fit, on its own record)" in by_method
    by_exc = ident_rules.decomposition_cause(_entries([False, False, True, True]), "table2.x1.dx1")
    assert by_exc.startswith("the excitation decides it") and "the estimation excitation in every" in by_exc
    one = ident_rules.decomposition_cause(_entries([False, False, False, True]), "table2.x1.dx1")
    assert one.startswith("it agrees in 1 of") and "the estimation excitation, the re-fit" in one
    assert "none of" in ident_rules.decomposition_cause(_entries([False] * 4), "table2.x1.dx1")
    assert "all of" in ident_rules.decomposition_cause(_entries([True] * 4), "table2.x1.dx1")
    assert ident_rules.decomposition_cause(_entries([True] * 4), "table1.x9.dx9") == ""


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
    assert q["samples"] == [1.0, -2.0, -4.0] and q["robustness"] == "robust"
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
