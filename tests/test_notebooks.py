"""Every committed chapter notebook follows the book's rules: nbformat 4, no outputs, no
execution counts, a ``parameters`` cell written from the chapter's schema
(``pvdse_helpers.config``), the next code cell configuring the chapter from it, listed in
book/_toc.yml."""
import ast
import subprocess

import nbformat
import pytest

from pvdse_helpers.build import resolve_toc, toc_files, Paths
from pvdse_helpers.config import chapter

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
    """The parameters cell is exactly what the chapter's schema writes (names, defaults and
    the comment with unit and range), and the next cell is the one configure() call."""
    nb = nbformat.read(str(path), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    tagged = [i for i, c in enumerate(code) if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{path.name}: needs exactly one code cell tagged 'parameters'"
    assert tagged[0] == 0, f"{path.name}: the parameters cell must be the first code cell"
    schema = chapter(path.stem)
    assert code[0].source == schema.parameters_cell(), (
        f"{path.name}: the parameters cell differs from its schema (pvdse_helpers/config/chapters.py); "
        f"regenerate it with `python -m pvdse_helpers.config sync`")
    tree = ast.parse(code[0].source)
    values = {t.id: ast.literal_eval(node.value) for node in tree.body if isinstance(node, ast.Assign)
              for t in node.targets}
    assert values == schema.defaults, f"{path.name}: a default of the cell differs from the schema"
    assert values["fast"] is False, f"{path.name}: `fast = False` is the default"
    calls = [n for n in ast.walk(ast.parse(code[1].source)) if isinstance(n, ast.Call)
             and getattr(n.func, "id", None) == "configure"]
    assert len(calls) == 1 and calls[0].args[0].value == path.stem, \
        f"{path.name}: the cell after the parameters must be configure({path.stem!r}, globals())"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_knobs_read_from_the_configuration(path):
    """After the configure() cell no cell reads a knob by its bare name (it would see the
    unvalidated value, before fast mode): every use goes through ``cfg``."""
    nb = nbformat.read(str(path), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    names = set(chapter(path.stem).names)
    for i, cell in enumerate(code[2:], 2):
        tree = ast.parse(cell.source)
        bound = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
        bound |= {a.arg for a in ast.walk(tree) if isinstance(a, ast.arg)}
        used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
        bare = (used - bound) & names
        assert not bare, f"{path.name}: code cell {i} reads {sorted(bare)} directly instead of cfg.<name>"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_notebook_listed_in_toc(path):
    assert path.stem in toc_files(ROOT / "book"), f"{path.stem} is not in book/_toc.yml"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_command_line_sees_the_parameters_cell(path):
    """The names and defaults the command line accepts are the parameters cell's."""
    from pvdse_helpers.chapter_params import chapter_parameters

    nb = nbformat.read(str(path), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    declared = chapter_parameters(path)
    assert list(declared) == chapter(path.stem).names
    tree = ast.parse(code[0].source)
    for node in tree.body:
        name = node.targets[0].id
        assert declared[name]["default"] == ast.literal_eval(node.value), name
        assert declared[name]["help"], f"{path.name}: {name} has no comment"


#: Chapters whose pages only narrate: their science and claim rules live in the helper
#: modules, so no code cell defines a function or a class or raises.
NARRATING = ("02_identification",)


def definitions_and_raises(path) -> list:
    """``(cell, kind)`` of every function or class definition and raise in a notebook's code."""
    nb = nbformat.read(str(path), as_version=nbformat.NO_CONVERT)
    out = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        code = "\n".join(line for line in cell.source.splitlines() if not line.lstrip().startswith(("%", "!")))
        out += [(i, type(n).__name__) for n in ast.walk(ast.parse(code))
                if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Raise))]
    return out


@pytest.mark.parametrize("name", NARRATING)
def test_narrating_chapters_define_nothing(name):
    assert definitions_and_raises(ROOT / "notebooks" / f"{name}.ipynb") == []


def test_definitions_are_found(tmp_path):
    """The check sees a definition (chapter 02's two-stage cell had two before its study moved)."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("def changed(**kw):\n    return kw"),
                                         nbformat.v4.new_code_cell("%time x = 1\nraise ValueError('x')")])
    path = tmp_path / "n.ipynb"
    nbformat.write(nb, str(path))
    assert definitions_and_raises(path) == [(0, "FunctionDef"), (1, "Raise")]
