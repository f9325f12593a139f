"""Sweeps at scale: one chapter executed for every combination of parameter values.

Each combination is its own papermill execution in its own folder
(``<out>/run-<k>/<notebook>.ipynb`` and ``<out>/run-<k>/claims/``), run in parallel on
the local cores (``concurrent.futures`` processes) or on a Dask distributed cluster
when a scheduler address is given. The claim records of every run are gathered into
one table with the parameter values as columns; a failed run is reported (notebook,
parameters, cell, error) and never stops or loses the others.

Isolation of sweeps and runs:

* every task key holds the notebook, the output folder and a token drawn for each call,
  so two sweeps on one cluster never share a result (a cluster treats equal keys as one
  task); a second sweep into a folder that a running sweep is writing into is refused;
* each attempt of a run executes in a fresh folder ``<out>/.attempts/run-<k>-<token>/``
  inside a child process that watches its parent through a pipe: when the worker dies,
  the child ends papermill and its kernel (their process groups) before exiting, so a
  retried run never shares its folder with a leftover; a successful attempt replaces
  ``run-<k>``, a failed one only fills it when it is empty (else it goes to
  ``run-<k>.failed``);
* an unreachable scheduler is one :class:`SweepError` naming the address after
  ``connect_timeout`` seconds.

Examples
--------
>>> res = sweep("05_sparsity_sweep", {"seed": [0, 1, 2]}, fast=True)   # doctest: +SKIP
>>> res.table.to_csv("sweep.csv", index=False)                          # doctest: +SKIP
"""
from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import multiprocessing
import os
import pickle
import shutil
import signal
import subprocess
import sys
import threading
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import psutil

from . import build as _build
from . import preload
from .chapter_params import inspected
from .validation import ParameterError, check

RECORD_COLUMNS = ("run", "notebook", "id", "value", "status", "note", "paper_value", "margin",
                  "robustness")
DEFAULT_CONNECT_TIMEOUT = 10.0
ATTEMPTS = ".attempts"
SERVER = ".preload"
LOCK = ".sweep.lock"


class SweepError(RuntimeError):
    """The sweep cannot start (no scheduler, folder in use); the message says what."""


def expand(grid: dict) -> list:
    """Every combination of ``grid``'s values, as a list of dicts (the last name varies
    fastest).

    Parameters
    ----------
    grid : dict
        ``{name: [v1, v2, ...]}``; each list has at least one value.

    Raises
    ------
    ParameterError
        For an empty list, a non-list value, a bad name, or a name that clashes with a
        column of the gathered table.
    """
    if not isinstance(grid, dict):
        raise ParameterError(f"the sweep grid must be a mapping name -> values, got {grid!r}")
    for name, values in grid.items():
        if not isinstance(name, str) or not name.isidentifier():
            raise ParameterError(f"sweep parameter name {name!r} must be a Python identifier")
        if name in RECORD_COLUMNS:
            raise ParameterError(f"sweep parameter {name!r} clashes with a table column "
                                 f"{list(RECORD_COLUMNS)}")
        if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__") or not list(values):
            raise ParameterError(f"sweep parameter {name!r} needs a non-empty list of values, "
                                 f"got {values!r}")
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(list(grid[n]) for n in names))]


def notebook_parameters(notebook) -> dict:
    """The parameters declared in the notebook's ``parameters`` cell (papermill's view)."""
    return {name: info.get("default") for name, info in inspected(notebook).items()}


def check_names(notebook, names):
    """Raise :class:`ParameterError` naming any parameter the notebook does not declare."""
    declared = notebook_parameters(notebook)
    unknown = [n for n in names if n not in declared]
    if unknown:
        raise ParameterError(f"{Path(notebook).name} has no parameter(s) {unknown}; "
                             f"its parameters: {sorted(declared)}")


def _run_one(task):
    """One attempt of one sweep run (module level so that worker processes import it).

    The notebook runs in a child process (:func:`_child_main`) in a fresh attempt
    folder; the result is then promoted into the run folder by :func:`_promote`.
    """
    notebook, run_dir, params, cwd, timeout, server_dir = task
    run_dir = Path(run_dir)
    attempt = run_dir.parent / ATTEMPTS / f"{run_dir.name}-{uuid.uuid4().hex[:12]}"
    attempt.mkdir(parents=True)
    with open(attempt / "task.pkl", "wb") as fh:
        pickle.dump((notebook, params, cwd, timeout, server_dir), fh)
    res = _run_in_child(attempt, Path(notebook).stem, params, timeout)
    return _promote(res, attempt, run_dir)


def _run_in_child(attempt: Path, name, params, timeout):
    """Run the attempt in ``python -m pvdse_helpers.sweep`` and read back its result.

    The child gets the read end of a pipe whose write end only this process holds; the
    pipe reaches end-of-file when this process dies however it dies (even SIGKILL),
    which the child takes as the order to end its papermill and kernel.
    """
    read_fd, write_fd = os.pipe()
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(_build.REPO_ROOT)] + (
        [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    try:
        with open(attempt / "child.log", "w") as log:
            proc = subprocess.Popen([sys.executable, "-m", "pvdse_helpers.sweep", str(attempt),
                                     str(read_fd)], pass_fds=(read_fd,), env=env,
                                    stdout=subprocess.DEVNULL, stderr=log,
                                    # its own session: a signal to the worker's process
                                    # group must not kill it before it has cleaned up
                                    start_new_session=True)
    finally:
        os.close(read_fd)
    timed_out = False
    try:
        # run_notebook bounds the execution by timeout + 30 s; this is the backstop
        proc.wait(timeout=timeout + 120)
    except subprocess.TimeoutExpired:
        timed_out = True
    finally:
        os.close(write_fd)          # the child ends its processes and exits
    proc.wait()
    result = attempt / "result.pkl"
    if result.exists():
        with open(result, "rb") as fh:
            return pickle.load(fh)
    if timed_out:
        why = f"timed out after {timeout:g} s"
    else:
        log = (attempt / "child.log").read_text(errors="replace").strip().splitlines()[-1:]
        why = (f"the run's process ended with code {proc.returncode} and no result"
               + (f" ({log[0]})" if log else ""))
    return _build.RunResult(name, False, None, 0.0, False, f"notebook {name}: {why}",
                            dict(params), attempt / "claims")


def _end_descendants():
    """Kill every process this one started, with their process groups (papermill and
    its kernel each lead their own session)."""
    procs = psutil.Process().children(recursive=True)
    for p in procs:
        with contextlib.suppress(ProcessLookupError, PermissionError, OSError):
            if os.getpgid(p.pid) == p.pid:
                os.killpg(p.pid, signal.SIGKILL)
        with contextlib.suppress(psutil.Error):
            p.kill()
    psutil.wait_procs(procs, timeout=10)


def _exit_with_parent(fd):
    """Block on the pipe from the parent; at end-of-file end everything and exit."""
    while True:
        try:
            if not os.read(fd, 1):
                break
        except InterruptedError:
            continue
        except OSError:
            break
    _end_descendants()
    os._exit(3)


def _child_main(attempt, fd):
    """The child of :func:`_run_in_child`: execute the attempt, write ``result.pkl``."""
    attempt = Path(attempt)
    threading.Thread(target=_exit_with_parent, args=(fd,), daemon=True).start()
    with open(attempt / "task.pkl", "rb") as fh:
        notebook, params, cwd, timeout, server_dir = pickle.load(fh)
    # the sweep's server (:func:`_sweep_server`), else one that `python -m pvdse_helpers
    # serve` left running for this checkout, saves every run its imports; without one
    # (on a cluster's machine with no server, or where fork is missing) the run starts cold
    server, _ = preload.attach(server_dir or _build.server_record_dir())
    res = _build.run_notebook(notebook, attempt / Path(notebook).name, params, cwd=cwd,
                              claims_dir=attempt / "claims", timeout=timeout,
                              log=attempt / "papermill.log", preloader=server)
    tmp = attempt / "result.pkl.part"
    with open(tmp, "wb") as fh:
        pickle.dump(res, fh)
    os.replace(tmp, attempt / "result.pkl")


def _promote(res, attempt: Path, run_dir: Path):
    """Move a finished attempt to its run folder: a success replaces ``run_dir``, a
    failure only fills it when it does not exist yet (else ``run_dir.failed``)."""
    target = run_dir
    if not res.ok and run_dir.exists():
        target = run_dir.with_name(run_dir.name + ".failed")
    for name in ("task.pkl", "result.pkl", "child.log"):
        (attempt / name).unlink(missing_ok=True)
    old = None
    if target.exists():
        old = attempt.with_name(attempt.name + "-replaced")
        os.replace(target, old)
    os.replace(attempt, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    res.name = run_dir.name
    res.output = target / res.output.name if res.output is not None else None
    res.claims_dir = target / "claims"
    return res


@contextlib.contextmanager
def _folder_lock(out: Path):
    """Hold ``out/.sweep.lock`` for the sweep; refuse a folder another sweep holds."""
    # POSIX only: at the top it would stop the module loading where fcntl is missing
    import fcntl

    path = out / LOCK
    fh = open(path, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise SweepError(f"another sweep is writing into {out}; give another --out") from None
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        fh.close()


def _connect(scheduler, timeout):
    """A dask Client of ``scheduler``, or one-line :class:`SweepError` naming it."""
    # distributed takes 0.38 s (python -X importtime), which a sweep on one machine needs not
    from distributed import Client

    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError) as err:
        detail = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise SweepError(f"cannot reach the Dask scheduler at {scheduler} within "
                         f"{timeout:g} s: {detail}") from None


def task_key(notebook, out, grid, fixed, fast, token, i) -> str:
    """The cluster key of run ``i``: the notebook's name, a hash of the notebook's
    path, the output folder and the grid, the call's ``token``, and ``i``."""
    ident = hashlib.sha256(json.dumps([str(notebook), str(Path(out).resolve()), grid, fixed,
                                       bool(fast)], sort_keys=True, default=str).encode())
    return f"pvdse-{Path(notebook).stem}-{ident.hexdigest()[:10]}-{token}-{i}"


@dataclass
class SweepResult:
    """The runs of a sweep and their gathered records.

    Attributes
    ----------
    notebook : Path
    grid : dict
    runs : list of RunResult
        In combination order; ``name`` is the run folder, ``parameters`` its values.
    table : pandas.DataFrame
        One row per recorded claim per run (a failed run gives one row with status
        ``run-failed`` and the error in ``note``), parameter values as columns.
    out : Path
        The folder holding every run.
    """

    notebook: Path
    grid: dict
    runs: list
    table: object
    out: Path

    @property
    def failed(self) -> list:
        return [r for r in self.runs if not r.ok]


def gather(runs, grid_names, notebook_name) -> "object":
    """The table of every run's claim records, parameter values as leading columns."""
    # the claim package imports pysindy and scikit-learn (2.8 s, python -X importtime): the
    # sweep's own process needs it only here, after its chapters have run
    from .paper import load_records

    rows = []
    for r in runs:
        base = {n: r.parameters.get(n) for n in grid_names}
        if not r.ok:
            rows.append({**base, "run": r.name, "notebook": notebook_name, "id": None,
                         "value": None, "status": "run-failed", "note": r.error,
                         "paper_value": None, "margin": None, "robustness": None})
            continue
        for rec in load_records(r.claims_dir):
            rows.append({**base, "run": r.name, "notebook": notebook_name,
                         **{k: rec.get(k) for k in ("id", "value", "status", "note", "paper_value",
                                                    "margin", "robustness")}})
    return pd.DataFrame(rows, columns=list(grid_names) + list(RECORD_COLUMNS))


def sweep(notebook, grid: dict, *, fixed=None, fast=False, jobs=2, scheduler=None, out=None,
          timeout=_build.DEFAULT_TIMEOUT, cwd=None, progress=True,
          connect_timeout=DEFAULT_CONNECT_TIMEOUT) -> SweepResult:
    """Run ``notebook`` for every combination of ``grid`` and gather the claim records.

    Parameters
    ----------
    notebook : path
        The chapter notebook.
    grid : dict
        ``{name: [values]}``; see :func:`expand`.
    fixed : dict, optional
        Parameters common to every run.
    fast : bool
        Inject ``fast=True`` into every run.
    jobs : int
        Local worker processes (>= 1); ignored with a scheduler (the cluster decides).
    scheduler : str, optional
        Address of a Dask distributed scheduler (e.g. ``tcp://10.0.0.5:8786``).
    out : path, optional
        Folder of the runs; default ``build/sweeps/<notebook>-<hash>``.
    timeout : float
        Per-run limit, s (> 0).
    cwd : path, optional
        Kernel working directory (default: the notebook's folder).
    progress : bool
        A tqdm bar over runs.
    connect_timeout : float
        Limit for reaching the scheduler, s (> 0).

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        For a bad grid, an unknown parameter name or a bad option, before any run.
    SweepError
        When the scheduler cannot be reached or another sweep writes into ``out``.
    """
    notebook = Path(notebook).resolve()
    if not notebook.is_file():
        raise ParameterError(f"notebook {notebook} does not exist")
    combos = expand(grid)
    fixed = dict(fixed or {})
    check_names(notebook, list(grid) + list(fixed))
    jobs = check("jobs", jobs, low=1, integer=True)
    timeout = check("timeout", timeout, low=0, low_open=True)
    connect_timeout = check("connect_timeout", connect_timeout, low=0, low_open=True)
    key = hashlib.sha256(json.dumps([grid, fixed, bool(fast)], sort_keys=True,
                                    default=str).encode()).hexdigest()[:10]
    out = Path(out) if out else _build.Paths().build / "sweeps" / f"{notebook.stem}-{key}"
    cwd = str(cwd or notebook.parent)
    client = _connect(scheduler, connect_timeout) if scheduler else None
    with contextlib.ExitStack() as stack:
        if client is not None:
            stack.enter_context(client)
        out.mkdir(parents=True, exist_ok=True)
        stack.enter_context(_folder_lock(out))
        _build.ensure_kernel()
        server_dir = (None if client is not None or len(combos) < 2 else
                      _sweep_server(stack, notebook, out / SERVER))
        tasks = []
        for k, combo in enumerate(combos):
            params = {**fixed, **combo}
            if fast:
                params["fast"] = True
            tasks.append((str(notebook), str(out / f"run-{k:03d}"), params, cwd, timeout,
                          server_dir and str(server_dir)))
        token = uuid.uuid4().hex[:12]
        keys = [task_key(notebook, out, grid, fixed, fast, token, i) for i in range(len(tasks))]
        results = _execute(tasks, keys, client, jobs, notebook.stem, progress)
        _clear_attempts(out, results)
    table = gather(results, list(grid), notebook.stem)
    return SweepResult(notebook, dict(grid), results, table, out)


def _sweep_server(stack, notebook, folder: Path):
    """The record folder of the preload server a local sweep's runs fork from: the one
    `python -m pvdse_helpers serve` left running for this checkout, else one the sweep
    starts in ``folder`` for its own duration (``stack`` ends it), importing what the
    chapter imports once instead of once per run; None where neither can be had (the
    runs then start cold, as they would without a server)."""
    if preload.attach(_build.server_record_dir())[0] is not None:
        return _build.server_record_dir()
    # the numba cache a cold run of this process would use (NUMBA_CACHE_DIR, which the
    # package sets when the caller has not), not the build's: the server's kernels read
    # it when they import numba, and a cold cache would compile in every run
    pre = _build.start_preloader(_build.Paths(), [notebook], logs=folder,
                                 numba_cache=os.environ["NUMBA_CACHE_DIR"])
    if pre is None:
        return None
    stack.callback(shutil.rmtree, folder, ignore_errors=True)
    stack.callback(pre.close)
    try:
        pre.wait()
    except preload.PreloadError as err:
        print(f"WARNING: {err}; the sweep's runs start cold", file=sys.stderr)
        return None
    preload.write_record(folder, pre)
    return folder


def _execute(tasks, keys, client, jobs, label, progress) -> list:
    """Every task's RunResult, in task order: on the cluster of ``client`` under
    ``keys``, else in ``jobs`` local processes. A lost run is reported, never raised."""
    # tqdm.auto takes 0.08 s (python -X importtime), which --help would pay for nothing
    from tqdm.auto import tqdm

    results = [None] * len(tasks)
    bar = tqdm(total=len(tasks), desc=f"sweep {label}", unit="run", disable=not progress)

    def done(i, res):
        results[i] = res
        bar.set_postfix_str(f"{sum(r is not None and not r.ok for r in results)} failed")
        bar.update()

    if client is not None:
        # distributed takes 0.38 s (python -X importtime), which a sweep on one machine needs not
        from distributed import as_completed as dask_completed

        futures = {client.submit(_run_one, t, pure=False, key=k): i
                   for i, (t, k) in enumerate(zip(tasks, keys))}
        for fut in dask_completed(list(futures)):
            i = futures[fut]
            try:
                done(i, fut.result())
            except Exception as err:  # a worker lost too often: report it, keep the others
                done(i, _lost(tasks[i], err))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=ctx) as pool:
            futures = {pool.submit(_run_one, t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    done(i, fut.result())
                except Exception as err:
                    done(i, _lost(tasks[i], err))
    bar.close()
    return results


def _clear_attempts(out: Path, results):
    """Remove the folders of lost attempts (their processes have ended with their
    workers); keep any that a result still points to."""
    attempts = out / ATTEMPTS
    if not attempts.is_dir():
        return
    kept = {Path(r.claims_dir).parent for r in results if r is not None and r.claims_dir}
    for p in attempts.iterdir():
        if p not in kept:
            shutil.rmtree(p, ignore_errors=True)
    with contextlib.suppress(OSError):
        attempts.rmdir()


def _lost(task, err):
    notebook, out_dir, params, _, _, _ = task
    return _build.RunResult(Path(out_dir).name, False, None, 0.0, False,
                            f"notebook {Path(notebook).stem}: the run was lost ({err!r})",
                            params, Path(out_dir) / "claims")


def render_page(res: SweepResult) -> str:
    """The gathered table as a markdown page (for the book or a report)."""
    names = list(res.grid)
    lines = [f"# Sweep of {res.notebook.stem}", "",
             "Parameters: " + ", ".join(f"`{n}` in {res.grid[n]}" for n in names) + ".",
             f"{len(res.runs)} runs, {len(res.failed)} failed.", ""]
    cols = names + ["id", "value", "status", "robustness", "note"]
    lines += ["| " + " | ".join(cols) + " |", "|" + " --- |" * len(cols)]
    for _, row in res.table.iterrows():
        cells = [str(row[c]) if row[c] is not None else "" for c in cols]
        lines.append("| " + " | ".join(c.replace("|", "\\|").replace("\n", " ") for c in cells) + " |")
    if res.failed:
        lines += ["", "## Failed runs", ""]
        lines += [f"- `{r.name}` {r.parameters}: {r.error}" for r in res.failed]
    return "\n".join(lines) + "\n"


__all__ = ["sweep", "expand", "gather", "render_page", "check_names", "notebook_parameters",
           "task_key", "SweepResult", "SweepError", "DEFAULT_CONNECT_TIMEOUT"]


if __name__ == "__main__":      # the child process of _run_in_child
    _child_main(sys.argv[1], int(sys.argv[2]))
