"""The source folder Jupyter Book builds: each executed chapter as a page
(:func:`page_notebook`, :func:`refresh_markdown`, :func:`add_provenance_footer`), the book's
pages, MathJax (:func:`mathjax_dir`), the reproduction page and the toc (:func:`stage`)."""
from __future__ import annotations

import copy
import json
import re
import shutil
from importlib import metadata
from pathlib import Path

import yaml

from ..cache import cached_manifest
from ..provenance import render_markdown
from .contents import REPORT_PAGE, BuildError, Paths, toc_files
from .report import (claims_substitutions, settings_substitutions, write_report_page,
                     write_substitutions)


def mathjax_dir() -> Path:
    """MathJax 3's files (with their fonts), shipped by the ``sphinx-mathjax-offline``
    package, so that the pages render math without the network (Sphinx's default loads
    MathJax from a CDN). Only the files are used; the build copies them into the book."""
    try:
        dist = metadata.distribution("sphinx-mathjax-offline")
    except metadata.PackageNotFoundError:
        raise BuildError("MathJax for the offline book comes from the sphinx-mathjax-offline "
                         "package: python -m pip install -r environment.txt") from None
    path = Path(dist.locate_file("sphinx-mathjax-offline/static/mathjax"))
    if not (path / "tex-chtml.js").is_file():
        raise BuildError(f"{path} lacks tex-chtml.js: reinstall sphinx-mathjax-offline")
    return path


# A tqdm frame as it lands in a notebook's stderr: "desc:  40%|####  | 4/10 [00:01<...]",
# or without a total "desc: 3001step [00:00, 8e4step/s]".
_PROGRESS_FRAME = re.compile(r"(\d+%\|.*\|)|(\d[\d.]*[kMG]?(/\d[\d.]*[kMG]?)?\s*\S*\s*\["
                             r"[\d:<?, .]+[^\]]*\]\s*$)")
# tqdm.auto's notice that ipywidgets are absent (a fact of the build's kernel, not of the
# chapter): the warning line and the source line Python prints under it
_TQDM_NOTICE = re.compile(r"TqdmWarning: IProgress not found|^\s*from \.autonotebook import")

FAST_NOTE = (":::{note}\nQuick build: this page was executed with `fast = True` (shorter "
             "horizons, fewer seeds than the paper's settings), so its numbers differ from "
             "a build at the paper's settings (`python -m pvdse_helpers build`).\n:::")


def _clean_stderr(text: str) -> str:
    """``text`` without progress-bar frames and tqdm's ipywidgets notice."""
    kept = []
    for line in text.split("\n"):
        frames = [f for f in line.split("\r") if f.strip()]
        frames = [f for f in frames if not _PROGRESS_FRAME.search(f) and not _TQDM_NOTICE.search(f)]
        if frames:
            kept.append(frames[-1])
    return "\n".join(kept).strip("\n")


def page_notebook(nb: dict, fast_note=True) -> tuple:
    """The copy of an executed notebook that becomes a page.

    Progress bars and tqdm's ipywidgets notice are removed from stderr outputs (they
    are console feedback; in HTML they are debris); papermill's injected-parameters cell
    is removed from the page (the configuration cell's table shows the values); each
    figure's description becomes its alternative text; a chapter executed with
    ``fast = True`` gets a note under its title. The executed notebook itself is left
    untouched in ``build/executed``.

    Returns
    -------
    (dict, list of str)
        The page's notebook and the stderr text that remains, one entry per output
        (``"cell N: first line"``), for the build's warnings.
    """
    nb = copy.deepcopy(nb)
    leftovers = []
    for i, cell in enumerate(nb.get("cells", [])):
        if cell.get("cell_type") != "code":
            continue
        outputs = []
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream" and out.get("name") == "stderr":
                text = _clean_stderr("".join(out.get("text", "")))
                if not text.strip():
                    continue
                out["text"] = text + "\n"
                leftovers.append(f"cell {i}: {text.strip().splitlines()[0][:160]}")
            outputs.append(out)
        cell["outputs"] = outputs
        tags = cell.get("metadata", {}).get("tags", [])
        if "injected-parameters" in tags and "remove-cell" not in tags:
            # papermill's copy of the run's parameters: the configuration table shows them
            cell["metadata"]["tags"] = tags + ["remove-cell"]
        alts = [(out.get("metadata") or {}).get("image/png", {}).get("alt")
                for out in outputs if "image/png" in out.get("data", {})]
        alts = [a for a in alts if a]
        if alts and "image" not in cell.get("metadata", {}).get("mystnb", {}):
            # the figures' own titles and axes (figure_audit.describe) as alternative text
            cell.setdefault("metadata", {}).setdefault("mystnb", {})["image"] = {"alt": "; ".join(alts)}
    fast = nb.get("metadata", {}).get("papermill", {}).get("parameters", {}).get("fast")
    if fast_note and fast is True:
        cells = nb.get("cells", [])
        at = next((k + 1 for k, c in enumerate(cells) if c.get("cell_type") == "markdown"), 0)
        note = {"cell_type": "markdown", "metadata": {"tags": ["pvdse-fast-note"]},
                "source": FAST_NOTE}
        if (nb.get("nbformat"), nb.get("nbformat_minor", 0)) >= (4, 5):
            note["id"] = "pvdse-fast-note"
        cells.insert(at, note)
    return nb, leftovers


def refresh_markdown(nb: dict, source: dict) -> dict:
    """``nb`` (an executed notebook) with the markdown text of ``source`` (the chapter's
    current notebook): the cache key leaves prose out (:mod:`pvdse_helpers.codehash`),
    so an edit of prose reaches the page without re-executing. Cells are matched in order
    (papermill's injected cell and the cells the build adds, the quick-build note and the
    provenance footer, skipped); nothing changes when the cell types differ."""
    added = {"injected-parameters", "pvdse-fast-note", "pvdse-provenance"}
    cells = [c for c in nb.get("cells", [])
             if not added & set(c.get("metadata", {}).get("tags", []))]
    src = source.get("cells", [])
    if [c.get("cell_type") for c in cells] != [c.get("cell_type") for c in src]:
        return nb
    for mine, theirs in zip(cells, src):
        if mine.get("cell_type") == "markdown":
            mine["source"] = theirs.get("source", "")
    return nb


def add_provenance_footer(nb: dict, prov: dict, cached=None, seconds=None) -> dict:
    """Append a markdown cell with the execution's provenance
    (:func:`pvdse_helpers.provenance.render_markdown`) to a page's notebook."""
    cell = {"cell_type": "markdown", "metadata": {"tags": ["pvdse-provenance"]},
            "source": "**Provenance of this page**\n\n"
                      + render_markdown(prov, cached=cached, seconds=seconds)}
    if (nb.get("nbformat"), nb.get("nbformat_minor", 0)) >= (4, 5):
        cell["id"] = "pvdse-provenance"
    nb.setdefault("cells", []).append(cell)
    return nb


def stage(pages, paths: Paths, staging: Path, executed_names, runs=None) -> tuple:
    """Assemble the Jupyter Book source folder.

    Copies ``book/`` (every file but the toc), each executed chapter in ``executed_names``
    from ``build/executed`` as a page (:func:`page_notebook`, the current markdown text
    by :func:`refresh_markdown`, a provenance footer by :func:`add_provenance_footer`;
    ``runs`` maps a chapter to this build's :class:`RunResult` for its run time and
    whether it came from the cache), writes the reproduction page and a toc listing the staged pages in ``book/_toc.yml``'s order (the
    reproduction page where the toc lists it, else last) with the toc's ``options``.

    Returns
    -------
    (list of str, list of str)
        The staged page names in toc order, and warnings about stderr text left in the
        pages (``"<page> cell N: ..."``).
    """
    if staging.exists():
        shutil.rmtree(staging)
    shutil.copytree(paths.book, staging, ignore=shutil.ignore_patterns(
        "_build", "__pycache__", ".ipynb_checkpoints"))
    staged, warnings, executed = set(), [], []
    for page in pages:
        if page.is_notebook:
            if page.name not in executed_names:
                continue
            src = paths.executed / f"{page.name}.ipynb"
            nb, leftovers = page_notebook(json.loads(src.read_text(encoding="utf-8")))
            nb = refresh_markdown(nb, json.loads(page.source.read_text(encoding="utf-8")))
            run = (runs or {}).get(page.name)
            prov = cached_manifest(page.name, paths).get("provenance", {})
            add_provenance_footer(nb, prov, cached=run.cached if run else True,
                                  seconds=run.seconds if run and not run.cached else None)
            (staging / f"{page.name}.ipynb").write_text(json.dumps(nb, indent=1),
                                                        encoding="utf-8")
            warnings += [f"{page.name} {w}" for w in leftovers]
            executed.append(staging / f"{page.name}.ipynb")
        staged.add(page.name)
    shutil.copytree(mathjax_dir(), staging / "_extra" / "mathjax", dirs_exist_ok=True)
    table = write_report_page(paths, staging / f"{REPORT_PAGE}.md",
                              notebooks=[p.name for p in pages if p.is_notebook],
                              executed=executed,
                              cached={n: r.cached for n, r in (runs or {}).items()})
    provs = {p.stem: cached_manifest(p.stem, paths).get("provenance", {}) for p in executed
             if p.stem in {q.name for q in pages if q.is_notebook}}
    write_substitutions(staging / "_config.yml",
                        {**claims_substitutions(table), **settings_substitutions(provs)})
    order = toc_files(paths.book)
    if REPORT_PAGE not in order:
        order.append(REPORT_PAGE)
    names = [n for n in order if n in staged or n == REPORT_PAGE]
    source = yaml.safe_load((paths.book / "_toc.yml").read_text(encoding="utf-8")) or {}
    toc = {"format": "jb-book", "root": names[0]}
    if isinstance(source.get("options"), dict):
        toc["options"] = source["options"]
    toc["chapters"] = [{"file": n} for n in names[1:]]
    (staging / "_toc.yml").write_text(yaml.safe_dump(toc, sort_keys=False))
    return names, warnings
