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
