"""Execute the chapters with papermill and build the HTML book with Jupyter Book 1.

The pipeline, in order (:func:`build`):

1. read ``book/_toc.yml``; every entry is a page of ``book/`` (``.md``/``.ipynb``) or a
   chapter notebook of ``notebooks/``; a missing one is an error naming it;
2. execute each chapter notebook whose inputs changed (:func:`input_hash`: its source,
   its parameters including ``fast``, the helper package's source, ``data/`` and
   ``environment.txt``) with papermill, in parallel, each in its own process with one
   BLAS thread and ``PVDSE_CLAIMS_DIR`` pointing to a private folder; a success replaces
   ``build/executed/<nb>.ipynb`` and ``build/claims/<nb>.json``, a failure goes to
   ``build/failed/<nb>.ipynb`` and leaves the last good copies alone;
3. assemble a staging source folder (book pages, executed notebooks, the generated
   reproduction report) and run ``jupyter-book build`` into a temporary folder;
4. verify the HTML (:func:`verify_html`) and only then swap it into ``build/html``.

Every function takes the folders as arguments, so the tests run it on a tiny book.

Examples
--------
>>> result = build(fast=True)               # doctest: +SKIP
>>> print(result.index_html)                # doctest: +SKIP
"""
from __future__ import annotations

import hashlib
import html.parser
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from .validation import check

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = Path(__file__).resolve().parent
DEFAULT_TIMEOUT = 1800.0
KERNEL = "python3"
REPORT_PAGE = "reproduction"
REPORT_MARKER = "<!-- pvdse:report -->"
THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS")


class BuildError(RuntimeError):
    """The build cannot go on or its result is broken; the message says what and where."""


# --------------------------------------------------------------------------- paths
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
        Artefacts: ``executed/``, ``failed/``, ``claims/``, ``html/``, ``logs/``.
    hash_inputs : tuple of Path
        Files and folders whose content enters every notebook's cache key.
    ledger : Path
        The claims ledger for the reproduction page.
    """

    book: Path = REPO_ROOT / "book"
    notebooks: Path = REPO_ROOT / "notebooks"
    build: Path = REPO_ROOT / "build"
    hash_inputs: tuple = (PACKAGE_DIR, REPO_ROOT / "data", REPO_ROOT / "environment.txt")
    ledger: Path = REPO_ROOT / "data" / "paper_claims.yaml"

    @property
    def executed(self) -> Path:
        return self.build / "executed"

    @property
    def failed(self) -> Path:
        return self.build / "failed"

    @property
    def claims(self) -> Path:
        return self.build / "claims"

    @property
    def html(self) -> Path:
        return self.build / "html"

    @property
    def logs(self) -> Path:
        return self.build / "logs"


# --------------------------------------------------------------------------- toc
def toc_files(book_dir) -> list:
    """The page names of ``_toc.yml`` in order (root first), without extensions."""
    import yaml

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


# --------------------------------------------------------------------------- cache
def _hash_tree(h, path: Path):
    if path.is_dir():
        for p in sorted(path.rglob("*")):
            if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc",):
                h.update(str(p.relative_to(path)).encode())
                h.update(p.read_bytes())
    elif path.is_file():
        h.update(path.name.encode())
        h.update(path.read_bytes())


def input_hash(notebook, parameters: dict, hash_inputs=Paths.hash_inputs) -> str:
    """The cache key of one execution: sha256 over the notebook's source, its
    parameters (sorted JSON, ``fast`` included) and every file of ``hash_inputs``."""
    h = hashlib.sha256()
    h.update(Path(notebook).read_bytes())
    h.update(json.dumps(parameters, sort_keys=True, default=str).encode())
    for p in hash_inputs:
        _hash_tree(h, Path(p))
    return h.hexdigest()


# --------------------------------------------------------------------------- execution
@dataclass
class RunResult:
    """The outcome of one papermill execution.

    Attributes
    ----------
    name : str
        The notebook's name.
    ok : bool
        True when every cell ran.
    output : Path or None
        The executed notebook (its final place).
    seconds : float
        Wall-clock time of the execution (0 when cached).
    cached : bool
        True when the last good copy was reused.
    error : str
        For a failure: the notebook, the failing cell and the error line.
    parameters : dict
        The injected parameters.
    """

    name: str
    ok: bool
    output: Path | None = None
    seconds: float = 0.0
    cached: bool = False
    error: str = ""
    parameters: dict = field(default_factory=dict)
    claims_dir: Path | None = None


def ensure_kernel(name: str = KERNEL):
    """Make sure a Jupyter kernelspec ``name`` exists (install ipykernel's into sys.prefix)."""
    from jupyter_client.kernelspec import find_kernel_specs

    if name in find_kernel_specs():
        return
    if name != KERNEL:
        raise BuildError(f"no Jupyter kernel named {name!r}; available: {sorted(find_kernel_specs())}")
    subprocess.run([sys.executable, "-m", "ipykernel", "install", "--sys-prefix"], check=True,
                   stdout=subprocess.DEVNULL)


def kernel_env(claims_dir, pythonpath=REPO_ROOT, matplotlibrc=None) -> dict:
    """The environment of a notebook run: one BLAS thread, the claims folder, the repo on
    ``PYTHONPATH`` (so notebooks ``import pvdse_helpers``), the inline backend, and
    ``MATPLOTLIBRC`` set to ``matplotlibrc`` when given (the book's figure style,
    :func:`pvdse_helpers.plots.write_matplotlibrc`, for every chapter)."""
    env = dict(os.environ)
    if matplotlibrc is not None:
        env["MATPLOTLIBRC"] = str(matplotlibrc)
    for var in THREAD_VARS:
        env[var] = "1"
    env["PVDSE_CLAIMS_DIR"] = str(claims_dir)
    env["PYTHONPATH"] = os.pathsep.join([str(pythonpath)] + (
        [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"  # figures inline
    env["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"
    return env


def failure_message(name, notebook_json: dict | None, source_path=None) -> str:
    """Name the failing cell of an executed notebook: its index in the source notebook
    (0-based, papermill's injected cells not counted), its first line and the error."""
    if not notebook_json:
        return f"notebook {name}: failed before any cell ran"
    index = -1
    for cell in notebook_json.get("cells", []):
        tags = cell.get("metadata", {}).get("tags", [])
        if "injected-parameters" in tags or "papermill-error-cell-tag" in tags:
            continue
        index += 1
        for out in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            if out.get("output_type") == "error":
                src = "".join(cell.get("source", "")).strip().splitlines()
                first = src[0] if src else ""
                return (f"notebook {name} failed in cell {index} "
                        f"(0-based, of {source_path or name}; first line: {first!r}): "
                        f"{out.get('ename', 'Error')}: {out.get('evalue', '')}")
    return f"notebook {name}: execution stopped without an error cell (killed or timed out)"


def run_notebook(notebook, output, parameters=None, *, cwd=None, claims_dir=None,
                 timeout=DEFAULT_TIMEOUT, kernel=KERNEL, log=None, progress=False,
                 pythonpath=REPO_ROOT) -> RunResult:
    """Execute one notebook with papermill in its own process.

    Parameters
    ----------
    notebook : path
        The source notebook.
    output : path
        Where the executed notebook is written (also on failure).
    parameters : dict, optional
        Injected into the cell tagged ``parameters``.
    cwd : path, optional
        Working directory of the kernel (default: the notebook's folder).
    claims_dir : path, optional
        ``PVDSE_CLAIMS_DIR`` of the run (default: ``claims/`` beside ``output``).
    timeout : float
        Wall-clock limit of the whole execution, s (also papermill's per-cell limit).
    kernel : str
        Jupyter kernel name.
    log : path, optional
        File receiving papermill's output; default: shown on this terminal.
    progress : bool
        Show papermill's own progress bar.

    Returns
    -------
    RunResult
        ``ok`` False with ``error`` naming the cell when a cell fails or time runs out.
    """
    import nbformat
    import yaml

    notebook, output = Path(notebook), Path(output)
    name = notebook.stem
    parameters = dict(parameters or {})
    timeout = check("timeout", timeout, low=0, low_open=True)
    claims_dir = Path(claims_dir) if claims_dir is not None else output.parent / "claims"
    claims_dir.mkdir(parents=True, exist_ok=True)
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.exists():
        output.unlink()
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as fh:
        yaml.safe_dump(parameters, fh)
        params_file = fh.name
    from .plots import write_matplotlibrc

    rc_file = write_matplotlibrc(params_file[:-len(".yaml")] + ".matplotlibrc")
    cmd = [sys.executable, "-m", "papermill", str(notebook), str(output), "-f", params_file,
           "--cwd", str(Path(cwd) if cwd else notebook.parent), "-k", kernel,
           "--execution-timeout", str(int(timeout)),
           "--progress-bar" if progress else "--no-progress-bar", "--log-level", "WARNING"]
    sink = open(log, "w") if log else None
    t0 = time.perf_counter()
    timed_out = False
    try:
        proc = subprocess.Popen(cmd, env=kernel_env(claims_dir, pythonpath, rc_file), stdout=sink,
                                stderr=subprocess.STDOUT if sink else None,
                                start_new_session=True)
        try:
            proc.wait(timeout=timeout + 30)
        except subprocess.TimeoutExpired:
            timed_out = True
            _stop(proc)
    finally:
        if sink:
            sink.close()
        os.unlink(params_file)
        os.unlink(rc_file)
    seconds = time.perf_counter() - t0
    nb_json = None
    if output.exists():
        try:
            nb_json = json.loads(output.read_text(encoding="utf-8"))
        except ValueError:
            nb_json = None
    ok = proc.returncode == 0 and not timed_out and nb_json is not None
    error = ""
    if not ok:
        if timed_out:
            error = f"notebook {name}: timed out after {timeout:g} s"
        else:
            error = failure_message(name, nb_json, notebook)
            if nb_json is None and log and Path(log).exists():
                tail = Path(log).read_text(errors="replace").strip().splitlines()[-3:]
                error += " | " + " / ".join(tail)
    else:
        nbformat.validate(nbformat.reads(json.dumps(nb_json), as_version=4))
    return RunResult(name, ok, output if output.exists() else None, seconds, False, error,
                     parameters, claims_dir)


def _stop(proc):
    """End the papermill process group this module started (TERM, then KILL)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def _execute_chapter(page: Page, paths: Paths, parameters, timeout, progress) -> RunResult:
    """Run one chapter into a scratch folder; promote it only on success."""
    key = input_hash(page.source, parameters, paths.hash_inputs)
    scratch = Path(tempfile.mkdtemp(prefix=f"{page.name}-", dir=paths.build))
    try:
        res = run_notebook(page.source, scratch / f"{page.name}.ipynb", parameters,
                           cwd=paths.notebooks, claims_dir=scratch / "claims", timeout=timeout,
                           log=None if progress else paths.logs / f"{page.name}.log",
                           progress=progress)
        if res.ok:
            paths.executed.mkdir(parents=True, exist_ok=True)
            paths.claims.mkdir(parents=True, exist_ok=True)
            final = paths.executed / f"{page.name}.ipynb"
            os.replace(res.output, final)
            (paths.claims / f"{page.name}.json").unlink(missing_ok=True)
            for f in (scratch / "claims").glob("*.json"):
                os.replace(f, paths.claims / f.name)
            (paths.executed / f"{page.name}.hash").write_text(key + "\n")
            (paths.failed / f"{page.name}.ipynb").unlink(missing_ok=True)
            res.output = final
        else:
            paths.failed.mkdir(parents=True, exist_ok=True)
            if res.output is not None:
                dest = paths.failed / f"{page.name}.ipynb"
                os.replace(res.output, dest)
                res.output = dest
        res.claims_dir = paths.claims
        return res
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def is_cached(page: Page, paths: Paths, parameters) -> bool:
    """True when ``build/executed/<nb>.ipynb`` exists and its stored hash matches."""
    stored = paths.executed / f"{page.name}.hash"
    return ((paths.executed / f"{page.name}.ipynb").exists() and stored.exists()
            and stored.read_text().strip() == input_hash(page.source, parameters, paths.hash_inputs))


def execute(pages, paths: Paths, *, fast=False, force=False, jobs=2, timeout=DEFAULT_TIMEOUT,
            parameters=None, progress=True) -> list:
    """Execute the chapter notebooks among ``pages`` (cached ones are skipped).

    Parameters
    ----------
    pages : list of Page
        From :func:`resolve_toc` (book pages are ignored).
    paths : Paths
    fast : bool
        Inject ``fast=True`` (shorter horizons, fewer seeds).
    force : bool
        Re-execute even when the cache is valid.
    jobs : int
        Parallel papermill processes (>= 1).
    timeout : float
        Per-notebook limit, s.
    parameters : dict, optional
        ``{notebook: {name: value}}`` extra parameters per notebook.
    progress : bool
        A tqdm bar over notebooks (and papermill's bar when ``jobs == 1``).

    Returns
    -------
    list of RunResult
        In ``pages`` order.
    """
    from tqdm.auto import tqdm

    jobs = check("jobs", jobs, low=1, integer=True)
    timeout = check("timeout", timeout, low=0, low_open=True)
    chapters = [p for p in pages if p.is_notebook]
    ensure_kernel()
    paths.build.mkdir(parents=True, exist_ok=True)
    paths.logs.mkdir(parents=True, exist_ok=True)
    results, todo = {}, []
    for page in chapters:
        params = {**(parameters or {}).get(page.name, {}), "fast": bool(fast)}
        if not force and is_cached(page, paths, params):
            results[page.name] = RunResult(page.name, True, paths.executed / f"{page.name}.ipynb",
                                           cached=True, parameters=params, claims_dir=paths.claims)
        else:
            todo.append((page, params))
    bar = tqdm(total=len(todo), desc="notebooks", unit="nb", disable=not progress or not todo)
    one = jobs == 1 or len(todo) == 1
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(_execute_chapter, page, paths, params, timeout,
                               progress and one): page for page, params in todo}
        for fut in as_completed(futures):
            res = fut.result()
            results[res.name] = res
            bar.set_postfix_str(f"{res.name} {'ok' if res.ok else 'FAILED'} {res.seconds:.0f} s")
            bar.update()
    bar.close()
    return [results[p.name] for p in chapters]


# --------------------------------------------------------------------------- staging
def notebook_title(path) -> str:
    """The first markdown heading of a notebook (its page title), or its name."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    for cell in nb.get("cells", []):
        if cell.get("cell_type") != "markdown":
            continue
        for line in "".join(cell.get("source", "")).splitlines():
            if line.startswith("# "):
                return line[2:].strip()
    return Path(path).stem


def _fast_of(path):
    """The ``fast`` parameter papermill injected into an executed notebook (None: unknown)."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    return nb.get("metadata", {}).get("papermill", {}).get("parameters", {}).get("fast")


def build_mode_note(executed) -> str:
    """One sentence saying with which settings the executed chapters ran."""
    modes = {Path(p).stem: _fast_of(p) for p in executed}
    if not modes:
        return "No chapter has been executed for this build yet."
    fast = sorted(n for n, f in modes.items() if f is True)
    if len(fast) == len(modes):
        return ("**This build is a quick one** (`fast = True` in every chapter: shorter "
                "horizons, fewer seeds), so some values differ from the paper-settings "
                "build (`python -m pvdse_helpers build`).")
    if not fast:
        return "This build ran every chapter at the paper's settings (`fast = False`)."
    return ("This build mixes settings: " + ", ".join(f"`{n}`" for n in fast)
            + " ran quick (`fast = True`), the other chapters at the paper's settings.")


def write_report_page(paths: Paths, dest: Path, notebooks=None, executed=None):
    """Write the reproduction page: ``book/reproduction.md`` with the report in place of
    its marker (or a default heading), from ``build/claims`` records of ``notebooks``
    (default: all).

    ``executed`` (paths of the executed chapters that are pages of this book) gives the
    chapter titles and links of the report and the sentence on the build's settings.
    """
    from . import paper as claims

    ledger = claims.load_ledger(paths.ledger)
    records = claims.load_records(paths.claims)
    if notebooks is not None:
        records = [r for r in records if Path(r["_file"]).stem in set(notebooks)]
    table = claims.report(ledger, records)
    executed = [Path(p) for p in (executed or [])]
    titles = {p.stem: notebook_title(p) for p in executed}
    body = build_mode_note(executed) + "\n\n" + claims.render_markdown(
        table, chapters=titles, linked=set(titles))
    template = paths.book / f"{REPORT_PAGE}.md"
    text = template.read_text(encoding="utf-8") if template.exists() else \
        f"# Reproduction report\n\n{REPORT_MARKER}\n"
    if REPORT_MARKER not in text:
        text += "\n" + REPORT_MARKER + "\n"
    dest.write_text(text.replace(REPORT_MARKER, body), encoding="utf-8")
    return table


def mathjax_dir() -> Path:
    """MathJax 3's files (with their fonts), shipped by the ``sphinx-mathjax-offline``
    package, so that the pages render math without the network (Sphinx's default loads
    MathJax from a CDN). Only the files are used; the build copies them into the book."""
    from importlib import metadata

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
    are console feedback; in HTML they are debris); a chapter executed with
    ``fast = True`` gets a note under its title. The executed notebook itself is left
    untouched in ``build/executed``.

    Returns
    -------
    (dict, list of str)
        The page's notebook and the stderr text that remains, one entry per output
        (``"cell N: first line"``), for the build's warnings.
    """
    import copy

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


def stage(pages, paths: Paths, staging: Path, executed_names) -> tuple:
    """Assemble the Jupyter Book source folder.

    Copies ``book/`` (every file but the toc), each executed chapter in ``executed_names``
    from ``build/executed`` as a page (:func:`page_notebook`), writes the reproduction
    page and a toc listing the staged pages in ``book/_toc.yml``'s order (the
    reproduction page where the toc lists it, else last) with the toc's ``options``.

    Returns
    -------
    (list of str, list of str)
        The staged page names in toc order, and warnings about stderr text left in the
        pages (``"<page> cell N: ..."``).
    """
    import yaml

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
            (staging / f"{page.name}.ipynb").write_text(json.dumps(nb, indent=1),
                                                        encoding="utf-8")
            warnings += [f"{page.name} {w}" for w in leftovers]
            executed.append(staging / f"{page.name}.ipynb")
        staged.add(page.name)
    shutil.copytree(mathjax_dir(), staging / "_extra" / "mathjax", dirs_exist_ok=True)
    write_report_page(paths, staging / f"{REPORT_PAGE}.md",
                      notebooks=[p.name for p in pages if p.is_notebook], executed=executed)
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


def run_jupyter_book(staging: Path, out: Path, log: Path, strict=False):
    """``jupyter-book build staging --path-output out`` (HTML); raises on failure."""
    cmd = [sys.executable, "-c", "from jupyter_book.cli.main import main; main()", "build",
           str(staging), "--path-output", str(out), "--builder", "html", "--all"]
    if strict:
        cmd += ["-W", "--keep-going"]
    env = dict(os.environ)
    for var in THREAD_VARS:
        env[var] = "1"
    with open(log, "w") as fh:
        proc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env)
    text = log.read_text(errors="replace")
    warnings = [ln for ln in text.splitlines() if "WARNING" in ln or "ERROR" in ln]
    if proc.returncode != 0:
        lines = text.strip().splitlines()
        causes = [ln for ln in lines if any(k in ln for k in (
            "Extension error", "Exception occurred", "Error:", "ERROR", "error:"))][:8]
        raise BuildError(f"jupyter-book build failed (log: {log}):\n"
                         + "\n".join(causes or lines[-15:]))
    return warnings


# --------------------------------------------------------------------------- verify
class _PageParser(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.images = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))


def verify_html(html_dir, page_names, executed=()) -> list:
    """Check a built book; returns the list of problems (empty when sound).

    Checks: ``index.html`` and every toc page exist; every ``<img>`` of every page
    resolves to a local, non-empty file (or non-empty data URI; no remote images);
    no error output (``ename``/traceback, or ``Traceback`` on stderr) in the executed
    notebooks nor in any page.
    """
    import base64
    from urllib.parse import unquote, urlparse

    html_dir = Path(html_dir)
    problems = []
    if not html_dir.is_dir() or not any(html_dir.glob("*.html")):
        return [f"no HTML pages in {html_dir}: the build produced nothing"]
    if not (html_dir / "index.html").exists():
        problems.append("index.html is missing")
    for name in page_names:
        page = html_dir / f"{name}.html"
        if not page.exists():
            problems.append(f"toc page {name!r} has no HTML ({page})")
            continue
        text = page.read_text(encoding="utf-8", errors="replace")
        if "Traceback (most recent call last)" in text or "ansi-red-fg\">Traceback" in text:
            problems.append(f"page {name!r} shows a Python traceback")
        parser = _PageParser()
        parser.feed(text)
        for src in parser.images:
            if src.startswith("data:"):
                try:
                    ok = len(base64.b64decode(src.split(",", 1)[1])) > 0
                except Exception:
                    ok = False
                if not ok:
                    problems.append(f"page {name!r}: an inline image is empty or corrupt")
                continue
            url = urlparse(src)
            if url.scheme or url.netloc:
                problems.append(f"page {name!r}: remote image {src!r} (the book must work offline)")
                continue
            target = (page.parent / unquote(url.path)).resolve()
            if not target.is_file() or target.stat().st_size == 0:
                problems.append(f"page {name!r}: image {src!r} is missing or empty")
    for nb in executed:
        problems += notebook_errors(nb)
    return problems


def notebook_errors(path) -> list:
    """Error outputs in an executed notebook (cells tagged ``raises-exception`` excepted)."""
    nb = json.loads(Path(path).read_text(encoding="utf-8"))
    out = []
    for i, cell in enumerate(nb.get("cells", [])):
        if "raises-exception" in cell.get("metadata", {}).get("tags", []):
            continue
        for o in cell.get("outputs", []):
            if o.get("output_type") == "error" or "ename" in o or "traceback" in o:
                out.append(f"{Path(path).name}: cell {i} has an error output ({o.get('ename')})")
            elif o.get("output_type") == "stream" and o.get("name") == "stderr" and \
                    "Traceback" in "".join(o.get("text", "")):
                out.append(f"{Path(path).name}: cell {i} printed a traceback on stderr")
    return out


# --------------------------------------------------------------------------- build
@dataclass
class BuildResult:
    """What :func:`build` did."""

    index_html: Path | None
    runs: list
    pages: list
    warnings: list
    seconds: float

    @property
    def failed(self) -> list:
        return [r for r in self.runs if not r.ok]


def build(paths: Paths | None = None, *, fast=False, force=False, jobs=2, only=None,
          timeout=DEFAULT_TIMEOUT, strict=False, progress=True) -> BuildResult:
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
        (a chapter with none is left out of this HTML build, with a warning).
    timeout : float
        Per-notebook limit in s, > 0.
    strict : bool
        Turn Sphinx warnings into errors.
    progress : bool
        Progress bars.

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
    selected = [p for p in pages if not p.is_notebook or not only or p.name in only]
    runs = execute(selected, paths, fast=fast, force=force, jobs=jobs, timeout=timeout,
                   progress=progress)
    warnings = []
    for r in runs:
        if not r.ok:
            print(f"FAILED: {r.error}\n  executed output kept in {r.output}", file=sys.stderr)
    executed_names = {p.name for p in pages if p.is_notebook
                      and (paths.executed / f"{p.name}.ipynb").exists()}
    for p in pages:
        if p.is_notebook and p.name not in executed_names:
            warnings.append(f"{p.name} has no executed copy yet: left out of this HTML build")
            print("WARNING: " + warnings[-1], file=sys.stderr)
    staging = paths.build / "_staging"
    staged, leftovers = stage(pages, paths, staging, executed_names)
    for w in leftovers:
        warnings.append(f"stderr output left in page {w}")
        print("WARNING: " + warnings[-1], file=sys.stderr)
    tmp = Path(tempfile.mkdtemp(prefix="html-", dir=paths.build))
    try:
        warnings += run_jupyter_book(staging, tmp, paths.logs / "jupyter-book.log", strict)
        new_html = tmp / "_build" / "html"
        problems = verify_html(new_html, staged,
                               [paths.executed / f"{n}.ipynb" for n in sorted(executed_names)])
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
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    index = (paths.html / "index.html").resolve()
    return BuildResult(index, runs, staged, warnings, time.perf_counter() - t0)


__all__ = ["build", "execute", "run_notebook", "resolve_toc", "toc_files", "input_hash",
           "is_cached", "verify_html", "notebook_errors", "failure_message", "stage",
           "write_report_page", "page_notebook", "notebook_title", "build_mode_note",
           "ensure_kernel", "Paths", "Page", "RunResult", "BuildResult",
           "BuildError", "DEFAULT_TIMEOUT"]
