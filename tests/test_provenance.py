"""Provenance: what it gathers for one execution, and how a reader sees it (the chapter's
footer, the report's summary line), case by case on hand-made records. Its git state is
tested in tests/test_harness.py, its use by the build in tests/test_build.py."""
from __future__ import annotations

import datetime as dt
import platform
import subprocess
from importlib import metadata

import pytest

from pvdse_helpers import provenance as V


def _prov(**over):
    """A provenance as :func:`pvdse_helpers.provenance.provenance` writes it, by hand."""
    prov = {"chapter": "06_noise_sweep",
            "parameters": {"n_seeds": 5, "fast": False, "gamma": None},
            "changed": ["n_seeds"], "effective": None,
            "git_sha": "0123456789abcdef0123456789abcdef01234567", "git_dirty": False,
            "input_hash": "fedcba9876543210" * 4, "date": "2026-01-02T03:04:05+00:00",
            "seconds": 12.25, "versions": {"python": "3.11.7", "numpy": "2.0", "pysindy": None}}
    prov.update(over)
    return prov


def test_versions_name_python_and_each_tool_none_when_absent(monkeypatch):
    real = metadata.version

    def version(name):
        if name == "pysindy":
            raise metadata.PackageNotFoundError(name)
        return real(name) if name == "numpy" else "9.9"

    monkeypatch.setattr(V.metadata, "version", version)
    got = V.versions()
    assert list(got) == ["python", *V.TOOLS]
    assert got["python"] == platform.python_version()
    assert got["pysindy"] is None and got["numpy"] == real("numpy") and got["numba"] == "9.9"


def test_git_state_is_unknown_when_git_cannot_run(monkeypatch, tmp_path):
    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")

    monkeypatch.setattr(V.subprocess, "run", no_git)
    assert V.git_state(tmp_path) == {"sha": None, "dirty": None}

    def slow_git(*args, **kwargs):
        raise subprocess.TimeoutExpired(args[0], kwargs.get("timeout"))

    monkeypatch.setattr(V.subprocess, "run", slow_git)
    assert V.git_state(tmp_path) == {"sha": None, "dirty": None}


def test_git_state_asks_for_the_commit_and_the_tracked_changes_within_a_timeout(monkeypatch):
    calls = []

    def fake(cmd, **kwargs):
        calls.append((cmd, kwargs))
        if cmd[3] == "rev-parse":
            return subprocess.CompletedProcess(cmd, 0, stdout="abc123\n", stderr="")
        return subprocess.CompletedProcess(cmd, 128, stdout="", stderr="no status")

    monkeypatch.setattr(V.subprocess, "run", fake)
    assert V.git_state("/some/where") == {"sha": "abc123", "dirty": None}   # status failed
    (head, kw1), (status, kw2) = calls
    assert head == ["git", "-C", "/some/where", "rev-parse", "HEAD"]
    assert status == ["git", "-C", "/some/where", "status", "--porcelain", "--untracked-files=no"]
    for kw in (kw1, kw2):
        assert kw == {"capture_output": True, "text": True, "timeout": 30}


def test_changed_parameters_are_the_differing_and_the_unknown_ones():
    defaults = {"a": 1, "b": None, "c": [1, 2]}
    assert V.changed_parameters({"a": 1, "b": None, "c": [1, 2]}, defaults) == []
    assert V.changed_parameters({"c": [1, 3], "a": 2, "d": 0}, defaults) == ["c", "a", "d"]


def test_provenance_reads_the_git_state_of_its_root_and_the_effective_values(monkeypatch, tmp_path):
    monkeypatch.setattr(V, "git_state", lambda root: {"sha": f"sha of {root}", "dirty": True})
    prov = V.provenance("01_models", {"fast": True}, {"fast": False}, "", root=tmp_path)
    assert (prov["git_sha"], prov["git_dirty"]) == (f"sha of {tmp_path}", True)
    assert prov["effective"] == V.effective_parameters("01_models", {"fast": True})
    assert prov["effective"]["adjusted"]["t_end"]["why"] == "fast mode"


def test_provenance_overlays_the_inputs_on_the_defaults_and_rounds_the_time(tmp_path):
    prov = V.provenance("no_such_chapter", {"n": 3, "extra": True}, {"n": 1, "m": 2}, "h" * 64,
                        seconds=2.26, root=tmp_path, date="2026-01-02T03:04:05+00:00")
    assert prov["parameters"] == {"n": 3, "m": 2, "extra": True}
    assert prov["changed"] == ["n", "extra"] and prov["effective"] is None
    assert (prov["git_sha"], prov["git_dirty"]) == (None, None)             # not a repository
    assert prov["input_hash"] == "h" * 64 and prov["chapter"] == "no_such_chapter"
    assert prov["date"] == "2026-01-02T03:04:05+00:00" and prov["seconds"] == 2.3
    assert prov["versions"] == V.versions()
    assert V.provenance("x", {}, {}, "", root=tmp_path)["seconds"] is None
    before = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    stamp = dt.datetime.fromisoformat(V.provenance("x", {}, {}, "", root=tmp_path)["date"])
    after = dt.datetime.now(dt.timezone.utc)
    assert stamp.utcoffset() == dt.timedelta(0) and before <= stamp <= after
    assert stamp.microsecond == 0


def test_effective_parameters_read_the_chapters_knobs_only_and_refused_inputs_give_none():
    eff = V.effective_parameters("01_models", {"fast": True, "not_a_knob": 1})
    assert eff is not None and "not_a_knob" not in eff["values"]
    assert eff["adjusted"]["t_end"]["why"] == "fast mode"
    assert V.effective_parameters("01_models", {"t_end": -1.0}) is None
    assert V.effective_parameters("no_such_chapter", {}) is None


def test_paper_settings_need_a_provenance_that_changed_nothing():
    assert V.paper_settings(_prov(changed=[])) is True
    assert V.paper_settings(_prov()) is False
    assert V.paper_settings({}) is False and V.paper_settings(None) is False


def test_parameters_text_of_an_older_record_says_what_none_means():
    prov = _prov(chapter="06_noise_sweep", parameters={"gamma": None, "label": "a`b|c"})
    assert V.parameters_text(prov) == ("`gamma` = `None`, that is the estimation default (15); "
                                       "`label` = `'a'b\\|c'`")
    assert V.parameters_text(_prov(chapter="no_such_chapter", parameters={"gamma": None})) == \
        "`gamma` = `None`"
    assert V.parameters_text(_prov(parameters=None)) == ""


def test_parameters_text_with_the_values_that_ran_says_why_one_differs():
    eff = {"values": {"t_end": 0.6, "n": 3},
           "adjusted": {"t_end": {"given": 1.5, "why": "fast mode"}}}
    assert V.parameters_text(_prov(effective=eff)) == \
        "`t_end` = `0.6` (fast mode; given `1.5`); `n` = `3`"
    assert V.parameters_text(_prov(effective={"values": {"n": 3}})) == "`n` = `3`"


def test_render_markdown_as_a_table():
    text = V.render_markdown(_prov())
    assert text == (
        "| provenance | |\n"
        "| --- | --- |\n"
        "| chapter | `notebooks/06_noise_sweep.ipynb` |\n"
        "| execution | executed 2026-01-02T03:04:05+00:00 (run time 12.2 s) |\n"
        "| settings | changed from the defaults: `n_seeds = 5` |\n"
        "| parameters | `n_seeds` = `5`; `fast` = `False`; `gamma` = `None`, that is the "
        "estimation default (15) |\n"
        "| code | git `0123456789ab` |\n"
        "| input hash | `fedcba9876543210` |\n"
        "| date | 2026-01-02T03:04:05+00:00 |\n"
        "| versions | python 3.11.7, numpy 2.0 |\n")


def test_render_markdown_as_a_list_with_the_values_that_ran():
    eff = {"values": {"n_seeds": 5}, "adjusted": {}}
    text = V.render_markdown(_prov(changed=[], effective=eff, git_dirty=True), table=False,
                             cached=True)
    assert text == (
        "- chapter: `notebooks/06_noise_sweep.ipynb`\n"
        "- execution: taken from the build's cache (executed 2026-01-02T03:04:05+00:00, run "
        "time 12.2 s)\n"
        "- settings: the chapter's defaults, the paper's settings\n"
        "- parameters (as run): `n_seeds` = `5`\n"
        "- code: git `0123456789ab` with uncommitted changes\n"
        "- input hash: `fedcba9876543210`\n"
        "- date: 2026-01-02T03:04:05+00:00\n"
        "- versions: python 3.11.7, numpy 2.0\n")


def test_render_markdown_each_execution_and_tree_state():
    assert "| execution | executed by this build (run time 3.0 s) |" in \
        V.render_markdown(_prov(), cached=False, seconds=3)
    assert "| execution | executed 2026-01-02T03:04:05+00:00 (run time not recorded) |" in \
        V.render_markdown(_prov(seconds=None))
    unknown = V.render_markdown(_prov(git_sha=None, git_dirty=None, input_hash=None))
    assert "| code | git `unknown` (tree state unknown) |" in unknown
    assert "| input hash | `` |" in unknown
    two = V.render_markdown(_prov(changed=["n_seeds", "fast"]))
    assert "| settings | changed from the defaults: `n_seeds = 5`, `fast = False` |" in two
    assert V.render_markdown({}) == "No provenance was recorded for this execution.\n"
    assert V.render_markdown(None) == "No provenance was recorded for this execution.\n"


def test_render_markdown_keeps_a_table_cell_on_one_line():
    eff = {"values": {"n": 1}, "adjusted": {"n": {"given": 2, "why": "first\nsecond"}}}
    row = [r for r in V.render_markdown(_prov(effective=eff)).splitlines() if "as run" in r]
    assert row == ["| parameters (as run) | `n` = `1` (first second; given `2`) |"]


def test_summary_line_in_each_state():
    assert V.summary_line(_prov()) == "n_seeds = 5; git 01234567; 2026-01-02"
    assert V.summary_line(_prov(changed=[], git_dirty=True), cached=True) == \
        "paper's settings; git 01234567 (uncommitted changes); 2026-01-02, cached"
    assert V.summary_line(_prov(changed=["n_seeds", "fast"], git_sha=None, git_dirty=None),
                          cached=False) == "n_seeds = 5, fast = False; git unknown; 2026-01-02, executed"
    assert V.summary_line({}) == "no provenance recorded"


@pytest.mark.parametrize("value,code", [(1.5, "`1.5`"), ("a", "`'a'`"), ([1, "b"], "`[1, 'b']`"),
                                        ("x`y", "`'x'y'`"), ("p|q", "`'p\\|q'`")])
def test_a_value_is_set_as_code_a_table_can_hold(value, code):
    assert V._code(value) == code
