"""pysindy 2.1.0's own optimizer tests, with the book's two rules added to their generic cases.

    python benchmarks/pysindy_own_tests.py [--keep DIR]

Takes the tests from pysindy's source distribution (``pip download --no-deps --no-binary
:all: pysindy==2.1.0`` into a temporary folder; the wheel ships no tests) and patches the
parametrize lists of ``test/test_optimizers/test_optimizers.py``, ``test/test_pysindy.py``
and ``test/test_sindyc.py`` textually: wherever a generic list names ``STLSQ()`` (or the
class ``STLSQ``, ``(STLSQ, True)``, ``STLSQ(max_iter=1)``, the pickle test's ``(SR3, {})``),
:class:`~pvdse_helpers.identify.Algorithm1` and
:class:`~pvdse_helpers.identify.selection.ContributionSelection` are added beside it. Then
pytest runs the three files with pysindy's own configuration and a small plugin written
beside them, which

* turns a test that fails because a package is missing (an ``ImportError``: cvxpy, jax,
  gurobipy ...) into a skip whose reason names the package, and prints those reasons;
* gives ``pytest.lazy_fixture`` (pytest-lazy-fixture is not installed, and supports no
  pytest >= 8) a minimal stand-in: the fixture named is looked up when the test runs;
* records every case's outcome and the optimizer it exercises.

It prints the pass / fail / skip counts per optimizer and every failing case of the book's
rules with its first error line and, where the failure is understood, the reason in terms
of the optimizer's maths (:data:`REASONS`).

Measured (pysindy 2.1.0, scikit-learn 1.9, pytest 9, without cvxpy, jax, numpyro and
gurobipy): pysindy's own cases 191 passed, none failed, 176 skipped for those packages;
``Algorithm1`` and ``ContributionSelection`` 11 passed and 1 failed each, the failing case
``test_fit_warn`` (max_iter = 0, see :data:`REASONS`).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
VERSION = "2.1.0"
FILES = ("test/test_optimizers/test_optimizers.py", "test/test_pysindy.py", "test/test_sindyc.py")
OURS = ("Algorithm1", "ContributionSelection")

#: (pattern, lines added after a matching line; ``{i}`` is its indentation, ``{1}`` a group)
RULES = (
    (r"^(\s+)STLSQ\(\),\s*$", ("{i}Algorithm1(),", "{i}ContributionSelection(),")),
    (r"^(\s+)STLSQ,\s*$", ("{i}Algorithm1,", "{i}ContributionSelection,")),
    (r"^(\s+)\(STLSQ, True\),\s*$", ("{i}(Algorithm1, True),", "{i}(ContributionSelection, True),")),
    (r"^(\s+)STLSQ\(max_iter=1\),\s*$", ('{i}Algorithm1(method="stls", max_iter=1),',
                                         "{i}ContributionSelection(max_iter=1),")),
    (r"^(\s+)\(SR3, \{\}\),\s*$", ("{i}(Algorithm1, {{}}),", "{i}(ContributionSelection, {{}}),")),
    (r"^(\s+)\((pytest\.lazy_fixture\(\"[^\"]+\")\), STLSQ\(\)\),\s*$",
     ("{i}({1}), Algorithm1()),", "{i}({1}), ContributionSelection()),")),
)
INLINE = (("[STLSQ(), ", "[STLSQ(), Algorithm1(), ContributionSelection(), "),)
IMPORT = "from pvdse_helpers.identify import Algorithm1, ContributionSelection\n"
#: pysindy's optimizers that its ``pysindy.optimizers`` exports only when a package is
#: installed, and that package
OPTIONAL = {"ConstrainedSR3": "cvxpy", "StableLinearSR3": "cvxpy", "TrappingSR3": "cvxpy",
            "SINDyPI": "cvxpy", "MIOSR": "gurobipy", "SBR": "jax and numpyro"}

#: Why a case of the book's rules fails, in the optimizer's maths, by test name (filled
#: from the runs; a failing case not listed here is printed as unexplained).
REASONS = {
    "test_fit_warn": (
        "the test sets max_iter = 0 after construction, a value pysindy's own constructor "
        "refuses (BaseOptimizer: max_iter must be positive); both rules check max_iter >= 1 "
        "when they fit (Algorithm 1's re-fit counts its first threshold pass as pass 1, the "
        "contribution rule its first least-squares fit, so zero passes would return no "
        "model at all) and raise a ParameterError naming max_iter instead of warning"),
}

PLUGIN = r'''
"""Written by benchmarks/pysindy_own_tests.py: skips for missing packages, a lazy_fixture
stand-in, and every case's outcome."""
import json
import os

import pytest

OURS = ("Algorithm1", "ContributionSelection")
_ROWS = []


class _Lazy:
    """pytest.lazy_fixture's stand-in: the fixture named is looked up when the test runs."""

    def __init__(self, name):
        self.name = name

    def __repr__(self):
        return self.name


if not hasattr(pytest, "lazy_fixture"):
    pytest.lazy_fixture = _Lazy


@pytest.hookimpl(tryfirst=True)
def pytest_pyfunc_call(pyfuncitem):
    for k, v in list(pyfuncitem.funcargs.items()):
        if isinstance(v, _Lazy):
            pyfuncitem.funcargs[k] = pyfuncitem._request.getfixturevalue(v.name)


def _flat(v):
    if isinstance(v, (tuple, list)):
        return [o for e in v for o in _flat(e)]
    if isinstance(v, dict):
        return [o for e in v.values() for o in _flat(e)]
    return [v]


def _cls(obj):
    return obj if isinstance(obj, type) else type(obj)


def _which(item):
    params = getattr(getattr(item, "callspec", None), "params", {})
    names = [_cls(o).__name__ for v in params.values() for o in _flat(v)]
    ours = [n for n in names if n in OURS]
    return ours[0] if ours else "pysindy"


def _code_names(code):
    names = set(code.co_names)
    for c in code.co_consts:
        if hasattr(c, "co_names"):
            names |= _code_names(c)
    return names


def _needs(item):
    """What a case needs that is not installed: a stand-in among its parameters, or one
    its test function names."""
    params = getattr(getattr(item, "callspec", None), "params", {})
    for v in params.values():
        for o in _flat(v):
            need = getattr(_cls(o), "_pvdse_needs", None)
            if isinstance(need, str):
                return f"{_cls(o).__name__} needs {need}"
    fn = getattr(item, "function", None)
    if fn is not None:
        for name in sorted(_code_names(fn.__code__)):
            need = getattr(_cls(fn.__globals__.get(name)), "_pvdse_needs", None)
            if isinstance(need, str):
                return f"uses {name}, which needs {need}"
    return None


def pytest_collection_modifyitems(config, items):
    for item in items:
        need = _needs(item)
        if need:
            item.add_marker(pytest.mark.skip(reason=f"not installed: {need}"))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    msg = ""
    if call.excinfo is not None:
        msg = call.excinfo.exconly().strip().splitlines()[0][:300]
        ctx = call.excinfo.value.__context__
        if ctx is not None:
            msg += f" (raised while handling {type(ctx).__name__}: {str(ctx).splitlines()[0][:200]})"
        if rep.failed and call.excinfo.errisinstance(ImportError):
            rep.outcome = "skipped"
            msg = f"needs a package that is not installed ({msg})"
            rep.longrepr = (str(item.path), item.location[1], msg)
    if rep.when == "call" or (rep.when == "setup" and not rep.passed):
        if rep.skipped and not msg and isinstance(rep.longrepr, tuple):
            msg = str(rep.longrepr[2])
        _ROWS.append(dict(nodeid=item.nodeid, test=item.originalname, outcome=rep.outcome,
                          optimizer=_which(item), message=msg))


def pytest_sessionfinish(session):
    with open(os.environ["PVDSE_OWN_TESTS_OUT"], "w") as f:
        json.dump(_ROWS, f, indent=1)
'''


def download(folder: Path) -> Path:
    """pysindy's sdist, unpacked in ``folder``; its root."""
    subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary", ":all:",
                    f"pysindy=={VERSION}", "-d", str(folder), "-q"], check=True)
    sdist = next(folder.glob(f"pysindy-{VERSION}.tar.gz"))
    with tarfile.open(sdist) as tar:
        tar.extractall(folder, filter="data")
    return folder / f"pysindy-{VERSION}"


def patch(text: str) -> tuple[str, Counter]:
    """The test source with the book's rules added to its generic lists; the count of
    insertions per rule."""
    count = Counter()
    out = []
    for line in text.splitlines(keepends=True):
        out.append(line)
        for pat, adds in RULES:
            m = re.match(pat, line)
            if m:
                count[pat] += 1
                out += [a.format(*m.groups(), i=m.group(1)) + "\n" for a in adds]
        if line.startswith("from pysindy.optimizers import STLSQ"):
            out.append(IMPORT)
        m = re.match(r"^from pysindy(?:\.optimizers)? import (\w+)\s*$", line)
        if m and m.group(1) in OPTIONAL:
            out[-1] = _stand_in(line, m.group(1), OPTIONAL[m.group(1)])
    text = "".join(out)
    for old, new in INLINE:
        count[old] += text.count(old)
        text = text.replace(old, new)
    # packages pysindy's tests import at the top that are not installed here: a stand-in
    # whose every use raises ImportError (the plugin then skips that test, naming it)
    for mod, alias in (("cvxpy", "cp"), ("jax", "jax")):
        line = f"import {mod} as {alias}\n" if alias != mod else f"import {mod}\n"
        if line in text:
            text = text.replace(line, _guarded(mod, alias))
    return text, count


def _stand_in(line, name, needs):
    """The import, or a class that builds (the parametrize lists build instances at
    import) and raises ImportError on any use, so the plugin skips the cases it is in."""
    return (f"try:\n    {line.strip()}\nexcept ImportError:\n"
            f"    class {name}:\n"
            f"        _pvdse_needs = \"{needs}\"\n\n"
            f"        def __init__(self, *args, **kwargs):\n            pass\n\n"
            f"        def __getattr__(self, attr):\n"
            f"            if attr.startswith(('_', 'pytest')):\n"
            f"                raise AttributeError(attr)     # pytest's introspection\n"
            f"            raise ModuleNotFoundError(\"{name} needs {needs}, which is not installed\")\n")


def _guarded(mod, alias):
    return (f"try:\n    import {mod} as {alias}\nexcept ImportError:\n"
            f"    class _Missing_{mod}:\n"
            f"        _pvdse_needs = \"{mod}\"\n\n"
            f"        def __getattr__(self, name):\n"
            f"            raise ModuleNotFoundError(\"No module named '{mod}'\")\n"
            f"    {alias} = _Missing_{mod}()\n")


def patch_conftest(text: str) -> str:
    """pysindy's conftest sets jax's platform at import; without jax that line is skipped."""
    text = text.replace("import jax\n", _guarded("jax", "jax"))
    return text.replace('jax.config.update("jax_platform_name", "cpu")',
                        'if not type(jax).__name__.startswith("_Missing"):\n'
                        '    jax.config.update("jax_platform_name", "cpu")')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", default=None, help="work in this folder and keep it (default: a temporary one)")
    ap.add_argument("--pytest-args", nargs=argparse.REMAINDER, default=[], help="passed on to pytest")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="pysindy-tests-") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        root = download(work)
        # the tests run against the installed pysindy, not the sdist's sources beside them
        shutil.rmtree(root / "pysindy")
        for rel in FILES:
            p = root / rel
            text, count = patch(p.read_text())
            p.write_text(text)
            print(f"{rel}: {sum(count.values())} generic lists extended")
        conf = root / "test" / "conftest.py"
        conf.write_text(patch_conftest(conf.read_text()))
        (work / "pvdse_own_tests_plugin.py").write_text(PLUGIN)
        out = work / "outcomes.json"
        # the tests import this checkout's rules (the repository root first on the path)
        # and the plugin beside them
        env = dict(os.environ, PVDSE_OWN_TESTS_OUT=str(out),
                   PYTHONPATH=os.pathsep.join([str(REPO), str(work), os.environ.get("PYTHONPATH", "")]))
        cmd = [sys.executable, "-m", "pytest", "-p", "pvdse_own_tests_plugin", "-q", "-rs",
               "-p", "no:cacheprovider", *FILES, *args.pytest_args]
        print("running:", " ".join(cmd[2:]))
        proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
        tail = proc.stdout.strip().splitlines()
        errors = [ln for ln in tail if ln.startswith("ERROR")]
        rows = json.loads(out.read_text()) if out.exists() else []
    if errors or not rows:
        print("\n".join(tail[-40:]))
        print(proc.stderr[-2000:])
    report(rows, errors)
    return 0 if rows else 1


def report(rows, errors=()):
    counts = Counter((r["optimizer"], r["outcome"]) for r in rows)
    print(f"\n{'optimizer':<24} {'passed':>7} {'failed':>7} {'skipped':>8}")
    for opt in ("pysindy", *OURS):
        print(f"{opt:<24} {counts[(opt, 'passed')]:>7} {counts[(opt, 'failed')]:>7} "
              f"{counts[(opt, 'skipped')]:>8}")
    skips = Counter(r["message"] for r in rows if r["outcome"] == "skipped")
    if skips:
        print("\nskipped (reason: cases)")
        for msg, n in skips.most_common():
            print(f"  {n:4d}  {msg}")
    for e in errors:
        print(f"collection error: {e}")
    failing = [r for r in rows if r["outcome"] == "failed"]
    if failing:
        print("\nfailing cases")
    for r in failing:
        why = REASONS.get(r["test"], "unexplained") if r["optimizer"] in OURS else "pysindy's own case"
        print(f"  [{r['optimizer']}] {r['nodeid']}\n      error: {r['message']}\n      reason: {why}")


if __name__ == "__main__":
    sys.exit(main())
