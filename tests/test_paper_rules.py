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
    assert ident_rules.entry_label(r) == "differs, 2 of 4 draws, fragile"
    assert ident_rules.entry_label(g) == "reproduced, 4 of 4 draws"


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
