"""The chapters' processes: one papermill execution (:func:`run_notebook`, in the
environment :func:`kernel_env` gives it), its failure named (:func:`failure_message`),
one chapter run into a scratch folder and promoted into the cache on success
(:func:`_execute_chapter`), one numba warm-up group compiled (:func:`_warm_group`) and
the preload server the processes fork from (:func:`start_preloader`)."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .. import guard, preload
from ..cache import (RecordsError, audit_file, cache_files, chapter_provenance, gather_records,
                     write_manifest, write_records)
from ..figure_audit import ENV as AUDIT_ENV, NOTEBOOK_ENV
from ..plots import write_matplotlibrc
from ..validation import check
from .contents import REPO_ROOT, BuildError, Page, Paths
from .inputs import input_hash

DEFAULT_TIMEOUT = 1800.0
KERNEL = "python3"
#: the identification cache's variable (pvdse_helpers.identify.cache.CACHE_ENV, named here
#: so that the build does not import the identification; a test holds the two equal)
IDENT_CACHE_ENV = "PVDSE_IDENT_CACHE"
THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS")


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
    claims_dir : Path or None
        Where the run's claim records are.
    error_name : str
        For a failing cell: the exception's class name (e.g. ``ParameterError``).
    note : str
        Why a build re-executed the chapter when its cache entry was damaged.
    provenance : dict
        The provenance of the executed copy (:mod:`pvdse_helpers.provenance`).
    served : bool
        True when papermill and the kernel were forked from a preload server
        (:mod:`pvdse_helpers.preload`) instead of started cold.
    """

    name: str
    ok: bool
    output: Path | None = None
    seconds: float = 0.0
    cached: bool = False
    error: str = ""
    parameters: dict = field(default_factory=dict)
    claims_dir: Path | None = None
    error_name: str = ""
    note: str = ""
    provenance: dict = field(default_factory=dict)
    served: bool = False


def ensure_kernel(name: str = KERNEL):
    """Make sure a Jupyter kernelspec ``name`` exists (install ipykernel's into sys.prefix)."""
    # jupyter_core.paths is what jupyter_client searches (its kernel folders): a spec found
    # there ends the check, without jupyter_client's search, which imports IPython (0.9 s
    # of every rerun, profiled)
    from jupyter_core.paths import jupyter_path

    if any((Path(d) / name / "kernel.json").is_file() for d in jupyter_path("kernels")):
        return
    # jupyter_client.kernelspec takes 0.14 s (python -X importtime), which --help needs not
    from jupyter_client.kernelspec import find_kernel_specs

    if name in find_kernel_specs():
        return
    if name != KERNEL:
        raise BuildError(f"no Jupyter kernel named {name!r}; available: {sorted(find_kernel_specs())}")
    subprocess.run([sys.executable, "-m", "ipykernel", "install", "--sys-prefix"], check=True,
                   stdout=subprocess.DEVNULL)


def kernel_env(claims_dir, pythonpath=REPO_ROOT, matplotlibrc=None, figure_audit=None,
               notebook=None, numba_cache=None, ident_cache=None) -> dict:
    """The environment of a notebook run: one BLAS thread, the claims folder, the repo on
    ``PYTHONPATH`` (so notebooks ``import pvdse_helpers``), the inline backend,
    ``MATPLOTLIBRC`` set to ``matplotlibrc`` when given (the book's figure style,
    :func:`pvdse_helpers.plots.write_matplotlibrc`, for every chapter), when
    ``figure_audit`` names a folder, ``PVDSE_FIGURE_AUDIT`` and ``PVDSE_NOTEBOOK``
    (``notebook``), so that every figure the chapter renders is audited into
    ``<figure_audit>/<notebook>.jsonl`` (:mod:`pvdse_helpers.figure_audit`), and
    ``NUMBA_CACHE_DIR`` set to ``numba_cache`` when given (the build's shared cache), and
    ``PVDSE_IDENT_CACHE`` to ``ident_cache`` (the identifications every chapter shares,
    :mod:`pvdse_helpers.identify.cache`)."""
    env = dict(os.environ)
    env.pop(AUDIT_ENV, None)
    env.pop(NOTEBOOK_ENV, None)
    if matplotlibrc is not None:
        env["MATPLOTLIBRC"] = str(matplotlibrc)
    if figure_audit is not None:
        env[AUDIT_ENV] = str(figure_audit)
        if notebook:
            env[NOTEBOOK_ENV] = str(notebook)
    if numba_cache is not None:
        env["NUMBA_CACHE_DIR"] = str(numba_cache)
    if ident_cache is not None:
        env[IDENT_CACHE_ENV] = str(ident_cache)
    for var in THREAD_VARS:
        env[var] = "1"
    env["PVDSE_CLAIMS_DIR"] = str(claims_dir)
    env["PYTHONPATH"] = os.pathsep.join([str(pythonpath)] + (
        [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"  # figures inline
    env["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"
    return env


def error_output(notebook_json: dict | None) -> dict:
    """The first error output of an executed notebook ({} when none)."""
    for cell in (notebook_json or {}).get("cells", []):
        for out in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            if out.get("output_type") == "error":
                return out
    return {}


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
                 pythonpath=REPO_ROOT, figure_audit=None, numba_cache=None,
                 ident_cache=None, preloader=None) -> RunResult:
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
        Show papermill's own progress bar (with ``log``: on this terminal, the rest of
        the output in the log only).
    pythonpath : path
        Put first on the kernel's ``PYTHONPATH``.
    figure_audit : path, optional
        A folder receiving the audit of every figure the notebook renders,
        ``<figure_audit>/<notebook name>.jsonl`` (default: no audit).
    numba_cache : path, optional
        ``NUMBA_CACHE_DIR`` of the kernel (default: numba's, beside the sources).
    ident_cache : path, optional
        The identification cache's folder (``PVDSE_IDENT_CACHE``; default none: every
        identification is computed).
    preloader : pvdse_helpers.preload.Preloader, optional
        Fork papermill and its kernel from this server (started with the same
        ``pythonpath``, ``numba_cache`` and matplotlib style) instead of starting them
        cold; ``kernel`` is then its kernel spec.

    Returns
    -------
    RunResult
        ``ok`` False with ``error`` naming the cell when a cell fails or time runs out.
    """
    # nbformat takes 0.15 s (python -X importtime), which --help needs not
    import nbformat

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

    if preloader is not None and not preloader.alive():
        print(f"WARNING: the preload server has ended; {name} starts cold", file=sys.stderr)
        preloader = None
    rc_file = write_matplotlibrc(params_file[:-len(".yaml")] + ".matplotlibrc")
    args = [str(notebook), str(output), "-f", params_file,
            "--cwd", str(Path(cwd) if cwd else notebook.parent),
            "-k", kernel if preloader is None else preload.KERNEL_NAME,
            "--execution-timeout", str(int(timeout)),
            "--progress-bar" if progress else "--no-progress-bar", "--log-level", "WARNING",
            # no save after every cell (about 11 s of a full build): papermill still writes the
            # notebook at its end, a failed one with its error, and autosaves long cells
            "--no-request-save-on-cell-execute"]
    env = kernel_env(claims_dir, pythonpath, rc_file, figure_audit, name, numba_cache, ident_cache)
    if preloader is None:
        cmd = [sys.executable, "-m", "papermill", *args]
    else:
        cmd, env = preloader.command("papermill", *args), preloader.env(env)
    sink = open(log, "wb") if log else None
    tee = bool(sink) and progress
    t0 = time.perf_counter()
    timed_out = False
    proc, pump = None, None
    try:
        proc = guard.PROCESSES.start(cmd, env=env, stdout=subprocess.PIPE if tee else sink,
                                     stderr=subprocess.STDOUT if sink else None,
                                     start_new_session=True)
        if tee:
            pump = threading.Thread(target=_tee_progress, args=(proc.stdout, sink), daemon=True)
            pump.start()
        try:
            proc.wait(timeout=timeout + 30)
        except subprocess.TimeoutExpired:
            timed_out = True
            guard.stop_tree(proc)
        except BaseException:          # a signal or an interrupt: end papermill and kernel
            guard.stop_tree(proc)
            raise
    finally:
        if proc is not None:
            guard.PROCESSES.done(proc)
        if pump is not None:
            pump.join(timeout=10)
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
                     parameters, claims_dir, error_output(nb_json).get("ename", ""),
                     served=preloader is not None)


_PROMOTE = threading.Lock()      # promotions and the stop flag are checked together
def _promote(page: Page, paths: Paths, res: RunResult, key: str, scratch: Path):
    """Move a successful run into the cache: the manifest last, so that an interrupted
    promotion leaves no entry that looks valid."""
    records = gather_records(scratch / "claims")
    prov = chapter_provenance(page.source, res.parameters, key, res.seconds)
    nb_path, rec_path, man_path = cache_files(page.name, paths)
    paths.executed.mkdir(parents=True, exist_ok=True)
    man_path.unlink(missing_ok=True)
    staged_records = write_records(records, prov, scratch / "records.json")
    audit = scratch / "figure_audit" / f"{page.name}.jsonl"
    if not audit.exists():            # a chapter that rendered no figure: an empty audit
        audit.parent.mkdir(parents=True, exist_ok=True)
        audit.touch()
    os.replace(res.output, nb_path)
    os.replace(staged_records, rec_path)
    os.replace(audit, audit_file(page.name, paths))
    write_manifest(page.name, paths, key, prov)
    (paths.failed / f"{page.name}.ipynb").unlink(missing_ok=True)
    res.output, res.claims_dir, res.provenance = nb_path, rec_path, prov


# papermill's bar: "Executing:  40%|####      | 2/5 [00:03<00:04,  1.50s/cell]"
_PAPERMILL_BAR = re.compile(r"Executing:\s+\d+%\|[^|]*\|\s*\d+/\d+\s*\[[^\]]*\]")


def _tee_progress(stream, sink, terminal=None):
    """Copy papermill's output to ``sink`` and only its progress-bar frames to the
    terminal, so that a failure's traceback stays in the log (a pipe reader of our
    own: papermill writes its bar and its errors to the same stream)."""
    terminal = terminal or sys.stderr
    frame = b""
    shown = False
    for chunk in iter(lambda: stream.read1(4096), b""):
        sink.write(chunk)
        for byte_part in re.split(rb"([\r\n])", chunk):
            if byte_part in (b"\r", b"\n"):
                bar = _PAPERMILL_BAR.match(frame.decode("utf-8", errors="replace"))
                if bar:
                    terminal.write("\r" + bar.group(0))
                    terminal.flush()
                    shown = True
                frame = b""
            else:
                frame += byte_part
    if shown:
        terminal.write("\n")
        terminal.flush()


def _execute_chapter(page: Page, paths: Paths, parameters, timeout, progress, note="",
                     preloader=None) -> RunResult:
    """Run one chapter into a scratch folder; promote it only on success, and only when
    the build was not stopped meanwhile."""
    stopped = guard.PROCESSES.stopped
    if stopped.is_set():
        return RunResult(page.name, False, error=f"notebook {page.name}: not started, the build "
                         "was stopped", parameters=parameters, note=note)
    key = input_hash(page.source, parameters, paths.hash_inputs)
    scratch = Path(tempfile.mkdtemp(prefix=f".scratch-{page.name}-", dir=paths.build))
    try:
        res = run_notebook(page.source, scratch / f"{page.name}.ipynb", parameters,
                           cwd=paths.notebooks, claims_dir=scratch / "claims", timeout=timeout,
                           log=None if progress else paths.logs / f"{page.name}.log",
                           progress=progress, figure_audit=scratch / "figure_audit",
                           numba_cache=paths.numba_cache, ident_cache=paths.ident_cache,
                           preloader=preloader)
        res.note = note
        with _PROMOTE:
            if stopped.is_set():
                res.ok, res.output = False, None
                res.error = f"notebook {page.name}: stopped by a signal, not promoted"
                return res
            if res.ok:
                try:
                    _promote(page, paths, res, key, scratch)
                except RecordsError as err:
                    res.ok, res.error = False, str(err)
            if not res.ok and res.output is not None and Path(res.output).exists() \
                    and Path(res.output).parent == scratch:
                paths.failed.mkdir(parents=True, exist_ok=True)
                dest = paths.failed / f"{page.name}.ipynb"
                os.replace(res.output, dest)
                res.output = dest
        return res
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _warm_group(name: str, paths: Paths, timeout=DEFAULT_TIMEOUT):
    """Compile (or load) one warm-up group of numba kernels (:mod:`pvdse_helpers.warmup`)
    into ``paths.numba_cache``, in a process with the kernels' environment; returns its
    seconds, or None with a warning when it fails (the chapters then compile it)."""
    env = kernel_env(paths.build / "claims", numba_cache=paths.numba_cache)
    with open(paths.logs / f"numba-warmup-{name}.log", "w+b") as log:
        proc = guard.PROCESSES.start([sys.executable, "-m", "pvdse_helpers.warmup", name],
                                     env=env, stdout=log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            guard.stop_tree(proc)
        except BaseException:          # a signal or an interrupt: end the compile
            guard.stop_tree(proc)
            raise
        finally:
            guard.PROCESSES.done(proc)
        log.seek(0)
        text = log.read().decode("utf-8", errors="replace")
    for line in text.splitlines():
        group, _, secs = line.partition(": ")
        if group == name and secs.endswith(" s") and proc.returncode == 0:
            return float(secs[:-2])
    print(f"WARNING: compiling the numba kernels of {name!r} failed (log: {log.name}); "
          "the chapters compile them themselves", file=sys.stderr)
    return None


def server_record_dir(paths=None) -> Path:
    """Where ``serve`` records its server, and ``run`` and ``sweep`` look for it."""
    return (paths or Paths()).build / "preload"


def start_preloader(paths: Paths, notebooks=None, logs=None, numba_cache=None):
    """The preload server of the chapters' processes (not yet waited for), or None with a
    warning where it cannot start. Its environment is the kernels' (the build's numba
    cache, the book's matplotlib style), as those are read when it imports. It imports
    what the chapters ``notebooks`` need (:func:`pvdse_helpers.preload.modules_for`), or,
    without them, every library any chapter uses (a server for later commands). Its log
    and matplotlibrc go to ``logs`` (default ``paths.logs``); its kernels compile into
    and load from ``numba_cache`` (default the build's, ``paths.numba_cache``)."""
    if not preload.available():
        print("WARNING: this platform cannot fork preloaded processes; the chapters start "
              "cold", file=sys.stderr)
        return None
    logs = Path(logs) if logs is not None else paths.logs
    logs.mkdir(parents=True, exist_ok=True)
    rc = write_matplotlibrc(logs / "preload.matplotlibrc")
    env = kernel_env(paths.build / "claims", matplotlibrc=rc,
                     numba_cache=numba_cache if numba_cache is not None else paths.numba_cache)
    log = open(logs / "preload.log", "wb")
    try:
        modules = preload.MODULES if notebooks is None else preload.modules_for(notebooks)
        return preload.start(env, modules=modules, log=log, wait=False)
    except (OSError, preload.PreloadError) as err:
        print(f"WARNING: {err}; the chapters start cold", file=sys.stderr)
        return None
    finally:
        log.close()          # the server holds its own copy
