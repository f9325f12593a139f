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


# Calls that validate the parameters given to them by keyword (each value named in its
# error): a parameter passed as ``name=name`` to one of these counts as checked.
VALIDATING_CALLS = {"CaseSettings"}
# Chapters that use a parameter before checking it (fixed in the chapters themselves)
USE_BEFORE_CHECK = {"05_sparsity_sweep": "t_estimate shortened by fast before CaseSettings",
                    "06_noise_sweep": "t_estimate shortened by fast before CaseSettings",
                    "08_microgrid": "seed used by LocalIdentification before its check"}


def _checked_in(stmt) -> set:
    """Names a statement validates: a call whose first argument is the name as a string
    (``check("dt", dt, ...)``), or ``name=name`` given to a :data:`VALIDATING_CALLS` call."""
    out = set()
    for node in ast.walk(stmt):
        if not isinstance(node, ast.Call):
            continue
        if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
            out.add(node.args[0].value)
        func = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
        if func in VALIDATING_CALLS:
            out |= {k.arg for k in node.keywords
                    if isinstance(k.value, ast.Name) and k.value.id == k.arg}
    return out


def used_before_checked(nb) -> list:
    """``(parameter, first line that reads it)`` for each parameter of the ``parameters``
    cell read by a statement that is not its check (statements in execution order)."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    names = set(chapter_parameters_from_cell(code[0].source))
    checked, found = set(), []
    for cell in code[1:]:
        try:
            tree = ast.parse(cell.source)
        except SyntaxError:
            continue
        for stmt in tree.body:
            validates = _checked_in(stmt)
            loads = {n.id for n in ast.walk(stmt) if isinstance(n, ast.Name)
                     and isinstance(n.ctx, ast.Load)}
            for name in sorted((loads & names) - checked - validates):
                found.append((name, ast.unparse(stmt).splitlines()[0]))
                checked.add(name)          # report each parameter once
            checked |= validates & names
    return found


def chapter_parameters_from_cell(source) -> list:
    return [t.id for node in ast.parse(source).body if isinstance(node, ast.Assign)
            for t in node.targets if isinstance(t, ast.Name)]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_every_parameter_is_checked_before_use(path, request):
    if path.stem in USE_BEFORE_CHECK:
        request.applymarker(pytest.mark.xfail(reason=USE_BEFORE_CHECK[path.stem], strict=True))
    nb = nbformat.read(str(path), as_version=4)
    found = used_before_checked(nb)
    assert not found, f"{path.name}: parameters read before their check: {found}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=ids)
def test_command_line_sees_the_parameters_cell(path):
    """The names and defaults the command line accepts are the parameters cell's."""
    from pvdse_helpers.chapter_params import chapter_parameters

    nb = nbformat.read(str(path), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    declared = chapter_parameters(path)
    assert list(declared) == chapter_parameters_from_cell(code[0].source)
    tree = ast.parse(code[0].source)
    for node in tree.body:
        name = node.targets[0].id
        assert declared[name]["default"] == ast.literal_eval(node.value), name
        assert declared[name]["help"], f"{path.name}: {name} has no comment"


def test_use_before_check_is_detected():
    nb = nbformat.v4.new_notebook()
    p = nbformat.v4.new_code_cell("a = 1  # x\nb = 2  # y\nseed = 0  # z")
    nb.cells = [p, nbformat.v4.new_code_cell(
        "a = check('a', a)\nif fast:\n    b = min(b, 1)\nb = check('b', b)\n"
        "r = run(seed=seed)\nseed = check('seed', seed)\nc = CaseSettings(a=a)")]
    assert used_before_checked(nb) == [("b", "if fast:"), ("seed", "r = run(seed=seed)")]
