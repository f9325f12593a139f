"""Shared fixtures: a tiny book to exercise the pipeline, and one fast build of the real
book per test session (used by tests/test_build.py and tests/test_browser.py)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def require_system_packages(missing, packages):
    """Skip the calling test, naming the Debian ``packages`` to install, when ``missing``
    (the tools or files not found) is not empty; under ``CI=true`` fail instead, so that CI
    cannot pass by skipping (``make test`` installs them where root can:
    ``.ci/system-packages``)."""
    if not missing:
        return
    text = (f"needs {', '.join(map(str, missing))}: apt-get install {packages} "
            "(make test does it as root)")
    if os.environ.get("CI") == "true":
        pytest.fail(text)
    pytest.skip(text)


def run_under_ascii_locale(code, *args):
    """Run ``code`` (``python -c``) with these sources in a process whose locale encoding
    is ASCII (a bare C locale, not coerced to UTF-8, UTF-8 mode off), as a minimal CI
    machine has it; returns the completed process (stdout read as UTF-8)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("LC_")}
    env.update(LC_ALL="C", LANG="C", PYTHONCOERCECLOCALE="0", PYTHONUTF8="0",
               PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env,
                          capture_output=True, text=True, encoding="utf-8", timeout=120)


def write_tiny_notebook(path, claim="model.b_columns", extra_source=""):
    """A two-code-cell chapter: a ``parameters`` cell (``fast``, ``fail``) and a cell that
    plots, records one claim and raises when ``fail`` is true."""
    import nbformat as nbf

    nb = nbf.v4.new_notebook()
    params = nbf.v4.new_code_cell("fast = False  # quick mode: True or False\n"
                                  "fail = False  # make the second cell raise: True or False")
    params.metadata["tags"] = ["parameters"]
    body = ("import matplotlib.pyplot as plt\n"
            "from pvdse_helpers.figure_audit import install\n"
            "install()   # the figure audit, when the build asks for it\n"
            "from pvdse_helpers.paper import Recorder\n"
            "if fail:\n"
            "    raise RuntimeError('tiny notebook asked to fail')\n"
            "plt.plot([1, 3, 2])\n"
            "plt.show()\n"
            f"rec = Recorder('01_models')\n"
            f"rec.record({claim!r}, True, note='fast=' + str(fast))\n"
            "rec.save()\n"
            "display(rec.table())   # the claims table, each row with its claim's anchor\n"
            + extra_source)
    nb.cells = [nbf.v4.new_markdown_cell("# Tiny chapter\n\nSome math: $x^2$."), params,
                nbf.v4.new_code_cell(body)]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbf.write(nb, str(path))
    return Path(path)


@pytest.fixture
def tiny_book(tmp_path):
    """A book with intro.md and one chapter notebook 01_models; returns build.Paths."""
    from pvdse_helpers.build import Paths

    book = tmp_path / "book"
    nbs = tmp_path / "notebooks"
    shutil.copytree(ROOT / "book", book, ignore=shutil.ignore_patterns("_build", "__pycache__"))
    nbs.mkdir()
    (book / "intro.md").write_text("# Tiny book\n\nHello $a = b$ {cite}`brunton2016discovering`."
                                   "\n\n```{bibliography}\n```\n")
    (book / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n- file: 01_models\n")
    write_tiny_notebook(nbs / "01_models.ipynb")
    # the cache key's "helper sources": a private folder, so that edits elsewhere in the
    # checkout during the test cannot invalidate the cache under test
    helpers = tmp_path / "helpers"
    helpers.mkdir()
    (helpers / "module.py").write_text("VERSION = 1\n")
    return Paths(book=book, notebooks=nbs, build=tmp_path / "build",
                 hash_inputs=(helpers, ROOT / "environment.txt"))


@pytest.fixture(scope="session")
def _numba_kernels(tmp_path_factory):
    """A build's ``numba-cache`` folder for the tiny book: its one entry, the folder named
    by this checkout's sources that a build uses (``Paths.numba_cache``), is a link to the
    test process's own ``NUMBA_CACHE_DIR``, the one every compiled kernel of the tests
    already reads and writes (numba's default folder of these sources, keyed by their
    hash, :func:`pvdse_helpers._numba_cache_dir`). So a build's warm-up loads the kernels
    the tests, the other worker or an earlier session compiled, as a rebuild of the book
    does, instead of compiling them cold in every process (numba writes each cache file
    whole and renames it into place, so processes may share the folder)."""
    from pvdse_helpers import _numba_cache_dir

    shared = Path(os.environ["NUMBA_CACHE_DIR"])
    shared.mkdir(parents=True, exist_ok=True)
    folder = tmp_path_factory.mktemp("numba-kernels")
    (folder / Path(_numba_cache_dir()).name).symlink_to(shared, target_is_directory=True)
    return folder


@pytest.fixture
def tiny_book_warm(tiny_book, _numba_kernels):
    """The tiny book, its build folder's numba cache a link to the test process's one.

    A command-line build (``main(["build", ...])`` or ``python -m pvdse_helpers build``)
    keys its chapters' cache on this package's sources, so it compiles the numba groups
    its chapters use (the plants, for 01_models) into ``<build>/numba-cache`` first: cold,
    about 10 s of CPU each time. With the link such a build loads them once any process
    of these sources has compiled them, as a rebuild of the book does."""
    tiny_book.build.mkdir(parents=True, exist_ok=True)
    (tiny_book.build / "numba-cache").symlink_to(_numba_kernels, target_is_directory=True)
    return tiny_book


def pytest_addoption(parser):
    parser.addoption("--screenshots", action="store_true",
                     help="also save full-page screenshots of every page of the fast build at "
                          "1280 and 390 px in build/screenshots/ (make screenshots); the page "
                          "checks run without them")


@pytest.hookimpl(tryfirst=True)     # before pytest-xdist reads the xdist_group markers
def pytest_collection_modifyitems(config, items):
    """Every test that builds the real book (through the ``real_book`` fixture, directly
    or through another fixture) carries the marker ``real_book``, so that ``-m "not
    real_book"`` leaves out all of them (benchmarks/mutations.py does).

    Under pytest-xdist (``make test`` runs ``-n $(JOBS) --dist loadgroup``) they also share
    one ``xdist_group``, so they all run on one worker and the session's one fast build
    (the ``real_book`` fixture, which writes build/test-fast/) is made once, by one
    process; the other workers take every other test meanwhile."""
    for item in items:
        if "real_book" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.real_book)
            item.add_marker(pytest.mark.xdist_group("real_book"))


@pytest.fixture(scope="session")
def real_book():
    """One fast build of the real book (the main end-to-end check), shared by the build
    and browser tests. It builds into build/test-fast/ so a full build/ is left alone;
    unchanged notebooks are reused from the last run (the build's own cache)."""
    from pvdse_helpers.build import Paths, build

    paths = Paths(build=ROOT / "build" / "test-fast")
    result = build(paths, fast=True, jobs=2, progress=False)
    return paths, result
