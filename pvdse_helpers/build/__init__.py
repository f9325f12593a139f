"""Execute the chapters with papermill and build the HTML book with Jupyter Book 1.

The pipeline, in order (:func:`build`):

1. read ``book/_toc.yml``; every entry is a page of ``book/`` (``.md``/``.ipynb``) or a
   chapter notebook of ``notebooks/``; a missing one is an error naming it;
2. execute each chapter notebook whose inputs changed (:func:`input_hash`: its code,
   its parameters including ``fast``, the helper package's code, ``data/`` and
   ``environment.txt``; docstrings and comments do not count, :mod:`pvdse_helpers.codehash`)
   or whose cache entry is missing or damaged (:func:`cache_state`, with a warning naming
   the file), with papermill, in parallel, each in its own process (forked, with its
   kernel, from a server that imported their libraries once, :mod:`pvdse_helpers.preload`)
   with one BLAS thread and ``PVDSE_CLAIMS_DIR`` and ``PVDSE_FIGURE_AUDIT`` pointing to private folders; a
   success replaces the cache entry ``build/executed/<nb>.ipynb``, its records with
   their provenance ``<nb>.claims.json``, the audit of its figures
   ``<nb>.figures.jsonl`` (:mod:`pvdse_helpers.figure_audit`) and the manifest
   ``<nb>.hash`` (key and content digests), a
   failure goes to ``build/failed/<nb>.ipynb`` and leaves the last good copies alone;
3. assemble a staging source folder (book pages, executed notebooks with a provenance
   footer, the reproduction report built only from the promoted records) and run
   ``jupyter-book build`` into a temporary folder;
4. verify the HTML (:func:`verify_html`) and only then swap it into ``build/html``.

One build runs per checkout (:func:`pvdse_helpers.guard.build_lock`); SIGINT and
SIGTERM end its processes, promote nothing unfinished and remove its scratch folders
(:func:`pvdse_helpers.guard.stop_on_signals`).

Every function takes the folders as arguments, so the tests run it on a tiny book.

One module per job, every public name re-exported here: :mod:`.contents` (the toc and the
folders: ``Paths``, ``Page``, ``resolve_toc``, ``BuildError``), :mod:`.inputs` (the cache
key and the cache's verdict: ``input_hash``, ``cache_state``), :mod:`.execution` (the
papermill processes: ``run_notebook``, ``kernel_env``, ``RunResult``, the promotion into
the cache, the numba warm-up, the preload server), :mod:`.scheduling` (``execute``: which
chapters run, in which order, on how many threads), :mod:`.report` (the reproduction page
and the pages' substitutions), :mod:`.staging` (the pages and the source folder:
``stage``), :mod:`.html` (``run_jupyter_book``, ``verify_html``), :mod:`.pdf`
(``build_pdf``) and :mod:`.pipeline` (``build``, the steps in order).

Examples
--------
>>> result = build(fast=True)               # doctest: +SKIP
>>> print(result.index_html)                # doctest: +SKIP
"""
from __future__ import annotations

from ..cache import (MANIFEST_VERSION, RecordsError, audit_file, cache_files, cache_problem,
                     cached_manifest, chapter_provenance, chapter_records, gather_records,
                     stamp_records, write_manifest, write_records)
from .contents import (PACKAGE_DIR, REPO_ROOT, REPORT_PAGE, BuildError, Page, Paths, resolve_toc,
                       toc_files)
from .execution import (DEFAULT_TIMEOUT, IDENT_CACHE_ENV, KERNEL, THREAD_VARS, RunResult,
                        ensure_kernel, error_output, failure_message, kernel_env, run_notebook,
                        server_record_dir, start_preloader)
from .html import notebook_errors, run_jupyter_book, verify_html
from .inputs import cache_state, input_hash, is_cached
from .pdf import build_pdf
from .pipeline import BuildResult, build
from .report import (REPORT_MARKER, build_mode_note, claim_anchors, claims_substitutions,
                     notebook_title, settings_substitutions, unrecorded_claims, write_report_page,
                     write_substitutions)
from .scheduling import EXPECTED_SECONDS, execute
from .staging import (FAST_NOTE, add_provenance_footer, mathjax_dir, page_notebook,
                      refresh_markdown, stage)

__all__ = ["build", "build_pdf", "execute", "run_notebook", "resolve_toc", "toc_files", "input_hash",
           "is_cached", "cache_state", "cache_problem", "cached_manifest", "chapter_records",
           "claim_anchors", "chapter_provenance", "write_records", "gather_records", "stamp_records", "verify_html",
           "notebook_errors", "failure_message", "error_output", "stage", "write_report_page",
           "claims_substitutions", "settings_substitutions", "write_substitutions",
           "page_notebook", "refresh_markdown", "add_provenance_footer", "notebook_title",
           "build_mode_note", "unrecorded_claims", "ensure_kernel", "Paths", "Page",
           "RunResult", "BuildResult", "BuildError", "DEFAULT_TIMEOUT",
           "kernel_env", "start_preloader", "server_record_dir", "run_jupyter_book", "mathjax_dir",
           "REPO_ROOT",
           "PACKAGE_DIR", "KERNEL", "REPORT_PAGE", "REPORT_MARKER", "EXPECTED_SECONDS",
           "IDENT_CACHE_ENV", "THREAD_VARS", "FAST_NOTE",
           # re-exported from pvdse_helpers.cache
           "MANIFEST_VERSION", "RecordsError", "audit_file", "cache_files", "write_manifest"]
