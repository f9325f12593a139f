"""The build in order (:func:`build`): the toc resolved, the chapters executed, the pages
staged, the HTML built and verified, then swapped in (and the PDF when asked)."""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import guard
from ..cache import cache_files, cache_problem
from ..validation import check
from .contents import BuildError, Paths, resolve_toc
from .execution import DEFAULT_TIMEOUT
from .html import run_jupyter_book, verify_html
from .pdf import build_pdf
from .report import unrecorded_claims
from .cputime import tree_cpu_seconds
from .scheduling import execute
from .staging import stage


@dataclass
class BuildResult:
    """What :func:`build` did."""

    index_html: Path | None
    runs: list
    pages: list
    warnings: list
    seconds: float
    #: seconds of the phases: numba (per group), numba warm-up, chapters, jupyter-book, verify
    phases: dict = field(default_factory=dict)
    #: CPU seconds of the build's process tree (:mod:`.cputime`) by phase, in order:
    #: ``chapters`` (from the build's start: numba warm-up, preload server and every
    #: chapter), ``staging``, ``jupyter-book``, ``verify and install``; and ``total``
    cpu: dict = field(default_factory=dict)

    @property
    def failed(self) -> list:
        return [r for r in self.runs if not r.ok]


def build(paths: Paths | None = None, *, fast=False, force=False, jobs=2, only=None,
          timeout=DEFAULT_TIMEOUT, strict=False, progress=True, wait=False,
          pdf=False) -> BuildResult:
    """Execute the notebooks and build the HTML book; see the module docstring.

    Parameters
    ----------
    paths : Paths, optional
        The folders (default: this repository's).
    fast : bool
        Quick build: ``fast=True`` injected into every chapter.
    force : bool
        Re-execute every selected notebook, cache or not.
    jobs : int
        Parallel notebook executions, >= 1.
    only : list of str, optional
        Execute only these chapters; the others use their last good executed copy
        (a chapter with none, or with a damaged one, is left out of this HTML build,
        with a warning).
    timeout : float
        Per-notebook limit in s, > 0.
    strict : bool
        Turn Sphinx warnings into errors.
    progress : bool
        Progress bars.
    wait : bool
        When another build holds the checkout's lock, wait for it (default: raise
        :class:`pvdse_helpers.guard.LockHeld` naming it).
    pdf : bool
        Also build the PDF from the same pages (``build/pdf/pvdse.pdf``; needs TeX:
        latexmk, xelatex and the fonts the README lists). A failed PDF build raises and
        leaves the last good PDF in place.

    Returns
    -------
    BuildResult
        With ``index_html`` set; ``failed`` lists the notebooks that failed (their
        messages name the cell), in which case the HTML was still rebuilt from the last
        good copies.

    Raises
    ------
    BuildError
        For a toc entry with no source, an unknown ``only`` name, a failed or broken
        HTML build (the last good ``build/html`` is kept).
    pvdse_helpers.guard.LockHeld
        When another build runs in the same build folder and ``wait`` is False.
    pvdse_helpers.guard.Interrupted
        On SIGINT or SIGTERM (its ``exit_code`` is 130 or 143): the running notebooks
        were ended, nothing unfinished was promoted, the scratch folders are gone.
    """
    t0 = time.perf_counter()
    paths = paths or Paths()
    jobs = check("jobs", jobs, low=1, integer=True)
    timeout = check("timeout", timeout, low=0, low_open=True)
    pages = resolve_toc(paths)
    chapters = {p.name for p in pages if p.is_notebook}
    if only:
        unknown = sorted(set(only) - chapters)
        if unknown:
            raise BuildError(f"--only names {unknown}, which are not chapter notebooks of the "
                             f"toc; chapters: {sorted(chapters)}")
    with guard.build_lock(paths.build, wait=wait), guard.stop_on_signals():
        return _build_locked(paths, pages, t0, fast=fast, force=force, jobs=jobs, only=only,
                             timeout=timeout, strict=strict, progress=progress, pdf=pdf)


def _build_locked(paths, pages, t0, *, fast, force, jobs, only, timeout, strict, progress, pdf=False):
    selected = [p for p in pages if not p.is_notebook or not only or p.name in only]
    phases, cpu = {}, {}
    c0 = tree_cpu_seconds()
    runs = execute(selected, paths, fast=fast, force=force, jobs=jobs, timeout=timeout,
                   progress=progress, timings=phases)
    warnings = [r.note for r in runs if r.note]
    c1 = tree_cpu_seconds()
    cpu["chapters"] = c1 - c0
    for r in runs:
        if not r.ok:
            print(f"FAILED: {r.error}\n  executed output kept in {r.output}", file=sys.stderr)
    executed_names = set()
    for p in pages:
        if not p.is_notebook:
            continue
        if not any(f.exists() for f in cache_files(p.name, paths)):
            warnings.append(f"{p.name} has no executed copy yet: left out of this HTML build")
        elif (problem := cache_problem(p.name, paths)):
            warnings.append(f"{p.name} left out of this HTML build: {problem}")
        else:
            executed_names.add(p.name)
            continue
        print("WARNING: " + warnings[-1], file=sys.stderr)
    for w in unrecorded_claims(paths, sorted(executed_names)):
        warnings.append(w)
        print("WARNING: " + w, file=sys.stderr)
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=paths.build))
    tmp = Path(tempfile.mkdtemp(prefix=".html-", dir=paths.build))
    try:
        staged, leftovers = stage(pages, paths, staging, executed_names,
                                  runs={r.name: r for r in runs if r.ok})
        for w in leftovers:
            warnings.append(f"stderr output left in page {w}")
            print("WARNING: " + warnings[-1], file=sys.stderr)
        t_jb, c2 = time.perf_counter(), tree_cpu_seconds()
        cpu["staging"] = c2 - c1
        warnings += run_jupyter_book(staging, tmp, paths.logs / "jupyter-book.log", strict)
        phases["jupyter-book"] = time.perf_counter() - t_jb
        t_jb, c3 = time.perf_counter(), tree_cpu_seconds()
        cpu["jupyter-book"] = c3 - c2
        new_html = tmp / "_build" / "html"
        problems = verify_html(new_html, staged,
                               [paths.executed / f"{n}.ipynb" for n in sorted(executed_names)])
        phases["verify"] = time.perf_counter() - t_jb
        if problems:
            raise BuildError("the built book is broken (last good build/html kept):\n  "
                             + "\n  ".join(problems))
        old = paths.build / "html.old"
        if old.exists():
            shutil.rmtree(old)
        if paths.html.exists():
            os.replace(paths.html, old)
        os.replace(new_html, paths.html)
        shutil.rmtree(old, ignore_errors=True)
        if pdf:
            print(f"pdf: {build_pdf(staging, paths)}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(staging, ignore_errors=True)
    index = (paths.html / "index.html").resolve()
    c4 = tree_cpu_seconds()
    if "jupyter-book" in cpu:
        cpu["verify and install"] = c4 - c3
    cpu["total"] = c4 - c0
    return BuildResult(index, runs, staged, warnings, time.perf_counter() - t0, phases, cpu)
