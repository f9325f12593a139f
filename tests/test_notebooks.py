"""Every committed chapter notebook follows the book's rules: nbformat 4, no outputs, no
execution counts, a ``parameters`` cell written from the chapter's schema
(``pvdse_helpers.config``), the next code cell configuring the chapter from it, listed in
book/_toc.yml."""
import ast
import json
import os
import subprocess
import sys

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


def test_parameters_are_read_back_per_notebook_without_papermill(tmp_path, monkeypatch):
    """papermill's reading of a parameters cell is kept per notebook bytes: a command that
    cannot import papermill reads the same answer back, an edited notebook is read anew,
    and a damaged store is replaced."""
    import papermill

    from pvdse_helpers import chapter_params

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    nb = tmp_path / NOTEBOOKS[0].name
    nb.write_bytes(NOTEBOOKS[0].read_bytes())
    answer = chapter_params.inspected(nb)
    assert answer == papermill.inspect_notebook(str(nb))
    assert chapter_params.inspected_store().is_file()
    blocked = ("import sys; sys.modules['papermill'] = None\n"
               "from pvdse_helpers.chapter_params import chapter_parameters\n"
               "print(sorted(chapter_parameters(sys.argv[1])))")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", blocked, str(nb)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(sorted(answer))

    cell = nbformat.read(str(nb), as_version=4)
    first = next(c for c in cell.cells if c.cell_type == "code")
    name = ast.parse(first.source).body[0].targets[0].id
    first.source += f"\n{name} = 123456  # edited"
    nbformat.write(cell, str(nb))
    assert chapter_params.inspected(nb)[name]["default"] == "123456"

    chapter_params.inspected_store().write_text("{damaged")
    assert chapter_params.inspected(nb) == papermill.inspect_notebook(str(nb))
    assert len(json.loads(chapter_params.inspected_store().read_text())) == 1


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


#: The most code lines a chapter's page holds (:func:`code_lines`): its science, tables,
#: figures, facts for the prose and claim rules live in the helper modules.
MAX_CODE_LINES = 150


def code_lines(path) -> int:
    """The lines of a notebook's code cells that hold code: neither blank nor a comment."""
    nb = nbformat.read(str(path), as_version=4)
    return sum(1 for cell in nb.cells if cell.cell_type == "code" for line in cell.source.splitlines()
               if line.strip() and not line.lstrip().startswith("#"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_pages_stay_short(path):
    n = code_lines(path)
    assert n <= MAX_CODE_LINES, (f"{path.name}: {n} code lines, more than {MAX_CODE_LINES}; move computations, "
                                 "tables, facts and claim rules into the helper modules")


def test_code_lines_are_counted(tmp_path):
    """Blank lines and comments do not count; every other line of every code cell does, a
    markdown cell's lines do not."""
    cells = [nbformat.v4.new_code_cell("x = 1\n\n# a comment\n    # indented comment\ny = [1,\n     2]  # after code"),
             nbformat.v4.new_markdown_cell("x = 1\ny = 2"),
             nbformat.v4.new_code_cell("\n".join(f"v{i} = {i}" for i in range(MAX_CODE_LINES - 2)))]
    path = tmp_path / "n.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=cells), str(path))
    assert code_lines(path) == 3 + MAX_CODE_LINES - 2
    assert code_lines(path) > MAX_CODE_LINES                  # one line too many: the page test fails


def test_definitions_are_found(tmp_path):
    """The check sees a definition (chapter 02's two-stage cell had two before its study moved)."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("def changed(**kw):\n    return kw"),
                                         nbformat.v4.new_code_cell("%time x = 1\nraise ValueError('x')")])
    path = tmp_path / "n.ipynb"
    nbformat.write(nb, str(path))
    assert definitions_and_raises(path) == [(0, "FunctionDef"), (1, "Raise")]


# ------------------------------------------------------------------ code a reader wants
#: the tags that take a cell's code off the page (myst-nb), and the one that folds it
REMOVED = {"remove-input", "remove-cell"}
FOLDED = "hide-input"


def _plumbing_call(node) -> bool:
    """A call that only glues a value for the prose, records a claim or saves the records:
    ``glue(...)``, ``cfg.glue()``, ``glue_values(...)``, ``rec.record(...)``, ``rec.save()``,
    ``<rules>.record_*(...)``."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
    return name in ("glue", "glue_values", "record", "save") or name.startswith("record_")


def _plumbing(stmt) -> bool:
    """A statement of plumbing: an import, a plumbing call (kept or bound to a name), or
    a loop or branch of nothing else."""
    if isinstance(stmt, (ast.Import, ast.ImportFrom, ast.Pass)):
        return True
    if isinstance(stmt, ast.Expr):
        return _plumbing_call(stmt.value)
    if isinstance(stmt, (ast.Assign, ast.AnnAssign)):
        return _plumbing_call(stmt.value)
    if isinstance(stmt, (ast.For, ast.If)):
        return all(_plumbing(s) for s in stmt.body + stmt.orelse)
    return False


def plumbing_only(source: str) -> bool:
    """True when every statement of a code cell is plumbing (:func:`_plumbing`)."""
    body = ast.parse(source).body
    return bool(body) and all(_plumbing(s) for s in body)


def unwanted_code(path) -> list:
    """``(cell, why)`` of the code cells a reader of the page would see but not want: a
    cell of plumbing only that is not removed from the page, and any code shown unfolded."""
    nb = nbformat.read(str(path), as_version=4)
    out = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        tags = set(cell.metadata.get("tags", []))
        if "parameters" in tags:
            continue
        if plumbing_only(cell.source) and not tags & REMOVED:
            out.append((i, "only glues, records or saves, yet its code shows"))
        elif not tags & (REMOVED | {FOLDED}):
            out.append((i, "its code shows unfolded"))
    return out


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_pages_show_no_plumbing_and_fold_their_code(path):
    """A cell that only glues, records or saves is removed from the page (``remove-input``,
    or ``remove-cell`` when it displays nothing); every other code cell is folded
    (``hide-input``), so a page reads as prose, figures and tables."""
    bad = unwanted_code(path)
    assert not bad, f"{path.name}: " + "; ".join(f"cell {i}: {why}" for i, why in bad)


def test_plumbing_is_recognised(tmp_path):
    """The check fails on a visible cell of glue and records and on unfolded code, and
    passes the same cells tagged."""
    cells = [nbformat.v4.new_code_cell("glue('a', 1, display=False)\nfor k in 'ab':\n    glue(k, 2)"),
             nbformat.v4.new_code_cell("rec.record('x.y', True)\npath = rec.save()"),
             nbformat.v4.new_code_cell("paper.record_model_claims(rec, checks)"),
             nbformat.v4.new_code_cell("fig = plots.figure(run)\nglue('n', 3)"),
             nbformat.v4.new_code_cell("glue_values(study.facts(run))")]
    path = tmp_path / "n.ipynb"
    nbformat.write(nbformat.v4.new_notebook(cells=cells), str(path))
    assert [i for i, _ in unwanted_code(path)] == [0, 1, 2, 3, 4]
    assert "glues" in unwanted_code(path)[0][1] and "unfolded" in unwanted_code(path)[3][1]
    assert "glues" in unwanted_code(path)[4][1]
    for cell, tag in zip(cells, ("remove-cell", "remove-input", "remove-input", "hide-input", "remove-cell")):
        cell.metadata["tags"] = [tag]
    cells.append(nbformat.v4.new_code_cell("glue('b', 4)"))
    cells[-1].metadata["tags"] = ["hide-input"]              # folded is not removed
    nbformat.write(nbformat.v4.new_notebook(cells=cells), str(path))
    assert unwanted_code(path) == [(5, "only glues, records or saves, yet its code shows")]
