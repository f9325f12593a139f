"""How the package's modules are tied: no import circles between modules.

Every ``import`` and ``from ... import`` of the package's own modules counts, those
inside functions and under ``if TYPE_CHECKING`` included, because each of them ties two
modules just as a top-level one does.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pvdse_helpers"


def _modules(root: Path) -> dict:
    """``{dotted name: file}`` of every module under ``root`` (a package folder)."""
    out = {}
    for p in root.rglob("*.py"):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def import_graph(root: Path = PACKAGE) -> dict:
    """``{module: set of the package's modules it imports}``; ``from pkg import name``
    counts as importing ``pkg.name`` when that is a module, else ``pkg``."""
    mods = _modules(root)
    top = root.name
    edges = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        here = mod.split(".") if is_pkg else mod.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[:len(here) - (node.level - 1)]
                    target = ".".join(base + (node.module.split(".") if node.module else []))
                elif (node.module or "").split(".")[0] == top:
                    target = node.module
                else:
                    continue
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    hit = sub if sub in mods else target if target in mods else None
                    if hit and hit != mod:
                        edges[mod].add(hit)
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name in mods and alias.name != mod:
                        edges[mod].add(alias.name)
    return edges


def cycles(edges: dict) -> list:
    """The strongly connected components with more than one module (Tarjan's algorithm,
    iterative: the graph has a few hundred nodes, a recursion would do too, but needs no
    limit this way)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for start in edges:
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on.add(start)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_no_module_imports_itself_back():
    found = cycles(import_graph())
    assert not found, "import circles: " + "; ".join(" <-> ".join(c) for c in found)


@pytest.mark.parametrize("files, expected", [
    ({"a.py": "from . import b\n", "b.py": "def f():\n    from .a import x\n"}, [["pkg.a", "pkg.b"]]),
    ({"a.py": "from .sub.c import y\n", "sub/__init__.py": "", "sub/c.py": "from ..a import z\n"},
     [["pkg.a", "pkg.sub.c"]]),
    ({"a.py": "from . import b\n", "b.py": "import os\n"}, []),
    ({"a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .b import B\n",
      "b.py": "from .a import A\n"}, [["pkg.a", "pkg.b"]]),
])
def test_the_circle_check_finds_circles_of_every_kind(tmp_path, files, expected):
    root = tmp_path / "pkg"
    root.mkdir()
    (root / "__init__.py").write_text("")
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    assert cycles(import_graph(root)) == expected


#: The package's layers, bottom first: a module imports only from its own package or from
#: a lower layer (tests/test_layers.py; CONTRIBUTING.md names the layers).
LAYERS = (
    ("userstore",),
    ("(root)", "validation", "numtext", "timeseries", "codehash", "guard", "figure_audit"),
    ("knobs", "features", "metrics", "seeding"),
    ("systems", "observability"),
    ("simulate",),
    ("streams", "identify", "estimate"),
    ("methods", "record", "microgrid", "claimdata"),
    ("tables",),
    ("config",),
    ("studies",),
    ("paper",),
    ("plots",),
    # the application: the commands and their machinery, which may use each other
    ("provenance", "chapter_params", "cache", "preload", "warmup", "build", "sweep", "__main__",
     "_preload_client"),
)


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "(root)"


def upward_imports(edges: dict, layers=LAYERS) -> list:
    """``(importer, imported)`` of every import of a module of a higher layer or of
    another package of the same layer (the last layer, the application, excepted), or of a
    package no layer names."""
    level = {name: i for i, names in enumerate(layers) for name in names}
    top = len(layers) - 1
    out = []
    for a, targets in sorted(edges.items()):
        for b in sorted(targets):
            pa, pb = _package(a), _package(b)
            if pa == pb:
                continue
            if pa not in level or pb not in level or level[pb] > level[pa] or (
                    level[pb] == level[pa] != top):
                out.append((a, b))
    return out


def test_every_import_runs_down_the_layers():
    found = upward_imports(import_graph())
    assert not found, "imports that run up or sideways: " + "; ".join(f"{a} -> {b}" for a, b in found)


def test_the_layer_check_finds_an_upward_import():
    edges = {"pvdse_helpers.systems.x": {"pvdse_helpers.studies.y"},
             "pvdse_helpers.studies.y": {"pvdse_helpers.systems.x"},
             "pvdse_helpers.newpkg.z": {"pvdse_helpers.validation"}}
    assert upward_imports(edges) == [("pvdse_helpers.newpkg.z", "pvdse_helpers.validation"),
                                     ("pvdse_helpers.systems.x", "pvdse_helpers.studies.y")]


def unexplained_local_imports(root: Path = PACKAGE) -> list:
    """``"file:line"`` of every import inside a function with no comment on its line or on
    the line above; an import right below an explained one shares its comment (a block of
    imports under one reason)."""
    out = []
    for path in sorted(root.rglob("*.py")):
        lines = path.read_text(encoding="utf-8").splitlines()
        explained = set()    # the last lines of the explained imports
        for fn in ast.walk(ast.parse("\n".join(lines))):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if not isinstance(node, (ast.Import, ast.ImportFrom)):
                    continue
                n = node.lineno
                above = lines[n - 2].strip() if n > 1 else ""
                if "#" in lines[n - 1] or above.startswith("#") or n - 1 in explained:
                    explained.add(node.end_lineno)
                else:
                    out.append(f"{path.relative_to(root.parent)}:{n}")
    return sorted(set(out))


def test_every_import_inside_a_function_says_why():
    found = unexplained_local_imports()
    assert not found, ("imports inside functions without a comment on their line or the line "
                       "above giving the measured reason: " + ", ".join(found))


def test_the_local_import_check_finds_an_unexplained_import(tmp_path):
    root = tmp_path / "pkg"
    root.mkdir()
    (root / "a.py").write_text(
        "import os\n\n\ndef f():\n    import json\n    return json\n\n\n"
        "def g():\n    # pandas takes 0.5 s, not needed on import\n    import pandas\n    import numpy\n"
        "    return pandas, numpy\n\n\ndef h():\n    import csv  # POSIX only\n    return csv\n")
    assert unexplained_local_imports(root) == ["pkg/a.py:5"]
