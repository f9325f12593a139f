"""The book's table of contents and the build's folders: :class:`Paths` (the folders of
one build), :func:`toc_files` (the page names of ``book/_toc.yml``), :func:`resolve_toc`
(each entry a book page or a chapter notebook, :class:`Page`) and :class:`BuildError`."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from .. import _numba_cache_dir

REPO_ROOT = Path(__file__).resolve().parents[2]
PACKAGE_DIR = Path(__file__).resolve().parents[1]
REPORT_PAGE = "reproduction"


class BuildError(RuntimeError):
    """The build cannot go on or its result is broken; the message says what and where."""


@dataclass(frozen=True)
class Paths:
    """The folders of one build.

    Attributes
    ----------
    book : Path
        ``_config.yml``, ``_toc.yml``, ``intro.md``, other pages, ``references.bib``.
    notebooks : Path
        The chapter notebooks (papermill's working directory).
    build : Path
        Artefacts: ``executed/`` (the cache: notebooks, records, manifests), ``failed/``,
        ``html/``, ``logs/``.
    hash_inputs : tuple of Path
        Files and folders whose content enters every notebook's cache key.
    ledger : Path or None
        The claims ledger for the reproduction page; None: both of the repository,
        ``data/paper_claims.yaml`` and ``data/extension_claims.yaml``.
    """

    book: Path = REPO_ROOT / "book"
    notebooks: Path = REPO_ROOT / "notebooks"
    build: Path = REPO_ROOT / "build"
    hash_inputs: tuple = (PACKAGE_DIR, REPO_ROOT / "data", REPO_ROOT / "environment.txt")
    ledger: Path | None = None

    @property
    def executed(self) -> Path:
        return self.build / "executed"

    @property
    def failed(self) -> Path:
        return self.build / "failed"

    def protected(self) -> tuple:
        """Folders that only the build writes (``run --out`` may not point into them)."""
        return (self.executed, self.failed, self.html, self.build / "claims")

    @property
    def html(self) -> Path:
        return self.build / "html"

    @property
    def logs(self) -> Path:
        return self.build / "logs"

    @property
    def ident_cache(self) -> Path:
        """The identifications the chapters share (:mod:`pvdse_helpers.identify.cache`;
        keyed by content and code, so one folder serves every build of the checkout)."""
        return self.build / "ident-cache"

    @property
    def numba_cache(self) -> Path:
        """``NUMBA_CACHE_DIR`` of the chapters' kernels (compiled once, :mod:`pvdse_helpers.warmup`):
        ``numba-cache/<hash of the package's sources>``, keyed as numba's default folder
        of the package is (:func:`pvdse_helpers._numba_cache_dir` says why)."""
        return self.build / "numba-cache" / Path(_numba_cache_dir()).name


def toc_files(book_dir) -> list:
    """The page names of ``_toc.yml`` in order (root first), without extensions."""
    path = Path(book_dir) / "_toc.yml"
    if not path.exists():
        raise BuildError(f"{path} is missing")
    toc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    if "root" not in toc:
        raise BuildError(f"{path}: needs a 'root' entry (e.g. root: intro)")
    names = [str(toc["root"])]

    def walk(entries):
        for e in entries or []:
            if not isinstance(e, dict):
                raise BuildError(f"{path}: entries must look like '- file: 01_models', got {e!r}")
            if "file" in e:
                names.append(str(e["file"]))
            walk(e.get("sections"))
            walk(e.get("chapters"))

    walk(toc.get("chapters"))
    for part in toc.get("parts") or []:
        walk(part.get("chapters"))
    return [os.path.splitext(n)[0] for n in names]


@dataclass(frozen=True)
class Page:
    """One page of the toc: a book page (``source`` in book/) or a chapter notebook."""

    name: str
    source: Path
    is_notebook: bool


def resolve_toc(paths: Paths) -> list:
    """Resolve every toc entry to a book page or a chapter notebook.

    Raises
    ------
    BuildError
        When an entry is neither ``book/<name>.md|.ipynb`` nor ``notebooks/<name>.ipynb``.
    """
    pages = []
    for name in toc_files(paths.book):
        if name == REPORT_PAGE:
            continue
        for ext in (".md", ".ipynb"):
            if (paths.book / f"{name}{ext}").exists():
                pages.append(Page(name, paths.book / f"{name}{ext}", False))
                break
        else:
            nb = paths.notebooks / f"{name}.ipynb"
            if not nb.exists():
                raise BuildError(f"{paths.book / '_toc.yml'} lists {name!r}, but neither "
                                 f"{nb} nor {paths.book / (name + '.md')} exists")
            pages.append(Page(name, nb, True))
    return pages
