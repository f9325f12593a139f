"""The papermill -> Jupyter Book pipeline: on a tiny book in tmp_path, and one fast
end-to-end build of the real book."""
import json
import re
import time
from pathlib import Path

import pytest

from pvdse_helpers import build as B
from pvdse_helpers.build import pipeline, scheduling
from pvdse_helpers.__main__ import main
from pvdse_helpers.paper import load_ledger

from conftest import ROOT, require_system_packages, write_tiny_notebook
from pvdse_helpers.figure_audit import COLUMN_PX, MIN_TEXT_PX, displayed_text_px


# ------------------------------------------------------------------ units, no kernel
def test_toc_lists_missing_notebook(tiny_book):
    (tiny_book.book / "_toc.yml").write_text(
        "format: jb-book\nroot: intro\nchapters:\n- file: 01_models\n- file: 02_missing\n")
    with pytest.raises(B.BuildError, match="lists '02_missing'.*02_missing.ipynb"):
        B.resolve_toc(tiny_book)


def test_toc_resolves_pages_and_notebooks(tiny_book):
    pages = B.resolve_toc(tiny_book)
    assert [(p.name, p.is_notebook) for p in pages] == [("intro", False), ("01_models", True)]


def test_input_hash_tracks_every_input(tiny_book, tmp_path):
    nb = tiny_book.notebooks / "01_models.ipynb"
    helper = tmp_path / "pkg"
    helper.mkdir()
    (helper / "m.py").write_text("a = 1\n")
    h = B.input_hash(nb, {"fast": True}, (helper,))
    assert h == B.input_hash(nb, {"fast": True}, (helper,))
    assert h != B.input_hash(nb, {"fast": False}, (helper,))
    (helper / "m.py").write_text("a = 2\n")
    h2 = B.input_hash(nb, {"fast": True}, (helper,))
    assert h2 != h
    write_tiny_notebook(nb, extra_source="x = 1\n")
    assert B.input_hash(nb, {"fast": True}, (helper,)) != h2


def test_cache_key_ignores_docstrings_comments_and_prose(tmp_path):
    from pvdse_helpers.codehash import file_digest

    py = tmp_path / "m.py"
    py.write_text('"""Doc."""\ndef f(x):\n    """Doc."""\n    return x + 1  # one\n')
    key = file_digest(py)
    py.write_text('"""Other doc."""\n# a comment\ndef f(x):\n    """Other."""\n\n    return x + 1\n')
    assert file_digest(py) == key
    py.write_text('"""Doc."""\ndef f(x):\n    """Doc."""\n    return x + 2\n')
    assert file_digest(py) != key
    py.write_text('"""Doc."""\ndef f(x):\n    return "Doc."\n')          # a string, not a docstring
    assert file_digest(py) != key
    nb = write_tiny_notebook(tmp_path / "n.ipynb")
    key = file_digest(nb)
    doc = json.loads(nb.read_text())
    for c in doc["cells"]:
        c["source"] = "".join(c["source"])
    doc["cells"][0]["source"] = "# Other title"                           # prose
    doc["cells"][1]["source"] = doc["cells"][1]["source"].replace("quick mode", "other")
    nb.write_text(json.dumps(doc))
    assert file_digest(nb) == key
    doc["cells"][1]["source"] = doc["cells"][1]["source"].replace("fail = False", "fail = True")
    nb.write_text(json.dumps(doc))
    assert file_digest(nb) != key
    doc = json.loads(write_tiny_notebook(nb).read_text())
    doc["cells"].insert(1, {"cell_type": "markdown", "metadata": {}, "source": "more"})
    nb.write_text(json.dumps(doc))
    assert file_digest(nb) != key                                          # structure counts


def test_digests_outlive_the_process_and_a_damaged_store_is_replaced(tmp_path, monkeypatch):
    """A digest computed once is read back from the store by a new process (here: a
    cleared memory) instead of parsing the file again; a damaged store is ignored and
    replaced; the store keeps its newest MAX_STORED entries."""
    from pvdse_helpers import codehash

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(codehash, "_DIGESTS", {})
    monkeypatch.setattr(codehash, "_UNSAVED", None)
    py = tmp_path / "m.py"
    py.write_text("def f(x):\n    return x + 1\n")
    key = codehash.file_digest(py)
    codehash.save_digests()
    assert codehash.store_path().is_file()
    monkeypatch.setattr(codehash, "_DIGESTS", {})
    monkeypatch.setattr(codehash, "_UNSAVED", None)
    parsed = []
    monkeypatch.setattr(codehash, "_digest", lambda *a: parsed.append(a) or b"x" * 32)
    assert codehash.file_digest(py) == key and parsed == []           # read, not parsed
    py.write_text("def f(x):\n    return x + 2\n")
    assert codehash.file_digest(py) == b"x" * 32 and len(parsed) == 1  # new bytes: parsed
    codehash.store_path().write_text("{damaged")
    monkeypatch.setattr(codehash, "_DIGESTS", {})
    monkeypatch.setattr(codehash, "_UNSAVED", None)
    assert codehash.file_digest(py) == b"x" * 32 and len(parsed) == 2
    monkeypatch.setattr(codehash, "MAX_STORED", 2)
    for i in range(3):
        (tmp_path / f"n{i}.py").write_text(f"a = {i}\n")
        codehash.file_digest(tmp_path / f"n{i}.py")
    codehash.save_digests()
    assert len(json.loads(codehash.store_path().read_text())) == 2


def test_pages_take_the_current_prose():
    src = {"cells": [{"cell_type": "markdown", "source": "# New"},
                     {"cell_type": "code", "source": "a = 1"}]}
    executed = {"cells": [{"cell_type": "markdown", "source": "# Old"},
                          {"cell_type": "code", "metadata": {"tags": ["injected-parameters"]},
                           "source": "a = 2"},
                          {"cell_type": "code", "source": "a = 1", "outputs": []}]}
    out = B.refresh_markdown(executed, src)
    assert out["cells"][0]["source"] == "# New" and out["cells"][1]["source"] == "a = 2"
    src["cells"].append({"cell_type": "markdown", "source": "x"})
    executed["cells"][0]["source"] = "# Old"
    assert B.refresh_markdown(executed, src)["cells"][0]["source"] == "# Old"
    # a quick build's page (its note under the title) takes the current prose too
    src["cells"].pop()
    page, _ = B.page_notebook({"nbformat": 4, "nbformat_minor": 5,
                               "metadata": {"papermill": {"parameters": {"fast": True}}},
                               "cells": [dict(c) for c in executed["cells"]]})
    assert any("pvdse-fast-note" in c.get("metadata", {}).get("tags", []) for c in page["cells"])
    out = B.refresh_markdown(page, src)
    assert [c["source"] for c in out["cells"] if c["cell_type"] == "markdown"][0] == "# New"


def test_mode_note_says_paper_settings_only_when_true():
    paper = {"changed": [], "parameters": {"fast": False, "n_seeds": 20}}
    quick = {"changed": ["fast"], "parameters": {"fast": True, "n_seeds": 20}}
    five = {"changed": ["n_seeds"], "parameters": {"fast": False, "n_seeds": 5}}
    assert "paper's settings" in B.build_mode_note({"a": paper, "b": paper})
    assert "quick one" in B.build_mode_note({"a": quick, "b": quick})
    for provs in ({"a": paper, "b": five}, {"a": quick, "b": five}, {"a": paper, "b": {}}):
        note = B.build_mode_note(provs)
        assert note.startswith("**Not every chapter ran at the paper's settings"), note
    assert "`b` (`n_seeds = 5`)" in B.build_mode_note({"a": paper, "b": five})


def test_provenance_names_what_changed():
    from pvdse_helpers import provenance as V

    prov = V.provenance("06_noise_sweep", {"n_seeds": 5, "fast": False},
                        {"n_seeds": 20, "fast": False, "gamma": None}, "ab" * 32, 3.25)
    assert prov["changed"] == ["n_seeds"] and prov["parameters"]["gamma"] is None
    if (ROOT / ".git").exists():      # git_state itself: tests/test_harness.py, in a repository it makes
        assert prov["git_sha"] and len(prov["git_sha"]) == 40 and prov["git_dirty"] in (True, False)
    else:
        assert prov["git_sha"] is None and prov["git_dirty"] is None
    assert set(V.TOOLS) | {"python"} == set(prov["versions"]) and prov["seconds"] == 3.2
    text = V.render_markdown(prov, cached=True)
    assert "taken from the build's cache" in text and "`n_seeds = 5`" in text
    assert "executed by this build (run time 1.0 s)" in V.render_markdown(prov, cached=False,
                                                                           seconds=1.0)
    assert "the paper's settings" in V.render_markdown({**prov, "changed": []})
    listed = V.render_markdown(prov, table=False)
    assert "|" not in listed and "- settings: changed from the defaults" in listed
    # the values that ran: a None resolved to the estimation default's value, saying so
    from pvdse_helpers.identify import ESTIMATION_DEFAULTS

    gamma = ESTIMATION_DEFAULTS["single_stage"].gamma
    assert f"`gamma` = `{gamma!r}` (the estimation default (15); none given)" in text
    assert "`n_seeds` = `5`; " in text and "parameters (as run)" in text
    # an older provenance (no effective values): the inputs, a None saying what it means;
    # a chapter without that knob's meaning does not
    old = {k: v for k, v in prov.items() if k != "effective"}
    assert "`gamma` = `None`, that is the estimation default (15)" in V.render_markdown(old)
    assert V.parameters_text({"chapter": "no_such_chapter", "parameters": {"gamma": None}}) \
        == "`gamma` = `None`"


def test_provenance_and_records_hold_the_values_that_ran(tmp_path):
    """Fast mode's values, not the parameters cell's, reach the provenance, the records
    stamped with it and the page's footer, each input they differ from shown beside."""
    import json

    from pvdse_helpers import provenance as V
    from pvdse_helpers.cache import write_records
    from pvdse_helpers.config import chapter

    nb = ROOT / "notebooks" / "01_models.ipynb"
    prov = B.chapter_provenance(nb, {"fast": True}, "0" * 64, 1.0)
    ran = chapter("01_models").configure({"fast": True})
    given = chapter("01_models").knob("t_end").default
    assert ran.t_end != given                      # fast mode shortens it: else no test
    assert prov["parameters"]["t_end"] == given    # the inputs stay the inputs
    assert prov["effective"]["values"]["t_end"] == ran.t_end
    assert prov["effective"]["adjusted"]["t_end"] == {"given": given, "why": "fast mode"}
    assert "Rg" not in prov["effective"]["adjusted"]     # what fast mode leaves alone
    page = {"nbformat": 4, "nbformat_minor": 5, "cells": []}
    footer = B.add_provenance_footer(page, prov)["cells"][-1]["source"]
    assert f"`t_end` = `{ran.t_end!r}` (fast mode; given `{given!r}`)" in footer
    path = write_records([{"id": "a", "value": 1, "status": "reproduced", "note": ""}], prov,
                         tmp_path / "r.json")
    (rec,) = json.loads(path.read_text())
    assert rec["provenance"]["effective"]["values"]["t_end"] == ran.t_end
    # a chapter without a schema has no effective values, and says its inputs
    assert V.effective_parameters("no_such_chapter", {"fast": True}) is None


def test_failure_message_names_cell_and_error():
    nb = {"cells": [
        {"cell_type": "markdown", "metadata": {"tags": ["papermill-error-cell-tag"]}, "source": "x"},
        {"cell_type": "markdown", "metadata": {}, "source": "# t"},
        {"cell_type": "code", "metadata": {"tags": ["parameters"]}, "source": "a = 1", "outputs": []},
        {"cell_type": "code", "metadata": {"tags": ["injected-parameters"]}, "source": "a = 2",
         "outputs": []},
        {"cell_type": "code", "metadata": {}, "source": "y = 1 / 0\nprint(y)", "outputs": [
            {"output_type": "error", "ename": "ZeroDivisionError", "evalue": "division by zero",
             "traceback": []}]}]}
    msg = B.failure_message("03_x", nb)
    assert "03_x" in msg and "cell 2" in msg and "'y = 1 / 0'" in msg
    assert "ZeroDivisionError: division by zero" in msg


def _page(html_dir, name, body):
    (html_dir / f"{name}.html").write_text(f"<html><body>{body}</body></html>")


def test_verify_html_finds_problems(tmp_path):
    html = tmp_path / "html"
    assert "produced nothing" in B.verify_html(html, ["intro"])[0]
    (html / "_images").mkdir(parents=True)
    (html / "_images" / "ok.png").write_bytes(b"\x89PNG....")
    (html / "_images" / "empty.png").write_bytes(b"")
    _page(html, "index", "")
    _page(html, "intro", '<img src="_images/ok.png"><img src="data:image/png;base64,iVBORw0K">')
    assert B.verify_html(html, ["intro"]) == []
    _page(html, "a", '<img src="_images/empty.png"><img src="_images/none.png">'
                     '<img src="https://example.org/x.png">')
    _page(html, "b", "<pre>Traceback (most recent call last):</pre>")
    problems = "\n".join(B.verify_html(html, ["intro", "a", "b", "c"]))
    assert "'_images/empty.png' is missing or empty" in problems
    assert "'_images/none.png' is missing or empty" in problems
    assert "remote image" in problems
    assert "page 'b' shows a Python traceback" in problems
    assert "toc page 'c' has no HTML" in problems


def test_notebook_errors(tmp_path):
    nb = {"cells": [{"cell_type": "code", "metadata": {}, "source": "", "outputs": [
        {"output_type": "stream", "name": "stderr", "text": "Traceback (most recent call last)"}]},
        {"cell_type": "code", "metadata": {"tags": ["raises-exception"]}, "source": "",
         "outputs": [{"output_type": "error", "ename": "E", "evalue": "", "traceback": []}]}]}
    p = tmp_path / "n.ipynb"
    p.write_text(json.dumps(nb))
    errs = B.notebook_errors(p)
    assert len(errs) == 1 and "cell 0 printed a traceback" in errs[0]


def test_bad_parameters_fail_early(tiny_book):
    with pytest.raises(Exception, match="parameter 'jobs' must be in"):
        B.build(tiny_book, jobs=0, progress=False)
    with pytest.raises(Exception, match="parameter 'timeout' must be in"):
        B.build(tiny_book, timeout=0, progress=False)
    with pytest.raises(B.BuildError, match="--only names \\['09_nothing'\\]"):
        B.build(tiny_book, only=["09_nothing"], progress=False)


# ------------------------------------------------------------------ the tiny book, end to end
def test_tiny_build_cache_force_and_failure(tiny_book_warm, monkeypatch):
    P = tiny_book_warm
    res = B.build(P, fast=True, progress=False)
    assert [(r.name, r.ok, r.cached) for r in res.runs] == [("01_models", True, False)]
    assert res.index_html.exists()
    for page in ("intro", "01_models", "reproduction"):
        assert (P.html / f"{page}.html").exists()
    chapter = (P.html / "01_models.html").read_text()
    images = re.findall(r'<img[^>]+src="([^"]+)"', chapter)
    assert images and all((P.html / src).stat().st_size > 0 for src in images)
    records = json.loads((P.executed / "01_models.claims.json").read_text())
    assert records[0]["id"] == "model.b_columns" and records[0]["note"] == "fast=True"
    assert records[0]["provenance"]["changed"] == ["fast"]
    report = (P.html / "reproduction.html").read_text()
    assert "model.b_columns" in report and "mg.sag" in report
    # provenance at the end of the page, the claims table's row anchored, the report linked
    assert "Provenance of this page" in chapter and "executed by this build" in chapter
    assert chapter.index("Provenance of this page") > chapter.index('id="claim-model.b_columns"')
    for part in ("fast", "input hash", "numpy", "pysindy", "jupyter-book", "changed from"):
        assert part in chapter, part
    assert 'href="01_models.html#claim-model.b_columns"' in report
    assert "This build is a quick one" in report and "ran every chapter at the paper" not in report
    assert "input hash" in report and "executed by this build" in report
    executed = P.executed / "01_models.ipynb"
    good = executed.read_bytes()
    assert json.loads(good)["metadata"]["papermill"]["parameters"]["fast"] is True
    # the chapter's figure audit, beside its cache entry: its one figure, unlabelled
    audit = B.audit_file("01_models", P)
    lines = [json.loads(ln) for ln in audit.read_text().splitlines()]
    assert [r["problems"] for r in lines] == [["x label", "y label"]]
    assert "figures_sha256" in json.loads((P.executed / "01_models.hash").read_text())

    # unchanged inputs: not re-executed; --force: re-executed
    pages = B.resolve_toc(P)
    again = B.execute(pages, P, fast=True, progress=False)
    assert again[0].cached and again[0].seconds == 0
    assert [json.loads(ln) for ln in audit.read_text().splitlines()] == lines   # kept
    # a lost audit is a damaged entry: named, and the chapter re-executes
    audit.unlink()
    assert "figure audit" in B.cache_problem("01_models", P)
    redone = B.execute(pages, P, fast=True, progress=False)
    assert not redone[0].cached and len(audit.read_text().splitlines()) == 1
    forced = B.execute(pages, P, fast=True, force=True, progress=False)
    assert not forced[0].cached and forced[0].ok
    # an edit of a helper's docstring or comment, or of a chapter's comment or prose,
    # re-executes nothing
    (P.hash_inputs[0] / "module.py").write_text('"""The module."""\nVERSION = 1  # one\n')
    nb_json = json.loads((P.notebooks / "01_models.ipynb").read_text())
    nb_json["cells"][0]["source"] = "# Tiny chapter\n\nNew prose."
    nb_json["cells"][2]["source"] = "# a comment\n" + "".join(nb_json["cells"][2]["source"])
    (P.notebooks / "01_models.ipynb").write_text(json.dumps(nb_json))
    assert B.is_cached(pages[1], P, {"fast": True})
    assert B.is_cached(pages[1], P, {"fast": True})
    (P.hash_inputs[0] / "module.py").write_text("VERSION = 2\n")   # a helper changed
    assert not B.is_cached(pages[1], P, {"fast": True})
    assert not B.execute(pages, P, fast=True, progress=False)[0].cached

    # a failing notebook: named cell, output in build/failed, last good copy untouched
    good = executed.read_bytes()
    fails = B.execute(pages, P, fast=True, parameters={"01_models": {"fail": True}},
                      progress=False)
    assert not fails[0].ok
    assert "01_models failed in cell 2" in fails[0].error
    assert "RuntimeError: tiny notebook asked to fail" in fails[0].error
    assert (P.failed / "01_models.ipynb").exists()
    assert executed.read_bytes() == good
    assert json.loads((P.executed / "01_models.claims.json").read_text())[0]["note"] == "fast=True"

    # a broken HTML result is never swapped in (the chapter cached: no kernel runs)
    assert B.is_cached(pages[1], P, {"fast": True})
    good_html = (P.html / "01_models.html").read_bytes()
    marker = P.html / "marker.txt"
    marker.write_text("last good")
    with monkeypatch.context() as patch:
        patch.setattr(pipeline, "verify_html", lambda *a, **k: ["an image is missing"])
        with pytest.raises(B.BuildError, match="last good build/html kept"):
            B.build(P, fast=True, progress=False)
    assert marker.read_text() == "last good"
    assert (P.html / "01_models.html").read_bytes() == good_html

    # the same through the command line: exit code 1, the HTML still there
    write_tiny_notebook(P.notebooks / "01_models.ipynb",
                        extra_source="raise ValueError('broken chapter')\n")
    rc = main(["build", "--fast", "--no-progress", "--book-dir", str(P.book),
               "--notebooks-dir", str(P.notebooks), "--build-dir", str(P.build)])
    assert rc == 1
    assert executed.read_bytes() == good
    assert (P.html / "01_models.html").exists()


def test_run_command_writes_into_out(tiny_book, tmp_path, capsys):
    out = tmp_path / "rerun"
    rc = main(["run", str(tiny_book.notebooks / "01_models.ipynb"), "-p", "fast", "true",
               "--out", str(out), "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert str(out / "01_models.ipynb") in printed
    rec = json.loads((out / "claims" / "01_models.json").read_text())
    assert rec[0]["note"] == "fast=True"
    prov = rec[0]["provenance"]
    assert prov["chapter"] == "01_models" and prov["changed"] == ["fast"]
    assert prov["parameters"] == {"fast": True, "fail": False} and prov["seconds"] > 0
    rc = main(["run", "no_such_chapter", "--out", str(out)])
    assert rc == 2


# ------------------------------------------------------------------ the real book
def test_kernel_env_names_the_figure_audit(tmp_path, monkeypatch):
    monkeypatch.setenv("PVDSE_FIGURE_AUDIT", "/elsewhere")
    env = B.kernel_env(tmp_path / "claims", figure_audit=tmp_path / "audit", notebook="04_ukf")
    assert env["PVDSE_FIGURE_AUDIT"] == str(tmp_path / "audit") and env["PVDSE_NOTEBOOK"] == "04_ukf"
    env = B.kernel_env(tmp_path / "claims")                  # a plain run: no audit
    assert "PVDSE_FIGURE_AUDIT" not in env and "PVDSE_NOTEBOOK" not in env


def test_every_chapter_figure_reads(real_book):
    """The audit of every figure the book's chapters rendered (kept beside each cache
    entry, so a chapter taken from the cache counts too): every Axes has an x and a y
    label with a unit in [brackets] and a title in words, no figure has texts on each
    other, tick labels run together or a legend on its data (``figure_audit.layout_problems``),
    its text is high enough in the column at the width of the image shown, and every
    chapter drew."""
    paths, _ = real_book
    problems = []
    for name in [p.name for p in B.resolve_toc(paths) if p.is_notebook]:
        audit = B.audit_file(name, paths)
        lines = [json.loads(ln) for ln in audit.read_text().splitlines() if ln.strip()] \
            if audit.exists() else []
        if not lines:
            problems.append(f"{name}: no figure audit lines ({audit})")
        for rec in lines:
            if rec["problems"]:
                problems.append(f"{name}: figure {rec['figure']!r}, axes {rec['axes']!r} "
                                f"(x {rec['xlabel']!r}, y {rec['ylabel']!r}): "
                                + "; ".join(rec["problems"]))
        # the text as a reader sees it in the 688 px column
        for fig, w, f in sorted({(r["figure"], r.get("width_in"), r.get("min_font_pt")) for r in lines
                                 if r.get("width_in")}, key=str):
            px = displayed_text_px(w, f)
            if px < MIN_TEXT_PX:
                problems.append(f"{name}: figure {fig!r} ({w:.3g} in wide, smallest font {f:g} pt) "
                                f"shows its text {px:.3g} px high in the {COLUMN_PX} px column "
                                f"(at least {MIN_TEXT_PX:g} px)")
    assert not problems, "\n".join(problems)


def test_real_book_builds(real_book):
    paths, res = real_book
    assert not res.failed, "\n".join(r.error for r in res.failed)
    toc = B.toc_files(paths.book)
    assert res.index_html.exists()
    for name in toc + ["reproduction"]:
        assert (paths.html / f"{name}.html").exists(), name
    assert B.verify_html(paths.html, res.pages,
                         [paths.executed / f"{p.name}.ipynb" for p in B.resolve_toc(paths)
                          if p.is_notebook]) == []
    chapters = [p.name for p in B.resolve_toc(paths) if p.is_notebook]
    for name in chapters:
        page = (paths.html / f"{name}.html").read_text()
        assert "Traceback (most recent call last)" not in page
        for src in re.findall(r'<img[^>]+src="([^"]+)"', page):
            if not src.startswith("data:"):
                assert (paths.html / src).stat().st_size > 0, (name, src)


def test_reproduction_page_lists_every_claim(real_book):
    paths, _ = real_book
    page = (paths.html / "reproduction.html").read_text()
    for claim in load_ledger():
        assert claim["id"] in page, claim["id"]
    assert re.search(r"\d+ claims:", page)


def test_every_claim_is_recorded_by_the_chapter_its_ledger_names(real_book):
    """The report groups claims by the ledger's chapter: a claim recorded by another
    chapter would be listed (and counted) under the wrong one."""
    from pvdse_helpers.paper import ledger_index

    paths, _ = real_book
    owner = {cid: c["notebook"] for cid, c in ledger_index().items()}   # both ledgers
    wrong = [(rec["id"], f.name.split(".")[0], owner.get(rec["id"]))
             for f in sorted(paths.executed.glob("*.claims.json"))
             for rec in json.loads(f.read_text())
             if owner.get(rec["id"]) != f.name.split(".")[0]]
    assert not wrong, wrong


def test_only_executes_the_named_chapters(tiny_book):
    P = tiny_book
    write_tiny_notebook(P.notebooks / "02_identification.ipynb")
    (P.book / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n"
                                     "- file: 01_models\n- file: 02_identification\n")
    res = B.build(P, fast=True, only=["02_identification"], progress=False)
    assert [r.name for r in res.runs] == ["02_identification"]
    assert any("01_models has no executed copy" in w for w in res.warnings)
    assert (P.html / "02_identification.html").exists()
    assert not (P.html / "01_models.html").exists()


# ------------------------------------------------------------------ what the pages show
def _stream(text, name="stderr"):
    return {"output_type": "stream", "name": name, "text": text}


def test_page_notebook_removes_progress_debris_and_notes_quick_builds():
    bars = ("/x/tqdm/auto.py:21: TqdmWarning: IProgress not found. Please update jupyter "
            "and ipywidgets.\n  from .autonotebook import tqdm as notebook_tqdm\n")
    nb = {"nbformat": 4, "nbformat_minor": 5,
          "metadata": {"papermill": {"parameters": {"fast": True}}},
          "cells": [{"cell_type": "markdown", "metadata": {}, "source": "# Title"},
                    {"cell_type": "code", "metadata": {}, "source": "", "outputs": [
                        _stream(bars),
                        _stream("\rsweep:   0%|          | 0/4 [00:00<?, ?it/s]"),
                        _stream("\rsweep: 100%|##########| 4/4 [00:01<00:00,  3.9it/s]\n"),
                        _stream("\rmicrogrid: 30001step [00:00, 80303.64step/s]\n"),
                        _stream("UserWarning: the fit did not converge [seed 3]\n"),
                        _stream("result 3/4 [ok]\n", name="stdout")]}]}
    page, left = B.page_notebook(nb)
    outs = page["cells"][2]["outputs"]
    assert [o["text"] for o in outs] == ["UserWarning: the fit did not converge [seed 3]\n",
                                         "result 3/4 [ok]\n"]
    assert left == ["cell 1: UserWarning: the fit did not converge [seed 3]"]
    note = page["cells"][1]
    assert note["cell_type"] == "markdown" and "fast = True" in note["source"]
    assert len(nb["cells"]) == 2 and len(nb["cells"][1]["outputs"]) == 6   # input untouched
    nb["metadata"]["papermill"]["parameters"]["fast"] = False
    assert len(B.page_notebook(nb)[0]["cells"]) == 2                        # no note


def _fake_cache_entry(paths, name, records, parameters=None):
    """A sound cache entry for chapter ``name`` without executing it: the tiny notebook
    as the executed copy, ``records`` with their provenance, the manifest."""
    import hashlib

    paths.executed.mkdir(parents=True, exist_ok=True)
    nb = write_tiny_notebook(paths.executed / f"{name}.ipynb")
    prov = B.chapter_provenance(nb, parameters or {"fast": False}, "0" * 64, 1.0)
    rec = B.write_records(records, prov, paths.executed / f"{name}.claims.json")
    digest = lambda f: hashlib.sha256(f.read_bytes()).hexdigest()      # noqa: E731
    (paths.executed / f"{name}.hash").write_text(json.dumps(
        {"version": B.MANIFEST_VERSION, "key": "0" * 64, "notebook_sha256": digest(nb),
         "claims_sha256": digest(rec), "provenance": prov}))
    return nb


def test_report_page_is_a_dashboard_with_links(tiny_book, tmp_path):
    """The summary (a row per chapter with its provenance line), one section per status,
    each chapter's full provenance; a built chapter is linked, one left out is not."""
    from pvdse_helpers import paper as claims

    rec = claims.Recorder("01_models", load_ledger(tiny_book.ledger))
    rec.record("model.b_columns", True, note="a long note " * 30)
    page = tmp_path / "reproduction.md"
    executed = _fake_cache_entry(tiny_book, "01_models", rec.records)
    B.write_report_page(tiny_book, page, executed=[executed])
    text = page.read_text()
    ledger = load_ledger(tiny_book.ledger)
    assert "[Tiny chapter](01_models.ipynb)" in text          # a built chapter is linked
    assert "(02_identification.ipynb)" not in text            # one left out is not
    assert "No chapter has been executed" not in text
    claim = next(c for c in ledger if c["id"] == "model.b_columns")
    assert claim["statement"].split(",")[0] in text
    # the summary row: chapter, provenance line (the chapters' differ: one executed, one
    # not), claims, then the counts of the statuses some claim has (reproduced, not yet),
    # then the results beyond the paper
    assert re.search(r"\| \[Tiny chapter\]\(01_models.ipynb\) \| paper's settings; git [^|]*\| "
                     r"\d+ \| 1 \| \d+ \| \d+ \|$", text, re.M)
    # every chapter of the ledgers has its row, those with only extension results marked
    n_ext = sum(c["ledger"] == "extension" for c in ledger)
    assert re.search(r"^\| 10_noise_statistics <small>\(beyond the paper\)</small> \|", text, re.M)
    assert f'<a href="#extension-results"><strong>{n_ext}</strong></a> |' in text
    assert "corrected</a>" not in text.split("(claims-")[0]    # no column for a status no claim has
    n_paper = sum(c["ledger"] == "paper" for c in ledger)      # the summary counts the paper's claims
    assert f"| **all chapters** |  | **{n_paper}** |" in text
    # the status sections, the claims that need attention first, then the provenance
    assert text.index("(claims-not-reproduced-yet)=") < text.index("(claims-reproduced)=")
    assert text.index("(claims-reproduced)=") < text.index("## Provenance of each chapter")
    assert "### Tiny chapter" in text and "- chapter: `notebooks/01_models.ipynb`" in text
    assert "Iod*Vod" not in text                               # no stray emphasis


def test_claims_substitutions_count_the_paper_and_its_extension(tmp_path):
    """The counts the intro reads are the report's, the extension counted apart; they
    reach the staged book's configuration as MyST substitutions."""
    import pandas as pd
    import yaml

    table = pd.DataFrame({"id": ["a", "b", "c", "ext.d"],
                          "status": ["reproduced", "differs", "differs", "reproduced"],
                          "ledger": ["paper", "paper", "paper", "extension"]})
    subs = B.claims_substitutions(table)
    assert subs["claims_total"] == "3" and subs["claims_differs"] == "2"
    assert subs["claims_reproduced"] == "1" and subs["claims_not_reproduced_yet"] == "0"
    assert subs["claims_left_text"] == "leaves none unreproduced"
    left = B.claims_substitutions(table.assign(status=["not-reproduced-yet", "differs", "differs", "reproduced"]))
    assert left["claims_left_text"] == "has 1 not yet reproduced"
    assert subs["extension_total"] == "1" and subs["extension_reproduced"] == "1"
    assert B.claims_substitutions(table.drop(columns="ledger"))["claims_total"] == "4"
    # the verdicts' robustness, counted over the recorded ones (no column: none assessed)
    assert (subs["claims_robust"], subs["claims_fragile"], subs["claims_not_assessed"]) == ("0", "0", "3")
    judged = B.claims_substitutions(table.assign(
        robustness=["robust", "fragile: flips under PMU", "", "fragile: 1 of 3 seeds flips"]))
    assert (judged["claims_robust"], judged["claims_fragile"], judged["claims_not_assessed"]) == ("1", "1", "0")
    assert judged["extension_fragile"] == "1"
    config = tmp_path / "_config.yml"
    config.write_text("title: t\nparse:\n  myst_enable_extensions: [substitution]\n"
                      "  myst_substitutions:\n    kept: 1\n")
    B.write_substitutions(config, subs)
    parse = yaml.safe_load(config.read_text())["parse"]
    assert parse["myst_enable_extensions"] == ["substitution"]
    assert parse["myst_substitutions"]["kept"] == 1
    assert parse["myst_substitutions"]["claims_differs"] == "2"


def test_the_intro_reads_only_substitutions_the_build_makes():
    """Every ``{{ name }}`` of the intro is a count the build substitutes, the robust and
    fragile verdicts among them."""
    import pandas as pd

    names = set(re.findall(r"\{\{\s*([A-Za-z_]+)\s*\}\}", (ROOT / "book" / "intro.md").read_text()))
    subs = B.claims_substitutions(pd.DataFrame({"id": ["a"], "status": ["reproduced"],
                                                "ledger": ["paper"], "robustness": ["robust"]}))
    subs.update(B.settings_substitutions({}))
    assert {"claims_robust", "claims_fragile", "claims_not_assessed", "build_settings"} <= names
    assert names <= set(subs), names - set(subs)


def test_the_intro_names_the_settings_of_its_build():
    """"In words, at the paper's settings" only when every chapter ran at its defaults; a
    quick build says it is one, a build with other changes says so."""
    paper = {"parameters": {"fast": False}, "changed": []}
    quick = {"parameters": {"fast": True}, "changed": ["fast"]}
    other = {"parameters": {"fast": False, "gamma": 9}, "changed": ["gamma"]}
    words = lambda provs: B.settings_substitutions(provs)["build_settings"]  # noqa: E731
    assert words({"01_models": paper, "04_ukf": paper}) == "at the paper's settings"
    assert "quick build" in words({"01_models": quick, "04_ukf": quick})
    assert "paper's settings" not in words({"01_models": quick}).split("than")[0]
    mixed = words({"01_models": paper, "04_ukf": other})
    assert mixed != "at the paper's settings" and "reproduction.md" in mixed


def test_claim_anchors_are_the_claims_tables_rows(tmp_path):
    """The report links to a claim's row in the claims table of the chapter that shows it:
    the rows :meth:`Recorder.table` anchors, found in an executed notebook's outputs."""
    from pvdse_helpers.paper import Recorder, anchor_rows

    rec = Recorder("01_models")
    rec.record("model.b_columns", True, note="x")
    rec.record("model.dc_link_term", True, note="y")
    html = rec.table()._repr_html_()
    rows = re.findall(r"<tr[^>]*>", html.split("<tbody")[1])
    assert rows == ['<tr id="claim-model.b_columns" data-claim="model.b_columns" class="claim-row">',
                    '<tr id="claim-model.dc_link_term" data-claim="model.dc_link_term" class="claim-row">']
    # a row's own class is kept beside the anchor's
    assert 'class="claim-row odd"' in anchor_rows('<table><tbody><tr class="odd"><td>a</td></tr>',
                                                  ["a.b"])
    nb = {"cells": [{"cell_type": "code", "source": "", "metadata": {}, "outputs": [
        {"output_type": "execute_result", "data": {"text/html": html, "text/plain": ""}}]},
        {"cell_type": "code", "source": "", "metadata": {}, "outputs": [
            {"output_type": "display_data", "data": {"text/html": "<table><tbody><tr><td>x</td>"}}]}]}
    path = tmp_path / "n.ipynb"
    path.write_text(json.dumps(nb))
    assert B.claim_anchors(path) == ["model.b_columns", "model.dc_link_term"]


def test_stage_keeps_toc_order_and_options(tiny_book):
    P = tiny_book
    (P.book / "_toc.yml").write_text("format: jb-book\nroot: intro\noptions:\n  numbered: true\n"
                                     "chapters:\n- file: 01_models\n- file: reproduction\n"
                                     "- file: references\n")
    pages = B.resolve_toc(P)
    assert [p.name for p in pages] == ["intro", "01_models", "references"]
    names, _ = B.stage(pages, P, P.build / "staging", executed_names=set())
    assert names == ["intro", "reproduction", "references"]
    import yaml

    toc = yaml.safe_load((P.build / "staging" / "_toc.yml").read_text())
    assert toc["options"] == {"numbered": True}
    assert [c["file"] for c in toc["chapters"]] == ["reproduction", "references"]


def test_chapters_run_in_the_book_style(tmp_path):
    """A chapter that never calls plots.apply_style still draws in the book's style."""
    import nbformat as nbf

    nb = nbf.v4.new_notebook()
    nb.cells = [nbf.v4.new_code_cell("import matplotlib\n"
                                     "print(matplotlib.rcParams['axes.spines.top'], "
                                     "matplotlib.rcParams['axes.prop_cycle'].by_key()['color'][1])")]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    src = tmp_path / "style.ipynb"
    nbf.write(nb, str(src))
    res = B.run_notebook(src, tmp_path / "out" / "style.ipynb", {}, timeout=120)
    assert res.ok, res.error
    out = json.loads(res.output.read_text())["cells"][0]["outputs"][0]["text"]
    from pvdse_helpers.plots import CYCLE

    assert "".join(out).split() == ["False", CYCLE[1]]


def test_real_book_pages_are_clean(real_book):
    """No progress-bar debris or tqdm notice in any page; every other stderr output that
    reached a page is a build warning, and there is none; quick chapters say so."""
    paths, res = real_book
    leaks = [w for w in res.warnings if w.startswith("stderr output left")]
    assert not leaks, "\n".join(leaks)
    for name in [p.name for p in B.resolve_toc(paths) if p.is_notebook]:
        page = (paths.html / f"{name}.html").read_text()
        assert "TqdmWarning" not in page, name
        assert not re.search(r"\d+%\|", page), f"{name}: a progress bar reached the page"
        assert "Quick build: this page was executed with" in page, name
    report = (paths.html / "reproduction.html").read_text()
    assert "This build is a quick one" in report


def test_default_cache_key_covers_helper_sources_data_and_environment(tiny_book):
    """The real book's cache key (``Paths()``'s default inputs) must change with any edit
    of the helper package, the data or the pinned environment."""
    inputs = [Path(p).resolve() for p in B.Paths().hash_inputs]

    def covered(f):
        f = f.resolve()
        return any(f == p or p in f.parents for p in inputs)

    sources = sorted((ROOT / "pvdse_helpers").rglob("*.py"))
    assert sources
    assert [f for f in sources if not covered(f)] == []
    data = [f for f in (ROOT / "data").rglob("*") if f.is_file()]
    assert data and [f for f in data if not covered(f)] == []
    assert covered(ROOT / "environment.txt")
    # input_hash's own default is the same set of inputs
    nb = tiny_book.notebooks / "01_models.ipynb"
    assert B.input_hash(nb, {}) == B.input_hash(nb, {}, B.Paths().hash_inputs)


# ------------------------------------------------------------------ the PDF
PDF_TOOLS = ("latexmk", "xelatex")


def test_pdf_of_the_tiny_book(tiny_book):
    """``build(pdf=True)`` writes build/pdf/pvdse.pdf from the same staged pages, offline
    (.ci/run installs the TeX packages the README lists)."""
    import shutil

    require_system_packages([t for t in PDF_TOOLS if shutil.which(t) is None],
                            "latexmk texlive-xetex texlive-latex-extra texlive-fonts-recommended "
                            "texlive-fonts-extra fonts-freefont-otf lmodern tex-gyre")
    res = B.build(tiny_book, fast=True, jobs=1, progress=False, pdf=True)
    pdf = tiny_book.build / "pdf" / "pvdse.pdf"
    assert not res.failed and pdf.exists()
    head = pdf.read_bytes()
    assert head.startswith(b"%PDF") and len(head) > 10_000


#: glue roles a page still shows as text (a role inside inline code is not read), by
#: page; none left. The test fails when a count changes.
LITERAL_GLUE_KNOWN: dict = {}


def test_prose_numbers_reach_the_pages(real_book):
    """Every glue role and substitution resolved (no such build warning, none left as
    source text), and the intro's counts of claims are the report's."""
    paths, res = real_book
    unresolved = [w for w in res.warnings if "glue" in w.lower() or "substitution" in w.lower()]
    assert not unresolved, "\n".join(unresolved)
    names = ["intro"] + [p.name for p in B.resolve_toc(paths) if p.is_notebook]
    for name in names:
        html_text = (paths.html / f"{name}.html").read_text()
        assert html_text.count("{glue:") == LITERAL_GLUE_KNOWN.get(name, 0), \
            f"{name}: a glue role shows as text"
        assert "{{" not in html_text, f"{name}: a substitution shows as text"
    intro = re.sub(r"<[^>]+>", "", (paths.html / "intro.html").read_text())
    report = re.sub(r"<[^>]+>", "", (paths.html / "reproduction.html").read_text())
    total = re.search(r"(\d+) claims:", report).group(1)
    differs = re.search(r"⚠ (\d+) differs", report).group(1)
    assert re.search(rf"Of the paper’s\s+{total}\s+claims", intro) or \
        re.search(rf"Of the paper's\s+{total}\s+claims", intro), intro[:2000]
    assert re.search(rf"finds\s+{differs}\s+that differ", intro)


def test_chapters_start_longest_first_by_their_last_run(tmp_path):
    """Without a manifest a chapter's expected share orders it; with one, its last run's
    seconds do (a damaged manifest falls back to the expected share)."""
    paths = B.Paths(build=tmp_path / "build")
    pages = [B.Page(n, tmp_path / f"{n}.ipynb", True) for n in ("01_models", "02_identification", "new")]
    order = sorted(pages, key=lambda p: -scheduling._last_seconds(p, paths))
    assert [p.name for p in order] == ["02_identification", "01_models", "new"]
    # a fast build orders by its own expected shares
    pages += [B.Page("12_identification_benchmark", tmp_path / "12.ipynb", True)]
    full = sorted(pages, key=lambda p: -scheduling._last_seconds(p, paths))
    fast = sorted(pages, key=lambda p: -scheduling._last_seconds(p, paths, fast=True))
    assert [p.name for p in full][0] == "12_identification_benchmark"
    assert [p.name for p in fast][:2] == ["02_identification", "12_identification_benchmark"]
    pages = pages[:3]
    paths.executed.mkdir(parents=True)
    B.cache_files("01_models", paths)[2].write_text(json.dumps({"provenance": {"seconds": 1e4}}))
    B.cache_files("02_identification", paths)[2].write_text("{damaged")
    order = sorted(pages, key=lambda p: -scheduling._last_seconds(p, paths))
    assert [p.name for p in order] == ["01_models", "02_identification", "new"]


def test_every_chapter_has_an_expected_share_in_both_modes():
    """A chapter missing from the expected shares starts last in a clean build, however
    long it runs."""
    names = {p.stem for p in (ROOT / "notebooks").glob("*.ipynb")}
    assert set(scheduling.EXPECTED_SECONDS) == names
    assert set(scheduling.EXPECTED_SECONDS_FAST) == names


def test_the_build_compiles_only_the_groups_its_chapters_use(monkeypatch):
    from pvdse_helpers import warmup

    assert scheduling.warm_groups([]) == []
    assert scheduling.warm_groups(["01_models"]) == ["plants"]
    assert scheduling.warm_groups(["03_observability", "04_ukf"]) == [
        g for g in warmup.GROUPS if g in ("plants", "ukf")]
    assert scheduling.warm_groups(["08_microgrid"]) == list(warmup.GROUPS)   # not listed: all
    # a group brings the groups it must follow, and theirs
    monkeypatch.setattr(scheduling, "CHAPTER_GROUPS", {"x": ("microgrid",)})
    monkeypatch.setattr(scheduling, "GROUPS", {"a": None, "plants": None, "microgrid": None})
    monkeypatch.setattr(scheduling, "NEEDS", {"microgrid": ("plants",), "plants": ("a",)})
    assert scheduling.warm_groups(["x"]) == ["a", "plants", "microgrid"]


def test_the_schedule_starts_each_task_once_its_needs_have_ended():
    import threading

    events, lock = [], threading.Lock()

    def task(name, secs):
        with lock:
            events.append(("start", name))
        time.sleep(secs)
        with lock:
            events.append(("end", name))
        return name

    T = scheduling._Task
    tasks = [T("numba:ukf", (), task, ("numba:ukf", 0.05)),
             T("numba:plants", (), task, ("numba:plants", 0.3)),
             T("numba:microgrid", ("numba:plants",), task, ("numba:microgrid", 0.3)),
             T("08", ("numba:plants", "numba:ukf", "numba:microgrid"), task, ("08", 0.05)),
             T("02", ("numba:plants",), task, ("02", 0.05)),
             T("other", ("not-scheduled",), task, ("other", 0.0))]
    ended = []
    scheduling._schedule(tasks, 2, lambda t, r: ended.append(r))
    at = {e: i for i, e in enumerate(events)}
    assert sorted(ended) == sorted(t.name for t in tasks)
    assert at[("start", "numba:microgrid")] > at[("end", "numba:plants")]
    assert at[("start", "08")] > at[("end", "numba:microgrid")]
    # 02 needs only the plants: it runs beside the microgrid's compile, not after it
    assert at[("end", "numba:plants")] < at[("start", "02")] < at[("end", "numba:microgrid")]
    # a need that is not in the schedule is no wait: "other" took the first free thread
    assert at[("start", "other")] < at[("end", "numba:microgrid")]
    with pytest.raises(B.BuildError, match="waits in a circle: a needs"):
        scheduling._schedule([T("a", ("b",), task, ("a", 0)), T("b", ("a",), task, ("b", 0))], 2)
    with pytest.raises(ZeroDivisionError):             # a task's error propagates
        scheduling._schedule([T("a", (), lambda: 1 / 0)], 1)


def test_chapter_groups_name_chapters_and_groups():
    from pvdse_helpers.warmup import CHAPTER_GROUPS, GROUPS, NEEDS

    names = {p.stem for p in (B.REPO_ROOT / "notebooks").glob("*.ipynb")}
    assert set(CHAPTER_GROUPS) <= names
    for groups in list(CHAPTER_GROUPS.values()) + list(NEEDS.values()):
        assert set(groups) <= set(GROUPS)
    # the microgrid's loop calls the plants' kernels: compiled before them it takes twice
    assert NEEDS["microgrid"] == ("plants",)
