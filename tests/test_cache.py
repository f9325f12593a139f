"""The build's cache entries (pvdse_helpers.cache): where an entry's files live, the claim
records read, stamped and written back, the manifest written last and read only from a
sound entry; on hand-made entries in a temporary folder (no build). Damage to an entry:
tests/test_cache_damage.py."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from conftest import run_under_ascii_locale
from pvdse_helpers import cache as C

PROV = {"chapter": "01_models", "changed": []}


def _paths(tmp_path):
    return SimpleNamespace(executed=tmp_path / "executed")


def _entry(paths, name="01_models", audit=True):
    """The files of an entry as the build writes them, the manifest last."""
    nb, rec, _ = C.cache_files(name, paths)
    nb.parent.mkdir(parents=True, exist_ok=True)
    nb.write_text(json.dumps({"cells": []}), encoding="utf-8")
    C.write_records([{"id": "model.b_columns", "value": True}], PROV, rec)
    if audit:
        C.audit_file(name, paths).write_text(json.dumps({"figure": 1}) + "\n", encoding="utf-8")
    return C.write_manifest(name, paths, "k" * 64, PROV)


def test_an_entrys_files_sit_beside_each_other_under_the_chapters_name(tmp_path):
    paths = _paths(tmp_path)
    nb, rec, man = C.cache_files("04_ukf", paths)
    assert (nb, rec, man) == (paths.executed / "04_ukf.ipynb", paths.executed / "04_ukf.claims.json",
                              paths.executed / "04_ukf.hash")
    assert C.audit_file("04_ukf", paths) == paths.executed / "04_ukf.figures.jsonl"


def test_sha256_is_the_digest_of_the_bytes(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"\x00pvdse\n")
    assert C.sha256(f) == hashlib.sha256(b"\x00pvdse\n").hexdigest()
    assert C.sha256(str(f)) == C.sha256(f)


def test_write_records_stamps_each_record_and_leaves_no_temporary_file(tmp_path):
    dest = tmp_path / "deep" / "er" / "r.json"
    assert C.write_records([{"id": "a", "value": 1}, {"id": "b", "value": [1, 2]}], PROV, dest) == dest
    assert json.loads(dest.read_text(encoding="utf-8")) == [
        {"id": "a", "value": 1, "provenance": PROV}, {"id": "b", "value": [1, 2], "provenance": PROV}]
    assert dest.read_text(encoding="utf-8").endswith("]\n")
    assert '\n "provenance"' in dest.read_text(encoding="utf-8").replace("  ", " ")   # indented
    assert sorted(p.name for p in dest.parent.iterdir()) == ["r.json"]
    with pytest.raises(ValueError):                    # NaN is not JSON: refused, not written
        C.write_records([{"id": "a", "value": float("nan")}], PROV, tmp_path / "nan.json")
    assert C.write_records([], PROV, tmp_path / "empty.json").read_text() == "[]\n"


def test_gather_records_reads_every_json_file_in_name_order(tmp_path):
    (tmp_path / "b.json").write_text(json.dumps([{"id": "b1"}, {"id": "b2"}]))
    (tmp_path / "a.json").write_text(json.dumps([{"id": "a1"}]))
    (tmp_path / "notes.txt").write_text("not records")
    assert [r["id"] for r in C.gather_records(tmp_path)] == ["a1", "b1", "b2"]
    assert C.gather_records(str(tmp_path / "none")) == []


@pytest.mark.parametrize("text,words", [
    ("[{\"id\": 1}", "are not valid JSON"),
    ("{\"id\": 1}", "must be a JSON list of records"),
    ("[{\"id\": 1}, 3]", "must be a JSON list of records"),
])
def test_a_file_that_is_not_records_is_named(tmp_path, text, words):
    f = tmp_path / "r.json"
    f.write_text(text, encoding="utf-8")
    with pytest.raises(C.RecordsError) as err:
        C.gather_records_file(f)
    assert str(err.value).startswith(f"{f}: the run's claim records ") and words in str(err.value)
    # the parser's own error is said in the message, not chained
    assert err.value.__cause__ is None
    assert err.value.__suppress_context__ == (words == "are not valid JSON")
    with pytest.raises(C.RecordsError, match="claim records"):
        C.gather_records(tmp_path)


def test_stamp_records_adds_the_provenance_to_every_file(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps([{"id": "a1", "provenance": {"old": 1}}]))
    (tmp_path / "b.json").write_text(json.dumps([{"id": "b1"}]))
    files = C.stamp_records(tmp_path, PROV)
    assert files == [tmp_path / "a.json", tmp_path / "b.json"]
    assert [r["provenance"] for r in C.gather_records(tmp_path)] == [PROV, PROV]
    assert [r["id"] for r in C.gather_records(tmp_path)] == ["a1", "b1"]


def test_the_manifest_holds_the_key_the_digests_and_the_provenance(tmp_path):
    paths = _paths(tmp_path)
    man = _entry(paths)
    nb, rec, _ = C.cache_files("01_models", paths)
    manifest = json.loads(man.read_text(encoding="utf-8"))
    assert manifest == {"version": C.MANIFEST_VERSION, "key": "k" * 64,
                        "notebook_sha256": C.sha256(nb), "claims_sha256": C.sha256(rec),
                        "provenance": PROV,
                        "figures_sha256": C.sha256(C.audit_file("01_models", paths))}
    assert man.read_text(encoding="utf-8").endswith("}\n") and '\n "key"' in man.read_text()
    assert sorted(p.name for p in paths.executed.iterdir()) == [
        "01_models.claims.json", "01_models.figures.jsonl", "01_models.hash", "01_models.ipynb"]
    assert C.cache_problem("01_models", paths) is None
    assert C.cached_manifest("01_models", paths) == manifest


def test_an_entry_without_a_figure_audit_is_sound_and_says_none(tmp_path):
    paths = _paths(tmp_path)
    _entry(paths, audit=False)
    assert "figures_sha256" not in C.cached_manifest("01_models", paths)
    assert C.cache_problem("01_models", paths) is None


def test_chapter_records_are_those_of_a_sound_entry_with_their_file(tmp_path):
    paths = _paths(tmp_path)
    _entry(paths)
    assert C.chapter_records(paths, "01_models") == [
        {"id": "model.b_columns", "value": True, "provenance": PROV,
         "_file": "01_models.claims.json"}]
    C.audit_file("01_models", paths).write_text("edited\n")
    assert C.chapter_records(paths, "01_models") == []
    assert C.cached_manifest("01_models", paths) == {}
    assert C.chapter_records(paths, "02_identification") == []      # no entry at all


def test_a_manifest_that_is_not_an_object_of_this_version_is_damaged(tmp_path):
    paths = _paths(tmp_path)
    man = _entry(paths)
    for text in ("[1, 2]", json.dumps({"version": C.MANIFEST_VERSION + 1}), "{}"):
        man.write_text(text)
        assert C.cache_problem("01_models", paths) == (
            f"its manifest {man} is damaged or from an older build")


def test_each_part_is_named_in_full(tmp_path):
    paths = _paths(tmp_path)
    _entry(paths)
    nb, rec, man = C.cache_files("01_models", paths)
    audit = C.audit_file("01_models", paths)
    audit.write_text("{}\n")
    assert C.cache_problem("01_models", paths) == (
        f"its figure audit {audit} was changed after the build wrote it")
    audit.unlink()
    assert C.cache_problem("01_models", paths) == f"its figure audit {audit} is missing"
    rec.write_text("[")
    assert C.cache_problem("01_models", paths) == (
        f"its claim records {rec} is damaged (not valid JSON)")
    nb.write_text(json.dumps({"cells": [1]}))
    assert C.cache_problem("01_models", paths) == (
        f"its executed notebook {nb} was changed after the build wrote it")
    nb.unlink()
    assert C.cache_problem("01_models", paths) == f"its executed notebook {nb} is missing"
    man.unlink()
    assert C.cache_problem("01_models", paths) == f"its manifest {man} is missing"


def test_chapter_provenance_names_the_chapter_and_what_changed(tmp_path):
    nb = Path(__file__).resolve().parents[1] / "notebooks" / "01_models.ipynb"
    prov = C.chapter_provenance(nb, {"fast": True}, "0" * 64, 1.26)
    assert prov["chapter"] == "01_models" and prov["changed"] == ["fast"]
    assert prov["input_hash"] == "0" * 64 and prov["seconds"] == 1.3
    assert prov["parameters"]["fast"] is True and "t_end" in prov["parameters"]


_UNDER_ASCII = """
import json, sys
from pathlib import Path
from types import SimpleNamespace
from pvdse_helpers import cache as C
paths = SimpleNamespace(executed=Path(sys.argv[1]))
nb, rec, man = C.cache_files("01_models", paths)
nb.parent.mkdir(parents=True, exist_ok=True)
nb.write_bytes(json.dumps({"cells": ["\\u03a9"]}, ensure_ascii=False).encode("utf-8"))
C.write_records([{"id": "a", "note": "R = 2.9 \\u03a9"}], {"by": "\\u03c3"}, rec)
C.audit_file("01_models", paths).write_bytes("{}\\n".encode())
C.write_manifest("01_models", paths, "k", {"by": "\\u03c3"})
out = {"problem": C.cache_problem("01_models", paths),
       "manifest": C.cached_manifest("01_models", paths)["provenance"],
       "records": C.chapter_records(paths, "01_models"),
       "gathered": C.gather_records_file(rec)}
run = paths.executed / "run.json"                # a run's records written with raw UTF-8
run.write_bytes(json.dumps([{"id": "b", "note": "\\u03c3"}], ensure_ascii=False).encode("utf-8"))
out["run"] = C.gather_records_file(run)
print(json.dumps(out))
"""


def test_the_entries_are_utf8_whatever_the_machines_locale(tmp_path):
    """Written and read in a process whose locale encoding is ASCII (a bare C locale): the
    executed notebook (raw UTF-8, as nbformat writes it), a run's records in raw UTF-8, the
    entry's records and manifest are read as UTF-8, not in the locale's encoding."""
    proc = run_under_ascii_locale(_UNDER_ASCII, tmp_path / "executed")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout)
    assert out["problem"] is None and out["manifest"] == {"by": "\u03c3"}
    assert out["records"][0]["note"] == "R = 2.9 \u03a9" and out["records"][0]["_file"] == "01_models.claims.json"
    assert out["gathered"] == [{"id": "a", "note": "R = 2.9 \u03a9", "provenance": {"by": "\u03c3"}}]
    assert out["run"] == [{"id": "b", "note": "\u03c3"}]
    # and the same here (which also tells a mutation run that this test reads these functions)
    paths = SimpleNamespace(executed=tmp_path / "executed")
    assert C.cache_problem("01_models", paths) is None
    assert C.gather_records_file(tmp_path / "executed" / "run.json") == out["run"]
