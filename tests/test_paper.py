"""Tests of pvdse_helpers.paper: the ledger, the recorder and the report."""
import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from pvdse_helpers import paper as claims
from pvdse_helpers.paper import (LedgerError, Recorder, UnknownClaimError, load_ledger,
                                  load_records, render_markdown, report, validate_ledger)

ROOT = Path(__file__).resolve().parents[1]
# the paper's LaTeX source, in the shared folder beside the checkout
PAPER = next((p for p in (ROOT.parent / "shared" / "paper" / "000_935008bf81dc05aa.txt",
                          Path("/work/shared/paper/000_935008bf81dc05aa.txt")) if p.exists()),
             ROOT.parent / "shared" / "paper" / "000_935008bf81dc05aa.txt")


@pytest.fixture(scope="module")
def ledger():
    return load_ledger()


def by_id(ledger):
    return {c["id"]: c for c in ledger}


# ------------------------------------------------------------------ ledger content
def test_ledger_loads_and_ids_unique(ledger):
    ids = [c["id"] for c in ledger]
    assert len(ids) == len(set(ids))
    assert all(c["notebook"] in claims.NOTEBOOKS for c in ledger)


def test_ledger_has_every_named_claim(ledger):
    ids = set(by_id(ledger))
    required = {
        "obs.ac_full_rank", "obs.single_stage_needs_vdc", "obs.two_stage_dc_one_of_two",
        "obs.single_stage_y567", "obs.two_stage_y567", "sim.dt", "sim.pmu_period",
        "ident.window", "ident.library", "ident.smoothing", "ukf.R", "ukf.sigma_points",
        "ukf.tracks_single_stage", "gamma.set", "gamma.support_grows", "gamma.best",
        "gamma.five_removes_terms", "noise.sigma_set", "noise.error_grows", "noise.max_error",
        "rg.step", "rg.window", "rg.physics_error", "rg.datadriven_error",
        "rg.physics_fails_to_track", "mg.units", "mg.failure_tracking", "mg.sag",
        "mg.sag_tracking", "model.ac_matrix_signs", "model.b_columns", "model.dc_link_term",
        "model.idc_typo"}
    assert required - ids == set()


# The LaTeX tables: a cell is "kept" when it carries \cellcolor and "removed" when it is
# printed in \color{black!..}. Parse the paper's source independently of the ledger.
ROWS = ["x1", "x2", "x3", "x4", "x5", "x6", "x7", "u1", "u2", "u3", "u4", "u5", "u6", "x3x5/x7"]


def _parse_table(tex, label):
    start = tex.index(label)
    body = tex[tex.index(r"\hline", tex.index(r"\hline", tex.index(r"\hline", start) + 1) + 1):
               tex.index(r"\end{tabular}", start)]
    lines = [ln for ln in body.replace("\n", " ").split(r"\\") if "&" in ln]
    cells = {}
    for row, ln in zip(ROWS, lines):
        parts = ln.split("&")[1:]
        for j, cell in enumerate(parts, start=1):
            num = re.findall(r"-?\d+(?:\.\d+)?", re.sub(r"black!\d+|blue!\d+", "", cell))
            if not num or float(num[0]) == 0:
                continue
            cells[(row, f"dx{j}")] = (float(num[0]), "cellcolor" in cell)
    return cells


@pytest.mark.skipif(not PAPER.exists(), reason="paper source not available")
@pytest.mark.parametrize("table,label,gamma", [("table1", r"\label{table:1}", 8),
                                               ("table2", r"\label{table:2}", 15)])
def test_table_entries_match_latex(ledger, table, label, gamma):
    tex = PAPER.read_text()
    cells = _parse_table(tex, label)
    assert len(cells) == 29
    entries = {c["id"]: c for c in ledger if c["id"].startswith(table + ".")}
    assert set(entries) == {f"{table}.{r}.{c}" for r, c in cells}
    for (row, col), (value, kept) in cells.items():
        c = entries[f"{table}.{row}.{col}"]
        assert c["paper_value"] == pytest.approx(value), c["id"]
        assert c["kept"] is kept, c["id"]
        assert c["gamma"] == gamma
        assert c["notebook"] == "02_identification"
        if kept:
            assert c["compare"] == {"kind": "relative", "tol": 0.02}
        else:
            assert c["compare"] == {"kind": "equal", "expected": 0}


def test_table_pattern_follows_algorithm1(ledger):
    """The kept/removed pattern is Algorithm 1's threshold |xi| < max|column| / gamma."""
    for table, gamma in (("table1", 8), ("table2", 15)):
        cols = {}
        for c in ledger:
            if c["id"].startswith(table + "."):
                cols.setdefault(c["id"].split(".")[2], []).append(c)
        for col, cs in cols.items():
            mu = max(abs(c["paper_value"]) for c in cs)
            for c in cs:
                assert c["kept"] == (abs(c["paper_value"]) >= mu / gamma), c["id"]


# ------------------------------------------------------------------ schema errors
def _minimal():
    return [{"id": "sim.dt", "where": "Section V-A", "statement": "dt", "paper_value": 1e-4,
             "unit": "s", "compare": {"kind": "equal"}, "notebook": "04_ukf"}]


@pytest.mark.parametrize("mutate,message", [
    (lambda c: c.pop("where"), "lacks required key"),
    (lambda c: c.update(colour="red"), "unknown key"),
    (lambda c: c.update(compare={"kind": "fuzzy"}), "compare kind must be one of"),
    (lambda c: c.update(compare={"kind": "relative"}), "needs tol >= 0"),
    (lambda c: c.update(compare={"kind": "qualitative"}), "criterion"),
    (lambda c: c.update(notebook="99_nothing"), "notebook must be one of"),
    (lambda c: c.update(paper_value={"a": 1}), "paper_value must be"),
    (lambda c: c.update(id="Bad id"), "id scheme"),
    (lambda c: c.update(id="table1.x1.dx1", compare={"kind": "relative", "tol": 0.02}),
     "kept"),
])
def test_schema_errors_name_the_claim(mutate, message):
    cs = _minimal()
    mutate(cs[0])
    with pytest.raises(LedgerError, match=message):
        validate_ledger(cs)


def test_duplicate_id_is_an_error():
    cs = _minimal() * 2
    with pytest.raises(LedgerError, match="'sim.dt' appears more than once"):
        validate_ledger(copy.deepcopy(cs))


def test_load_ledger_from_file(tmp_path):
    path = tmp_path / "l.yaml"
    path.write_text(yaml.safe_dump({"claims": _minimal()}))
    assert load_ledger(path)[0]["id"] == "sim.dt"
    path.write_text(yaml.safe_dump({"items": []}))
    with pytest.raises(LedgerError, match="'claims'"):
        load_ledger(path)


# ------------------------------------------------------------------ recording
# The recording rules are tested with the ledger's own paper values and tolerances, so
# that the tests follow the ledger instead of repeating its numbers.
def test_relative_rule(ledger):
    c = by_id(ledger)["table1.x1.dx1"]
    pv, tol = c["paper_value"], c["compare"]["tol"]
    rec = Recorder("02_identification", ledger)
    assert rec.record("table1.x1.dx1", pv)["status"] == "reproduced"
    assert rec.record("table1.x1.dx1", pv * (1 + 0.95 * tol))["status"] == "reproduced"
    assert rec.record("table1.x1.dx1", pv * (1 - 0.95 * tol))["status"] == "reproduced"
    r = rec.record("table1.x1.dx1", pv * (1 + 1.5 * tol), note="fit on noisy data")
    assert r["status"] == "differs"
    assert r["note"].startswith("fit on noisy data") and f"{150 * tol:.3g} %" in r["note"]
    assert rec.record("table1.x1.dx1", pv * (1 - 1.05 * tol))["status"] == "differs"


def test_removed_entry_must_be_zero(ledger):
    grey, kept = by_id(ledger)["table1.x5.dx1"], by_id(ledger)["table2.x5.dx1"]
    assert not grey["kept"] and kept["kept"] and grey["paper_value"] == kept["paper_value"]
    rec = Recorder("02_identification", ledger)
    assert rec.record("table1.x5.dx1", 0.0)["status"] == "reproduced"
    # the printed pre-threshold value is what a removed entry must not keep
    assert rec.record("table1.x5.dx1", grey["paper_value"])["status"] == "differs"
    assert rec.record("table1.x5.dx1", 1e-9)["status"] == "differs"
    pv, tol = kept["paper_value"], kept["compare"]["tol"]
    assert rec.record("table2.x5.dx1", pv * (1 + 0.5 * tol))["status"] == "reproduced"
    assert rec.record("table2.x5.dx1", 0.0)["status"] == "differs"


def test_equal_at_most_and_lists(ledger):
    sigmas = by_id(ledger)["noise.sigma_set"]["paper_value"]
    bound = by_id(ledger)["noise.max_error"]["paper_value"]
    assert by_id(ledger)["noise.max_error"]["compare"]["kind"] == "at_most"
    rec = Recorder("06_noise_sweep", ledger)
    assert rec.record("noise.sigma_set", np.array(sigmas, dtype=float))["status"] == "reproduced"
    assert rec.record("noise.sigma_set", list(sigmas[:2]))["status"] == "differs"
    assert rec.record("noise.sigma_set", list(sigmas[::-1]))["status"] == "differs"
    assert rec.record("noise.max_error", np.float32(0.975 * bound))["status"] == "reproduced"
    assert rec.record("noise.max_error", bound)["status"] == "reproduced"     # at most: inclusive
    over = rec.record("noise.max_error", 1.025 * bound)
    assert over["status"] == "differs" and f"exceeds the paper's bound {bound!r}" in over["note"]
    # an extension claim's bound is the book's target, and is called so
    from pvdse_helpers.claimdata.ledger import compare
    ext = dict(by_id(ledger)["noise.max_error"], ledger="extension")
    assert compare(ext, 1.025 * bound) == ("differs", f"exceeds the target {bound!r}")
    assert rec.record("noise.max_error", float("nan"))["status"] == "differs"
    assert rec.record("ident.smoothing", " savitzky-golay ")["status"] == "reproduced"


def test_qualitative_rule(ledger):
    rec = Recorder("03_observability", ledger)
    assert rec.record("obs.ac_full_rank", np.bool_(True))["status"] == "reproduced"
    r = rec.record("obs.ac_full_rank", False)
    assert r["status"] == "differs" and "criterion not met" in r["note"]
    with pytest.raises(ValueError, match="qualitative"):
        rec.record("obs.ac_full_rank", 6)
    assert rec.record("obs.ac_full_rank", 6, status="reproduced")["status"] == "reproduced"


def test_explicit_status_rules(ledger):
    rec = Recorder("05_sparsity_sweep", ledger)
    with pytest.raises(ValueError, match="needs the reason"):
        rec.record("gamma.best", 15, status="differs")
    with pytest.raises(ValueError, match="status must be one of"):
        rec.record("gamma.best", 15, status="ok")
    r = rec.record("gamma.best", 15, status="differs", note="15 is best here because ...")
    assert r["status"] == "differs"


def test_unknown_id_and_notebook(ledger):
    rec = Recorder("04_ukf", ledger)
    with pytest.raises(UnknownClaimError, match="'ukf.nothing'"):
        rec.record("ukf.nothing", 1.0)
    with pytest.raises(ValueError, match="notebook must be one of"):
        Recorder("04_uk", ledger)
    with pytest.raises(ValueError, match="must be a number, bool, string or list"):
        rec.record("ukf.R", {"R": 1})


def test_save_writes_json_list(ledger, tmp_path, monkeypatch):
    monkeypatch.setenv("PVDSE_CLAIMS_DIR", str(tmp_path / "env"))
    rec = Recorder("04_ukf", ledger)
    rec.record("ukf.R", np.float64(0.01))
    rec.record("sim.pmu_period", np.array(0.01))
    path = rec.save()
    assert path == tmp_path / "env" / "04_ukf.json"
    data = json.loads(path.read_text())
    assert [d["id"] for d in data] == ["ukf.R", "sim.pmu_period"]
    for d in data:
        assert {"id", "value", "status", "note", "paper_value"} <= set(d)
        assert d["status"] == "reproduced"
    assert rec.save(tmp_path / "other").parent == tmp_path / "other"
    table = rec.table()
    assert list(table["id"]) == ["ukf.R", "sim.pmu_period"]
    units = [r["unit"] for r in rec.records]
    assert ("unit" in table.columns) == any(str(u).strip() for u in units)   # no empty column


def test_nonfinite_values_serialise(ledger, tmp_path):
    rec = Recorder("06_noise_sweep", ledger)
    rec.record("noise.max_error", np.inf)
    data = json.loads(rec.save(tmp_path).read_text())
    assert data[0]["value"] == "inf" and data[0]["status"] == "differs"


# ------------------------------------------------------------------ report
def test_report_merges_all_claims(ledger, tmp_path):
    a = Recorder("04_ukf", ledger)
    a.record("ukf.R", 0.01)
    a.save(tmp_path)
    b = Recorder("02_identification", ledger)
    b.record("table1.x1.dx1", -100.0, note="short window")
    b.record("ukf.R", 0.5, status="differs", note="other notebook")
    b.save(tmp_path)
    table = report(ledger, directory=tmp_path)
    assert list(table["id"]) == [c["id"] for c in ledger]
    row = table.set_index("id")
    assert row.loc["ukf.R", "status"] == "reproduced"   # the owning notebook's record wins
    assert row.loc["table1.x1.dx1", "status"] == "differs"
    nobody = row.loc["mg.sag"]
    assert nobody["status"] == "not-reproduced-yet"
    assert nobody["note"] == "no chapter reproduces this yet"
    md = render_markdown(table)
    counts = claims.status_counts(table)
    assert counts == {"reproduced": 1, "corrected": 0, "differs": 1, "not-reproduced-yet": len(ledger) - 2}
    # the paper's claims and the book's own (extension) ones are counted in their own sections
    n_ext = sum(c["ledger"] == "extension" for c in ledger)
    assert f"{counts['not-reproduced-yet'] - n_ext} not-reproduced-yet" in md
    assert f"{n_ext} not-reproduced-yet" in md.split("Results that extend the paper")[1]
    for c in ledger:       # each claim's row, with its anchor on the claim's id
        assert f'<code id="{claims.row_id(c["id"])}">{c["id"]}</code>' in md


def test_report_rejects_unknown_record(ledger, tmp_path):
    (tmp_path / "04_ukf.json").write_text(json.dumps(
        [{"id": "ukf.ghost", "value": 1, "status": "reproduced", "note": ""}]))
    with pytest.raises(UnknownClaimError, match="ukf.ghost.*04_ukf.json"):
        report(ledger, directory=tmp_path)
    assert len(load_records(tmp_path)) == 1


def test_a_record_shows_as_one_line_and_stays_a_plain_dict():
    c = by_id(load_ledger())["table1.x1.dx1"]
    rec = Recorder("02_identification")
    value = round(c["paper_value"], 1)
    r = rec.record("table1.x1.dx1", value)
    assert repr(r) == (f"table1.x1.dx1: reproduced (this book {value!r} {c['unit']}, "
                       f"paper {c['paper_value']!r} {c['unit']})")
    yes = rec.record("ident.spurious_removed", True)
    assert "(this book yes, paper yes" in repr(yes) and "True" not in repr(yes)
    five = Recorder("05_sparsity_sweep").record("gamma.system", "two_stage")
    assert repr(five).startswith("gamma.system: reproduced (this book two-stage, paper two-stage")
    assert json.loads(json.dumps(r))["status"] == "reproduced"


# ------------------------------------------------------------------ the report as a dashboard
def _synthetic_table(rows):
    """A report table with the columns of :func:`report` (``ledger`` included)."""
    import pandas as pd

    base = {"where": "Section V", "statement": "a statement", "paper value": "1",
            "kept": None, "this book's value": "1", "unit": "", "note": "", "ledger": "paper"}
    return pd.DataFrame([{**base, **r} for r in rows])


def _sections(md):
    """``{heading: text up to the next heading of any level}`` of a report's markdown."""
    parts = re.split(r"^(#{2,3} .*)$", md, flags=re.M)
    return {parts[i].lstrip("# ").strip(): parts[i + 1] for i in range(1, len(parts), 2)}


def test_report_summary_counts_by_chapter_and_status():
    table = _synthetic_table([
        {"id": "a.1", "notebook": "01_models", "status": "reproduced"},
        {"id": "a.2", "notebook": "01_models", "status": "differs", "note": "measured cause"},
        {"id": "b.1", "notebook": "04_ukf", "status": "differs", "note": "another cause"},
        {"id": "b.2", "notebook": "04_ukf", "status": "not-reproduced-yet"},
        {"id": "b.3", "notebook": "04_ukf", "status": "corrected"}])
    md = render_markdown(table, chapters={"04_ukf": "Filter", "01_models": "Models"},
                         linked={"01_models", "04_ukf"},
                         provenance={"01_models": "paper's settings; git abc", "04_ukf": "fast = True"})
    summary = md[:md.index("(claims-")]
    rows = [ln for ln in summary.splitlines() if ln.startswith("| ")][2:]
    # rows: chapters in the given order, then the totals; columns: chapter, provenance,
    # claims, then the statuses in STATUSES order
    assert [r.split(" | ")[0] for r in rows] == ["| [Filter](04_ukf.ipynb)",
                                                 "| [Models](01_models.ipynb)",
                                                 "| **all chapters**"]
    cells = [[c.strip() for c in r.strip("| ").split(" | ")] for r in rows]
    assert cells[0][1:] == ["fast = True", "3", "0", "1", "1", "1"]
    assert cells[1][1:] == ["paper's settings; git abc", "2", "1", "0", "1", "0"]
    # the totals link to their status sections (the report's filter shows them alone)
    assert cells[2][2:] == ["**5**"] + [f'<a href="#claims-{s}"><strong>{n}</strong></a>'
                                        for s, n in (("reproduced", 1), ("corrected", 1),
                                                     ("differs", 2), ("not-reproduced-yet", 1))]
    assert '<a href="#claims-differs">⚠ 2 differs</a>' in summary
    # a status with claims links to its section; the sections exist, differs first
    assert '<a href="#claims-differs">' in summary
    order = [m.group(1) for m in re.finditer(r"^\((claims-[a-z-]+)\)=$", md, flags=re.M)]
    # the list of fragile verdicts first, then the status sections
    assert order.pop(0) == "claims-fragile"
    assert order == ["claims-differs", "claims-not-reproduced-yet", "claims-corrected",
                     "claims-reproduced"]
    differs = _sections(md)["⚠ Differs (2)"]
    # the differing claims stand together, grouped by chapter in the chapters' order
    assert differs.index(">b.1<") < differs.index(">a.2<")
    assert ">a.1<" not in differs and "measured cause" in differs


def test_report_rows_link_to_their_rows_in_the_chapters():
    table = _synthetic_table([{"id": "a.1", "notebook": "01_models", "status": "reproduced"},
                              {"id": "a.2", "notebook": "01_models", "status": "reproduced"}])
    md = render_markdown(table, linked={"01_models"}, anchors={"a.1": "01_models.html#claim-a.1"})
    # the link goes to the claim's row in its chapter; the report's row has its own anchor
    assert ('<a href="01_models.html#claim-a.1" class="claim-link" id="report-claim-a.1">'
            '<code>a.1</code></a>') in md
    assert '<code id="report-claim-a.2">a.2</code><br>' in md   # no link: the id is plain code
    # one anchor per claim: the list of fragile verdicts repeats a claim without its anchor
    assert md.count('id="report-claim-a.1"') == 1


def test_report_puts_extension_results_in_their_own_section():
    table = _synthetic_table([
        {"id": "ukf.R", "notebook": "04_ukf", "status": "reproduced"},
        {"id": "ext.speed", "notebook": "04_ukf", "status": "differs", "ledger": "extension",
         "note": "slower here"},
        {"id": "ext.other", "notebook": "09_methods", "status": "reproduced",
         "ledger": "extension"}])
    md = render_markdown(table, linked={"04_ukf"})
    head, ext = md.split("## Results that extend the paper")
    assert "**1 claims:**" in head and ">ext.speed<" not in head and ">ukf.R<" in head
    assert ('**2 claims:** <a href="#ext-reproduced">✓ 1 reproduced</a>, ✎ 0 corrected, '
            '<a href="#ext-differs">⚠ 1 differs</a>') in ext
    # the main summary has a row for every chapter, one with only extension results
    # marked so, and counts those results in a column of their own
    summary = [ln for ln in head[:head.index("(claims-")].splitlines() if ln.startswith("| ")]
    assert summary[0].endswith('<a href="#extension-results">beyond the paper</a> |')
    assert [r.split(" | ")[0] for r in summary[2:]] == [
        "| [04_ukf](04_ukf.ipynb)", "| 09_methods <small>(beyond the paper)</small>",
        "| **all chapters**"]
    assert [r.split(" | ")[-1] for r in summary[2:]] == [
        "1 |", "1 |", '<a href="#extension-results"><strong>2</strong></a> |']
    assert ">ukf.R<" not in ext and ">ext.speed<" in ext and ">ext.other<" in ext
    # the extension's own status sections, with the same columns; its claims are judged
    # against their own targets, not a paper value
    assert "(ext-differs)=" in ext and "### ⚠ Differs (1)" in ext and "(claims-" not in ext
    header = ("| claim | {} | this book's value | spread | criterion | margin | status | "
              "robustness | note |")
    assert header.format("paper value") in head and header.format("target") in ext
    assert header.format("paper value") not in ext
    # a table without a ledger column (the paper's claims alone) has no such section
    assert "extend the paper" not in render_markdown(table.drop(columns="ledger")
                                                     .iloc[:1])


def test_report_carries_the_ledger_field(ledger):
    table = report(ledger, records=[])
    assert set(table["ledger"]) <= {"paper", "extension"}
    marked = [dict(c, ledger="extension") if c["id"] == "ukf.R" else c for c in ledger]
    row = report(marked, records=[]).set_index("id")
    assert row.loc["ukf.R", "ledger"] == "extension" and row.loc["mg.sag", "ledger"] == "paper"


def test_report_shows_each_chapter_provenance_in_full():
    table = _synthetic_table([{"id": "a.1", "notebook": "01_models", "status": "reproduced"}])
    md = render_markdown(table, chapters={"01_models": "Models"},
                         notes={"01_models": "- code: git `abc`\n"})
    assert list(_sections(md))[-2:] == ["Provenance of each chapter", "Models"]
    assert "- code: git `abc`" in _sections(md)["Models"]


def test_both_ledgers_load_each_claim_naming_its_ledger():
    from pvdse_helpers.paper import Recorder, load_ledger, validate_ledger

    claims = load_ledger()
    ext = [c for c in claims if c["ledger"] == "extension"]
    assert ext and all(c["id"].startswith("ext.") for c in ext)
    assert all(c["ledger"] == "paper" and not c["id"].startswith("ext.") for c in claims if c not in ext)
    assert all(c["where"].startswith("this book") for c in ext)
    validate_ledger(claims)                          # the loaded claims still pass the schema
    rec = Recorder("10_noise_statistics", claims)
    r = rec.record("ext.health.long_gap_flagged", True)
    assert r["status"] == "reproduced" and r["ledger"] == "extension"
    assert rec.record("ext.robust.gate_beats_plain", 1.2)["status"] == "differs"


def test_an_ext_id_in_the_paper_ledger_is_refused(tmp_path, monkeypatch):
    from pvdse_helpers.paper import ledger as L

    bad = tmp_path / "paper.yaml"
    bad.write_text("claims:\n- id: ext.x.y\n  where: Table 1\n  statement: s\n  paper_value: 1\n"
                   "  compare: {kind: equal}\n  notebook: 04_ukf\n")
    monkeypatch.setattr(L, "LEDGERS", {"paper": bad, "extension": L.EXTENSION_PATH})
    with pytest.raises(L.LedgerError, match="ext.x.y"):
        L.load_ledger()


def test_claims_tables_show_measured_floats_as_the_book_s_tables_do(ledger):
    rec = Recorder("06_noise_sweep", ledger)
    rec.record("noise.max_error", 0.0267818234)
    table = rec.table()
    row = table.set_index("id").loc["noise.max_error"]
    assert row["this book's value"] == "0.02678"                  # four significant digits
    paper = by_id(ledger)["noise.max_error"]["paper_value"]
    assert row["paper value"] == f"{paper:.6g}"                   # the paper's own digits


def test_a_long_note_folds_at_a_clause_not_inside_one():
    import importlib

    report = importlib.import_module("pvdse_helpers.paper.report")

    clause = "agrees at noise std 0, 0.003 and 0.01, differs at 0.03, 0.1 and 0.3"
    text = ("kept here with a relative error of 4.25 % against the paper's 2 % tolerance " + clause
            + " and at every other level the decomposition tried, which names the excitation as the deciding factor")
    html = report._note(text)
    head = html[len("<details><summary>"):html.index(" <em>(more)</em>")]
    assert head.endswith(",")                          # at a comma, not inside "noise std 0.1"
    short = report._note("a short note; two clauses")
    assert "<details>" not in short


def test_report_and_claims_tables_spell_units_and_symbols_one_way():
    """The ledger's statements and the records' notes write ``w0`` and ``ohm``; the report
    and a chapter's claims table show ω0 and Ω (the ids keep their own letters)."""
    from pvdse_helpers.paper import Recorder
    from pvdse_helpers.plots.style import table_html

    table = _synthetic_table([{"id": "a.w0", "notebook": "01_models", "status": "reproduced",
                               "statement": "physics -w0", "note": "Rg = 2.9 ohm, Q in V^2"}])
    md = render_markdown(table)
    assert "physics -ω0" in md and "Rg = 2.9 Ω, Q in V²" in md and ">a.w0</code>" in md
    assert "w0 " not in md.replace("a.w0", "") and "ohm" not in md
    rec = Recorder("01_models")
    rec.record("model.b_columns", True, note="w0 enters through A; 2.9 ohm")
    for html in (table_html(rec.table()), rec.table()._repr_html_()):
        assert "ω0 enters through A; 2.9 Ω" in html and "ohm" not in html


def test_chapter_claims_tables_fit_the_column():
    """A chapter's claims table has five columns (the claim with where it stands, the two
    values with their unit, the status with its robustness, the note), a long note folded
    behind a click, the id breakable at its dots, every row anchored."""
    from pvdse_helpers.paper import Recorder
    from pvdse_helpers.plots.style import table_html

    rec = Recorder("04_ukf")
    rec.record("ukf.R", 0.01, note="the first clause of a long note, long enough for a head; "
               + "measured words " * 30)
    html = table_html(rec.table())
    heads = re.findall(r"<th>([^<]*)</th>", html)
    assert heads == ["claim", "paper value", "this book's value", "status", "note"]
    assert "<code>ukf.<wbr>R</code><br><small>" in html and 'class="claim-reproduced"' in html
    assert ("<details><summary>the first clause of a long note, long enough for a head; "
            "<em>(more)</em></summary>") in html
    assert html.count('class="claim-row"') == 1 and 'id="claim-ukf.R"' in html
