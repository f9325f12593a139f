"""The fast build's claim records (id, value, status) against a baseline
(tests/data/fast_claims_baseline.json).

The baseline was re-taken when every random draw moved to its own stream
(:mod:`pvdse_helpers.seeding`, numpy ``SeedSequence`` by purpose, in place of offsets
added to the seed): that change redraws every excitation and noise record. Against the
fast build of the offset scheme it moved 43 of the 101 values of chapters 01 to 08 and
five statuses, all Table entries of chapter 02, each median over 4 draws and marked fragile
both before and after: ``table1.x3.dx4``, ``table1.x3x5/x7.dx7``, ``table2.x3.dx4`` and
``table2.x3x5/x7.dx7`` from differs to reproduced, ``table2.x6.dx4`` from reproduced to
differs. Code that only moves or restructures must reproduce it exactly; a change made
on purpose is listed with its reason in :data:`INTENDED`, :data:`INTENDED_CHAPTERS` or
:data:`REMOVED`. Chapters 09 to 11 are not in it: 09 records measured CPU times.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

BASELINE = Path(__file__).resolve().parent / "data" / "fast_claims_baseline.json"

#: ``{claim id: reason}``: claims whose value or status changes on purpose.
INTENDED: dict = {}
#: ``{(notebook, claim id): reason}``: records a chapter no longer makes, on purpose.
REMOVED: dict = {}
#: ``{notebook: reason}``: chapters whose every claim may change on purpose.
INTENDED_CHAPTERS: dict = {}


def _same_value(a, b) -> bool:
    """Equal, floats to 1e-9 relative (the JSON round trip and summation order), lists
    element-wise; a bool never equals a number."""
    if isinstance(a, list) or isinstance(b, list):
        return (isinstance(a, list) and isinstance(b, list) and len(a) == len(b)
                and all(_same_value(x, y) for x, y in zip(a, b)))
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return type(a) is type(b) and a == b
    if a is None or b is None:
        return a is b
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=0.0) or (
        math.isnan(float(a)) and math.isnan(float(b)))


def differences(baseline: dict, records: dict, intended=INTENDED, chapters=(), removed=REMOVED) -> list:
    """Every difference between two ``{notebook: [{id, value, status}, ...]}`` sets of
    records, as text lines; claims in ``intended``, chapters in ``chapters`` and the
    ``(notebook, id)`` records of ``removed`` no longer made are left out."""
    out = []
    for nb in sorted((set(baseline) | set(records)) - set(chapters)):
        old = {r["id"]: r for r in baseline.get(nb, [])}
        new = {r["id"]: r for r in records.get(nb, [])}
        for cid in sorted(set(old) - set(new) - set(intended)):
            if (nb, cid) not in removed:
                out.append(f"{nb}: {cid} no longer recorded")
        for cid in sorted(set(new) - set(old) - set(intended)):
            out.append(f"{nb}: {cid} newly recorded")
        for cid in sorted((set(old) & set(new)) - set(intended)):
            o, n = old[cid], new[cid]
            if o["status"] != n["status"]:
                out.append(f"{nb}: {cid} status {o['status']} -> {n['status']}")
            if not _same_value(o["value"], n["value"]):
                out.append(f"{nb}: {cid} value {o['value']!r} -> {n['value']!r}")
    return out


#: chapters the baseline leaves out (09 records measured CPU times)
NEW_CHAPTERS = {"09_methods", "10_noise_statistics", "11_own_record"}


def read_records(paths, names) -> dict:
    """``{notebook: [{id, value, status}]}``: the records the build promoted beside its
    executed notebooks (``build/executed/<nb>.claims.json``)."""
    from pvdse_helpers.cache import chapter_records

    return {nb: [{k: r[k] for k in ("id", "value", "status")} for r in chapter_records(paths, nb)]
            for nb in names}


def test_differences_finds_every_kind_of_change():
    base = {"a": [{"id": "x.1", "value": 1.0, "status": "reproduced"},
                  {"id": "x.2", "value": [1, 2], "status": "differs"},
                  {"id": "x.3", "value": True, "status": "reproduced"}]}
    assert differences(base, base) == []
    same = {"a": [dict(r) for r in base["a"]]}
    same["a"][0]["value"] = 1.0 + 1e-12
    assert differences(base, same) == []
    new = {"a": [{"id": "x.1", "value": 1.001, "status": "reproduced"},
                 {"id": "x.2", "value": [1, 2], "status": "reproduced"},
                 {"id": "x.4", "value": 1, "status": "reproduced"}]}
    found = differences(base, new)
    assert found == ["a: x.3 no longer recorded", "a: x.4 newly recorded",
                     "a: x.1 value 1.0 -> 1.001", "a: x.2 status differs -> reproduced"]
    assert differences(base, new, intended={"x.1": "", "x.2": "", "x.3": "", "x.4": ""}) == []
    assert "a: x.3 no longer recorded" not in differences(base, new, removed={("a", "x.3"): ""})
    assert "a: x.3 no longer recorded" in differences(base, new, removed={("b", "x.3"): ""})
    assert differences({"a": [{"id": "b", "value": True, "status": "reproduced"}]},
                       {"a": [{"id": "b", "value": 1, "status": "reproduced"}]}) != []


def test_baseline_covers_every_chapter():
    base = json.loads(BASELINE.read_text(encoding="utf-8"))
    from pvdse_helpers.paper import NOTEBOOKS

    assert sorted(base) == sorted(set(NOTEBOOKS) - NEW_CHAPTERS)
    assert all(base[nb] for nb in base)


@pytest.mark.slow
def test_fast_build_records_match_the_baseline(real_book):
    paths, result = real_book
    assert not result.failed, "\n".join(r.error for r in result.failed)
    base = json.loads(BASELINE.read_text(encoding="utf-8"))
    assert differences(base, read_records(paths, sorted(base)), chapters=INTENDED_CHAPTERS) == []
