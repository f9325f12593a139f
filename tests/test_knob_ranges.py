"""Each shared knob's range is written once, in its declaration
(``pvdse_helpers/knobs/catalogue.py``).

A source scan (``ast``) of the package fails on any call ``check("<knob>", value,
low=<number>, ...)`` (or ``check_list``) outside ``knobs/`` that names a catalogue knob
(or the settings field it resolves to, of the same name) with a literal
bound or literal choices: such a call is a second copy of the knob's range, and it
drifts (chapter 08's gamma was checked against [1, 1000], [1, 1e4] and (0, inf)). The
science checks such a value with the knob itself (``C.GAMMA.check(gamma)``). A bound
computed from the data (``high=N``) is not a copy. A chapter's schema takes a shared
knob with the catalogue's range.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from pvdse_helpers.config import CHAPTERS
from pvdse_helpers.knobs import Knob, catalogue

PACKAGE = Path(__file__).resolve().parents[1] / "pvdse_helpers"

#: (module, name) whose literal range is of another quantity than the knob of that name
OTHER_QUANTITY = {
    ("identify/fit.py", "dt"): "any record's sample interval (pysindy's systems, a reader's "
                               "record), not the simulation step of the knob dt",
    ("estimate/settings.py", "dt"): "the filter's step over any record (chapter 10's linear "
                                    "check runs at 0.01 s)",
    ("methods/base.py", "dt"): "the sample interval of the record a chapter 09 method fits",
    ("methods/physics.py", "dt"): "the sample interval of the record a chapter 09 method fits",
    ("methods/prediction.py", "dt"): "the sample interval of the record a chapter 09 method fits",
    ("paper/grid_resistance.py", "dt"): "the sample interval of an error reading's record",
    ("simulate.py", "method"): "pmu_resample's fill between PMU samples, not Algorithm 1's variant",
}


def knob_names() -> set:
    """The catalogue knobs' names and the settings fields they resolve to."""
    knobs = [k for k in vars(catalogue).values() if isinstance(k, Knob)]
    return {k.name for k in knobs} | {k.resolves for k in knobs if k.resolves}


def _literal(node) -> bool:
    """A number or a tuple/list of constants written in the source (``1e4``, ``-1``,
    ``2 ** 31 - 1``, ``("single", "stls")``)."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, (int, float, str)) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp):
        return _literal(node.operand)
    if isinstance(node, ast.BinOp):
        return _literal(node.left) and _literal(node.right)
    if isinstance(node, (ast.Tuple, ast.List)):
        return bool(node.elts) and all(_literal(e) for e in node.elts)
    return False


def copied_ranges(source: str, names) -> list:
    """``(line, name)`` of every ``check``/``check_list`` call in ``source`` that names one
    of ``names`` and gives a literal ``low``, ``high`` or ``choices``."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call) or not node.args:
            continue
        f = node.func
        func = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
        first = node.args[0]
        if func not in ("check", "check_list") or not isinstance(first, ast.Constant):
            continue
        if first.value in names and any(k.arg in ("low", "high", "choices") and _literal(k.value)
                                        for k in node.keywords):
            out.append((node.lineno, first.value))
    return out


def _package_copies() -> dict:
    names = knob_names()
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith("knobs/"):
            continue
        for line, name in copied_ranges(path.read_text(encoding="utf-8"), names):
            out.setdefault((rel, name), []).append(line)
    return out


def test_the_scan_finds_a_copied_range_and_passes_the_knobs_own_check():
    names = knob_names()
    assert {"gamma", "ident_window", "savgol_window", "R_var"} <= names
    snippet = '''
gamma = check("gamma", gamma, low=1, high=1e4)
C.GAMMA.check(gamma)
seed = validation.check("seed", seed, low=0, high=2 ** 31 - 1, integer=True)
w = check("ident_window", w, low=0.01, high=5)
m = check("method", m, choices=("single", "stls"))
n = check("savgol_window", n, low=C.SAVGOL_WINDOW.low, high=len(x))
s = check("sigma", s, low=0, high=10)
g = check_list("gammas", g, low=1)
r = check("R_var", r, low=-1e-3)
'''
    found = copied_ranges(snippet, names)
    assert found == [(2, "gamma"), (4, "seed"), (5, "ident_window"), (6, "method"), (9, "gammas"),
                     (10, "R_var")]


def test_no_module_copies_a_shared_knobs_range():
    copies = _package_copies()
    bad = {k: v for k, v in copies.items() if k not in OTHER_QUANTITY}
    assert not bad, ("these calls copy a catalogue knob's range; check the value with the knob "
                     f"(pvdse_helpers/knobs/catalogue.py) instead: {bad}")


@pytest.mark.parametrize("key", sorted(OTHER_QUANTITY))
def test_each_exception_is_still_in_the_source(key):
    assert key in _package_copies(), f"{key} no longer copies a range: drop it from OTHER_QUANTITY"


def test_a_chapter_takes_a_shared_knob_with_the_catalogues_range():
    shared = {k.name: k for k in vars(catalogue).values() if isinstance(k, Knob)}
    fields = ("kind", "unit", "low", "high", "low_open", "high_open", "choices", "odd")
    for ch in CHAPTERS.values():
        for k in ch.knobs:
            if k.name in shared:
                differ = {f: (getattr(k, f), getattr(shared[k.name], f)) for f in fields
                          if getattr(k, f) != getattr(shared[k.name], f)}
                assert not differ, f"{ch.name}: knob {k.name!r} differs from the catalogue's: {differ}"
