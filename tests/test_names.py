"""One name per concept among the package's module-level constants.

A source scan (``ast``) of every module of ``pvdse_helpers``: an UPPER_CASE name assigned
at module level in two modules must have the same value in both (the same expression, or
the same literal), so that ``METHODS`` or ``SYSTEMS`` cannot mean two things. The names
that are one role with a value per module are listed in :data:`PER_MODULE` with the
reason. The tuple of the systems' names is written once
(:data:`pvdse_helpers.knobs.catalogue.SYSTEM_NAMES`) and imported everywhere else.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from pvdse_helpers.knobs.catalogue import SYSTEM_NAMES
from pvdse_helpers.systems import SYSTEMS

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pvdse_helpers"
CONSTANT = re.compile(r"[A-Z][A-Z0-9_]*")

#: name -> (the modules that each give it their own value, why that is one meaning)
PER_MODULE = {
    **{name: (("systems/single_stage.py", "systems/two_stage.py"),
              "the plant module's interface, which systems/__init__.py reads as mod." + name)
       for name in ("STATES", "INPUTS", "UNITS", "CORRECTIONS")},
    "REPO_ROOT": (("build/contents.py", "claimdata/ledger.py", "provenance.py", "studies/own_record.py"),
                  "the repository's root, one folder, reached from files at different depths"),
    "ZOOM": (("plots/ch04_ukf.py", "plots/ch07_parameter_change.py"),
             "a chapter's figures' zoom window, each chapter's own, read in its module only"),
    "STREAM_COLUMNS": (("plots/ch07_parameter_change.py", "plots/ch08_microgrid.py",
                        "plots/ch10_noise_statistics.py"),
                       "a chapter's stream table's columns in words, read in its module only"),
    "COLUMN_NAMES": (("plots/ch09_methods.py", "tables/identification.py"),
                     "a chapter's tables' labels in words (09 and 02), read in its module only"),
}


def module_constants(root: Path = PACKAGE) -> dict:
    """``{name: {module: value's source}}`` of every UPPER_CASE name assigned at a
    module's top level under ``root`` (``module`` relative to ``root``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Assign):
                targets, value = node.targets, node.value
            elif isinstance(node, ast.AnnAssign) and node.value is not None:
                targets, value = [node.target], node.value
            else:
                continue
            for t in targets:
                if isinstance(t, ast.Name) and CONSTANT.fullmatch(t.id):
                    out.setdefault(t.id, {})[rel] = _value(value)
    return out


def _value(node):
    """A literal's value (``(1, 2)`` and ``(1,2)`` alike), else the expression's source."""
    try:
        return repr(ast.literal_eval(node))
    except ValueError:
        return ast.unparse(node)


def clashes(constants: dict, allowed=PER_MODULE) -> dict:
    """``{name: {module: value}}`` of the names given different values in two modules,
    but for the modules :data:`PER_MODULE` allows."""
    out = {}
    for name, by_module in constants.items():
        rest = {m: v for m, v in by_module.items() if m not in allowed.get(name, ((), ""))[0]}
        if len(set(rest.values())) > 1:
            out[name] = rest
    return out


def test_no_two_modules_give_one_constant_two_values():
    found = clashes(module_constants())
    assert not found, ("module-level constants of one name with different values (rename one, "
                       "or import it from the other): "
                       + "; ".join(f"{n}: {sorted(m)}" for n, m in sorted(found.items())))


@pytest.mark.parametrize("name", sorted(PER_MODULE))
def test_each_allowed_name_is_still_given_in_each_module_it_lists(name):
    modules, _ = PER_MODULE[name]
    assert set(modules) == set(module_constants().get(name, {})), name


def test_the_scan_finds_a_clash_and_passes_one_value_and_the_allowed_ones(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "a.py").write_text('METHODS = ("single", "stls")\nSHARED = (1, 2)\nZOOM = 1\n_PRIVATE = 1\n')
    (root / "sub" / "b.py").write_text('METHODS = {"dmdc": 1}\nSHARED = (1,2)\nZOOM = 2\n_PRIVATE = 2\n'
                                       'def f():\n    METHODS = 3\n')
    found = clashes(module_constants(root), allowed={"ZOOM": (("a.py", "sub/b.py"), "per chapter")})
    assert found == {"METHODS": {"a.py": "('single', 'stls')", "sub/b.py": "{'dmdc': 1}"}}


def _tuples_of_system_names(source: str) -> list:
    """Lines of the tuples, lists and sets written out as the systems' names, in any order."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)) and len(node.elts) == len(SYSTEM_NAMES):
            if all(isinstance(e, ast.Constant) for e in node.elts) and \
                    {e.value for e in node.elts} == set(SYSTEM_NAMES):
                out.append(node.lineno)
    return out


def test_the_systems_names_are_written_out_once():
    """Once in the package (knobs/catalogue.py), nowhere in tests/ or benchmarks/, but for
    a knob's default (a chapter's choice of systems, in its order, shown in the parameters
    cell)."""
    found = {}
    for folder in ("pvdse_helpers", "tests", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for line in _tuples_of_system_names(path.read_text(encoding="utf-8")):
                found.setdefault(path.relative_to(ROOT).as_posix(), []).append(line)
    declared = found.pop("pvdse_helpers/knobs/catalogue.py", [])
    knob_defaults = found.pop("pvdse_helpers/config/chapters.py", [])
    assert len(declared) == 2, declared          # SYSTEM_NAMES and the systems knob's default
    assert all(_is_knob_default(line) for line in knob_defaults), knob_defaults
    assert not found, f"the systems' names written out again (import SYSTEM_NAMES): {found}"


def _is_knob_default(line: int) -> bool:
    text = (PACKAGE / "config" / "chapters.py").read_text(encoding="utf-8").splitlines()[line - 1]
    return "with_default(C.SYSTEMS_KNOB," in text


def test_the_systems_names_are_the_registrys():
    assert tuple(SYSTEMS) == SYSTEM_NAMES
