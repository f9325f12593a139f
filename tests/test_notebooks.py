"""Every committed chapter notebook follows the book's rules: nbformat 4, no outputs, no
execution counts, a ``parameters`` cell with ``fast`` and a comment per knob, the next
code cell validating through ``pvdse_helpers.validation``, listed in book/_toc.yml."""
import ast
import subprocess

import nbformat
import pytest

from pvdse_helpers.build import resolve_toc, toc_files, Paths

from conftest import ROOT


def committed_notebooks():
    try:
        out = subprocess.run(["git", "ls-files", "notebooks/*.ipynb"], cwd=ROOT, text=True,
                             capture_output=True, check=True).stdout.split()
        paths = [ROOT / p for p in out if (ROOT / p).exists()]
    except (OSError, subprocess.CalledProcessError):
        paths = []
    return sorted(paths or (ROOT / "notebooks").glob("*.ipynb"))


NOTEBOOKS = committed_notebooks()
ids = [p.stem for p in NOTEBOOKS]


def test_toc_resolves():
    """Every toc entry exists (a book page or a chapter notebook)."""
    pages = resolve_toc(Paths())
    assert pages[0].name == "intro"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_notebook_is_clean(path):
    nb = nbformat.read(str(path), as_version=nbformat.NO_CONVERT)
    assert nb.nbformat == 4
    nbformat.validate(nb)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.get("outputs", []) == [], f"{path.name}: cell {i} has outputs"
            assert cell.get("execution_count") is None, f"{path.name}: cell {i} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_parameters_cell(path):
    nb = nbformat.read(str(path), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    tagged = [i for i, c in enumerate(code) if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{path.name}: needs exactly one code cell tagged 'parameters'"
    assert tagged[0] == 0, f"{path.name}: the parameters cell must be the first code cell"
    src = code[0].source
    tree = ast.parse(src)
    names = [t.id for node in tree.body if isinstance(node, ast.Assign)
             for t in node.targets if isinstance(t, ast.Name)]
    assert "fast" in names, f"{path.name}: the parameters cell must define `fast`"
    fast = next(node for node in tree.body if isinstance(node, ast.Assign)
                and any(getattr(t, "id", None) == "fast" for t in node.targets))
    assert isinstance(fast.value, ast.Constant) and fast.value.value is False, \
        f"{path.name}: `fast = False` is the default"
    lines = src.splitlines()
    for node in tree.body:
        if isinstance(node, ast.Assign):
            block = lines[node.lineno - 1:node.end_lineno]
            assert any("#" in ln for ln in block), \
                f"{path.name}: parameter on line {node.lineno} lacks a comment with its range"
    assert len(code) > 1 and "validation" in code[1].source, \
        f"{path.name}: the cell after the parameters must validate them (pvdse_helpers.validation)"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_notebook_listed_in_toc(path):
    assert path.stem in toc_files(ROOT / "book"), f"{path.stem} is not in book/_toc.yml"
